//! Monte Carlo draws: a pure function of (configuration, seed, index); an absent section varies only the noise
//! seed; one spread does not move the others' draws; drawn delays are whole physics steps in their range; the soil factor scales the force by the profile at the tip;
//! the bounds and the keys that go together are checked with the key named. The distributions are checked
//! against SciPy from Python (tests/test_uncertainty.py).

use excavator_sim::config::Config;
use excavator_sim::soil::Soil;
use excavator_sim::uncertainty::{draw, Value};
use excavator_sim::SimError;

mod common;

fn with(cfg: &Config, assignments: &[&str]) -> Config {
    cfg.with_sets(&common::sets(assignments)).unwrap()
}

fn number(values: &[(String, Value)], key: &str) -> f64 {
    match values.iter().find(|(k, _)| k == key) {
        Some((_, Value::Number(x))) => *x,
        other => panic!("{key}: {other:?}"),
    }
}

#[test]
fn draws_depend_on_seed_and_index_alone() {
    let cfg = Config::preset("realistic").unwrap();
    let a = draw(&cfg, 7, 3).unwrap();
    let b = draw(&cfg, 7, 3).unwrap();
    assert_eq!(a.noise_seed, b.noise_seed);
    assert_eq!(a.values, b.values);
    assert_eq!(a.strength, b.strength);
    assert_eq!(a.config, b.config);
    // Other indices and other seeds give other draws.
    let c = draw(&cfg, 7, 4).unwrap();
    let d = draw(&cfg, 8, 3).unwrap();
    assert_ne!(a.noise_seed, c.noise_seed);
    assert_ne!(a.noise_seed, d.noise_seed);
    assert_ne!(a.values, c.values);
    assert!(a.config.uncertainty.is_none());
}

#[test]
fn without_spreads_only_the_noise_seed_varies() {
    let cfg = Config::preset("paper").unwrap();
    assert!(cfg.uncertainty.is_none());
    let mut seeds = std::collections::HashSet::new();
    for i in 0..50 {
        let d = draw(&cfg, 0, i).unwrap();
        assert_eq!(d.config, cfg);
        assert!(d.values.is_empty() && d.strength.is_none());
        seeds.insert(d.noise_seed);
    }
    assert_eq!(seeds.len(), 50);
}

#[test]
fn one_spread_leaves_the_others_draws_alone() {
    let base = with(
        &Config::preset("realistic").unwrap(),
        &["uncertainty.soil.psi=[0.1, 0.2]"],
    );
    let without = with(&base, &["uncertainty.machine.payload=[0.0, 1.0]"]);
    for i in 0..10 {
        let a = draw(&base, 1, i).unwrap();
        let b = draw(&without, 1, i).unwrap();
        assert_eq!(a.noise_seed, b.noise_seed);
        assert_eq!(
            number(&a.values, "soil.paper.k_c"),
            number(&b.values, "soil.paper.k_c")
        );
        assert_eq!(a.strength, b.strength);
        let p = number(&b.values, "payload");
        assert!((0.0..=1.0).contains(&p));
    }
}

#[test]
fn timing_spreads_leave_the_soil_and_machine_draws_alone() {
    let base = Config::preset("realistic").unwrap();
    let mut without = base.clone();
    without.uncertainty.as_mut().unwrap().timing = Default::default();
    for i in 0..10 {
        let a = draw(&base, 5, i).unwrap();
        let b = draw(&without, 5, i).unwrap();
        assert_eq!(a.noise_seed, b.noise_seed);
        assert_eq!(a.strength, b.strength);
        let timing = |v: &[(String, Value)]| -> Vec<(String, Value)> {
            v.iter()
                .filter(|(k, _)| !k.starts_with("timing."))
                .cloned()
                .collect()
        };
        assert_eq!(timing(&a.values), b.values);
        assert!(b.late.is_none() && a.late.is_some());
        assert_eq!(b.config.timing, base.timing);
    }
}

#[test]
fn drawn_delays_are_whole_physics_steps_in_their_ranges() {
    let cfg = Config::preset("realistic").unwrap();
    let spread = cfg.uncertainty.as_ref().unwrap().timing.clone();
    let (s, a) = (spread.sensor_delay.unwrap(), spread.actuator_delay.unwrap());
    let dt = cfg.simulation.dt;
    let mut seen = std::collections::HashSet::new();
    for i in 0..200 {
        let d = draw(&cfg, 3, i).unwrap();
        let t = &d.config.timing;
        for (delay, [lo, hi]) in [(t.sensor_delay, s), (t.actuator_delay, a)] {
            assert!(delay >= lo - 0.5 * dt && delay <= hi + 0.5 * dt, "{delay}");
            let steps = delay / dt;
            assert!((steps - steps.round()).abs() < 1e-9, "{delay}");
        }
        assert_eq!(number(&d.values, "timing.sensor_delay"), t.sensor_delay);
        assert_eq!(number(&d.values, "timing.actuator_delay"), t.actuator_delay);
        let late = d.late.unwrap();
        assert_eq!(late.probability, spread.sensor_late_probability.unwrap());
        seen.insert(late.seed);
    }
    assert_eq!(seen.len(), 200);
}

