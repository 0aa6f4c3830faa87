//! The fast path for small problems and blocks: one or two states, one or two inputs, no
//! descriptor. The same method as the dense solvers (`care.rs`, `dare.rs`) step for step --
//! removal of the cross term, power-of-two balancing with the same 5 % rule, scalar scaling, the
//! matrix sign iteration with determinant scaling and the same stopping tests (CARE) or SDA-1
//! doubling with the same test (DARE), the least-squares stable subspace, Newton refinement that
//! only accepts steps reducing the residual, and the closed-loop stability check -- on nalgebra's
//! stack matrices, with no heap allocation. Only the Newton correction equations are solved
//! differently: the 2 x 2 Lyapunov and Stein equations through their (at most 4 x 4) Kronecker
//! form, directly, instead of by the sign iteration and Smith's doubling.
//!
//! Every failure (no convergence, a singular matrix, a non-stabilising result) returns `None`;
//! the caller then runs the dense solver on the same problem, so errors and their diagnostics
//! come from one place. A successful result agrees with the dense solver's to rounding.

use nalgebra::{Complex, Const, DMatrix, DimMin, Matrix2, SMatrix, Schur};

use super::{balancing_factor, Problem, SolveOptions, Time};
use crate::linalg::MAX_SIGN_ITERATIONS;

const MAX_DOUBLING_STEPS: usize = 100;
const MAX_NEWTON_STEPS: usize = 8;

type M<const R: usize, const C: usize> = SMatrix<f64, R, C>;

/// What a successful small solve adds to the caller's outputs.
pub(crate) struct Counts {
    pub iterations: usize,
    pub refinement_steps: usize,
    /// The block's share of the original equation's relative residual.
    pub residual: ResidualTerms,
}

/// Squared Frobenius norms of the residual and of the equation's four terms (as
/// `relative_residual` in `mod.rs` forms them), for a block of a decoupled problem: the
/// residual of the assembled solution is block diagonal, so these add up over the blocks.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ResidualTerms {
    pub residual: f64,
    pub terms: [f64; 4],
}

impl ResidualTerms {
    pub fn add(&mut self, other: &ResidualTerms) {
        self.residual += other.residual;
        for (t, o) in self.terms.iter_mut().zip(other.terms) {
            *t += o;
        }
    }

    /// The relative residual, as `relative_residual` computes it.
    pub fn relative(&self) -> f64 {
        let residual = self.residual.sqrt();
        let scale: f64 = self.terms.iter().map(|t| t.sqrt()).sum();
        if scale == 0.0 {
            residual
        } else {
            residual / scale
        }
    }
}

/// Solve the sub-problem of `p` on the given states and inputs (all of them for a whole
/// problem) and write X, K and the closed-loop eigenvalues into the caller's outputs at those
/// indices; `None` (outputs untouched) when the problem is not small or anything fails.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    time: Time,
    p: &Problem,
    options: &SolveOptions,
    states: &[usize],
    inputs: &[usize],
    x: &mut DMatrix<f64>,
    gain: &mut DMatrix<f64>,
    eigenvalues: &mut Vec<Complex<f64>>,
) -> Option<Counts> {
    if p.e.is_some() || options.condition_estimate {
        return None;
    }
    let out = Outputs {
        states,
        inputs,
        x,
        gain,
        eigenvalues,
    };
    match (states.len(), inputs.len()) {
        (1, 1) => solve_fixed::<1, 1, 2, 1>(time, p, out),
        (1, 2) => solve_fixed::<1, 2, 2, 1>(time, p, out),
        (2, 1) => solve_fixed::<2, 1, 4, 4>(time, p, out),
        (2, 2) => solve_fixed::<2, 2, 4, 4>(time, p, out),
        _ => None,
    }
}

struct Outputs<'a> {
    states: &'a [usize],
    inputs: &'a [usize],
    x: &'a mut DMatrix<f64>,
    gain: &'a mut DMatrix<f64>,
    eigenvalues: &'a mut Vec<Complex<f64>>,
}

/// The scaled standard problem (as `Scaled` in `mod.rs`).
struct Scaled<const N: usize, const K: usize> {
    a: M<N, N>,
    b: M<N, K>,
    q: M<N, N>,
    r: M<K, K>,
    g: M<N, N>,
}

