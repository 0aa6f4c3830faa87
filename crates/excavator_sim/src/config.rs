//! Owns the typed machine description: serde structs mirroring `boreks2201.toml` plus the simulator's own sections
//! (hydraulics model and its presets, soil model, noise, simulation step), the shipped presets, and `validate()`,
//! the single place where every value is range-checked. SI units; angles in radians except keys ending `_deg`.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// The `paper` preset: the reference machine with the idealised servo of the paper's Table 1.
pub const PRESET_PAPER: &str = include_str!("../presets/paper.toml");
/// The `realistic` preset: the reference machine with valve-controlled cylinders.
pub const PRESET_REALISTIC: &str = include_str!("../presets/realistic.toml");
/// Names accepted by [`Config::preset`].
pub const PRESET_NAMES: [&str; 2] = ["paper", "realistic"];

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
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    pub name: String,
    /// m
    pub bucket_width: f64,
    /// m^3
    pub bucket_capacity: f64,
    /// m above ground
    pub boom_pin_height: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Links {
    pub boom: Link,
    pub stick: Link,
    pub bucket: Link,
}

/// One rigid link; its frame has the origin at the proximal pin and x towards the distal pin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// m, proximal pin to distal pin (bucket: pin to tooth tip)
    pub length: f64,
    /// kg
    pub mass: f64,
    /// m, centre of mass in the link frame
    #[serde(deserialize_with = "fixed")]
    pub com: [f64; 2],
    /// kg m^2 about the centre of mass, axis normal to the plane
    pub inertia_com: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitsDeg {
    #[serde(deserialize_with = "fixed")]
    pub theta1: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub theta2: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub theta3: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cylinders {
    pub boom: Cylinder,
    pub stick: Cylinder,
    pub bucket: BucketCylinder,
}

/// A cylinder between two pins: `base` on the parent side, `rod` on the driven link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cylinder {
    #[serde(deserialize_with = "fixed")]
    pub base: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub rod: [f64; 2],
    /// m, piston diameter
    pub bore: f64,
    /// m
    pub rod_diameter: f64,
    /// m, pin to pin, [min, max]
    #[serde(deserialize_with = "fixed")]
    pub length_range: [f64; 2],
}

/// The bucket cylinder and its four-bar (G on the stick -> H; rocker J-H; link H-K to the bucket).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BucketCylinder {
    /// G, in stick
    #[serde(deserialize_with = "fixed")]
    pub base: [f64; 2],
    /// J, in stick
    #[serde(deserialize_with = "fixed")]
    pub rocker_pivot: [f64; 2],
    pub rocker_length: f64,
    pub link_length: f64,
    /// K, in bucket
    #[serde(deserialize_with = "fixed")]
    pub bucket_pin: [f64; 2],
    pub bore: f64,
    pub rod_diameter: f64,
    #[serde(deserialize_with = "fixed")]
    pub length_range: [f64; 2],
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hydraulics {
    /// Pa
    pub relief_pressure: f64,
    /// m^3/s
    pub pump_flow: f64,
    /// Pa, effective
    pub bulk_modulus: f64,
    /// Pa
    pub tank_pressure: f64,
    pub model: HydraulicsModel,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valve: Option<ValveParams>,
}

/// The idealised servo: per joint, desired -> actual angle behaves as omega^2 / (s^2 + 2 zeta omega s + omega^2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// rad/s, per joint (boom, stick, bucket)
    #[serde(deserialize_with = "fixed")]
    pub omega_n: [f64; 3],
    /// per joint
    #[serde(deserialize_with = "fixed")]
    pub zeta: [f64; 3],
    /// Add the gravity load of the current pose to the servo force, so the static error is zero (DC gain c = 1).
    pub gravity_compensation: bool,
    /// Clip the rod force at relief pressure times the bore (push) or annulus (pull) area.
    pub force_limit: bool,
    /// rad/s per joint: bandwidth of the servo's rejection of external (soil) loads; 0 = none. A valve-controlled
    /// cylinder under position control is flow-controlled: it holds its position under a static load (its spool
    /// closes whatever the pressure), so the idealised servo estimates the external joint torque through a
    /// first-order lag of this bandwidth and adds it to its force. A pure-stiffness servo (0) would instead
    /// deflect by load / (inertia omega_n^2), which no hydraulic position servo does at steady state. Unloaded
    /// (step tests) the response is unchanged.
    #[serde(default)]
    #[serde(deserialize_with = "fixed")]
    pub load_rejection: [f64; 3],
}

