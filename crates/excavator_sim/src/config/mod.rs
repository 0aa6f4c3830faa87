//! Owns the typed machine description: the whole `Config` (one TOML document), the shipped presets, and the way
//! a document becomes a validated configuration (parse, resolve its `base`, apply overrides, check the shape,
//! deserialise, validate). Each section lives in its own file with its fields, its schema (documentation, unit,
//! allowed range of every key) and the checks between its fields. SI units; angles in radians except keys ending
//! `_deg`.

mod hydraulics;
mod layers;
mod levelling;
mod lqi;
mod machine;
mod noise;
mod paper;
mod render;
pub mod schema;
mod simulation;
mod soil;
mod timing;
mod uncertainty;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

pub use hydraulics::{Hydraulics, HydraulicsModel, ServoParams, ValveParams};
pub use layers::Set;
pub use levelling::Levelling;
pub use lqi::{Coordination, Lqi};
pub use machine::{
    BucketCylinder, Cylinder, Cylinders, JointLimitsDeg, Joints, Link, Links, Machine,
};
pub use noise::Noise;
pub use paper::{Design, JointModel, Paper, Table1};
pub use render::reference_markdown;
pub use simulation::{ArmBackend, Simulation};
pub use soil::{
    FeeSoil, Soil, SoilFee, SoilModel, SoilPaper, SoilSwept, Terrain, FEE_SOIL_NAMES,
    FEE_SOIL_PRESETS,
};
pub use timing::Timing;
pub use uncertainty::{MachineSpread, SoilSpread, Uncertainty};

/// The `paper` preset: the reference machine with the idealised servo of the paper's Table 1.
pub const PRESET_PAPER: &str = include_str!("../../presets/paper.toml");
/// The `realistic` preset: the reference machine with valve-controlled cylinders.
pub const PRESET_REALISTIC: &str = include_str!("../../presets/realistic.toml");
/// Names accepted by [`Config::preset`].
pub const PRESET_NAMES: [&str; 2] = ["paper", "realistic"];

/// The schema of the whole document, section by section (each declared in its section's file).
pub const SCHEMA: &[schema::Key] = &[
    Machine::key("machine"),
    machine::LINKS,
    JointLimitsDeg::key("joint_limits_deg"),
    machine::CYLINDERS,
    Hydraulics::key("hydraulics"),
    Levelling::key("levelling"),
    Soil::key("soil"),
    Paper::key("paper"),
    Noise::key("noise"),
    Simulation::key("simulation"),
    Uncertainty::key("uncertainty"),
    Timing::key("timing"),
    lqi::LQI,
];
/// The shipped preset's TOML text as written (with its comments), by name.
pub fn preset_text(name: &str) -> Result<&'static str> {
    match name {
        "paper" => Ok(PRESET_PAPER),
        "realistic" => Ok(PRESET_REALISTIC),
        other => Err(SimError::config(
            "preset",
            format!(
                "unknown preset `{other}`; allowed: {}",
                PRESET_NAMES.join(", ")
            ),
        )),
    }
}

/// The whole configuration (one TOML document).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub machine: Machine,
    pub links: Links,
    pub joint_limits_deg: JointLimitsDeg,
    pub cylinders: Cylinders,
    pub hydraulics: Hydraulics,
    pub levelling: Levelling,
    pub soil: Soil,
    /// The paper's identified model and design weights (data for the controller design; not used by the plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<Paper>,
    pub noise: Noise,
    pub simulation: Simulation,
    /// The spreads of a Monte Carlo study (data for `crate::uncertainty`; not used by the plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<Uncertainty>,
    /// The control loop's timing (default: the paper's 1 kHz loop without delays).
    #[serde(default)]
    pub timing: Timing,
    /// The weights of the delay-aware LQI; absent: Bryson's starting point (`Lqi::default`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lqi: Option<Lqi>,
}

impl Config {
    /// A shipped preset by name (`paper`, `realistic`), validated.
    pub fn preset(name: &str) -> Result<Config> {
        Config::from_toml_str(preset_text(name)?)
    }

    /// Parse and validate a TOML document. A `base` it names (a preset, or a path relative to the working
    /// directory) is read first and the document's keys are merged into it.
    pub fn from_toml_str(text: &str) -> Result<Config> {
        layers::document(text, None, &[])
    }

    /// A preset name or a path to a TOML file (whose `base`, if a path, is relative to the file).
    pub fn load(name_or_path: &str) -> Result<Config> {
        Config::load_with(name_or_path, &[])
    }

    /// [`Config::load`], then the assignments `sets` (`links.boom.mass=600`), validated once at the end.
    pub fn load_with(name_or_path: &str, sets: &[Set]) -> Result<Config> {
        if PRESET_NAMES.contains(&name_or_path) {
            return layers::document(preset_text(name_or_path)?, None, sets);
        }
        let path = std::path::Path::new(name_or_path);
        let text = layers::read(path)?;
        layers::document(&text, Some(path), sets)
    }

    /// This configuration with `overrides` merged in (tables key by key, anything else replaced), validated.
    pub fn with_overrides(&self, overrides: toml::Table) -> Result<Config> {
        let mut doc = self.to_table()?;
        layers::merge(&mut doc, overrides, "")?;
        layers::from_table(doc)
    }

    /// This configuration with the assignments `sets` applied, validated.
    pub fn with_sets(&self, sets: &[Set]) -> Result<Config> {
        let mut doc = self.to_table()?;
        for set in sets {
            set.apply(&mut doc)?;
        }
        layers::from_table(doc)
    }

    /// Serialise back to TOML (validated configurations round-trip).
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| SimError::Toml(e.to_string()))
    }

    /// The configuration as a TOML table (keys sorted within each table).
    pub fn to_table(&self) -> Result<toml::Table> {
        toml::Table::try_from(self).map_err(|e| SimError::Toml(e.to_string()))
    }

    /// The configuration as TOML with each key's documentation, unit and allowed values as comments.
    pub fn to_annotated_toml(&self) -> Result<String> {
        Ok(render::annotated(&self.to_table()?))
    }

    /// Joint limits in radians, `[[min, max]; 3]`.
    pub fn joint_limits(&self) -> [[f64; 2]; 3] {
        let l = &self.joint_limits_deg;
        [l.theta1, l.theta2, l.theta3].map(|r| [r[0].to_radians(), r[1].to_radians()])
    }

    /// Check every value; the error names the dotted key and the allowed range. The bounds of single values
    /// come from the schema; each section then checks its fields against each other.
    pub fn validate(&self) -> Result<()> {
        schema::check("", SCHEMA, &self.to_table()?)?;
        self.cylinders.validate()?;
        self.hydraulics.validate()?;
        self.soil.validate()?;
        self.levelling.validate()?;
        if let Some(u) = &self.uncertainty {
            u.validate()?;
        }
        self.simulation.validate(self.hydraulics.relief_pressure)
    }
}

/// A fixed-length array that refuses extra elements (through toml, serde's arrays ignore them).
fn fixed<'de, D: serde::Deserializer<'de>, const N: usize>(
    d: D,
) -> std::result::Result<[f64; N], D::Error> {
    let values: Vec<f64> = Vec::deserialize(d)?;
    <[f64; N]>::try_from(values.as_slice()).map_err(|_| {
        serde::de::Error::invalid_length(values.len(), &format!("an array of {N} numbers").as_str())
    })
}
