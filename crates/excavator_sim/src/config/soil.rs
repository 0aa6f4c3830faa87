//! Owns `[soil]`: which soil-tool force model acts at the tooth tip, the terrain it cuts, each model's parameters,
//! the named soils of the Fundamental Earthmoving Equation, their schema and the checks between their fields.

use serde::{Deserialize, Serialize};

use super::schema::{plain_field, section, Bound};
use crate::error::{Result, SimError};

/// m: terrain coordinates; the arm reaches 5.35 m, the terrain grid may extend beyond it.
const TERRAIN_EXTENT: Bound = Bound::Range(-50.0, 50.0);
/// Most terrain cells (memory and time per step stay small).
const MAX_CELLS: f64 = 1e6;
/// Ratio of normal to tangential force: the paper's psi is 0.1; above 2 the normal force would dominate a cut.
const PSI: Bound = Bound::Range(0.0, 2.0);
/// deg: 60 deg is beyond any soil's internal friction angle and any soil-tool friction.
const FRICTION_DEG: Bound = Bound::Range(0.0, 60.0);
/// Pa: cohesion, adhesion and surcharge up to 10 MPa, the strength of a rock, far beyond stiff clay's 80 kPa.
const STRESS: Bound = Bound::Range(0.0, 1e7);
/// The bounds of the FEE's soil values, which both the explicit keys and the named soils obey.
pub(crate) const FEE_GAMMA: Bound = Bound::Range(0.0, 1e5);
pub(crate) const FEE_FRICTION: Bound = FRICTION_DEG;
pub(crate) const FEE_STRESS: Bound = STRESS;
/// m/s: the smoothing of the velocity's sign, from 1 um/s (a step) to 10 m/s (beyond any tip speed, no sign
/// left); this model's 0.01 m/s.
const SMOOTHING: Bound = Bound::Positive(1e-6, 10.0);
/// m: the ground's height, within the pins' coordinates.
const GROUND: Bound = Bound::Range(-20.0, 20.0);
/// m: the terrain grid's spacing, 0.1 mm to 1 m (this model's 5 mm; a metre no longer resolves a bucket).
const RESOLUTION: Bound = Bound::Positive(1e-4, 1.0);
/// N/m^2: the specific cutting resistance, up to 100 MPa (rock; the paper's soil 181 kPa).
const CUTTING_RESISTANCE: Bound = Bound::Range(0.0, 1e8);
/// m: the cut's width, 1 mm to 10 m (the paper's 0.75 m).
const CUT_WIDTH: Bound = Bound::Positive(1e-3, 10.0);
/// m: the nominal cut thickness, up to 5 m (the paper's 0.1 m; deeper than the arm reaches).
const CUT_THICKNESS: Bound = Bound::Range(0.0, 5.0);
/// N/m^3: resistance per unit swept volume, up to 1e10 (five orders above the realistic preset's 1e5).
const SWEPT_RESISTANCE: Bound = Bound::Range(0.0, 1e10);
/// deg: the rake offset, a right angle either way (beyond it the tooth would face backwards).
const RAKE_OFFSET: Bound = Bound::Range(-90.0, 90.0);

/// Which soil-tool force model acts at the tooth tip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SoilModel {
    /// No soil force.
    None,
    /// The paper's F_t = k_c b h, F_n = psi F_t.
    Paper,
    /// Swept-area variant: F_t = k_s b A, A = integral of h dx, capped at the bucket capacity.
    Swept,
    /// Fundamental Earthmoving Equation (Reece / McKyes).
    Fee,
}

