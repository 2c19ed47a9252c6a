//! Test-support modules shared by the robustness suites.
#![allow(dead_code)]

pub mod fuzz_pipeline;
pub mod meshgen;
pub mod poses;
