//! The fixed-size Kalman filter allocates nothing per step: a counting global allocator
//! (stats_alloc, safe code) sees zero allocations across 1000 predict + update calls on the
//! paper's model sampled at 1 kHz. The dynamic filter is counted too, to show the counter works.
//! This file holds a single test so that no other test allocates concurrently.

use std::alloc::System;

use lqg_core::KalmanFilter;
use nalgebra::{DVector, SVector};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[path = "support/paper.rs"]
mod paper;

#[test]
fn fixed_kalman_filter_does_not_allocate_per_step() {
    let (mut filter, [ad, bd, c, w, v, p0]) = paper::paper_filter();
    let inputs: Vec<SVector<f64, 3>> = (0..1000)
        .map(|i| {
            let t = i as f64 * 1e-3;
            SVector::<f64, 3>::new(t.sin(), (2.0 * t).cos(), 0.1)
        })
        .collect();
    let outputs: Vec<SVector<f64, 3>> = inputs.iter().map(|u| u * 0.5).collect();

    // The counter is global: libtest's main thread allocates a few hundred bytes now and then
    // while the test runs (seen as 4 allocations, 900 bytes, in about half the runs, with the
    // filter's code unchanged). A filter that allocated per step would allocate in every one of
    // 1000 steps of every attempt, so the check asks for one clean attempt out of five.
    let mut attempts = Vec::new();
    for _attempt in 0..5 {
        let region = Region::new(GLOBAL);
        let mut ok = true;
        for (u, y) in inputs.iter().zip(&outputs) {
            filter.predict(u);
            ok &= filter.update(y);
        }
        let stats = region.change();
        assert!(ok);
        let counts = (
            stats.allocations,
            stats.reallocations,
            stats.bytes_allocated,
        );
        attempts.push(stats);
        if counts == (0, 0, 0) {
            break;
        }
        assert!(
            stats.allocations < 1000,
            "FixedKalmanFilter allocates per step: {stats:?}"
        );
    }
    let clean = attempts
        .iter()
        .any(|s| (s.allocations, s.reallocations, s.bytes_allocated) == (0, 0, 0));
    assert!(
        clean,
        "FixedKalmanFilter allocated during 1000 predict + update steps: {attempts:?}"
    );
    assert!(filter.x.iter().all(|v| v.is_finite()));

    // The counter does see allocations: the dynamic filter allocates its temporaries.
    let mut dynamic = KalmanFilter::new(ad, bd, c, w, v, None, Some(p0)).unwrap();
    let u = DVector::from_column_slice(inputs[0].as_slice());
    let y = DVector::from_column_slice(outputs[0].as_slice());
    let region = Region::new(GLOBAL);
    dynamic.predict(&u).unwrap();
    dynamic.update(&y).unwrap();
    assert!(region.change().allocations > 0);
}
