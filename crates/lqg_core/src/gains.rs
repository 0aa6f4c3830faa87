//! Optimal gains: `lqr`, `dlqr`, `lqe`, `dlqe` (filter and predictor form) and `lqi`, with the
//! conventions of python-control and MATLAB (K, S, E = gain, Riccati solution, closed-loop
//! eigenvalues). The estimator gains come from the dual Riccati equations.

use nalgebra::{Complex, DMatrix};

use crate::error::{cancellable, Cancel, LqgError, NoSolution, Result};
use crate::riccati::{self, Problem, RiccatiSolution, Roles, SolveInfo, SolveOptions};
use crate::tolerances as tol;
use crate::{linalg, validate};

/// A gain with the Riccati solution behind it.
#[derive(Debug, Clone)]
pub struct Gain {
    /// The gain: K for a regulator (u = -K x), L or M for an estimator.
    pub gain: DMatrix<f64>,
    /// The stabilising Riccati solution (S of python-control's `lqr`, P of `lqe`).
    pub solution: DMatrix<f64>,
    /// Closed-loop eigenvalues: of A - B K for a regulator, of A - L C for an estimator.
    pub eigenvalues: Vec<Complex<f64>>,
    pub info: SolveInfo,
}

impl From<RiccatiSolution> for Gain {
    fn from(s: RiccatiSolution) -> Self {
        Gain {
            gain: s.gain,
            solution: s.x,
            eigenvalues: s.closed_loop_eigenvalues,
            info: s.info,
        }
    }
}

/// A regulator `$plain(A, B, Q, R, N)` by the Riccati solver `$solve`, which checks everything
/// else `solve_care` / `solve_dare` check (R positive definite included).
macro_rules! regulator {
    ($(#[$doc:meta])* $plain:ident, $cancellable:ident, $solve:path) => {
        cancellable! {
            $(#[$doc])*
            $plain, $cancellable in "in every iteration of the Riccati solver" (
                a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>,
                n: Option<&DMatrix<f64>>; cancel
            ) -> Gain {
                let (order, inputs) = validate::state_input(["A", "B"], a, b)?;
                validate::positive_semidefinite("Q", q, order)?;
                validate::positive_definite("R", r, inputs)?;
                if let Some(n) = n {
                    validate::shape("N", n, order, inputs)?;
                }
                let p = Problem { a, b, q, r, s: n, e: None };
                Ok($solve(&p, &Roles::REGULATOR, &SolveOptions::default(), cancel)?.into())
            }
        }
    };
}

regulator!(
    /// Continuous LQR: minimises integral of x'Qx + u'Ru + 2x'Nu for dx/dt = Ax + Bu; u = -Kx.
    lqr, lqr_cancellable, riccati::solve_care_validated
);
regulator!(
    /// Discrete LQR: minimises sum of x'Qx + u'Ru + 2x'Nu for x+ = Ax + Bu; u = -Kx.
    dlqr, dlqr_cancellable, riccati::solve_dare_validated
);

/// The estimators' model: dx/dt = Ax + Bu + Gw (or x+ = ...), y = Cx + v, E[ww'] = W, E[vv'] = V,
/// E[wv'] = N.
struct NoiseModel<'a> {
    a: &'a DMatrix<f64>,
    g: &'a DMatrix<f64>,
    c: &'a DMatrix<f64>,
    w: &'a DMatrix<f64>,
    v: &'a DMatrix<f64>,
    n: Option<&'a DMatrix<f64>>,
}

/// The dual (filter) problem's data: A', C', G W G', V, G N.
struct Dual {
    at: DMatrix<f64>,
    ct: DMatrix<f64>,
    gwg: DMatrix<f64>,
    v: DMatrix<f64>,
    gn: Option<DMatrix<f64>>,
}

const DUAL_ROLES: Roles = Roles {
    a: "A'",
    b: "C'",
    q: "G W G'",
    r: "V",
    s: "G N",
    e: "E",
};

fn dual_problem(model: &NoiseModel) -> Result<Dual> {
    let NoiseModel { a, g, c, w, v, n } = *model;
    let (_, disturbances, outputs) = validate::model(["A", "G", "C"], a, g, c)?;
    validate::positive_semidefinite("W", w, disturbances)?;
    validate::positive_definite("V", v, outputs)?;
    if let Some(n) = n {
        validate::shape("N", n, disturbances, outputs)?;
    }
    let (gwg, gn) = riccati::dual_weights(g, w, n);
    Ok(Dual {
        at: a.transpose(),
        ct: c.transpose(),
        gwg,
        v: v.clone(),
        gn,
    })
}

impl Dual {
    fn problem(&self) -> Problem<'_> {
        Problem {
            a: &self.at,
            b: &self.ct,
            q: &self.gwg,
            r: &self.v,
            s: self.gn.as_ref(),
            e: None,
        }
    }
}