/// Valve-controlled cylinders (per cylinder arrays: boom, stick, bucket).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValveParams {
    /// m^3/s through one metering edge at full spool stroke and `valve_dp_nominal`
    #[serde(deserialize_with = "fixed")]
    pub valve_flow_nominal: [f64; 3],
    /// Pa
    pub valve_dp_nominal: f64,
    /// 1/m: normalised spool opening per metre of rod-length error (x_v = kp (y_d - y), saturated at +-1)
    #[serde(deserialize_with = "fixed")]
    pub kp: [f64; 3],
    /// m^3, oil volume of each chamber at its end of stroke (hoses included)
    #[serde(deserialize_with = "fixed")]
    pub dead_volume: [f64; 3],
    /// N s/m
    #[serde(deserialize_with = "fixed")]
    pub viscous_friction: [f64; 3],
    /// N
    #[serde(deserialize_with = "fixed")]
    pub coulomb_friction: [f64; 3],
    /// m^3/(s Pa), internal leakage across the piston
    pub leakage: f64,
    /// Pa: below this pressure drop an orifice is treated as laminar, so the flow stays smooth at dp = 0
    pub laminar_dp: f64,
    /// s: first-order time constant of the spool (0 = ideal)
    pub spool_time_constant: f64,
    /// 1/Pa: dynamic (high-passed) load-pressure feedback into the spool command, x_v -= k (p_L - lowpass(p_L)).
    /// The valve-cylinder resonance (about 30 rad/s on the boom) has almost no damping of its own; this is the
    /// classic way (Merritt ch. 7) to damp it without a leak that would waste pump flow or let the load drift.
    #[serde(deserialize_with = "fixed")]
    pub pressure_feedback: [f64; 3],
    /// s: time constant of the high-pass of the pressure feedback (the static load passes unaffected)
    pub pressure_feedback_tau: f64,
    /// s/m: rod-velocity feedback into the spool command, x_v -= k dy/dt. With the pressure feedback it makes the
    /// inner loop a full state feedback (rod position, velocity, load pressure), which can place the loop's poles
    /// near or above the valve-cylinder resonance instead of well below it. Default 0.
    #[serde(default)]
    #[serde(deserialize_with = "fixed")]
    pub velocity_feedback: [f64; 3],
    /// Scale the annulus-side (B) metering edges by the area ratio A_B / A_A, as valves built for differential
    /// cylinders are, so that the rod moves at the same speed per spool opening in both directions and the
    /// chamber pressures barely change between hold and slow motion. Default false (four equal edges).
    #[serde(default)]
    pub area_matched_edges: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Levelling {
    pub ground_z: f64,
    pub grade_z: f64,
    pub x_start: f64,
    pub x_end: f64,
    pub phi_deg: f64,
    pub duration: f64,
}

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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Soil {
    pub model: SoilModel,
    /// m/s: the sign of the tip velocity is smoothed as tanh(v / velocity_smoothing)
    pub velocity_smoothing: f64,
    pub terrain: Terrain,
    pub paper: SoilPaper,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swept: Option<SoilSwept>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fee: Option<SoilFee>,
}

/// The terrain: a height profile z(x) on a uniform grid; the cut lowers it to the tooth path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terrain {
    /// m, flat initial surface height
    pub ground_z: f64,
    pub x_min: f64,
    pub x_max: f64,
    /// m, grid spacing
    pub resolution: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoilPaper {
    /// N/m^2
    pub k_c: f64,
    /// m, cut width
    pub b: f64,
    /// m, the nominal cut thickness of the paper (the plant uses the actual depth of the tip)
    pub h: f64,
    pub psi: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoilSwept {
    /// N/m^3: resistance per unit of swept soil volume
    pub k_s: f64,
    pub psi: f64,
}

/// Soil parameters of the Fundamental Earthmoving Equation. `preset` picks one of the named soils; explicit
/// values, if given, override it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoilFee {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// N/m^3 unit weight
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_deg: Option<f64>,
    /// Pa cohesion
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_deg: Option<f64>,
    /// Pa soil-tool adhesion
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adhesion: Option<f64>,
    /// Pa surcharge on the soil surface
    pub surcharge: f64,
    /// deg added to the rake angle read off the bucket's L->M line (the tooth face is not that line exactly)
    pub rake_offset_deg: f64,
}

