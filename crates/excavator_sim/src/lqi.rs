//! Owns `lqi-discrete`: a delay-aware discrete LQI per joint, designed for the plant it runs on. Each joint's model
//! is the identified `e^{-s tau} / (m s^2 + b s + c)`; the design puts the configured sensor delay at the
//! measurement and the rest of the identified dead time (`tau - sensor_delay`, the actuator delay plus the valve's
//! own lag) at the input, augments the ZOH model with both (`lqg_core::delay`), weights it by Bryson's rule from
//! `[lqi]` and adds a Kalman filter on the same model, so the estimate is of the present state.
//!
//! With `input_disturbance_psd > 0` the filter also estimates an input-equivalent disturbance per joint (the
//! command offset that would explain what the joint does: the soil's load through the valve loop's compliance,
//! the valve's load-dependent flow gain, the model's static error) and the command cancels it. Why it is there: an
//! integrator alone must be slow to keep a delayed loop damped, while the filter's estimate follows a load at its
//! own bandwidth (the disturbance-observer, offset-free form of LQG), and it carries the model's static error from
//! the first sample. Why the `realistic` preset does not use it (`docs/results.md`): in the cut the arm is not its
//! free-arm model (the soil's force follows the tip's velocity, a stalled bucket breaks loose, the stick runs out
//! of pump flow), the estimate reads the difference as load and its cancellation, a loop delay late, overshoots.
//!
//! Per sample: the filter updates with the delayed measurement; the integrator adds the error of that measurement
//! against the reference it measured (as old as the measurement); `u = u_ff - K_x (x_hat - x_ref) - K_i z - d_hat`
//! with the model feedforward `u_ff` of today's discrete LQG taken one input delay ahead along the reference (the
//! reference of the delay line's states is the past `u_ff`). The disturbance is cancelled as it is estimated, with
//! gain one (`lqg_core::delay`): the LQR-optimal gain on a constant disturbance also makes up at once for the
//! commands already in the delay line (about 1 + the sum of the delay line's gains: 4.6 on the realistic preset's
//! boom, leaving delay margins of 20-40 ms); the regulator then corrects what the delayed cancellation leaves, as
//! it corrects any state. Anti-windup by clamping (conditional integration): a joint whose valve is at
//! full stroke or whose relief valve is open neither integrates nor updates its disturbance estimate, because more
//! command cannot move it faster and would only be paid back as overshoot. Bumpless start: the filter starts at
//! rest with the command the actuator holds (the disturbance estimate takes up the model's static error there) and
//! the integrator at the value that makes the first command equal the held one.
//!
//! `[lqi] coordination` says how the joints share the tip's error (`coordination.rs`): `joint`, each its own LQI
//! (the default); `task`, one regulator on the three joints weighting the tip's (x, z) error through the
//! Jacobian at the reference, scheduled along the pass, the filters and integrators still per joint; or
//! `redistribute`, the boom's measured error taken up by reference corrections of the stick and the bucket. Why the
//! default is per joint: on the valve machine neither coupling measures better (`docs/design.md`). The stick's z
//! authority comes with twice as much x, which only the bucket's small x authority can take back, so taking up the
//! boom's error asks stick and bucket for motions several times larger; these load the boom through the arm and the
//! soil, whose own error then grows.

use std::collections::VecDeque;

use lqg_core::delay::{c2d_delayed, dlqi_delayed, DelayedLqi};
use lqg_core::margins::{loop_margins, Margins};
use lqg_core::{c2d, LqgError};
use nalgebra::{DMatrix, DVector};

use crate::config::{Config, Coordination, JointModel, Lqi as LqiWeights};
use crate::controller::Controller;
use crate::coordination::{self, BrokenLoop, Schedule, TaskGain};
use crate::error::{Result, SimError};
use crate::kinematics::Kinematics;
use crate::trajectory::Reference;

/// One joint's design and the model pieces its feedforward needs.
#[derive(Debug, Clone)]
pub struct JointLqi {
    pub design: DelayedLqi,
    /// The input delay the design compensates (s): the feedforward looks this far ahead.
    pub input_delay: f64,
    phi: DMatrix<f64>,
    gamma_pinv: DMatrix<f64>,
}

