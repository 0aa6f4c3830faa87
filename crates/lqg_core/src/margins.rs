//! Stability margins of a single-loop discrete system `L(z) = C (z I - A)^-1 B` sampled at `dt`, closed as `1 + L`:
//! gain margin (the factor on |L| at the phase crossover that reaches -1), phase margin (180 deg plus the phase at
//! the gain crossover) and delay margin (the extra continuous delay the loop tolerates: the phase margin divided by
//! the crossover frequency, the smallest over all gain crossovers). The frequency response is evaluated on a
//! logarithmic grid up to the Nyquist frequency and each crossing refined by bisection.

use nalgebra::{Complex, DMatrix};

use crate::error::{LqgError, Result};
use crate::validate;

/// Grid points per decade of the frequency response and the lowest frequency as a fraction of Nyquist.
const PER_DECADE: usize = 400;
const LOWEST: f64 = 1e-5;
const BISECTIONS: usize = 60;

/// Margins of a loop; `inf` when the loop never crosses (no phase crossover: infinite gain margin; |L| < 1 at every
/// frequency: infinite phase and delay margins); NaN phase and delay margins when |L| > 1 up to the Nyquist
/// frequency (no gain crossover to measure them at).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// Gain margin as a factor (> 1 is stable margin), its phase-crossover frequency (rad/s).
    pub gain_margin: f64,
    pub phase_crossover: f64,
    /// Phase margin (deg) at the gain crossover (rad/s) with the smallest delay margin.
    pub phase_margin_deg: f64,
    pub gain_crossover: f64,
    /// Delay margin (s).
    pub delay_margin: f64,
}

/// L(e^{j w dt}) of a SISO discrete state space.
pub fn frequency_response(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    dt: f64,
    w: f64,
) -> Result<Complex<f64>> {
    let n = a.nrows();
    let z = Complex::from_polar(1.0, w * dt);
    let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        let d = if i == j { z } else { Complex::new(0.0, 0.0) };
        d - Complex::new(a[(i, j)], 0.0)
    });
    let rhs = b.map(|v| Complex::new(v, 0.0));
    let x = m
        .lu()
        .solve(&rhs)
        .ok_or(LqgError::Singular { name: "z I - A" })?;
    let cx = c.map(|v| Complex::new(v, 0.0)) * x;
    Ok(cx[(0, 0)])
}

fn unwrap(phases: &mut [f64]) {
    for k in 1..phases.len() {
        while phases[k] - phases[k - 1] > std::f64::consts::PI {
            phases[k] -= 2.0 * std::f64::consts::PI;
        }
        while phases[k] - phases[k - 1] < -std::f64::consts::PI {
            phases[k] += 2.0 * std::f64::consts::PI;
        }
    }
}

/// The margins of `L(z) = C (z I - A)^-1 B` (single input, single output) at sample period `dt`.
pub fn loop_margins(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    dt: f64,
) -> Result<Margins> {
    let n = validate::square("A", a)?;
    validate::shape("B", b, n, 1)?;
    validate::shape("C", c, 1, n)?;
    validate::positive_scalar("dt", dt)?;
    let nyquist = std::f64::consts::PI / dt;
    let decades = -LOWEST.log10();
    let points = (decades * PER_DECADE as f64) as usize + 1;
    let grid: Vec<f64> = (0..points)
        .map(|k| nyquist * 10f64.powf(-decades * (1.0 - k as f64 / (points - 1) as f64)))
        .map(|w| w.min(nyquist * (1.0 - 1e-12)))
        .collect();
    let response: Vec<Complex<f64>> = grid
        .iter()
        .map(|&w| frequency_response(a, b, c, dt, w))
        .collect::<Result<_>>()?;
    let magnitude: Vec<f64> = response.iter().map(|l| l.norm().ln()).collect();
    let mut phase: Vec<f64> = response.iter().map(|l| l.arg()).collect();
    unwrap(&mut phase);
    let value = |w: f64, target_phase: Option<f64>| -> Result<f64> {
        let l = frequency_response(a, b, c, dt, w)?;
        Ok(match target_phase {
            None => l.norm().ln(),
            Some(reference) => {
                // The phase continued from the grid's unwrapped value nearby.
                let mut p = l.arg();
                while p - reference > std::f64::consts::PI {
                    p -= 2.0 * std::f64::consts::PI;
                }
                while p - reference < -std::f64::consts::PI {
                    p += 2.0 * std::f64::consts::PI;
                }
                p
            }
        })
    };
    let refine = |lo: f64, hi: f64, f: &dyn Fn(f64) -> Result<f64>| -> Result<f64> {
        let (mut lo, mut hi) = (lo, hi);
        let f_lo = f(lo)?;
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if (f(mid)? > 0.0) == (f_lo > 0.0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(0.5 * (lo + hi))
    };
    let mut out = Margins {
        gain_margin: f64::INFINITY,
        phase_crossover: f64::NAN,
        phase_margin_deg: f64::INFINITY,
        gain_crossover: f64::NAN,
        delay_margin: f64::INFINITY,
    };
    let pi = std::f64::consts::PI;
    for k in 1..points {
        // Gain crossovers: |L| = 1.
        if (magnitude[k - 1] > 0.0) != (magnitude[k] > 0.0) {
            let w = refine(grid[k - 1], grid[k], &|w| value(w, None))?;
            let p = value(w, Some(phase[k]))?;
            // Phase margin: distance of the phase above -180 deg (modulo a turn).
            let pm = (p + pi).rem_euclid(2.0 * pi);
            let pm = if pm > pi { pm - 2.0 * pi } else { pm };
            let dm = if pm >= 0.0 { pm / w } else { 0.0 };
            if dm < out.delay_margin || out.gain_crossover.is_nan() {
                out.delay_margin = dm;
                out.phase_margin_deg = pm.to_degrees();
                out.gain_crossover = w;
            }
        }
        // Phase crossovers: phase = -180 deg (mod 360).
        let turns = |p: f64| ((p + pi) / (2.0 * pi)).floor();
        if turns(phase[k - 1]) != turns(phase[k]) {
            let boundary = turns(phase[k]).max(turns(phase[k - 1])) * 2.0 * pi - pi;
            let w = refine(grid[k - 1], grid[k], &|w| {
                Ok(value(w, Some(phase[k]))? - boundary)
            })?;
            let gm = 1.0 / frequency_response(a, b, c, dt, w)?.norm();
            if gm < out.gain_margin {
                out.gain_margin = gm;
                out.phase_crossover = w;
            }
        }
    }
    if out.gain_crossover.is_nan() && magnitude[points - 1] > 0.0 {
        // |L| > 1 up to Nyquist: no gain crossover, and no finite delay the loop is sure to tolerate.
        out.phase_margin_deg = f64::NAN;
        out.delay_margin = f64::NAN;
    }
    Ok(out)
}
