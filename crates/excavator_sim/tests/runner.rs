//! Closed loop: levelling runs with the shipped controllers, determinism (same seed bit-identical, batches
//! independent of the thread count), and divergence reported as an error with time and state.

#![allow(clippy::needless_range_loop)]

use excavator_sim::config::{ArmBackend, Config};
use excavator_sim::controller::{Controller, ControllerSpec, Pid, PidGains, PID_DEFAULTS};
use excavator_sim::runner::{run, run_batch_with_threads, RunOptions};
use excavator_sim::trajectory::Reference;
use excavator_sim::SimError;

mod common;

fn short_paper() -> Config {
    common::short("paper", 2.0)
}

fn max_tip_error(r: &excavator_sim::RunResult) -> [f64; 2] {
    let mut e = [0.0f64; 2];
    for (a, b) in r.tip.iter().zip(&r.tip_desired) {
        e[0] = e[0].max((a[0] - b[0]).abs());
        e[1] = e[1].max((a[1] - b[1]).abs());
    }
    e
}

#[test]
fn levelling_with_pid_feedforward_and_discrete_lqg() {
    let cfg = short_paper();
    let reference = Reference::levelling(&cfg, 1e-3).unwrap();
    let models = cfg
        .paper
        .as_ref()
        .map(|p| [p.table1.boom, p.table1.stick, p.table1.bucket]);
    let specs = [
        (
            "feedforward",
            ControllerSpec::Feedforward {
                period: 1e-3,
                models,
            },
        ),
        (
            "pid",
            ControllerSpec::Pid {
                gains: PID_DEFAULTS,
                models,
            },
        ),
        (
            "discrete lqg",
            ControllerSpec::PaperLqg {
                discrete: true,
                period: 1e-3,
            },
        ),
    ];
    for (name, spec) in specs {
        let mut ctl = spec.build(&cfg).unwrap();
        let r = run(
            &cfg,
            &reference,
            ctl.as_mut(),
            &RunOptions {
                seed: 3,
                ..Default::default()
            },
        )
        .unwrap();
        let e = max_tip_error(&r);
        let fmax = r
            .soil_force
            .iter()
            .map(|f| f[0].hypot(f[1]))
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: max tip error x {:.4} m, z {:.4} m, max soil force {:.0} N, {} samples",
            e[0],
            e[1],
            fmax,
            r.len()
        );
        assert_eq!(r.len(), 2001);
        assert!(e[0] < 0.05 && e[1] < 0.05, "{name}: {e:?}");
        assert!(fmax > 5e3, "the tip cuts soil");
    }
}

#[test]
fn same_seed_is_bit_identical_and_batches_ignore_thread_count() {
    let mut cfg = short_paper();
    cfg.levelling.duration = 0.5;
    let reference = Reference::levelling(&cfg, 1e-3).unwrap();
    let spec = ControllerSpec::PaperLqg {
        discrete: true,
        period: 1e-3,
    };
    let opts = RunOptions::default();
    let seeds = [1u64, 2, 3, 4];
    let one = run_batch_with_threads(&cfg, &reference, &spec, &seeds, &opts, 1).unwrap();
    let two = run_batch_with_threads(&cfg, &reference, &spec, &seeds, &opts, 2).unwrap();
    for (a, b) in one.iter().zip(&two) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert_eq!(a, b); // exact f64 equality of every recorded series
    }
    let a = one[0].as_ref().unwrap();
    let c = one[1].as_ref().unwrap();
    assert_ne!(a.q_measured, c.q_measured, "different seeds differ");
    // Single runs repeat exactly too, and on the rapier backend.
    cfg.simulation.backend = ArmBackend::Rapier;
    let mut r = Vec::new();
    for _ in 0..2 {
        let mut ctl = Pid::paper_defaults();
        r.push(
            run(
                &cfg,
                &reference,
                &mut ctl,
                &RunOptions {
                    seed: 9,
                    ..Default::default()
                },
            )
            .unwrap(),
        );
    }
    assert_eq!(r[0], r[1]);
}

struct Broken;
impl Controller for Broken {
    fn period(&self) -> f64 {
        1e-3
    }
    fn reset(&mut self, _: f64, _: &[f64; 3], _: &Reference) -> excavator_sim::Result<()> {
        Ok(())
    }
    fn control(&mut self, t: f64, y: &[f64; 3], _: &Reference) -> [f64; 3] {
        if t > 0.1 {
            [f64::NAN; 3]
        } else {
            *y
        }
    }
}

