//! Owns `[lqi]`: the weights of the delay-aware discrete LQI (`lqi-discrete`), per joint (boom, stick, bucket), as
//! Bryson's rule reads them (the largest tolerable value of each state, integral and effort; the weight is its
//! inverse square) plus the Kalman filter's noise intensities, and their schema. `excavator tune-lqg` starts from
//! these and writes tuned ones as an overlay.

use serde::{Deserialize, Serialize};

use super::fixed;
use super::schema::{flag, number, table, text, Bound, Key};

/// How the three joints' loops share the tip's error (`lqi.rs`, `coordination.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordination {
    /// Each joint its own LQI on its own angle error.
    #[default]
    Joint,
    /// Per joint, and each sample the boom's measured error is taken up by reference corrections of the stick
    /// and the bucket through the tip's Jacobian.
    Redistribute,
    /// One LQI on the three joints that also weights the tip's (x, z) error through the tip's Jacobian at the
    /// reference, scheduled along the pass.
    Task,
}

impl Coordination {
    /// Every mode by its TOML name.
    pub const NAMES: [&'static str; 3] = ["joint", "redistribute", "task"];
}

/// A key left out takes its value from `Lqi::default`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Lqi {
    #[serde(deserialize_with = "fixed")]
    pub max_angle_error: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub max_rate_error: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub max_integral: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub max_effort: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub disturbance_psd: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub measurement_variance: [f64; 3],
    #[serde(deserialize_with = "fixed")]
    pub input_disturbance_psd: [f64; 3],
    pub compensate_delay: bool,
    pub coordination: Coordination,
    #[serde(deserialize_with = "fixed")]
    pub max_tip_error: [f64; 2],
    #[serde(deserialize_with = "fixed")]
    pub max_tip_integral: [f64; 2],
    pub redistribution_limit: f64,
}

impl Default for Lqi {
    /// Bryson's starting point for a levelling pass held to a centimetre: 2 mrad of joint angle (about 5 mm at the
    /// tip of a 4 m arm), 50 mrad/s of rate, 2 mrad s of accumulated error, 20 mrad of command beyond the
    /// feedforward; the filter told of a rate disturbance of 1e-2 rad^2/s^3 and 1 mrad sensor noise, and of no
    /// input-equivalent disturbance (the plain LQI).
    fn default() -> Self {
        Lqi {
            max_angle_error: [2e-3; 3],
            max_rate_error: [5e-2; 3],
            max_integral: [2e-3; 3],
            max_effort: [2e-2; 3],
            disturbance_psd: [1e-2; 3],
            measurement_variance: [1e-6; 3],
            input_disturbance_psd: [0.0; 3],
            compensate_delay: true,
            coordination: Coordination::Joint,
            max_tip_error: [1e-2; 2],
            max_tip_integral: [2e-3; 2],
            redistribution_limit: 1e-2,
        }
    }
}

/// Allowed errors and efforts: from a microradian (beyond any encoder) to a radian (no requirement at all).
const ALLOWED: Bound = Bound::Positive(1e-6, 1.0);
/// rad^2/s^3 and rad^2: strictly positive so that the filter's Riccati equation has a unique solution.
const PSD: Bound = Bound::Positive(1e-12, 1e3);
const VARIANCE: Bound = Bound::Positive(1e-14, 1.0);
/// rad^2/s: 0 estimates no disturbance (the plain LQI); up to a load that wanders by a radian of command per second.
const DISTURBANCE: Bound = Bound::Range(0.0, 1.0);

#[rustfmt::skip]
pub const LQI: Key = table(
    "lqi",
    "Weights of the delay-aware discrete LQI (lqi-discrete), per joint [boom, stick, bucket], by Bryson's rule.",
    &[
        number("max_angle_error", "rad", ALLOWED, "largest tolerable joint-angle error (Q = 1 / value^2)"),
        number("max_rate_error", "rad/s", ALLOWED, "largest tolerable joint-rate error"),
        number("max_integral", "rad s", ALLOWED, "largest tolerable integral of the measured angle error"),
        number("max_effort", "rad", ALLOWED, "largest tolerable command beyond the feedforward (R = 1 / value^2)"),
        number("disturbance_psd", "rad^2/s^3", PSD, "Kalman filter: intensity of the disturbance on each joint's rate"),
        number("measurement_variance", "rad^2", VARIANCE, "Kalman filter: variance of one angle measurement"),
        number("input_disturbance_psd", "rad^2/s", DISTURBANCE, "Kalman filter: intensity of the random walk of \
            each joint's input-equivalent disturbance, estimated and cancelled (0: none, the plain LQI)"),
        flag("compensate_delay", "design on the model augmented with the loop's delays (false: the delays are \
            ignored by the design, for comparison)"),
        text("coordination", &Coordination::NAMES, "joint: one LQI per joint on its angle error; redistribute: \
            the boom's measured error taken up by stick and bucket reference corrections through the tip's \
            Jacobian; task: one LQI on the three joints that also weights the tip's (x, z) error through the \
            Jacobian at the reference, scheduled along the pass"),
        number("max_tip_error", "m", ALLOWED, "task: largest tolerable tip error [x, z] (the joint angles' weight \
            through the tip's Jacobian)"),
        number("max_tip_integral", "m s", ALLOWED, "task: largest tolerable integral of the measured tip error \
            [x, z]"),
        number("redistribution_limit", "rad", ALLOWED, "redistribute: largest reference correction of the stick \
            or the bucket"),
    ],
);
