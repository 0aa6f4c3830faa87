//! Configurations a user writes: a `base` and only what differs, `KEY=VALUE` assignments, overrides, and the
//! rule that a table is a table whatever the route.

use std::path::Path;

use excavator_sim::config::{Config, Set, PRESET_PAPER};
use excavator_sim::SimError;

mod common;
use common::{key_of, sets};

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("excavator-config-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_base_and_only_what_differs() {
    let cfg = Config::from_toml_str("base = \"realistic\"\n[links.boom]\nmass = 600\n").unwrap();
    let mut expected = Config::preset("realistic").unwrap();
    assert_ne!(expected.links.boom.mass, 600.0);
    expected.links.boom.mass = 600.0;
    assert_eq!(cfg, expected);
    // Without a base the same text is an incomplete document.
    match Config::from_toml_str("[links.boom]\nmass = 600\n").unwrap_err() {
        SimError::Toml(message) => assert!(message.contains("missing field"), "{message}"),
        e => panic!("{e}"),
    }
}

#[test]
fn a_base_file_is_found_relative_to_the_file_and_chains() {
    let dir = tmp("chain");
    std::fs::create_dir_all(dir.join("machines")).unwrap();
    write(
        &dir.join("machines"),
        "heavy.toml",
        "base = \"paper\"\n[links.boom]\nmass = 700.0\n[noise]\nenabled = false\n",
    );
    let top = write(
        &dir,
        "study.toml",
        "base = \"machines/heavy.toml\"\n[links.boom]\nlength = 2.8\n",
    );
    let cfg = Config::load(&top).unwrap();
    let paper = Config::preset("paper").unwrap();
    assert_eq!(cfg.links.boom.mass, 700.0); // from the base
    assert_eq!(cfg.links.boom.length, 2.8); // from the file
    assert_eq!(cfg.links.boom.com, paper.links.boom.com); // from the base's base
    assert!(!cfg.noise.enabled);
    assert_eq!(cfg.links.stick, paper.links.stick);
}

#[test]
fn bad_bases_are_errors_naming_the_key() {
    let dir = tmp("bad");
    let a = dir.join("a.toml");
    write(&dir, "b.toml", "base = \"a.toml\"\n");
    write(&dir, "a.toml", "base = \"b.toml\"\n");
    let (key, message) = key_of(Config::load(&a.to_string_lossy()).unwrap_err());
    assert_eq!(key, "base");
    assert!(message.contains("its own base"), "{message}");

    let (key, message) = key_of(Config::from_toml_str("base = 3\n").unwrap_err());
    assert_eq!(key, "base");
    assert!(message.contains("paper, realistic"), "{message}");

    let missing = write(&dir, "c.toml", "base = \"nowhere.toml\"\n");
    match Config::load(&missing).unwrap_err() {
        SimError::Io { path, .. } => assert!(path.ends_with("nowhere.toml"), "{path}"),
        e => panic!("{e}"),
    }
    // A base's values are validated like any other.
    let (key, _) =
        key_of(Config::from_toml_str("base = \"paper\"\n[links.boom]\nmass = -1.0\n").unwrap_err());
    assert_eq!(key, "links.boom.mass");
}

#[test]
fn a_table_must_be_a_table() {
    // Serde reads an array in place of a table by position and drops what is left over: refused.
    let array = "[181.3e3, 0.75, 0.1, 0.1, 1, 2, 3, \"junk\", true]";
    let whole = PRESET_PAPER.replace(
        "[soil.paper]\nk_c = 181.3e3                  # N/m^2\nb = 0.75\nh = 0.10\npsi = 0.10\n",
        "",
    );
    assert_ne!(whole, PRESET_PAPER);
    let whole = whole.replace("[soil]\n", &format!("[soil]\npaper = {array}\n"));
    for text in [
        whole,
        format!("base = \"paper\"\n[soil]\npaper = {array}\n"),
    ] {
        let (key, message) = key_of(Config::from_toml_str(&text).unwrap_err());
        assert_eq!(key, "soil.paper");
        assert!(
            message.contains("must be a table") && message.contains("array"),
            "{message}"
        );
    }
    let cfg = Config::preset("realistic").unwrap();
    let mut overrides = toml::Table::new();
    let mut soil = toml::Table::new();
    soil.insert(
        "paper".into(),
        toml::Value::Array(vec![toml::Value::Float(1.0); 1000]),
    );
    overrides.insert("soil".into(), toml::Value::Table(soil));
    let (key, _) = key_of(cfg.with_overrides(overrides).unwrap_err());
    assert_eq!(key, "soil.paper");
    let (key, _) = key_of(
        cfg.with_sets(&sets(&["soil.paper=[1.0, 1.0, 1.0, 1.0]"]))
            .unwrap_err(),
    );
    assert_eq!(key, "soil.paper");
}

