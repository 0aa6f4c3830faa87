//! Stabilising solutions of the continuous (CARE) and discrete (DARE) algebraic Riccati
//! equations, with an optional cross term `S` and an optional nonsingular descriptor `E`.
//!
//! Every problem goes through the same preparation, kept here: the descriptor is removed
//! (`Y = E' X E` solves the standard equation for `E^-1 A`, `E^-1 B`), the cross term is removed
//! (`A - B R^-1 S'`, `Q - S R^-1 S'`), and the state is scaled by powers of two chosen to balance
//! the Hamiltonian (a symplectic diagonal similarity, exact in floating point), then `X` by a
//! scalar so that the quadratic and constant terms have equal norms. The CARE is then solved by
//! the matrix sign function (`care.rs`), the DARE by structure-preserving doubling (`dare.rs`);
//! both finish with Newton refinement in the scaled coordinates and a residual check in the
//! original ones. When no stabilising solution comes out, `diagnose` says why.

mod blocks;
mod care;
mod dare;
mod polish;
mod schur;
mod small;
mod verify;

pub use care::solve_care;
pub(crate) use care::solve_validated as solve_care_validated;
pub use dare::solve_dare;
pub(crate) use dare::solve_validated as solve_dare_validated;

use nalgebra::{Complex, DMatrix, DVector};

use crate::error::{LqgError, NoSolution, Result};
use crate::linalg;
use crate::validate;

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
    /// Stein operator's inverse measured at the identity); `None` unless requested.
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

/// How a Newton iteration on a Riccati equation proceeds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonPolicy {
    pub max_steps: usize,
    /// 0: refinement, stop at (and reject) the first step that does not reduce the residual.
    /// k > 0: convergence, take every step, keep the iterate of least residual, stop after k
    /// steps without a new least.
    pub patience: usize,
}

impl NewtonPolicy {
    /// Refinement of a solution that is already close (quadratic convergence).
    pub const REFINE: NewtonPolicy = NewtonPolicy {
        max_steps: 8,
        patience: 0,
    };
    /// From a stabilising start to the maximal solution (linear convergence when marginal).
    pub const CONVERGE: NewtonPolicy = NewtonPolicy {
        max_steps: 200,
        patience: 6,
    };
}

