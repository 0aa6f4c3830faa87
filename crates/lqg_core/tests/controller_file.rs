//! The controller file: parsing, its checks, and a step that allocates nothing (counted by a
//! counting global allocator, as `benches/allocs.rs` does). One test: the counter sees every
//! thread.

use std::alloc::System;

use lqg_core::controller_file::ControllerFile;
use lqg_core::{c2d, dlqe, dlqr};
use nalgebra::DMatrix;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn rows(m: &DMatrix<f64>) -> serde_json::Value {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>()
        .into()
}

/// A file for the paper's three joints at 1 kHz, designed here with the crate's own gains.
fn file_text() -> String {
    let mut a = DMatrix::zeros(6, 6);
    let mut b = DMatrix::zeros(6, 3);
    let mut c = DMatrix::zeros(3, 6);
    for i in 0..3 {
        let (m, bb, cc) = (1e-4, 0.02, 1.0);
        a[(2 * i, 2 * i + 1)] = 1.0;
        a[(2 * i + 1, 2 * i)] = -cc / m;
        a[(2 * i + 1, 2 * i + 1)] = -bb / m;
        b[(2 * i + 1, i)] = 1.0 / m;
        c[(i, 2 * i)] = 1.0;
    }
    let (ad, bd) = c2d(&a, &b, 1e-3).unwrap();
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        1.5, 5e-4, 1.5, 5e-4, 2.0, 2e-4,
    ]));
    let r = DMatrix::identity(3, 3) * 1e-5;
    let k = dlqr(&ad, &bd, &q, &r, None).unwrap().gain;
    let g = DMatrix::identity(6, 6);
    let m = dlqe(
        &ad,
        &g,
        &c,
        &(DMatrix::identity(6, 6) * 1e-4),
        &(DMatrix::identity(3, 3) * 0.02),
        None,
    )
    .unwrap()
    .filter_gain;
    let model =
        |j: &str| serde_json::json!({"joint": j, "m": 1e-4, "b": 0.02, "c": 1.0, "tau": 0.01});
    serde_json::json!({
        "format": "excavator-controller",
        "version": 1,
        "joints": ["boom", "stick", "bucket"],
        "rate_hz": 1000.0,
        "period_s": 1e-3,
        "models": [model("boom"), model("stick"), model("bucket")],
        "delays_s": [0.01, 0.01, 0.01],
        "operating_point": {"u": [0.1, -0.8, -1.2], "y": [0.1, -0.8, -1.2]},
        "continuous": {"A": rows(&a), "B": rows(&b), "C": rows(&c), "K": rows(&k), "L": rows(&m)},
        "discrete": {"Ad": rows(&ad), "Bd": rows(&bd), "C": rows(&c), "K": rows(&k), "M": rows(&m)},
        "weights": {"Q_diag": [1.5, 5e-4, 1.5, 5e-4, 2.0, 2e-4]}
    })
    .to_string()
}

#[test]
fn a_step_allocates_nothing_and_regulates_to_the_operating_point() {
    let file = ControllerFile::from_json(&file_text()).unwrap();
    assert!(file.extra.contains_key("weights"));
    let mut controller = file.discrete_controller().unwrap();
    let x_ref = [0.1, 0.0, -0.8, 0.0, -1.2, 0.0];
    let mut u = [0.0; 3];
    // At the operating point with the reference there, the command is the operating point's.
    let y = [0.1, -0.8, -1.2];
    // One step outside the count: the claim is about the loop, not a first call's one-off
    // runtime set-up.
    controller.step(&y, &x_ref, &x_ref, &mut u);
    let region = Region::new(GLOBAL);
    for _ in 0..1000 {
        controller.step(&y, &x_ref, &x_ref, &mut u);
    }
    let change = region.change();
    assert_eq!(
        change.allocations + change.reallocations,
        0,
        "step allocated: {change:?}"
    );
    for (got, want) in u.iter().zip([0.1, -0.8, -1.2]) {
        assert!((got - want).abs() < 1e-12, "u = {u:?}");
    }
    // Measured 1 mrad above the reference, the command pushes the other way.
    controller.step(&[0.101, -0.8, -1.2], &x_ref, &x_ref, &mut u);
    assert!(u[0] < 0.1);
    refusals();
}

/// In the same test as the count: the counter is global, and a test running on another thread
/// would allocate inside the counted loop.
fn refusals() {
    let text = file_text();
    let wrong = text.replace("excavator-controller", "something-else");
    let err = ControllerFile::from_json(&wrong).unwrap_err().to_string();
    assert!(err.contains("expected format"), "{err}");
    let short = text.replace("\"delays_s\":[0.01,0.01,0.01]", "\"delays_s\":[0.01]");
    let err = ControllerFile::from_json(&short).unwrap_err().to_string();
    assert!(err.contains("delays_s has 1 entries for 3 joints"), "{err}");
    let err = ControllerFile::from_json("{").unwrap_err().to_string();
    assert!(err.starts_with("controller file:"), "{err}");
}
