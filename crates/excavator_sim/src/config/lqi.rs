//! Owns `[lqi]`: the weights of the delay-aware discrete LQI (`lqi-discrete`), per joint (boom, stick, bucket), as
//! Bryson's rule reads them (the largest tolerable value of each state, integral and effort; the weight is its
//! inverse square) plus the Kalman filter's noise intensities, and their schema. `excavator tune-lqg` starts from
//! these and writes tuned ones as an overlay.

use serde::{Deserialize, Serialize};

use super::fixed;
use super::schema::{flag, number, table, Bound, Key};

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
    ],
);
