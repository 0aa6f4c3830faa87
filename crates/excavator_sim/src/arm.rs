//! Owns the multibody arm: boom, stick and bucket as rapier rigid bodies joined by revolute multibody joints
//! (reduced coordinates), with the reference masses, centres of mass, inertias, gravity and the joint limits as
//! limits. This is the only file that touches rapier. The rest of the crate sees `Arm`: joint angles q, rates qd,
//! joint torques in, `step(dt)`.
//!
//! rapier's 2-D plane is (x, y); the arm's plane is (x, z), so rapier's y is the arm's z and a positive rapier angle
//! is a positive joint angle. The same interface also runs the closed-form model of `dynamics.rs` (backend
//! `analytic`): rapier's full pipeline (islands, broad phase, solver set-up) costs several microseconds per step
//! even for three bodies and no colliders, which is most of the budget of a 10 s run at 0.1 ms; the analytic
//! backend integrates the same equations (semi-implicit Euler, joint stops as inelastic limits) in a fraction of
//! that, and the tests check the two against each other.

use rapier2d_f64::prelude::*;

use crate::config::{ArmBackend, Config};
use crate::dynamics::{accelerations_with, ArmModel, StateTerms};
use crate::error::{Result, SimError};

/// Index of a 2-D revolute joint's angle among rapier's joint axes (x, y, angle).
const ANGLE: usize = 2;

struct RapierArm {
    world: PhysicsWorld,
    bodies: [RigidBodyHandle; 3],
    /// Multibody joint handle of the bucket (any link's handle finds the multibody).
    handle: MultibodyJointHandle,
    /// Assembly (generalized-coordinate) index of each joint.
    dof: [usize; 3],
    link_ids: [usize; 3],
    /// Arm rapier's joint limits only past a stop (see `arm_limits_past_stops`); false keeps them armed always,
    /// rapier's own default, against which the tests check this.
    lazy_limits: bool,
}

fn vanished() -> SimError {
    SimError::Kinematics("multibody vanished".into())
}

/// The arm's multibody, mutably (a free function so that the caller can borrow the body set beside it).
fn multibody_mut(
    joints: &mut MultibodyJointSet,
    handle: MultibodyJointHandle,
) -> Result<&mut Multibody> {
    joints
        .get_mut(handle)
        .map(|(mb, _)| mb)
        .ok_or_else(vanished)
}

