//! Owns the controllers that run inside the Rust loop (the reference they track is `trajectory.rs`'s). A controller is sampled at its
//! own period (a multiple of the physics step); it sees only the noisy joint angles and the reference, never the
//! soil forces, and returns the desired joint angles u that the actuators turn into desired rod lengths (the
//! paper's input: Table 1 models the response from u to the joint angle). Implementations: plain feed-forward,
//! per-joint PID, and adapters over `lqg_core`'s continuous and discrete LQG.

use lqg_core::lqg::{ContinuousLqg, DiscreteLqg};
use nalgebra::DVector;

use crate::design::paper_design;

use crate::config::{Config, JointModel};
use crate::error::{Result, SimError};
use crate::trajectory::{RefSample, Reference};

/// A controller sampled every `period()` seconds.
pub trait Controller: Send {
    /// Sample period, s.
    fn period(&self) -> f64;
    /// Prepare for a run starting at `t0` with the arm at rest at `q0` (as measured).
    fn reset(&mut self, t0: f64, q0: &[f64; 3], reference: &Reference) -> Result<()>;
    /// One sample: measured joint angles at time t -> desired joint angles (rad) held until the next sample.
    fn control(&mut self, t: f64, measured_q: &[f64; 3], reference: &Reference) -> [f64; 3];
    /// Before each sample: which joints' actuators are at a limit (a valve spool at full stroke, a relief valve
    /// open), as the machine's valve electronics know it. Controllers with integral action stop integrating.
    fn actuator_limited(&mut self, _limited: [bool; 3]) {}
}

/// Model inversion of the paper's joint model theta = u / (m s^2 + b s + c): u = m qdd + b qd + c q is the input
/// that makes the reference an exact response of the model. Without a model the reference angle passes through.
fn inverse_model(models: &Option<[JointModel; 3]>, r: &RefSample) -> [f64; 3] {
    match models {
        None => r.q,
        Some(m) => [0, 1, 2].map(|i| m[i].m * r.qdd[i] + m[i].b * r.qd[i] + m[i].c * r.q[i]),
    }
}

/// Plain feed-forward: u = the reference (or its model inversion); no feedback.
#[derive(Debug, Clone)]
pub struct Feedforward {
    pub period: f64,
    pub models: Option<[JointModel; 3]>,
}

impl Controller for Feedforward {
    fn period(&self) -> f64 {
        self.period
    }
    fn reset(&mut self, _t0: f64, _q0: &[f64; 3], _reference: &Reference) -> Result<()> {
        positive_period(self.period)
    }
    fn control(&mut self, t: f64, _y: &[f64; 3], reference: &Reference) -> [f64; 3] {
        inverse_model(&self.models, &reference.sample(t))
    }
}

/// Per-joint PID on the joint-angle error, added to the feed-forward:
/// u = ff + kp e + ki integral(e) + kd de_f/dt, e = q_ref - y, the derivative filtered with time constant tau_d
/// (first order, exact discretisation) because y is noisy. Defaults: [`PID_DEFAULTS`], for the reason
/// [`PID_DEFAULTS_RATIONALE`].
#[derive(Debug, Clone)]
pub struct Pid {
    pub gains: PidGains,
    pub models: Option<[JointModel; 3]>,
    integral: [f64; 3],
    e_prev: [f64; 3],
    d_filt: [f64; 3],
    started: bool,
}

impl Pid {
    pub fn new(gains: PidGains, models: Option<[JointModel; 3]>) -> Self {
        Pid {
            gains,
            models,
            integral: [0.0; 3],
            e_prev: [0.0; 3],
            d_filt: [0.0; 3],
            started: false,
        }
    }

    /// The documented default gains ([`PID_DEFAULTS`]).
    pub fn paper_defaults() -> Self {
        Pid::new(PID_DEFAULTS, None)
    }
}

/// The gains of a PID, per joint (boom, stick, bucket).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Sample period, s.
    pub period: f64,
    pub kp: [f64; 3],
    /// 1/s.
    pub ki: [f64; 3],
    /// s.
    pub kd: [f64; 3],
    /// Derivative filter time constant, s.
    pub tau_d: f64,
}