/// Resolved FEE soil parameters (SI, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeeSoil {
    pub gamma: f64,
    pub phi: f64,
    pub cohesion: f64,
    pub delta: f64,
    pub adhesion: f64,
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
                let names: Vec<&str> = FEE_SOIL_PRESETS.iter().map(|p| p.0).collect();
                SimError::config(
                    "soil.fee.preset",
                    format!("unknown soil `{name}`; allowed: {}", names.join(", ")),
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

/// The paper's identified model, design weights and printed gains (data for Python; the plant ignores it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    pub table1: Table1,
    pub design: Design,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointModel {
    pub m: f64,
    pub b: f64,
    pub c: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table1 {
    pub boom: JointModel,
    pub stick: JointModel,
    pub bucket: JointModel,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct Design {
    pub Q_diag: [f64; 6],
    pub R_diag: [f64; 3],
    pub W_diag: [f64; 6],
    pub V_diag: [f64; 3],
    pub K_printed: [[f64; 6]; 3],
    pub L_printed_column_entries: [[f64; 2]; 3],
}

/// Process disturbance and sensor noise. State order as the paper's: (q1, qd1, q2, qd2, q3, qd3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    pub enabled: bool,
    /// Power spectral densities of white process noise added to the state derivative: rad^2/s on the angle rows,
    /// rad^2/s^3 on the rate rows. Integrated as Wiener increments (variance psd * dt per physics step).
    #[serde(deserialize_with = "fixed")]
    pub process_psd: [f64; 6],
    /// rad^2: variance of the sensor noise of each joint-angle sample
    #[serde(deserialize_with = "fixed")]
    pub measurement_variance: [f64; 3],
}

/// Which integrator steps the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmBackend {
    /// rapier2d-f64 reduced-coordinate multibody.
    Rapier,
    /// The closed-form 3-link planar dynamics of `dynamics.rs` (semi-implicit Euler).
    Analytic,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// s, physics step
    pub dt: f64,
    /// m/s^2, magnitude (acts along -z)
    pub gravity: f64,
    pub backend: ArmBackend,
    /// N m s/rad, viscous damping in each revolute joint (0 = frictionless)
    #[serde(deserialize_with = "fixed")]
    pub joint_damping: [f64; 3],
    /// Pa: a chamber pressure above this is reported as a divergence
    pub max_pressure: f64,
}

impl Config {
    /// A shipped preset by name (`paper`, `realistic`), validated.
    pub fn preset(name: &str) -> Result<Config> {
        let text = match name {
            "paper" => PRESET_PAPER,
            "realistic" => PRESET_REALISTIC,
            other => {
                return Err(SimError::config(
                    "preset",
                    format!(
                        "unknown preset `{other}`; allowed: {}",
                        PRESET_NAMES.join(", ")
                    ),
                ))
            }
        };
        Config::from_toml_str(text)
    }

    /// Parse and validate a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Config> {
        let cfg: Config = toml::from_str(text).map_err(|e| SimError::Toml(one_line(text, &e)))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// A preset name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Config> {
        if PRESET_NAMES.contains(&name_or_path) {
            return Config::preset(name_or_path);
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| SimError::Io {
            path: name_or_path.to_string(),
            message: e.to_string(),
        })?;
        Config::from_toml_str(&text)
    }

    /// Serialise back to TOML (validated configurations round-trip).
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| SimError::Toml(e.to_string()))
    }

    /// Joint limits in radians, `[[min, max]; 3]`.
    pub fn joint_limits(&self) -> [[f64; 2]; 3] {
        let l = &self.joint_limits_deg;
        [l.theta1, l.theta2, l.theta3].map(|r| [r[0].to_radians(), r[1].to_radians()])
    }

    /// Check every value; the error names the dotted key and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let m = &self.machine;
        pos("machine.bucket_width", m.bucket_width, 0.05, 5.0)?;
        pos("machine.bucket_capacity", m.bucket_capacity, 1e-3, 10.0)?;
        range("machine.boom_pin_height", m.boom_pin_height, 0.0, 10.0)?;

        for (name, l) in [
            ("boom", &self.links.boom),
            ("stick", &self.links.stick),
            ("bucket", &self.links.bucket),
        ] {
            let k = format!("links.{name}");
            pos(&format!("{k}.length"), l.length, 0.05, 20.0)?;
            pos(&format!("{k}.mass"), l.mass, 1e-3, 1e5)?;
            pos(&format!("{k}.inertia_com"), l.inertia_com, 1e-6, 1e6)?;
            for (i, c) in l.com.iter().enumerate() {
                range(&format!("{k}.com[{i}]"), *c, -20.0, 20.0)?;
            }
        }

        let lim = &self.joint_limits_deg;
        for (name, r) in [
            ("theta1", lim.theta1),
            ("theta2", lim.theta2),
            ("theta3", lim.theta3),
        ] {
            let k = format!("joint_limits_deg.{name}");
            interval(&k, r, -360.0, 360.0)?;
        }

        let c = &self.cylinders;
        for (name, cy) in [("boom", &c.boom), ("stick", &c.stick)] {
            let k = format!("cylinders.{name}");
            for i in 0..2 {
                range(&format!("{k}.base[{i}]"), cy.base[i], -20.0, 20.0)?;
                range(&format!("{k}.rod[{i}]"), cy.rod[i], -20.0, 20.0)?;
            }
            bore_rod(&k, cy.bore, cy.rod_diameter)?;
            interval(&format!("{k}.length_range"), cy.length_range, 1e-3, 20.0)?;
        }
        {
            let b = &c.bucket;
            let k = "cylinders.bucket";
            for i in 0..2 {
                range(&format!("{k}.base[{i}]"), b.base[i], -20.0, 20.0)?;
                range(
                    &format!("{k}.rocker_pivot[{i}]"),
                    b.rocker_pivot[i],
                    -20.0,
                    20.0,
                )?;
                range(
                    &format!("{k}.bucket_pin[{i}]"),
                    b.bucket_pin[i],
                    -20.0,
                    20.0,
                )?;
            }
            pos(&format!("{k}.rocker_length"), b.rocker_length, 1e-3, 10.0)?;
            pos(&format!("{k}.link_length"), b.link_length, 1e-3, 10.0)?;
            bore_rod(k, b.bore, b.rod_diameter)?;
            interval(&format!("{k}.length_range"), b.length_range, 1e-3, 20.0)?;
        }

        let h = &self.hydraulics;
        pos("hydraulics.relief_pressure", h.relief_pressure, 1e5, 1e8)?;
        pos("hydraulics.pump_flow", h.pump_flow, 1e-6, 1.0)?;
        pos("hydraulics.bulk_modulus", h.bulk_modulus, 1e7, 1e10)?;
        range("hydraulics.tank_pressure", h.tank_pressure, 0.0, 5e6)?;
        if h.tank_pressure >= h.relief_pressure {
            return Err(SimError::config(
                "hydraulics.tank_pressure",
                format!(
                    "must be below hydraulics.relief_pressure ({}), got {}",
                    h.relief_pressure, h.tank_pressure
                ),
            ));
        }
        match h.model {
            HydraulicsModel::Servo => {
                let s = h.servo.as_ref().ok_or_else(|| {
                    SimError::config(
                        "hydraulics.servo",
                        "section required when hydraulics.model = \"servo\"",
                    )
                })?;
                for i in 0..3 {
                    pos(
                        &format!("hydraulics.servo.omega_n[{i}]"),
                        s.omega_n[i],
                        0.1,
                        1e4,
                    )?;
                    pos(
                        &format!("hydraulics.servo.zeta[{i}]"),
                        s.zeta[i],
                        1e-3,
                        10.0,
                    )?;
                    let w = s.load_rejection[i];
                    if !(w.is_finite() && (0.0..=1e4).contains(&w)) {
                        return Err(SimError::config(
                            format!("hydraulics.servo.load_rejection[{i}]"),
                            format!("must be in [0, 1e4] rad/s (0 = none), got {w}"),
                        ));
                    }
                }
            }
            HydraulicsModel::Valve => {
                let v = h.valve.as_ref().ok_or_else(|| {
                    SimError::config(
                        "hydraulics.valve",
                        "section required when hydraulics.model = \"valve\"",
                    )
                })?;
                let k = "hydraulics.valve";
                for i in 0..3 {
                    pos(
                        &format!("{k}.valve_flow_nominal[{i}]"),
                        v.valve_flow_nominal[i],
                        1e-6,
                        1.0,
                    )?;
                    pos(&format!("{k}.kp[{i}]"), v.kp[i], 1e-3, 1e6)?;
                    pos(
                        &format!("{k}.dead_volume[{i}]"),
                        v.dead_volume[i],
                        1e-6,
                        1.0,
                    )?;
                    range(
                        &format!("{k}.viscous_friction[{i}]"),
                        v.viscous_friction[i],
                        0.0,
                        1e7,
                    )?;
                    range(
                        &format!("{k}.coulomb_friction[{i}]"),
                        v.coulomb_friction[i],
                        0.0,
                        1e6,
                    )?;
                }
                pos(
                    &format!("{k}.valve_dp_nominal"),
                    v.valve_dp_nominal,
                    1e4,
                    1e8,
                )?;
                range(&format!("{k}.leakage"), v.leakage, 0.0, 1e-8)?;
                pos(&format!("{k}.laminar_dp"), v.laminar_dp, 1.0, 1e7)?;
                range(
                    &format!("{k}.spool_time_constant"),
                    v.spool_time_constant,
                    0.0,
                    1.0,
                )?;
                for i in 0..3 {
                    range(
                        &format!("{k}.pressure_feedback[{i}]"),
                        v.pressure_feedback[i],
                        0.0,
                        1e-5,
                    )?;
                    range(
                        &format!("{k}.velocity_feedback[{i}]"),
                        v.velocity_feedback[i],
                        0.0,
                        1e3,
                    )?;
                }
                pos(
                    &format!("{k}.pressure_feedback_tau"),
                    v.pressure_feedback_tau,
                    1e-4,
                    100.0,
                )?;
            }
        }

        let lv = &self.levelling;
        range("levelling.ground_z", lv.ground_z, -20.0, 20.0)?;
        range("levelling.grade_z", lv.grade_z, -20.0, 20.0)?;
        range("levelling.x_start", lv.x_start, -20.0, 20.0)?;
        range("levelling.x_end", lv.x_end, -20.0, 20.0)?;
        range("levelling.phi_deg", lv.phi_deg, -360.0, 360.0)?;
        pos("levelling.duration", lv.duration, 1e-3, 1e4)?;

        let s = &self.soil;
        pos("soil.velocity_smoothing", s.velocity_smoothing, 1e-6, 10.0)?;
        range("soil.terrain.ground_z", s.terrain.ground_z, -20.0, 20.0)?;
        range("soil.terrain.x_min", s.terrain.x_min, -50.0, 50.0)?;
        range("soil.terrain.x_max", s.terrain.x_max, -50.0, 50.0)?;
        if s.terrain.x_max <= s.terrain.x_min {
            return Err(SimError::config(
                "soil.terrain.x_max",
                format!(
                    "must be greater than soil.terrain.x_min ({}), got {}",
                    s.terrain.x_min, s.terrain.x_max
                ),
            ));
        }
        pos("soil.terrain.resolution", s.terrain.resolution, 1e-4, 1.0)?;
        let cells = (s.terrain.x_max - s.terrain.x_min) / s.terrain.resolution;
        if cells > 1e6 {
            return Err(SimError::config(
                "soil.terrain.resolution",
                format!("gives {cells:.0} cells; allowed at most 1e6"),
            ));
        }
        range("soil.paper.k_c", s.paper.k_c, 0.0, 1e8)?;
        pos("soil.paper.b", s.paper.b, 1e-3, 10.0)?;
        range("soil.paper.h", s.paper.h, 0.0, 5.0)?;
        range("soil.paper.psi", s.paper.psi, 0.0, 2.0)?;
        match s.model {
            SoilModel::Swept => {
                let sw = s.swept.as_ref().ok_or_else(|| {
                    SimError::config("soil.swept", "section required when soil.model = \"swept\"")
                })?;
                range("soil.swept.k_s", sw.k_s, 0.0, 1e10)?;
                range("soil.swept.psi", sw.psi, 0.0, 2.0)?;
            }
            SoilModel::Fee => {
                let f = s.fee.as_ref().ok_or_else(|| {
                    SimError::config("soil.fee", "section required when soil.model = \"fee\"")
                })?;
                let r = f.resolve()?;
                range("soil.fee.gamma", r.gamma, 0.0, 1e5)?;
                range("soil.fee.phi_deg", r.phi.to_degrees(), 0.0, 60.0)?;
                range("soil.fee.cohesion", r.cohesion, 0.0, 1e7)?;
                range("soil.fee.delta_deg", r.delta.to_degrees(), 0.0, 60.0)?;
                range("soil.fee.adhesion", r.adhesion, 0.0, 1e7)?;
                range("soil.fee.surcharge", f.surcharge, 0.0, 1e7)?;
                range("soil.fee.rake_offset_deg", f.rake_offset_deg, -90.0, 90.0)?;
            }
            SoilModel::None | SoilModel::Paper => {}
        }

        if let Some(p) = &self.paper {
            for (name, j) in [
                ("boom", p.table1.boom),
                ("stick", p.table1.stick),
                ("bucket", p.table1.bucket),
            ] {
                let k = format!("paper.table1.{name}");
                pos(&format!("{k}.m"), j.m, 1e-12, 1e6)?;
                pos(&format!("{k}.b"), j.b, 1e-12, 1e6)?;
                pos(&format!("{k}.c"), j.c, 1e-12, 1e6)?;
            }
            let d = &p.design;
            for (k, v) in [
                ("Q_diag", &d.Q_diag[..]),
                ("R_diag", &d.R_diag[..]),
                ("W_diag", &d.W_diag[..]),
                ("V_diag", &d.V_diag[..]),
            ] {
                for (i, x) in v.iter().enumerate() {
                    range(&format!("paper.design.{k}[{i}]"), *x, 0.0, 1e12)?;
                }
            }
        }

        let n = &self.noise;
        for i in 0..6 {
            range(
                &format!("noise.process_psd[{i}]"),
                n.process_psd[i],
                0.0,
                1e3,
            )?;
        }
        for i in 0..3 {
            range(
                &format!("noise.measurement_variance[{i}]"),
                n.measurement_variance[i],
                0.0,
                1.0,
            )?;
        }

        let sim = &self.simulation;
        pos("simulation.dt", sim.dt, 1e-6, 1e-2)?;
        range("simulation.gravity", sim.gravity, 0.0, 100.0)?;
        for i in 0..3 {
            range(
                &format!("simulation.joint_damping[{i}]"),
                sim.joint_damping[i],
                0.0,
                1e7,
            )?;
        }
        pos(
            "simulation.max_pressure",
            sim.max_pressure,
            h.relief_pressure,
            1e10,
        )?;
        Ok(())
    }
}

