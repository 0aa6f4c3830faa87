//! Owns `[uncertainty]`: the spreads a Monte Carlo study draws each run's soil, machine and loop timing from (the
//! sampling itself is `crate::uncertainty`), their schema and the checks between their fields. Every key is optional: an
//! absent key leaves its quantity at the configuration's nominal value, so an absent section varies only the noise
//! seed. Ranges and their sources: docs/reference/timing-and-uncertainty.md.

use super::schema::{section, Bound};
use super::soil::FEE_SOIL_NAMES;
use super::timing::MAX_DELAY;
use crate::error::{Result, SimError};

/// Coefficient of variation of soil strength: up to 55 % in laboratory data (Phoon and Kulhawy 1999); 1.0 is a
/// soil whose strength is as uncertain as its mean.
const COV: Bound = Bound::Range(0.0, 1.0);
/// A relative half-width: 0.5 lets a value range from half to one and a half of its nominal.
const RELATIVE: Bound = Bound::Range(0.0, 0.5);
/// kg: up to 2 t, four times a full 0.25 m^3 bucket at 1800 kg/m^3 (docs/reference/boreks2201.md).
const PAYLOAD: Bound = Bound::Interval(0.0, 2000.0);
/// Pa: 0.1-2.5 GPa, beyond the 0.5-1.5 GPa of Gholizadeh, Burton and Schoenau (2011) at both ends.
const BULK_MODULUS: Bound = Bound::Interval(1e8, 2.5e9);
/// The paper's psi is 0.1; 0.05-0.3 is the typical range; the bound is `[soil.paper].psi`'s.
const PSI: Bound = Bound::Interval(0.0, 2.0);
/// m: a field's correlation length, from a centimetre to a kilometre (metres to tens of metres in the field).
const CORRELATION_LENGTH: Bound = Bound::Positive(1e-2, 1e3);
/// Stones per metre of path: 100 /m would be gravel, not sparse inclusions.
const STONE_RATE: Bound = Bound::Range(0.0, 100.0);
/// m: a stone's length along the path (5-20 cm typical).
const STONE_LENGTH: Bound = Bound::Interval(1e-3, 2.0);
/// A stone multiplies the cutting resistance by this factor (several times stiffer, typical).
const STONE_FACTOR: Bound = Bound::Interval(1.0, 100.0);
/// s: a drawn delay, within `[timing]`'s bounds on the sensor and actuator delays.
const DELAY: Bound = Bound::Interval(0.0, MAX_DELAY);
/// A probability per controller sample; at one half every other measurement would be late, a broken bus.
const LATE: Bound = Bound::Range(0.0, 0.5);

section! {
    /// Spreads of a Monte Carlo study (`excavator montecarlo`, `excavator.studies`): run i of a study of seed s
    /// draws its soil, machine, loop timing and noise seed from (s, i) alone. Every key is optional; an absent key
    /// keeps the nominal value, an absent section varies only the noise seed. Ranges and sources:
    /// docs/reference/timing-and-uncertainty.md.
    #[derive(Default)]
    #[serde(default)]
    pub struct Uncertainty {
        /// Soil, per run and along the path.
        pub soil: SoilSpread = table(SoilSpread::KEYS),
        /// The machine.
        pub machine: MachineSpread = table(MachineSpread::KEYS),
        /// The control loop's timing, per run and per controller sample. The controller is not told: it keeps
        /// the nominal design.
        pub timing: TimingSpread = table(TimingSpread::KEYS),
    }
}