/// N states, K inputs, H = 2N (the Hamiltonian's size), NN = N^2 (the Kronecker form's size).
fn solve_fixed<const N: usize, const K: usize, const H: usize, const NN: usize>(
    time: Time,
    p: &Problem,
    out: Outputs,
) -> Option<Counts>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
    Const<H>: DimMin<Const<H>, Output = Const<H>> + DimMin<Const<N>, Output = Const<N>>,
    Const<NN>: DimMin<Const<NN>, Output = Const<NN>>,
{
    debug_assert!(H == 2 * N && NN == N * N);
    let (st, inp) = (out.states, out.inputs);
    let a = M::<N, N>::from_fn(|i, j| p.a[(st[i], st[j])]);
    let b = M::<N, K>::from_fn(|i, k| p.b[(st[i], inp[k])]);
    let q_original = M::<N, N>::from_fn(|i, j| p.q[(st[i], st[j])]);
    let r = M::<K, K>::from_fn(|k, l| p.r[(inp[k], inp[l])]);
    let s_block = p.s.map(|s| M::<N, K>::from_fn(|i, k| s[(st[i], inp[k])]));
    let mut q = q_original;

    // The standard problem (`Standard::new`).
    let r_inverse = r.cholesky()?.inverse();
    let mut a_std = a;
    let cross_gain = s_block.map(|s| {
        let k = r_inverse * s.transpose();
        a_std -= b * k;
        q -= s * k;
        k
    });
    symmetrize(&mut q);
    let mut g = b * r_inverse * b.transpose();
    symmetrize(&mut g);

    // Balancing and scaling (`Scaled::new`).
    let d = balance(&a_std, &g, &q);
    let sa = M::<N, N>::from_fn(|i, j| a_std[(i, j)] * d[j] / d[i]);
    let sb = M::<N, K>::from_fn(|i, j| b[(i, j)] / d[i]);
    let sq = M::<N, N>::from_fn(|i, j| q[(i, j)] * d[i] * d[j]);
    let sg = M::<N, N>::from_fn(|i, j| g[(i, j)] / (d[i] * d[j]));
    let (q_norm, g_norm) = (sq.norm(), sg.norm());
    let alpha = if q_norm > 0.0 && g_norm > 0.0 {
        (q_norm / g_norm).sqrt()
    } else {
        1.0
    };
    let scaled = Scaled {
        a: sa,
        b: sb,
        q: sq / alpha,
        r: r / alpha,
        g: sg * alpha,
    };

    let (z, iterations, refinement_steps) = match time {
        Time::Continuous => {
            let (mut z, iterations) = care_sign::<N, K, H>(&scaled)?;
            let steps = newton_kleinman::<N, K, NN>(&scaled, &mut z);
            (z, iterations, steps)
        }
        Time::Discrete => {
            let (mut z, iterations) = doubling::<N, K>(&scaled)?;
            let steps = newton_hewer::<N, K, NN>(&scaled, &mut z);
            (z, iterations, steps)
        }
    };
    if !z.iter().all(|v| v.is_finite()) {
        return None;
    }

    // Back to the standard problem (`Scaled::unscale`, `Standard::standard_gain`).
    let y = M::<N, N>::from_fn(|i, j| alpha * z[(i, j)] / (d[i] * d[j]));
    let by = b.transpose() * y;
    let k_standard = match time {
        Time::Continuous => r_inverse * by,
        Time::Discrete => {
            let mut denominator = r + by * b;
            symmetrize(&mut denominator);
            denominator.cholesky()?.solve(&(by * a_std))
        }
    };
    // The closed-loop check (`checked_closed_loop`).
    let closed = a_std - b * k_standard;
    let mut lambda = [Complex::new(0.0, 0.0); N];
    if !small_eigenvalues(closed.as_slice(), &mut lambda) {
        return None;
    }
    let stable = lambda.iter().all(|l| match time {
        Time::Continuous => l.re < 0.0,
        Time::Discrete => l.norm() < 1.0,
    });
    if !stable {
        return None;
    }
    let gain = match cross_gain {
        Some(cross) => k_standard + cross,
        None => k_standard,
    };
    let mut x = y;
    symmetrize(&mut x);
    if !(x.iter().chain(gain.iter()).all(|v| v.is_finite())) {
        return None;
    }
    let residual = original_residual(time, &a, &b, &q_original, &r, s_block.as_ref(), &x);
    for (i, &si) in st.iter().enumerate() {
        for (j, &sj) in st.iter().enumerate() {
            out.x[(si, sj)] = x[(i, j)];
        }
        for (k, &uk) in inp.iter().enumerate() {
            out.gain[(uk, si)] = gain[(k, i)];
        }
    }
    out.eigenvalues.extend_from_slice(&lambda);
    Some(Counts {
        iterations,
        refinement_steps,
        residual,
    })
}

