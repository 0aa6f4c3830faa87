//! Owns the closed loop: a controller sampled at its period drives the plant over a reference trajectory, and the
//! run's time series are recorded at every controller sample into plain vectors. `run_batch` executes many seeded
//! runs in parallel with rayon; each run is a pure function of (configuration, reference, controller spec, seed),
//! so the results do not depend on the thread count. A diverging run returns `SimError::Diverged` (time, state).

use rayon::prelude::*;

use crate::config::Config;
use crate::controller::{Controller, ControllerSpec};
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
}

/// The recorded time series, one entry per controller sample (before the sample's command is applied).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunResult {
    pub t: Vec<f64>,
    /// True, measured and reference joint angles, rad.
    pub q: Vec<[f64; 3]>,
    pub q_measured: Vec<[f64; 3]>,
    pub q_desired: Vec<[f64; 3]>,
    pub qd: Vec<[f64; 3]>,
    /// Controller output: desired joint angles fed to the actuators, rad.
    pub u: Vec<[f64; 3]>,
    /// Tooth tip and the tip of the reference pose, m.
    pub tip: Vec<[f64; 2]>,
    pub tip_desired: Vec<[f64; 2]>,
    /// Desired rod lengths (cylinder commands) and actual lengths, m.
    pub cylinder_command: Vec<[f64; 3]>,
    pub cylinder_length: Vec<[f64; 3]>,
    /// (p_A, p_B) of boom, stick, bucket, Pa.
    pub pressures: Vec<[f64; 6]>,
    pub rod_force: Vec<[f64; 3]>,
    /// Soil force on the tooth tip (x, z), N, and the cut depth, m.
    pub soil_force: Vec<[f64; 2]>,
    pub cut_depth: Vec<f64>,
    /// Physics steps per controller sample and the physics step.
    pub substeps: usize,
    pub dt: f64,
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
    if !(period > 0.0 && period.is_finite()) {
        return Err(SimError::Shape(format!(
            "controller period must be positive, got {period}"
        )));
    }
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
    macro_rules! reserve {
        ($($f:ident),*) => { $( out.$f.reserve(n); )* };
    }
    reserve!(
        t,
        q,
        q_measured,
        q_desired,
        qd,
        u,
        tip,
        tip_desired,
        cylinder_command,
        cylinder_length,
        pressures,
        rod_force,
        soil_force,
        cut_depth
    );
    for k in 0..n {
        let t = t0 + (k * substeps) as f64 * dt;
        let y = plant.measure();
        let r = reference.sample(t);
        let u = controller.control(t, &y, reference);
        if !u.iter().all(|x| x.is_finite()) {
            return Err(SimError::Diverged {
                t,
                state: format!("controller output not finite: u = {u:?}, measured q = {y:?}"),
            });
        }
        plant.set_joint_command(&u)?;
        let s = plant.state();
        out.t.push(t);
        out.q.push(s.q);
        out.q_measured.push(y);
        out.q_desired.push(r.q);
        out.qd.push(s.qd);
        out.u.push(u);
        out.tip.push(s.tip);
        out.tip_desired.push(kin.tip(&r.q).0);
        out.cylinder_command.push(s.command);
        out.cylinder_length.push(s.cylinder_lengths);
        out.pressures.push(s.pressures);
        out.rod_force.push(s.rod_forces);
        out.soil_force.push(s.soil_force);
        out.cut_depth.push(s.cut_depth);
        if k + 1 < n {
            plant.step(None, substeps).map_err(|e| match e {
                SimError::Diverged { t: tp, state } => SimError::Diverged { t: t0 + tp, state },
                other => other,
            })?;
        }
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
