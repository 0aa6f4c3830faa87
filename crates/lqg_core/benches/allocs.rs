//! `cargo bench -p lqg_core --bench allocs`
//!
//! Heap allocations, counted by a counting global allocator (stats_alloc's instrumented
//! `System`, safe code): per Kalman predict + update over 1000 steps (asserting zero for the
//! fixed-size filter and for the bench's prototypes), and per call of the Riccati cases timed by
//! the `riccati` bench. Kept apart from the timing benches because the counter's atomic
//! increments slow every allocation down.

mod common;

use std::alloc::System;
use std::hint::black_box;

use lqg_core::{c2d, dlqr, lqe, lqr};
use nalgebra::DMatrix;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

use common::kalman_setup::{setup, step_prototype, Step, SEQUENCE};
use common::riccati_prototypes::{dare_block_static, paper_lqr_static, paper_static};
use common::{paper_model, paper_q, paper_r, paper_v, paper_w};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn count(f: impl FnOnce()) -> (usize, usize) {
    let region = Region::new(GLOBAL);
    f();
    let change = region.change();
    (
        change.allocations + change.reallocations,
        change.bytes_allocated,
    )
}

fn main() {
    // --- Kalman: 1000 predict + update steps.
    let s = setup();
    let (u, y) = (&s.u, &s.y);
    let mut fixed = s.fixed.clone();
    let (fixed_count, fixed_bytes) = count(|| {
        for i in 0..1000 {
            fixed.predict(black_box(&u[i % SEQUENCE]));
            assert!(fixed.update(black_box(&y[i % SEQUENCE])));
        }
    });
    let mut dynamic = s.dynamic.clone();
    let (dynamic_count, dynamic_bytes) = count(|| {
        for i in 0..1000 {
            dynamic.predict(&s.u_dyn[i % SEQUENCE]).unwrap();
            black_box(dynamic.update(&s.y_dyn[i % SEQUENCE]).unwrap());
        }
    });
    println!("### Heap allocations in 1000 Kalman predict + update steps\n");
    println!("| filter | allocations | bytes |\n|---|---|---|");
    println!("| FixedKalmanFilter::<6,3,3> | {fixed_count} | {fixed_bytes} |");
    println!("| KalmanFilter (dynamic) | {dynamic_count} | {dynamic_bytes} |");
    let prototypes: [(&str, Step); 2] = [
        ("prototype A (regrouped)", step_prototype::<false>),
        ("prototype B (expanded)", step_prototype::<true>),
    ];
    let mut proto_counts = Vec::new();
    for (name, step) in prototypes {
        let mut filter = s.fixed.clone();
        let (n, bytes) = count(|| {
            for i in 0..1000 {
                assert!(step(
                    &mut filter,
                    black_box(&u[i % SEQUENCE]),
                    black_box(&y[i % SEQUENCE])
                ));
            }
        });
        println!("| {name} | {n} | {bytes} |");
        proto_counts.push(n);
    }
    assert_eq!(fixed_count, 0, "FixedKalmanFilter allocated on the heap");
    assert!(
        proto_counts.iter().all(|&n| n == 0),
        "a prototype allocated"
    );
    assert!(
        dynamic_count > 0,
        "the counter should see the dynamic filter's allocations"
    );

    // --- Riccati cases, one call each (after one warm-up call).
    let (a, b, c) = paper_model();
    let (q, r, w, v) = (paper_q(), paper_r(), paper_w(), paper_v());
    let (ad, bd) = c2d(&a, &b, 1e-3).unwrap();
    let g = DMatrix::<f64>::identity(6, 6);
    let one = DMatrix::from_element(1, 1, 1.0);
    let mut ac = a.clone();
    ac[(0, 2)] = 1e-6;
    ac[(2, 4)] = 1e-6;
    let adc = c2d(&ac, &b, 1e-3).unwrap().0;
    type Call<'a> = Box<dyn Fn() + 'a>;
    let cases: Vec<(&str, Call)> = vec![
        (
            "lqr, paper model (6x6, 3 inputs)",
            Box::new(|| drop(black_box(lqr(&a, &b, &q, &r, None).unwrap()))),
        ),
        (
            "dlqr, paper model at 1 kHz",
            Box::new(|| drop(black_box(dlqr(&ad, &bd, &q, &r, None).unwrap()))),
        ),
        (
            "lqe, paper model (G = I)",
            Box::new(|| drop(black_box(lqe(&a, &g, &c, &w, &v, None).unwrap()))),
        ),
        (
            "lqr, weakly coupled (dense 6x6 path)",
            Box::new(|| drop(black_box(lqr(&ac, &b, &q, &r, None).unwrap()))),
        ),
        (
            "dlqr, weakly coupled (dense 6x6 path)",
            Box::new(|| drop(black_box(dlqr(&adc, &bd, &q, &r, None).unwrap()))),
        ),
        (
            "prototype: paper lqr on stack 2x2 blocks",
            Box::new(|| drop(black_box(paper_lqr_static(&a, &b, &q, &r).unwrap()))),
        ),
        (
            "prototype: paper dlqr on stack 2x2 blocks",
            Box::new(|| {
                drop(black_box(
                    paper_static(dare_block_static, &ad, &bd, &q, &r).unwrap(),
                ))
            }),
        ),
        (
            "lqr, 1x1",
            Box::new(|| drop(black_box(lqr(&one, &one, &one, &one, None).unwrap()))),
        ),
    ];
    println!("\n### Heap allocations per Riccati call\n");
    println!("| case | allocations | bytes |\n|---|---|---|");
    for (name, call) in &cases {
        call();
        let (n, bytes) = count(call);
        println!("| {name} | {n} | {bytes} |");
    }
}
