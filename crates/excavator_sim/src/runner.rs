//! Owns the closed loop: a controller sampled at its period drives the plant over a reference trajectory, and the
//! run's time series are recorded at every controller sample into plain vectors. `run_batch` executes many seeded
//! runs in parallel with rayon; the loop's timing (`[timing]`: sensor and actuator delays, encoder) acts between
//! the plant and the controller (with, optionally, measurements late by a sample); each run is a pure function of (configuration, reference, controller spec, seed),
//! so the results do not depend on the thread count. A diverging run returns `SimError::Diverged` (time, state).

use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardUniform};
use rayon::prelude::*;

use crate::config::Config;
use crate::controller::{positive_period, Controller, ControllerSpec};
use crate::delay::{DelayLine, LoopSteps};
use crate::error::{Result, SimError};
use crate::plant::Plant;
use crate::trajectory::Reference;

/// Options of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOptions {
    pub seed: u64,
    /// Initial joint angles (default: the reference at its first sample), at rest.
    pub q0: Option<[f64; 3]>,
    /// `passive = true` runs the free arm (no cylinder force, no soil).
    pub passive: bool,
    /// Factor on the soil force at each terrain node (`Soil::set_strength`), if the soil varies along the path.
    pub soil_strength: Option<std::sync::Arc<Vec<f64>>>,
    /// Measurements that arrive one controller period late, if the sensor delay varies by a sample.
    pub late_measurements: Option<LateMeasurements>,
}

/// Each controller sample's measurement after the first arrives one controller period late with probability
/// `probability`, independently, from a stream seeded by `seed` (one variate per sample whatever the probability,
/// so a larger probability makes late the samples a smaller one made late, and more). A late sample's
/// measurement reaches the controller a controller period later, so at that sample the controller has the previous
/// sample's measurement (held, or itself arriving late): its sensor delay is one period longer. A late measurement
/// that arrives with an on-time successor is superseded by it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LateMeasurements {
    pub probability: f64,
    pub seed: u64,
}

impl LateMeasurements {
    /// Which of the first `n` samples' measurements are late.
    pub fn pattern(&self, n: usize) -> Vec<bool> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        (0..n)
            .map(|k| {
                let u: f64 = StandardUniform.sample(&mut rng);
                k > 0 && u < self.probability
            })
            .collect()
    }
}

/// One recorded value per controller sample: a scalar (`f64`, stored as an (n,) series) or a row of `N` numbers
/// (`[f64; N]`, stored as (n, N)).
pub trait SignalRow: Copy {
    /// Columns of the stored series; 0 for a scalar series.
    const COLUMNS: usize;
    /// The series flattened row by row.
    fn flatten(series: Vec<Self>) -> Vec<f64>;
}

impl SignalRow for f64 {
    const COLUMNS: usize = 0;
    fn flatten(series: Vec<Self>) -> Vec<f64> {
        series
    }
}

impl<const N: usize> SignalRow for [f64; N] {
    const COLUMNS: usize = N;
    fn flatten(series: Vec<Self>) -> Vec<f64> {
        series.into_flattened()
    }
}

/// A recorded signal as the binding hands it on: name, columns (0 = scalar series), documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal {
    pub name: &'static str,
    pub columns: usize,
    pub doc: &'static str,
}

