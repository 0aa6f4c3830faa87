//! Owns the actuators: the three cylinders as force elements along their pin lines, driven from desired rod lengths.
//! Two models (chosen by `hydraulics.model`):
//! - `servo` (preset `paper`, `servo.rs`): an idealised stiff, well-damped rod-length servo. Real hydraulics of
//!   this machine cannot reach the paper's 94-100 rad/s (docs/reference/soil-and-hydraulics.md), so, as a
//!   motion-driven joint in Simscape, the rod force is the inverse-dynamics force that makes each joint follow
//!   omega^2 / (s^2 + 2 zeta omega s + omega^2) from its desired angle (the desired rod length mapped through the
//!   exact cylinder kinematics), limited to what the bore and relief pressure allow. That is the paper's Table 1
//!   with c = 1.
//! - `valve` (preset `realistic`, `valve.rs`): valve-controlled double-acting cylinders (Merritt): orifice flows,
//!   chamber pressures with the bulk modulus, port relief valves, the pump's flow limit, Coulomb and viscous
//!   friction, and the inner rod-position loop x_v = kp (y_d - y) - kv dy/dt - kpf highpass(p_L), saturated at
//!   the spool stroke, through a first-order spool. The pressures are stiff, so each chamber is updated by
//!   backward Euler (a monotone scalar equation solved by safeguarded Newton), which is stable at any step. A hold
//!   starts at the valve's null pressures (`Cylinders::hold_pressures`).
//!
//! The rod force F of a cylinder acts equal and opposite on its two pins; the plant maps it to the joint torque
//! F dL/dtheta by virtual work (through the four-bar for the bucket).
//!
//! The two models are an enum (`Actuators`) rather than a trait: the set is closed and chosen once from the
//! configuration, each variant owns only its own parameters and state, and the per-step dispatch is a match the
//! compiler can inline, with no boxing in `Plant` and `Clone` / `Debug` derived. What both share (the cylinders'
//! geometry, relief and tank pressures, the force limits and hold pressures that follow from them, and the last
//! rod forces) lives once in `Hydraulics` and `Cylinders`.

mod servo;
mod valve;

pub use servo::SampledServo;

use crate::config::{Config, HydraulicsModel};
use crate::error::{Result, SimError};
use servo::ServoActuators;
use valve::ValveActuators;

/// Areas and stroke of one cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderGeom {
    /// Piston (bore-side) area, m^2.
    pub area_a: f64,
    /// Annulus (rod-side) area, m^2.
    pub area_b: f64,
    /// Pin-to-pin length at full retraction / extension, m.
    pub y_min: f64,
    pub y_max: f64,
}

/// What the mechanics tells the actuators each step (joint space, per joint).
#[derive(Debug, Clone, Copy)]
pub struct ActuatorContext<'a> {
    pub q: &'a [f64; 3],
    pub qd: &'a [f64; 3],
    /// Desired joint angles matching the desired rod lengths.
    pub q_des: &'a [f64; 3],
    /// Mass matrix, velocity-product and gravity forces of the arm.
    pub mass: &'a [[f64; 3]; 3],
    pub coriolis: &'a [f64; 3],
    pub gravity: &'a [f64; 3],
    /// dL_i/dtheta_i, m/rad.
    pub moment_arms: &'a [f64; 3],
    /// Current and desired rod lengths, rod speeds.
    pub y: &'a [f64; 3],
    pub y_des: &'a [f64; 3],
    pub y_dot: &'a [f64; 3],
    /// External joint torques (soil), N m, of the previous step.
    pub external: &'a [f64; 3],
}

/// The three cylinders and the pressures that bound them, common to both actuator models.
#[derive(Debug, Clone)]
pub struct Cylinders {
    pub geom: [CylinderGeom; 3],
    /// Relief (and supply) pressure, Pa.
    pub relief: f64,
    /// Tank pressure, Pa.
    pub tank: f64,
}

impl Cylinders {
    fn new(cfg: &Config) -> Self {
        let c = &cfg.cylinders;
        let area = |d: f64| std::f64::consts::PI * d * d / 4.0;
        let mk = |bore: f64, rod: f64, r: [f64; 2]| CylinderGeom {
            area_a: area(bore),
            area_b: area(bore) - area(rod),
            y_min: r[0],
            y_max: r[1],
        };
        Cylinders {
            geom: [
                mk(c.boom.bore, c.boom.rod_diameter, c.boom.length_range),
                mk(c.stick.bore, c.stick.rod_diameter, c.stick.length_range),
                mk(c.bucket.bore, c.bucket.rod_diameter, c.bucket.length_range),
            ],
            relief: cfg.hydraulics.relief_pressure,
            tank: cfg.hydraulics.tank_pressure,
        }
    }

    /// Push / pull force limits of cylinder i at relief pressure, N.
    pub fn force_limits(&self, i: usize) -> [f64; 2] {
        let g = &self.geom[i];
        [
            -(self.relief * g.area_b - self.tank * g.area_a),
            self.relief * g.area_a - self.tank * g.area_b,
        ]
    }

