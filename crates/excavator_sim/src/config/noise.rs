//! Owns `[noise]`: the process disturbance and sensor noise of the plant, and their schema.

use serde::{Deserialize, Serialize};

use super::fixed;
use super::schema::{flag, number, table, Bound, Key};

/// Process disturbance and sensor noise. State order as the paper's: (q1, qd1, q2, qd2, q3, qd3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    pub enabled: bool,
    #[serde(deserialize_with = "fixed")]
    pub process_psd: [f64; 6],
    #[serde(deserialize_with = "fixed")]
    pub measurement_variance: [f64; 3],
}

#[rustfmt::skip]
pub const NOISE: Key = table(
    "noise",
    "Process disturbance and sensor noise, state order (q1, qd1, q2, qd2, q3, qd3).",
    &[
        flag("enabled", "false: noise-free runs (the sensors measure the true angles)"),
        number(
            "process_psd",
            "rad^2/s, rad^2/s^3",
            // A psd of 1e3 on a rate row is a random walk of 30 rad/s after one second: far beyond a disturbance.
            Bound::Range(0.0, 1e3),
            "power spectral densities of white process noise added to the state derivative (rad^2/s on the angle \
             rows, rad^2/s^3 on the rate rows), integrated as Wiener increments (variance psd * dt per physics step)",
        ),
        number(
            "measurement_variance",
            "rad^2",
            // One rad^2 is a sensor error of a radian, 57 deg: no sensor at all.
            Bound::Range(0.0, 1.0),
            "variance of the sensor noise of each joint-angle sample",
        ),
    ],
);
