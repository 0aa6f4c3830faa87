//! `cargo bench -p lqg_core --bench kalman [-- --quick]`
//!
//! One predict + update of the Kalman filter on the paper's model sampled at 1 kHz (ZOH; W and
//! V as in the paper, 0.1 I and 0.02 I, taken as the discrete covariances), for the fixed-size
//! `FixedKalmanFilter::<6, 3, 3>` and the dynamic `KalmanFilter`, interleaved in one run.
//! Also checks, with a counting global allocator, that the fixed filter allocates nothing in
//! 1000 predict + update steps (and counts what the dynamic one allocates).
//! Issue 2's target: <= 200 ns per predict + update, no heap allocation per step.

mod common;

use std::alloc::System;
use std::hint::black_box;

use lqg_core::{c2d, FixedKalmanFilter, KalmanFilter};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

use common::{interleaved, paper_model, paper_v, paper_w, report, Case};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

const SEQUENCE: usize = 1024;

/// A prototype for comparison (not the library's code): the same predict + Joseph-form update
/// on the filter's public fields, with the products regrouped so that no 6 x 6 x 6 product is
/// formed in the update: (I - K C) P = P - K (P C')' and
/// (I - K C) P (I - K C)' = M - (M C') K' with M = (I - K C) P; the result is then symmetrised
/// as the library does; and K = P C' S^-1 through the closed-form inverse of the 3 x 3 S.
/// Same Joseph form, fewer multiply-adds and far fewer divisions.
fn step_regrouped(
    f: &mut FixedKalmanFilter<6, 3, 3>,
    u: &SVector<f64, 3>,
    y: &SVector<f64, 3>,
) -> bool {
    f.x = f.a * f.x + f.b * u;
    f.p = f.a * f.p * f.a.transpose() + f.w;
    let pct = f.p * f.c.transpose();
    let s = f.c * pct + f.v;
    // Positive definiteness by Sylvester's criterion (leading minors; no square roots), and
    // the gain through the closed-form 3 x 3 inverse: one division instead of nalgebra's
    // Cholesky (3 square roots) and per-column triangular solves.
    let minor2 = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    if !(s[(0, 0)] > 0.0 && minor2 > 0.0 && s.determinant() > 0.0) {
        return false;
    }
    let Some(s_inv) = s.try_inverse() else {
        return false;
    };
    let k = pct * s_inv;
    f.x += k * (y - f.c * f.x);
    let m = f.p - k * pct.transpose();
    let p = m - (m * f.c.transpose()) * k.transpose() + k * (f.v * k.transpose());
    f.p = (p + p.transpose()) * 0.5;
    true
}

/// Prototype B (bench-only): as `step_regrouped`, but the Joseph form expanded,
/// (I - KC) P (I - KC)' + K V K' = P - K (PC')' - (PC') K' + (K S) K', which is the same matrix
/// for any K (so it keeps Joseph's insensitivity to errors in K) but is formed as a sum with
/// cancellation, so it does not keep the factored form's rounding-level guarantee that P stays
/// positive semidefinite.
fn step_expanded(
    f: &mut FixedKalmanFilter<6, 3, 3>,
    u: &SVector<f64, 3>,
    y: &SVector<f64, 3>,
) -> bool {
    f.x = f.a * f.x + f.b * u;
    f.p = f.a * f.p * f.a.transpose() + f.w;
    let pct = f.p * f.c.transpose();
    let s = f.c * pct + f.v;
    let minor2 = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    if !(s[(0, 0)] > 0.0 && minor2 > 0.0 && s.determinant() > 0.0) {
        return false;
    }
    let Some(s_inv) = s.try_inverse() else {
        return false;
    };
    let k = pct * s_inv;
    f.x += k * (y - f.c * f.x);
    let n = k * pct.transpose();
    let p = f.p - n - n.transpose() + (k * s) * k.transpose();
    f.p = (p + p.transpose()) * 0.5;
    true
}