#[test]
fn assignments_take_toml_values_and_bare_strings() {
    let cfg = Config::load_with(
        "paper",
        &sets(&[
            "links.boom.mass=600",
            "soil.model=fee",
            "noise.process_psd[1] = 2e-3",
            "machine.name=\"600\"",
            "simulation.joint_damping=[1, 2, 3]",
        ]),
    )
    .unwrap();
    assert_eq!(cfg.links.boom.mass, 600.0);
    assert_eq!(cfg.soil.model, excavator_sim::config::SoilModel::Fee);
    assert_eq!(cfg.noise.process_psd[1], 2e-3);
    assert_eq!(cfg.noise.process_psd[0], 1e-6);
    assert_eq!(cfg.machine.name, "600");
    assert_eq!(cfg.simulation.joint_damping, [1.0, 2.0, 3.0]);
    let quoted = Config::load_with("paper", &sets(&["soil.model=\"fee\""])).unwrap();
    assert_eq!(quoted.soil.model, cfg.soil.model);
    // The same assignments on a loaded configuration.
    let later = Config::preset("paper")
        .unwrap()
        .with_sets(&sets(&["links.boom.mass=600"]))
        .unwrap();
    assert_eq!(later.links.boom.mass, 600.0);
}

#[test]
fn bad_assignments_name_the_key() {
    let cases: [(&str, &str, &str); 7] = [
        ("links.boom.mass=heavy", "links.boom.mass", "invalid type"),
        ("links.boom.mass=-5", "links.boom.mass", "positive"),
        ("links.boom=5", "links.boom", "must be a table"),
        (
            "noise.process_psd[9]=1",
            "noise.process_psd",
            "out of range",
        ),
        ("links.boom.mass[0]=1", "links.boom.mass", "not an array"),
        ("soil.model=quicksand", "soil.model", "quicksand"),
        ("links.boom.colour=1", "links.boom", "colour"),
    ];
    for (assignment, key, words) in cases {
        let e = Config::load_with("paper", &sets(&[assignment])).unwrap_err();
        let (k, message) = key_of(e);
        assert!(k.starts_with(key), "{assignment}: {k}");
        assert!(message.contains(words), "{assignment}: {message}");
    }
    for malformed in [
        "links.boom.mass",
        "=3",
        "links..mass=3",
        "links.boom.mass[x]=3",
    ] {
        assert!(
            matches!(malformed.parse::<Set>(), Err(SimError::Config { .. })),
            "{malformed}"
        );
    }
}

#[test]
fn overrides_merge_and_keep_the_rest() {
    let cfg = Config::preset("paper").unwrap();
    let overrides: toml::Table = toml::from_str("[links.boom]\nmass = 500\n").unwrap();
    let new = cfg.with_overrides(overrides).unwrap();
    assert_eq!(new.links.boom.mass, 500.0);
    assert_eq!(new.links.boom.com, cfg.links.boom.com);
    assert_eq!(new.hydraulics, cfg.hydraulics);
    let wrong: toml::Table = toml::from_str("[links.boom]\ncom = [1.0, 2.0, 3.0]\n").unwrap();
    let (key, message) = key_of(cfg.with_overrides(wrong).unwrap_err());
    assert_eq!(key, "links.boom.com", "{message}");
}

#[test]
fn a_levelling_path_out_of_reach_names_the_keys() {
    let far = Config::load_with("paper", &sets(&["levelling.x_start=9.0"])).unwrap();
    for e in [
        excavator_sim::Plant::new(&far, 0, false).err().unwrap(),
        excavator_sim::Reference::levelling(&far, 1e-2)
            .err()
            .unwrap(),
    ] {
        let message = e.to_string();
        assert!(matches!(e, SimError::Kinematics(_)), "{message}");
        for key in [
            "levelling.x_start",
            "levelling.grade_z",
            "links.boom.length",
        ] {
            assert!(message.contains(key), "{message}");
        }
    }
}

#[test]
fn an_array_has_exactly_its_length() {
    // Through toml, serde reads a fixed-length array's first elements and drops the rest: refused, in every
    // section and at every depth.
    for (assignment, key) in [
        ("paper.design.Q_diag=[1, 1, 1, 1, 1, 1, 1]", "Q_diag"),
        (
            "paper.design.K_printed=[[1, 1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1]]",
            "K_printed",
        ),
        (
            "paper.design.K_printed=[[1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1]]",
            "K_printed",
        ),
        ("uncertainty.soil.psi=[0.05, 0.2, 0.3]", "psi"),
        ("links.boom.com=[0.1, 0.2, 0.3]", "com"),
    ] {
        let e = Config::load_with("paper", &sets(&[assignment])).unwrap_err();
        let message = e.to_string();
        assert!(
            message.contains(key) && message.contains("invalid length"),
            "{assignment}: {message}"
        );
    }
    // The right lengths load, and an absent optional key stays absent in the TOML.
    let cfg = Config::load_with("paper", &sets(&["uncertainty.soil.psi=[0.05, 0.2]"])).unwrap();
    let spread = &cfg.uncertainty.as_ref().unwrap().soil;
    assert_eq!(spread.psi, Some([0.05, 0.2]));
    assert!(!cfg.to_toml_string().unwrap().contains("k_c_cov"));
}
