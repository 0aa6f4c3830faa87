//! The schema: it covers every field (and nothing else), its names of enums and soils are the accepted ones, the
//! annotated listing is the configuration, and `docs/configuration.md` is what the schema generates.

use excavator_sim::config::schema::{Key, Kind};
use excavator_sim::config::{
    reference_markdown, ArmBackend, Config, FeeSoil, HydraulicsModel, SoilModel, FEE_SOIL_NAMES,
    SCHEMA,
};
use names::Name;

mod common;
use common::sets;

/// The realistic preset with every optional section and key present.
fn everything() -> Config {
    let paper = Config::preset("paper").unwrap();
    let mut cfg = Config::preset("realistic").unwrap();
    cfg.hydraulics.servo = paper.hydraulics.servo.clone();
    let fee = cfg.soil.fee.as_mut().unwrap();
    fee.gamma = Some(19e3);
    fee.phi_deg = Some(20.0);
    fee.cohesion = Some(40e3);
    fee.delta_deg = Some(15.0);
    fee.adhesion = Some(10e3);
    cfg.validate().unwrap();
    cfg
}

/// Every key the schema declares is in `doc`, recursively (with `everything()`, every field exists).
fn assert_declared_keys_exist(prefix: &str, keys: &[Key], doc: &toml::Table) {
    for key in keys {
        let name = if prefix.is_empty() {
            key.name.to_string()
        } else {
            format!("{prefix}.{}", key.name)
        };
        let value = doc
            .get(key.name)
            .unwrap_or_else(|| panic!("{name} is in the schema, not in the config"));
        if let (Kind::Table(sub), toml::Value::Table(t)) = (key.kind, value) {
            assert_declared_keys_exist(&name, sub, t);
        }
        assert!(!key.doc.is_empty(), "{name} has no documentation");
    }
}

#[test]
fn the_schema_covers_every_field_and_nothing_else() {
    // `validate` refuses a field without a schema entry, so a full configuration validating shows one way ...
    let cfg = everything();
    // ... and every schema entry naming a field shows the other.
    assert_declared_keys_exist("", SCHEMA, &cfg.to_table().unwrap());
}

#[test]
fn enum_names_are_the_accepted_values() {
    // Each listed name is accepted and read back as the variant of that name; `name` matches exhaustively,
    // so a new variant does not compile until it is named here (and then must be listed to pass).
    for &model in &HydraulicsModel::NAMES {
        let preset = if model == "valve" {
            "realistic"
        } else {
            "paper"
        };
        let cfg =
            Config::load_with(preset, &sets(&[&format!("hydraulics.model=\"{model}\"")])).unwrap();
        assert_eq!(cfg.hydraulics.model.toml_name(), model);
    }
    for &model in &SoilModel::NAMES {
        let cfg = Config::load_with("realistic", &sets(&[&format!("soil.model={model}")])).unwrap();
        assert_eq!(cfg.soil.model.toml_name(), model);
    }
    for &backend in &ArmBackend::NAMES {
        let cfg =
            Config::load_with("paper", &sets(&[&format!("simulation.backend={backend}")])).unwrap();
        assert_eq!(cfg.simulation.backend.toml_name(), backend);
    }
}

mod names {
    use super::*;

    /// The TOML name of a variant, by an exhaustive match.
    pub trait Name {
        fn toml_name(&self) -> &'static str;
    }
    impl Name for HydraulicsModel {
        fn toml_name(&self) -> &'static str {
            match self {
                HydraulicsModel::Servo => "servo",
                HydraulicsModel::Valve => "valve",
            }
        }
    }
    impl Name for SoilModel {
        fn toml_name(&self) -> &'static str {
            match self {
                SoilModel::None => "none",
                SoilModel::Paper => "paper",
                SoilModel::Swept => "swept",
                SoilModel::Fee => "fee",
            }
        }
    }
    impl Name for ArmBackend {
        fn toml_name(&self) -> &'static str {
            match self {
                ArmBackend::Rapier => "rapier",
                ArmBackend::Analytic => "analytic",
            }
        }
    }
}

#[test]
fn named_soils_obey_the_bounds_of_explicit_values() {
    // A named soil is not range-checked when it is used, so each must pass as explicit values.
    for name in FEE_SOIL_NAMES {
        let soil = FeeSoil::preset(name).unwrap();
        let values = [
            format!("soil.fee.gamma={:?}", soil.gamma),
            format!("soil.fee.phi_deg={:?}", soil.phi.to_degrees()),
            format!("soil.fee.cohesion={:?}", soil.cohesion),
            format!("soil.fee.delta_deg={:?}", soil.delta.to_degrees()),
            format!("soil.fee.adhesion={:?}", soil.adhesion),
            format!("soil.fee.preset={name}"),
        ];
        let values: Vec<&str> = values.iter().map(String::as_str).collect();
        Config::load_with("paper", &sets(&values)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn the_annotated_listing_is_the_configuration_with_its_documentation() {
    for cfg in [Config::preset("paper").unwrap(), everything()] {
        let text = cfg.to_annotated_toml().unwrap();
        assert_eq!(Config::from_toml_str(&text).unwrap(), cfg);
        // Each key line follows its documentation and its unit and range.
        let lines: Vec<&str> = text.lines().collect();
        let at = lines.iter().position(|l| l.starts_with("mass = ")).unwrap();
        assert_eq!(lines[at - 1], "# kg; positive, in [0.001, 1e5]");
        assert_eq!(lines[at - 2], "# mass of the link");
        let at = lines
            .iter()
            .position(|l| l.starts_with("model = \""))
            .unwrap();
        assert_eq!(lines[at - 1], "# one of: servo, valve");
        for line in lines.iter().filter(|l| l.starts_with('#')) {
            assert!(line.len() <= 100, "a comment is too long: {line}");
        }
    }
}

#[test]
fn the_reference_in_docs_is_generated_from_the_schema() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/configuration.md");
    let written = std::fs::read_to_string(path).unwrap();
    assert!(
        written == reference_markdown(),
        "docs/configuration.md differs from the schema; regenerate it with \
         `cargo run -p excavator_sim --example config_reference > docs/configuration.md`"
    );
    for key in [
        "`mass`",
        "`load_rejection`",
        "`[soil.fee]`",
        "`max_pressure`",
    ] {
        assert!(written.contains(key), "{key}");
    }
}