/// The per-joint designs from the joint models, their dead times `tau` (s), the sensor delay the design assumes
/// (`None`: the configuration's `timing.sensor_delay`) and `[lqi]` weights, at sample period `period`.
pub fn design(
    cfg: &Config,
    models: &[JointModel; 3],
    tau: &[f64; 3],
    sensor_delay: Option<f64>,
    period: f64,
) -> Result<[JointLqi; 3]> {
    let assumed_sensor = sensor_delay.unwrap_or(cfg.timing.sensor_delay);
    let w = &cfg.lqi.clone().unwrap_or_default();
    let mut out = Vec::with_capacity(3);
    for i in 0..3 {
        let m = models[i];
        if !(m.m > 0.0 && m.b > 0.0 && m.c > 0.0 && tau[i] >= 0.0 && tau[i].is_finite()) {
            return Err(SimError::Shape(format!(
                "joint {i}: the model needs m, b, c > 0 and tau >= 0, got {m:?}, tau = {}",
                tau[i]
            )));
        }
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -m.c / m.m, -m.b / m.m]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / m.m]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let (sensor, input) = if w.compensate_delay {
            let sensor = assumed_sensor.min(tau[i]);
            (sensor, tau[i] - sensor)
        } else {
            (0.0, 0.0)
        };
        let model = c2d_delayed(&a, &b, &c, period, input, sensor)?;
        let q_plant = DMatrix::from_diagonal(&DVector::from_column_slice(&[
            w.max_angle_error[i].powi(-2),
            w.max_rate_error[i].powi(-2),
        ]));
        let q = model.plant_weight(&q_plant)?;
        let q_i = DMatrix::from_element(1, 1, w.max_integral[i].powi(-2));
        let r = DMatrix::from_element(1, 1, w.max_effort[i].powi(-2));
        let wc = DMatrix::from_diagonal(&DVector::from_column_slice(&[0.0, w.disturbance_psd[i]]));
        let v = DMatrix::from_element(1, 1, w.measurement_variance[i]);
        let w_d = DMatrix::from_element(1, 1, w.input_disturbance_psd[i]);
        let w_d = (w.input_disturbance_psd[i] > 0.0).then_some(&w_d);
        let design = dlqi_delayed(&model, &q, &q_i, &r, &a, &wc, &v, w_d)?;
        let (phi, gamma) = c2d(&a, &b, period)?;
        let gamma_pinv = gamma
            .clone()
            .pseudo_inverse(1e-12 * gamma.norm())
            .map_err(|_| LqgError::Singular { name: "Bd" })?;
        out.push(JointLqi {
            design,
            input_delay: input,
            phi,
            gamma_pinv,
        });
    }
    let [a, b, c]: [JointLqi; 3] = out
        .try_into()
        .map_err(|_| SimError::Shape("three joints".to_string()))?;
    Ok([a, b, c])
}

/// Each joint's loop margins, broken at the plant input, on the design model. The loop's model is the one the
/// design compensates; with `compensate_delay = false` pass the true delays through `actual` to see what the
/// uncompensated design leaves.
pub fn margins(joints: &[JointLqi; 3]) -> Result<[Margins; 3]> {
    let mut out = [None; 3];
    for (i, j) in joints.iter().enumerate() {
        let (a, b, c) = j.design.loop_at_input();
        out[i] = Some(loop_margins(&a, &b, &c, j.design.model.dt)?);
    }
    Ok(out.map(|m| m.expect("three joints")))
}

/// Each joint's loop broken at its input and its margins, as `[lqi] coordination` runs it: per joint (and for
/// `redistribute`, whose corrections only feed forward from the boom to the others) the joint's own loop; for
/// `task`, loop at a time with the other two loops closed, at the knot of the levelling pass with the smallest
/// delay margin (`coordination::scheduled_loops`).
pub fn loop_set(cfg: &Config, joints: &[JointLqi; 3]) -> Result<[(BrokenLoop, Margins); 3]> {
    let w = cfg.lqi.clone().unwrap_or_default();
    if w.coordination == Coordination::Task {
        let reference = Reference::levelling(cfg, joints[0].design.model.dt)?;
        let schedule = Schedule::new(joints, &w, &Kinematics::from_config(cfg)?, &reference)?;
        return coordination::scheduled_loops(joints, &schedule);
    }
    let margins = margins(joints)?;
    Ok(std::array::from_fn(|i| {
        (joints[i].design.loop_at_input(), margins[i])
    }))
}

