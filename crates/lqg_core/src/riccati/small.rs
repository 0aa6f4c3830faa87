//! The fast path for small problems and blocks: one or two states, one or two inputs, no
//! descriptor, on nalgebra's stack matrices. It runs the dynamic solvers' own generic code
//! (`standard.rs`, `methods.rs`, `newton.rs`, `residual.rs`, the closed-loop eigenvalues and
//! Byers' condition estimate) at fixed sizes, where the LU factorisations are `lu::SmallLu`'s
//! straight loops; what is specific to it is kept here: picking a block out of the problem and
//! writing its answer back, and the Newton correction equations (and the condition estimate's
//! operator inverse), the 2 x 2 Lyapunov and Stein equations, solved directly through their
//! (at most 4 x 4) Kronecker form instead of by the sign iteration and Smith's doubling.
//!
//! It polls no cancellation check: its iterations are bounded and take microseconds at these
//! sizes.
//!
//! Every failure (no convergence, a singular matrix, an indefinite R, a non-stabilising result)
//! returns `None`; the caller then runs the dense solver on the same problem, so errors and
//! their diagnostics come from one place. A successful result agrees with the dense solver's to
//! rounding.

use nalgebra::{Complex, Const, DMatrix, DimMin, Matrix1, Matrix2, SMatrix};

use super::methods;
use super::newton::{newton_hewer, newton_kleinman, NewtonPolicy};
use super::residual::{residual_terms, Equation, ResidualTerms};
use super::standard::{ScaledOf, StandardOf};
use super::{diagnose::byers_estimate, Problem, SolveOptions, Time};
use crate::error::NEVER;
use crate::linalg;
use crate::lu::Factor;

type M<const R: usize, const C: usize> = SMatrix<f64, R, C>;

/// What a successful small solve adds to the caller's outputs.
pub(crate) struct Counts {
    pub iterations: usize,
    pub refinement_steps: usize,
    /// The block's share of the original equation's relative residual.
    pub residual: ResidualTerms,
    /// Byers' condition estimate of the block's solution, when asked for.
    pub condition: Option<f64>,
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
    if p.e.is_some() {
        return None;
    }
    let out = Outputs {
        states,
        inputs,
        x,
        gain,
        eigenvalues,
    };
    let condition = options.condition_estimate;
    match (states.len(), inputs.len()) {
        (1, 1) => solve_fixed::<1, 1, 2, 1>(time, p, condition, out),
        (1, 2) => solve_fixed::<1, 2, 2, 1>(time, p, condition, out),
        (2, 1) => solve_fixed::<2, 1, 4, 4>(time, p, condition, out),
        (2, 2) => solve_fixed::<2, 2, 4, 4>(time, p, condition, out),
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

/// N states, K inputs, H = 2N (the Hamiltonian's size), NN = N^2 (the Kronecker form's size).
fn solve_fixed<const N: usize, const K: usize, const H: usize, const NN: usize>(
    time: Time,
    p: &Problem,
    with_condition: bool,
    out: Outputs,
) -> Option<Counts>
where
    Const<H>: DimMin<Const<N>, Output = Const<N>>,
{
    debug_assert!(H == 2 * N && NN == N * N);
    let (st, inp) = (out.states, out.inputs);
    let a = M::<N, N>::from_fn(|i, j| p.a[(st[i], st[j])]);
    let b = M::<N, K>::from_fn(|i, k| p.b[(st[i], inp[k])]);
    let q = M::<N, N>::from_fn(|i, j| p.q[(st[i], st[j])]);
    let r = M::<K, K>::from_fn(|k, l| p.r[(inp[k], inp[l])]);
    let s = p.s.map(|s| M::<N, K>::from_fn(|i, k| s[(st[i], inp[k])]));

    let std = StandardOf::from_parts(a, b, &q, &r, s.as_ref(), None)?;
    if !std.r_definite {
        return None;
    }
    let scaled = ScaledOf::new(&std);
    let (z, iterations, refinement_steps) = match time {
        Time::Continuous => {
            let (mut z, iterations) = methods::sign_subspace(&scaled, Const::<H>, NEVER).ok()?;
            let steps = newton_kleinman(&scaled, &mut z, NewtonPolicy::REFINE, |f, c| {
                kronecker_solve::<N, NN>(f, c, false)
            });
            (z, iterations, steps)
        }
        Time::Discrete => {
            let (mut z, iterations) = methods::doubling(&scaled, NEVER).ok()?;
            let steps = newton_hewer(&scaled, &mut z, NewtonPolicy::REFINE, |f, c| {
                kronecker_solve::<N, NN>(f, c, true)
            });
            (z, iterations, steps)
        }
    };
    if !z.iter().all(|v| v.is_finite()) {
        return None;
    }
    let y = scaled.unscale(&z);
    let k_standard = std.gain_at(time, &y)?;
    let closed = std.a - std.b * k_standard;
    let mut lambda = [Complex::new(0.0, 0.0); N];
    if !eigenvalues(&closed, &mut lambda) || !lambda.iter().all(|l| time.stable(l)) {
        return None;
    }
    let gain = std.original_gain(k_standard);
    let x = std.original_solution(y);
    if !(x.iter().chain(gain.iter()).all(|v| v.is_finite())) {
        return None;
    }
    let condition = if with_condition {
        let inverse_at_identity =
            kronecker_solve::<N, NN>(&closed, &M::<N, N>::identity(), time == Time::Discrete);
        let norms = [q.norm(), a.norm(), std.g().norm(), x.norm()];
        Some(inverse_at_identity.map_or(f64::INFINITY, |omega| {
            byers_estimate(time, norms, omega.norm())
        }))
    } else {
        None
    };
    let equation = Equation {
        a: &a,
        b: &b,
        q: &q,
        r: &r,
        s: s.as_ref(),
        e: None,
    };
    let residual = residual_terms(time, &equation, &x);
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
        condition,
    })
}

