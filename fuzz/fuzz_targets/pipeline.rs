//! Fuzzes the whole library pipeline on tiny meshes; the input format and the run are in
//! `tests/support/fuzz_pipeline.rs` (shared with the regression tests that replay inputs).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../tests/support/fuzz_pipeline.rs"]
mod fuzz_pipeline;

fuzz_target!(|data: &[u8]| {
    fuzz_pipeline::run(data);
});
