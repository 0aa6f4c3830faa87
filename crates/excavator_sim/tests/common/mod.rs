//! Helpers shared by the integration tests: configurations cut to a short pass, assignments, and the key and
//! message of a configuration error.

#![allow(dead_code)]

use excavator_sim::config::{ArmBackend, Config, Set};
use excavator_sim::SimError;

/// The preset on the closed-form arm (the actuators do not depend on the backend; rapier in a debug build would
/// make a test slow), the levelling pass cut to `duration`.
pub fn short(name: &str, duration: f64) -> Config {
    let mut cfg = Config::preset(name).unwrap();
    cfg.simulation.backend = ArmBackend::Analytic;
    cfg.levelling.duration = duration;
    cfg
}

/// `KEY=VALUE` assignments, parsed.
pub fn sets(assignments: &[&str]) -> Vec<Set> {
    assignments.iter().map(|a| a.parse().unwrap()).collect()
}

/// The key and message of a configuration error (any other error fails the test).
pub fn key_of(e: SimError) -> (String, String) {
    match e {
        SimError::Config { key, message } => (key, message),
        other => panic!("not a configuration error: {other}"),
    }
}
