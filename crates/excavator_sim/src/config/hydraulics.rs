//! Owns `[hydraulics]`: the supply (relief, pump, oil), which actuator model drives the joints, and the
//! parameters of each model (`[hydraulics.servo]`, `[hydraulics.valve]`), with their schema and the checks between
//! their fields.

use serde::{Deserialize, Serialize};

use super::schema::{plain_field, section, Bound};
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
/// rad/s: a servo's natural frequency from 0.1 rad/s (a minute-long response) to the resolvable bandwidth.
const NATURAL_FREQUENCY: Bound = Bound::Positive(0.1, BANDWIDTH);
/// rad/s: the load rejection's bandwidth, 0 (none) to the resolvable bandwidth.
const LOAD_REJECTION: Bound = Bound::Range(0.0, BANDWIDTH);
/// A damping ratio from 1e-3 (a nearly undamped servo) to 10 (an overdamped one, far slower than omega_n).
const DAMPING_RATIO: Bound = Bound::Positive(1e-3, 10.0);
/// Pa: a valve's rated pressure drop, 0.1 to 1000 bar (catalogues rate at 5-35 bar per edge; this valve 35 bar).
const RATED_DROP: Bound = Bound::Positive(1e4, 1e8);
/// 1/m: spool opening per metre of rod error, from 1e-3 (a loop that barely reacts) to 1e6 (full stroke for a
/// micrometre, far beyond what the valve's dynamics keep stable; this machine's 80-128).
const SPOOL_GAIN: Bound = Bound::Positive(1e-3, 1e6);
/// m^3: a chamber's dead volume, a millilitre to a cubic metre (this machine's 0.5-1 L).
const DEAD_VOLUME: Bound = Bound::Positive(1e-6, 1.0);
/// N s/m: a cylinder's viscous friction, up to 1e7 (three orders above this machine's 3-5e3).
const VISCOUS: Bound = Bound::Range(0.0, 1e7);
/// N: a cylinder's Coulomb friction, up to 1 MN (three orders above this machine's 0.6-1 kN).
const COULOMB: Bound = Bound::Range(0.0, 1e6);
/// m^3/(s Pa): leakage across the piston; 1e-8 leaks 60 L/min (this machine's whole pump) at 1 bar.
const LEAKAGE: Bound = Bound::Range(0.0, 1e-8);
/// Pa: the laminar region of an orifice, 1 Pa to 100 bar (this valve's 1 bar).
const LAMINAR_DROP: Bound = Bound::Positive(1.0, 1e7);
/// s: a spool's time constant; a second is slower than any proportional valve (this one's 5 ms).
const SPOOL_TIME_CONSTANT: Bound = Bound::Range(0.0, 1.0);
/// 1/Pa: load-pressure feedback; 1e-5 moves the spool full stroke per bar (this machine's 5e-8 to 1e-7).
const PRESSURE_FEEDBACK: Bound = Bound::Range(0.0, 1e-5);
/// s: the high-pass of the pressure feedback, 0.1 ms (a physics step) to 100 s (a static load passes).
const HIGH_PASS: Bound = Bound::Positive(1e-4, 100.0);
/// s/m: rod-velocity feedback, up to 1e3 (full stroke at 1 mm/s; this machine's 0.1-8.3).
const VELOCITY_FEEDBACK: Bound = Bound::Range(0.0, 1e3);

