//! Zero-order-hold discretisation of a linear system and Van Loan's discretisation of a
//! continuous white-noise intensity, each from one exponential of a block matrix.
//!
//! The off-diagonal block (B, or W) enters the result linearly, so it is scaled by a power of two
//! to the size of the diagonal blocks before the exponential and the result scaled back: a
//! large B must not drive the number of squarings (and with it the error in e^{A dt}), a tiny
//! one must not underflow.

use nalgebra::DMatrix;

use crate::error::{cancellable, Cancel, LqgError, Result};
use crate::expm::expm;
use crate::linalg::norm1;
use crate::validate;

/// The exponent k with `||off||_1 / 2^k` about `max(||diag||_1, 1)` (0 for a zero block).
fn block_scale(off: f64, diag: f64) -> i32 {
    if off == 0.0 {
        return 0;
    }
    (off / diag.max(1.0)).log2().round().clamp(-2000.0, 2000.0) as i32
}

/// m 2^k, exactly (in two factors: 2^k alone can overflow or underflow).
fn times_power_of_two(m: DMatrix<f64>, k: i32) -> DMatrix<f64> {
    m * 2f64.powi(k / 2) * 2f64.powi(k - k / 2)
}

/// `m` if every entry is finite, else the overflow of `what`.
fn finite(m: DMatrix<f64>, what: &'static str) -> Result<DMatrix<f64>> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(m)
    } else {
        Err(LqgError::Overflow {
            what,
            detail: "an entry exceeds the floating-point range".into(),
        })
    }
}

/// The blocks of the exponential: A dt, the off-diagonal block X dt (`x_name`) scaled down by
/// 2^k, and k (see the module's documentation).
fn blocks(
    a: &DMatrix<f64>,
    (x_name, x): (&'static str, &DMatrix<f64>),
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>, i32)> {
    let a_dt = finite(a * dt, "A dt")?;
    let x_dt = finite(x * dt, x_name)?;
    let beta = block_scale(norm1(&x_dt), norm1(&a_dt));
    Ok((a_dt, times_power_of_two(x_dt, -beta), beta))
}

cancellable! {
    /// (Ad, Bd) = (e^{A dt}, integral_0^dt e^{A s} ds B), from one exponential of [[A, B], [0, 0]] dt.
    c2d, c2d_cancellable in "during the exponential"
    (a: &DMatrix<f64>, b: &DMatrix<f64>, dt: f64; cancel) -> (DMatrix<f64>, DMatrix<f64>) {
        let (n, m) = validate::state_input(["A", "B"], a, b)?;
        validate::positive_scalar("dt", dt)?;
        let (a_dt, b_scaled, beta) = blocks(a, ("B dt", b), dt)?;
        let mut block = DMatrix::zeros(n + m, n + m);
        block.view_mut((0, 0), (n, n)).copy_from(&a_dt);
        block.view_mut((0, n), (n, m)).copy_from(&b_scaled);
        let e = expm(&block, cancel)?;
        let bd = finite(
            times_power_of_two(e.view((0, n), (n, m)).into_owned(), beta),
            "Bd",
        )?;
        Ok((e.view((0, 0), (n, n)).into_owned(), bd))
    }
}

cancellable! {
    /// Wd = integral_0^dt e^{A s} W e^{A' s} ds, the covariance of the sampled process noise of
    /// dx = A x dt + dw with E[dw dw'] = W dt (Van Loan, 1978).
    c2d_noise, c2d_noise_cancellable in "during the exponential"
    (a: &DMatrix<f64>, w: &DMatrix<f64>, dt: f64; cancel) -> DMatrix<f64> {
        let n = validate::square("A", a)?;
        validate::positive_semidefinite("W", w, n)?;
        validate::positive_scalar("dt", dt)?;
        let (a_dt, w_scaled, beta) = blocks(a, ("W dt", w), dt)?;
        let mut block = DMatrix::zeros(2 * n, 2 * n);
        block.view_mut((0, 0), (n, n)).copy_from(&(-&a_dt));
        block.view_mut((0, n), (n, n)).copy_from(&w_scaled);
        block.view_mut((n, n), (n, n)).copy_from(&a_dt.transpose());
        let e = expm(&block, cancel)?;
        let phi_t = e.view((n, n), (n, n));
        let mut wd = phi_t.transpose() * e.view((0, n), (n, n));
        crate::linalg::symmetrize(&mut wd);
        finite(times_power_of_two(wd, beta), "Wd")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms for a scalar system: Ad = e^{a dt}, Bd = (e^{a dt} - 1) b / a.
    #[test]
    fn scalar_closed_forms_for_any_size_of_b() {
        for b in [1e-200, 1e-10, 1.0, 1e10, 1e100, 1e200] {
            let (ad, bd) = c2d(
                &DMatrix::from_element(1, 1, 1.0),
                &DMatrix::from_element(1, 1, b),
                1.0,
            )
            .unwrap();
            let e = std::f64::consts::E;
            assert!(
                (ad[(0, 0)] - e).abs() <= 4.0 * f64::EPSILON * e,
                "b = {b:e}"
            );
            assert!(
                (bd[(0, 0)] - (e - 1.0) * b).abs() <= 1e-14 * (e - 1.0) * b,
                "b = {b:e}"
            );
        }
    }

    #[test]
    fn overflowing_exponentials_are_errors() {
        let one = DMatrix::from_element(1, 1, 1.0);
        for (a, dt) in [(1000.0, 1.0), (1e6, 0.01), (1e42, 0.01)] {
            let r = c2d(&DMatrix::from_element(1, 1, a), &one, dt);
            assert!(
                matches!(r, Err(LqgError::Overflow { .. })),
                "{a} {dt}: {r:?}"
            );
        }
        let (ad, bd) = c2d(&DMatrix::from_element(1, 1, -1e42), &one, 0.01).unwrap();
        assert_eq!(ad[(0, 0)], 0.0);
        assert!((bd[(0, 0)] - 1e-42).abs() <= 1e-13 * 1e-42);
    }
}
