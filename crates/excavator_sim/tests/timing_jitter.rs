//! A sensor delay that varies by a sample (`runner::LateMeasurements`): at a late sample the controller sees the
//! measurement taken one controller period earlier than at an on-time one; the pattern is a pure function of its seed, with
//! the asked frequency; probability zero is the loop without it, bit for bit.

#![allow(clippy::needless_range_loop)]

use excavator_sim::config::{ArmBackend, Config};
use excavator_sim::controller::ControllerSpec;
use excavator_sim::runner::{run, LateMeasurements, RunOptions, RunResult};
use excavator_sim::trajectory::Reference;

fn quiet_paper() -> Config {
    let mut cfg = Config::preset("paper").unwrap();
    cfg.levelling.duration = 1.0;
    cfg.simulation.backend = ArmBackend::Analytic;
    cfg.noise.enabled = false;
    cfg
}

fn run_with(cfg: &Config, late: Option<LateMeasurements>) -> RunResult {
    let reference = Reference::levelling(cfg, 1e-3).unwrap();
    let spec = ControllerSpec::PaperLqg {
        discrete: true,
        period: 1e-3,
    };
    let mut ctl = spec.build(cfg).unwrap();
    let opts = RunOptions {
        late_measurements: late,
        ..Default::default()
    };
    run(cfg, &reference, ctl.as_mut(), &opts).unwrap()
}

#[test]
fn a_late_sample_sees_the_previous_samples_measurement() {
    let cfg = quiet_paper();
    let late = LateMeasurements {
        probability: 0.2,
        seed: 9,
    };
    let r = run_with(&cfg, Some(late));
    let pattern = late.pattern(r.len());
    assert!(
        !pattern[0],
        "the first sample has no earlier measurement to hold"
    );
    let n_late = pattern.iter().filter(|&&l| l).count();
    assert!(n_late > 100, "{n_late} of {}", r.len());
    // Without noise, encoder or sensor delay a measurement is the joint angles at its sample: a late sample sees
    // the previous sample's.
    for k in 1..r.len() {
        let expected = if pattern[k] { r.q[k - 1] } else { r.q[k] };
        assert_eq!(r.q_measured[k], expected, "sample {k}, late {}", pattern[k]);
    }
    // The loop saw something else than the undelayed one.
    assert_ne!(run_with(&cfg, None).q, r.q);
}

#[test]
fn a_late_measurement_with_a_sensor_delay_is_one_sample_older() {
    let mut cfg = quiet_paper();
    cfg.timing.sensor_delay = 2e-3;
    cfg.timing.controller_rate_hz = 1000.0;
    let late = LateMeasurements {
        probability: 0.3,
        seed: 4,
    };
    let r = run_with(&cfg, Some(late));
    let pattern = late.pattern(r.len());
    // The measurement of sample k is the angles two samples (2 ms) before it, three if it is late.
    for k in 3..r.len() {
        let expected = if pattern[k] { r.q[k - 3] } else { r.q[k - 2] };
        assert_eq!(r.q_measured[k], expected, "sample {k}");
    }
}

#[test]
fn probability_zero_is_the_loop_without_late_measurements() {
    let cfg = quiet_paper();
    let none = run_with(&cfg, None);
    let zero = run_with(
        &cfg,
        Some(LateMeasurements {
            probability: 0.0,
            seed: 1,
        }),
    );
    assert_eq!(none, zero);
}

#[test]
fn the_pattern_has_its_frequency_and_grows_with_the_probability() {
    let n = 200_000;
    let p = 0.05;
    let a = LateMeasurements {
        probability: p,
        seed: 123,
    };
    let pattern = a.pattern(n);
    assert_eq!(pattern, a.pattern(n));
    let count = pattern.iter().filter(|&&l| l).count() as f64;
    let sd = (n as f64 * p * (1.0 - p)).sqrt();
    assert!((count - n as f64 * p).abs() < 4.0 * sd, "{count}");
    let more = LateMeasurements {
        probability: 0.1,
        ..a
    }
    .pattern(n);
    assert!(pattern.iter().zip(&more).all(|(l, m)| !l || *m));
    let other = LateMeasurements { seed: 124, ..a }.pattern(n);
    assert_ne!(pattern, other);
}