impl RapierArm {
    fn new(model: &ArmModel, limits: &[[f64; 2]; 3], damping: &[f64; 3]) -> Result<Self> {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -model.gravity);
        // No contacts exist (no colliders), so one solver iteration is enough: it only resolves the joint limits.
        world.integration_parameters.num_solver_iterations = 1;
        let base = world.insert_body(RigidBodyBuilder::fixed());
        let mut bodies = [base; 3];
        let mut parent = base;
        let mut anchor = 0.0;
        let mut handle = None;
        for i in 0..3 {
            let c = model.coms[i];
            let body = RigidBodyBuilder::dynamic()
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(
                    Vector::new(c[0], c[1]),
                    model.masses[i],
                    model.inertias[i],
                ));
            let h = world.insert_body(body);
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(anchor, 0.0))
                .local_anchor2(Vector::new(0.0, 0.0))
                .limits(limits[i]);
            handle = Some(
                world
                    .insert_multibody_joint(parent, h, joint)
                    .ok_or_else(|| {
                        SimError::Kinematics("rapier refused a multibody joint".to_string())
                    })?,
            );
            bodies[i] = h;
            parent = h;
            anchor = model.lengths[i];
        }
        let handle = handle.ok_or_else(|| SimError::Kinematics("no joints".into()))?;
        let mut arm = RapierArm {
            world,
            bodies,
            handle,
            dof: [0; 3],
            link_ids: [0; 3],
            lazy_limits: true,
        };
        {
            let mb = multibody_mut(&mut arm.world.multibody_joints, arm.handle)?;
            // The root starts as a free joint; forward kinematics collapses it onto the fixed base body.
            mb.forward_kinematics(&arm.world.bodies, true);
            if mb.ndofs() != 3 {
                return Err(SimError::Kinematics(format!(
                    "rapier multibody has {} degrees of freedom, expected 3",
                    mb.ndofs()
                )));
            }
            mb.damping_mut().copy_from_slice(damping);
        }
        for i in 0..3 {
            let link = arm
                .world
                .multibody_joints
                .rigid_body_link(arm.bodies[i])
                .ok_or_else(|| SimError::Kinematics("missing multibody link".into()))?;
            arm.link_ids[i] = link.id;
        }
        let mut dof = [0; 3];
        {
            let (mb, _) = arm.mb()?;
            for i in 0..3 {
                dof[i] = mb
                    .link(arm.link_ids[i])
                    .map(|l| l.assembly_id())
                    .ok_or_else(|| SimError::Kinematics("missing multibody link".into()))?;
            }
        }
        arm.dof = dof;
        Ok(arm)
    }

    fn mb(&self) -> Result<(&Multibody, usize)> {
        self.world
            .multibody_joints
            .get(self.handle)
            .ok_or_else(vanished)
    }

    fn q(&self) -> [f64; 3] {
        let mut q = [0.0; 3];
        if let Ok((mb, _)) = self.mb() {
            for i in 0..3 {
                if let Some(l) = mb.link(self.link_ids[i]) {
                    q[i] = l.joint().coords()[ANGLE];
                }
            }
        }
        q
    }

    fn qd(&self) -> [f64; 3] {
        let mut v = [0.0; 3];
        if let Ok((mb, _)) = self.mb() {
            let g = mb.generalized_velocity();
            for i in 0..3 {
                v[i] = g[self.dof[i]];
            }
        }
        v
    }

    fn set_state(&mut self, q: &[f64; 3], qd: &[f64; 3]) -> Result<()> {
        let cur = self.q();
        let dof = self.dof;
        let mut disp = [0.0; 3];
        let mut vel = [0.0; 3];
        for i in 0..3 {
            disp[dof[i]] = q[i] - cur[i];
            vel[dof[i]] = qd[i];
        }
        let mb = multibody_mut(&mut self.world.multibody_joints, self.handle)?;
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(&vel);
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        Ok(())
    }

    /// Add `dq`, `dqd` to the joint state without refreshing the link poses: rapier's step starts
    /// with the forward kinematics of every multibody (`PhysicsPipeline::step`), and `q()` reads the
    /// joint coordinates, which `apply_displacements` updates. A full `set_state` here cost 7 % of
    /// a plant step (the process noise is applied every step).
    fn disturb(&mut self, dq: &[f64; 3], dqd: &[f64; 3]) -> Result<()> {
        let dof = self.dof;
        let mut disp = [0.0; 3];
        for i in 0..3 {
            disp[dof[i]] = dq[i];
        }
        let mb = multibody_mut(&mut self.world.multibody_joints, self.handle)?;
        mb.apply_displacements(&disp);
        let mut v = mb.generalized_velocity_mut();
        for i in 0..3 {
            v[dof[i]] += dqd[i];
        }
        Ok(())
    }

    /// Switch each joint's rapier limit on only while the joint is past a stop. rapier's limit constraint pushes
    /// only when the coordinate is outside [min, max] at the start of the step (`unit_joint_limit_constraint`:
    /// impulse bounds [0, 0] inside the range), so this is the same physics, bit for bit; but an armed limit
    /// costs a row in the solver (a mass-matrix solve and its passes) at every step (docs/benchmarks.md has the
    /// measured share).
    fn arm_limits_past_stops(&mut self) {
        let Ok(mb) = multibody_mut(&mut self.world.multibody_joints, self.handle) else {
            return;
        };
        for id in self.link_ids {
            if let Some(link) = mb.link_mut(id) {
                let q = link.joint.coords()[ANGLE];
                let data = &mut link.joint.data;
                let stop = &data.limits[ANGLE];
                let past = q < stop.min || q > stop.max;
                data.limit_axes.set(JointAxesMask::ANG_X, past);
            }
        }
    }

    fn step(&mut self, dt: f64, tau: &[f64; 3]) {
        // A joint torque is a couple: +tau on the child, -tau on the parent; only that joint sees it.
        let mut body_torque = [0.0; 3];
        for i in 0..3 {
            body_torque[i] += tau[i];
            if i > 0 {
                body_torque[i - 1] -= tau[i];
            }
        }
        for i in 0..3 {
            if let Some(rb) = self.world.bodies.get_mut(self.bodies[i]) {
                rb.reset_torques(false);
                rb.add_torque(body_torque[i], false);
            }
        }
        if self.lazy_limits {
            self.arm_limits_past_stops();
        }
        self.world.integration_parameters.dt = dt;
        self.world.step();
    }
}

