//! Inputs found by the fuzz targets (see CONTRIBUTING.md), replayed through the same code.

mod support;

use std::time::Instant;

/// Runs a `pipeline` fuzz input and returns (stage reached, seconds).
fn replay(bytes: &[u8]) -> (u32, f64) {
    let t0 = Instant::now();
    let stage = support::fuzz_pipeline::run(bytes);
    (stage, t0.elapsed().as_secs_f64())
}

/// libFuzzer timeouts (> 20 s under instrumentation at nice 19 on a loaded machine): a 49-vertex
/// torus remeshed to about 1000 quads. Slow under the fuzzer, not a hang: it must finish here.
#[test]
fn pipeline_slow_units_finish() {
    let inputs: [&[u8]; 3] = [
        // timeout-706286e73d5b1971bb5e379a12c1a9c6f9e54ee8
        &[
            0x01, 0x04, 0x03, 0x04, 0x04, 0x00, 0x03, 0x00, 0x01, 0x02, 0x03, 0x01, 0xff, 0xff,
            0xff, 0xff, 0xff, 0xff, 0xff, 0x1f, 0x12, 0x33, 0x03, 0x03, 0x03, 0x12, 0x13, 0x14,
            0x15, 0x16, 0x17, 0x18, 0x17, 0x1a, 0x1b, 0x1c, 0x1d, 0x23, 0x24, 0x25, 0x26, 0x27,
        ],
        // slow-unit-3744ffcc1cbafa2c49e96adca5f1bc19449b5e73
        &[
            0x01, 0x04, 0x14, 0x04, 0x3f, 0x00, 0x03, 0x00, 0x01, 0x02, 0x03, 0x01, 0x07, 0x5d,
            0x07, 0x02, 0x03, 0x03, 0xa8, 0x03,
        ],
        // A raw soup (mostly invalid input).
        &[0x00, 0x00, 0x01, 0x02, 0x03],
    ];
    for (i, b) in inputs.iter().enumerate() {
        let (stage, s) = replay(b);
        println!("input {i}: stage {stage}, {s:.2} s");
        assert!(s < 60.0, "input {i}: {s:.1} s");
    }
}
