//! Owns `[hydraulics]`: the supply (relief, pump, oil), which actuator model drives the joints, and the
//! parameters of each model (`[hydraulics.servo]`, `[hydraulics.valve]`), with their schema and the checks between
//! their fields.

use serde::{Deserialize, Serialize};

use super::fixed;
use super::schema::{flag, number, table, text, Bound, Key};
use crate::error::{Result, SimError};

// Bounds: mobile hydraulics relieves at 20-35 MPa; the bounds are one to two orders wider than this machine's
// values, so that only slips of units (bar for Pa, L/min for m^3/s) fail.

/// Pa: relief pressures from 1 bar to 100 MPa (about three times mobile hydraulics' highest).
pub(crate) const RELIEF: Bound = Bound::Positive(1e5, 1e8);
/// Pa: effective bulk modulus, from oil full of air (10 MPa) to 10 GPa, several times mineral oil's 1.5 GPa.
const BULK_MODULUS: Bound = Bound::Positive(1e7, 1e10);
/// m^3/s: pump and valve flows from 0.06 L/min to 60 000 L/min.
const FLOW: Bound = Bound::Positive(1e-6, 1.0);
/// Pa: return-line pressure, up to 50 bar (a throttled return; typical is 1-5 bar).
const TANK: Bound = Bound::Range(0.0, 5e6);
/// rad/s: servo bandwidths; 1e4 rad/s is about what a 0.1 ms physics step can still resolve.
const BANDWIDTH: f64 = 1e4;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hydraulics {
    pub relief_pressure: f64,
    pub pump_flow: f64,
    pub bulk_modulus: f64,
    pub tank_pressure: f64,
    pub model: HydraulicsModel,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valve: Option<ValveParams>,
}

/// Which actuator model drives the joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HydraulicsModel {
    /// Idealised stiff, well-damped rod-length servo (the paper's plant, Table 1).
    Servo,
    /// Valve-controlled double-acting cylinders with chamber pressures (Merritt).
    Valve,
}

impl HydraulicsModel {
    /// Every model by its TOML name.
    pub const NAMES: [&'static str; 2] = ["servo", "valve"];
}

/// The idealised servo: per joint, desired -> actual angle behaves as omega^2 / (s^2 + 2 zeta omega s + omega^2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    #[serde(deserialize_with = "fixed")]
    pub omega_n: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub zeta: [f64; 3],
    pub gravity_compensation: bool,
    pub force_limit: bool,
    #[serde(default)]
    #[serde(deserialize_with = "fixed")]
    pub load_rejection: [f64; 3],
}

#[rustfmt::skip]
const SERVO: &[Key] = &[
    number("omega_n", "rad/s", Bound::Positive(0.1, BANDWIDTH), "natural frequency per joint (boom, stick, bucket)"),
    number("zeta", "", Bound::Positive(1e-3, 10.0), "damping ratio per joint"),
    flag(
        "gravity_compensation",
        "add the gravity load of the current pose to the servo force, so the static error is zero (DC gain c = 1)",
    ),
    flag("force_limit", "clip the rod force at relief pressure times the bore (push) or annulus (pull) area"),
    number(
        "load_rejection",
        "rad/s",
        Bound::Range(0.0, BANDWIDTH),
        "per joint, bandwidth of the rejection of external (soil) loads; 0 = none (default). A valve-controlled \
         cylinder under position control is flow-controlled: it holds its position under a static load, so the \
         servo estimates the external joint torque through a first-order lag of this bandwidth and adds it to its \
         force; a pure stiffness (0) deflects by load / (inertia omega_n^2) instead",
    ),
];

/// Valve-controlled cylinders (per cylinder arrays: boom, stick, bucket).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValveParams {
    #[serde(deserialize_with = "fixed")]
    pub valve_flow_nominal: [f64; 3],
    pub valve_dp_nominal: f64,
    #[serde(deserialize_with = "fixed")]
    pub kp: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub dead_volume: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub viscous_friction: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub coulomb_friction: [f64; 3],
    pub leakage: f64,
    pub laminar_dp: f64,
    pub spool_time_constant: f64,
    #[serde(deserialize_with = "fixed")]
    pub pressure_feedback: [f64; 3],
    pub pressure_feedback_tau: f64,
    #[serde(default)]
    #[serde(deserialize_with = "fixed")]
    pub velocity_feedback: [f64; 3],
    #[serde(default)]
    pub area_matched_edges: bool,
}