impl SoilModel {
    /// Every model by its TOML name.
    pub const NAMES: [&'static str; 4] = ["none", "paper", "swept", "fee"];
}

plain_field!(SoilModel);

section! {
    /// The soil-tool force at the tooth tip and the terrain it cuts.
    pub struct Soil {
        /// none; paper: F_t = k_c b h, F_n = psi F_t; swept: F_t = k_s b A with A the swept area; fee: the
        /// Fundamental Earthmoving Equation (Reece / McKyes)
        pub model: SoilModel = text(&SoilModel::NAMES),
        /// the sign of the tip velocity is smoothed as tanh(v / velocity_smoothing)
        pub velocity_smoothing: f64 = number("m/s", SMOOTHING),
        /// The terrain: a height profile z(x) on a uniform grid; the cut lowers it to the tooth path.
        pub terrain: Terrain = table(Terrain::KEYS),
        /// The paper's soil constants (section 5): F_t = k_c b h, F_n = psi F_t.
        pub paper: SoilPaper = table(SoilPaper::KEYS),
        /// Swept-area variant (required when model = "swept"): F_t = k_s b A, A = integral of h dx, b A capped at
        /// the bucket capacity.
        #[serde(default)]
        pub swept: Option<SoilSwept> = table(SoilSwept::KEYS),
        /// Fundamental Earthmoving Equation (required when model = "fee"): `preset` picks a named soil, explicit
        /// values override it; without a preset all five soil values are required.
        #[serde(default)]
        pub fee: Option<SoilFee> = table(SoilFee::KEYS),
    }
}

section! {
    /// The terrain: a height profile z(x) on a uniform grid; the cut lowers it to the tooth path.
    pub struct Terrain {
        /// flat initial surface height
        pub ground_z: f64 = number("m", GROUND),
        /// start of the grid
        pub x_min: f64 = number("m", TERRAIN_EXTENT),
        /// end of the grid, beyond x_min
        pub x_max: f64 = number("m", TERRAIN_EXTENT),
        /// grid spacing; at most 1e6 cells between x_min and x_max
        pub resolution: f64 = number("m", RESOLUTION),
    }
}

section! {
    /// The paper's soil model F_t = k_c b h, F_n = psi F_t.
    pub struct SoilPaper {
        /// specific cutting resistance
        pub k_c: f64 = number("N/m^2", CUTTING_RESISTANCE),
        /// cut width
        pub b: f64 = number("m", CUT_WIDTH),
        /// the paper's nominal cut thickness (the plant uses the actual depth of the tip)
        pub h: f64 = number("m", CUT_THICKNESS),
        /// normal to tangential force ratio
        pub psi: f64 = number("", PSI),
    }
}

section! {
    /// The swept-area variant F_t = k_s b A.
    pub struct SoilSwept {
        /// resistance per unit of swept soil volume
        pub k_s: f64 = number("N/m^3", SWEPT_RESISTANCE),
        /// normal to tangential force ratio
        pub psi: f64 = number("", PSI),
    }
}

section! {
    /// Soil parameters of the Fundamental Earthmoving Equation. `preset` picks one of the named soils; explicit
    /// values, if given, override it.
    pub struct SoilFee {
        /// a named soil
        #[serde(default)]
        pub preset: Option<String> = text(&FEE_SOIL_NAMES),
        /// unit weight
        #[serde(default)]
        pub gamma: Option<f64> = number("N/m^3", FEE_GAMMA),
        /// internal friction angle
        #[serde(default)]
        pub phi_deg: Option<f64> = number("deg", FEE_FRICTION),
        /// cohesion
        #[serde(default)]
        pub cohesion: Option<f64> = number("Pa", FEE_STRESS),
        /// soil-tool friction angle
        #[serde(default)]
        pub delta_deg: Option<f64> = number("deg", FEE_FRICTION),
        /// soil-tool adhesion
        #[serde(default)]
        pub adhesion: Option<f64> = number("Pa", FEE_STRESS),
        /// surcharge on the soil surface
        pub surcharge: f64 = number("Pa", STRESS),
        /// added to the rake angle read off the bucket's L->M line (the tooth face is not that line exactly)
        pub rake_offset_deg: f64 = number("deg", RAKE_OFFSET),
    }
}

/// The soil presets of soil-and-hydraulics.md: (name, gamma kN/m^3, phi deg, c kPa, delta deg, c_a kPa).
pub const FEE_SOIL_PRESETS: [(&str, f64, f64, f64, f64, f64); 6] = [
    ("loose_sand", 15.5, 30.0, 0.0, 20.0, 0.0),
    ("dense_sand", 18.0, 38.0, 0.0, 25.0, 0.0),
    ("sandy_loam", 17.0, 32.0, 10.0, 22.0, 3.0),
    ("silty_loam", 18.0, 28.0, 20.0, 20.0, 5.0),
    ("firm_clay", 19.0, 20.0, 40.0, 15.0, 10.0),
    ("stiff_clay", 20.0, 18.0, 80.0, 15.0, 20.0),
];

/// The names of [`FEE_SOIL_PRESETS`], for the schema.
pub const FEE_SOIL_NAMES: [&str; FEE_SOIL_PRESETS.len()] = {
    let mut names = [""; FEE_SOIL_PRESETS.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = FEE_SOIL_PRESETS[i].0;
        i += 1;
    }
    names
};

/// Resolved FEE soil parameters (SI, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeeSoil {
    pub gamma: f64,
    pub phi: f64,
    pub cohesion: f64,
    pub delta: f64,
    pub adhesion: f64,
}