    /// Chamber pressures that hold the rod force `f` of cylinder i at rest. A closed critically lapped valve traps
    /// any pair with p_A A_A - p_B A_B = f; the one chosen is where a valve with a small symmetric underlap (or
    /// null leakage) settles: each port balances its supply and tank edges, (p_S - p_A)(p_S - p_B) = (p_A - p_T)
    /// (p_B - p_T), i.e. p_A + p_B = p_S + p_T, whatever the edges' sizes. It is also where an area-matched valve's
    /// pressures stay in slow motion in either direction, so the loop starts at its small-signal operating point
    /// rather than at one chamber's tank pressure, where the meter-out edge has no flow gain. Where that pair
    /// leaves [p_T, relief], the low chamber sits at tank pressure.
    pub fn hold_pressures(&self, i: usize, f: f64) -> (f64, f64) {
        let g = self.geom[i];
        let (pt, relief) = (self.tank, self.relief);
        let sum = relief + pt;
        let mut p_a = (f + sum * g.area_b) / (g.area_a + g.area_b);
        let mut p_b = sum - p_a;
        if p_b < pt {
            p_b = pt;
            p_a = (f + pt * g.area_b) / g.area_a;
        } else if p_a < pt {
            p_a = pt;
            p_b = (pt * g.area_a - f) / g.area_b;
        }
        (p_a.clamp(0.0, relief), p_b.clamp(0.0, relief))
    }
}

/// The actuator model of all three cylinders, with its own parameters and state.
#[derive(Debug, Clone)]
enum Actuators {
    Servo(ServoActuators),
    Valve(ValveActuators),
}

/// The actuators of all three cylinders.
#[derive(Debug, Clone)]
pub struct Hydraulics {
    cylinders: Cylinders,
    actuators: Actuators,
    /// Last rod forces, N.
    force: [f64; 3],
}

impl Hydraulics {
    pub fn new(cfg: &Config) -> Result<Self> {
        let h = &cfg.hydraulics;
        let cylinders = Cylinders::new(cfg);
        let actuators = match h.model {
            HydraulicsModel::Servo => {
                let s = h.servo.as_ref().ok_or_else(|| {
                    SimError::config(
                        "hydraulics.servo",
                        "section required when hydraulics.model = \"servo\"",
                    )
                })?;
                Actuators::Servo(ServoActuators::new(s))
            }
            HydraulicsModel::Valve => {
                let v = h.valve.as_ref().ok_or_else(|| {
                    SimError::config(
                        "hydraulics.valve",
                        "section required when hydraulics.model = \"valve\"",
                    )
                })?;
                Actuators::Valve(ValveActuators::new(v, h, &cylinders))
            }
        };
        Ok(Hydraulics {
            cylinders,
            actuators,
            force: [0.0; 3],
        })
    }

    pub fn model(&self) -> HydraulicsModel {
        match self.actuators {
            Actuators::Servo(_) => HydraulicsModel::Servo,
            Actuators::Valve(_) => HydraulicsModel::Valve,
        }
    }

    /// The cylinders' geometry and pressure bounds.
    pub fn cylinders(&self) -> &Cylinders {
        &self.cylinders
    }

    /// Push / pull force limits of cylinder i at relief pressure, N.
    pub fn force_limits(&self, i: usize) -> [f64; 2] {
        self.cylinders.force_limits(i)
    }

    /// Initialise the chamber pressures so that the cylinders hold the static forces `f` (N) with closed valves,
    /// the servo holding the joint angles `q_hold` (rad).
    pub fn reset_hold(&mut self, f: &[f64; 3], q_hold: &[f64; 3]) {
        match &mut self.actuators {
            Actuators::Servo(s) => s.reset_hold(q_hold),
            Actuators::Valve(v) => v.reset_hold(&self.cylinders, f),
        }
        self.force = *f;
    }

    /// Chamber pressures (p_A, p_B) per cylinder, Pa. The servo model reports the pressures that would carry its
    /// force with the other chamber at tank pressure.
    pub fn pressures(&self) -> [f64; 6] {
        match &self.actuators {
            Actuators::Servo(_) => servo::carrying_pressures(&self.cylinders, &self.force),
            Actuators::Valve(v) => v.pressures(),
        }
    }

    /// Last rod forces, N (positive extends the cylinder).
    pub fn forces(&self) -> [f64; 3] {
        self.force
    }

    /// Last normalised spool openings (valve model; zero for the servo).
    pub fn spool(&self) -> [f64; 3] {
        match &self.actuators {
            Actuators::Servo(_) => [0.0; 3],
            Actuators::Valve(v) => v.spool(),
        }
    }

    /// Advance the actuator states by `dt` and return the rod forces for this step (N).
    pub fn step(&mut self, dt: f64, ctx: &ActuatorContext) -> [f64; 3] {
        self.force = match &mut self.actuators {
            Actuators::Servo(s) => s.step(&self.cylinders, dt, ctx),
            Actuators::Valve(v) => v.step(&self.cylinders, dt, ctx),
        };
        self.force
    }
}
