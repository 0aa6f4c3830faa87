//! The problem in the form the methods solve: without descriptor and cross term (`Standard`),
//! then balanced and scaled (`Scaled`). Generic over nalgebra's dimension types, so that the
//! dynamic solvers and the fixed-size fast path prepare a problem with the same arithmetic.
//!
//! The descriptor is removed (`Y = E' X E` solves the standard equation for `E^-1 A`, `E^-1 B`),
//! the cross term is removed (`A - B R^-1 S'`, `Q - S R^-1 S'`), and the state is scaled by
//! powers of two chosen to balance the Hamiltonian (a symplectic diagonal similarity, exact in
//! floating point), then `X` by a scalar so that the quadratic and constant terms have equal
//! norms.

use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DefaultAllocator, Dim, Dyn, OMatrix, OVector};

use super::{diagnose, Problem, Roles, Time};
use crate::error::{LqgError, NoSolution, Result};
use crate::linalg;
use crate::lu::Factor;
use crate::tolerances as tol;

/// The allocations of a problem with D states and K inputs, as one bound.
pub(crate) trait Alloc<D: Dim, K: Dim>:
    Allocator<D, D> + Allocator<D, K> + Allocator<K, D> + Allocator<K, K> + Allocator<D> + Allocator<K>
{
}

impl<D: Dim, K: Dim, T> Alloc<D, K> for T where
    T: Allocator<D, D>
        + Allocator<D, K>
        + Allocator<K, D>
        + Allocator<K, K>
        + Allocator<D>
        + Allocator<K>
{
}

/// The problem without descriptor and cross term: A, B are `E^-1 A - E^-1 B R^-1 S'` and
/// `E^-1 B`, Q is `Q - S R^-1 S'`; the solution Y of this problem gives X = E^-T Y E^-1.
pub(crate) struct StandardOf<D: Dim, K: Dim>
where
    DefaultAllocator: Alloc<D, K>,
{
    pub a: OMatrix<f64, D, D>,
    pub b: OMatrix<f64, D, K>,
    pub q: OMatrix<f64, D, D>,
    pub r: OMatrix<f64, K, K>,
    pub r_inverse: OMatrix<f64, K, K>,
    /// Whether R is positive definite (its inverse came from a Cholesky factorisation).
    pub r_definite: bool,
    /// R^-1 S', added to the gain of the standard problem.
    pub cross_gain: Option<OMatrix<f64, K, D>>,
    pub e_inverse: Option<OMatrix<f64, D, D>>,
}

/// The standard problem of the dynamic solvers.
pub(crate) type Standard = StandardOf<Dyn, Dyn>;

impl<D: Factor, K: Factor> StandardOf<D, K>
where
    DefaultAllocator: Alloc<D, K>,
{
    /// From A, B already multiplied by E^-1 (if there is a descriptor); `None` when R is singular.
    pub fn from_parts(
        mut a: OMatrix<f64, D, D>,
        b: OMatrix<f64, D, K>,
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, K, K>,
        s: Option<&OMatrix<f64, D, K>>,
        e_inverse: Option<OMatrix<f64, D, D>>,
    ) -> Option<Self> {
        // R may be indefinite (but nonsingular) in the Riccati equations themselves.
        let (r_inverse, r_definite) = match r.clone().cholesky() {
            Some(chol) => (chol.inverse(), true),
            None => (linalg::inverse_and_log_det(r, false)?.0, false),
        };
        let mut q = q.clone();
        let cross_gain = s.map(|s| {
            let k = &r_inverse * s.transpose();
            a -= &b * &k;
            q -= s * &k;
            k
        });
        linalg::symmetrize(&mut q);
        Some(StandardOf {
            a,
            b,
            q,
            r: r.clone(),
            r_inverse,
            r_definite,
            cross_gain,
            e_inverse,
        })
    }

    pub fn g(&self) -> OMatrix<f64, D, D> {
        let mut g = &self.b * &self.r_inverse * self.b.transpose();
        linalg::symmetrize(&mut g);
        g
    }

    /// The gain of the standard problem from its solution Y (the closed loop is A - B K there);
    /// `None` when the DARE's R + B'YB is singular.
    pub fn gain_at(&self, time: Time, y: &OMatrix<f64, D, D>) -> Option<OMatrix<f64, K, D>> {
        let by = self.b.transpose() * y;
        match time {
            Time::Continuous => Some(&self.r_inverse * by),
            Time::Discrete => {
                let mut denominator = &self.r + &by * &self.b;
                linalg::symmetrize(&mut denominator);
                linalg::solve_symmetric(&denominator, &(by * &self.a))
            }
        }
    }

    /// The gain of the original problem: the standard gain plus R^-1 S'.
    pub fn original_gain(&self, k_standard: OMatrix<f64, K, D>) -> OMatrix<f64, K, D> {
        match &self.cross_gain {
            Some(cross) => k_standard + cross,
            None => k_standard,
        }
    }

    /// X = E^-T Y E^-1.
    pub fn original_solution(&self, y: OMatrix<f64, D, D>) -> OMatrix<f64, D, D> {
        let mut x = match &self.e_inverse {
            Some(ei) => ei.transpose() * y * ei,
            None => y,
        };
        linalg::symmetrize(&mut x);
        x
    }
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
        let (a, b) = match &e_inverse {
            Some(ei) => (ei * p.a, ei * p.b),
            None => (p.a.clone(), p.b.clone()),
        };
        Self::from_parts(a, b, p.q, p.r, p.s, e_inverse).ok_or(LqgError::Singular { name: roles.r })
    }

    /// `gain_at`, or the diagnosis when R + B'XB is singular.
    pub fn standard_gain(
        &self,
        time: Time,
        y: &DMatrix<f64>,
        roles: &Roles,
    ) -> Result<DMatrix<f64>> {
        self.gain_at(time, y).ok_or_else(|| {
            let fallback = NoSolution::Breakdown {
                method: "gain computation",
                reason: "R + B'XB is singular",
            };
            diagnose(time, self, roles, fallback)
        })
    }
}

