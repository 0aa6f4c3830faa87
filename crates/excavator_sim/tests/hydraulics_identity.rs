//! Bit-identity of the actuator physics: whole runs of both actuator models (closed-loop levelling with a PID, a
//! hold at rest, the passive fall) hashed over every recorded f64 (`to_bits`). The constants pin the results
//! bit for bit, so a refactoring of the hydraulics (or anything the runs touch) cannot change them unnoticed.
//!
//! A change of physics changes these hashes and must update them knowingly: run
//! `cargo test -p excavator_sim --test hydraulics_identity -- --nocapture`, check that the change is intended,
//! and copy the printed values into `EXPECTED`.

use excavator_sim::config::{ArmBackend, Config};
use excavator_sim::controller::Pid;
use excavator_sim::runner::{run, RunOptions, RunResult};
use excavator_sim::trajectory::Reference;
use excavator_sim::{Plant, PlantState};

mod common;
use common::short;

/// FNV-1a over the bit patterns: stable across Rust releases, unlike `DefaultHasher`.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn u64(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f(&mut self, x: &[f64]) {
        for v in x {
            self.u64(v.to_bits());
        }
    }
}

fn hash_run(r: &RunResult) -> u64 {
    let mut h = Fnv::new();
    h.u64(r.len() as u64);
    h.u64(r.substeps as u64);
    h.f(&[r.dt]);
    h.f(&r.t);
    h.f(&r.cut_depth);
    for s in [
        &r.q,
        &r.q_measured,
        &r.q_desired,
        &r.qd,
        &r.u,
        &r.cylinder_command,
        &r.cylinder_length,
        &r.rod_force,
    ] {
        s.iter().for_each(|x| h.f(x));
    }
    for s in [&r.tip, &r.tip_desired, &r.soil_force] {
        s.iter().for_each(|x| h.f(x));
    }
    r.pressures.iter().for_each(|x| h.f(x));
    h.0
}

fn hash_state(h: &mut Fnv, s: &PlantState) {
    h.f(&[s.t, s.cut_depth]);
    h.f(&s.q);
    h.f(&s.qd);
    h.f(&s.tip);
    h.f(&s.cylinder_lengths);
    h.f(&s.command);
    h.f(&s.rod_forces);
    h.f(&s.pressures);
    h.f(&s.soil_force);
}

fn levelling(cfg: &Config) -> u64 {
    let reference = Reference::levelling(cfg, 1e-3).unwrap();
    let mut pid = Pid::paper_defaults();
    let r = run(cfg, &reference, &mut pid, &RunOptions::default()).unwrap();
    assert!(r.cut_depth.iter().any(|d| *d > 0.0), "the pass should cut");
    hash_run(&r)
}

/// `steps` physics steps from the start pose holding its command, every state hashed.
fn hold(cfg: &Config, passive: bool, steps: usize) -> u64 {
    let mut plant = Plant::new(cfg, 3, passive).unwrap();
    let mut h = Fnv::new();
    hash_state(&mut h, &plant.state());
    for _ in 0..steps {
        plant.step(None, 1).unwrap();
        plant.measure();
        hash_state(&mut h, &plant.state());
    }
    h.0
}

fn cases() -> Vec<(&'static str, u64)> {
    let paper = short("paper", 4.0);
    let mut paper_limited = paper.clone();
    {
        let s = paper_limited.hydraulics.servo.as_mut().unwrap();
        s.force_limit = true;
        s.gravity_compensation = false;
        s.load_rejection = [0.0, 5.0, 40.0];
    }
    let mut paper_rapier = short("paper", 0.5);
    paper_rapier.simulation.backend = ArmBackend::Rapier;
    let realistic = short("realistic", 3.0);
    let mut realistic_variant = realistic.clone();
    {
        let v = realistic_variant.hydraulics.valve.as_mut().unwrap();
        v.area_matched_edges = false;
        v.spool_time_constant = 0.0;
        v.velocity_feedback = [0.0; 3];
    }
    // A pump too small for the pass: the supply edges are throttled.
    let mut realistic_pump = realistic.clone();
    realistic_pump.hydraulics.pump_flow = 2e-4;
    vec![
        ("paper levelling", levelling(&paper)),
        ("paper levelling, force limit", levelling(&paper_limited)),
        ("paper levelling, rapier", levelling(&paper_rapier)),
        ("paper hold", hold(&paper, false, 1000)),
        ("paper passive fall", hold(&paper, true, 500)),
        ("realistic levelling", levelling(&realistic)),
        (
            "realistic levelling, variant",
            levelling(&realistic_variant),
        ),
        (
            "realistic levelling, small pump",
            levelling(&realistic_pump),
        ),
        ("realistic hold", hold(&realistic, false, 10_000)),
        ("realistic passive fall", hold(&realistic, true, 5000)),
    ]
}

const EXPECTED: &[(&str, u64)] = &[
    ("paper levelling", 0xcdff1b479dd92412),
    ("paper levelling, force limit", 0x9b5bf532bbe513e2),
    ("paper levelling, rapier", 0x705110a8d7905c2b),
    ("paper hold", 0x411d47e2b527ca5d),
    ("paper passive fall", 0xfa72ab2fcef5ef07),
    ("realistic levelling", 0x9a92162a93fb0a4b),
    ("realistic levelling, variant", 0x51b06afddf30a2a3),
    ("realistic levelling, small pump", 0x5f024c731c21a6f6),
    ("realistic hold", 0x42a068840aff250d),
    ("realistic passive fall", 0x69e7f0aeaa7fed0e),
];

#[test]
fn runs_are_bit_identical_to_the_recorded_hashes() {
    let got = cases();
    for (name, h) in &got {
        println!("        (\"{name}\", {h:#018x}),");
    }
    assert_eq!(got.as_slice(), EXPECTED);
}
