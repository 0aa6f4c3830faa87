//! Owns the assembled plant (what Python calls `Simulator`): the arm, the cylinders, the soil and the noise stepped
//! together at the physics step (the valve model's cylinders every few steps, see `VALVE_STEPS`). Input: desired
//! cylinder rod lengths (m), held between calls, as in the paper. Output: true joint state, noisy measurements,
//! tip, cylinder lengths, pressures, soil force. A non-finite or unphysical state stops the plant with
//! `SimError::Diverged`, naming the time and the state.

use crate::arm::Arm;
use crate::config::{ArmBackend, Config, HydraulicsModel};
use crate::dynamics::{ArmModel, Cholesky3, StateTerms};
use crate::error::{Result, SimError};
use crate::hydraulics::{ActuatorContext, Hydraulics};
use crate::kinematics::Kinematics;
use crate::noise::NoiseSource;
use crate::soil::Soil;
use crate::urdf;

/// A snapshot of everything the runner records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    pub t: f64,
    pub q: [f64; 3],
    pub qd: [f64; 3],
    pub tip: [f64; 2],
    pub cylinder_lengths: [f64; 3],
    /// Desired rod lengths currently applied.
    pub command: [f64; 3],
    pub rod_forces: [f64; 3],
    /// (p_A, p_B) of boom, stick, bucket, Pa.
    pub pressures: [f64; 6],
    pub soil_force: [f64; 2],
    pub cut_depth: f64,
}

/// Fraction of the spool stroke or of the relief pressure at which an actuator counts as limited.
const ACTUATOR_LIMIT: f64 = 0.999;

/// The nonlinear backhoe.
pub struct Plant {
    cfg: Config,
    kin: Kinematics,
    model: ArmModel,
    arm: Arm,
    hyd: Hydraulics,
    soil: Soil,
    noise: NoiseSource,
    passive: bool,
    t: f64,
    dt: f64,
    command: [f64; 3],
    /// Joint angles matching `command` (cached: the command changes at the controller rate, not every step).
    q_des: [f64; 3],
    /// Reachable cylinder-length interval over the joint limits.
    reach: [[f64; 2]; 3],
    /// Joint torques of the soil force at the last step, N m.
    soil_torque: [f64; 3],
    /// The soil force applied at the last step (the linearly implicit one), N.
    soil_force: [f64; 2],
    /// Physics steps per update of the valve plant (`valve_steps`; 1 for the servo).
    valve_steps: usize,
    /// Physics steps since the last reset.
    steps: usize,
    /// Joint torques of the rod forces from the last update of the actuators, N m.
    rod_torque: [f64; 3],
}

/// Physics steps per update of the valve plant: as many as fit in `VALVE_INTERVAL`, at most `VALVE_STEPS` (the
/// servo is updated every step). Why: updated every step, the valve plant (orifice roots, implicit chamber
/// pressures, the four-bar's moment arms it needs) is half of a step's cost, and its step is set by accuracy
/// alone: the pressures are backward Euler and the spool an exact first-order update, both stable at any step,
/// and the loops they close are slower than 30 rad/s. What needs the short step is the arm in the soil: the soil
/// force's smoothed sign is a damper of about 1e6 N s/m at the tooth, and where the bucket starts from rest in
/// the soil the closed loop's path depends on how finely that contact is resolved. Measured on the `realistic`
/// levelling pass (docs/benchmarks.md, "Design studies"): everything at 2e-4 s puts the tooth tip 3.5 mm off a
/// 1e-5 s run, the valves at 2e-4 s and the arm at 1e-4 s 0.8 mm; with the arm at 1e-4 s, updating the valves
/// every 1 to 10 steps moves the tip's path by at most 0.18 mm (every 20: 0.3 mm). So the valves advance by
/// their interval at once, at its start (from the rod speeds there), their rod forces' joint torques are held
/// over it, and a new command reaches them at their next update. The cap in steps keeps a fine reference run
/// (1e-5 s) fine in the valves too.
const VALVE_STEPS: usize = 10;
/// The longest interval between updates of the valve plant, s.
const VALVE_INTERVAL: f64 = 1e-3;

/// Physics steps of `dt` per update of the valve plant.
fn valve_steps(dt: f64) -> usize {
    // The tolerance counts 1e-3 / 1e-4 = 9.999... as 10.
    ((VALVE_INTERVAL / dt) * (1.0 + 1e-9))
        .floor()
        .clamp(1.0, VALVE_STEPS as f64) as usize
}