/// The running controller of one joint.
#[derive(Debug, Clone)]
struct JointState {
    /// The filter's prior: augmented state, then the disturbance estimate (if any).
    x_prior: DVector<f64>,
    integral: f64,
    /// Past feedforward commands, newest first (the references of the delay line's states).
    u_ff: VecDeque<f64>,
    limited: bool,
}

/// The `lqi-discrete` controller: three joints, each its own delay-aware LQI, coordinated as `[lqi]
/// coordination` says (`coordination.rs`).
#[derive(Debug, Clone)]
pub struct Lqi {
    period: f64,
    joints: [JointLqi; 3],
    models: [JointModel; 3],
    weights: LqiWeights,
    kin: Kinematics,
    state: Vec<JointState>,
    /// The task design's gains along the pass (made at the reset, from the reference).
    schedule: Option<Schedule>,
    /// Past reference corrections, newest first (the references of the delayed measurements).
    corrections: VecDeque<[f64; 3]>,
    /// The boom's low-passed measured error (rad), what `redistribute` hands on.
    boom_error: f64,
    /// The command the actuators hold at the start (the bumpless start's target).
    held: [f64; 3],
}

impl Lqi {
    pub fn new(
        cfg: &Config,
        models: &[JointModel; 3],
        tau: &[f64; 3],
        sensor_delay: Option<f64>,
        period: f64,
    ) -> Result<Self> {
        Ok(Lqi {
            period,
            joints: design(cfg, models, tau, sensor_delay, period)?,
            models: *models,
            weights: cfg.lqi.clone().unwrap_or_default(),
            kin: Kinematics::from_config(cfg)?,
            state: Vec::new(),
            schedule: None,
            corrections: VecDeque::new(),
            boom_error: 0.0,
            held: [0.0; 3],
        })
    }

    fn reference_state(reference: &Reference, t: f64, i: usize) -> [f64; 2] {
        let r = reference.sample(t);
        [r.q[i], r.qd[i]]
    }

    /// u_ff = Bd^+ (x_ref(t + tau_a + T) - Phi x_ref(t + tau_a)).
    fn feedforward(&self, reference: &Reference, t: f64, i: usize) -> f64 {
        let j = &self.joints[i];
        let now =
            DVector::from_column_slice(&Self::reference_state(reference, t + j.input_delay, i));
        let next = DVector::from_column_slice(&Self::reference_state(
            reference,
            t + j.input_delay + self.period,
            i,
        ));
        (&j.gamma_pinv * (next - &j.phi * now))[0]
    }

    /// The feedforward that holds a constant reference correction `delta`: Bd^+ (I - Phi) [delta, 0].
    fn correction_feedforward(&self, delta: f64, i: usize) -> f64 {
        let j = &self.joints[i];
        let x = DVector::from_column_slice(&[delta, 0.0]);
        (&j.gamma_pinv * (&x - &j.phi * &x))[0]
    }

    /// The reference of the augmented state at t: plant [q, qd], the delay line's past feedforwards, the
    /// references of the delayed outputs (with their reference corrections).
    fn augmented_reference(&self, reference: &Reference, t: f64, i: usize) -> DVector<f64> {
        let model = &self.joints[i].design.model;
        let mut x = DVector::zeros(model.order());
        let [q, qd] = Self::reference_state(reference, t, i);
        x[0] = q + self.correction(0, i);
        x[1] = qd;
        for k in 0..model.input_samples {
            x[2 + k] = self.state[i].u_ff[k];
        }
        let w0 = 2 + model.input_samples;
        for k in 0..model.output_samples {
            x[w0 + k] =
                reference.sample(t - (k + 1) as f64 * self.period).q[i] + self.correction(k + 1, i);
        }
        x
    }

    /// Joint i's reference correction `age` samples ago (0 before the first).
    fn correction(&self, age: usize, i: usize) -> f64 {
        self.corrections.get(age).map_or(0.0, |c| c[i])
    }