#[test]
fn drawn_machine_is_the_nominal_one_scaled() {
    let cfg = Config::preset("realistic").unwrap();
    let nominal = &cfg.links.bucket;
    for i in 0..20 {
        let d = draw(&cfg, 2, i).unwrap();
        let payload = number(&d.values, "payload");
        assert!((0.0..=450.0).contains(&payload));
        let scaled = number(&d.values, "links.bucket.mass");
        assert!((scaled / nominal.mass - 1.0).abs() <= 0.05 + 1e-12);
        // The payload is a point mass at the bucket's centre of mass: inertia scales with the link alone.
        let b = &d.config.links.bucket;
        assert_eq!(b.mass, scaled + payload);
        assert!((b.inertia_com / nominal.inertia_com - scaled / nominal.mass).abs() < 1e-12);
        assert_eq!(b.com, nominal.com);
        let bulk = d.config.hydraulics.bulk_modulus;
        assert!((0.5e9..=1.5e9).contains(&bulk));
        let psi = d.config.soil.paper.psi;
        assert!((0.05..=0.3).contains(&psi));
    }
}

#[test]
fn strength_profile_scales_the_force_at_the_tip() {
    let cfg = Config::preset("paper").unwrap();
    let (tip, vel, pin) = ([3.0, -1.2], [-0.2, 0.0], [3.1, -0.3]);
    let plain = Soil::new(&cfg).unwrap().step(tip, vel, pin);
    let mut soil = Soil::new(&cfg).unwrap();
    let n = soil.terrain.len();
    let factor: Vec<f64> = (0..n).map(|i| 1.0 + soil.terrain.x(i).max(0.0)).collect();
    soil.set_strength(factor).unwrap();
    let f = soil.step(tip, vel, pin);
    // Linear between the nodes: 1 + x at x = 3.0.
    for k in 0..2 {
        assert!((f[k] - 4.0 * plain[k]).abs() < 1e-9 * plain[k].abs().max(1.0));
    }
    assert!(matches!(
        soil.set_strength(vec![1.0; n - 1]),
        Err(SimError::Shape(_))
    ));
    assert!(matches!(
        soil.set_strength(vec![0.0; n]),
        Err(SimError::Shape(_))
    ));
}

#[test]
fn stones_raise_the_factor_on_their_stretch() {
    let cfg = with(
        &Config::preset("paper").unwrap(),
        &[
            "uncertainty.soil.stones_per_metre=2.0",
            "uncertainty.soil.stone_length=[0.1, 0.1001]",
            "uncertainty.soil.stone_factor=[3.0, 3.0001]",
        ],
    );
    let d = draw(&cfg, 0, 0).unwrap();
    let f = d.strength.unwrap();
    let raised = f.iter().filter(|&&v| v > 2.9).count();
    // 8 m of terrain at 2 stones/m: about 16 stones of 0.1 m (20 nodes at 5 mm) each.
    assert!(raised > 0 && f.iter().all(|&v| v == 1.0 || v > 2.9));
    assert!(number(&d.values, "soil.stones") >= 0.0);
}

#[test]
fn bad_spreads_name_their_key() {
    let cfg = Config::preset("paper").unwrap();
    let cases = [
        ("uncertainty.soil.k_c_cov=2.0", "uncertainty.soil.k_c_cov"),
        (
            "uncertainty.machine.payload=[10.0, 5.0]",
            "uncertainty.machine.payload",
        ),
        (
            "uncertainty.soil.field_cov=0.1",
            "uncertainty.soil.correlation_length",
        ),
        (
            "uncertainty.soil.stones_per_metre=1.0",
            "uncertainty.soil.stone_length",
        ),
        (
            "uncertainty.soil.fee_presets=[\"mud\"]",
            "uncertainty.soil.fee_presets[0]",
        ),
        (
            "uncertainty.soil.fee_presets=[]",
            "uncertainty.soil.fee_presets",
        ),
        ("uncertainty.machine.mass=0.1", "uncertainty.machine"),
        (
            "uncertainty.timing.sensor_delay=[0.01, 0.8]",
            "uncertainty.timing.sensor_delay[1]",
        ),
        (
            "uncertainty.timing.sensor_late_probability=0.7",
            "uncertainty.timing.sensor_late_probability",
        ),
    ];
    for (set, key) in cases {
        let err = cfg.with_sets(&[set.parse().unwrap()]).unwrap_err();
        let text = err.to_string();
        assert!(text.contains(key), "{set}: {text}");
    }
}