#[test]
fn divergence_is_an_error_with_time_and_state() {
    let cfg = short_paper();
    let reference = Reference::levelling(&cfg, 1e-3).unwrap();
    match run(&cfg, &reference, &mut Broken, &RunOptions::default()) {
        Err(SimError::Diverged { t, state }) => {
            assert!((t - 0.101).abs() < 1e-9, "{t}");
            assert!(state.contains("u ="), "{state}");
        }
        other => panic!("{other:?}"),
    }
    // A plant pushed beyond physics: absurd valve gains with no damping blow the pressures up or hit the limits;
    // either way the run ends with an error or a bounded state, never a panic.
    let mut cfg = Config::preset("realistic").unwrap();
    cfg.simulation.backend = ArmBackend::Analytic;
    cfg.levelling.duration = 0.5;
    cfg.simulation.max_pressure = cfg.hydraulics.relief_pressure;
    let v = cfg.hydraulics.valve.as_mut().unwrap();
    v.kp = [1e5; 3];
    v.pressure_feedback = [0.0; 3];
    let mut ctl = Pid::paper_defaults();
    let r = run(&cfg, &reference, &mut ctl, &RunOptions::default());
    if let Err(e) = &r {
        assert!(matches!(e, SimError::Diverged { .. }), "{e}");
    }
}

#[test]
fn realistic_levelling_runs_with_pid() {
    // The full 10 s pass: faster passes ask for more flow than the 60 L/min pump gives.
    let cfg = Config::preset("realistic").unwrap();
    let reference = Reference::levelling(&cfg, 1e-3).unwrap();
    // Gains for the slower valve loops (6-20 rad/s): small, mostly integral.
    let gains = PidGains {
        period: 1e-3,
        kp: [0.2; 3],
        ki: [1.0; 3],
        kd: [0.0; 3],
        tau_d: 5e-3,
    };
    let mut ctl = Pid::new(gains, None);
    let r = run(&cfg, &reference, &mut ctl, &RunOptions::default()).unwrap();
    let e = max_tip_error(&r);
    let pmax = r
        .pressures
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |a, &b| a.max(b));
    eprintln!(
        "realistic: max tip error x {:.4} m, z {:.4} m, max pressure {:.1} MPa",
        e[0],
        e[1],
        pmax / 1e6
    );
    assert!(e[0] < 0.15 && e[1] < 0.03, "{e:?}");
    assert!(pmax <= cfg.hydraulics.relief_pressure);
}

#[test]
fn continuous_lqg_adapter_runs_at_the_physics_step() {
    // The paper's continuous K has poles near -6e4 rad/s: sampled even at the 0.1 ms physics step it is not
    // stable (docs/reference/boreks2201.md), so the run must end in a bounded state at the joint stops or in an error, never a
    // panic; the estimator itself is advanced exactly.
    let mut cfg = short_paper();
    cfg.levelling.duration = 0.2;
    cfg.simulation.dt = 1e-4;
    let reference = Reference::levelling(&cfg, 1e-4).unwrap();
    let spec = ControllerSpec::PaperLqg {
        discrete: false,
        period: 1e-4,
    };
    let mut ctl = spec.build(&cfg).unwrap();
    assert!((ctl.period() - 1e-4).abs() < 1e-15);
    match run(&cfg, &reference, ctl.as_mut(), &RunOptions::default()) {
        Ok(r) => assert!(r.q.iter().all(|q| q.iter().all(|x| x.is_finite()))),
        Err(e) => assert!(matches!(e, SimError::Diverged { .. }), "{e}"),
    }
}