impl Plant {
    /// A plant at the start pose of the levelling pass, at rest, cylinders holding it. `passive`: the cylinders
    /// exert no force, there is no soil and no process disturbance (the free arm under gravity); `measure()` stays
    /// noisy.
    pub fn new(cfg: &Config, seed: u64, passive: bool) -> Result<Self> {
        cfg.validate()?;
        let kin = Kinematics::from_config(cfg)?;
        let model = ArmModel::from_config(cfg);
        let arm = Arm::new(cfg)?;
        let hyd = Hydraulics::new(cfg)?;
        let soil = Soil::new(cfg)?;
        let noise = NoiseSource::new(&cfg.noise, seed);
        let mut reach = [[0.0; 2]; 3];
        for (i, r) in reach.iter_mut().enumerate() {
            let mut lo = [0.0, -1.0, -0.5];
            let mut hi = lo;
            lo[i] = kin.limits[i][0];
            hi[i] = kin.limits[i][1];
            let a = kin.cylinder_lengths(&lo)?[i];
            let b = kin.cylinder_lengths(&hi)?[i];
            *r = [a.min(b), a.max(b)];
        }
        let mut plant = Plant {
            cfg: cfg.clone(),
            kin,
            model,
            arm,
            hyd,
            soil,
            noise,
            passive,
            t: 0.0,
            dt: cfg.simulation.dt,
            command: [0.0; 3],
            q_des: [0.0; 3],
            reach,
            soil_torque: [0.0; 3],
            soil_force: [0.0; 2],
            valve_steps: valve_steps(cfg.simulation.dt),
            steps: 0,
            rod_torque: [0.0; 3],
        };
        if plant.hyd.model() == HydraulicsModel::Servo {
            plant.valve_steps = 1;
        }
        let lv = &cfg.levelling;
        let q0 = plant
            .kin
            .inverse([lv.x_start, lv.grade_z], lv.phi_deg.to_radians())
            .map_err(crate::config::Levelling::out_of_reach)?;
        plant.reset(&q0, None)?;
        Ok(plant)
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }
    pub fn arm_model(&self) -> &ArmModel {
        &self.model
    }
    pub fn dt(&self) -> f64 {
        self.dt
    }
    pub fn t(&self) -> f64 {
        self.t
    }
    pub fn passive(&self) -> bool {
        self.passive
    }
    pub fn q(&self) -> [f64; 3] {
        self.arm.q()
    }
    pub fn qd(&self) -> [f64; 3] {
        self.arm.qd()
    }
    /// Tooth tip (x, z), m.
    pub fn tip(&self) -> [f64; 2] {
        self.kin.tip(&self.arm.q()).0
    }
    /// Cylinder pin-to-pin lengths, m.
    pub fn cylinder_lengths(&self) -> Result<[f64; 3]> {
        self.kin.cylinder_lengths(&self.arm.q())
    }
    /// The desired rod lengths being applied.
    pub fn command(&self) -> [f64; 3] {
        self.command
    }
    pub fn pressures(&self) -> [f64; 6] {
        self.hyd.pressures()
    }
    pub fn rod_forces(&self) -> [f64; 3] {
        if self.passive {
            [0.0; 3]
        } else {
            self.hyd.forces()
        }
    }
    pub fn soil(&self) -> &Soil {
        &self.soil
    }
    /// The soil, to give it a strength that varies along the path (`Soil::set_strength`).
    pub fn soil_mut(&mut self) -> &mut Soil {
        &mut self.soil
    }
    /// The soil force on the tooth tip applied at the last step (x, z), N.
    pub fn soil_force(&self) -> [f64; 2] {
        self.soil_force
    }
    /// Total mechanical energy of the arm (kinetic + gravity), J.
    pub fn energy(&self) -> f64 {
        self.model.energy(&self.arm.q(), &self.arm.qd())
    }
    /// Reachable cylinder lengths over the joint limits, `[[min, max]; 3]`.
    pub fn reachable_lengths(&self) -> [[f64; 2]; 3] {
        self.reach
    }

    /// Noisy joint angles (one sensor sample).
    pub fn measure(&mut self) -> [f64; 3] {
        let q = self.arm.q();
        self.noise.measure(&q)
    }