impl FeeSoil {
    /// A named preset (`loose_sand`, ..., `stiff_clay`).
    pub fn preset(name: &str) -> Option<FeeSoil> {
        FEE_SOIL_PRESETS
            .iter()
            .find(|p| p.0 == name)
            .map(|p| FeeSoil {
                gamma: p.1 * 1e3,
                phi: p.2.to_radians(),
                cohesion: p.3 * 1e3,
                delta: p.4.to_radians(),
                adhesion: p.5 * 1e3,
            })
    }
}

impl SoilFee {
    /// Resolve the preset and overrides into numbers.
    pub fn resolve(&self) -> Result<FeeSoil> {
        let base = match &self.preset {
            Some(name) => FeeSoil::preset(name).ok_or_else(|| {
                SimError::config(
                    "soil.fee.preset",
                    format!(
                        "unknown soil `{name}`; allowed: {}",
                        FEE_SOIL_NAMES.join(", ")
                    ),
                )
            })?,
            None => {
                let need = |v: Option<f64>, k: &str| {
                    v.ok_or_else(|| {
                        SimError::config(
                            format!("soil.fee.{k}"),
                            "required when soil.fee.preset is not given",
                        )
                    })
                };
                FeeSoil {
                    gamma: need(self.gamma, "gamma")?,
                    phi: need(self.phi_deg, "phi_deg")?.to_radians(),
                    cohesion: need(self.cohesion, "cohesion")?,
                    delta: need(self.delta_deg, "delta_deg")?.to_radians(),
                    adhesion: need(self.adhesion, "adhesion")?,
                }
            }
        };
        Ok(FeeSoil {
            gamma: self.gamma.unwrap_or(base.gamma),
            phi: self.phi_deg.map(f64::to_radians).unwrap_or(base.phi),
            cohesion: self.cohesion.unwrap_or(base.cohesion),
            delta: self.delta_deg.map(f64::to_radians).unwrap_or(base.delta),
            adhesion: self.adhesion.unwrap_or(base.adhesion),
        })
    }
}

impl Soil {
    /// The terrain's extent and size, the chosen model's section present, and the FEE soil resolved (each value
    /// is range-checked by the schema).
    pub(crate) fn validate(&self) -> Result<()> {
        let t = &self.terrain;
        if t.x_max <= t.x_min {
            return Err(SimError::config(
                "soil.terrain.x_max",
                format!(
                    "must be greater than soil.terrain.x_min ({}), got {}",
                    t.x_min, t.x_max
                ),
            ));
        }
        let cells = (t.x_max - t.x_min) / t.resolution;
        if cells > MAX_CELLS {
            return Err(SimError::config(
                "soil.terrain.resolution",
                format!("gives {cells:.0} cells; allowed at most {MAX_CELLS:e}"),
            ));
        }
        match self.model {
            SoilModel::Swept if self.swept.is_none() => Err(SimError::config(
                "soil.swept",
                "section required when soil.model = \"swept\"",
            )),
            SoilModel::Fee if self.fee.is_none() => Err(SimError::config(
                "soil.fee",
                "section required when soil.model = \"fee\"",
            )),
            _ => match &self.fee {
                Some(fee) => fee.resolve().map(|_| ()),
                None => Ok(()),
            },
        }
    }
}
