//! Zero-order-hold discretisation of a linear system and Van Loan's discretisation of a
//! continuous white-noise intensity.

use nalgebra::DMatrix;

use crate::error::Result;
use crate::validate;

/// (Ad, Bd) = (e^{A dt}, integral_0^dt e^{A s} ds B), from one exponential of [[A, B], [0, 0]] dt.
pub fn c2d(a: &DMatrix<f64>, b: &DMatrix<f64>, dt: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let n = validate::square("A", a)?;
    let m = validate::with_rows("B", b, n)?;
    validate::positive_scalar("dt", dt)?;
    let mut block = DMatrix::zeros(n + m, n + m);
    block.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    block.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = block.exp();
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// Wd = integral_0^dt e^{A s} W e^{A' s} ds, the covariance of the sampled process noise of
/// dx = A x dt + dw with E[dw dw'] = W dt (Van Loan, 1978).
pub fn c2d_noise(a: &DMatrix<f64>, w: &DMatrix<f64>, dt: f64) -> Result<DMatrix<f64>> {
    let n = validate::square("A", a)?;
    validate::positive_semidefinite("W", w, n)?;
    validate::positive_scalar("dt", dt)?;
    let mut block = DMatrix::zeros(2 * n, 2 * n);
    block.view_mut((0, 0), (n, n)).copy_from(&(-a * dt));
    block.view_mut((0, n), (n, n)).copy_from(&(w * dt));
    block
        .view_mut((n, n), (n, n))
        .copy_from(&(a.transpose() * dt));
    let e = block.exp();
    let phi_t = e.view((n, n), (n, n));
    let mut wd = phi_t.transpose() * e.view((0, n), (n, n));
    crate::linalg::symmetrize(&mut wd);
    Ok(wd)
}
