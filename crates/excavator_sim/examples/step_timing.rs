//! Timing of one full plant step (arm + actuators + soil + noise) for each preset and backend, of a 10 s closed-loop
//! levelling run, and of a seeded batch on 1 and 2 threads. Run with `cargo run --release -p excavator_sim
//! --example step_timing`.

use std::time::Instant;

use excavator_sim::config::{ArmBackend, Config, SoilModel};
use excavator_sim::controller::{ControllerSpec, Reference};
use excavator_sim::runner::{run, run_batch_with_threads, RunOptions};
use excavator_sim::Plant;

fn main() -> excavator_sim::Result<()> {
    for preset in ["paper", "realistic"] {
        for backend in [ArmBackend::Analytic, ArmBackend::Rapier] {
            let mut cfg = Config::preset(preset)?;
            cfg.simulation.backend = backend;
            let mut plant = Plant::new(&cfg, 1, false)?;
            // Drive the tip through the soil so the soil model is active: command the levelling start pose held.
            let n = 100_000;
            let t0 = Instant::now();
            plant.step(None, n)?;
            let us = t0.elapsed().as_secs_f64() / n as f64 * 1e6;
            println!(
                "{preset:9} {backend:?}: {us:.3} us per physics step (dt = {} s)",
                cfg.simulation.dt
            );
        }
    }
    for model in [SoilModel::Swept, SoilModel::Fee] {
        let mut cfg = Config::preset("paper")?;
        cfg.soil.model = model;
        let reference = Reference::levelling(&cfg, 1e-3)?;
        let mut ctl = ControllerSpec::PaperLqg {
            discrete: true,
            period: 1e-3,
        }
        .build(&cfg)?;
        let t0 = Instant::now();
        run(&cfg, &reference, ctl.as_mut(), &RunOptions::default())?;
        println!(
            "10 s levelling with soil model {model:?}: {:.3} s wall",
            t0.elapsed().as_secs_f64()
        );
    }
    let cfg = Config::preset("paper")?;
    let reference = Reference::levelling(&cfg, 1e-3)?;
    for backend in [ArmBackend::Analytic, ArmBackend::Rapier] {
        let mut c = cfg.clone();
        c.simulation.backend = backend;
        let spec = ControllerSpec::PaperLqg {
            discrete: true,
            period: 1e-3,
        };
        let mut ctl = spec.build(&c)?;
        let t0 = Instant::now();
        let r = run(&c, &reference, ctl.as_mut(), &RunOptions::default())?;
        let s = t0.elapsed().as_secs_f64();
        println!("10 s levelling, discrete LQG at 1 kHz, {backend:?}: {s:.3} s wall, {:.0}x real time, {} samples", 10.0 / s, r.len());
    }
    let spec = ControllerSpec::PaperLqg {
        discrete: true,
        period: 1e-3,
    };
    let seeds: Vec<u64> = (0..16).collect();
    let mut times = Vec::new();
    for threads in [1, 2] {
        let t0 = Instant::now();
        let out = run_batch_with_threads(
            &cfg,
            &reference,
            &spec,
            &seeds,
            &RunOptions::default(),
            threads,
        )?;
        let s = t0.elapsed().as_secs_f64();
        assert!(out.iter().all(|r| r.is_ok()));
        println!(
            "batch of {} runs on {threads} thread(s): {s:.3} s",
            seeds.len()
        );
        times.push(s);
    }
    println!("speed-up 2 threads / 1 thread: {:.2}x", times[0] / times[1]);
    Ok(())
}
