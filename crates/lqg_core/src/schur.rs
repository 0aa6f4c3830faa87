//! The ordered real Schur form: `M = U T U'` with the eigenvalues a predicate selects in the
//! leading diagonal blocks of T, so that the leading columns of U span their invariant subspace.
//!
//! nalgebra computes an (unordered) real Schur form; the reordering here is the direct swapping
//! of adjacent 1 x 1 and 2 x 2 diagonal blocks of Bai and Demmel (1993), as LAPACK's `dtrexc` /
//! `dlaexc`: the swap of [[T11, T12], [0, T22]] is the orthogonal Q of the QR factorisation of
//! [-X; I], X solving the Sylvester equation T11 X - X T22 = T12, and a swap whose result is not
//! block upper triangular to a small multiple of the rounding level is refused (the eigenvalues
//! of the two blocks are then too close for the order to be meaningful).

use nalgebra::{Complex, DMatrix};

use crate::error::Cancel;

/// An ordered real Schur form.
pub struct OrderedSchur {
    /// Orthogonal Schur vectors.
    pub u: DMatrix<f64>,
    /// Upper quasi-triangular factor (the Riccati solvers need only U; the tests check T).
    #[cfg_attr(not(test), allow(dead_code))]
    pub t: DMatrix<f64>,
    /// How many leading eigenvalues (counted with multiplicity) the predicate selected.
    pub selected: usize,
}

/// A diagonal block of T: its first row, its size and its eigenvalue (either of the pair).
#[derive(Clone, Copy)]
struct Block {
    start: usize,
    size: usize,
    lambda: Complex<f64>,
}

/// Why no ordered Schur form came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// The Schur iteration did not converge or a swap was refused.
    NotComputed,
    /// The cancellation check asked to stop.
    Interrupted,
}

/// The real Schur form of `m` with the eigenvalues for which `select` holds first; `cancel` is
/// polled between the attempts of the Schur iteration and between swaps.
pub fn ordered_schur(
    m: &DMatrix<f64>,
    select: impl Fn(Complex<f64>) -> bool,
    cancel: Cancel,
) -> Result<OrderedSchur, Refused> {
    let Some((schur, reflector)) = crate::linalg::real_schur(m, cancel) else {
        return Err(if cancel() {
            Refused::Interrupted
        } else {
            Refused::NotComputed
        });
    };
    let (mut u, mut t) = schur.unpack();
    if let Some(h) = reflector {
        u = h * u;
    }
    let mut blocks = split_blocks(&mut t, &mut u).ok_or(Refused::NotComputed)?;
    let mut selected = 0;
    // Bubble every selected block up to the end of the selected prefix (as `dtrsen`).
    let mut prefix = 0;
    for k in 0..blocks.len() {
        if !select(blocks[k].lambda) {
            continue;
        }
        selected += blocks[k].size;
        let mut j = k;
        while j > prefix {
            if cancel() {
                return Err(Refused::Interrupted);
            }
            swap(&mut t, &mut u, &mut blocks, j - 1).ok_or(Refused::NotComputed)?;
            j -= 1;
        }
        prefix += 1;
    }
    if !t.iter().chain(u.iter()).all(|v| v.is_finite()) {
        return Err(Refused::NotComputed);
    }
    Ok(OrderedSchur { u, t, selected })
}

/// Eigenvalues of a 2 x 2 block [[a, b], [c, d]] (either of a complex pair, or both real ones).
fn eigenvalues_2x2(a: f64, b: f64, c: f64, d: f64) -> (Complex<f64>, Complex<f64>) {
    let half_trace = 0.5 * (a + d);
    let half_gap = 0.5 * (a - d);
    let discriminant = half_gap * half_gap + b * c;
    if discriminant >= 0.0 {
        let root = discriminant.sqrt();
        // The larger root without cancellation, the other from the determinant.
        let big = half_trace + root.copysign(half_trace);
        let small = if big != 0.0 {
            (a * d - b * c) / big
        } else {
            0.0
        };
        (Complex::new(big, 0.0), Complex::new(small, 0.0))
    } else {
        let im = (-discriminant).sqrt();
        (Complex::new(half_trace, im), Complex::new(half_trace, -im))
    }
}