/// Finite and in [lo, hi].
/// A fixed-length array that refuses extra elements (through toml, serde's arrays ignore them).
fn fixed<'de, D: serde::Deserializer<'de>, const N: usize>(
    d: D,
) -> std::result::Result<[f64; N], D::Error> {
    let values: Vec<f64> = Vec::deserialize(d)?;
    <[f64; N]>::try_from(values.as_slice()).map_err(|_| {
        serde::de::Error::invalid_length(values.len(), &format!("an array of {N} numbers").as_str())
    })
}

/// A TOML error on one line: "line L, column C: message" (toml's own rendering spans several lines).
fn one_line(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let line_start = before.rfind('\n').map_or(0, |i| i + 1);
            let column = before.len() - line_start + 1;
            let source = text[line_start..].lines().next().unwrap_or("").trim();
            format!("line {line}, column {column}: {message} (in `{source}`)")
        }
        None => message,
    }
}

fn range(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(SimError::config(
            key,
            format!("must be a finite number in [{lo:e}, {hi:e}], got {v}"),
        ));
    }
    Ok(())
}

/// Strictly positive, finite and in [lo, hi] (lo > 0).
fn pos(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !v.is_finite() || v <= 0.0 || v < lo || v > hi {
        return Err(SimError::config(
            key,
            format!("must be a positive finite number in [{lo:e}, {hi:e}], got {v}"),
        ));
    }
    Ok(())
}

/// `[min, max]` with min < max, both finite and within [lo, hi].
fn interval(key: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<()> {
    range(&format!("{key}[0]"), r[0], lo, hi)?;
    range(&format!("{key}[1]"), r[1], lo, hi)?;
    if r[0] >= r[1] {
        return Err(SimError::config(
            key,
            format!(
                "must be [min, max] with min < max, got [{}, {}]",
                r[0], r[1]
            ),
        ));
    }
    Ok(())
}

fn bore_rod(key: &str, bore: f64, rod: f64) -> Result<()> {
    pos(&format!("{key}.bore"), bore, 1e-3, 2.0)?;
    pos(&format!("{key}.rod_diameter"), rod, 1e-4, 2.0)?;
    if rod >= bore {
        return Err(SimError::config(
            format!("{key}.rod_diameter"),
            format!("must be smaller than {key}.bore ({bore}), got {rod}"),
        ));
    }
    Ok(())
}