fn fixed<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    SMatrix::<f64, R, C>::from_column_slice(m.as_slice())
}

/// Deterministic pseudo-random inputs and measurements (xorshift), so the optimiser cannot fold
/// the steps together.
fn signals() -> (Vec<SVector<f64, 3>>, Vec<SVector<f64, 3>>) {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let u = (0..SEQUENCE)
        .map(|_| SVector::<f64, 3>::new(next(), next(), next()) * 0.1)
        .collect();
    let y = (0..SEQUENCE)
        .map(|_| SVector::<f64, 3>::new(next(), next(), next()) * 0.1)
        .collect();
    (u, y)
}

fn main() {
    let quick = common::quick();
    let (a, b, c) = paper_model();
    let (ad, bd) = c2d(&a, &b, 1e-3).expect("c2d");
    let (w, v) = (paper_w(), paper_v());
    let p0 = DMatrix::<f64>::identity(6, 6) * 1e-2;

    let mut fixed_filter = FixedKalmanFilter::<6, 3, 3>::new(
        fixed(&ad),
        fixed(&bd),
        fixed(&c),
        fixed(&w),
        fixed(&v),
        SVector::zeros(),
        fixed(&p0),
    )
    .expect("fixed filter");
    let mut dynamic_filter = KalmanFilter::new(
        ad.clone(),
        bd.clone(),
        c.clone(),
        w.clone(),
        v.clone(),
        None,
        Some(p0.clone()),
    )
    .expect("dynamic filter");
    let (u, y) = signals();
    let u_dyn: Vec<DVector<f64>> = u
        .iter()
        .map(|v| DVector::from_column_slice(v.as_slice()))
        .collect();
    let y_dyn: Vec<DVector<f64>> = y
        .iter()
        .map(|v| DVector::from_column_slice(v.as_slice()))
        .collect();

    // --- No heap allocation per step (fixed filter), counted over 1000 steps.
    let region = Region::new(GLOBAL);
    let mut ok = true;
    for i in 0..1000 {
        fixed_filter.predict(black_box(&u[i % SEQUENCE]));
        ok &= fixed_filter.update(black_box(&y[i % SEQUENCE]));
    }
    let fixed_allocs = region.change();
    assert!(ok, "fixed filter update failed");
    let region = Region::new(GLOBAL);
    for i in 0..1000 {
        dynamic_filter.predict(&u_dyn[i % SEQUENCE]).unwrap();
        black_box(dynamic_filter.update(&y_dyn[i % SEQUENCE]).unwrap());
    }
    let dynamic_allocs = region.change();
    println!(
        "allocations in 1000 predict+update: fixed {} (bytes {}), dynamic {} (bytes {}, {:.1} per step)",
        fixed_allocs.allocations,
        fixed_allocs.bytes_allocated,
        dynamic_allocs.allocations,
        dynamic_allocs.bytes_allocated,
        dynamic_allocs.allocations as f64 / 1000.0
    );
    assert_eq!(
        fixed_allocs.allocations + fixed_allocs.reallocations,
        0,
        "FixedKalmanFilter allocated on the heap"
    );

    // --- The regrouped prototype agrees with the library's step to rounding.
    let mut lib = fixed_filter.clone();
    let mut proto = fixed_filter.clone();
    let mut worst: f64 = 0.0;
    for i in 0..1000 {
        lib.predict(&u[i % SEQUENCE]);
        lib.update(&y[i % SEQUENCE]);
        step_regrouped(&mut proto, &u[i % SEQUENCE], &y[i % SEQUENCE]);
        worst = worst
            .max((lib.p - proto.p).norm() / lib.p.norm())
            .max((lib.x - proto.x).norm() / lib.x.norm().max(1e-300));
    }
    println!("regrouped prototype vs library over 1000 steps: max relative difference of x, P {worst:.1e}");
    let mut lib = fixed_filter.clone();
    let mut expanded = fixed_filter.clone();
    let mut worst: f64 = 0.0;
    for i in 0..1000 {
        lib.predict(&u[i % SEQUENCE]);
        lib.update(&y[i % SEQUENCE]);
        step_expanded(&mut expanded, &u[i % SEQUENCE], &y[i % SEQUENCE]);
        worst = worst
            .max((lib.p - expanded.p).norm() / lib.p.norm())
            .max((lib.x - expanded.x).norm() / lib.x.norm().max(1e-300));
    }
    println!("expanded prototype B vs library over 1000 steps: max relative difference of x, P {worst:.1e}");
    let region = Region::new(GLOBAL);
    for i in 0..1000 {
        black_box(step_regrouped(
            &mut proto,
            black_box(&u[i % SEQUENCE]),
            black_box(&y[i % SEQUENCE]),
        ));
    }
    assert_eq!(region.change().allocations, 0, "prototype allocated");
    let region = Region::new(GLOBAL);
    for i in 0..1000 {
        black_box(step_expanded(
            &mut expanded,
            black_box(&u[i % SEQUENCE]),
            black_box(&y[i % SEQUENCE]),
        ));
    }
    assert_eq!(region.change().allocations, 0, "prototype B allocated");

    // --- Timing, interleaved.
    let (per_batch, batches) = if quick { (2_000, 31) } else { (10_000, 301) };
    let (uf, yf) = (&u, &y);
    let (ud, yd) = (&u_dyn, &y_dyn);
    let proto_ref = &mut proto;
    let mut proto_b = fixed_filter.clone();
    let pb = &mut proto_b;
    let mut predict_only = fixed_filter.clone();
    let mut update_only = fixed_filter.clone();
    let (po, uo) = (&mut predict_only, &mut update_only);
    let fixed_ref = &mut fixed_filter;
    let dynamic_ref = &mut dynamic_filter;
    let mut cases = vec![
        Case {
            name: "FixedKalmanFilter::<6,3,3> predict+update".into(),
            step: Box::new(move |i| {
                let k = i % SEQUENCE;
                fixed_ref.predict(black_box(&uf[k]));
                black_box(fixed_ref.update(black_box(&yf[k])));
            }),
        },
        Case {
            name: "KalmanFilter (dynamic) predict+update".into(),
            step: Box::new(move |i| {
                let k = i % SEQUENCE;
                dynamic_ref.predict(black_box(&ud[k])).unwrap();
                black_box(dynamic_ref.update(black_box(&yd[k])).unwrap());
            }),
        },
        Case {
            name: "prototype: regrouped Joseph update (bench-only code)".into(),
            step: Box::new(move |i| {
                let k = i % SEQUENCE;
                black_box(step_regrouped(
                    proto_ref,
                    black_box(&uf[k]),
                    black_box(&yf[k]),
                ));
            }),
        },
        Case {
            name: "prototype B: expanded Joseph form (bench-only code)".into(),
            step: Box::new(move |i| {
                let k = i % SEQUENCE;
                black_box(step_expanded(pb, black_box(&uf[k]), black_box(&yf[k])));
            }),
        },
        Case {
            name: "FixedKalmanFilter predict alone".into(),
            step: Box::new(move |i| {
                po.predict(black_box(&uf[i % SEQUENCE]));
            }),
        },
        Case {
            name: "FixedKalmanFilter update alone".into(),
            step: Box::new(move |i| {
                black_box(uo.update(black_box(&yf[i % SEQUENCE])));
            }),
        },
    ];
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
        "JSON {{\"bench\":\"kalman\",\"fixed_ns\":{:.2},\"dynamic_ns\":{:.2},\"prototype_ns\":{:.2},\"prototype_b_ns\":{:.2},\"fixed_allocs_per_1000\":{},\"dynamic_allocs_per_1000\":{}}}",
        stats[0].median_ns, stats[1].median_ns, stats[2].median_ns,
        stats[3].median_ns, fixed_allocs.allocations, dynamic_allocs.allocations
    );
    black_box(&fixed_filter.x);
}