#[rustfmt::skip]
const VALVE: &[Key] = &[
    number("valve_flow_nominal", "m^3/s", FLOW, "flow through one metering edge at full spool stroke and valve_dp_nominal"),
    number("valve_dp_nominal", "Pa", Bound::Positive(1e4, 1e8), "pressure drop at which valve_flow_nominal is rated"),
    number(
        "kp",
        "1/m",
        Bound::Positive(1e-3, 1e6),
        "normalised spool opening per metre of rod-length error (x_v = kp (y_d - y), saturated at +-1)",
    ),
    number("dead_volume", "m^3", Bound::Positive(1e-6, 1.0), "oil volume of each chamber at its end of stroke, hoses included"),
    number("viscous_friction", "N s/m", Bound::Range(0.0, 1e7), "viscous friction of each cylinder"),
    number("coulomb_friction", "N", Bound::Range(0.0, 1e6), "Coulomb friction of each cylinder"),
    number(
        "leakage",
        "m^3/(s Pa)",
        Bound::Range(0.0, 1e-8),
        "internal leakage across the piston; 1e-8 leaks 60 L/min (this machine's whole pump) at 1 bar",
    ),
    number(
        "laminar_dp",
        "Pa",
        Bound::Positive(1.0, 1e7),
        "below this pressure drop an orifice is treated as laminar, so the flow stays smooth at dp = 0",
    ),
    number(
        "spool_time_constant",
        "s",
        Bound::Range(0.0, 1.0),
        "first-order time constant of the spool (0 = ideal); a second is slower than any proportional valve",
    ),
    number(
        "pressure_feedback",
        "1/Pa",
        Bound::Range(0.0, 1e-5),
        "dynamic (high-passed) load-pressure feedback into the spool command, x_v -= k (p_L - lowpass(p_L)); it \
         damps the valve-cylinder resonance, which has almost no damping of its own, without a leak that would \
         waste pump flow or let the load drift (Merritt ch. 7); 1e-5 moves the spool full stroke per bar",
    ),
    number(
        "pressure_feedback_tau",
        "s",
        Bound::Positive(1e-4, 100.0),
        "time constant of the high-pass of the pressure feedback (the static load passes unaffected)",
    ),
    number(
        "velocity_feedback",
        "s/m",
        Bound::Range(0.0, 1e3),
        "rod-velocity feedback into the spool command, x_v -= k dy/dt (default 0). With the pressure feedback it \
         makes the inner loop a full state feedback (rod position, velocity, load pressure), which can place the \
         loop's poles near or above the valve-cylinder resonance",
    ),
    flag(
        "area_matched_edges",
        "scale the annulus-side (B) metering edges by the area ratio A_B / A_A, as valves built for differential \
         cylinders are, so that the rod moves at the same speed per spool opening both ways (default false)",
    ),
];

#[rustfmt::skip]
pub const HYDRAULICS: Key = table(
    "hydraulics",
    "The hydraulic supply and the actuator model that drives the joints.",
    &[
        number("relief_pressure", "Pa", RELIEF, "relief (maximum) pressure of the supply"),
        number("pump_flow", "m^3/s", FLOW, "pump flow, shared by the supply edges"),
        number("bulk_modulus", "Pa", BULK_MODULUS, "effective bulk modulus of the oil (hoses and air included)"),
        number("tank_pressure", "Pa", TANK, "return-line pressure, below the relief pressure"),
        text(
            "model",
            &HydraulicsModel::NAMES,
            "servo: idealised rod-length servo (the paper's Table 1); valve: valve-controlled cylinders (Merritt)",
        ),
        table(
            "servo",
            "The idealised servo (required when model = \"servo\"): per joint, desired -> actual angle behaves as \
             omega^2 / (s^2 + 2 zeta omega s + omega^2).",
            SERVO,
        ),
        table(
            "valve",
            "Valve-controlled cylinders (required when model = \"valve\"), per cylinder [boom, stick, bucket]: \
             x_v = kp (y_d - y) - velocity_feedback dy/dt - pressure_feedback highpass(p_L), |x_v| <= 1.",
            VALVE,
        ),
    ],
);

impl Hydraulics {
    /// The tank below the relief, and the chosen model's section present (each value is range-checked by the
    /// schema).
    pub(crate) fn validate(&self) -> Result<()> {
        if self.tank_pressure >= self.relief_pressure {
            return Err(SimError::config(
                "hydraulics.tank_pressure",
                format!(
                    "must be below hydraulics.relief_pressure ({}), got {}",
                    self.relief_pressure, self.tank_pressure
                ),
            ));
        }
        let (present, name) = match self.model {
            HydraulicsModel::Servo => (self.servo.is_some(), "servo"),
            HydraulicsModel::Valve => (self.valve.is_some(), "valve"),
        };
        if !present {
            return Err(SimError::config(
                format!("hydraulics.{name}"),
                format!("section required when hydraulics.model = \"{name}\""),
            ));
        }
        Ok(())
    }
}