/// The standard problem scaled for the iteration: A^ = D^-1 A D, B^ = D^-1 B, Q^ = D Q D / alpha,
/// R^ = R / alpha, whose solution Z gives Y = alpha D^-1 Z D^-1.
#[derive(Clone)]
pub(crate) struct ScaledOf<D: Dim, K: Dim>
where
    DefaultAllocator: Alloc<D, K>,
{
    pub a: OMatrix<f64, D, D>,
    pub b: OMatrix<f64, D, K>,
    pub q: OMatrix<f64, D, D>,
    pub r: OMatrix<f64, K, K>,
    pub g: OMatrix<f64, D, D>,
    pub d: OVector<f64, D>,
    pub alpha: f64,
}

/// The scaled problem of the dynamic solvers.
pub(crate) type Scaled = ScaledOf<Dyn, Dyn>;

impl<D: Factor, K: Factor> ScaledOf<D, K>
where
    DefaultAllocator: Alloc<D, K>,
{
    pub fn new(std: &StandardOf<D, K>) -> Self {
        let g = std.g();
        let d = balance(&std.a, &g, &std.q);
        let (n, k) = std.b.shape_generic();
        let a = OMatrix::from_fn_generic(n, n, |i, j| std.a[(i, j)] * d[j] / d[i]);
        let b = OMatrix::from_fn_generic(n, k, |i, j| std.b[(i, j)] / d[i]);
        let q = OMatrix::from_fn_generic(n, n, |i, j| std.q[(i, j)] * d[i] * d[j]);
        let g = OMatrix::from_fn_generic(n, n, |i, j| g[(i, j)] / (d[i] * d[j]));
        let (q_norm, g_norm) = (q.norm(), g.norm());
        let alpha = if q_norm > 0.0 && g_norm > 0.0 {
            (q_norm / g_norm).sqrt()
        } else {
            1.0
        };
        ScaledOf {
            a,
            b,
            q: q / alpha,
            r: &std.r / alpha,
            g: g * alpha,
            d,
            alpha,
        }
    }

    pub fn unscale(&self, z: &OMatrix<f64, D, D>) -> OMatrix<f64, D, D> {
        let (n, _) = z.shape_generic();
        OMatrix::from_fn_generic(n, n, |i, j| {
            self.alpha * z[(i, j)] / (self.d[i] * self.d[j])
        })
    }
}

