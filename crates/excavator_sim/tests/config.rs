//! Configuration: presets load and round-trip; every kind of bad input is an error naming its key.

#![allow(clippy::needless_range_loop)]

use excavator_sim::config::Config;
use excavator_sim::SimError;

mod common;
use common::key_of;

fn paper_text() -> String {
    excavator_sim::config::PRESET_PAPER.to_string()
}

fn err_of(text: &str) -> SimError {
    Config::from_toml_str(text).unwrap_err()
}

#[test]
fn presets_load_and_round_trip() {
    for name in ["paper", "realistic"] {
        let c = Config::preset(name).unwrap();
        let t = c.to_toml_string().unwrap();
        let c2 = Config::from_toml_str(&t).unwrap();
        assert_eq!(c, c2);
    }
    assert!(matches!(
        Config::preset("nope"),
        Err(SimError::Config { .. })
    ));
    assert!(matches!(
        Config::load("/no/such/file.toml"),
        Err(SimError::Io { .. })
    ));
}

#[test]
fn unknown_key_is_rejected_at_any_level() {
    let t = paper_text().replace("[links.boom]\n", "[links.boom]\nlenght = 2.0\n");
    let e = err_of(&t).to_string();
    assert!(e.contains("lenght"), "{e}");
    let t = paper_text() + "\n[extra]\nx = 1\n";
    let e = err_of(&t).to_string();
    assert!(e.contains("extra"), "{e}");
    let t = paper_text().replace("[hydraulics.servo]\n", "[hydraulics.servo]\nomega = 3\n");
    let e = err_of(&t).to_string();
    assert!(e.contains("omega"), "{e}");
}

#[test]
fn negative_mass_names_key_and_range() {
    let t = paper_text().replace("mass = 270.0", "mass = -270.0");
    let (key, message) = key_of(err_of(&t));
    assert_eq!(key, "links.stick.mass");
    assert!(
        message.contains("positive") && message.contains("-270"),
        "{message}"
    );
}

#[test]
fn bore_not_larger_than_rod_is_rejected() {
    let t = paper_text().replace("rod_diameter = 0.050", "rod_diameter = 0.100");
    let (key, message) = key_of(err_of(&t));
    assert_eq!(key, "cylinders.stick.rod_diameter");
    assert!(message.contains("bore"), "{message}");
}

#[test]
fn malformed_toml_is_a_toml_error() {
    let t = paper_text().replace("[links.boom]", "[links.boom");
    assert!(matches!(err_of(&t), SimError::Toml(_)));
    let t = paper_text().replace("mass = 480.0", "mass = \"heavy\"");
    assert!(matches!(err_of(&t), SimError::Toml(_)));
}

#[test]
fn other_ranges_are_checked() {
    let cases = [
        ("dt = 1.0e-3", "dt = 0.5", "simulation.dt"),
        (
            "theta1 = [-65.0, 45.0]",
            "theta1 = [45.0, -65.0]",
            "joint_limits_deg.theta1",
        ),
        (
            "bulk_modulus = 1.0e9",
            "bulk_modulus = nan",
            "hydraulics.bulk_modulus",
        ),
        (
            "zeta = [0.94403, 0.99731, 0.99995]",
            "zeta = [0.94403, -1.0, 0.99995]",
            "hydraulics.servo.zeta[1]",
        ),
        (
            "measurement_variance = [1.0e-6, 1.0e-6, 1.0e-6]",
            "measurement_variance = [1.0e-6, -1.0, 1.0e-6]",
            "noise.measurement_variance[1]",
        ),
        ("model = \"servo\"", "model = \"valve\"", "hydraulics.valve"),
        (
            "preset = \"stiff_clay\"",
            "preset = \"mud\"",
            "soil.fee.preset",
        ),
    ];
    for (from, to, key) in cases {
        let mut t = paper_text();
        assert!(t.contains(from), "{from}");
        t = t.replacen(from, to, 1);
        if key == "soil.fee.preset" {
            t = t.replace("model = \"paper\"", "model = \"fee\"");
        }
        assert_eq!(key_of(err_of(&t)).0, key);
    }
}

#[test]
fn a_levelling_pass_that_cuts_nothing_is_refused() {
    for grade in ["-1.10", "-0.90"] {
        let t = paper_text().replacen("grade_z = -1.20", &format!("grade_z = {grade}"), 1);
        let (key, message) = key_of(err_of(&t));
        assert_eq!(key, "levelling.grade_z");
        assert!(message.contains("below levelling.ground_z"), "{message}");
    }
    let t = paper_text().replacen("x_end = 2.2", "x_end = 4.0", 1);
    assert!(t.contains("x_start = 4.0"));
    assert_eq!(key_of(err_of(&t)).0, "levelling.x_end");
}