/// The PID's default gains (see [`PID_DEFAULTS_RATIONALE`]).
pub const PID_DEFAULTS: PidGains = PidGains {
    period: 1e-3,
    kp: [1.0; 3],
    ki: [20.0; 3],
    kd: [0.0; 3],
    tau_d: 5e-3,
};

/// Why the PID's defaults are what they are.
pub const PID_DEFAULTS_RATIONALE: &str = "kp = 1, ki = 20 /s, kd = 0, derivative filter 5 ms, at 1 kHz: on the \
     paper's unity-gain 94-100 rad/s joints this gives a crossover near 60 rad/s with about 75 deg phase margin, \
     and the integrator removes the static error left by soil forces.";

impl Controller for Pid {
    fn period(&self) -> f64 {
        self.gains.period
    }
    fn reset(&mut self, _t0: f64, _q0: &[f64; 3], _reference: &Reference) -> Result<()> {
        let g = &self.gains;
        positive_period(g.period)?;
        for (k, v) in [("kp", g.kp), ("ki", g.ki), ("kd", g.kd)] {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(SimError::Shape(format!(
                    "PID gain {k} is not finite: {v:?}"
                )));
            }
        }
        if !(g.tau_d >= 0.0 && g.tau_d.is_finite()) {
            return Err(SimError::Shape(format!(
                "PID tau_d must be >= 0, got {}",
                g.tau_d
            )));
        }
        self.integral = [0.0; 3];
        self.e_prev = [0.0; 3];
        self.d_filt = [0.0; 3];
        self.started = false;
        Ok(())
    }
    fn control(&mut self, t: f64, y: &[f64; 3], reference: &Reference) -> [f64; 3] {
        let r = reference.sample(t);
        let ff = inverse_model(&self.models, &r);
        let g = self.gains;
        let a = if g.tau_d > 0.0 {
            (-g.period / g.tau_d).exp()
        } else {
            0.0
        };
        let mut u = [0.0; 3];
        for i in 0..3 {
            let e = r.q[i] - y[i];
            let raw = if self.started {
                (e - self.e_prev[i]) / g.period
            } else {
                0.0
            };
            self.d_filt[i] = a * self.d_filt[i] + (1.0 - a) * raw;
            self.integral[i] += e * g.period;
            self.e_prev[i] = e;
            u[i] = ff[i] + g.kp[i] * e + g.ki[i] * self.integral[i] + g.kd[i] * self.d_filt[i];
        }
        self.started = true;
        u
    }
}

/// Which `lqg_core` controller an [`Lqg`] wraps.
#[derive(Debug, Clone)]
pub enum LqgKind {
    /// The estimator is advanced exactly over each sample (ZOH); the control law is the continuous one sampled.
    Continuous(ContinuousLqg),
    /// The current-estimate discrete LQG at its own sample period.
    Discrete(DiscreteLqg),
}

/// Adapter: the state is (q1, qd1, q2, qd2, q3, qd3) as in the paper; y the three measured angles; u the desired
/// angles. The reference state and its derivative come from the reference trajectory.
#[derive(Debug, Clone)]
pub struct Lqg {
    pub kind: LqgKind,
}

impl Lqg {
    pub fn continuous(c: ContinuousLqg) -> Self {
        Lqg {
            kind: LqgKind::Continuous(c),
        }
    }
    pub fn discrete(d: DiscreteLqg) -> Self {
        Lqg {
            kind: LqgKind::Discrete(d),
        }
    }

    /// The paper's design from the configuration's `[paper]` section (`design::paper_design`), continuous
    /// (`discrete = false`: CARE gains, estimator stepped at `period`) or discrete (DARE on the ZOH model at
    /// `period`).
    pub fn paper(cfg: &Config, discrete: bool, period: f64) -> Result<Self> {
        if discrete {
            let d = paper_design(cfg, None, Some(period))?;
            let (dt, z) = d
                .discrete
                .as_ref()
                .ok_or_else(|| SimError::Shape("the discrete design was not made".to_string()))?;
            Ok(Lqg::discrete(DiscreteLqg::new(
                &z.ad,
                &z.bd,
                &d.c,
                &z.k,
                &z.filter_gain,
                *dt,
            )?))
        } else {
            let d = paper_design(cfg, None, None)?;
            Ok(Lqg::continuous(ContinuousLqg::new(
                &d.a, &d.b, &d.c, &d.k, &d.l, period,
            )?))
        }
    }