/// Zeroes what lies below the quasi-triangle, splits 2 x 2 blocks with real eigenvalues into
/// two 1 x 1 blocks (a rotation onto an eigenvector), and lists the diagonal blocks.
fn split_blocks(t: &mut DMatrix<f64>, u: &mut DMatrix<f64>) -> Option<Vec<Block>> {
    let n = t.nrows();
    for j in 0..n {
        for i in (j + 2)..n {
            t[(i, j)] = 0.0;
        }
    }
    let mut blocks = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        let coupled = i + 1 < n && {
            let sub = t[(i + 1, i)].abs();
            sub > f64::EPSILON * (t[(i, i)].abs() + t[(i + 1, i + 1)].abs())
        };
        if i + 1 < n && !coupled {
            t[(i + 1, i)] = 0.0;
        }
        if !coupled {
            blocks.push(Block {
                start: i,
                size: 1,
                lambda: Complex::new(t[(i, i)], 0.0),
            });
            i += 1;
            continue;
        }
        let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
        let (l1, _) = eigenvalues_2x2(a, b, c, d);
        if l1.im != 0.0 {
            blocks.push(Block {
                start: i,
                size: 2,
                lambda: l1,
            });
            i += 2;
            continue;
        }
        // An eigenvector of the real eigenvalue l1: (b, l1 - a) or (l1 - d, c), the larger.
        let (v1, v2) = if (l1.re - d).abs() + c.abs() > b.abs() + (l1.re - a).abs() {
            (l1.re - d, c)
        } else {
            (b, l1.re - a)
        };
        let norm = v1.hypot(v2);
        if norm == 0.0 || !norm.is_finite() {
            return None;
        }
        let (cs, sn) = (v1 / norm, v2 / norm);
        rotate(t, u, i, cs, sn);
        t[(i + 1, i)] = 0.0;
        blocks.push(Block {
            start: i,
            size: 1,
            lambda: Complex::new(t[(i, i)], 0.0),
        });
        blocks.push(Block {
            start: i + 1,
            size: 1,
            lambda: Complex::new(t[(i + 1, i + 1)], 0.0),
        });
        i += 2;
    }
    Some(blocks)
}

/// T <- G' T G and U <- U G for the rotation G = [[c, -s], [s, c]] in the plane (i, i + 1).
fn rotate(t: &mut DMatrix<f64>, u: &mut DMatrix<f64>, i: usize, c: f64, s: f64) {
    let n = t.nrows();
    for j in 0..n {
        let (x, y) = (t[(i, j)], t[(i + 1, j)]);
        t[(i, j)] = c * x + s * y;
        t[(i + 1, j)] = c * y - s * x;
    }
    for m in [&mut *t, &mut *u] {
        for r in 0..n {
            let (x, y) = (m[(r, i)], m[(r, i + 1)]);
            m[(r, i)] = c * x + s * y;
            m[(r, i + 1)] = c * y - s * x;
        }
    }
}

/// Swap two 1 x 1 blocks at rows j and j + 1 by the rotation that maps (t12, t22 - t11) onto
/// the first axis (as `dlaexc`): exact up to rounding, so no test is needed.
fn swap_1x1(t: &mut DMatrix<f64>, u: &mut DMatrix<f64>, j: usize) {
    let n = t.nrows();
    let (t11, t22) = (t[(j, j)], t[(j + 1, j + 1)]);
    let (f, g) = (t[(j, j + 1)], t22 - t11);
    let r = f.hypot(g);
    let (c, s) = if r == 0.0 { (1.0, 0.0) } else { (f / r, g / r) };
    let rot = |x: f64, y: f64| (c * x + s * y, c * y - s * x);
    for col in (j + 2)..n {
        (t[(j, col)], t[(j + 1, col)]) = rot(t[(j, col)], t[(j + 1, col)]);
    }
    for row in 0..j {
        (t[(row, j)], t[(row, j + 1)]) = rot(t[(row, j)], t[(row, j + 1)]);
    }
    t[(j, j)] = t22;
    t[(j + 1, j + 1)] = t11;
    for row in 0..n {
        (u[(row, j)], u[(row, j + 1)]) = rot(u[(row, j)], u[(row, j + 1)]);
    }
}