/// Solve F' D + D F = -C (Lyapunov, `stein == false`) or F' D F - D = -C (Stein) through the
/// Kronecker form; D is symmetrised.
fn kronecker_solve<const N: usize, const NN: usize>(
    f: &M<N, N>,
    c: &M<N, N>,
    stein: bool,
) -> Option<M<N, N>> {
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
    let delta = Const::<NN>::lu_solve(&Const::<NN>::lu(kron)?, &rhs)?;
    if !delta.iter().all(|v| v.is_finite()) {
        return None;
    }
    let mut d = M::<N, N>::from_iterator(delta.iter().copied());
    linalg::symmetrize(&mut d);
    Some(d)
}

/// The eigenvalues of a 1 x 1 or 2 x 2 matrix by `linalg`'s Schur routine (at the concrete size);
/// false if it fails.
fn eigenvalues<const N: usize>(m: &M<N, N>, out: &mut [Complex<f64>; N]) -> bool {
    let mut copy = |values: &[Complex<f64>]| {
        out.copy_from_slice(values);
        true
    };
    match N {
        1 => linalg::eigenvalues_generic(&Matrix1::from_column_slice(m.as_slice()))
            .is_some_and(|v| copy(v.as_slice())),
        2 => linalg::eigenvalues_generic(&Matrix2::from_column_slice(m.as_slice()))
            .is_some_and(|v| copy(v.as_slice())),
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
            condition_estimate: counts.condition,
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
    use crate::error::NEVER;

    use crate::linalg::lcg as random;

    /// The small path agrees with the dense solver to rounding wherever both succeed, and
    /// fails only where the dense solver fails or needs its own fallbacks.
    #[test]
    fn small_path_matches_dense_solver() {
        let mut state = 99u64;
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
                    Time::Continuous => {
                        care::dense(&p, &Roles::RICCATI, &with_condition, true, NEVER)
                    }
                    Time::Discrete => {
                        dare::dense(&p, &Roles::RICCATI, &with_condition, true, NEVER)
                    }
                };
                let small = super::solve_whole(time, &p, &with_condition);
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
                        // The same estimate, with the operator inverted directly.
                        let small_cond = s.info.condition_estimate.unwrap();
                        assert!(
                            (small_cond - cond).abs()
                                <= (1e-6 + 100.0 * cond * f64::EPSILON) * cond,
                            "case {case} {time:?}: condition {small_cond:e} vs {cond:e}"
                        );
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