/// `relative_residual`'s terms for one block in the original coordinates (no descriptor).
fn original_residual<const N: usize, const K: usize>(
    time: Time,
    a: &M<N, N>,
    b: &M<N, K>,
    q: &M<N, N>,
    r: &M<K, K>,
    s: Option<&M<N, K>>,
    x: &M<N, N>,
) -> ResidualTerms {
    let (t1, t2, coupling, middle) = match time {
        Time::Continuous => (a.transpose() * x, x.transpose() * a, x * b, *r),
        Time::Discrete => (
            a.transpose() * x * a,
            *x,
            a.transpose() * x * b,
            r + b.transpose() * x * b,
        ),
    };
    let coupling = match s {
        Some(s) => coupling + s,
        None => coupling,
    };
    let Some(chol) = middle.cholesky() else {
        return ResidualTerms {
            residual: f64::INFINITY,
            terms: [1.0; 4],
        };
    };
    let t3 = coupling * chol.solve(&coupling.transpose());
    let residual = match time {
        Time::Continuous => t1 + t2 - t3 + q,
        Time::Discrete => t1 - t2 - t3 + q,
    };
    ResidualTerms {
        residual: residual.norm_squared(),
        terms: [
            t1.norm_squared(),
            t2.norm_squared(),
            t3.norm_squared(),
            q.norm_squared(),
        ],
    }
}

fn symmetrize<const N: usize>(m: &mut M<N, N>) {
    for j in 0..N {
        for i in (j + 1)..N {
            let mean = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = mean;
            m[(j, i)] = mean;
        }
    }
}