section! {
    /// Spreads of the soil: per run, and along the path.
    #[derive(Default)]
    #[serde(default)]
    pub struct SoilSpread {
        /// coefficient of variation of soil.paper.k_c, drawn log-normal with the nominal as its mean (Phoon and
        /// Kulhawy 1999: 10-40 %)
        pub k_c_cov: Option<f64> = number("", COV),
        /// [min, max] of soil.paper.psi, drawn uniform (typical 0.05-0.3)
        pub psi: Option<[f64; 2]> = number("", PSI),
        /// coefficient of variation of a log-normal random field along x that multiplies the soil force of every
        /// model (mean 1, exponential correlation; requires correlation_length)
        pub field_cov: Option<f64> = number("", COV),
        /// correlation length of that field (metres to tens of metres, Phoon and Kulhawy 1999)
        pub correlation_length: Option<f64> = number("m", CORRELATION_LENGTH),
        /// mean number of stones per metre of terrain (a Poisson process along x); requires stone_length and
        /// stone_factor
        pub stones_per_metre: Option<f64> = number("1/m", STONE_RATE),
        /// [min, max] of a stone's length along x, uniform (5-20 cm typical)
        pub stone_length: Option<[f64; 2]> = number("m", STONE_LENGTH),
        /// [min, max] of the factor a stone multiplies the soil force by, uniform (several times, typical)
        pub stone_factor: Option<[f64; 2]> = number("", STONE_FACTOR),
        /// named soils of the FEE drawn with equal probability as soil.fee.preset (an array; when soil.model =
        /// "fee")
        pub fee_presets: Option<Vec<String>> = text(&FEE_SOIL_NAMES),
    }
}

section! {
    /// Spreads of the machine.
    #[derive(Default)]
    #[serde(default)]
    pub struct MachineSpread {
        /// [min, max] of the soil in the bucket, uniform, a point mass at the bucket's centre of mass (0 to a full
        /// 0.25 m^3, about 450 kg)
        pub payload: Option<[f64; 2]> = number("kg", PAYLOAD),
        /// relative half-width of each link's mass (and its inertia, in proportion), uniform (+-5 % typical)
        pub link_mass: Option<f64> = number("", RELATIVE),
        /// relative half-width of each cylinder's viscous and Coulomb friction, uniform (+-30 % typical; valve
        /// hydraulics)
        pub cylinder_friction: Option<f64> = number("", RELATIVE),
        /// [min, max] of hydraulics.bulk_modulus, uniform (0.5-1.5 GPa, Gholizadeh et al. 2011)
        pub bulk_modulus: Option<[f64; 2]> = number("Pa", BULK_MODULUS),
        /// relative half-width of each valve's flow gain (valve_flow_nominal), uniform (+-10 % typical)
        pub flow_gain: Option<f64> = number("", RELATIVE),
    }
}

section! {
    /// Spreads of the control loop's timing: per run, and per controller sample.
    #[derive(Default)]
    #[serde(default)]
    pub struct TimingSpread {
        /// [min, max] of timing.sensor_delay, uniform, rounded to a whole physics step (5-20 ms: one bus frame
        /// plus filtering)
        pub sensor_delay: Option<[f64; 2]> = number("s", DELAY),
        /// [min, max] of timing.actuator_delay, uniform, rounded to a whole physics step (10-50 ms of valve dead
        /// time)
        pub actuator_delay: Option<[f64; 2]> = number("s", DELAY),
        /// probability that a controller sample's measurement arrives one controller period late, independently
        /// at every sample: at that sample the controller has the previous sample's measurement, a sensor delay
        /// that varies by a sample
        pub sensor_late_probability: Option<f64> = number("", LATE),
    }
}

impl Uncertainty {
    /// The keys that only make sense together are given together.
    pub(crate) fn validate(&self) -> Result<()> {
        let s = &self.soil;
        if s.field_cov.is_some_and(|c| c > 0.0) && s.correlation_length.is_none() {
            return Err(SimError::config(
                "uncertainty.soil.correlation_length",
                "required when uncertainty.soil.field_cov is given",
            ));
        }
        if s.stones_per_metre.is_some_and(|r| r > 0.0) {
            for (key, v) in [
                ("stone_length", s.stone_length),
                ("stone_factor", s.stone_factor),
            ] {
                if v.is_none() {
                    return Err(SimError::config(
                        format!("uncertainty.soil.{key}"),
                        "required when uncertainty.soil.stones_per_metre is given",
                    ));
                }
            }
        }
        if s.fee_presets.as_ref().is_some_and(|p| p.is_empty()) {
            return Err(SimError::config(
                "uncertainty.soil.fee_presets",
                format!(
                    "must name at least one soil; allowed: {}",
                    FEE_SOIL_NAMES.join(", ")
                ),
            ));
        }
        Ok(())
    }
}