/// Semi-implicit Euler on the closed-form model.
struct AnalyticArm {
    q: [f64; 3],
    qd: [f64; 3],
}

enum Backend {
    Rapier(Box<RapierArm>),
    Analytic(AnalyticArm),
}

/// The arm: one interface over both backends.
pub struct Arm {
    backend: Backend,
    model: ArmModel,
    limits: [[f64; 2]; 3],
    damping: [f64; 3],
}

impl Arm {
    pub fn new(cfg: &Config) -> Result<Self> {
        let model = ArmModel::from_config(cfg);
        let limits = cfg.joint_limits();
        let damping = cfg.simulation.joint_damping;
        let backend = match cfg.simulation.backend {
            ArmBackend::Rapier => {
                Backend::Rapier(Box::new(RapierArm::new(&model, &limits, &damping)?))
            }
            ArmBackend::Analytic => Backend::Analytic(AnalyticArm {
                q: [0.0; 3],
                qd: [0.0; 3],
            }),
        };
        Ok(Arm {
            backend,
            model,
            limits,
            damping,
        })
    }

    /// The rigid-body model (masses, COMs, inertias) both backends share.
    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// Which backend runs.
    pub fn backend(&self) -> ArmBackend {
        match self.backend {
            Backend::Rapier(_) => ArmBackend::Rapier,
            Backend::Analytic(_) => ArmBackend::Analytic,
        }
    }

    pub fn q(&self) -> [f64; 3] {
        match &self.backend {
            Backend::Rapier(r) => r.q(),
            Backend::Analytic(a) => a.q,
        }
    }

    pub fn qd(&self) -> [f64; 3] {
        match &self.backend {
            Backend::Rapier(r) => r.qd(),
            Backend::Analytic(a) => a.qd,
        }
    }

    /// Set joint angles and rates (rad, rad/s).
    pub fn set_state(&mut self, q: &[f64; 3], qd: &[f64; 3]) -> Result<()> {
        if !q.iter().chain(qd.iter()).all(|x| x.is_finite()) {
            return Err(SimError::Shape(format!(
                "non-finite arm state q = {q:?}, qd = {qd:?}"
            )));
        }
        match &mut self.backend {
            Backend::Rapier(r) => r.set_state(q, qd),
            Backend::Analytic(a) => {
                a.q = *q;
                a.qd = *qd;
                Ok(())
            }
        }
    }

    /// Add a disturbance `dq` (rad), `dqd` (rad/s) to the joint state (the process noise).
    pub fn disturb(&mut self, dq: &[f64; 3], dqd: &[f64; 3]) -> Result<()> {
        match &mut self.backend {
            Backend::Rapier(r) => r.disturb(dq, dqd),
            Backend::Analytic(a) => {
                for i in 0..3 {
                    a.q[i] += dq[i];
                    a.qd[i] += dqd[i];
                }
                Ok(())
            }
        }
    }

    /// Advance by `dt` under joint torques `tau` (N m), gravity, joint damping and the joint stops.
    pub fn step(&mut self, dt: f64, tau: &[f64; 3]) {
        self.step_with_terms(dt, tau, None);
    }