fn norm1<const R: usize, const C: usize>(m: &M<R, C>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `balance` in `mod.rs`, on stack matrices.
fn balance<const N: usize>(a: &M<N, N>, g: &M<N, N>, q: &M<N, N>) -> [f64; N] {
    let (a, g, q) = (a.abs(), g.abs(), q.abs());
    let mut d = [1.0; N];
    for _sweep in 0..40 {
        let mut changed = false;
        for i in 0..N {
            let (mut up, mut down) = (0.0, 0.0);
            for k in 0..N {
                if k != i {
                    up += a[(k, i)] * d[i] / d[k] + q[(i, k)] * d[i] * d[k];
                    down += a[(i, k)] * d[k] / d[i] + g[(i, k)] / (d[i] * d[k]);
                }
            }
            let up2 = q[(i, i)] * d[i] * d[i];
            let down2 = g[(i, i)] / (d[i] * d[i]);
            let (grow, shrink) = (up + up2, down + down2);
            if grow == 0.0 || shrink == 0.0 || !(grow.is_finite() && shrink.is_finite()) {
                continue;
            }
            let Some((exponent, f)) = balancing_factor(shrink / grow) else {
                continue;
            };
            let norm_after = up * f + up2 * f * f + down / f + down2 / (f * f);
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

/// LU factorisation with partial pivoting of a stack matrix, the same arithmetic as nalgebra's
/// `LU` (first largest pivot, multipliers by the reciprocal pivot, the same substitutions), in
/// straight loops over the fixed size; `None` on an exactly zero pivot (where nalgebra's solves
/// fail).
struct SmallLu<const S: usize> {
    /// Row-major packed factors (unit lower L below the diagonal, U on and above it).
    lu: [[f64; S]; S],
    swaps: [usize; S],
}

impl<const S: usize> SmallLu<S> {
    fn new(m: M<S, S>) -> Option<Self> {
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

    fn pivot(&self, i: usize) -> f64 {
        self.lu[i][i]
    }

    fn solve<const C: usize>(&self, b: &M<S, C>) -> M<S, C> {
        let mut out = M::<S, C>::zeros();
        for k in 0..C {
            let mut x = [0.0; S];
            for (i, v) in x.iter_mut().enumerate() {
                *v = b[(i, k)];
            }
            for (i, &piv) in self.swaps.iter().enumerate() {
                x.swap(i, piv);
            }
            for i in 0..S {
                let coeff = x[i];
                for (xr, row) in x[i + 1..].iter_mut().zip(&self.lu[i + 1..]) {
                    *xr += -coeff * row[i];
                }
            }
            for i in (0..S).rev() {
                let coeff = x[i] / self.lu[i][i];
                x[i] = coeff;
                for (xr, row) in x[..i].iter_mut().zip(&self.lu[..i]) {
                    *xr += -coeff * row[i];
                }
            }
            for (i, v) in x.iter().enumerate() {
                out[(i, k)] = *v;
            }
        }
        out
    }
}

/// `linalg::inverse_and_log_det` on a stack matrix.
fn inverse_and_log_det<const S: usize>(m: &M<S, S>, with_log: bool) -> Option<(M<S, S>, f64)> {
    let lu = SmallLu::new(*m)?;
    let log_det = crate::linalg::pivot_log_det(S, |i| lu.pivot(i), with_log)?;
    let inverse = lu.solve(&M::<S, S>::identity());
    inverse
        .iter()
        .all(|v| v.is_finite())
        .then_some((inverse, log_det))
}

/// The sign iteration of `linalg::matrix_sign` on the scaled Hamiltonian, then the stable
/// subspace by least squares (as in `care::dense`): the scaled solution and the iteration count.
fn care_sign<const N: usize, const K: usize, const H: usize>(
    s: &Scaled<N, K>,
) -> Option<(M<N, N>, usize)>
where
    Const<H>: DimMin<Const<H>, Output = Const<H>> + DimMin<Const<N>, Output = Const<N>>,
{
    let mut z = M::<H, H>::zeros();
    z.fixed_view_mut::<N, N>(0, 0).copy_from(&s.a);
    z.fixed_view_mut::<N, N>(0, N).copy_from(&(-s.g));
    z.fixed_view_mut::<N, N>(N, 0).copy_from(&(-s.q));
    z.fixed_view_mut::<N, N>(N, N)
        .copy_from(&(-s.a.transpose()));
    let size_h = H as f64;
    let mut scaling = true;
    let mut previous_change = f64::INFINITY;
    let mut converged = None;
    for iteration in 1..=MAX_SIGN_ITERATIONS {
        let (inverse, log_det) = inverse_and_log_det(&z, scaling)?;
        let c = if scaling {
            (-log_det / size_h).exp()
        } else {
            1.0
        };
        let next = (z * (0.5 * c)) + (inverse * (0.5 / c));
        let change = norm1(&(next - z));
        let size = norm1(&next);
        z = next;
        if change <= 1e-2 * size {
            scaling = false;
        }
        if change <= 1e-13 * size || (change <= 1e-7 * size && change >= 0.5 * previous_change) {
            converged = Some(iteration);
            break;
        }
        if !size.is_finite() {
            break;
        }
        previous_change = change;
    }
    let iterations = converged?;
    let identity = M::<N, N>::identity();
    let mut lhs = M::<H, N>::zeros();
    let mut rhs = M::<H, N>::zeros();
    lhs.fixed_view_mut::<N, N>(0, 0)
        .copy_from(&z.fixed_view::<N, N>(0, N));
    lhs.fixed_view_mut::<N, N>(N, 0)
        .copy_from(&(z.fixed_view::<N, N>(N, N) + identity));
    rhs.fixed_view_mut::<N, N>(0, 0)
        .copy_from(&(-(z.fixed_view::<N, N>(0, 0) + identity)));
    rhs.fixed_view_mut::<N, N>(N, 0)
        .copy_from(&(-z.fixed_view::<N, N>(N, 0)));
    let qr = lhs.qr();
    let upper: M<N, N> = qr.r();
    let largest = upper.diagonal().amax();
    let rank_floor = largest * 1e3 * f64::EPSILON * N as f64;
    if upper.diagonal().iter().any(|d| d.abs() <= rank_floor) {
        return None;
    }
    let q: M<H, N> = qr.q();
    let mut solution = upper.solve_upper_triangular(&(q.transpose() * rhs))?;
    symmetrize(&mut solution);
    Some((solution, iterations))
}

/// The scaled CARE residual (`care::residual`).
fn care_residual<const N: usize, const K: usize>(s: &Scaled<N, K>, z: &M<N, N>) -> M<N, N> {
    let za = z * s.a;
    let mut r = za.transpose() + za - z * s.g * z + s.q;
    symmetrize(&mut r);
    r
}

/// Solve F' D + D F = -C (Lyapunov, `stein == false`) or F' D F - D = -C (Stein) through the
/// Kronecker form; D is symmetrised.
fn kronecker_solve<const N: usize, const NN: usize>(
    f: &M<N, N>,
    c: &M<N, N>,
    stein: bool,
) -> Option<M<N, N>>
where
    Const<NN>: DimMin<Const<NN>, Output = Const<NN>>,
{
    let kron = M::<NN, NN>::from_fn(|row, col| {
        let (i, j) = (row % N, row / N);
        let (k, l) = (col % N, col / N);
        if stein {
            // vec(D - F' D F) = vec(C)
            (if row == col { 1.0 } else { 0.0 }) - f[(k, i)] * f[(l, j)]
        } else {
            // vec(F' D + D F) = -vec(C)
            (if j == l { f[(k, i)] } else { 0.0 }) + (if i == k { f[(l, j)] } else { 0.0 })
        }
    });
    let sign = if stein { 1.0 } else { -1.0 };
    let rhs = nalgebra::SVector::<f64, NN>::from_iterator(c.iter().map(|v| sign * v));
    let delta = SmallLu::new(kron)?.solve(&rhs);
    if !delta.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut d = M::<N, N>::from_iterator(delta.iter().copied());
    symmetrize(&mut d);
    Some(d)
}

/// `care::newton_kleinman`: steps that do not reduce the residual are rejected.
fn newton_kleinman<const N: usize, const K: usize, const NN: usize>(
    s: &Scaled<N, K>,
    z: &mut M<N, N>,
) -> usize
where
    Const<NN>: DimMin<Const<NN>, Output = Const<NN>>,
{
    let mut res = care_residual(s, z);
    let mut res_norm = res.norm();
    let q_norm = s.q.norm();
    let mut steps = 0;
    for _ in 0..MAX_NEWTON_STEPS {
        let scale = (*z * s.a).norm() * 2.0 + (*z * s.g * *z).norm() + q_norm;
        if res_norm <= f64::EPSILON * scale {
            break;
        }
        let closed = s.a - s.g * *z;
        let Some(delta) = kronecker_solve::<N, NN>(&closed, &res, false) else {
            break;
        };
        let candidate = *z + delta;
        let candidate_res = care_residual(s, &candidate);
        let candidate_norm = candidate_res.norm();
        if candidate_norm.is_nan() || candidate_norm >= res_norm {
            break;
        }
        *z = candidate;
        res = candidate_res;
        res_norm = candidate_norm;
        steps += 1;
    }
    steps
}

/// `dare::doubling` (SDA-1).
fn doubling<const N: usize, const K: usize>(s: &Scaled<N, K>) -> Option<(M<N, N>, usize)>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let identity = M::<N, N>::identity();
    let (mut a, mut g, mut h) = (s.a, s.g, s.q);
    for iteration in 1..=MAX_DOUBLING_STEPS {
        let lu = SmallLu::new(identity + g * h)?;
        let (wa, wg) = (lu.solve(&a), lu.solve(&g));
        let mut h_next = h + a.transpose() * h * wa;
        let mut g_next = g + a * wg * a.transpose();
        symmetrize(&mut h_next);
        symmetrize(&mut g_next);
        let change = norm1(&(h_next - h));
        let size = norm1(&h_next);
        a *= wa;
        g = g_next;
        h = h_next;
        if !size.is_finite() {
            return None;
        }
        if change <= 1e-14 * size || size == 0.0 {
            return Some((h, iteration));
        }
    }
    None
}

/// The scaled DARE residual and the gain at Z (`dare::residual`).
fn dare_residual<const N: usize, const K: usize>(
    s: &Scaled<N, K>,
    z: &M<N, N>,
) -> Option<(M<N, N>, M<K, N>)> {
    let bz = s.b.transpose() * z;
    let mut middle = s.r + bz * s.b;
    symmetrize(&mut middle);
    let bza = bz * s.a;
    let k = middle.cholesky()?.solve(&bza);
    let aza = s.a.transpose() * z * s.a;
    let mut res = aza - z - bza.transpose() * k + s.q;
    symmetrize(&mut res);
    Some((res, k))
}

/// `dare::newton_hewer`: steps that do not reduce the residual are rejected.
fn newton_hewer<const N: usize, const K: usize, const NN: usize>(
    s: &Scaled<N, K>,
    z: &mut M<N, N>,
) -> usize
where
    Const<NN>: DimMin<Const<NN>, Output = Const<NN>>,
{
    let Some((mut res, mut k)) = dare_residual(s, z) else {
        return 0;
    };
    let mut res_norm = res.norm();
    let q_norm = s.q.norm();
    let mut steps = 0;
    for _ in 0..MAX_NEWTON_STEPS {
        let scale = 2.0 * (s.a.transpose() * *z * s.a).norm() + z.norm() + q_norm;
        if res_norm <= f64::EPSILON * scale {
            break;
        }
        let closed = s.a - s.b * k;
        let Some(delta) = kronecker_solve::<N, NN>(&closed, &res, true) else {
            break;
        };
        let candidate = *z + delta;
        let Some((candidate_res, candidate_k)) = dare_residual(s, &candidate) else {
            break;
        };
        let candidate_norm = candidate_res.norm();
        if candidate_norm.is_nan() || candidate_norm >= res_norm {
            break;
        }
        *z = candidate;
        res = candidate_res;
        k = candidate_k;
        res_norm = candidate_norm;
        steps += 1;
    }
    steps
}

/// Eigenvalues of a 1 x 1 or 2 x 2 matrix (column-major `m`) by the same Schur routine and
/// tolerances as `linalg::eigenvalues`; false if it fails.
fn small_eigenvalues(m: &[f64], out: &mut [Complex<f64>]) -> bool {
    match out.len() {
        1 => {
            out[0] = Complex::new(m[0], 0.0);
            m[0].is_finite()
        }
        2 => {
            let matrix = Matrix2::from_column_slice(m);
            let budget = 30 * 10;
            for tolerance in [8.0 * f64::EPSILON, 1e-14, 1e-12] {
                if let Some(schur) = Schur::try_new(matrix, tolerance, budget) {
                    let values = schur.complex_eigenvalues();
                    out.copy_from_slice(values.as_slice());
                    return true;
                }
            }
            false
        }
        _ => false,
    }
}

/// A whole problem with at most two states and two inputs, or `None` (not small, or failed).
pub(crate) fn solve_whole(
    time: Time,
    p: &Problem,
    options: &SolveOptions,
) -> Option<super::RiccatiSolution> {
    const INDICES: [usize; 2] = [0, 1];
    let (n, m) = (p.a.nrows(), p.b.ncols());
    if n > 2 || m > 2 || n == 0 || m == 0 {
        return None;
    }
    let mut x = DMatrix::zeros(n, n);
    let mut gain = DMatrix::zeros(m, n);
    let mut eigenvalues = Vec::with_capacity(n);
    let counts = solve(
        time,
        p,
        options,
        &INDICES[..n],
        &INDICES[..m],
        &mut x,
        &mut gain,
        &mut eigenvalues,
    )?;
    Some(super::RiccatiSolution {
        info: super::SolveInfo {
            relative_residual: counts.residual.relative(),
            condition_estimate: None,
            iterations: counts.iterations,
            refinement_steps: counts.refinement_steps,
        },
        x,
        gain,
        closed_loop_eigenvalues: eigenvalues,
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    use super::super::{care, dare, Problem, Roles, SolveOptions, Time};

    fn random(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// The small path agrees with the dense solver to rounding wherever both succeed, and
    /// fails only where the dense solver fails or needs its own fallbacks.
    #[test]
    fn small_path_matches_dense_solver() {
        let mut state = 99u64;
        let options = SolveOptions::default();
        let with_condition = SolveOptions {
            condition_estimate: true,
            ..SolveOptions::default()
        };
        let mut worst: f64 = 0.0;
        let (mut compared, mut fell_back) = (0, 0);
        for case in 0..400 {
            let n = 1 + case % 2;
            let m = 1 + (case / 2) % 2;
            let with_cross = case % 5 == 0;
            let scale = 10f64.powi((case % 7) as i32 - 3);
            let a = DMatrix::from_fn(n, n, |_, _| 3.0 * random(&mut state) * scale);
            let b = DMatrix::from_fn(n, m, |_, _| random(&mut state) / scale);
            let mq = DMatrix::from_fn(n, n, |_, _| random(&mut state));
            let q = &mq * mq.transpose() + DMatrix::identity(n, n) * 1e-3;
            let mr = DMatrix::from_fn(m, m, |_, _| random(&mut state));
            let r = (&mr * mr.transpose() + DMatrix::identity(m, m)) * 1e-2;
            let s = DMatrix::from_fn(n, m, |_, _| 0.01 * random(&mut state));
            let p = Problem {
                a: &a,
                b: &b,
                q: &q,
                r: &r,
                s: with_cross.then_some(&s),
                e: None,
            };
            for time in [Time::Continuous, Time::Discrete] {
                let dense = match time {
                    Time::Continuous => care::dense(&p, &Roles::RICCATI, &with_condition, true),
                    Time::Discrete => dare::dense(&p, &Roles::RICCATI, &with_condition, true),
                };
                let small = super::solve_whole(time, &p, &options);
                match (dense, small) {
                    (Ok(d), Some(s)) => {
                        let dx = (&d.x - &s.x).norm() / d.x.norm().max(1e-300);
                        let dk = (&d.gain - &s.gain).norm() / d.gain.norm().max(1e-300);
                        // Agreement to rounding times the conditioning of X.
                        let cond = d.info.condition_estimate.unwrap_or(f64::INFINITY).max(1.0);
                        let bound = 1e-13 + 100.0 * cond * f64::EPSILON;
                        assert!(
                            dx <= bound && dk <= bound,
                            "case {case} {time:?}: {dx:e} {dk:e}, condition {cond:e}"
                        );
                        worst = worst.max(dx.max(dk) / (cond * f64::EPSILON));
                        assert!(
                            cond > 1e8
                                || s.info.relative_residual
                                    <= 2.0 * d.info.relative_residual + 1e-14,
                            "case {case} {time:?}: {:e} vs {:e}, cond {:e}, it {} {}, newton {} {} {a} {b} {q} {r}",
                            s.info.relative_residual,
                            d.info.relative_residual,
                            d.info.condition_estimate.unwrap_or(0.0), s.info.iterations, d.info.iterations, s.info.refinement_steps, d.info.refinement_steps
                        );
                        let mut ls: Vec<_> = s.closed_loop_eigenvalues.clone();
                        let mut ld: Vec<_> = d.closed_loop_eigenvalues.clone();
                        let key = |l: &nalgebra::Complex<f64>| (l.re, l.im);
                        ls.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
                        ld.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
                        for (x, y) in ls.iter().zip(&ld) {
                            let tolerance = bound.max(1e-9) * (1.0 + y.norm());
                            assert!((x - y).norm() <= tolerance, "case {case}: {x} {y}");
                        }
                        compared += 1;
                    }
                    (Err(e), Some(_)) => {
                        panic!("case {case} {time:?}: dense fails ({e}), small not")
                    }
                    (_, None) => fell_back += 1,
                }
            }
        }
        println!(
            "compared {compared}, fell back {fell_back}, worst difference / (cond eps) {worst:.2}"
        );
        assert!(
            compared >= 700,
            "compared {compared}, fell back {fell_back}"
        );
    }
}
