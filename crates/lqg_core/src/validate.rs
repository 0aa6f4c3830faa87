//! Input checks shared by every public entry point of the crate: shapes, finiteness, symmetry
//! and definiteness. Each check names the offending argument as the caller spelled it.

use nalgebra::DMatrix;

use crate::error::{LqgError, Result};

/// Relative tolerance of the symmetry test, as SciPy's: `|M - M'|_1 <= 100 eps |M|_1`.
const SYMMETRY_TOLERANCE: f64 = 100.0 * f64::EPSILON;

pub fn finite(name: &'static str, m: &DMatrix<f64>) -> Result<()> {
    // Column-major storage: the first non-finite entry in the order of the columns.
    match m.as_slice().iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(LqgError::NonFinite {
            name,
            row: index % m.nrows(),
            col: index / m.nrows(),
            value: m.as_slice()[index],
        }),
    }
}

/// A shape error naming `expected` unless `fits`, else the finiteness check.
fn sized(
    name: &'static str,
    m: &DMatrix<f64>,
    fits: bool,
    expected: impl FnOnce() -> String,
) -> Result<()> {
    if !fits {
        return Err(LqgError::Shape {
            name,
            expected: expected(),
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    finite(name, m)
}

pub fn shape(name: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    let fits = m.nrows() == rows && m.ncols() == cols;
    sized(name, m, fits, || format!("({rows}, {cols})"))
}

/// A finite square matrix with at least one row; returns its order.
pub fn square(name: &'static str, m: &DMatrix<f64>) -> Result<usize> {
    let fits = m.nrows() == m.ncols() && m.nrows() > 0;
    sized(name, m, fits, || "(n, n) with n >= 1".to_string())?;
    Ok(m.nrows())
}

/// A finite matrix with `rows` rows and at least one column; returns its column count.
pub fn with_rows(name: &'static str, m: &DMatrix<f64>, rows: usize) -> Result<usize> {
    let fits = m.nrows() == rows && m.ncols() > 0;
    sized(name, m, fits, || format!("({rows}, m) with m >= 1"))?;
    Ok(m.ncols())
}

/// A finite matrix with `cols` columns and at least one row (an output matrix); returns its row
/// count.
pub fn with_cols(name: &'static str, m: &DMatrix<f64>, cols: usize) -> Result<usize> {
    let fits = m.ncols() == cols && m.nrows() > 0;
    sized(name, m, fits, || format!("(p, {cols}) with p >= 1"))?;
    Ok(m.nrows())
}

/// A state-space pair: A square (n x n), B with n rows (the second matrix of the pair, n x m, by
/// the caller's `names`); returns (n, m).
pub fn state_input(
    names: [&'static str; 2],
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> Result<(usize, usize)> {
    let n = square(names[0], a)?;
    Ok((n, with_rows(names[1], b, n)?))
}

/// A state-space model (A, B, C) by the caller's `names`: A n x n, B n x m, C p x n; returns
/// (n, m, p).
pub fn model(
    names: [&'static str; 3],
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<(usize, usize, usize)> {
    let (n, m) = state_input([names[0], names[1]], a, b)?;
    Ok((n, m, with_cols(names[2], c, n)?))
}

pub fn symmetric(name: &'static str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    shape(name, m, n, n)?;
    // ||M||_1 and ||M - M'||_1 in one pass over the column-major storage, without forming M'.
    let entries = m.as_slice();
    let (mut norm, mut asymmetry) = (0.0_f64, 0.0_f64);
    for (j, column) in entries.chunks_exact(n).enumerate() {
        let (mut size, mut difference) = (0.0, 0.0);
        for (i, v) in column.iter().enumerate() {
            size += v.abs();
            difference += (v - entries[i * n + j]).abs();
        }
        norm = norm.max(size);
        asymmetry = asymmetry.max(difference);
    }
    if asymmetry > SYMMETRY_TOLERANCE * norm {
        let (mut row, mut col, mut difference) = (0, 0, 0.0_f64);
        for j in 0..n {
            for i in 0..n {
                let d = m[(i, j)] - m[(j, i)];
                if d.abs() > difference.abs() {
                    (row, col, difference) = (i, j, d);
                }
            }
        }
        return Err(LqgError::NotSymmetric {
            name,
            row,
            col,
            difference,
        });
    }
    Ok(())
}

/// The diagonal of a matrix whose off-diagonal entries are all zero, else `None`.
fn diagonal(m: &DMatrix<f64>) -> Option<impl Iterator<Item = f64> + Clone + '_> {
    let n = m.nrows();
    for j in 0..n {
        for i in 0..n {
            if i != j && m[(i, j)] != 0.0 {
                return None;
            }
        }
    }
    Some((0..n).map(move |i| m[(i, i)]))
}

pub fn positive_definite(name: &'static str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    symmetric(name, m, n)?;
    // A diagonal matrix: its Cholesky factor is the square root of the diagonal, so the same
    // test as below without the factorisation.
    if let Some(d) = diagonal(m) {
        let scale = d.clone().fold(0.0_f64, |s, v| s.max(v.abs()));
        let pivots_ok = d.clone().all(|v| {
            let l = v.sqrt();
            v > 0.0 && l * l > n as f64 * f64::EPSILON * scale
        });
        return if pivots_ok {
            Ok(())
        } else {
            Err(LqgError::NotPositiveDefinite { name })
        };
    }
    // Cholesky alone accepts matrices that are singular to working precision: also require
    // every pivot to stand clear of the rounding level.
    let scale = crate::linalg::norm1(m);
    let Some(chol) = m.clone().cholesky() else {
        return Err(LqgError::NotPositiveDefinite { name });
    };
    let l = chol.l_dirty();
    if (0..n).any(|i| l[(i, i)] * l[(i, i)] <= n as f64 * f64::EPSILON * scale) {
        return Err(LqgError::NotPositiveDefinite { name });
    }
    Ok(())
}

/// Symmetric and nonsingular to working precision (definite or not).
pub fn nonsingular_symmetric(name: &'static str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    if positive_definite(name, m, n).is_ok() {
        return Ok(());
    }
    symmetric(name, m, n)?;
    let lu = m.clone().full_piv_lu();
    let packed = lu.lu_internal();
    crate::linalg::pivot_log_det(n, |i| packed[(i, i)], false)
        .map(|_| ())
        .ok_or(LqgError::Singular { name })
}

pub fn positive_semidefinite(name: &'static str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    symmetric(name, m, n)?;
    // A diagonal matrix: Cholesky succeeds exactly when every entry is positive, and otherwise
    // its smallest eigenvalue is its smallest entry.
    if let Some(d) = diagonal(m) {
        if d.clone().all(|v| v > 0.0) {
            return Ok(());
        }
        let smallest = d.clone().fold(f64::INFINITY, f64::min);
        let scale = d.fold(0.0_f64, |s, v| s.max(v.abs()));
        if smallest < -100.0 * n as f64 * f64::EPSILON * scale {
            return Err(LqgError::NotPositiveSemidefinite {
                name,
                min_eigenvalue: smallest,
            });
        }
        return Ok(());
    }
    if m.clone().cholesky().is_some() {
        return Ok(());
    }
    let smallest = crate::linalg::smallest_symmetric_eigenvalue(m);
    let scale = crate::linalg::norm1(m);
    if smallest < -100.0 * n as f64 * f64::EPSILON * scale {
        return Err(LqgError::NotPositiveSemidefinite {
            name,
            min_eigenvalue: smallest,
        });
    }
    Ok(())
}

pub fn positive_scalar(name: &'static str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        return Err(LqgError::InvalidArgument {
            name,
            message: format!("must be a finite positive number, got {value}"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    use super::{positive_definite, positive_semidefinite};
    use crate::error::LqgError;

    /// The diagonal fast paths give what the factorisation and eigenvalue tests give (the
    /// off-diagonal 1e-300 entries below send the same matrices down the general path).
    #[test]
    fn diagonal_fast_paths_agree_with_the_general_tests() {
        let cases: [&[f64]; 6] = [
            &[1.0, 2.0, 3.0],
            &[1.0, 0.0, 3.0],
            &[1.0, -1e-30, 3.0],
            &[1.0, -1.0, 3.0],
            &[1.0, 1e-17, 3.0],
            &[1e-5, 1e-5, 1e-5],
        ];
        for d in cases {
            let diagonal = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(d));
            let mut general = diagonal.clone();
            general[(0, 2)] = 1e-300;
            general[(2, 0)] = 1e-300;
            let kind = |r: crate::error::Result<()>| match r {
                Ok(()) => "ok".to_string(),
                Err(LqgError::NotPositiveSemidefinite { min_eigenvalue, .. }) => {
                    format!("psd {min_eigenvalue:e}")
                }
                Err(e) => format!("{e}"),
            };
            assert_eq!(
                kind(positive_definite("R", &diagonal, 3)),
                kind(positive_definite("R", &general, 3)),
                "{d:?}"
            );
            assert_eq!(
                kind(positive_semidefinite("Q", &diagonal, 3)),
                kind(positive_semidefinite("Q", &general, 3)),
                "{d:?}"
            );
        }
        let zero = DMatrix::zeros(3, 3);
        assert!(positive_semidefinite("Q", &zero, 3).is_ok());
        assert!(positive_definite("R", &zero, 3).is_err());
    }
}