    /// `step`, given the equations of motion at the present state if the caller already has them (the analytic
    /// backend then does not compute them again, nor their factor if it is there; rapier has its own).
    pub fn step_with_terms(&mut self, dt: f64, tau: &[f64; 3], terms: Option<&mut StateTerms>) {
        match &mut self.backend {
            Backend::Rapier(r) => r.step(dt, tau),
            Backend::Analytic(a) => {
                let mut own;
                let state = match terms {
                    Some(t) => t,
                    None => {
                        own = StateTerms::new(self.model.terms(&a.q, &a.qd));
                        &mut own
                    }
                };
                let factor = state.factor();
                let terms = state.terms;
                let t = [0, 1, 2].map(|i| tau[i] - self.damping[i] * a.qd[i]);
                let qdd = accelerations_with(&factor, &terms, &t);
                for i in 0..3 {
                    a.qd[i] += dt * qdd[i];
                }
                // A joint that reaches its stop stops (inelastic), it is not an error. The stop acts as
                // an impulse through the mass matrix, so the other joints feel its reaction and the
                // impact can only remove energy (a few Gauss-Seidel passes for simultaneous stops).
                let crossing = (0..3).any(|i| {
                    let [lo, hi] = self.limits[i];
                    let next = a.q[i] + dt * a.qd[i];
                    (next < lo && a.qd[i] < 0.0) || (next > hi && a.qd[i] > 0.0)
                });
                if crossing {
                    // The mass matrix depends on q only, which has not moved yet.
                    let inverse_columns = [0, 1, 2].map(|i| {
                        let mut e = [0.0; 3];
                        e[i] = 1.0;
                        factor.solve(&e)
                    });
                    for _pass in 0..3 {
                        for i in 0..3 {
                            let [lo, hi] = self.limits[i];
                            let next = a.q[i] + dt * a.qd[i];
                            let outward =
                                (next < lo && a.qd[i] < 0.0) || (next > hi && a.qd[i] > 0.0);
                            if outward {
                                let column = inverse_columns[i];
                                let impulse = a.qd[i] / column[i];
                                for j in 0..3 {
                                    a.qd[j] -= column[j] * impulse;
                                }
                            }
                        }
                    }
                }
                for i in 0..3 {
                    a.q[i] += dt * a.qd[i];
                    let [lo, hi] = self.limits[i];
                    a.q[i] = a.q[i].clamp(lo, hi);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arming the limits only past a stop gives rapier's own always-armed result bit for bit, through
    /// hits on both stops of every joint.
    #[test]
    fn limits_armed_past_the_stops_only_match_rapiers_always_armed_limits() {
        let cfg = Config::preset("paper").unwrap();
        let model = ArmModel::from_config(&cfg);
        let limits = cfg.joint_limits();
        let damping = cfg.simulation.joint_damping;
        let mut lazy = RapierArm::new(&model, &limits, &damping).unwrap();
        let mut armed = RapierArm::new(&model, &limits, &damping).unwrap();
        armed.lazy_limits = false;
        let q0 = [0.2, -1.0, -1.5];
        lazy.set_state(&q0, &[0.0; 3]).unwrap();
        armed.set_state(&q0, &[0.0; 3]).unwrap();
        let mut hits = [[false; 2]; 3];
        for k in 0..6000 {
            // Torques that drive every joint into one stop, then into the other.
            let sign = if k < 3000 { 1.0 } else { -1.0 };
            let tau = [sign * 4e5, sign * 1.5e5, sign * 3e4];
            lazy.step(1e-3, &tau);
            armed.step(1e-3, &tau);
            let (q, qd) = (lazy.q(), lazy.qd());
            assert_eq!(
                q.map(f64::to_bits),
                armed.q().map(f64::to_bits),
                "q at step {k}"
            );
            assert_eq!(
                qd.map(f64::to_bits),
                armed.qd().map(f64::to_bits),
                "qd at step {k}"
            );
            for i in 0..3 {
                hits[i][0] |= q[i] < limits[i][0] + 1e-3;
                hits[i][1] |= q[i] > limits[i][1] - 1e-3;
            }
        }
        assert_eq!(hits, [[true; 2]; 3], "every stop reached");
    }
}