    /// The command's coupled regulator part: `K_x (x_hat - x_ref) + K_i z` over all joints at t.
    fn task_feedback(
        &self,
        gain: &TaskGain,
        deviation: &[DVector<f64>],
        integrals: &[f64; 3],
    ) -> [f64; 3] {
        let o = coordination::offsets(&self.joints);
        let mut dev = DVector::zeros(o[3]);
        for i in 0..3 {
            dev.rows_mut(o[i], deviation[i].len())
                .copy_from(&deviation[i]);
        }
        let z = DVector::from_column_slice(integrals);
        let u = &gain.k_x * dev + &gain.k_i * z;
        [u[0], u[1], u[2]]
    }
}

impl Controller for Lqi {
    fn period(&self) -> f64 {
        self.period
    }

    fn reset(&mut self, t0: f64, q0: &[f64; 3], reference: &Reference) -> Result<()> {
        if !(self.period > 0.0 && self.period.is_finite()) {
            return Err(SimError::Shape(format!(
                "controller period must be positive, got {}",
                self.period
            )));
        }
        self.held = *q0;
        self.state.clear();
        self.corrections.clear();
        self.boom_error = 0.0;
        self.schedule = match self.weights.coordination {
            Coordination::Task => Some(Schedule::new(
                &self.joints,
                &self.weights,
                &self.kin,
                reference,
            )?),
            _ => None,
        };
        for i in 0..3 {
            let design = &self.joints[i].design;
            let model = &design.model;
            // At rest at q0 the model's input is c q0. Without a disturbance estimate the filter starts there; with
            // one, the delay line holds the command the actuator holds and the estimate the difference (the
            // model's static error at this pose), so the model is at rest on what the machine actually does.
            let u_rest = self.models[i].c * q0[i];
            let (line, d0) = if design.estimator.disturbances > 0 {
                (self.held[i], u_rest - self.held[i])
            } else {
                (u_rest, 0.0)
            };
            let x0 = model.rest_state(
                &DVector::from_column_slice(&[q0[i], 0.0]),
                &DVector::from_element(1, line),
                &DVector::from_element(1, q0[i]),
            );
            let mut x_prior = DVector::from_element(design.estimator.order(), d0);
            x_prior.rows_mut(0, model.order()).copy_from(&x0);
            self.state.push(JointState {
                x_prior,
                integral: 0.0,
                u_ff: VecDeque::from(vec![u_rest; model.input_samples.max(1)]),
                limited: false,
            });
        }
        // Bumpless: the first command equals the held one (the integrators take up the difference), up to the
        // feedback on the first measurement's innovation. The delay line's deviation from its reference is known
        // here (the held command against c q0: the disturbance estimate's start), the plant's is not yet.
        let lines: Vec<DVector<f64>> = (0..3)
            .map(|i| {
                let s = &self.state[i];
                let d = self.joints[i].design.model.input_samples;
                let mut dev = DVector::zeros(self.joints[i].design.model.order());
                for k in 0..d {
                    dev[2 + k] = s.x_prior[2 + k] - s.u_ff[k];
                }
                dev
            })
            .collect();
        let target: [f64; 3] = std::array::from_fn(|i| {
            let j = &self.joints[i].design;
            self.feedforward(reference, t0, i)
                - compensation(j, &self.state[i].x_prior)
                - self.held[i]
        });
        match &self.schedule {
            Some(schedule) => {
                // K_x line + K_i z = target, for the three integrators together.
                let gain = schedule.at(t0);
                let line = self.task_feedback(&gain, &lines, &[0.0; 3]);
                let rhs = DVector::from_iterator(3, (0..3).map(|i| target[i] - line[i]));
                let z = gain.k_i.clone().lu().solve(&rhs).ok_or_else(|| {
                    SimError::Shape("the task design's integral gain is singular".to_string())
                })?;
                for i in 0..3 {
                    self.state[i].integral = z[i];
                }
            }
            None => {
                for i in 0..3 {
                    let j = &self.joints[i].design;
                    let line = (&j.k_x * &lines[i])[0];
                    let k_i = j.k_i[(0, 0)];
                    if k_i != 0.0 {
                        self.state[i].integral = (target[i] - line) / k_i;
                    }
                }
            }
        }
        Ok(())
    }