/// Powers of two d_i such that the symplectic similarity diag(D^-1, D) balances the rows and
/// columns of the Hamiltonian [[A, -G], [-Q, -A']] (paired indices i and n + i scale together).
fn balance<D: Dim>(
    a: &OMatrix<f64, D, D>,
    g: &OMatrix<f64, D, D>,
    q: &OMatrix<f64, D, D>,
) -> OVector<f64, D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let (dim, _) = a.shape_generic();
    let n = dim.value();
    let mut d = OVector::from_element_generic(dim, nalgebra::Const::<1>, 1.0);
    // 1 / d_i, kept beside d: the sweeps divide by powers of two, and a product with the exact
    // reciprocal is the same correctly rounded number as the quotient, without a division's
    // latency (`over` checks the reciprocal and divides where it is out of range).
    let mut inverse = d.clone();
    for _sweep in 0..tol::BALANCING_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            // Terms that scale with d_i (up), with 1 / d_i (down), and the diagonal entries of
            // Q and G, which scale with d_i^2 and 1 / d_i^2.
            let (mut up, mut down) = (0.0, 0.0);
            for k in 0..n {
                if k != i {
                    up += over(a[(k, i)].abs() * d[i], d[k], inverse[k])
                        + q[(i, k)].abs() * d[i] * d[k];
                    down += over(a[(i, k)].abs() * d[k], d[i], inverse[i])
                        + over(g[(i, k)].abs(), d[i] * d[k], inverse[i] * inverse[k]);
                }
            }
            let up2 = q[(i, i)].abs() * d[i] * d[i];
            let down2 = over(g[(i, i)].abs(), d[i] * d[i], inverse[i] * inverse[i]);
            let (grow, shrink) = (up + up2, down + down2);
            if grow == 0.0 || shrink == 0.0 || !(grow.is_finite() && shrink.is_finite()) {
                continue;
            }
            let Some((exponent, f)) = balancing_factor(shrink / grow) else {
                continue;
            };
            // 2^-exponent, exact (|exponent| <= 537).
            let f_inverse = f64::from_bits(((1023 - exponent) as u64) << 52);
            let norm_after = up * f
                + up2 * f * f
                + over(down, f, f_inverse)
                + over(down2, f * f, f_inverse * f_inverse);
            if exponent != 0 && norm_after < tol::BALANCING_GAIN * (grow + shrink) {
                d[i] *= f;
                inverse[i] *= f_inverse;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    d
}

/// `x / p` for a power of two `p` (or 0 or infinity) given `p_inverse`, a product of powers of
/// two meant as 1 / p: both are then exact or 0 or infinite, so `p * p_inverse == 1` exactly
/// when `p_inverse` is the exact reciprocal, and `x * p_inverse` is then the correctly rounded
/// `x / p`; otherwise (a factor out of range) the division itself.
#[inline(always)]
fn over(x: f64, p: f64, p_inverse: f64) -> f64 {
    if p * p_inverse == 1.0 {
        x * p_inverse
    } else {
        x / p
    }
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

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::{balance, balancing_factor, tol};

    /// The balancing written with the divisions themselves.
    fn balance_by_division(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> DVector<f64> {
        let n = a.nrows();
        let mut d = DVector::from_element(n, 1.0);
        for _sweep in 0..tol::BALANCING_SWEEPS {
            let mut changed = false;
            for i in 0..n {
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
                if exponent != 0 && norm_after < tol::BALANCING_GAIN * (grow + shrink) {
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

    /// The reciprocals change no bit of the balancing, down to entries at the ends of the
    /// exponent range (where the reciprocals fall out of range and the divisions take over).
    #[test]
    fn balance_matches_the_divisions() {
        let mut state = 5u64;
        let mut random = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..3000 {
            let n = 1 + case % 5;
            let spread = [2.0, 30.0, 300.0, 600.0][case % 4];
            let mut entry = || {
                let magnitude = 10f64.powf(spread * (random() - 0.5));
                let value = if random() < 0.2 { 0.0 } else { magnitude };
                if random() < 0.5 {
                    -value
                } else {
                    value
                }
            };
            let a = DMatrix::from_fn(n, n, |_, _| entry());
            let mut g = DMatrix::from_fn(n, n, |_, _| entry());
            let mut q = DMatrix::from_fn(n, n, |_, _| entry());
            g = &g + g.transpose();
            q = &q + q.transpose();
            let expected = balance_by_division(&a, &g, &q);
            let got = balance(&a, &g, &q);
            for (x, y) in got.iter().zip(expected.iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "case {case}: {got} vs {expected}");
            }
        }
    }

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
