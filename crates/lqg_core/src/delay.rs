//! Delay-aware discrete design: the zero-order-hold model augmented with an input (actuator) delay and an output
//! (sensor) delay, the discrete LQI on it (integral of the measured output's error) and its Kalman filter, so that
//! the estimate is of the present plant state although the measurement is old and the last commands have not yet
//! acted.
//!
//! Augmented state `[x; u[k-1]; ...; u[k-d]; w_1; ...; w_s]`:
//! * input delay `tau_a = d T - tau'` with `d = ceil(tau_a / T)` and `0 <= tau' < T`, exactly by the modified
//!   z-transform: over `[kT, (k+1)T)` the plant sees `u[k-d]` for `T - tau'` and then `u[k+1-d]` for `tau'`, so
//!   `x[k+1] = Phi x[k] + Gamma_a u[k-d] + Gamma_b u[k+1-d]` with `Gamma_a = e^{A tau'} Gamma(T - tau')` and
//!   `Gamma_b = Gamma(tau')` (Astrom and Wittenmark, "Computer-Controlled Systems", section 2.3);
//! * output delay rounded up to whole samples `s = ceil(tau_s / T)`: `w_1[k+1] = C x[k]`, `w_i[k+1] = w_{i-1}[k]`,
//!   `y[k] = w_s[k]` (`C x[k]` when `s = 0`). Rounding up never credits the estimator with a newer measurement
//!   than it gets; a sensor delay of whole samples (the usual case: one bus frame per sample) is exact.
//!
//! Optionally the filter also estimates one input-equivalent disturbance per input (a load on the machine expressed
//! as the command offset that would cause it): `d[k+1] = d[k] + w_d[k]`, entering the plant states by the plant's
//! own ZOH input matrix `Gamma` but without the input delay, `x[k+1] = ... + Gamma d[k]` (a load acts at once; only
//! the command waits in the delay line). A held command offset enters as `Gamma_a + Gamma_b = Gamma`, so `u = -d`
//! cancels a constant `d` exactly: the disturbance gain `K_d` is the identity. This is the disturbance-observer (or
//! offset-free) form of LQG: the estimate follows a load at the filter's bandwidth, which the delays limit less than
//! they limit the integrator's, and a random walk is the least the filter may assume of a load it cannot see.

use nalgebra::{DMatrix, DVector};

use crate::discretize::{c2d, c2d_noise};
use crate::error::{LqgError, Result};
use crate::gains::{dlqe, lqi};
use crate::validate;

/// Tolerance on `delay / T` when it is a whole number of samples (the rounding of 0.02 / 0.01).
const WHOLE: f64 = 1e-9;

/// The ZOH model at `dt` augmented with the delays.
#[derive(Debug, Clone)]
pub struct DelayedModel {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub dt: f64,
    /// Plant states, input-delay samples d and output-delay samples s.
    pub plant_states: usize,
    pub input_samples: usize,
    pub output_samples: usize,
    /// The plant's own ZOH input matrix (no delay), how an input-equivalent disturbance enters the plant states.
    pub gamma: DMatrix<f64>,
}

/// The model the Kalman filter runs on: the augmented model, extended by `disturbances` input-equivalent disturbance
/// states (the last ones) when it estimates them.
#[derive(Debug, Clone)]
pub struct EstimatorModel {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub disturbances: usize,
}

impl EstimatorModel {
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
}

fn samples(name: &'static str, delay: f64, dt: f64) -> Result<(usize, f64)> {
    if !(delay >= 0.0 && delay.is_finite()) {
        return Err(LqgError::InvalidArgument {
            name,
            message: format!("must be a finite delay >= 0 s, got {delay}"),
        });
    }
    let ratio = delay / dt;
    let d = if (ratio - ratio.round()).abs() <= WHOLE * ratio.max(1.0) {
        ratio.round()
    } else {
        ratio.ceil()
    };
    Ok((d as usize, (d * dt - delay).max(0.0)))
}