    /// Per joint: is its actuator at a limit? A valve spool within 0.1 % of full stroke, or a chamber within
    /// 0.1 % of the relief pressure (its relief valve opens). What a machine's valve electronics know of their own
    /// spool commands and pressure switches.
    pub fn actuator_limited(&self) -> [bool; 3] {
        let spool = self.hyd.spool();
        let p = self.hyd.pressures();
        let relief = self.hyd.cylinders().relief;
        [0, 1, 2].map(|i| {
            spool[i].abs() >= ACTUATOR_LIMIT * 1.0
                || p[2 * i].max(p[2 * i + 1]) >= ACTUATOR_LIMIT * relief
        })
    }

    /// Restart the noise streams.
    pub fn reseed(&mut self, seed: u64) {
        self.noise.reseed(seed);
    }

    /// Everything at once.
    pub fn state(&self) -> PlantState {
        let q = self.arm.q();
        PlantState {
            t: self.t,
            q,
            qd: self.arm.qd(),
            tip: self.kin.tip(&q).0,
            cylinder_lengths: self.kin.cylinder_lengths(&q).unwrap_or([f64::NAN; 3]),
            command: self.command,
            rod_forces: self.rod_forces(),
            pressures: self.hyd.pressures(),
            soil_force: self.soil_force,
            cut_depth: self.soil.depth(),
        }
    }

    /// Put the arm at q (rad) with rates qd (default zero), t = 0, fresh terrain; the command holds the pose and
    /// the chamber pressures carry its static load.
    pub fn reset(&mut self, q: &[f64; 3], qd: Option<&[f64; 3]>) -> Result<()> {
        self.kin.check_limits(q)?;
        let qd = qd.copied().unwrap_or([0.0; 3]);
        if !qd.iter().all(|x| x.is_finite()) {
            return Err(SimError::Shape(format!("non-finite joint rates {qd:?}")));
        }
        self.arm.set_state(q, &qd)?;
        let (len, arms) = self.kin.cylinders(q)?;
        let g = self.model.gravity_torques(q);
        let hold = [0, 1, 2].map(|i| g[i] / arms[i]);
        self.hyd.reset_hold(&hold, q);
        self.command = len;
        self.q_des = *q;
        self.soil.reset();
        self.soil_torque = [0.0; 3];
        self.soil_force = [0.0; 2];
        self.steps = 0;
        self.rod_torque = [0.0; 3];
        self.t = 0.0;
        Ok(())
    }

    /// Set the desired rod lengths (m). Non-finite values are an error; lengths beyond the stroke are clipped to
    /// the reachable range (the cylinder runs to its end stop).
    pub fn set_command(&mut self, u: &[f64; 3]) -> Result<()> {
        if !u.iter().all(|x| x.is_finite()) {
            return Err(SimError::Shape(format!(
                "non-finite cylinder command {u:?}"
            )));
        }
        let clipped = [0, 1, 2].map(|i| u[i].clamp(self.reach[i][0], self.reach[i][1]));
        if clipped != self.command {
            self.command = clipped;
            if self.hyd.model() == HydraulicsModel::Servo {
                self.q_des = self.kin.joint_angles_from_lengths(&clipped)?;
            }
        }
        Ok(())
    }

    /// Desired joint angles -> desired rod lengths (clipped at the joint limits), and apply them.
    pub fn set_joint_command(&mut self, q_des: &[f64; 3]) -> Result<()> {
        if !q_des.iter().all(|x| x.is_finite()) {
            return Err(SimError::Shape(format!(
                "non-finite desired joint angles {q_des:?}"
            )));
        }
        let lim = self.kin.limits;
        let q = [0, 1, 2].map(|i| q_des[i].clamp(lim[i][0], lim[i][1]));
        let len = self.kin.cylinder_lengths(&q)?;
        self.command = len;
        self.q_des = q;
        Ok(())
    }

    /// Advance n physics steps, holding `u` (desired rod lengths, m) if given, else the last command.
    pub fn step(&mut self, u: Option<&[f64; 3]>, n: usize) -> Result<()> {
        if let Some(u) = u {
            self.set_command(u)?;
        }
        for _ in 0..n {
            self.step_once()?;
        }
        Ok(())
    }

