//! Benchmark of the simulator in Rust (no Python): one physics step of the full active plant (arm + servo
//! hydraulics + soil + noise) at the levelling start pose, tooth tip 0.1 m in the soil and held there (the cut is
//! made in the first step, so the soil force is then zero), and while cutting (levelling 4-5 s: the commands of a
//! feedforward run replayed into the plant, soil force on, controller and recording not timed), for both arm backends, each at physics steps of 1e-4 s and 1e-3 s (the `paper` preset's default); and
//! a 10 s closed-loop levelling run (discrete LQG at 1 kHz, PID at 1 kHz) for both backends at the preset's default
//! step. The things compared are timed interleaved (round-robin, order rotated each round) and reduced to medians
//! over rounds, because the machine is shared. `benchmarks/sim.py` runs the same cases from Python and against
//! MuJoCo.
//!
//! Run with `cargo run --release -p excavator_sim --example sim_bench` (`-- --quick` for a smoke run,
//! `-- --only step rapier 100000` or `-- --only cut rapier` to run one case once, e.g. under callgrind; `--dt DT`
//! sets the physics step of an `--only` case, default the preset's; `--preset realistic` its preset).

use std::time::Instant;

use excavator_sim::config::{ArmBackend, Config};
use excavator_sim::controller::{ControllerSpec, PID_DEFAULTS};
use excavator_sim::runner::{run, run_batch_with_threads, RunOptions, RunResult};
use excavator_sim::trajectory::Reference;
use excavator_sim::Plant;

/// The physics steps at which one step is timed: the preset's old default and its default since the sampled servo.
const STEP_DTS: [f64; 2] = [1e-4, 1e-3];

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn quartiles(v: &[f64]) -> (f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
    (q(0.25), q(0.75))
}

/// The `paper` preset with the given backend, at physics step `dt` (None: the preset's default).
fn config(backend: ArmBackend, dt: Option<f64>) -> excavator_sim::Result<Config> {
    let mut cfg = Config::preset("paper")?;
    cfg.simulation.backend = backend;
    if let Some(dt) = dt {
        cfg.simulation.dt = dt;
        cfg.validate()?;
    }
    Ok(cfg)
}

fn pid() -> ControllerSpec {
    // The defaults of `excavator.sim.pid()`.
    ControllerSpec::Pid {
        gains: PID_DEFAULTS,
        models: None,
    }
}

/// Seconds per physics step over `n` steps from the levelling start pose (fresh plant state each call).
fn time_steps(plant: &mut Plant, q0: &[f64; 3], n: usize) -> excavator_sim::Result<f64> {
    plant.reset(q0, None)?;
    let t0 = Instant::now();
    plant.step(None, n)?;
    Ok(t0.elapsed().as_secs_f64() / n as f64)
}

/// The levelling reference from 4 s to 5 s (mid-pass: the tip moves at about 0.3 m/s through virgin soil 0.1 m
/// below the ground, so the soil force is fully on at every step).
fn cutting_window(cfg: &Config) -> excavator_sim::Result<Reference> {
    let full = Reference::levelling(cfg, 1e-3)?;
    let keep: Vec<usize> = (0..full.t.len())
        .filter(|&k| full.t[k] >= 4.0 - 1e-9 && full.t[k] <= 5.0 + 1e-9)
        .collect();
    Reference::new(
        keep.iter().map(|&k| full.t[k]).collect(),
        keep.iter().map(|&k| full.q[k]).collect(),
        keep.iter().map(|&k| full.qd[k]).collect(),
        keep.iter().map(|&k| full.qdd[k]).collect(),
    )
}

/// The cutting manoeuvre: the feedforward's joint commands, one per 1 ms period, over the 1 s window, from one
/// closed-loop run (with the run, to check a replay against it).
struct Cut {
    commands: Vec<[f64; 3]>,
    substeps: usize,
    q0: [f64; 3],
    run: RunResult,
}

fn cutting_commands(cfg: &Config, window: &Reference) -> excavator_sim::Result<Cut> {
    let mut ctl = ControllerSpec::Feedforward {
        period: 1e-3,
        models: None,
    }
    .build(cfg)?;
    let run = run(cfg, window, ctl.as_mut(), &RunOptions::default())?;
    Ok(Cut {
        commands: run.u.clone(),
        substeps: run.substeps,
        q0: run.q[0],
        run,
    })
}

/// Seconds per physics step while cutting, and the mean soil force x (N): the plant replays the run's commands
/// with the runner's calls (measure, set the joint command, step), the controller and the recording left out;
/// plant construction is outside the timer. The replay must end where the run ended, bit for bit.
fn time_cutting(cfg: &Config, cut: &Cut) -> excavator_sim::Result<(f64, f64)> {
    let mut plant = Plant::new(cfg, 0, false)?;
    plant.reset(&cut.q0, None)?;
    let last = cut.commands.len() - 1;
    let mut fx = plant.soil_force()[0];
    let t0 = Instant::now();
    for u in &cut.commands[..last] {
        plant.measure();
        plant.set_joint_command(u)?;
        plant.step(None, cut.substeps)?;
        fx += plant.soil_force()[0];
    }
    let s = t0.elapsed().as_secs_f64();
    assert_eq!(plant.q(), cut.run.q[last], "the replay left the run");
    Ok((
        s / (last * cut.substeps) as f64,
        fx / cut.commands.len() as f64,
    ))
}