/// Restate the dual problem's structural failures in the estimator's own terms.
fn estimator_error(e: LqgError) -> LqgError {
    match e {
        LqgError::NoStabilizingSolution(NoSolution::NotStabilizable { re, im, .. }) => {
            NoSolution::NotDetectable {
                q: "C",
                a: "A",
                re,
                im,
            }
            .into()
        }
        LqgError::NoStabilizingSolution(NoSolution::NotDetectable { re, im, .. }) => {
            NoSolution::NotStabilizable {
                a: "A",
                b: "G W^1/2",
                re,
                im,
            }
            .into()
        }
        other => other,
    }
}

/// A Riccati solver as the estimators call it.
type Solver = fn(&Problem, &Roles, &SolveOptions, Cancel) -> Result<RiccatiSolution>;

/// The solution of the dual (filter) Riccati equation by `solve`, its failures restated in the
/// estimator's terms.
fn dual_solution(solve: Solver, dual: Result<Dual>, cancel: Cancel) -> Result<RiccatiSolution> {
    let options = SolveOptions::default();
    solve(&dual?.problem(), &DUAL_ROLES, &options, cancel).map_err(estimator_error)
}

/// An estimator `$plain(A, G, C, W, V, N)`: the dual (filter) Riccati equation solved by `$solve`,
/// its failures restated in the estimator's terms, and the gains made from its solution by
/// `$gains(solution, &model)`.
macro_rules! estimator {
    ($(#[$doc:meta])* $plain:ident, $cancellable:ident -> $out:ty, $solve:path, $gains:path) => {
        cancellable! {
            $(#[$doc])*
            $plain, $cancellable in "in every iteration of the Riccati solver" (
                a: &DMatrix<f64>, g: &DMatrix<f64>, c: &DMatrix<f64>, w: &DMatrix<f64>,
                v: &DMatrix<f64>, n: Option<&DMatrix<f64>>; cancel
            ) -> $out {
                let model = NoiseModel { a, g, c, w, v, n };
                let s = dual_solution($solve, dual_problem(&model), cancel)?;
                $gains(s, &model)
            }
        }
    };
}

/// The Kalman-Bucy gain and covariance from the dual regulator's solution.
fn kalman_bucy(s: RiccatiSolution, _: &NoiseModel) -> Result<Gain> {
    Ok(Gain {
        gain: s.gain.transpose(),
        solution: s.x,
        eigenvalues: s.closed_loop_eigenvalues,
        info: s.info,
    })
}

estimator!(
    /// Continuous Kalman(-Bucy) gain for dx/dt = Ax + Bu + Gw, y = Cx + v, E[ww'] = W, E[vv'] = V,
    /// E[wv'] = N: L = (P C' + G N) V^-1 with P the steady-state error covariance.
    lqe, lqe_cancellable -> Gain, riccati::solve_care_cancellable, kalman_bucy
);

/// The discrete Kalman filter's steady state for x+ = Ax + Bu + Gw, y = Cx + v.
#[derive(Debug, Clone)]
pub struct DiscreteEstimator {
    /// Filter (current-estimate) gain M = P C' (C P C' + V)^-1: x[k|k] = x[k|k-1] + M (y - C x[k|k-1]).
    pub filter_gain: DMatrix<f64>,
    /// Predictor gain L = (A P C' + G N)(C P C' + V)^-1 (= A M without cross covariance):
    /// x[k+1|k] = A x[k|k-1] + B u + L (y - C x[k|k-1]).
    pub predictor_gain: DMatrix<f64>,
    /// Steady-state prior (one-step prediction) error covariance P.
    pub prior_covariance: DMatrix<f64>,
    /// Steady-state posterior covariance (I - M C) P.
    pub posterior_covariance: DMatrix<f64>,
    /// Eigenvalues of A - L C (the predictor's error dynamics).
    pub eigenvalues: Vec<Complex<f64>>,
    pub info: SolveInfo,
}

/// The discrete filter's gains and covariances from the dual regulator's solution.
fn discrete_filter(s: RiccatiSolution, model: &NoiseModel) -> Result<DiscreteEstimator> {
    let NoiseModel { a, c, v, n, .. } = *model;
    let p = s.x;
    let mut innovation = c * &p * c.transpose() + v;
    crate::linalg::symmetrize(&mut innovation);
    let chol = innovation
        .clone()
        .cholesky()
        .ok_or(LqgError::NotPositiveDefinite { name: "C P C' + V" })?;
    // Where the float64 solve with C P C' + V would lose digits, the accurate one.
    let outputs = c.nrows() as f64;
    let filter_gain = if linalg::skeel_condition(&innovation) > tol::POLISH_FACTOR * outputs {
        riccati::filter_gain(&p, c, v)
    } else {
        None
    };
    let filter_gain = filter_gain.unwrap_or_else(|| chol.solve(&(c * &p)).transpose());
    if n.is_none() {
        // The filter's error dynamics (I - M C) A, which have the eigenvalues of A - A M C
        // (= A - L C exactly): M itself must give a stable filter.
        let closed = a - a * &filter_gain * c;
        let eigenvalues = linalg::eigenvalues(&closed);
        if let Some(l) = eigenvalues.iter().find(|l| l.norm() >= 1.0) {
            return Err(NoSolution::NotStabilizing { re: l.re, im: l.im }.into());
        }
        if eigenvalues.is_empty() {
            return Err(NoSolution::Breakdown {
                method: "filter gain check",
                reason: "the eigenvalues of A - A M C did not converge",
            }
            .into());
        }
    }
    let order = a.nrows();
    let mut posterior = (DMatrix::identity(order, order) - &filter_gain * c) * &p;
    crate::linalg::symmetrize(&mut posterior);
    Ok(DiscreteEstimator {
        filter_gain,
        predictor_gain: s.gain.transpose(),
        prior_covariance: p,
        posterior_covariance: posterior,
        eigenvalues: s.closed_loop_eigenvalues,
        info: s.info,
    })
}

estimator!(dlqe, dlqe_cancellable -> DiscreteEstimator, riccati::solve_dare_cancellable, discrete_filter);

cancellable! {
    /// The state augmented with the integral of the tracking error of the outputs C x:
    /// dz/dt = r - C x (continuous) or z[k+1] = z[k] + dt (r - C x[k]) (discrete, `dt = Some`).
    /// Returns the gain on [x; z] (u = -K [x; z]) for the weight Q on the augmented state.
    lqi, lqi_cancellable in "in every iteration of the Riccati solver" (
        a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>,
        n: Option<&DMatrix<f64>>, dt: Option<f64>; cancel
    ) -> Gain {
        let (order, inputs, outputs) = validate::model(["A", "B", "C"], a, b, c)?;
        let total = order + outputs;
        let mut aa = DMatrix::zeros(total, total);
        aa.view_mut((0, 0), (order, order)).copy_from(a);
        let mut ba = DMatrix::zeros(total, inputs);
        ba.view_mut((0, 0), (order, inputs)).copy_from(b);
        match dt {
            None => {
                aa.view_mut((order, 0), (outputs, order)).copy_from(&(-c));
                lqr_cancellable(&aa, &ba, q, r, n, cancel)
            }
            Some(dt) => {
                validate::positive_scalar("dt", dt)?;
                aa.view_mut((order, 0), (outputs, order))
                    .copy_from(&(-c * dt));
                aa.view_mut((order, order), (outputs, outputs))
                    .fill_with_identity();
                dlqr_cancellable(&aa, &ba, q, r, n, cancel)
            }
        }
    }
}