section! {
    /// The hydraulic supply and the actuator model that drives the joints.
    pub struct Hydraulics {
        /// relief (maximum) pressure of the supply
        pub relief_pressure: f64 = number("Pa", RELIEF),
        /// pump flow, shared by the supply edges
        pub pump_flow: f64 = number("m^3/s", FLOW),
        /// effective bulk modulus of the oil (hoses and air included)
        pub bulk_modulus: f64 = number("Pa", BULK_MODULUS),
        /// return-line pressure, below the relief pressure
        pub tank_pressure: f64 = number("Pa", TANK),
        /// servo: idealised rod-length servo (the paper's Table 1); valve: valve-controlled cylinders (Merritt)
        pub model: HydraulicsModel = text(&HydraulicsModel::NAMES),
        /// The idealised servo (required when model = "servo"): per joint, desired -> actual angle behaves as
        /// omega^2 / (s^2 + 2 zeta omega s + omega^2).
        #[serde(default)]
        pub servo: Option<ServoParams> = table(ServoParams::KEYS),
        /// Valve-controlled cylinders (required when model = "valve"), per cylinder [boom, stick, bucket]:
        /// x_v = kp (y_d - y) - velocity_feedback dy/dt - pressure_feedback highpass(p_L), |x_v| <= 1.
        #[serde(default)]
        pub valve: Option<ValveParams> = table(ValveParams::KEYS),
    }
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

plain_field!(HydraulicsModel);

section! {
    /// The idealised servo: per joint, desired -> actual angle behaves as omega^2 / (s^2 + 2 zeta omega s + omega^2).
    pub struct ServoParams {
        /// natural frequency per joint (boom, stick, bucket)
        pub omega_n: [f64; 3] = number("rad/s", NATURAL_FREQUENCY),
        /// damping ratio per joint
        pub zeta: [f64; 3] = number("", DAMPING_RATIO),
        /// add the gravity load of the current pose to the servo force, so the static error is zero (DC gain c = 1)
        pub gravity_compensation: bool = flag(),
        /// clip the rod force at relief pressure times the bore (push) or annulus (pull) area
        pub force_limit: bool = flag(),
        /// per joint, bandwidth of the rejection of external (soil) loads; 0 = none (default). A valve-controlled
        /// cylinder under position control is flow-controlled: it holds its position under a static load, so the
        /// servo estimates the external joint torque through a first-order lag of this bandwidth and adds it to its
        /// force; a pure stiffness (0) deflects by load / (inertia omega_n^2) instead
        #[serde(default)]
        pub load_rejection: [f64; 3] = number("rad/s", LOAD_REJECTION),
    }
}

section! {
    /// Valve-controlled cylinders (per cylinder arrays: boom, stick, bucket).
    pub struct ValveParams {
        /// flow through one metering edge at full spool stroke and valve_dp_nominal
        pub valve_flow_nominal: [f64; 3] = number("m^3/s", FLOW),
        /// pressure drop at which valve_flow_nominal is rated
        pub valve_dp_nominal: f64 = number("Pa", RATED_DROP),
        /// normalised spool opening per metre of rod-length error (x_v = kp (y_d - y), saturated at +-1)
        pub kp: [f64; 3] = number("1/m", SPOOL_GAIN),
        /// oil volume of each chamber at its end of stroke, hoses included
        pub dead_volume: [f64; 3] = number("m^3", DEAD_VOLUME),
        /// viscous friction of each cylinder
        pub viscous_friction: [f64; 3] = number("N s/m", VISCOUS),
        /// Coulomb friction of each cylinder
        pub coulomb_friction: [f64; 3] = number("N", COULOMB),
        /// internal leakage across the piston; 1e-8 leaks 60 L/min (this machine's whole pump) at 1 bar
        pub leakage: f64 = number("m^3/(s Pa)", LEAKAGE),
        /// below this pressure drop an orifice is treated as laminar, so the flow stays smooth at dp = 0
        pub laminar_dp: f64 = number("Pa", LAMINAR_DROP),
        /// first-order time constant of the spool (0 = ideal); a second is slower than any proportional valve
        pub spool_time_constant: f64 = number("s", SPOOL_TIME_CONSTANT),
        /// dynamic (high-passed) load-pressure feedback into the spool command, x_v -= k (p_L - lowpass(p_L)); it
        /// damps the valve-cylinder resonance, which has almost no damping of its own, without a leak that would
        /// waste pump flow or let the load drift (Merritt ch. 7); 1e-5 moves the spool full stroke per bar
        pub pressure_feedback: [f64; 3] = number("1/Pa", PRESSURE_FEEDBACK),
        /// time constant of the high-pass of the pressure feedback (the static load passes unaffected)
        pub pressure_feedback_tau: f64 = number("s", HIGH_PASS),
        /// rod-velocity feedback into the spool command, x_v -= k dy/dt (default 0). With the pressure feedback it
        /// makes the inner loop a full state feedback (rod position, velocity, load pressure), which can place the
        /// loop's poles near or above the valve-cylinder resonance
        #[serde(default)]
        pub velocity_feedback: [f64; 3] = number("s/m", VELOCITY_FEEDBACK),
        /// scale the annulus-side (B) metering edges by the area ratio A_B / A_A, as valves built for differential
        /// cylinders are, so that the rod moves at the same speed per spool opening both ways (default false)
        #[serde(default)]
        pub area_matched_edges: bool = flag(),
    }
}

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