/// The ZOH model of `dx/dt = A x + B u(t - input_delay)`, `y(t) = C x(t - output_delay)` at period `dt`, augmented
/// with the held inputs and the delayed outputs (see the module's documentation).
pub fn c2d_delayed(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    dt: f64,
    input_delay: f64,
    output_delay: f64,
) -> Result<DelayedModel> {
    let (n, m, p) = validate::model(["A", "B", "C"], a, b, c)?;
    validate::positive_scalar("dt", dt)?;
    let (d, frac) = samples("input_delay", input_delay, dt)?;
    let (s, _) = samples("output_delay", output_delay, dt)?;
    let (phi, gamma) = c2d(a, b, dt)?;
    let (gamma_a, gamma_b) = if frac > 0.0 {
        let (_, g_rest) = c2d(a, b, dt - frac)?;
        let (phi_frac, g_frac) = c2d(a, b, frac)?;
        (phi_frac * g_rest, g_frac)
    } else {
        (gamma.clone(), DMatrix::zeros(n, m))
    };
    let total = n + m * d + p * s;
    let mut aa = DMatrix::zeros(total, total);
    let mut ba = DMatrix::zeros(total, m);
    let mut ca = DMatrix::zeros(p, total);
    aa.view_mut((0, 0), (n, n)).copy_from(&phi);
    if d == 0 {
        ba.view_mut((0, 0), (n, m))
            .copy_from(&(&gamma_a + &gamma_b));
    } else {
        // u[k-d] is the last buffer entry; u[k+1-d] is u[k] itself when d = 1, else the entry before the last.
        aa.view_mut((0, n + m * (d - 1)), (n, m))
            .copy_from(&gamma_a);
        if d == 1 {
            ba.view_mut((0, 0), (n, m)).copy_from(&gamma_b);
        } else {
            aa.view_mut((0, n + m * (d - 2)), (n, m))
                .copy_from(&gamma_b);
        }
        ba.view_mut((n, 0), (m, m)).fill_with_identity();
        for i in 1..d {
            aa.view_mut((n + m * i, n + m * (i - 1)), (m, m))
                .fill_with_identity();
        }
    }
    let w0 = n + m * d;
    if s == 0 {
        ca.view_mut((0, 0), (p, n)).copy_from(c);
    } else {
        aa.view_mut((w0, 0), (p, n)).copy_from(c);
        for i in 1..s {
            aa.view_mut((w0 + p * i, w0 + p * (i - 1)), (p, p))
                .fill_with_identity();
        }
        ca.view_mut((0, w0 + p * (s - 1)), (p, p))
            .fill_with_identity();
    }
    Ok(DelayedModel {
        a: aa,
        b: ba,
        c: ca,
        dt,
        plant_states: n,
        input_samples: d,
        output_samples: s,
        gamma,
    })
}

impl DelayedModel {
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// The model itself as the filter's model (no disturbance states).
    pub fn estimator(&self) -> EstimatorModel {
        EstimatorModel {
            a: self.a.clone(),
            b: self.b.clone(),
            c: self.c.clone(),
            disturbances: 0,
        }
    }

    /// The model extended by one input-equivalent disturbance per input (see the module's documentation):
    /// `[x_a; d]` with `x[k+1] = ... + Gamma d[k]` and `d[k+1] = d[k]`.
    pub fn with_input_disturbance(&self) -> EstimatorModel {
        let (na, m, p, n) = (
            self.order(),
            self.b.ncols(),
            self.c.nrows(),
            self.plant_states,
        );
        let mut a = DMatrix::zeros(na + m, na + m);
        a.view_mut((0, 0), (na, na)).copy_from(&self.a);
        a.view_mut((0, na), (n, m)).copy_from(&self.gamma);
        a.view_mut((na, na), (m, m)).fill_with_identity();
        let mut b = DMatrix::zeros(na + m, m);
        b.view_mut((0, 0), (na, m)).copy_from(&self.b);
        let mut c = DMatrix::zeros(p, na + m);
        c.view_mut((0, 0), (p, na)).copy_from(&self.c);
        EstimatorModel {
            a,
            b,
            c,
            disturbances: m,
        }
    }