    fn step_once(&mut self) -> Result<()> {
        let dt = self.dt;
        let q = self.arm.q();
        let qd = self.arm.qd();
        let mut tau = [0.0; 3];
        // The equations of motion at this state, once they are computed (servo, soil); the analytic arm reuses them.
        let mut terms: Option<StateTerms> = None;
        let update = self.steps % self.valve_steps == 0;
        self.steps += 1;
        if !self.passive {
            let frame = self.kin.tip_frame(&q);
            if update {
                // One sine and cosine of theta1 serves the tip frame and the boom cylinder.
                let (y, arms) = match self.kin.cylinders_at(&q, frame.sin_cos[0]) {
                    Ok(v) => v,
                    Err(e) => return Err(self.diverged(format!("{e}"))),
                };
                let y_dot = [0, 1, 2].map(|i| arms[i] * qd[i]);
                let servo = self.hyd.model() == HydraulicsModel::Servo;
                terms = servo.then(|| StateTerms::new(self.model.terms_at(&frame.sin_cos, &qd)));
                let (mass, coriolis, gravity) =
                    terms.map_or(([[0.0; 3]; 3], [0.0; 3], [0.0; 3]), |t| t.terms);
                let ctx = ActuatorContext {
                    q: &q,
                    qd: &qd,
                    q_des: &self.q_des,
                    mass: &mass,
                    coriolis: &coriolis,
                    gravity: &gravity,
                    moment_arms: &arms,
                    y: &y,
                    y_des: &self.command,
                    y_dot: &y_dot,
                    external: &self.soil_torque,
                };
                let f = self.hyd.step(dt * self.valve_steps as f64, &ctx);
                for i in 0..3 {
                    self.rod_torque[i] = f[i] * arms[i];
                }
            }
            tau = self.rod_torque;
            // Soil at the tooth tip.
            let jac = frame.jacobian;
            let vel = [
                jac[0][0] * qd[0] + jac[0][1] * qd[1] + jac[0][2] * qd[2],
                jac[1][0] * qd[0] + jac[1][1] * qd[1] + jac[1][2] * qd[2],
            ];
            let mut fs = self.soil.step(frame.tip, vel, frame.bucket_pin);
            let d = self.soil.velocity_jacobian();
            if d.iter().flatten().any(|x| *x != 0.0) {
                let state = terms.get_or_insert_with(|| {
                    StateTerms::new(self.model.terms_at(&frame.sin_cos, &qd))
                });
                let (_, c, g) = state.terms;
                let damping = &self.cfg.simulation.joint_damping;
                let free = [0, 1, 2].map(|i| tau[i] - c[i] - g[i] - damping[i] * qd[i]);
                fs = linearly_implicit_force(dt, fs, &d, &jac, &state.factor(), &free);
                // The linearisation can step past the smoothing's saturation; the model never gives more.
                let magnitude = fs[0].hypot(fs[1]);
                let bound = self.soil.force_bound();
                if magnitude > bound {
                    fs = [fs[0] * bound / magnitude, fs[1] * bound / magnitude];
                }
            }
            self.soil_force = fs;
            for j in 0..3 {
                self.soil_torque[j] = jac[0][j] * fs[0] + jac[1][j] * fs[1];
                tau[j] += self.soil_torque[j];
            }
            // The analytic arm needs the terms at this state anyway: from the frame's sines and cosines.
            if terms.is_none() && self.arm.backend() == ArmBackend::Analytic {
                terms = Some(StateTerms::new(self.model.terms_at(&frame.sin_cos, &qd)));
            }
        }
        self.arm.step_with_terms(dt, &tau, terms.as_mut());
        // One divergence check per step, at its end: a non-finite or runaway state after the arm's
        // step stays one after the (finite) process disturbance.
        // The passive arm is the validation case (free arm under gravity): no process disturbance either.
        if !self.passive && self.noise.has_process() {
            let (dq, dqd) = self.noise.process_increment(dt);
            self.arm.disturb(&dq, &dqd)?;
        }
        self.t += dt;
        self.check()
    }

    fn check(&self) -> Result<()> {
        let q = self.arm.q();
        let qd = self.arm.qd();
        if !q.iter().chain(qd.iter()).all(|x| x.is_finite()) {
            return Err(self.diverged("non-finite joint state".into()));
        }
        if qd.iter().any(|x| x.abs() > 100.0) {
            return Err(self.diverged("joint rate above 100 rad/s".into()));
        }
        // The servo's pressures are derived from its force, not states; only the valve model can blow up in them.
        let p = self.hyd.pressures();
        let valve = self.hyd.model() == HydraulicsModel::Valve;
        if p.iter()
            .any(|x| !x.is_finite() || (valve && x.abs() > self.cfg.simulation.max_pressure))
        {
            return Err(self.diverged(format!(
                "chamber pressure beyond simulation.max_pressure = {:e} Pa",
                self.cfg.simulation.max_pressure
            )));
        }
        Ok(())
    }

