//! Stabilising solutions of the continuous (CARE) and discrete (DARE) algebraic Riccati
//! equations, with an optional cross term `S` and an optional nonsingular descriptor `E`.
//!
//! Every problem goes through the same preparation (`standard.rs`: descriptor and cross term
//! removed, the Hamiltonian balanced and scaled). The CARE is then solved by the matrix sign
//! function, the DARE by structure-preserving doubling (`methods.rs`, driven by `care.rs` and
//! `dare.rs`); both finish with Newton refinement in the scaled coordinates (`newton.rs`) and a
//! residual check in the original ones (`residual.rs`, `verify.rs`), with the ordered-Schur
//! method (`schur.rs`) as the fallback. When no stabilising solution comes out, `diagnose.rs`
//! says why. Problems and decoupled blocks of one or two states and inputs take the fixed-size
//! path (`small.rs`, `blocks.rs`), which runs the same generic code on stack matrices.
//!
//! This file holds the public types: the problem, its options and its solution.

mod accurate;
mod blocks;
mod care;
mod dare;
mod diagnose;
mod methods;
mod newton;
mod polish;
mod residual;
mod schur;
mod small;
mod solve;
mod standard;
mod verify;

pub(crate) use accurate::{dual_weights, filter_gain};
pub(crate) use care::solve_validated as solve_care_validated;
pub use care::{solve_care, solve_care_cancellable};
pub(crate) use dare::solve_validated as solve_dare_validated;
pub use dare::{solve_dare, solve_dare_cancellable};

use nalgebra::{Complex, DMatrix};

use crate::error::{LqgError, Result};
use crate::validate;

pub(crate) use diagnose::{
    accept_maximal, checked_closed_loop, condition_estimate, diagnose, or_maximal,
    unstabilizable_mode,
};
pub(crate) use newton::NewtonPolicy;
pub(crate) use residual::relative_residual;
pub(crate) use standard::{Scaled, Standard};

/// A stabilising solution with the gain it implies.
#[derive(Debug, Clone)]
pub struct RiccatiSolution {
    /// The stabilising solution X (symmetric); the maximal one with `SolveOptions::allow_marginal`.
    pub x: DMatrix<f64>,
    /// K = R^-1 (B' X E + S') for the CARE, (R + B' X B)^-1 (B' X A + S') for the DARE.
    pub gain: DMatrix<f64>,
    /// Eigenvalues of the closed loop: of the pencil (A - B K, E).
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    pub info: SolveInfo,
}

/// How well the equation is solved, for callers who ask.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveInfo {
    /// ||residual||_F / (sum of the Frobenius norms of the equation's terms).
    pub relative_residual: f64,
    /// Estimate of the relative condition number of X (Byers' estimate with the Lyapunov or
    /// Stein operator's inverse measured at the identity); `None` unless requested. The
    /// fixed-size path computes it too (the operator's inverse through its Kronecker form).
    pub condition_estimate: Option<f64>,
    /// Sign-function or doubling iterations.
    pub iterations: usize,
    /// Newton refinement steps taken.
    pub refinement_steps: usize,
}

/// Options of a solve.
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveOptions {
    /// Also estimate the condition number (one more Lyapunov / Stein solve).
    pub condition_estimate: bool,
    /// When the Hamiltonian (CARE) or symplectic pencil (DARE) has eigenvalues on the imaginary
    /// axis (unit circle), so that no stabilising solution exists, return the maximal solution
    /// instead of an error, if one exists: the limit of the stabilising solutions, whose closed
    /// loop has its eigenvalues in the closed left half-plane (closed unit disc). Computed by
    /// Newton's method from a stabilising start, which converges to it linearly (rate 1/2) in this
    /// case (Guo and Lancaster 1998). Off by default: a controller designed from such a solution
    /// is not asymptotically stable.
    pub allow_marginal: bool,
}

/// The names the caller gave the matrices, for messages.
#[derive(Debug, Clone, Copy)]
pub struct Roles {
    pub a: &'static str,
    pub b: &'static str,
    pub q: &'static str,
    pub r: &'static str,
    pub s: &'static str,
    pub e: &'static str,
}

impl Roles {
    pub const RICCATI: Roles = Roles {
        a: "A",
        b: "B",
        q: "Q",
        r: "R",
        s: "S",
        e: "E",
    };
    pub const REGULATOR: Roles = Roles {
        s: "N",
        ..Roles::RICCATI
    };
}

/// Borrowed, unvalidated data of a Riccati problem.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    pub a: &'a DMatrix<f64>,
    pub b: &'a DMatrix<f64>,
    pub q: &'a DMatrix<f64>,
    pub r: &'a DMatrix<f64>,
    pub s: Option<&'a DMatrix<f64>>,
    pub e: Option<&'a DMatrix<f64>>,
}

impl Problem<'_> {
    /// Shapes, finiteness, symmetry of Q and R, R nonsingular; neither Q nor R need be definite
    /// here (SciPy's `solve_*_are` and MATLAB's `icare` / `idare` accept any symmetric Q and
    /// any symmetric nonsingular R; `lqr` and the estimators check definiteness separately).
    pub fn validate(&self, roles: &Roles) -> Result<(usize, usize)> {
        self.validate_with(roles, false)
    }

    /// As `validate`, also accepting a singular positive semidefinite R (the DARE only needs
    /// R + B'XB to be nonsingular).
    pub fn validate_with(&self, roles: &Roles, semidefinite_r: bool) -> Result<(usize, usize)> {
        let n = validate::square(roles.a, self.a)?;
        let m = validate::with_rows(roles.b, self.b, n)?;
        validate::symmetric(roles.q, self.q, n)?;
        let nonsingular = validate::nonsingular_symmetric(roles.r, self.r, m);
        match nonsingular {
            Err(LqgError::Singular { .. }) if semidefinite_r => {
                validate::positive_semidefinite(roles.r, self.r, m)?;
            }
            other => other?,
        }
        if let Some(s) = self.s {
            validate::shape(roles.s, s, n, m)?;
        }
        if let Some(e) = self.e {
            validate::shape(roles.e, e, n, n)?;
        }
        Ok((n, m))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Time {
    Continuous,
    Discrete,
}

impl Time {
    /// Whether a closed-loop eigenvalue is strictly stable.
    pub fn stable(self, lambda: &Complex<f64>) -> bool {
        match self {
            Time::Continuous => lambda.re < 0.0,
            Time::Discrete => lambda.norm() < 1.0,
        }
    }
}
