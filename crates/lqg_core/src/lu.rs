//! LU factorisation with partial pivoting, chosen by the matrix's dimension type: nalgebra's `LU`
//! for dynamic matrices, and for fixed sizes the same arithmetic (first largest pivot,
//! multipliers by the reciprocal pivot, the same substitutions) in straight loops over the
//! fixed size, which the compiler unrolls. Generic kernels (`linalg`, `riccati::kernels`) are
//! written once against `Factor` and run on both.

use nalgebra::allocator::Allocator;
use nalgebra::{Const, DefaultAllocator, Dim, Dyn, OMatrix};

/// A square dimension type with its LU factorisation.
pub trait Factor: Dim {
    type Lu;
    /// The factorisation, or `None` when a pivot is exactly zero (where nalgebra's solves fail).
    fn lu(m: OMatrix<f64, Self, Self>) -> Option<Self::Lu>
    where
        DefaultAllocator: Allocator<Self, Self>;
    /// The i-th pivot (diagonal of U).
    fn pivot(lu: &Self::Lu, i: usize) -> f64;
    /// M^-1 B, or `None` on a zero pivot.
    fn lu_solve<C: Dim>(lu: &Self::Lu, b: &OMatrix<f64, Self, C>) -> Option<OMatrix<f64, Self, C>>
    where
        DefaultAllocator: Allocator<Self, C>;
}

impl Factor for Dyn {
    type Lu = nalgebra::LU<f64, Dyn, Dyn>;

    fn lu(m: OMatrix<f64, Dyn, Dyn>) -> Option<Self::Lu> {
        Some(m.lu())
    }

    fn pivot(lu: &Self::Lu, i: usize) -> f64 {
        lu.lu_internal()[(i, i)]
    }

    fn lu_solve<C: Dim>(lu: &Self::Lu, b: &OMatrix<f64, Dyn, C>) -> Option<OMatrix<f64, Dyn, C>>
    where
        DefaultAllocator: Allocator<Dyn, C>,
    {
        lu.solve(b)
    }
}

/// The packed factors of a fixed-size matrix.
pub struct SmallLu<const S: usize> {
    /// Row-major packed factors (unit lower L below the diagonal, U on and above it).
    lu: [[f64; S]; S],
    swaps: [usize; S],
}

impl<const S: usize> Factor for Const<S> {
    type Lu = SmallLu<S>;

    // Forced inline: called in the fast path's inner loops, where a call costs as much as a
    // 2 x 2 factorisation.
    #[inline(always)]
    fn lu(m: OMatrix<f64, Self, Self>) -> Option<SmallLu<S>> {
        let mut a = [[0.0; S]; S];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = m[(r, c)];
            }
        }
        let mut swaps = [0; S];
        for i in 0..S {
            let mut piv = i;
            let mut best = a[i][i].abs();
            for (r, row) in a.iter().enumerate().skip(i + 1) {
                let v = row[i].abs();
                if v > best {
                    best = v;
                    piv = r;
                }
            }
            swaps[i] = piv;
            let diag = a[piv][i];
            if diag == 0.0 {
                return None;
            }
            a.swap(i, piv);
            let inv_diag = 1.0 / diag;
            let pivot_row = a[i];
            for row in a.iter_mut().skip(i + 1) {
                let l = row[i] * inv_diag;
                row[i] = l;
                for c in i + 1..S {
                    row[c] += -pivot_row[c] * l;
                }
            }
        }
        Some(SmallLu { lu: a, swaps })
    }

    #[inline(always)]
    fn pivot(lu: &SmallLu<S>, i: usize) -> f64 {
        lu.lu[i][i]
    }

    #[inline(always)]
    fn lu_solve<C: Dim>(lu: &SmallLu<S>, b: &OMatrix<f64, Self, C>) -> Option<OMatrix<f64, Self, C>>
    where
        DefaultAllocator: Allocator<Self, C>,
    {
        let mut out = b.clone();
        for k in 0..b.ncols() {
            let mut x = [0.0; S];
            for (i, v) in x.iter_mut().enumerate() {
                *v = b[(i, k)];
            }
            for (i, &piv) in lu.swaps.iter().enumerate() {
                x.swap(i, piv);
            }
            for i in 0..S {
                let coeff = x[i];
                for (xr, row) in x[i + 1..].iter_mut().zip(&lu.lu[i + 1..]) {
                    *xr += -coeff * row[i];
                }
            }
            for i in (0..S).rev() {
                let coeff = x[i] / lu.lu[i][i];
                x[i] = coeff;
                for (xr, row) in x[..i].iter_mut().zip(&lu.lu[..i]) {
                    *xr += -coeff * row[i];
                }
            }
            for (i, v) in x.iter().enumerate() {
                out[(i, k)] = *v;
            }
        }
        Some(out)
    }
}