    fn diverged(&self, why: String) -> SimError {
        let q = self.arm.q();
        let qd = self.arm.qd();
        let p = self.hyd.pressures();
        SimError::Diverged {
            t: self.t,
            state: format!(
                "{why}; q = [{:.6}, {:.6}, {:.6}] rad, qd = [{:.6}, {:.6}, {:.6}] rad/s, pressures = [{:.3e}, {:.3e}, {:.3e}, {:.3e}, {:.3e}, {:.3e}] Pa",
                q[0], q[1], q[2], qd[0], qd[1], qd[2], p[0], p[1], p[2], p[3], p[4], p[5]
            ),
        }
    }

    /// The arm as URDF (same zero and sign of the joint angles as the simulator).
    pub fn to_urdf(&self) -> String {
        urdf::to_urdf(&self.cfg)
    }
}

/// The soil force of one step taken linearly implicitly in the tip velocity (Rosenbrock-Euler): with `d` = dF/dv,
/// the tip's inverse inertia G = J M^-1 J' and its acceleration without soil a = J M^-1 `free`, the velocity change
/// over the step solves (I - dt G d) dv = dt (a + G F) and the force applied is F + d dv. The tanh smoothing of
/// the force's sign at rest is a damper of F_t / velocity_smoothing (about 1e6 N s/m in the paper preset), which
/// an explicit step would make chatter beyond dt of about 1e-4 s; this keeps it stable at any step and equals the
/// explicit force when d = 0. Falls back to the explicit force if the 2 x 2 system is singular.
fn linearly_implicit_force(
    dt: f64,
    f: [f64; 2],
    d: &[[f64; 2]; 2],
    jac: &[[f64; 3]; 2],
    factor: &Cholesky3,
    free: &[f64; 3],
) -> [f64; 2] {
    let minv_jt = [0, 1].map(|k| factor.solve(&jac[k]));
    let minv_free = factor.solve(free);
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let g = [0, 1].map(|i| [0, 1].map(|k| dot(&jac[i], &minv_jt[k])));
    let a = [0, 1].map(|i| dot(&jac[i], &minv_free));
    let gd = [0, 1].map(|i| [0, 1].map(|j| g[i][0] * d[0][j] + g[i][1] * d[1][j]));
    let m = [0, 1].map(|i| [0, 1].map(|j| if i == j { 1.0 } else { 0.0 } - dt * gd[i][j]));
    let rhs = [0, 1].map(|i| dt * (a[i] + g[i][0] * f[0] + g[i][1] * f[1]));
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if !det.is_finite() || det.abs() <= 1e-12 {
        return f;
    }
    let dv = [
        (m[1][1] * rhs[0] - m[0][1] * rhs[1]) / det,
        (m[0][0] * rhs[1] - m[1][0] * rhs[0]) / det,
    ];
    [0, 1].map(|i| f[i] + d[i][0] * dv[0] + d[i][1] * dv[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_valves_are_updated_at_most_every_millisecond_and_every_ten_steps() {
        assert_eq!(valve_steps(1e-4), 10);
        assert_eq!(valve_steps(1e-5), 10);
        assert_eq!(valve_steps(2e-4), 5);
        assert_eq!(valve_steps(5e-4), 2);
        assert_eq!(valve_steps(1e-3), 1);
        assert_eq!(valve_steps(5e-3), 1);
    }

    /// The valves hold their rod forces between updates, the servo's change every step.
    #[test]
    fn the_valve_plant_updates_every_tenth_step_and_the_servo_every_step() {
        for (preset, every) in [("realistic", 10), ("paper", 1)] {
            let mut cfg = Config::preset(preset).unwrap();
            cfg.simulation.dt = 1e-4;
            let mut plant = Plant::new(&cfg, 0, false).unwrap();
            let mut u = plant.command();
            u[1] += 0.01;
            plant.set_command(&u).unwrap();
            let mut changes = Vec::new();
            let mut last = plant.rod_forces();
            for k in 0..40 {
                plant.step(None, 1).unwrap();
                let f = plant.rod_forces();
                if f != last {
                    changes.push(k);
                }
                last = f;
            }
            let expected: Vec<usize> = (0..40).step_by(every).collect();
            assert_eq!(changes, expected, "{preset}");
        }
    }
}
