//! Errors keep their type across crates: an LQG design that fails in `lqg_core` arrives as `SimError::Lqg` with
//! the core's error inside (which the bindings map by its own kind), not as a shape error.

use excavator_sim::config::{Config, Set};
use excavator_sim::{ControllerSpec, SimError};

#[test]
fn a_failed_lqg_design_keeps_the_core_error() {
    let set: Set = "paper.design.R_diag=[0.0, 0.0, 0.0]".parse().unwrap();
    let cfg = Config::load_with("paper", &[set]).unwrap();
    for discrete in [true, false] {
        let spec = ControllerSpec::PaperLqg {
            discrete,
            period: 1e-3,
        };
        match spec.build(&cfg).err().unwrap() {
            SimError::Lqg(e) => assert!(e.to_string().contains('R'), "{e}"),
            other => panic!("not an LQG error: {other}"),
        }
    }
}