    /// The weight on the augmented state that puts `q_plant` on the plant's states and nothing on the delay line
    /// (its states are the controller's own past commands and old outputs).
    pub fn plant_weight(&self, q_plant: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        let n = self.plant_states;
        validate::shape("Q", q_plant, n, n)?;
        let mut q = DMatrix::zeros(self.order(), self.order());
        q.view_mut((0, 0), (n, n)).copy_from(q_plant);
        Ok(q)
    }

    /// The state of the model at rest at plant state `x`, fed `u` and reading `y = C_plant x` for all past samples.
    pub fn rest_state(&self, x: &DVector<f64>, u: &DVector<f64>, y: &DVector<f64>) -> DVector<f64> {
        let (n, m, p) = (self.plant_states, self.b.ncols(), self.c.nrows());
        let mut out = DVector::zeros(self.order());
        out.rows_mut(0, n).copy_from(x);
        for i in 0..self.input_samples {
            out.rows_mut(n + m * i, m).copy_from(u);
        }
        let w0 = n + m * self.input_samples;
        for i in 0..self.output_samples {
            out.rows_mut(w0 + p * i, p).copy_from(y);
        }
        out
    }
}

/// A delay-aware discrete LQI with its Kalman filter.
#[derive(Debug, Clone)]
pub struct DelayedLqi {
    pub model: DelayedModel,
    /// Gain on the augmented state, on the integrators and on the disturbance estimates:
    /// `u = -K_x x - K_i z - K_d d` (`K_d` the identity, or no columns when the filter estimates no disturbance).
    pub k_x: DMatrix<f64>,
    pub k_i: DMatrix<f64>,
    pub k_d: DMatrix<f64>,
    /// The filter's model and its current-estimate gain on that model's state.
    pub estimator: EstimatorModel,
    pub filter_gain: DMatrix<f64>,
    /// Closed-loop eigenvalue moduli of the regulator on [x; z] and of the estimator.
    pub regulator_radius: f64,
    pub estimator_radius: f64,
}

/// The discrete LQI on `model`: integrators `z[k+1] = z[k] + dt (r - y[k])` of the (delayed) measured outputs,
/// `Q` on the augmented state (`DelayedModel::plant_weight`), `Q_i` on the integrators, `R` on the inputs; the
/// Kalman filter on the same model with the continuous process-noise intensity `W` on the plant states
/// (discretised by Van Loan's method) and `V` the covariance of one sample's measurement. With `w_d = Some(W_d)`
/// (m x m, per second) the filter also estimates the input-equivalent disturbances as random walks of covariance
/// `W_d dt` per sample, independent of the plant's noise (`DelayedModel::with_input_disturbance`).
#[allow(clippy::too_many_arguments)]
pub fn dlqi_delayed(
    model: &DelayedModel,
    q: &DMatrix<f64>,
    q_i: &DMatrix<f64>,
    r: &DMatrix<f64>,
    a_continuous: &DMatrix<f64>,
    w: &DMatrix<f64>,
    v: &DMatrix<f64>,
    w_d: Option<&DMatrix<f64>>,
) -> Result<DelayedLqi> {
    let (na, p) = (model.order(), model.c.nrows());
    validate::shape("Q", q, na, na)?;
    validate::shape("Q_i", q_i, p, p)?;
    let mut qa = DMatrix::zeros(na + p, na + p);
    qa.view_mut((0, 0), (na, na)).copy_from(q);
    qa.view_mut((na, na), (p, p)).copy_from(q_i);
    let reg = lqi(&model.a, &model.b, &model.c, &qa, r, None, Some(model.dt))?;
    let (n, m) = (model.plant_states, model.b.ncols());
    let wd = c2d_noise(a_continuous, w, model.dt)?;
    let estimator = match w_d {
        None => model.estimator(),
        Some(w_d) => {
            validate::shape("W_d", w_d, m, m)?;
            model.with_input_disturbance()
        }
    };
    let (ne, nd) = (estimator.order(), estimator.disturbances);
    let mut g = DMatrix::zeros(ne, n + nd);
    g.view_mut((0, 0), (n, n)).fill_with_identity();
    g.view_mut((na, n), (nd, nd)).fill_with_identity();
    let mut noise = DMatrix::zeros(n + nd, n + nd);
    noise.view_mut((0, 0), (n, n)).copy_from(&wd);
    if let Some(w_d) = w_d {
        noise
            .view_mut((n, n), (nd, nd))
            .copy_from(&(w_d * model.dt));
    }
    let est = dlqe(&estimator.a, &g, &estimator.c, &noise, v, None)?;
    let radius = |e: &[nalgebra::Complex<f64>]| e.iter().map(|z| z.norm()).fold(0.0, f64::max);
    Ok(DelayedLqi {
        model: model.clone(),
        k_x: reg.gain.columns(0, na).into_owned(),
        k_i: reg.gain.columns(na, p).into_owned(),
        k_d: DMatrix::identity(m, nd),
        estimator,
        filter_gain: est.filter_gain,
        regulator_radius: radius(&reg.eigenvalues),
        estimator_radius: radius(&est.eigenvalues),
    })
}

