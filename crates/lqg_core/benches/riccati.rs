//! `cargo bench -p lqg_core --bench riccati [-- --quick]`
//!
//! Rust-side time of `lqr`, `dlqr` and `lqe` on the paper's model (and of a trivial 1 x 1
//! `lqr`), interleaved in one run, to separate the solver's time from the Python binding's.
//! Also the dense 6 x 6 path: the paper's model with a 1e-6 coupling between the joints, which
//! keeps the block splitter from decoupling it. (The model under an orthogonal change of
//! coordinates, the natural dense case, is badly conditioned after balancing: the bench prints
//! its accuracy instead of timing it.) The paper's blocks and the 1 x 1 case run on the
//! fixed-size path (`riccati/small.rs`).

mod common;

use std::hint::black_box;

use lqg_core::{c2d, dlqr, lqe, lqr};
use nalgebra::DMatrix;

use common::riccati_prototypes::{dare_block_static, paper_lqr_static, paper_static};
use common::{interleaved, paper_model, paper_q, paper_r, paper_v, paper_w, report, Case};

/// A fixed orthogonal matrix (QR of a deterministic pseudo-random matrix).
fn rotation(n: usize) -> DMatrix<f64> {
    let mut state: u64 = 12345;
    let m = DMatrix::from_fn(n, n, |_, _| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    });
    m.qr().q()
}

fn main() {
    let quick = common::quick();
    let (a, b, c) = paper_model();
    let (q, r, w, v) = (paper_q(), paper_r(), paper_w(), paper_v());
    let (ad, bd) = c2d(&a, &b, 1e-3).expect("c2d");
    let g = DMatrix::<f64>::identity(6, 6);
    let one = DMatrix::from_element(1, 1, 1.0);
    // Dense (coupled) version: x = T z.
    let t = rotation(6);
    let (at, bt, qt) = (
        t.transpose() * &a * &t,
        t.transpose() * &b,
        t.transpose() * &q * &t,
    );
    let qt = (&qt + qt.transpose()) * 0.5;

    let k = lqr(&a, &b, &q, &r, None).unwrap();
    println!(
        "lqr paper: iterations {}, refinement {}, rel. residual {:.2e}",
        k.info.iterations, k.info.refinement_steps, k.info.relative_residual
    );
    let kd = dlqr(&ad, &bd, &q, &r, None).unwrap();
    println!(
        "dlqr paper: iterations {}, refinement {}, rel. residual {:.2e}",
        kd.info.iterations, kd.info.refinement_steps, kd.info.relative_residual
    );
    match lqr(&at, &bt, &qt, &r, None) {
        Ok(kt) => println!(
            "lqr rotated: iterations {}, refinement {}, rel. residual {:.2e}, |K T' - K| / |K| = {:.2e}",
            kt.info.iterations,
            kt.info.refinement_steps,
            kt.info.relative_residual,
            (&kt.gain * t.transpose() - &k.gain).norm() / k.gain.norm()
        ),
        Err(e) => println!("lqr rotated (x = T z, T orthogonal): FAILS: {e}"),
    }
    let (ks, xs) = paper_lqr_static(&a, &b, &q, &r).expect("static prototype");
    println!(
        "static-block prototype vs lqg_core::lqr: |K - K_lib| / |K_lib| = {:.1e}, |X - X_lib| / |X_lib| = {:.1e}",
        (&ks - &k.gain).norm() / k.gain.norm(),
        (&xs - &k.solution).norm() / k.solution.norm()
    );
    let (kds, xds) = paper_static(dare_block_static, &ad, &bd, &q, &r).expect("static DARE");
    println!(
        "static-block DARE prototype vs lqg_core::dlqr: |K - K_lib| / |K_lib| = {:.1e}, |X - X_lib| / |X_lib| = {:.1e}",
        (&kds - &kd.gain).norm() / kd.gain.norm(),
        (&xds - &kd.solution).norm() / kd.solution.norm()
    );
    let mut ac = a.clone();
    ac[(0, 2)] = 1e-6;
    ac[(2, 4)] = 1e-6;
    let kc = lqr(&ac, &b, &q, &r, None).unwrap();
    println!(
        "lqr weakly coupled (dense): iterations {}, refinement {}, rel. residual {:.2e}",
        kc.info.iterations, kc.info.refinement_steps, kc.info.relative_residual
    );
    let kdc = dlqr(&c2d(&ac, &b, 1e-3).unwrap().0, &bd, &q, &r, None).unwrap();
    println!(
        "dlqr weakly coupled (dense): iterations {}, refinement {}, rel. residual {:.2e}",
        kdc.info.iterations, kdc.info.refinement_steps, kdc.info.relative_residual
    );
    let adc = c2d(&ac, &b, 1e-3).unwrap().0;

    // `-- --only N COUNT`: run case N COUNT times and nothing else (for callgrind / perf).
    let args: Vec<String> = std::env::args().collect();
    let only = args.iter().position(|a| a == "--only").map(|i| {
        let case: usize = args[i + 1].parse().expect("--only CASE COUNT");
        let count: usize = args[i + 2].parse().expect("--only CASE COUNT");
        (case, count)
    });
    let (per_batch, batches) = if quick { (20, 15) } else { (100, 101) };
    let mut cases = vec![
        Case {
            name: "lqr, paper model (6x6, 3 inputs)".into(),
            step: Box::new(|_| {
                black_box(lqr(black_box(&a), &b, &q, &r, None).unwrap());
            }),
        },
        Case {
            name: "dlqr, paper model at 1 kHz".into(),
            step: Box::new(|_| {
                black_box(dlqr(black_box(&ad), &bd, &q, &r, None).unwrap());
            }),
        },
        Case {
            name: "lqe, paper model (G = I)".into(),
            step: Box::new(|_| {
                black_box(lqe(black_box(&a), &g, &c, &w, &v, None).unwrap());
            }),
        },
        Case {
            name: "lqr, weakly coupled (dense 6x6 path)".into(),
            step: Box::new(|_| {
                black_box(lqr(black_box(&ac), &b, &q, &r, None).unwrap());
            }),
        },
        Case {
            name: "dlqr, weakly coupled (dense 6x6 path)".into(),
            step: Box::new(|_| {
                black_box(dlqr(black_box(&adc), &bd, &q, &r, None).unwrap());
            }),
        },
        Case {
            name: "prototype: paper lqr on stack 2x2 blocks (bench-only code)".into(),
            step: Box::new(|_| {
                black_box(paper_lqr_static(black_box(&a), &b, &q, &r).unwrap());
            }),
        },
        Case {
            name: "prototype: paper dlqr on stack 2x2 blocks (bench-only code)".into(),
            step: Box::new(|_| {
                black_box(paper_static(dare_block_static, black_box(&ad), &bd, &q, &r).unwrap());
            }),
        },
        Case {
            name: "lqr, 1x1".into(),
            step: Box::new(|_| {
                black_box(lqr(black_box(&one), &one, &one, &one, None).unwrap());
            }),
        },
    ];
    if let Some((case, count)) = only {
        for i in 0..count {
            (cases[case].step)(i);
        }
        println!("ran {} x {count}", cases[case].name);
        return;
    }
    let stats = interleaved(&mut cases, per_batch, batches, 2);
    drop(cases);
    report("Rust time per call (lqg_core), paper model", &stats);
    let fields: Vec<String> = stats
        .iter()
        .map(|s| format!("\"{}\":{:.1}", s.name, s.median_ns))
        .collect();
    println!(
        "JSON {{\"bench\":\"riccati\",\"median_ns\":{{{}}}}}",
        fields.join(",")
    );
}