    fn x_of(r: &RefSample) -> (DVector<f64>, DVector<f64>) {
        let x = DVector::from_column_slice(&[r.q[0], r.qd[0], r.q[1], r.qd[1], r.q[2], r.qd[2]]);
        let xd =
            DVector::from_column_slice(&[r.qd[0], r.qdd[0], r.qd[1], r.qdd[1], r.qd[2], r.qdd[2]]);
        (x, xd)
    }
}

impl Controller for Lqg {
    fn period(&self) -> f64 {
        match &self.kind {
            LqgKind::Continuous(c) => c.dt(),
            LqgKind::Discrete(d) => d.dt(),
        }
    }
    fn reset(&mut self, _t0: f64, q0: &[f64; 3], _reference: &Reference) -> Result<()> {
        let x0 = DVector::from_column_slice(&[q0[0], 0.0, q0[1], 0.0, q0[2], 0.0]);
        let r = match &mut self.kind {
            LqgKind::Continuous(c) => c.reset(&x0),
            LqgKind::Discrete(d) => d.reset(&x0),
        };
        Ok(r?)
    }
    fn control(&mut self, t: f64, y: &[f64; 3], reference: &Reference) -> [f64; 3] {
        let yv = DVector::from_column_slice(y);
        let (x_ref, xd_ref) = Lqg::x_of(&reference.sample(t));
        let u = match &mut self.kind {
            LqgKind::Continuous(c) => {
                let u_ff = c.feedforward(&x_ref, &xd_ref);
                let u = c.control(&x_ref, &u_ff);
                c.advance(&u, &yv);
                u
            }
            LqgKind::Discrete(d) => {
                let (x_next, _) = Lqg::x_of(&reference.sample(t + d.dt()));
                let u_ff = d.feedforward(&x_ref, &x_next);
                d.step(&yv, &x_ref, &u_ff)
            }
        };
        [u[0], u[1], u[2]]
    }
}

/// A plain description of a controller, from which each run of a batch builds its own instance.
#[derive(Debug, Clone)]
pub enum ControllerSpec {
    Feedforward {
        period: f64,
        models: Option<[JointModel; 3]>,
    },
    Pid {
        gains: PidGains,
        models: Option<[JointModel; 3]>,
    },
    /// The paper's LQG designed from the configuration.
    PaperLqg { discrete: bool, period: f64 },
    /// A ready LQG (designed elsewhere, e.g. from identified models in Python).
    Lqg(LqgKind),
    /// The delay-aware LQI (`lqi.rs`) designed from joint models with dead times and the configuration.
    Lqi {
        period: f64,
        models: [JointModel; 3],
        tau: [f64; 3],
        /// The sensor delay the design assumes (`None`: the configuration's).
        sensor_delay: Option<f64>,
    },
}

impl ControllerSpec {
    pub fn build(&self, cfg: &Config) -> Result<Box<dyn Controller>> {
        Ok(match self {
            ControllerSpec::Feedforward { period, models } => Box::new(Feedforward {
                period: *period,
                models: *models,
            }),
            ControllerSpec::Pid { gains, models } => Box::new(Pid::new(*gains, *models)),
            ControllerSpec::PaperLqg { discrete, period } => {
                Box::new(Lqg::paper(cfg, *discrete, *period)?)
            }
            ControllerSpec::Lqg(kind) => Box::new(Lqg { kind: kind.clone() }),
            ControllerSpec::Lqi {
                period,
                models,
                tau,
                sensor_delay,
            } => Box::new(crate::lqi::Lqi::new(
                cfg,
                models,
                tau,
                *sensor_delay,
                *period,
            )?),
        })
    }
}

/// A controller's sample period is positive and finite.
pub(crate) fn positive_period(p: f64) -> Result<()> {
    if p > 0.0 && p.is_finite() {
        Ok(())
    } else {
        Err(SimError::Shape(format!(
            "controller period must be positive, got {p}"
        )))
    }
}
