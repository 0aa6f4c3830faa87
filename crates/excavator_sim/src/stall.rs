//! Owns the verdict that a finished run stalled: the machine did not have the force to follow its reference. A run
//! stalls at `t` if over the window `[t, t + STALL_WINDOW]` both hold at every controller sample and over the
//! whole window:
//!
//! 1. a cylinder is at its force limit: one of its chambers is at `FORCE_LIMIT` of the relief pressure or more.
//!    The valves' supply is the relief pressure, so such a chamber has (within 2 %) all the pressure the machine
//!    can give it;
//! 2. the tooth tip advances along the reference's path by less than `PROGRESS` of the reference tip's advance
//!    over the window (and the reference does advance).
//!
//! The path's direction is the reference tip's, from its first sample to its last. The verdict names the earliest
//! such `t` and the cylinders at their force limit over that window. It reads the recorded series only, so it
//! applies to any run of any controller; a stalled run's metrics are those of a machine that could not do the pass
//! (the soil model's velocity smoothing lets a held bucket creep), not of its controller.

use std::fmt;

use crate::config::Config;
use crate::runner::RunResult;

/// s: the shortest stop that counts: 50 samples of a 100 Hz controller, several times the slowest closed-loop
/// time constant of the rod loops (17-29 rad/s) and of the joint loops.
pub const STALL_WINDOW: f64 = 0.5;
/// Fraction of the relief pressure at which a chamber counts as at the cylinder's force limit.
pub const FORCE_LIMIT: f64 = 0.98;
/// The tip advances by less than this fraction of the reference's advance over the window.
pub const PROGRESS: f64 = 0.25;

const CYLINDERS: [&str; 3] = ["boom", "stick", "bucket"];

/// Where and when a run stalled.
#[derive(Debug, Clone, PartialEq)]
pub struct Stall {
    /// Start of the first stalled window, s.
    pub t: f64,
    /// Length of the window, s.
    pub window: f64,
    /// The cylinders at their force limit over the whole window (names).
    pub cylinders: Vec<&'static str>,
    /// The tooth tip's and the reference tip's advance along the path over the window, m.
    pub advance: f64,
    pub reference_advance: f64,
    /// The relief pressure, Pa.
    pub relief: f64,
}

impl fmt::Display for Stall {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names = self.cylinders.join(" and ");
        let plural = if self.cylinders.len() > 1 { "s" } else { "" };
        write!(
            f,
            "stalled at t = {:.2} s: the {names} cylinder{plural} at the force limit (a chamber at >= {:.0} % of \
             the {:.1} MPa relief pressure) from {:.2} to {:.2} s, while the tooth tip advanced {:.1} mm along \
             the path against the reference's {:.1} mm",
            self.t,
            100.0 * FORCE_LIMIT,
            self.relief * 1e-6,
            self.t,
            self.t + self.window,
            1e3 * self.advance,
            1e3 * self.reference_advance,
        )
    }
}

/// The earliest stall of `run` on the machine of `cfg`, if any.
pub fn detect(cfg: &Config, run: &RunResult) -> Option<Stall> {
    let n = run.len();
    if n < 2 {
        return None;
    }
    let period = run.t[1] - run.t[0];
    let w = (STALL_WINDOW / period).round().max(1.0) as usize;
    if n <= w {
        return None;
    }
    let (first, last) = (run.tip_desired[0], run.tip_desired[n - 1]);
    let d = [last[0] - first[0], last[1] - first[1]];
    let length = d[0].hypot(d[1]);
    if length == 0.0 || !length.is_finite() {
        return None;
    }
    let d = [d[0] / length, d[1] / length];
    let along = |p: [f64; 2]| d[0] * p[0] + d[1] * p[1];
    let relief = cfg.hydraulics.relief_pressure;
    let limited: Vec<[bool; 3]> = run
        .pressures
        .iter()
        .map(|p| [0, 1, 2].map(|i| p[2 * i].max(p[2 * i + 1]) >= FORCE_LIMIT * relief))
        .collect();
    // Samples since each cylinder last left its force limit, so that "limited over the whole window" is O(1).
    let mut run_length = [0usize; 3];
    let mut held: Vec<[usize; 3]> = Vec::with_capacity(n);
    for l in &limited {
        for i in 0..3 {
            run_length[i] = if l[i] { run_length[i] + 1 } else { 0 };
        }
        held.push(run_length);
    }
    for k in 0..n - w {
        let end = k + w;
        let at_limit: Vec<&'static str> = (0..3)
            .filter(|&i| held[end][i] > w)
            .map(|i| CYLINDERS[i])
            .collect();
        if at_limit.is_empty() {
            continue;
        }
        let advance = along(run.tip[end]) - along(run.tip[k]);
        let reference_advance = along(run.tip_desired[end]) - along(run.tip_desired[k]);
        if reference_advance > 0.0 && advance < PROGRESS * reference_advance {
            return Some(Stall {
                t: run.t[k],
                window: run.t[end] - run.t[k],
                cylinders: at_limit,
                advance,
                reference_advance,
                relief,
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 s run at 100 Hz along -x at 0.2 m/s; the tip follows until `stop`, then stands still; the stick's
    /// chamber A is at `p_stick` from `limit_from`.
    fn synthetic(stop: f64, limit_from: f64, p_stick: f64) -> RunResult {
        let mut r = RunResult::default();
        for k in 0..=200 {
            let t = k as f64 * 0.01;
            let x = 4.0 - 0.2 * t;
            r.t.push(t);
            r.tip_desired.push([x, -1.2]);
            r.tip.push([4.0 - 0.2 * t.min(stop), -1.2]);
            let mut p = [10e6, 1e6, 10e6, 1e6, 10e6, 1e6];
            if t >= limit_from {
                p[2] = p_stick;
            }
            r.pressures.push(p);
        }
        r
    }

    fn cfg() -> Config {
        Config::preset("realistic").unwrap()
    }

    #[test]
    fn a_tip_held_at_the_force_limit_stalls_at_the_start_of_the_window() {
        let relief = cfg().hydraulics.relief_pressure;
        let s = detect(&cfg(), &synthetic(0.8, 0.8, relief)).expect("stalled");
        assert!((s.t - 0.8).abs() < 1e-9, "{s:?}");
        assert_eq!(s.cylinders, vec!["stick"]);
        assert!(s.advance.abs() < 1e-12 && (s.reference_advance - 0.1).abs() < 1e-9);
        let text = s.to_string();
        assert!(
            text.contains("t = 0.80 s") && text.contains("stick cylinder"),
            "{text}"
        );
    }

    #[test]
    fn a_stop_without_the_force_limit_or_the_force_limit_while_moving_is_no_stall() {
        let relief = cfg().hydraulics.relief_pressure;
        // Stopped, but the stick's pressure is 97 % of the relief pressure: the machine had force to spare.
        assert_eq!(detect(&cfg(), &synthetic(0.8, 0.8, 0.97 * relief)), None);
        // At the force limit, but the tip keeps up.
        assert_eq!(detect(&cfg(), &synthetic(5.0, 0.0, relief)), None);
        // At the force limit and stopped for less than the window.
        assert_eq!(detect(&cfg(), &synthetic(1.6, 1.6, relief)), None);
    }
}