impl DelayedLqi {
    /// The loop broken at the plant input, as a discrete state space (A, B, C; no feedthrough): plant, then the
    /// controller from the measurement to the command (filter, regulator, integrators; reference zero), sign
    /// reversed so that the loop is `L = -C(z) P(z)` and closing it means `1 + L`.
    pub fn loop_at_input(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let m = &self.model;
        let e = &self.estimator;
        let (na, ne, nu, p) = (m.order(), e.order(), m.b.ncols(), m.c.nrows());
        // The regulator on the filter's whole state: [K_x, K_d].
        let mut k_e = DMatrix::zeros(nu, ne);
        k_e.view_mut((0, 0), (nu, na)).copy_from(&self.k_x);
        k_e.view_mut((0, na), (nu, ne - na)).copy_from(&self.k_d);
        // Controller states xi = [x_prior; z]: u = -K_e (I - M C) x_prior - K_e M y - K_i z.
        let imc = DMatrix::identity(ne, ne) - &self.filter_gain * &e.c;
        let cc_x = -(&k_e * &imc);
        let cc_z = -&self.k_i;
        let dc = -(&k_e * &self.filter_gain);
        // x_prior+ = A (I - M C) x_prior + A M y + B u; z+ = z - dt y.
        let nc = ne + p;
        let mut ac = DMatrix::zeros(nc, nc);
        let mut bc = DMatrix::zeros(nc, p);
        let mut ccm = DMatrix::zeros(nu, nc);
        ccm.view_mut((0, 0), (nu, ne)).copy_from(&cc_x);
        ccm.view_mut((0, ne), (nu, p)).copy_from(&cc_z);
        ac.view_mut((0, 0), (ne, ne))
            .copy_from(&(&e.a * &imc + &e.b * &cc_x));
        ac.view_mut((0, ne), (ne, p)).copy_from(&(&e.b * &cc_z));
        ac.view_mut((ne, ne), (p, p)).fill_with_identity();
        bc.view_mut((0, 0), (ne, p))
            .copy_from(&(&e.a * &self.filter_gain + &e.b * &dc));
        bc.view_mut((ne, 0), (p, p))
            .copy_from(&(-DMatrix::identity(p, p) * m.dt));
        // Series: plant (A, B, C) then controller; L's output is -u.
        let nl = na + nc;
        let mut al = DMatrix::zeros(nl, nl);
        al.view_mut((0, 0), (na, na)).copy_from(&m.a);
        al.view_mut((na, 0), (nc, na)).copy_from(&(&bc * &m.c));
        al.view_mut((na, na), (nc, nc)).copy_from(&ac);
        let mut bl = DMatrix::zeros(nl, nu);
        bl.view_mut((0, 0), (na, nu)).copy_from(&m.b);
        let mut cl = DMatrix::zeros(nu, nl);
        cl.view_mut((0, 0), (nu, na)).copy_from(&(-(&dc * &m.c)));
        cl.view_mut((0, na), (nu, nc)).copy_from(&(-ccm));
        (al, bl, cl)
    }
}
