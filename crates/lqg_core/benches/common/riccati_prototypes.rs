//! Bench-only prototypes of the Riccati solves on stack matrices (not the library's code).

use nalgebra::DMatrix;

// ---------------------------------------------------------------------------------------------
// Bench-only prototype (not the library's code): the library's algorithm for one decoupled
// block with two states and one input -- power-of-two balancing of the Hamiltonian, scalar
// scaling, matrix sign iteration with determinant scaling, least-squares subspace, Newton-
// Kleinman check -- on stack matrices (nalgebra's fixed sizes: closed-form 4 x 4 inverse and
// determinant, no heap). It answers "how fast could the paper's `lqr` be on the same method?".

pub type M2 = nalgebra::Matrix2<f64>;
pub type M4 = nalgebra::Matrix4<f64>;

pub fn balance2(a: &M2, g: &M2, q: &M2) -> [f64; 2] {
    let mut d = [1.0f64; 2];
    for _sweep in 0..40 {
        let mut changed = false;
        for i in 0..2 {
            let k = 1 - i;
            let up = a[(k, i)].abs() * d[i] / d[k] + q[(i, k)].abs() * d[i] * d[k];
            let down = a[(i, k)].abs() * d[k] / d[i] + g[(i, k)].abs() / (d[i] * d[k]);
            let up2 = q[(i, i)].abs() * d[i] * d[i];
            let down2 = g[(i, i)].abs() / (d[i] * d[i]);
            let (grow, shrink) = (up + up2, down + down2);
            if grow == 0.0 || shrink == 0.0 || !(grow.is_finite() && shrink.is_finite()) {
                continue;
            }
            let exponent = (0.5 * (shrink / grow).log2()).round();
            let f = exponent.exp2();
            let after = up * f + up2 * f * f + down / f + down2 / (f * f);
            if exponent != 0.0 && after < 0.95 * (grow + shrink) {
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

pub fn norm1_4(m: &M4) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Stabilising solution X (2 x 2) and gain K (1 x 2) of one two-state, one-input CARE.
pub fn care_block_static(
    a: &M2,
    b: &nalgebra::Vector2<f64>,
    q: &M2,
    r: f64,
) -> Option<(M2, nalgebra::RowVector2<f64>)> {
    let g = b * b.transpose() / r;
    let d = balance2(a, &g, q);
    let sa = M2::from_fn(|i, j| a[(i, j)] * d[j] / d[i]);
    let sq = M2::from_fn(|i, j| q[(i, j)] * d[i] * d[j]);
    let sg = M2::from_fn(|i, j| g[(i, j)] / (d[i] * d[j]));
    let alpha = (sq.norm() / sg.norm()).sqrt();
    let (sq, sg) = (sq / alpha, sg * alpha);
    let mut h = M4::zeros();
    h.fixed_view_mut::<2, 2>(0, 0).copy_from(&sa);
    h.fixed_view_mut::<2, 2>(0, 2).copy_from(&(-sg));
    h.fixed_view_mut::<2, 2>(2, 0).copy_from(&(-sq));
    h.fixed_view_mut::<2, 2>(2, 2).copy_from(&(-sa.transpose()));
    let mut z = h;
    let mut scaling = true;
    let mut converged = false;
    for _ in 0..100 {
        let det = z.determinant();
        let inverse = z.try_inverse()?;
        let c = if scaling { det.abs().powf(-0.25) } else { 1.0 };
        let next = z * (0.5 * c) + inverse * (0.5 / c);
        let change = norm1_4(&(next - z));
        let size = norm1_4(&next);
        z = next;
        if change <= 1e-2 * size {
            scaling = false;
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return None;
    }
    let i2 = M2::identity();
    let mut lhs = nalgebra::Matrix4x2::<f64>::zeros();
    let mut rhs = nalgebra::Matrix4x2::<f64>::zeros();
    lhs.fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&z.fixed_view::<2, 2>(0, 2));
    lhs.fixed_view_mut::<2, 2>(2, 0)
        .copy_from(&(z.fixed_view::<2, 2>(2, 2) + i2));
    rhs.fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&(-(z.fixed_view::<2, 2>(0, 0) + i2)));
    rhs.fixed_view_mut::<2, 2>(2, 0)
        .copy_from(&(-z.fixed_view::<2, 2>(2, 0)));
    let qr = lhs.qr();
    let upper: M2 = qr.r();
    let zs = upper.solve_upper_triangular(&(qr.q().transpose() * rhs))?;
    let mut zs = (zs + zs.transpose()) * 0.5;
    // Newton-Kleinman check / refinement (the 2 x 2 Lyapunov equation through its 4 x 4 Kronecker
    // form, closed-form inverse).
    for _ in 0..4 {
        let za = zs * sa;
        let res = za.transpose() + za - zs * sg * zs + sq;
        let scale = za.norm() * 2.0 + (zs * sg * zs).norm() + sq.norm();
        if res.norm() <= f64::EPSILON * scale {
            break;
        }
        let f = sa - sg * zs; // closed loop; solve F' D + D F = -res
        let ft = f.transpose();
        let kron = M4::from_fn(|row, col| {
            let (i, j) = (row % 2, row / 2);
            let (k, l) = (col % 2, col / 2);
            (if j == l { ft[(i, k)] } else { 0.0 }) + (if i == k { f[(l, j)] } else { 0.0 })
        });
        let rhs = -nalgebra::Vector4::new(res[(0, 0)], res[(1, 0)], res[(0, 1)], res[(1, 1)]);
        let delta = kron.try_inverse()? * rhs;
        let dm = M2::new(delta[0], delta[2], delta[1], delta[3]);
        zs += (dm + dm.transpose()) * 0.5;
    }
    let y = M2::from_fn(|i, j| alpha * zs[(i, j)] / (d[i] * d[j]));
    let k = b.transpose() * y / r;
    // Closed-loop stability of the 2 x 2 A - B K: trace < 0 and determinant > 0.
    let closed = a - b * k;
    if !(closed.trace() < 0.0 && closed.determinant() > 0.0) {
        return None;
    }
    Some((y, k))
}

/// The DARE counterpart (bench-only): the library's structure-preserving doubling (SDA-1) on the
/// balanced, scaled block, then its Newton-Hewer check (the 2 x 2 Stein equation in Kronecker
/// form), on stack matrices.
pub fn dare_block_static(
    a: &M2,
    b: &nalgebra::Vector2<f64>,
    q: &M2,
    r: f64,
) -> Option<(M2, nalgebra::RowVector2<f64>)> {
    let g = b * b.transpose() / r;
    let d = balance2(a, &g, q);
    let sa = M2::from_fn(|i, j| a[(i, j)] * d[j] / d[i]);
    let sb = nalgebra::Vector2::new(b[0] / d[0], b[1] / d[1]);
    let sq = M2::from_fn(|i, j| q[(i, j)] * d[i] * d[j]);
    let sg = M2::from_fn(|i, j| g[(i, j)] / (d[i] * d[j]));
    let alpha = (sq.norm() / sg.norm()).sqrt();
    let (sq, sg, sr) = (sq / alpha, sg * alpha, r / alpha);
    let norm1 = |m: &M2| {
        m.column_iter()
            .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let sym = |m: M2| (m + m.transpose()) * 0.5;
    let (mut ak, mut gk, mut hk) = (sa, sg, sq);
    let mut converged = false;
    for _ in 0..100 {
        let w_inv = (M2::identity() + gk * hk).try_inverse()?;
        let (wa, wg) = (w_inv * ak, w_inv * gk);
        let h_next = sym(hk + ak.transpose() * hk * wa);
        let g_next = sym(gk + ak * wg * ak.transpose());
        let change = norm1(&(h_next - hk));
        let size = norm1(&h_next);
        ak *= wa;
        gk = g_next;
        hk = h_next;
        if change <= 1e-14 * size || size == 0.0 {
            converged = true;
            break;
        }
    }
    if !converged {
        return None;
    }
    let mut z = hk;
    for _ in 0..4 {
        let bz = sb.transpose() * z;
        let middle = sr + (bz * sb)[0];
        let k = bz * sa / middle;
        let res = sym(sa.transpose() * z * sa - z - (bz * sa).transpose() * k + sq);
        let scale = 2.0 * (sa.transpose() * z * sa).norm() + z.norm() + sq.norm();
        if res.norm() <= f64::EPSILON * scale {
            break;
        }
        let f = sa - sb * k; // solve F' D F - D = -res
        let ft = f.transpose();
        let kron = M4::from_fn(|row, col| {
            let (i, j) = (row % 2, row / 2);
            let (k, l) = (col % 2, col / 2);
            (if row == col { 1.0 } else { 0.0 }) - ft[(i, k)] * ft[(j, l)]
        });
        let rhs = nalgebra::Vector4::new(res[(0, 0)], res[(1, 0)], res[(0, 1)], res[(1, 1)]);
        let delta = kron.try_inverse()? * rhs;
        z += sym(M2::new(delta[0], delta[2], delta[1], delta[3]));
    }
    let y = M2::from_fn(|i, j| alpha * z[(i, j)] / (d[i] * d[j]));
    let by = b.transpose() * y;
    let k = by * a / (r + (by * b)[0]);
    // Schur stability of the 2 x 2 closed loop (Jury): |det| < 1 and |trace| < 1 + det.
    let closed = a - b * k;
    let (t, det) = (closed.trace(), closed.determinant());
    if !(det.abs() < 1.0 && t.abs() < 1.0 + det) {
        return None;
    }
    Some((y, k))
}

pub type BlockSolver =
    fn(&M2, &nalgebra::Vector2<f64>, &M2, f64) -> Option<(M2, nalgebra::RowVector2<f64>)>;

/// The paper's `lqr` through the prototype: three blocks, assembled into dynamic outputs as the
/// library returns them (so the output allocations are counted).
pub fn paper_static(
    solver: BlockSolver,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let mut x = DMatrix::zeros(6, 6);
    let mut gain = DMatrix::zeros(3, 6);
    for j in 0..3 {
        let s = 2 * j;
        let ab = M2::new(a[(s, s)], a[(s, s + 1)], a[(s + 1, s)], a[(s + 1, s + 1)]);
        let bb = nalgebra::Vector2::new(b[(s, j)], b[(s + 1, j)]);
        let qb = M2::new(q[(s, s)], q[(s, s + 1)], q[(s + 1, s)], q[(s + 1, s + 1)]);
        let (y, k) = solver(&ab, &bb, &qb, r[(j, j)])?;
        for i in 0..2 {
            for l in 0..2 {
                x[(s + i, s + l)] = y[(i, l)];
            }
            gain[(j, s + i)] = k[i];
        }
    }
    Some((gain, x))
}

pub fn paper_lqr_static(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    paper_static(care_block_static, a, b, q, r)
}