/// Swap the adjacent blocks `k` and `k + 1`; `None` when the swap is refused.
fn swap(t: &mut DMatrix<f64>, u: &mut DMatrix<f64>, blocks: &mut [Block], k: usize) -> Option<()> {
    let (first, second) = (blocks[k], blocks[k + 1]);
    let (j, p, q) = (first.start, first.size, second.size);
    if p == 1 && q == 1 {
        swap_1x1(t, u, j);
        blocks.swap(k, k + 1);
        blocks[k].start = j;
        blocks[k + 1].start = j + 1;
        return Some(());
    }
    let size = p + q;
    let local = t.view((j, j), (size, size)).into_owned();
    let local_norm = local.amax();
    // X solving T11 X - X T22 = T12 through the Kronecker form (at most 4 x 4, full pivoting).
    let t11 = local.view((0, 0), (p, p));
    let t22 = local.view((p, p), (q, q));
    let t12 = local.view((0, p), (p, q));
    let mut kron = DMatrix::zeros(p * q, p * q);
    for col in 0..q {
        for row in 0..p {
            let eq = col * p + row;
            for r in 0..p {
                kron[(eq, col * p + r)] += t11[(row, r)];
            }
            for c in 0..q {
                kron[(eq, c * p + row)] -= t22[(c, col)];
            }
        }
    }
    let rhs = DMatrix::from_fn(p * q, 1, |eq, _| t12[(eq % p, eq / p)]);
    let x = kron.full_piv_lu().solve(&rhs)?;
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    // The full orthogonal factor of the QR factorisation of [[-X, I_p], [I_q, 0]]: its first q
    // columns span the invariant subspace [-X; I] of T22's eigenvalues.
    let mut basis = DMatrix::zeros(size, size);
    for col in 0..q {
        for row in 0..p {
            basis[(row, col)] = -x[(col * p + row, 0)];
        }
        basis[(p + col, col)] = 1.0;
    }
    for row in 0..p {
        basis[(row, q + row)] = 1.0;
    }
    let rotation = basis.qr().q();
    // Refuse the swap unless the swapped block is upper triangular to the rounding level.
    let swapped = rotation.transpose() * &local * &rotation;
    let leak = swapped.view((q, 0), (p, q)).amax();
    let tolerance = 10.0 * f64::EPSILON * local_norm.max(f64::MIN_POSITIVE);
    if leak.is_nan() || leak > tolerance {
        return None;
    }
    let n = t.nrows();
    let rows = rotation.transpose() * t.view((j, 0), (size, n));
    t.view_mut((j, 0), (size, n)).copy_from(&rows);
    let cols = t.view((0, j), (n, size)) * &rotation;
    t.view_mut((0, j), (n, size)).copy_from(&cols);
    let ucols = u.view((0, j), (n, size)) * &rotation;
    u.view_mut((0, j), (n, size)).copy_from(&ucols);
    for c in 0..q {
        for r in q..size {
            t[(j + r, j + c)] = 0.0;
        }
    }
    blocks[k] = Block {
        start: j,
        size: q,
        lambda: second.lambda,
    };
    blocks[k + 1] = Block {
        start: j + q,
        size: p,
        lambda: first.lambda,
    };
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::linalg::lcg;

    /// The selected eigenvalues come first, U is orthogonal and U T U' reproduces the matrix.
    #[test]
    fn reordering_keeps_a_schur_form_of_the_matrix() {
        let mut state = 11;
        for n in 1..=12 {
            for _ in 0..20 {
                let m = DMatrix::from_fn(n, n, |_, _| lcg(&mut state) * 4.0);
                let select = |l: Complex<f64>| l.re < 0.0;
                let s = ordered_schur(&m, select, crate::error::NEVER).expect("reorder");
                let scale = m.norm().max(1.0);
                let back = &s.u * &s.t * s.u.transpose();
                assert!((back - &m).norm() <= 1e-13 * scale * n as f64, "n = {n}");
                let orth = s.u.transpose() * &s.u - DMatrix::identity(n, n);
                assert!(orth.norm() <= 1e-13 * n as f64);
                let expected = crate::linalg::eigenvalues(&m)
                    .iter()
                    .filter(|l| l.re < 0.0)
                    .count();
                assert_eq!(s.selected, expected);
                // The leading selected x selected block holds exactly the selected eigenvalues.
                let k = s.selected;
                if k > 0 && k < n {
                    assert_eq!(s.t[(k, k - 1)], 0.0);
                    let lead = s.t.view((0, 0), (k, k)).into_owned();
                    for l in crate::linalg::eigenvalues(&lead) {
                        assert!(l.re < 0.0, "n = {n}: {l}");
                    }
                }
            }
        }
    }
}
