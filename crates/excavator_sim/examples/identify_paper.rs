//! Identification-like check of the `paper` preset: a 0.01 rad step of each joint's desired angle (the others
//! held) from the levelling start pose, and a least-squares fit of 1/(m s^2 + b s + 1) to the response, to compare
//! with the paper's Table 1. `cargo run --release -p excavator_sim --example identify_paper`.

use excavator_sim::config::{Config, SoilModel};
use excavator_sim::Plant;

/// Step response of 1/(m s^2 + b s + 1) written as omega, zeta, sampled every dt (RK4 with 10 sub-steps).
fn model_step(w: f64, z: f64, dt: f64, n: usize) -> Vec<f64> {
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let h = dt / 10.0;
    let f = |x: f64, v: f64| (v, w * w * (1.0 - x) - 2.0 * z * w * v);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        for _ in 0..10 {
            let k1 = f(x, v);
            let k2 = f(x + 0.5 * h * k1.0, v + 0.5 * h * k1.1);
            let k3 = f(x + 0.5 * h * k2.0, v + 0.5 * h * k2.1);
            let k4 = f(x + h * k3.0, v + h * k3.1);
            x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        out.push(x);
    }
    out
}

fn main() -> excavator_sim::Result<()> {
    let mut cfg = Config::preset("paper")?;
    cfg.noise.enabled = false;
    cfg.soil.model = SoilModel::None;
    let table1 = cfg
        .paper
        .clone()
        .map(|p| [p.table1.boom, p.table1.stick, p.table1.bucket]);
    for j in 0..3 {
        let mut plant = Plant::new(&cfg, 0, false)?;
        let q0 = plant.q();
        let mut qd = q0;
        qd[j] += 0.01;
        plant.set_joint_command(&qd)?;
        let n = 1500;
        let mut y = Vec::with_capacity(n);
        for _ in 0..n {
            plant.step(None, 1)?;
            y.push((plant.q()[j] - q0[j]) / 0.01);
        }
        let dt = plant.dt();
        let sse = |w: f64, z: f64| -> f64 {
            model_step(w, z, dt, n)
                .iter()
                .zip(&y)
                .map(|(a, b)| (a - b) * (a - b))
                .sum()
        };
        // Coarse grid, then shrinking local grids.
        let (mut bw, mut bz, mut best) = (100.0, 1.0, f64::INFINITY);
        let (mut sw, mut sz) = (20.0, 0.3);
        for _ in 0..12 {
            let (cw, cz) = (bw, bz);
            for a in -5..=5 {
                for b in -5..=5 {
                    let w = cw + sw * a as f64 / 5.0;
                    let z = cz + sz * b as f64 / 5.0;
                    if w <= 0.0 || z <= 0.0 {
                        continue;
                    }
                    let e = sse(w, z);
                    if e < best {
                        best = e;
                        bw = w;
                        bz = z;
                    }
                }
            }
            sw *= 0.4;
            sz *= 0.4;
        }
        let mean = y.iter().sum::<f64>() / n as f64;
        let var: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
        let fit = 100.0 * (1.0 - (best / var).sqrt());
        let (m, b) = (1.0 / (bw * bw), 2.0 * bz / bw);
        let t1 = table1
            .map(|t| (t[j].m, t[j].b))
            .unwrap_or((f64::NAN, f64::NAN));
        println!(
            "joint {}: omega_n {bw:.2} rad/s, zeta {bz:.4}  ->  m = {m:.4e}, b = {b:.6} (Table 1: m = {:.4e}, b = {:.6}), fit {fit:.2} %",
            j + 1,
            t1.0,
            t1.1
        );
    }
    Ok(())
}
