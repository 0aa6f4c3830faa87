//! Owns the delay lines of the closed loop: a value sent at one physics step arrives a fixed number of steps later,
//! in order. What arrives is handed on once: a receiver that asks again before the next value is due gets nothing,
//! and keeps (holds) the last value it received, so a delay line never emits a stale value a second time.

use std::collections::VecDeque;

use crate::config::Timing;
use crate::error::{Result, SimError};

/// A first-in first-out line of values, each due at a physics step.
#[derive(Debug, Clone)]
pub struct DelayLine<T> {
    queue: VecDeque<(usize, T)>,
}

impl<T: Copy> Default for DelayLine<T> {
    fn default() -> Self {
        DelayLine {
            queue: VecDeque::new(),
        }
    }
}

impl<T: Copy> DelayLine<T> {
    /// Send `value`, due at step `due` (not earlier than any value already in the line).
    pub fn send(&mut self, due: usize, value: T) {
        debug_assert!(self.queue.back().map_or(true, |(d, _)| *d <= due));
        self.queue.push_back((due, value));
    }

    /// The newest value due at or before `step`, removed with every older one; `None` if nothing new is due.
    pub fn receive(&mut self, step: usize) -> Option<T> {
        let mut newest = None;
        while let Some(&(due, value)) = self.queue.front() {
            if due > step {
                break;
            }
            newest = Some(value);
            self.queue.pop_front();
        }
        newest
    }

    /// The step at which the next value is due.
    pub fn next_due(&self) -> Option<usize> {
        self.queue.front().map(|(d, _)| *d)
    }

    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

/// The loop's timing in physics steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSteps {
    pub sensor: usize,
    pub actuator: usize,
    /// rad per count; 0 = no quantisation.
    pub encoder: f64,
}

/// A delay as a whole number of physics steps. Delays are not interpolated: a measurement or command between two
/// physics steps does not exist in the plant, and rounding would silently change the loop the user asked for.
fn whole_steps(key: &str, delay: f64, dt: f64) -> Result<usize> {
    let ratio = delay / dt;
    let steps = ratio.round();
    if (ratio - steps).abs() > 1e-6 * ratio.max(1.0) {
        return Err(SimError::config(
            key,
            format!(
                "must be a whole number of physics steps (simulation.dt = {dt:e} s), got {delay} s = {ratio:.4} steps"
            ),
        ));
    }
    Ok(steps as usize)
}

impl LoopSteps {
    pub fn new(timing: &Timing, dt: f64) -> Result<Self> {
        Ok(LoopSteps {
            sensor: whole_steps("timing.sensor_delay", timing.sensor_delay, dt)?,
            actuator: whole_steps("timing.actuator_delay", timing.actuator_delay, dt)?,
            encoder: timing.encoder_resolution,
        })
    }

    /// What the controller sees of a measured angle: the encoder's count times its resolution.
    pub fn encode(&self, y: [f64; 3]) -> [f64; 3] {
        if self.encoder > 0.0 {
            y.map(|v| (v / self.encoder).round() * self.encoder)
        } else {
            y
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_arrives_once_at_its_step_and_is_never_emitted_again() {
        let mut line = DelayLine::default();
        line.send(10, 1.0);
        line.send(20, 2.0);
        assert_eq!(line.receive(9), None);
        assert_eq!(line.receive(10), Some(1.0));
        // Asked again before the next value is due: nothing (the receiver holds 1.0), not 1.0 again.
        assert_eq!(line.receive(10), None);
        assert_eq!(line.receive(15), None);
        assert_eq!(line.receive(20), Some(2.0));
        assert_eq!(line.receive(1000), None);
        assert!(line.is_empty());
    }

    #[test]
    fn a_late_receiver_gets_the_newest_value_and_never_an_older_one_after_it() {
        let mut line = DelayLine::default();
        for k in 0..5 {
            line.send(k, k as f64);
        }
        assert_eq!(line.next_due(), Some(0));
        assert_eq!(line.receive(3), Some(3.0));
        assert_eq!(line.receive(3), None);
        assert_eq!(line.receive(4), Some(4.0));
    }

    #[test]
    fn delays_must_be_whole_physics_steps() {
        let t = Timing {
            sensor_delay: 0.01,
            actuator_delay: 0.02,
            ..Timing::default()
        };
        let s = LoopSteps::new(&t, 1e-4).unwrap();
        assert_eq!((s.sensor, s.actuator), (100, 200));
        let bad = Timing {
            actuator_delay: 0.01505,
            ..Timing::default()
        };
        let e = LoopSteps::new(&bad, 1e-4).unwrap_err().to_string();
        assert!(e.contains("timing.actuator_delay"), "{e}");
        assert!(e.contains("whole number"), "{e}");
    }

    #[test]
    fn the_encoder_rounds_to_its_counts() {
        let s = LoopSteps {
            sensor: 0,
            actuator: 0,
            encoder: 0.01,
        };
        assert_eq!(s.encode([0.014, -0.016, 0.0]), [0.01, -0.02, 0.0]);
        let ideal = LoopSteps { encoder: 0.0, ..s };
        assert_eq!(ideal.encode([0.014, 0.1, 0.2]), [0.014, 0.1, 0.2]);
    }
}
