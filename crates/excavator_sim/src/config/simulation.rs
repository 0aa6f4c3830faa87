//! Owns `[simulation]`: the integration (physics step, gravity, which arm integrator, joint damping, the divergence
//! threshold), its schema and the checks between its fields and the hydraulics'.

use serde::{Deserialize, Serialize};

use super::schema::{plain_field, section, Bound};
use crate::error::{Result, SimError};

/// Which integrator steps the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmBackend {
    /// rapier2d-f64 reduced-coordinate multibody.
    Rapier,
    /// The closed-form 3-link planar dynamics of `dynamics.rs` (semi-implicit Euler).
    Analytic,
}

impl ArmBackend {
    /// Every backend by its TOML name.
    pub const NAMES: [&'static str; 2] = ["rapier", "analytic"];
}

plain_field!(ArmBackend);

/// s: physics steps from 1 us to 10 ms; beyond 10 ms the servo's 100 rad/s and the valve's resonance are no
/// longer resolved (docs/design.md, "Physics step").
const DT: Bound = Bound::Positive(1e-6, 1e-2);
/// m/s^2: from none to 100, ten times the Earth's (a sign or unit slip beyond it).
const GRAVITY: Bound = Bound::Range(0.0, 100.0);
/// N m s/rad: joint damping up to 1e7, which holds a 100 t link nearly still.
const JOINT_DAMPING: Bound = Bound::Range(0.0, 1e7);
/// Pa: the divergence threshold from 1 bar to 10 GPa (above it oil is no longer a fluid; at least the relief
/// pressure, checked with the hydraulics).
const MAX_PRESSURE: Bound = Bound::Positive(1e5, 1e10);

section! {
    /// The integration.
    pub struct Simulation {
        /// physics step
        pub dt: f64 = number("s", DT),
        /// magnitude of gravity, acting along -z
        pub gravity: f64 = number("m/s^2", GRAVITY),
        /// rapier: the rapier multibody (reduced-coordinate revolute joints); analytic: the closed-form 3-link
        /// model of the same rigid-body equations, about 5x faster per step
        pub backend: ArmBackend = text(&ArmBackend::NAMES),
        /// viscous damping in each revolute joint (0 = frictionless)
        pub joint_damping: [f64; 3] = number("N m s/rad", JOINT_DAMPING),
        /// a chamber pressure above this is reported as a divergence; at least hydraulics.relief_pressure
        pub max_pressure: f64 = number("Pa", MAX_PRESSURE),
    }
}

impl Simulation {
    /// The divergence threshold above the relief pressure, which a healthy run reaches.
    pub(crate) fn validate(&self, relief_pressure: f64) -> Result<()> {
        if self.max_pressure < relief_pressure {
            return Err(SimError::config(
                "simulation.max_pressure",
                format!(
                    "must be at least hydraulics.relief_pressure ({relief_pressure:e}), got {}",
                    self.max_pressure
                ),
            ));
        }
        Ok(())
    }
}
