//! The cancellation check stops every Riccati method: a check that turns `true` at its k-th
//! poll, for every k up to the number of polls an uncancelled solve makes, ends the solve with
//! `LqgError::Interrupted` within a few more polls; a check that never fires gives the same
//! answer as the plain solver.

use std::cell::Cell;

use lqg_core::error::Cancel;
use lqg_core::riccati::{solve_care_cancellable, solve_dare_cancellable};
use lqg_core::{gains, LqgError, Problem, RiccatiSolution, Roles, SolveOptions};
use nalgebra::DMatrix;

/// A reproducible uniform sample in [-0.5, 0.5).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

fn random(rows: usize, cols: usize, state: &mut u64) -> DMatrix<f64> {
    DMatrix::from_fn(rows, cols, |_, _| 2.0 * lcg(state))
}

/// A dense problem (no decoupled blocks, too large for the fixed-size path).
fn dense_problem(n: usize, m: usize, seed: u64) -> [DMatrix<f64>; 4] {
    let mut state = seed;
    let a = random(n, n, &mut state) * (1.0 / (n as f64).sqrt());
    let b = random(n, m, &mut state);
    let l = random(n, n, &mut state);
    let q = &l * l.transpose() + DMatrix::identity(n, n);
    let r = DMatrix::identity(m, m);
    [a, b, q, r]
}

/// A check that counts its polls and says `true` from the `fire_at`-th on.
struct Countdown {
    polls: Cell<usize>,
    fire_at: usize,
}

impl Countdown {
    fn new(fire_at: usize) -> Self {
        Countdown {
            polls: Cell::new(0),
            fire_at,
        }
    }

    fn poll(&self) -> bool {
        self.polls.set(self.polls.get() + 1);
        self.polls.get() >= self.fire_at
    }
}

type Solve<'a> = &'a dyn Fn(Cancel) -> lqg_core::Result<RiccatiSolution>;

/// Cancelling at every poll of an uncancelled run (at least `min_polls` of them) stops the run;
/// never cancelling changes nothing.
fn check_every_poll(solve: Solve, what: &str, min_polls: usize) {
    let full = Countdown::new(usize::MAX);
    let reference = solve(&|| full.poll()).unwrap_or_else(|e| panic!("{what}: {e}"));
    let total = full.polls.get();
    assert!(total >= min_polls, "{what}: only {total} polls");
    for fire_at in 1..=total {
        let countdown = Countdown::new(fire_at);
        let result = solve(&|| countdown.poll());
        assert!(
            matches!(result, Err(LqgError::Interrupted)),
            "{what}: cancelled at poll {fire_at} of {total}: {result:?}"
        );
        // Once the check has fired, the solver stops: a poll on its way out, not a fallback.
        let after = countdown.polls.get() - fire_at;
        assert!(after <= 2, "{what}: {after} polls after the cancellation");
    }
    let never = solve(lqg_core::error::NEVER).unwrap();
    assert_eq!(never.x, reference.x, "{what}");
    assert_eq!(never.gain, reference.gain, "{what}");
}

#[test]
fn every_iteration_of_the_first_methods_and_their_refinement_can_be_cancelled() {
    let options = SolveOptions::default();
    let [a, b, q, r] = dense_problem(8, 2, 3);
    let problem = Problem {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        s: None,
        e: None,
    };
    let care = |cancel: Cancel| solve_care_cancellable(&problem, &Roles::RICCATI, &options, cancel);
    check_every_poll(&care, "CARE, matrix sign method", 10);
    let dare = |cancel: Cancel| solve_dare_cancellable(&problem, &Roles::RICCATI, &options, cancel);
    check_every_poll(&dare, "DARE, doubling", 5);
    let with_condition = SolveOptions {
        condition_estimate: true,
        ..options
    };
    let care =
        |cancel: Cancel| solve_care_cancellable(&problem, &Roles::RICCATI, &with_condition, cancel);
    check_every_poll(&care, "CARE with the condition estimate", 10);
}

/// python-control's `test_dare_g2`: the doubling breaks down at its first step and the ordered
/// Schur method solves it; its reordering and refinement can be cancelled too.
#[test]
fn the_schur_method_can_be_cancelled() {
    let m = |rows, cols, v: &[f64]| DMatrix::from_row_slice(rows, cols, v);
    let a = m(2, 2, &[-0.6, 0.0, -0.1, -0.4]);
    let b = m(2, 1, &[1.0, 2.0]);
    let q = m(2, 2, &[2.0, 1.0, 1.0, 3.0]);
    let r = m(1, 1, &[1.0]);
    let s = m(2, 1, &[1.0, 2.0]);
    let e = m(2, 2, &[2.0, 1.0, 1.0, 2.0]);
    let problem = Problem {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        s: Some(&s),
        e: Some(&e),
    };
    let options = SolveOptions::default();
    let dare = |cancel: Cancel| solve_dare_cancellable(&problem, &Roles::RICCATI, &options, cancel);
    // The doubling's first step, the Schur method's start and its Schur iteration.
    check_every_poll(&dare, "DARE, Schur method", 3);
    assert_eq!(dare(lqg_core::error::NEVER).unwrap().info.iterations, 0);
}

#[test]
fn the_gains_can_be_cancelled() {
    let [a, b, q, r] = dense_problem(8, 2, 5);
    let c = b.transpose();
    let stop: Cancel = &|| true;
    let results = [
        gains::lqr_cancellable(&a, &b, &q, &r, None, stop).err(),
        gains::dlqr_cancellable(&a, &b, &q, &r, None, stop).err(),
        gains::lqe_cancellable(&a, &b, &c, &r, &r, None, stop).err(),
        gains::dlqe_cancellable(&a, &b, &c, &r, &r, None, stop).err(),
    ];
    for (i, result) in results.into_iter().enumerate() {
        assert_eq!(result, Some(LqgError::Interrupted), "gain {i}");
    }
    let qi = DMatrix::identity(10, 10);
    for dt in [None, Some(0.01)] {
        let result = gains::lqi_cancellable(&a, &b, &c, &qi, &r, None, dt, stop);
        assert_eq!(result.err(), Some(LqgError::Interrupted), "lqi, dt {dt:?}");
    }
}
