//! Every tolerance and iteration bound of the Riccati solvers and their kernels, for the dynamic
//! solvers and the fixed-size fast path alike: the iterations' stopping tests, the rank and
//! boundary tests of the diagnosis, and the acceptance bounds of the verification.

// ---- Iterations ----------------------------------------------------------------------------

/// Sign-function (and Roberts' Lyapunov) iterations at the most.
pub const MAX_SIGN_ITERATIONS: usize = 100;
/// Determinant scaling stops once a step changes the iterate by less than this (relative, 1-norm):
/// near convergence it only disturbs the quadratic rate.
pub const SIGN_STOP_SCALING: f64 = 1e-2;
/// The sign iteration has converged at this relative change...
pub const SIGN_CONVERGED: f64 = 1e-13;
/// ...or stagnates below this one while the change no longer halves (the rounding level the
/// Hamiltonian's conditioning allows; Newton's refinement of the Riccati solution takes it from
/// there).
pub const SIGN_STAGNATION: f64 = 1e-7;
/// The same stagnation test for Roberts' Lyapunov iteration (its answer is used as it is).
pub const LYAPUNOV_STAGNATION: f64 = 1e-10;
/// Smith's doubling for the Stein equation: at most this many squarings, and converged when an
/// increment is below `STEIN_CONVERGED` of the sum.
pub const MAX_STEIN_DOUBLINGS: usize = 64;
pub const STEIN_CONVERGED: f64 = 1e-16;
/// SDA-1 doubling steps at the most, and its relative-change test.
pub const MAX_DOUBLING_STEPS: usize = 100;
pub const DOUBLING_CONVERGED: f64 = 1e-14;
/// The least-squares stable subspace is refused when a diagonal entry of its triangular factor is
/// below `SUBSPACE_RANK * n * eps` of the largest (no graph of a matrix).
pub const SUBSPACE_RANK: f64 = 1e3;
/// Deflation tolerances of the Schur iteration for eigenvalues, tried in turn (nalgebra's can
/// stall when asked to deflate at the rounding level itself).
pub const SCHUR_DEFLATION: [f64; 3] = [8.0 * f64::EPSILON, 1e-14, 1e-12];
/// Balancing sweeps at the most, and the share by which a move must shrink the pair's norm (as
/// LAPACK's gebal: only moves that shrink it by 5 %, which guarantees termination).
pub const BALANCING_SWEEPS: usize = 40;
pub const BALANCING_GAIN: f64 = 0.95;
/// The DARE's regularised retry replaces Q by Q + delta I with delta this much of the data's size.
pub const DOUBLING_REGULARISATION: f64 = 1e-6;

// ---- Diagnosis -------------------------------------------------------------------------------

/// The PBH test calls a pair rank deficient below this ratio of smallest to largest singular value.
pub const RANK_TOLERANCE: f64 = 1e-9;
/// Open-loop eigenvalues this close (relative) to the stability boundary count as on it.
pub const OPEN_LOOP_BOUNDARY: f64 = 1e-9;
/// The QR algorithm's eigenvalues of M are exact for a matrix within a small multiple of
/// n eps ||M|| of M: an eigenvalue closer than `EIGENVALUE_ROUNDING * n * eps * ||M||_F` to the
/// stability boundary may lie on it (an undetectable or unreachable mode at 0 of a matrix with
/// entries of 1e6 comes out anywhere within about 1e-9 of the axis, and a closed loop that keeps
/// it, with a gain of 1e11, within 1e-4). The relative margins above and below add to it.
pub const EIGENVALUE_ROUNDING: f64 = 100.0;

/// `EIGENVALUE_ROUNDING * n * eps * norm`.
pub fn eigenvalue_rounding(n: usize, norm: f64) -> f64 {
    EIGENVALUE_ROUNDING * n as f64 * f64::EPSILON * norm
}
/// Hamiltonian eigenvalues count as imaginary within this relative distance (a defective pair on
/// the axis moves by sqrt(eps))...
pub const HAMILTONIAN_AXIS: f64 = 1e-7;
/// ...with a floor at this multiple of the Hamiltonian's 1-norm (its rounding level).
pub const HAMILTONIAN_AXIS_FLOOR: f64 = 1e-13;
/// Symplectic eigenvalues count as on the unit circle within this distance of modulus 1.
pub const UNIT_CIRCLE: f64 = 1e-8;
/// A maximal (marginal) solution's closed loop may reach this far (relative) past the boundary:
/// Newton's linear convergence to it leaves that much.
pub const MARGINAL_CLOSED_LOOP: f64 = 1e-6;

// ---- Verification ----------------------------------------------------------------------------

/// A product whose absolute-value product |A| |B| is more than this many times larger (in norm)
/// cancels: its float64 value loses digits, and the estimators' weights G W G' and G N are
/// formed in double-double instead (`riccati/accurate.rs`).
pub const CANCELLATION: f64 = 4.0;
/// Relative residuals up to `CHEAP_FACTOR * n * eps` are accepted without a condition estimate.
pub const CHEAP_FACTOR: f64 = 64.0;
/// Above `POLISH_FACTOR * n * eps` a candidate is first refined on the original equation
/// (`polish.rs`), which the methods' refinement in the scaled standard coordinates cannot
/// replace when the cross term or the descriptor was removed inexactly.
pub const POLISH_FACTOR: f64 = 4.0;
/// Above that, up to `CONDITION_FACTOR * n * eps * kappa` (kappa: Byers' estimate of X's
/// relative condition number)...
pub const CONDITION_FACTOR: f64 = 64.0;
/// ...and never above sqrt(eps): a solution with fewer than half the digits right is refused.
pub fn residual_ceiling() -> f64 {
    f64::EPSILON.sqrt()
}
/// Closed-loop eigenvalues this close (relative) to the stability boundary are checked for a
/// structural cause there (see `verify.rs`).
pub const BOUNDARY_MARGIN: f64 = 1e-6;