#[test]
fn bad_inputs_are_errors() {
    let cfg = short_paper();
    let mut plant = excavator_sim::Plant::new(&cfg, 0, false).unwrap();
    assert!(matches!(
        plant.reset(&[0.0, 0.0, 0.0], None),
        Err(SimError::Kinematics(_))
    ));
    assert!(matches!(
        plant.reset(&[f64::NAN, -1.0, -0.5], None),
        Err(SimError::Shape(_))
    ));
    assert!(matches!(
        plant.step(Some(&[f64::INFINITY, 1.2, 1.5]), 1),
        Err(SimError::Shape(_))
    ));
    // Lengths beyond the stroke are clipped, not an error.
    plant.step(Some(&[10.0, 1.2, 1.5]), 1).unwrap();
    assert!(plant.command()[0] <= plant.reachable_lengths()[0][1]);
    // Times that do not increase; a series of another length than the times.
    for (t, samples) in [(vec![0.0, 0.0], 2), (vec![0.0, 1.0], 3)] {
        let q = vec![[0.0; 3]; samples];
        assert!(Reference::new(t, q, vec![[0.0; 3]; 2], vec![[0.0; 3]; 2]).is_err());
    }
}

#[test]
fn swept_and_fee_soil_models_run_in_closed_loop() {
    use excavator_sim::config::SoilModel;
    for model in [SoilModel::Swept, SoilModel::Fee] {
        let mut cfg = short_paper();
        cfg.soil.model = model;
        let reference = Reference::levelling(&cfg, 1e-3).unwrap();
        let mut ctl = Pid::paper_defaults();
        let r = run(&cfg, &reference, &mut ctl, &RunOptions::default()).unwrap();
        let fmax = r
            .soil_force
            .iter()
            .map(|f| f[0].hypot(f[1]))
            .fold(0.0, f64::max);
        let e = max_tip_error(&r);
        eprintln!("{model:?}: max soil force {fmax:.0} N, max tip error {e:?}");
        assert!(fmax > 1e3 && fmax.is_finite());
        assert!(e[0] < 0.05 && e[1] < 0.05);
    }
}

#[test]
fn default_step_in_the_soil_converges_to_a_fine_step() {
    // The soil force's tanh smoothing at rest is a damper of about F_t / 0.01 m/s = 1.4e6 N s/m at the tip; the
    // plant applies the force linearly implicitly, so at the paper preset's 1 ms step the bucket starting from rest
    // in the soil and cutting stays close to a 100x finer step (noise off, same controller), and the difference
    // is first order in the step (it halves with the step; chatter would not). In the air the sampled servo
    // makes the arm's response exact at any step, so all of the difference is the soil's.
    let mut cfg = short_paper();
    cfg.noise.enabled = false;
    assert_eq!(cfg.simulation.dt, 1e-3, "the paper preset's default step");
    let reference = Reference::levelling(&cfg, 1e-3).unwrap();
    let spec = ControllerSpec::PaperLqg {
        discrete: true,
        period: 1e-3,
    };
    let mut runs = Vec::new();
    for dt in [1e-3, 5e-4, 1e-5] {
        cfg.simulation.dt = dt;
        let mut ctl = spec.build(&cfg).unwrap();
        runs.push(run(&cfg, &reference, ctl.as_mut(), &RunOptions::default()).unwrap());
    }
    let fine = &runs[2];
    let mut errors = Vec::new();
    for coarse in &runs[..2] {
        assert_eq!(coarse.len(), fine.len());
        let mut tip = 0.0f64;
        let mut bucket = 0.0f64;
        let mut force = 0.0f64;
        for i in 0..coarse.len() {
            tip = tip
                .max((coarse.tip[i][0] - fine.tip[i][0]).hypot(coarse.tip[i][1] - fine.tip[i][1]));
            bucket = bucket.max((coarse.q[i][2] - fine.q[i][2]).abs());
            force = force.max(coarse.soil_force[i][0].hypot(coarse.soil_force[i][1]));
        }
        eprintln!(
            "dt {:e}: tip vs dt 1e-5 {:.3} mm, bucket {bucket:.2e} rad; max soil force {force:.0} N",
            coarse.dt,
            1e3 * tip
        );
        assert!(force > 5e3, "the tip cuts soil");
        errors.push((tip, bucket));
    }
    let (at_1ms, at_half) = (errors[0], errors[1]);
    assert!(at_1ms.0 < 1.2e-3 && at_1ms.1 < 1.5e-3, "{at_1ms:?}");
    for (a, b) in [(at_half.0, at_1ms.0), (at_half.1, at_1ms.1)] {
        assert!(
            (0.4..0.6).contains(&(a / b)),
            "not first order: {at_half:?} vs {at_1ms:?}"
        );
    }
}