/// The one list of recorded signals. It generates the `RunResult` fields, the `Sample` pushed at every controller
/// sample (a struct literal, so that a signal cannot be left out), the reservation, and the `SIGNALS` table the
/// Python binding and `RunResult` are built from.
macro_rules! signals {
    ($($(#[doc = $doc:literal])+ $name:ident: $ty:ty,)*) => {
        /// The recorded time series, one entry per controller sample (before the sample's command is applied).
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct RunResult {
            $($(#[doc = $doc])+ pub $name: Vec<$ty>,)*
            /// Physics steps per controller sample and the physics step.
            pub substeps: usize,
            pub dt: f64,
        }

        /// One controller sample of every signal.
        #[derive(Debug, Clone, Copy)]
        pub struct Sample {
            $(pub $name: $ty,)*
        }

        /// Every recorded signal, in the order of `RunResult`'s fields.
        pub const SIGNALS: &[Signal] = &[$(Signal {
            name: stringify!($name),
            columns: <$ty as SignalRow>::COLUMNS,
            doc: concat!($($doc),+),
        },)*];

        impl RunResult {
            fn reserve(&mut self, n: usize) {
                $(self.$name.reserve(n);)*
            }
            fn push(&mut self, s: Sample) {
                $(self.$name.push(s.$name);)*
            }
            /// The series in the order of [`SIGNALS`], each flattened row by row (the buffers move, no copy of a
            /// scalar series).
            pub fn into_columns(self) -> Vec<(Signal, Vec<f64>)> {
                let mut out = Vec::with_capacity(SIGNALS.len());
                let mut names = SIGNALS.iter();
                $(if let Some(s) = names.next() {
                    out.push((*s, <$ty as SignalRow>::flatten(self.$name)));
                })*
                out
            }
        }
    };
}

signals! {
    /// Time of the controller sample, s.
    t: f64,
    /// True joint angles, rad.
    q: [f64; 3],
    /// Joint angles as the controller sees them (noise, encoder, sensor delay), rad.
    q_measured: [f64; 3],
    /// Reference joint angles, rad.
    q_desired: [f64; 3],
    /// True joint rates, rad/s.
    qd: [f64; 3],
    /// Controller output: desired joint angles fed to the actuators, rad.
    u: [f64; 3],
    /// Tooth tip, m.
    tip: [f64; 2],
    /// Tooth tip of the reference pose, m.
    tip_desired: [f64; 2],
    /// Desired rod lengths (cylinder commands), m.
    cylinder_command: [f64; 3],
    /// Actual rod lengths, m.
    cylinder_length: [f64; 3],
    /// (p_A, p_B) of boom, stick, bucket, Pa.
    pressures: [f64; 6],
    /// Cylinder forces along the rods, N.
    rod_force: [f64; 3],
    /// Soil force on the tooth tip (x, z), N.
    soil_force: [f64; 2],
    /// Cut depth, m.
    cut_depth: f64,
}

impl RunResult {
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// One closed-loop run from the reference's first to its last sample.
pub fn run(
    cfg: &Config,
    reference: &Reference,
    controller: &mut dyn Controller,
    opts: &RunOptions,
) -> Result<RunResult> {
    let mut plant = Plant::new(cfg, opts.seed, opts.passive)?;
    if let Some(factor) = &opts.soil_strength {
        plant.soil_mut().set_strength(factor.to_vec())?;
    }
    let dt = plant.dt();
    let period = controller.period();
    positive_period(period)?;
    // The controller holds its output for a whole number of physics steps; anything else would run it at a rate
    // it was not designed for.
    let ratio = period / dt;
    let substeps = ratio.round().max(1.0) as usize;
    if (ratio - substeps as f64).abs() > 1e-6 * ratio {
        return Err(SimError::ControllerPeriod { period, dt });
    }
    let t0 = reference.t0();
    let q0 = opts.q0.unwrap_or(reference.sample(t0).q);
    plant.reset(&q0, None)?;
    controller.reset(t0, &q0, reference)?;
    let kin = plant.kinematics().clone();
    // One sample per controller period from the first to the last sample of the reference. The
    // tolerance keeps the final sample when the period's rounding leaves the quotient a few ulps
    // short of a whole number (10 s / 1e-5 s = 999999.9999...).
    let periods = (reference.t_end() - t0) / (substeps as f64 * dt);
    let n = (periods + 1e-9 * periods.max(1.0)).floor() as usize + 1;
    let mut out = RunResult {
        substeps,
        dt,
        ..Default::default()
    };
    out.reserve(n);
    // The loop's timing: sample k's measurement is taken `sensor` physics steps before the sample (the arm rested
    // at q0 before the run) and reaches the controller at the sample (a late one a sample later), its command
    // reaches the plant `actuator` steps after it, and the plant holds its last command in between. The plant is
    // stepped from one such event to the next; without delays the events are the samples themselves and the loop
    // makes exactly the calls of an undelayed loop.
    let steps = LoopSteps::new(&cfg.timing, dt)?;
    let late = opts.late_measurements.map(|l| l.pattern(n));
    let arrives = |k: usize| k * substeps + late.as_ref().map_or(0, |l| substeps * l[k] as usize);
    let mut sensor: DelayLine<[f64; 3]> = DelayLine::default();
    let mut actuator: DelayLine<[f64; 3]> = DelayLine::default();
    let mut next_measured = 0;
    while next_measured < n && next_measured * substeps < steps.sensor {
        sensor.send(arrives(next_measured), steps.encode(plant.measure()));
        next_measured += 1;
    }
    let mut last_measured = None;
    let mut step = 0;
    for k in 0..n {
        let sample = k * substeps;
        loop {
            if let Some(u) = actuator.receive(step) {
                plant.set_joint_command(&u)?;
            }
            while next_measured < n && next_measured * substeps - steps.sensor == step {
                sensor.send(arrives(next_measured), steps.encode(plant.measure()));
                next_measured += 1;
            }
            if step >= sample {
                break;
            }
            let mut next = sample;
            if next_measured < n {
                next = next.min(next_measured * substeps - steps.sensor);
            }
            if let Some(due) = actuator.next_due() {
                next = next.min(due);
            }
            plant.step(None, next - step).map_err(|e| match e {
                SimError::Diverged { t: tp, state } => SimError::Diverged { t: t0 + tp, state },
                other => other,
            })?;
            step = next;
        }
        let t = t0 + sample as f64 * dt;
        // Nothing new (a late measurement): the controller holds the last one it received.
        let y = sensor.receive(sample).or(last_measured).ok_or_else(|| {
            SimError::Shape(format!("no measurement reached the controller at t = {t}"))
        })?;
        last_measured = Some(y);
        let r = reference.sample(t);
        controller.actuator_limited(plant.actuator_limited());
        let u = controller.control(t, &y, reference);
        if !u.iter().all(|x| x.is_finite()) {
            return Err(SimError::Diverged {
                t,
                state: format!("controller output not finite: u = {u:?}, measured q = {y:?}"),
            });
        }
        actuator.send(sample + steps.actuator, u);
        if let Some(u) = actuator.receive(step) {
            plant.set_joint_command(&u)?;
        }
        let s = plant.state();
        out.push(Sample {
            t,
            q: s.q,
            q_measured: y,
            q_desired: r.q,
            qd: s.qd,
            u,
            tip: s.tip,
            tip_desired: kin.tip(&r.q).0,
            cylinder_command: s.command,
            cylinder_length: s.cylinder_lengths,
            pressures: s.pressures,
            rod_force: s.rod_forces,
            soil_force: s.soil_force,
            cut_depth: s.cut_depth,
        });
    }
    Ok(out)
}

/// Many seeded runs in parallel (rayon's global pool). Results are in the order of `seeds`.
pub fn run_batch(
    cfg: &Config,
    reference: &Reference,
    spec: &ControllerSpec,
    seeds: &[u64],
    opts: &RunOptions,
) -> Vec<Result<RunResult>> {
    seeds
        .par_iter()
        .map(|&seed| {
            let mut ctl = spec.build(cfg)?;
            let o = RunOptions {
                seed,
                ..opts.clone()
            };
            run(cfg, reference, ctl.as_mut(), &o)
        })
        .collect()
}

/// `run_batch` on a dedicated pool of `threads` threads (0 = rayon's default).
pub fn run_batch_with_threads(
    cfg: &Config,
    reference: &Reference,
    spec: &ControllerSpec,
    seeds: &[u64],
    opts: &RunOptions,
    threads: usize,
) -> Result<Vec<Result<RunResult>>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimError::ThreadPool(e.to_string()))?;
    Ok(pool.install(|| run_batch(cfg, reference, spec, seeds, opts)))
}
