//! Owns `[noise]`: the process disturbance and sensor noise of the plant, and their schema.

use super::schema::{section, Bound};

/// rad^2/s, rad^2/s^3: a psd of 1e3 on a rate row is a random walk of 30 rad/s after one second, far beyond a
/// disturbance.
const PROCESS_PSD: Bound = Bound::Range(0.0, 1e3);
/// rad^2: one rad^2 is a sensor error of a radian, 57 deg: no sensor at all.
const MEASUREMENT_VARIANCE: Bound = Bound::Range(0.0, 1.0);

section! {
    /// Process disturbance and sensor noise, state order (q1, qd1, q2, qd2, q3, qd3).
    pub struct Noise {
        /// false: noise-free runs (the sensors measure the true angles)
        pub enabled: bool = flag(),
        /// power spectral densities of white process noise added to the state derivative (rad^2/s on the angle
        /// rows, rad^2/s^3 on the rate rows), integrated as Wiener increments (variance psd * dt per physics step)
        pub process_psd: [f64; 6] = number("rad^2/s, rad^2/s^3", PROCESS_PSD),
        /// variance of the sensor noise of each joint-angle sample
        pub measurement_variance: [f64; 3] = number("rad^2", MEASUREMENT_VARIANCE),
    }
}
