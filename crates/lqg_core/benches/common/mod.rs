//! Shared by the hand-rolled benches: the paper's model and an interleaved median timer.
//!
//! No criterion: on this 2-core machine shared with concurrent compiles, what matters is that
//! the variants being compared are timed in the same run, interleaved batch by batch, and
//! summarised by the median of many batches. `std::time::Instant` + `black_box` does that.

#![allow(dead_code)]

pub mod kalman_setup;
pub mod riccati_prototypes;

use std::hint::black_box;
use std::time::Instant;

#[path = "../../tests/support/paper.rs"]
mod paper;
// Each bench compiles this module on its own and uses a part of it.
#[allow(unused_imports)]
pub use paper::{paper_filter, paper_model, paper_q, paper_r, paper_v, paper_w};

/// One benchmarked case: `step(i)` does one unit of work (the timer reports time per unit).
pub struct Case<'a> {
    pub name: String,
    pub step: Box<dyn FnMut(usize) + 'a>,
}

#[derive(Debug, Clone)]
pub struct Stats {
    pub name: String,
    pub median_ns: f64,
    pub p10_ns: f64,
    pub p90_ns: f64,
    pub per_batch: usize,
    pub batches: usize,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// Time every case in batches of `per_batch` units, round-robin (case 0 batch, case 1 batch,
/// ..., repeated `batches` times, after `warmup` untimed rounds), and report per-unit medians.
pub fn interleaved(
    cases: &mut [Case],
    per_batch: usize,
    batches: usize,
    warmup: usize,
) -> Vec<Stats> {
    let mut samples: Vec<Vec<f64>> = vec![Vec::with_capacity(batches); cases.len()];
    let mut counter = 0usize;
    for round in 0..warmup + batches {
        for (k, case) in cases.iter_mut().enumerate() {
            let start = Instant::now();
            for _ in 0..per_batch {
                (case.step)(black_box(counter));
                counter = counter.wrapping_add(1);
            }
            let elapsed = start.elapsed().as_secs_f64() * 1e9 / per_batch as f64;
            if round >= warmup {
                samples[k].push(elapsed);
            }
        }
    }
    cases
        .iter()
        .zip(samples)
        .map(|(case, mut s)| {
            s.sort_by(f64::total_cmp);
            Stats {
                name: case.name.clone(),
                median_ns: quantile(&s, 0.5),
                p10_ns: quantile(&s, 0.1),
                p90_ns: quantile(&s, 0.9),
                per_batch,
                batches,
            }
        })
        .collect()
}

pub fn human(ns: f64) -> String {
    if ns < 1e3 {
        format!("{ns:.1} ns")
    } else if ns < 1e6 {
        format!("{:.2} us", ns / 1e3)
    } else {
        format!("{:.2} ms", ns / 1e6)
    }
}

/// Print a markdown table; ratios are to the first case.
pub fn report(title: &str, stats: &[Stats]) {
    println!("\n### {title}\n");
    println!("| case | median | p10 | p90 | ratio to first | batches x units |");
    println!("|---|---|---|---|---|---|");
    let base = stats[0].median_ns;
    for s in stats {
        println!(
            "| {} | {} | {} | {} | {:.2} | {} x {} |",
            s.name,
            human(s.median_ns),
            human(s.p10_ns),
            human(s.p90_ns),
            s.median_ns / base,
            s.batches,
            s.per_batch
        );
    }
}

/// `-- --only N COUNT`: run case N COUNT times and nothing else (for callgrind / perf); true when
/// it was asked for (and has run).
pub fn run_only(cases: &mut [Case]) -> bool {
    let args: Vec<String> = std::env::args().collect();
    let Some(i) = args.iter().position(|a| a == "--only") else {
        return false;
    };
    let case: usize = args[i + 1].parse().expect("--only CASE COUNT");
    let count: usize = args[i + 2].parse().expect("--only CASE COUNT");
    for step in 0..count {
        (cases[case].step)(step);
    }
    println!("ran {} x {count}", cases[case].name);
    true
}

/// `--quick` (after `cargo bench --bench NAME --`) shrinks the run.
pub fn quick() -> bool {
    std::env::args().any(|a| a == "--quick")
}