    fn actuator_limited(&mut self, limited: [bool; 3]) {
        for (s, l) in self.state.iter_mut().zip(limited) {
            s.limited = l;
        }
    }

    fn control(&mut self, t: f64, y: &[f64; 3], reference: &Reference) -> [f64; 3] {
        // The filters: each joint's estimate of its present state from its delayed measurement.
        let mut posts = Vec::with_capacity(3);
        for i in 0..3 {
            let j = &self.joints[i].design;
            let (m, e) = (&j.model, &j.estimator);
            let s = &self.state[i];
            let innovation = y[i] - (&e.c * &s.x_prior)[0];
            let mut x_post = &s.x_prior + &j.filter_gain * innovation;
            if s.limited {
                // Clamping: the disturbance estimate holds, as the integrator does.
                let (na, nd) = (m.order(), e.disturbances);
                x_post.rows_mut(na, nd).copy_from(&s.x_prior.rows(na, nd));
            }
            posts.push(x_post);
        }
        let delta = match self.weights.coordination {
            Coordination::Redistribute => {
                // The boom's measured error against the reference it measured, low-passed: the filter's own
                // estimate carries the model's static error, which the integrator, not the estimate, removes.
                let s0 = self.joints[0].design.model.output_samples;
                let measured = y[0] - reference.sample(t - s0 as f64 * self.period).q[0];
                let a = 1.0 - (-self.period / coordination::REDISTRIBUTION_FILTER).exp();
                self.boom_error += a * (measured - self.boom_error);
                coordination::redistribute(
                    &self.kin,
                    &reference.sample(t).q,
                    self.boom_error,
                    self.weights.redistribution_limit,
                )
            }
            _ => [0.0; 3],
        };
        let keep = 1 + self
            .joints
            .iter()
            .map(|j| j.design.model.output_samples)
            .max()
            .unwrap_or(0);
        self.corrections.push_front(delta);
        self.corrections.truncate(keep);
        // The integrators, each on the error of its measurement against the reference it measured.
        let mut ffs = [0.0; 3];
        let mut deviations = Vec::with_capacity(3);
        for i in 0..3 {
            let x_ref = self.augmented_reference(reference, t, i);
            ffs[i] = self.feedforward(reference, t, i) + self.correction_feedforward(delta[i], i);
            let m = &self.joints[i].design.model;
            let measured_ref = reference
                .sample(t - m.output_samples as f64 * self.period)
                .q[i]
                + self.correction(m.output_samples, i);
            let s = &mut self.state[i];
            if !s.limited {
                s.integral += self.period * (measured_ref - y[i]);
            }
            deviations.push(posts[i].rows(0, m.order()) - x_ref);
        }
        let integrals = [0, 1, 2].map(|i| self.state[i].integral);
        let coupled = self
            .schedule
            .as_ref()
            .map(|schedule| self.task_feedback(&schedule.at(t), &deviations, &integrals));
        let mut u = [0.0; 3];
        for i in 0..3 {
            let j = &self.joints[i].design;
            let ui = match coupled {
                Some(feedback) => ffs[i] - feedback[i] - compensation(j, &posts[i]),
                None => {
                    ffs[i]
                        - (&j.k_x * &deviations[i])[0]
                        - j.k_i[(0, 0)] * integrals[i]
                        - compensation(j, &posts[i])
                }
            };
            let s = &mut self.state[i];
            s.x_prior = &j.estimator.a * &posts[i] + &j.estimator.b * ui;
            s.u_ff.push_front(ffs[i]);
            s.u_ff.truncate(j.model.input_samples.max(1));
            u[i] = ui;
        }
        u
    }
}

/// `K_d d_hat`: the command that cancels the disturbance estimate in the filter's state `x` (0 without one).
fn compensation(design: &DelayedLqi, x: &DVector<f64>) -> f64 {
    let (na, nd) = (design.model.order(), design.estimator.disturbances);
    if nd == 0 {
        return 0.0;
    }
    (&design.k_d * x.rows(na, nd))[0]
}
