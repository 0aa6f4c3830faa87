//! `cargo run -p lqg_core --example run_controller -- controller.json [measurements.csv]`
//!
//! Loads a controller file written by `excavator design --out` and runs its discrete LQG step by
//! step. The measured angles come from a CSV (a header, then one row of the joints' angles in
//! rad per sample) or, without one, the controller is run against its own model, starting
//! 1 mrad off the operating point, for one second. Prints `k,u_1,...` per sample. The reference
//! is the operating point held, so the output shows the regulator returning the joints to it.
//! The step itself allocates nothing: every buffer is made once, before the loop.

use std::error::Error;
use std::fs;

use lqg_core::controller_file::ControllerFile;
use nalgebra::{DMatrix, DVector};

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: run_controller controller.json [measurements.csv]")?;
    let file = ControllerFile::from_json(&fs::read_to_string(&path)?)?;
    let mut controller = file.discrete_controller()?;
    let p = file.joints.len();
    let n = 2 * p;
    let mut x_ref = vec![0.0; n];
    for (i, y) in file.operating_point.y.iter().enumerate() {
        x_ref[2 * i] = *y;
    }
    let mut u = vec![0.0; p];
    let mut y = vec![0.0; p];
    println!(
        "k,{}",
        file.joints
            .iter()
            .map(|j| format!("{j}_cmd"))
            .collect::<Vec<_>>()
            .join(",")
    );
    if let Some(csv) = args.next() {
        let text = fs::read_to_string(&csv)?;
        for (k, line) in text.lines().skip(1).enumerate() {
            for (slot, cell) in y.iter_mut().zip(line.split(',')) {
                *slot = cell.trim().parse()?;
            }
            controller.step(&y, &x_ref, &x_ref, &mut u);
            print_row(k, &u);
        }
        return Ok(());
    }
    // The model as the plant: x_plant in deviations, driven by the controller's command.
    let ad = DMatrix::from_fn(n, n, |i, j| file.discrete.ad[i][j]);
    let bd = DMatrix::from_fn(n, p, |i, j| file.discrete.bd[i][j]);
    let mut x = DVector::<f64>::zeros(n);
    for i in 0..p {
        x[2 * i] = 1e-3;
    }
    let mut next = DVector::<f64>::zeros(n);
    let mut du = DVector::<f64>::zeros(p);
    let steps = file.rate_hz.round() as usize;
    for k in 0..steps {
        for i in 0..p {
            y[i] = file.operating_point.y[i] + x[2 * i];
        }
        controller.step(&y, &x_ref, &x_ref, &mut u);
        for i in 0..p {
            du[i] = u[i] - file.operating_point.u[i];
        }
        next.gemv(1.0, &ad, &x, 0.0);
        next.gemv(1.0, &bd, &du, 1.0);
        x.copy_from(&next);
        print_row(k, &u);
    }
    Ok(())
}

fn print_row(k: usize, u: &[f64]) {
    let cells: Vec<String> = u.iter().map(|v| format!("{v:.17e}")).collect();
    println!("{k},{}", cells.join(","));
}
