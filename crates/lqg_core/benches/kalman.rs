//! `cargo bench -p lqg_core --bench kalman [-- --quick]`
//!
//! One predict + update of the Kalman filter on the paper's model sampled at 1 kHz (ZOH; W and
//! V as in the paper, 0.1 I and 0.02 I, taken as the discrete covariances), for the fixed-size
//! `FixedKalmanFilter::<6, 3, 3>`, the dynamic `KalmanFilter` and two bench-only prototypes of
//! a faster step, interleaved in one run. Target: <= 200 ns per predict + update.
//!
//! No counting allocator here: it would slow the allocating (dynamic) filter. Allocations are
//! counted by `cargo bench -p lqg_core --bench allocs` and `cargo test --test no_alloc`.

mod common;

use std::hint::black_box;

use common::kalman_setup::{setup, step_prototype, SEQUENCE};
use common::{interleaved, report, Case};
use lqg_core::FixedKalmanFilter;
use nalgebra::SVector;

/// The case of prototype A (`EXPANDED = false`) or B stepping `f` through the signals.
fn prototype_case<'a, const EXPANDED: bool>(
    name: &str,
    f: &'a mut FixedKalmanFilter<6, 3, 3>,
    u: &'a [SVector<f64, 3>],
    y: &'a [SVector<f64, 3>],
) -> Case<'a> {
    Case {
        name: format!("{name} (bench-only code)"),
        step: Box::new(move |i| {
            let k = i % SEQUENCE;
            black_box(step_prototype::<EXPANDED>(
                f,
                black_box(&u[k]),
                black_box(&y[k]),
            ));
        }),
    }
}

fn main() {
    let quick = common::quick();
    let s = setup();
    let (u, y, u_dyn, y_dyn) = (&s.u, &s.y, &s.u_dyn, &s.y_dyn);

    // The prototypes agree with the library's step to rounding.
    for (name, step) in [
        (
            "regrouped prototype A",
            step_prototype::<false> as common::kalman_setup::Step,
        ),
        ("expanded prototype B", step_prototype::<true>),
    ] {
        let mut lib = s.fixed.clone();
        let mut proto = s.fixed.clone();
        let mut worst: f64 = 0.0;
        for i in 0..1000 {
            lib.predict(&u[i % SEQUENCE]);
            lib.update(&y[i % SEQUENCE]);
            step(&mut proto, &u[i % SEQUENCE], &y[i % SEQUENCE]);
            worst = worst
                .max((lib.p - proto.p).norm() / lib.p.norm())
                .max((lib.x - proto.x).norm() / lib.x.norm().max(1e-300));
        }
        println!("{name} vs library over 1000 steps: max relative difference of x, P {worst:.1e}");
    }

    let (per_batch, batches) = if quick { (2_000, 31) } else { (10_000, 301) };
    let mut fixed_filter = s.fixed.clone();
    let mut dynamic_filter = s.dynamic.clone();
    let mut proto_a = s.fixed.clone();
    let mut proto_b = s.fixed.clone();
    let mut predict_only = s.fixed.clone();
    let mut update_only = s.fixed.clone();
    let (f, d, pa, pb, po, uo) = (
        &mut fixed_filter,
        &mut dynamic_filter,
        &mut proto_a,
        &mut proto_b,
        &mut predict_only,
        &mut update_only,
    );
    let mut cases = vec![
        Case {
            name: "FixedKalmanFilter::<6,3,3> predict+update".into(),
            step: Box::new(move |i| {
                let k = i % SEQUENCE;
                f.predict(black_box(&u[k]));
                black_box(f.update(black_box(&y[k])));
            }),
        },
        Case {
            name: "KalmanFilter (dynamic) predict+update".into(),
            step: Box::new(move |i| {
                let k = i % SEQUENCE;
                d.predict(black_box(&u_dyn[k])).unwrap();
                black_box(d.update(black_box(&y_dyn[k])).unwrap());
            }),
        },
        prototype_case::<false>("prototype A: regrouped Joseph update", pa, u, y),
        prototype_case::<true>("prototype B: expanded Joseph form", pb, u, y),
        Case {
            name: "FixedKalmanFilter predict alone".into(),
            step: Box::new(move |i| {
                po.predict(black_box(&u[i % SEQUENCE]));
            }),
        },
        Case {
            name: "FixedKalmanFilter update alone".into(),
            step: Box::new(move |i| {
                black_box(uo.update(black_box(&y[i % SEQUENCE])));
            }),
        },
    ];
    if common::run_only(&mut cases) {
        return;
    }
    let stats = interleaved(&mut cases, per_batch, batches, 3);
    drop(cases);
    report(
        "Kalman predict + update, paper model at 1 kHz (6 states, 3 inputs, 3 outputs)",
        &stats,
    );
    println!(
        "\nfixed: {:.1} ns per predict+update (target <= 200 ns: {}); dynamic / fixed = {:.2}",
        stats[0].median_ns,
        if stats[0].median_ns <= 200.0 {
            "met"
        } else {
            "NOT met"
        },
        stats[1].median_ns / stats[0].median_ns
    );
    println!(
        "JSON {{\"bench\":\"kalman\",\"fixed_ns\":{:.2},\"dynamic_ns\":{:.2},\"prototype_a_ns\":{:.2},\"prototype_b_ns\":{:.2}}}",
        stats[0].median_ns, stats[1].median_ns, stats[2].median_ns, stats[3].median_ns
    );
    black_box(&fixed_filter.x);
}
