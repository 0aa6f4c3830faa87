//! Owns `[timing]`: the timing of the control loop as a machine's controller sees it (its sample rate, the delay of
//! its measurements and of its commands, the encoder's resolution), its schema and sources. The closed-loop runner
//! and the identification's step tests read it; ranges and sources: docs/reference/timing-and-uncertainty.md.

use super::schema::{section, Bound};

/// Hz: machine ECUs run 20-200 Hz (reference: "Timing"); up to 100 kHz for the paper's idealised loops.
const RATE: Bound = Bound::Positive(1.0, 1e5);
/// s: the longest delay of either kind, the 0.5 s response delay of a large machine's whole loop (reference).
pub(super) const MAX_DELAY: f64 = 0.5;
/// s: a sensor delay of one bus frame is 5-20 ms (reference); 0.5 s covers the worst whole-loop delays reported.
const SENSOR_DELAY: Bound = Bound::Range(0.0, MAX_DELAY);
/// s: valve dead times of 10-50 ms (reference), up to the 0.5 s response delay of a large machine's loop.
const ACTUATOR_DELAY: Bound = Bound::Range(0.0, MAX_DELAY);
/// rad per count: 12-16 bit absolute encoders give 1.5 mrad to 0.1 mrad (reference); 0.01 rad is a 10-bit
/// encoder's coarsest useful value.
const ENCODER: Bound = Bound::Range(0.0, 1e-2);

section! {
    /// The control loop's timing as the machine's controller sees it.
    pub struct Timing {
        /// rate at which the discrete controllers sample and hold (the CLI's --rate overrides it); the continuous
        /// lqg runs at its physics step and ignores it
        pub controller_rate_hz: f64 = number("Hz", RATE),
        /// the controller receives each measurement this late (bus frame plus filtering); a whole number of
        /// physics steps
        pub sensor_delay: f64 = number("s", SENSOR_DELAY),
        /// a command reaches the valve (or servo) this late (bus latency plus valve dead time); a whole number of
        /// physics steps
        pub actuator_delay: f64 = number("s", ACTUATOR_DELAY),
        /// angle per encoder count, applied to what the controller sees (0 = none; 14 bit over a turn: 3.835e-4)
        pub encoder_resolution: f64 = number("rad", ENCODER),
    }
}

/// The paper's loop: 1 kHz, no delay, an ideal encoder.
impl Default for Timing {
    fn default() -> Self {
        Timing {
            controller_rate_hz: 1000.0,
            sensor_delay: 0.0,
            actuator_delay: 0.0,
            encoder_resolution: 0.0,
        }
    }
}

impl Timing {
    /// No delay and an ideal encoder: the closed loop takes the undelayed path.
    pub fn is_ideal(&self) -> bool {
        self.sensor_delay == 0.0 && self.actuator_delay == 0.0 && self.encoder_resolution == 0.0
    }
}