fn time_run(
    cfg: &Config,
    reference: &Reference,
    spec: &ControllerSpec,
) -> excavator_sim::Result<f64> {
    let mut ctl = spec.build(cfg)?;
    let t0 = Instant::now();
    let r = run(cfg, reference, ctl.as_mut(), &RunOptions::default())?;
    let s = t0.elapsed().as_secs_f64();
    assert_eq!(r.len(), 10_001);
    Ok(s)
}

fn main() -> excavator_sim::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let backends = [
        ("rapier", ArmBackend::Rapier),
        ("analytic", ArmBackend::Analytic),
    ];
    let default_dt = Config::preset("paper")?.simulation.dt;

    if let Some(i) = args.iter().position(|a| a == "--only") {
        // One case, once: `--only step rapier|analytic N`, `--only cut rapier|analytic`,
        // `--only run rapier|analytic lqg|pid` or `--only batch rapier|analytic THREADS RUNS DURATION`; `--dt DT`
        // (before `--only`) sets the physics step, default the preset's. Each prints the dt it ran at.
        let dt: Option<f64> = args.iter().position(|a| a == "--dt").map(|j| {
            args.get(j + 1)
                .and_then(|s| s.parse().ok())
                .expect("--dt needs a number of seconds")
        });
        let what = args.get(i + 1).map(String::as_str).unwrap_or("step");
        let b = args.get(i + 2).map(String::as_str).unwrap_or("rapier");
        let backend = if b == "analytic" {
            ArmBackend::Analytic
        } else {
            ArmBackend::Rapier
        };
        // `--preset NAME` (before `--only`): the preset of the case, default `paper`.
        let cfg = match args.iter().position(|a| a == "--preset") {
            Some(j) => {
                let mut cfg = Config::preset(args.get(j + 1).map_or("paper", String::as_str))?;
                cfg.simulation.backend = backend;
                if let Some(dt) = dt {
                    cfg.simulation.dt = dt;
                    cfg.validate()?;
                }
                cfg
            }
            None => config(backend, dt)?,
        };
        let dt = cfg.simulation.dt;
        if what == "batch" {
            // `--only batch rapier|analytic THREADS RUNS DURATION`: run_batch on a pool of THREADS threads, discrete
            // LQG, the first DURATION s of the levelling pass; the batch's time in Rust (no conversion to Python).
            let threads: usize = args.get(i + 3).and_then(|s| s.parse().ok()).unwrap_or(1);
            let runs: u64 = args.get(i + 4).and_then(|s| s.parse().ok()).unwrap_or(1000);
            let duration: f64 = args.get(i + 5).and_then(|s| s.parse().ok()).unwrap_or(1.0);
            let full = Reference::levelling(&cfg, 1e-3)?;
            let keep: Vec<usize> = (0..full.t.len())
                .filter(|&k| full.t[k] <= duration + 1e-9)
                .collect();
            let window = Reference::new(
                keep.iter().map(|&k| full.t[k]).collect(),
                keep.iter().map(|&k| full.q[k]).collect(),
                keep.iter().map(|&k| full.qd[k]).collect(),
                keep.iter().map(|&k| full.qdd[k]).collect(),
            )?;
            let spec = ControllerSpec::PaperLqg {
                discrete: true,
                period: 1e-3,
            };
            let seeds: Vec<u64> = (0..runs).collect();
            let t0 = Instant::now();
            let out = run_batch_with_threads(
                &cfg,
                &window,
                &spec,
                &seeds,
                &RunOptions::default(),
                threads,
            )?;
            let s = t0.elapsed().as_secs_f64();
            assert!(out.iter().all(|r| r.is_ok()));
            println!(
                "batch {b}: {s:.3} s for {runs} runs of {duration} s on {threads} thread(s), dt = {dt:e} s"
            );
        } else if what == "cut" {
            let cut = cutting_commands(&cfg, &cutting_window(&cfg)?)?;
            let (s, fx) = time_cutting(&cfg, &cut)?;
            println!(
                "cut {b}: {:.3} us per step, mean soil force x {fx:.0} N, dt = {dt:e} s",
                s * 1e6
            );
        } else if what == "step" {
            let n: usize = args
                .get(i + 3)
                .and_then(|s| s.parse().ok())
                .unwrap_or(100_000);
            let mut plant = Plant::new(&cfg, 0, false)?;
            let q0 = plant.q();
            let s = time_steps(&mut plant, &q0, n)?;
            println!(
                "step {b}: {:.3} us per step over {n} steps, dt = {dt:e} s",
                s * 1e6
            );
        } else {
            let reference = Reference::levelling(&cfg, 1e-3)?;
            let spec = if args.get(i + 3).map(String::as_str) == Some("pid") {
                pid()
            } else {
                ControllerSpec::PaperLqg {
                    discrete: true,
                    period: 1e-3,
                }
            };
            let s = time_run(&cfg, &reference, &spec)?;
            println!(
                "run {b}: {s:.4} s wall, {:.0}x real time, dt = {dt:e} s",
                10.0 / s
            );
        }
        return Ok(());
    }

    // 1. One physics step of the full plant, both backends at both dts, all interleaved.
    let n = 10_000;
    let rounds = if quick { 5 } else { 41 };
    let mut plants = Vec::new();
    for dt in STEP_DTS {
        for (name, b) in backends {
            let cfg = config(b, Some(dt))?;
            let plant = Plant::new(&cfg, 0, false)?;
            let q0 = plant.q();
            if dt == STEP_DTS[0] {
                let tip = plant.tip();
                println!(
                    "{name}: start pose q = [{:.4}, {:.4}, {:.4}] rad, tip = ({:.3}, {:.3}) m, ground z = {}",
                    q0[0], q0[1], q0[2], tip[0], tip[1], cfg.soil.terrain.ground_z
                );
            }
            plants.push((name, dt, plant, q0, Vec::new()));
        }
    }
    for (_, _, plant, q0, _) in plants.iter_mut() {
        time_steps(plant, q0, n)?; // warm-up
    }
    for r in 0..rounds {
        let k = plants.len();
        for j in 0..k {
            let (_, _, plant, q0, times) = &mut plants[(r + j) % k];
            times.push(time_steps(plant, q0, n)?);
        }
    }
    for dt in STEP_DTS {
        println!(
            "\none physics step, full active plant, dt = {dt:e} s ({rounds} rounds of {n} steps, median [IQR]):"
        );
        let mut med = Vec::new();
        for (name, _, _, _, times) in plants.iter_mut().filter(|p| p.1 == dt) {
            let (a, b) = quartiles(times);
            let m = median(times);
            med.push(m);
            println!(
                "  {name:9} {:.3} us  [{:.3}, {:.3}]",
                m * 1e6,
                a * 1e6,
                b * 1e6
            );
        }
        println!("  rapier / analytic = {:.2}x", med[0] / med[1]);
    }

    // 1b. The same while cutting (soil force on at every step), both backends at both dts, all interleaved.
    let mut cut = Vec::new();
    for dt in STEP_DTS {
        for (name, b) in backends {
            let cfg = config(b, Some(dt))?;
            let commands = cutting_commands(&cfg, &cutting_window(&cfg)?)?;
            time_cutting(&cfg, &commands)?; // warm-up
            cut.push((name, dt, cfg, commands, Vec::new(), 0.0));
        }
    }
    for r in 0..rounds {
        let k = cut.len();
        for j in 0..k {
            let (_, _, cfg, commands, times, fx) = &mut cut[(r + j) % k];
            let (s, f) = time_cutting(cfg, commands)?;
            times.push(s);
            *fx = f;
        }
    }
    for dt in STEP_DTS {
        println!(
            "\none physics step while cutting, dt = {dt:e} s (levelling 4-5 s, the feedforward's 1 kHz commands replayed, \
             plant only, {rounds} rounds, median [IQR]):"
        );
        for (name, _, _, _, times, fx) in cut.iter_mut().filter(|c| c.1 == dt) {
            let (a, b) = quartiles(times);
            println!(
                "  {name:9} {:.3} us  [{:.3}, {:.3}]  (mean soil force x {:.0} N)",
                median(times) * 1e6,
                a * 1e6,
                b * 1e6,
                fx
            );
        }
    }

    // 2. A 10 s levelling run, discrete LQG and PID at 1 kHz, at the preset's physics step, both backends
    // interleaved.
    let mut cases = Vec::new();
    for (name, b) in backends {
        let cfg = config(b, None)?;
        let reference = Reference::levelling(&cfg, 1e-3)?;
        for (cname, spec) in [
            (
                "lqg-discrete",
                ControllerSpec::PaperLqg {
                    discrete: true,
                    period: 1e-3,
                },
            ),
            ("pid", pid()),
        ] {
            cases.push((
                format!("{name} {cname}"),
                cfg.clone(),
                reference.clone(),
                spec,
                Vec::new(),
            ));
        }
    }
    let rounds = if quick { 1 } else { 7 };
    for r in 0..rounds {
        let k = cases.len();
        for j in 0..k {
            let (_, cfg, reference, spec, times) = &mut cases[(r + j) % k];
            times.push(time_run(cfg, reference, spec)?);
        }
    }
    let steps = (10.0 / default_dt).round();
    println!(
        "\n10 s levelling run, 1 kHz controller, dt = {default_dt:e} s (the preset's default), one thread \
         ({rounds} rounds, median [IQR]):"
    );
    for (name, _, _, _, times) in cases.iter_mut() {
        let (a, b) = quartiles(times);
        let m = median(times);
        println!(
            "  {name:22} {:.4} s  [{:.4}, {:.4}]  {:.0}x real time  ({:.3} us per physics step incl. controller)",
            m,
            a,
            b,
            10.0 / m,
            m / steps * 1e6
        );
    }
    Ok(())
}