/// Newton's method on a Riccati equation, shared by the CARE (Lyapunov steps) and the DARE
/// (Stein steps): `evaluate(z)` gives the residual and what the step needs (the gain), `step`
/// the correction, `scale(z)` the size of the equation's terms at z. Returns the steps that led to
/// the iterate left in `z`.
pub(crate) fn newton<T>(
    z: &mut DMatrix<f64>,
    policy: NewtonPolicy,
    evaluate: impl Fn(&DMatrix<f64>) -> Option<(DMatrix<f64>, T)>,
    scale: impl Fn(&DMatrix<f64>) -> f64,
    step: impl Fn(&DMatrix<f64>, &DMatrix<f64>, &T) -> Option<DMatrix<f64>>,
) -> usize {
    let Some((mut res, mut extra)) = evaluate(z) else {
        return 0;
    };
    let mut res_norm = res.norm();
    let mut current = z.clone();
    let mut best_norm = res_norm;
    let mut stale = 0;
    let mut steps = 0;
    // Steps that led to the iterate returned (later ones without improvement are discarded).
    let mut best_steps = 0;
    for _ in 0..policy.max_steps {
        if res_norm <= f64::EPSILON * scale(&current) {
            break;
        }
        let Some(delta) = step(&current, &res, &extra) else {
            break;
        };
        let candidate = &current + delta;
        let Some((candidate_res, candidate_extra)) = evaluate(&candidate) else {
            break;
        };
        let candidate_norm = candidate_res.norm();
        if candidate_norm.is_nan() || (policy.patience == 0 && candidate_norm >= res_norm) {
            break;
        }
        current = candidate;
        res = candidate_res;
        extra = candidate_extra;
        res_norm = candidate_norm;
        steps += 1;
        if res_norm < best_norm {
            best_norm = res_norm;
            z.copy_from(&current);
            best_steps = steps;
            stale = 0;
        } else {
            stale += 1;
            if stale >= policy.patience {
                break;
            }
        }
    }
    best_steps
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

#[cfg(test)]
mod tests {
    use super::balancing_factor;

    #[test]
    fn balancing_factor_matches_log2_round_exp2() {
        let mut ratio = 1e-310_f64;
        let mut state: u64 = 7;
        while ratio < 1e305 {
            for candidate in [ratio, ratio.next_up(), ratio.next_down()] {
                let expected = (0.5 * candidate.log2()).round();
                let (exponent, factor) = balancing_factor(candidate).unwrap();
                assert_eq!(exponent as f64, expected, "ratio {candidate:e}");
                assert_eq!(factor, expected.exp2(), "ratio {candidate:e}");
            }
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ratio *= 1.0 + (state >> 11) as f64 / (1u64 << 53) as f64;
        }
        for k in -1074..1024 {
            let candidate = (k as f64).exp2();
            let expected = (0.5 * candidate.log2()).round();
            assert_eq!(balancing_factor(candidate).unwrap().0 as f64, expected);
        }
        for bad in [0.0, f64::INFINITY, f64::NAN, -1.0] {
            assert!(balancing_factor(bad).is_none());
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Time {
    Continuous,
    Discrete,
}

/// The problem without descriptor and cross term: A, B are `E^-1 A - E^-1 B R^-1 S'` and
/// `E^-1 B`, Q is `Q - S R^-1 S'`; the solution Y of this problem gives X = E^-T Y E^-1.
pub(crate) struct Standard {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub r_inverse: DMatrix<f64>,
    /// R^-1 S', added to the gain of the standard problem.
    pub cross_gain: Option<DMatrix<f64>>,
    pub e_inverse: Option<DMatrix<f64>>,
}

impl Standard {
    pub fn new(p: &Problem, roles: &Roles) -> Result<Self> {
        let e_inverse = match p.e {
            Some(e) => Some(
                linalg::inverse_and_log_det(e, false)
                    .ok_or(LqgError::Singular { name: roles.e })?
                    .0,
            ),
            None => None,
        };
        let (mut a, b) = match &e_inverse {
            Some(ei) => (ei * p.a, ei * p.b),
            None => (p.a.clone(), p.b.clone()),
        };
        // R may be indefinite (but nonsingular) in the Riccati equations themselves.
        let r_inverse = match p.r.clone().cholesky() {
            Some(chol) => chol.inverse(),
            None => {
                linalg::inverse_and_log_det(p.r, false)
                    .ok_or(LqgError::Singular { name: roles.r })?
                    .0
            }
        };
        let mut q = p.q.clone();
        let cross_gain = p.s.map(|s| {
            let k = &r_inverse * s.transpose();
            a -= &b * &k;
            q -= s * &k;
            k
        });
        linalg::symmetrize(&mut q);
        Ok(Standard {
            a,
            b,
            q,
            r: p.r.clone(),
            r_inverse,
            cross_gain,
            e_inverse,
        })
    }

    pub fn g(&self) -> DMatrix<f64> {
        let mut g = &self.b * &self.r_inverse * self.b.transpose();
        linalg::symmetrize(&mut g);
        g
    }

    /// The gain of the standard problem from its solution Y (the closed loop is A - B K there).
    pub fn standard_gain(
        &self,
        time: Time,
        y: &DMatrix<f64>,
        roles: &Roles,
    ) -> Result<DMatrix<f64>> {
        let by = self.b.transpose() * y;
        let k = match time {
            Time::Continuous => &self.r_inverse * by,
            Time::Discrete => {
                let mut denominator = &self.r + &by * &self.b;
                linalg::symmetrize(&mut denominator);
                let Some(k) = linalg::solve_symmetric(&denominator, &(by * &self.a)) else {
                    let fallback = NoSolution::Breakdown {
                        method: "gain computation",
                        reason: "R + B'XB is singular",
                    };
                    return Err(diagnose(time, self, roles, fallback));
                };
                k
            }
        };
        Ok(k)
    }

    /// The gain of the original problem: the standard gain plus R^-1 S'.
    pub fn original_gain(&self, k_standard: &DMatrix<f64>) -> DMatrix<f64> {
        match &self.cross_gain {
            Some(cross) => k_standard + cross,
            None => k_standard.clone(),
        }
    }

    /// X = E^-T Y E^-1.
    pub fn original_solution(&self, y: DMatrix<f64>) -> DMatrix<f64> {
        let mut x = match &self.e_inverse {
            Some(ei) => ei.transpose() * y * ei,
            None => y,
        };
        linalg::symmetrize(&mut x);
        x
    }
}

/// The standard problem scaled for the iteration: A^ = D^-1 A D, B^ = D^-1 B, Q^ = D Q D / alpha,
/// R^ = R / alpha, whose solution Z gives Y = alpha D^-1 Z D^-1.
#[derive(Clone)]
pub(crate) struct Scaled {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub d: DVector<f64>,
    pub alpha: f64,
}

impl Scaled {
    pub fn new(std: &Standard) -> Self {
        let g = std.g();
        let d = balance(&std.a, &g, &std.q);
        let n = d.len();
        let a = DMatrix::from_fn(n, n, |i, j| std.a[(i, j)] * d[j] / d[i]);
        let b = DMatrix::from_fn(n, std.b.ncols(), |i, j| std.b[(i, j)] / d[i]);
        let q = DMatrix::from_fn(n, n, |i, j| std.q[(i, j)] * d[i] * d[j]);
        let g = DMatrix::from_fn(n, n, |i, j| g[(i, j)] / (d[i] * d[j]));
        let (q_norm, g_norm) = (q.norm(), g.norm());
        let alpha = if q_norm > 0.0 && g_norm > 0.0 {
            (q_norm / g_norm).sqrt()
        } else {
            1.0
        };
        Scaled {
            a,
            b,
            q: q / alpha,
            r: &std.r / alpha,
            g: g * alpha,
            d,
            alpha,
        }
    }

    pub fn unscale(&self, z: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.d.len();
        DMatrix::from_fn(n, n, |i, j| {
            self.alpha * z[(i, j)] / (self.d[i] * self.d[j])
        })
    }
}

/// Powers of two d_i such that the symplectic similarity diag(D^-1, D) balances the rows and
/// columns of the Hamiltonian [[A, -G], [-Q, -A']] (paired indices i and n + i scale together).
fn balance(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> DVector<f64> {
    let n = a.nrows();
    let mut d = DVector::from_element(n, 1.0);
    for _sweep in 0..40 {
        let mut changed = false;
        for i in 0..n {
            // Terms that scale with d_i (up), with 1 / d_i (down), and the diagonal entries of
            // Q and G, which scale with d_i^2 and 1 / d_i^2.
            let (mut up, mut down) = (0.0, 0.0);
            for k in 0..n {
                if k != i {
                    up += a[(k, i)].abs() * d[i] / d[k] + q[(i, k)].abs() * d[i] * d[k];
                    down += a[(i, k)].abs() * d[k] / d[i] + g[(i, k)].abs() / (d[i] * d[k]);
                }
            }
            let up2 = q[(i, i)].abs() * d[i] * d[i];
            let down2 = g[(i, i)].abs() / (d[i] * d[i]);
            let (grow, shrink) = (up + up2, down + down2);
            if grow == 0.0 || shrink == 0.0 || !(grow.is_finite() && shrink.is_finite()) {
                continue;
            }
            let Some((exponent, f)) = balancing_factor(shrink / grow) else {
                continue;
            };
            let norm_after = up * f + up2 * f * f + down / f + down2 / (f * f);
            // As LAPACK's gebal: move only when it shrinks the pair's norm by 5 %, which
            // guarantees termination.
            if exponent != 0 && norm_after < 0.95 * (grow + shrink) {
                d[i] *= f;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    d
}

/// The balancing step's exponent `round(0.5 * log2(ratio))` (halves rounded away from zero) and
/// `2^exponent`, from the binary exponent of `ratio` by integer arithmetic (exact, and without
/// the cost of `log2` and `exp2`); `None` for a zero, infinite or NaN ratio (no move).
pub(crate) fn balancing_factor(ratio: f64) -> Option<(i32, f64)> {
    if !(ratio > 0.0 && ratio.is_finite()) {
        return None;
    }
    let (bits, bias) = if ratio >= f64::MIN_POSITIVE {
        (ratio.to_bits(), 0)
    } else {
        ((ratio * 2f64.powi(64)).to_bits(), -64)
    };
    // floor(log2(ratio)), and whether ratio is a power of two.
    let floor_log2 = ((bits >> 52) & 0x7ff) as i32 - 1023 + bias;
    let power_of_two = bits & ((1u64 << 52) - 1) == 0;
    // 0.5 log2(ratio) lies in [floor_log2 / 2, (floor_log2 + 1) / 2).
    let exponent = if floor_log2 % 2 == 0 {
        floor_log2 / 2
    } else {
        let upper = (floor_log2 + 1) / 2;
        // Exactly upper - 1/2 when ratio is a power of two: rounded away from zero.
        if power_of_two && upper <= 0 {
            upper - 1
        } else {
            upper
        }
    };
    // |exponent| <= 537: 2^exponent is a normal number.
    let factor = f64::from_bits(((exponent + 1023) as u64) << 52);
    Some((exponent, factor))
}

/// Relative residual of the original equation, and its terms' norms.
pub(crate) fn relative_residual(time: Time, p: &Problem, x: &DMatrix<f64>) -> f64 {
    let e =
        p.e.cloned()
            .unwrap_or_else(|| DMatrix::identity(x.nrows(), x.ncols()));
    let (t1, t2, coupling, middle) = match time {
        Time::Continuous => {
            let xe = x * &e;
            (
                p.a.transpose() * &xe,
                xe.transpose() * p.a,
                e.transpose() * x * p.b,
                p.r.clone(),
            )
        }
        Time::Discrete => (
            p.a.transpose() * x * p.a,
            e.transpose() * x * &e,
            p.a.transpose() * x * p.b,
            p.r + p.b.transpose() * x * p.b,
        ),
    };
    let coupling = match p.s {
        Some(s) => coupling + s,
        None => coupling,
    };
    let t3 = match linalg::solve_symmetric(&middle, &coupling.transpose()) {
        Some(solved) => &coupling * solved,
        None => return f64::INFINITY,
    };
    let residual = match time {
        Time::Continuous => &t1 + &t2 - &t3 + p.q,
        Time::Discrete => &t1 - &t2 - &t3 + p.q,
    };
    let scale = t1.norm() + t2.norm() + t3.norm() + p.q.norm();
    if scale == 0.0 {
        residual.norm()
    } else {
        residual.norm() / scale
    }
}

const RANK_TOLERANCE: f64 = 1e-9;

/// An unstable or marginal mode of the standard problem that the input cannot reach (the PBH
/// test at the open-loop eigenvalues), which rules out a stabilising solution.
pub(crate) fn unstabilizable_mode(time: Time, std: &Standard, roles: &Roles) -> Option<NoSolution> {
    let marginal = |lambda: &Complex<f64>| match time {
        Time::Continuous => lambda.re >= -1e-9 * (1.0 + lambda.norm()),
        Time::Discrete => lambda.norm() >= 1.0 - 1e-9,
    };
    linalg::eigenvalues(&std.a)
        .into_iter()
        .filter(|l| marginal(l))
        .find(|l| linalg::pbh_ratio(&std.a, &std.b, *l, true) <= RANK_TOLERANCE)
        .map(|l| NoSolution::NotStabilizable {
            a: roles.a,
            b: roles.b,
            re: l.re,
            im: l.im,
        })
}

/// Why no stabilising solution came out: a structural cause when one is found, else `fallback`.
pub(crate) fn diagnose(
    time: Time,
    std: &Standard,
    roles: &Roles,
    fallback: NoSolution,
) -> LqgError {
    let n = std.a.nrows();
    if let Some(cause) = unstabilizable_mode(time, std, roles) {
        return cause.into();
    }
    // A mode invisible in Q only rules out a stabilising solution on the stability boundary
    // (strictly unstable ones are mirrored).
    let on_boundary = |lambda: &Complex<f64>| match time {
        Time::Continuous => lambda.re.abs() <= 1e-9 * (1.0 + lambda.norm()),
        Time::Discrete => (lambda.norm() - 1.0).abs() <= 1e-9,
    };
    let open_loop = linalg::eigenvalues(&std.a);
    let q_semidefinite = linalg::smallest_symmetric_eigenvalue(&std.q)
        >= -100.0 * n as f64 * f64::EPSILON * linalg::norm1(&std.q);
    if q_semidefinite {
        for lambda in open_loop.iter().filter(|l| on_boundary(l)) {
            if linalg::pbh_ratio(&std.a, &std.q, *lambda, false) <= RANK_TOLERANCE {
                return NoSolution::NotDetectable {
                    q: roles.q,
                    a: roles.a,
                    re: lambda.re,
                    im: lambda.im,
                }
                .into();
            }
        }
    }
    let g = std.g();
    match time {
        Time::Continuous => {
            let mut h = DMatrix::zeros(2 * n, 2 * n);
            h.view_mut((0, 0), (n, n)).copy_from(&std.a);
            h.view_mut((0, n), (n, n)).copy_from(&(-&g));
            h.view_mut((n, 0), (n, n)).copy_from(&(-&std.q));
            h.view_mut((n, n), (n, n)).copy_from(&(-std.a.transpose()));
            // Relative to the eigenvalue's own size (a defective pair on the axis moves by
            // sqrt(eps)), with a floor at the rounding level of H.
            let scale = linalg::norm1(&h).max(f64::MIN_POSITIVE);
            if let Some(l) = linalg::eigenvalues(&h)
                .into_iter()
                .find(|l| l.re.abs() <= 1e-7 * l.norm() + 1e-13 * scale)
            {
                return NoSolution::ImaginaryAxis { re: l.re, im: l.im }.into();
            }
        }
        Time::Discrete => {
            if let Some((ai, _)) = linalg::inverse_and_log_det(&std.a, false) {
                let ait = ai.transpose();
                let mut s = DMatrix::zeros(2 * n, 2 * n);
                s.view_mut((0, 0), (n, n))
                    .copy_from(&(&std.a + &g * &ait * &std.q));
                s.view_mut((0, n), (n, n)).copy_from(&(-(&g * &ait)));
                s.view_mut((n, 0), (n, n)).copy_from(&(-(&ait * &std.q)));
                s.view_mut((n, n), (n, n)).copy_from(&ait);
                if let Some(l) = linalg::eigenvalues(&s)
                    .into_iter()
                    .find(|l| (l.norm() - 1.0).abs() <= 1e-8)
                {
                    return NoSolution::UnitCircle { modulus: l.norm() }.into();
                }
            }
        }
    }
    fallback.into()
}

/// The closed-loop eigenvalues of the standard problem, or the error if one is not stable. With
/// `marginal` (an almost-stabilising solution) the closed left half-plane / closed unit disc is
/// accepted, up to 1e-6 of an eigenvalue's size, which Newton's linear convergence to a marginal
/// solution leaves.
pub(crate) fn checked_closed_loop(
    time: Time,
    std: &Standard,
    k_standard: &DMatrix<f64>,
    roles: &Roles,
    marginal: bool,
) -> Result<Vec<Complex<f64>>> {
    let closed = &std.a - &std.b * k_standard;
    let eigenvalues = linalg::eigenvalues(&closed);
    let margin = if marginal { 1e-6 } else { 0.0 };
    let unstable = eigenvalues.iter().find(|l| match (time, marginal) {
        (Time::Continuous, false) => l.re >= 0.0,
        (Time::Discrete, false) => l.norm() >= 1.0,
        (Time::Continuous, true) => l.re > margin * (1.0 + l.norm()),
        (Time::Discrete, true) => l.norm() > 1.0 + margin,
    });
    if eigenvalues.is_empty() {
        let fallback = NoSolution::Breakdown {
            method: "closed-loop check",
            reason: "the closed-loop eigenvalues did not converge",
        };
        return Err(diagnose(time, std, roles, fallback));
    }
    if let Some(l) = unstable {
        let fallback = NoSolution::NotStabilizing { re: l.re, im: l.im };
        return Err(diagnose(time, std, roles, fallback));
    }
    Ok(eigenvalues)
}

/// A maximal solution is returned only if it solves the equation: relative residual at most
/// sqrt(eps) (Newton's method stalls far from it where no solution exists).
pub(crate) fn accept_maximal(
    time: Time,
    mut solution: RiccatiSolution,
    std: &Standard,
    roles: &Roles,
) -> Result<RiccatiSolution> {
    if solution.info.relative_residual <= f64::EPSILON.sqrt() {
        // A marginal solution's condition number is infinite (the Lyapunov / Stein operator of its
        // closed loop is singular); the estimate would only measure how close Newton stopped.
        solution.info.condition_estimate = solution.info.condition_estimate.map(|_| f64::INFINITY);
        Ok(solution)
    } else {
        Err(diagnose(
            time,
            std,
            roles,
            NoSolution::NotConverged {
                method: "Newton iteration to the maximal solution",
                iterations: solution.info.refinement_steps,
            },
        ))
    }
}

/// The errors for which the maximal solution is worth looking for.
pub(crate) fn marginal_case(result: &Result<RiccatiSolution>) -> bool {
    matches!(
        result,
        Err(LqgError::NoStabilizingSolution(
            NoSolution::ImaginaryAxis { .. }
                | NoSolution::UnitCircle { .. }
                | NoSolution::NotDetectable { .. }
                | NoSolution::NotStabilizing { .. }
                | NoSolution::NotConverged { .. }
                | NoSolution::Breakdown { .. }
                | NoSolution::ResidualTooLarge { .. }
                | NoSolution::BothFailed { .. }
        ))
    )
}

/// Byers' condition estimate of X, with the closed-loop operator's inverse measured at the identity
/// (||Omega^-1|| = ||Omega^-1(I)||): CARE (Lyapunov operator)
/// (||Q|| + 2||A|| ||X|| + ||G|| ||X||^2) ||Omega^-1|| / ||X||; DARE (Stein operator)
/// (||Q|| + ||A||^2 ||X|| + ||G|| ||A||^2 ||X||^2) ||Omega^-1|| / ||X||.
pub(crate) fn condition_estimate(
    time: Time,
    std: &Standard,
    k_standard: &DMatrix<f64>,
    x: &DMatrix<f64>,
    p: &Problem,
) -> f64 {
    let closed = &std.a - &std.b * k_standard;
    let identity = DMatrix::identity(x.nrows(), x.ncols());
    let inverse_at_identity = match time {
        Time::Continuous => linalg::lyapunov(&closed, &identity),
        Time::Discrete => linalg::stein(&closed, &identity),
    };
    let Ok(inverse_at_identity) = inverse_at_identity else {
        return f64::INFINITY;
    };
    let x_norm = x.norm().max(f64::MIN_POSITIVE);
    let a_norm = p.a.norm();
    let (linear, quadratic) = match time {
        Time::Continuous => (2.0 * a_norm, 1.0),
        Time::Discrete => (a_norm * a_norm, a_norm * a_norm),
    };
    let numerator = p.q.norm() + linear * x_norm + std.g().norm() * quadratic * x_norm * x_norm;
    numerator * inverse_at_identity.norm() / x_norm
}
