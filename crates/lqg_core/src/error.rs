//! The error type of `lqg_core`: every way an input can be malformed and every reason a
//! Riccati equation can lack a stabilising solution.

use thiserror::Error;

/// Why a Riccati equation has no stabilising solution (or why none was found).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NoSolution {
    /// An unstable (or marginal) mode is not reachable from the input: the pair (A, B) is not
    /// stabilisable (for a filter problem, the dual pair (A', C') — i.e. (C, A) is not detectable).
    #[error(
        "the pair ({a}, {b}) is not stabilisable: the mode at {re:+.6e}{im:+.6e}i is not reachable from {b}"
    )]
    NotStabilizable {
        a: &'static str,
        b: &'static str,
        re: f64,
        im: f64,
    },
    /// An unstable (or marginal) mode is invisible in the weight: (Q, A) is not detectable.
    #[error(
        "the pair ({q}, {a}) is not detectable: the mode at {re:+.6e}{im:+.6e}i does not appear in {q}"
    )]
    NotDetectable {
        q: &'static str,
        a: &'static str,
        re: f64,
        im: f64,
    },
    /// The Hamiltonian matrix has eigenvalues on (or numerically on) the imaginary axis.
    #[error(
        "the Hamiltonian matrix has an eigenvalue on the imaginary axis ({re:+.3e}{im:+.6e}i)"
    )]
    ImaginaryAxis { re: f64, im: f64 },
    /// The symplectic pencil has eigenvalues on (or numerically on) the unit circle.
    #[error(
        "the symplectic pencil has an eigenvalue on the unit circle (|lambda| = {modulus:.12})"
    )]
    UnitCircle { modulus: f64 },
    /// The iteration did not converge and no structural cause was found.
    #[error("the {method} did not converge in {iterations} iterations")]
    NotConverged {
        method: &'static str,
        iterations: usize,
    },
    /// A solution was computed but does not stabilise the closed loop.
    #[error(
        "the computed solution is not stabilising (closed-loop eigenvalue {re:+.6e}{im:+.6e}i)"
    )]
    NotStabilizing { re: f64, im: f64 },
    /// A method stopped at a step it could not take (a singular or non-finite matrix).
    #[error("the {method} broke down: {reason}")]
    Breakdown {
        method: &'static str,
        reason: &'static str,
    },
    /// A stabilising candidate that does not solve the equation to the accuracy its conditioning
    /// allows.
    #[error(
        "the {method} gives a relative residual {residual:.3e}, above the bound {bound:.3e} its \
         conditioning allows"
    )]
    ResidualTooLarge {
        method: &'static str,
        residual: f64,
        bound: f64,
    },
    /// The equation's residual cannot be evaluated accurately enough to tell a solution from a
    /// non-solution: solving with the matrix named loses more than half the digits.
    #[error(
        "no solution can be certified: {name} has componentwise condition number {condition:.3e}, \
         so the residual's own rounding error exceeds sqrt(eps)"
    )]
    Uncertifiable { name: &'static str, condition: f64 },
    /// A stabilising candidate whose residual, evaluated in double-double and refined there, is
    /// still above the bound its conditioning allows: it may be the solution rounded to float64
    /// (the equation's terms can cancel at it to below their own rounding, or its condition
    /// number exceed 1 / sqrt(eps)), but nothing certifies it.
    #[error(
        "the {method}'s solution cannot be certified: its relative residual in double-double \
         arithmetic is {residual:.3e}, above the bound {bound:.3e} its conditioning allows"
    )]
    NotCertified {
        method: &'static str,
        residual: f64,
        bound: f64,
    },
    /// A candidate whose closed loop's Lyapunov (Stein) equation comes out non-finite in
    /// floating point: the closed loop cannot be certified stable.
    #[error(
        "the {method}'s solution cannot be certified: its closed loop's Lyapunov (Stein) \
         equation has no finite solution in floating point, so its stability is not established"
    )]
    StabilityNotCertified { method: &'static str },
    /// Both methods failed without a structural cause; why each did.
    #[error("neither method found a verified solution ({first}; {second})")]
    BothFailed { first: String, second: String },
}

/// Everything that can go wrong in `lqg_core`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LqgError {
    #[error("{name} must have shape {expected}, got ({rows}, {cols})")]
    Shape {
        name: &'static str,
        expected: String,
        rows: usize,
        cols: usize,
    },
    #[error("{name} has a non-finite entry ({value}) at ({row}, {col})")]
    NonFinite {
        name: &'static str,
        row: usize,
        col: usize,
        value: f64,
    },
    #[error(
        "{name} is not symmetric: {name}[{row}, {col}] - {name}[{col}, {row}] = {difference:e}"
    )]
    NotSymmetric {
        name: &'static str,
        row: usize,
        col: usize,
        difference: f64,
    },
    #[error("{name} is not positive definite")]
    NotPositiveDefinite { name: &'static str },
    #[error("{name} is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveSemidefinite {
        name: &'static str,
        min_eigenvalue: f64,
    },
    #[error("{name} is singular to working precision")]
    Singular { name: &'static str },
    #[error("{name}: {message}")]
    InvalidArgument { name: &'static str, message: String },
    /// An exponential (or another result) too large for floating point.
    #[error("{what} overflows: {detail}")]
    Overflow { what: &'static str, detail: String },
    /// The caller's cancellation check asked to stop.
    #[error("interrupted")]
    Interrupted,
    #[error("no verified stabilising solution: {0}")]
    NoStabilizingSolution(#[from] NoSolution),
}

pub type Result<T> = std::result::Result<T, LqgError>;

/// A cancellation check, polled by every long computation of the core (each iteration of the
/// Riccati methods and their kernels, each squaring of the exponential): `true` stops it with
/// `LqgError::Interrupted`. Once it has returned `true` it should keep doing so: a computation
/// that stops polls it again on its way out (at each stage that could otherwise start a fallback).
pub type Cancel<'a> = &'a dyn Fn() -> bool;

/// The check of computations nobody can cancel.
pub const NEVER: Cancel<'static> = &|| false;

/// Defines the function `$plain` and its form `$cancellable` with one more argument
/// `$cancel: Cancel`, polled `$when`, from the one body: `$plain` is `$cancellable` never
/// cancelled.
macro_rules! cancellable {
    (
        $(#[$doc:meta])*
        $plain:ident, $cancellable:ident in $when:literal
        ($($arg:ident: $ty:ty),+; $cancel:ident) -> $out:ty $body:block
    ) => {
        $(#[$doc])*
        pub fn $plain($($arg: $ty),+) -> Result<$out> {
            $cancellable($($arg),+, $crate::error::NEVER)
        }

        #[doc = concat!("`", stringify!($plain), "`, polling `cancel` ", $when, ".")]
        #[allow(clippy::too_many_arguments)]
        pub fn $cancellable($($arg: $ty),+, $cancel: Cancel) -> Result<$out> $body
    };
}
pub(crate) use cancellable;

/// `Err(Interrupted)` if `cancel` asks to stop.
pub(crate) fn poll(cancel: Cancel) -> Result<()> {
    if cancel() {
        Err(LqgError::Interrupted)
    } else {
        Ok(())
    }
}
