//! The valve-controlled double-acting cylinders of the `realistic` preset (Merritt): the inner rod-position loop
//! sets the spool, the metering edges and the pump's flow limit set the flows, and the chamber pressures follow by
//! backward Euler.

use super::{ActuatorContext, Cylinders};
use crate::config::{Hydraulics as HydraulicsConfig, ValveParams};

/// One cylinder's state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Chambers {
    p_a: f64,
    p_b: f64,
    /// Normalised spool opening.
    spool: f64,
    /// Low-passed load pressure (p_A A_A - p_B A_B) / A_A of the pressure feedback, Pa.
    p_load_lp: f64,
}

/// The valves and cylinder chambers of all three cylinders.
#[derive(Debug, Clone)]
pub(super) struct ValveActuators {
    params: ValveParams,
    /// The pump's flow limit, m^3/s.
    pump_flow: f64,
    /// Effective bulk modulus of the oil, Pa.
    beta: f64,
    /// Flow coefficient K_v of the bore-side and the annulus-side metering edges per cylinder, m^3/(s Pa^0.5) at
    /// full spool stroke (constants of the configuration).
    edge_gains: [[f64; 2]; 3],
    chambers: [Chambers; 3],
    /// The step's constants (`StepFactors`) for the last `dt`: two exponentials per step were 5 % of a plant
    /// step, and the physics step changes only between runs.
    factors: Option<StepFactors>,
}

/// The per-step factors of the spool and the pressure feedback's low-pass at one physics step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepFactors {
    dt: f64,
    /// 1 - exp(-dt / pressure_feedback_tau).
    lowpass: f64,
    /// exp(-dt / spool_time_constant), 0 for an ideal spool.
    spool_decay: f64,
}

impl ValveActuators {
    pub(super) fn new(v: &ValveParams, h: &HydraulicsConfig, cyl: &Cylinders) -> Self {
        let edge_gains = [0, 1, 2].map(|i| {
            let g = cyl.geom[i];
            let k = v.valve_flow_nominal[i] / v.valve_dp_nominal.sqrt();
            let k_b = if v.area_matched_edges {
                k * g.area_b / g.area_a
            } else {
                k
            };
            [k, k_b]
        });
        ValveActuators {
            params: v.clone(),
            pump_flow: h.pump_flow,
            beta: h.bulk_modulus,
            edge_gains,
            chambers: [Chambers {
                p_a: h.tank_pressure,
                p_b: h.tank_pressure,
                spool: 0.0,
                p_load_lp: 0.0,
            }; 3],
            factors: None,
        }
    }

    /// Closed valves, the chambers at the pressures that hold the rod forces `f` (N).
    pub(super) fn reset_hold(&mut self, cyl: &Cylinders, f: &[f64; 3]) {
        for i in 0..3 {
            let (p_a, p_b) = cyl.hold_pressures(i, f[i]);
            let g = cyl.geom[i];
            self.chambers[i] = Chambers {
                p_a,
                p_b,
                spool: 0.0,
                p_load_lp: (p_a * g.area_a - p_b * g.area_b) / g.area_a,
            };
        }
    }

    pub(super) fn pressures(&self) -> [f64; 6] {
        let mut p = [0.0; 6];
        for i in 0..3 {
            p[2 * i] = self.chambers[i].p_a;
            p[2 * i + 1] = self.chambers[i].p_b;
        }
        p
    }

    pub(super) fn spool(&self) -> [f64; 3] {
        self.chambers.map(|c| c.spool)
    }

    /// Advance spools and chamber pressures by `dt` and return the rod forces for this step (N).
    pub(super) fn step(&mut self, cyl: &Cylinders, dt: f64, ctx: &ActuatorContext) -> [f64; 3] {
        let v = &self.params;
        let ps = cyl.relief;
        let pt = cyl.tank;
        // Spool positions from the inner rod-position loop.
        let mut x = [0.0; 3];
        let factors = match self.factors {
            Some(f) if f.dt == dt => f,
            _ => {
                let f = StepFactors {
                    dt,
                    lowpass: 1.0 - (-dt / v.pressure_feedback_tau).exp(),
                    spool_decay: if v.spool_time_constant > 0.0 {
                        (-dt / v.spool_time_constant).exp()
                    } else {
                        0.0
                    },
                };
                self.factors = Some(f);
                f
            }
        };
        let (lp, spool_decay) = (factors.lowpass, factors.spool_decay);
        for i in 0..3 {
            let g = cyl.geom[i];
            let ch = &mut self.chambers[i];
            let p_load = (ch.p_a * g.area_a - ch.p_b * g.area_b) / g.area_a;
            ch.p_load_lp += lp * (p_load - ch.p_load_lp);
            let cmd = (v.kp[i] * (ctx.y_des[i] - ctx.y[i])
                - v.velocity_feedback[i] * ctx.y_dot[i]
                - v.pressure_feedback[i] * (p_load - ch.p_load_lp))
                .clamp(-1.0, 1.0);
            // Exact first-order update of the spool: stable at any step (an ideal spool has decay 0).
            ch.spool = cmd + (ch.spool - cmd) * spool_decay;
            x[i] = ch.spool;
        }
        // Pump flow limit: the supply edges share the pump's flow; if they would draw more (at the present
        // pressures), every supply edge is throttled by the same factor.
        let mut demand = 0.0;
        for i in 0..3 {
            let ch = self.chambers[i];
            let [k_a, k_b] = self.edge_gains[i];
            let (k_in, p_in) = if x[i] >= 0.0 {
                (k_a, ch.p_a)
            } else {
                (k_b, ch.p_b)
            };
            demand += k_in * x[i].abs() * orifice(ps - p_in, v.laminar_dp).max(0.0);
        }
        let share = if demand > self.pump_flow {
            self.pump_flow / demand
        } else {
            1.0
        };
        let mut f = [0.0; 3];
        for i in 0..3 {
            let g = cyl.geom[i];
            let ch = self.chambers[i];
            let stroke = ctx.y[i].clamp(g.y_min, g.y_max);
            let v_a = v.dead_volume[i] + g.area_a * (stroke - g.y_min);
            let v_b = v.dead_volume[i] + g.area_b * (g.y_max - stroke);
            let yd = ctx.y_dot[i];
            let xi = x[i];
            let [k_a, k_b] = self.edge_gains[i].map(|k| k * xi.abs());
            // Metering: x > 0 connects A to supply and B to tank; x < 0 the reverse. Each chamber sees one
            // edge, with flow k orifice(p_port - p) into it (orifice is odd, so a tank edge drains it).
            let ((ka, port_a), (kb, port_b)) = if xi >= 0.0 {
                ((k_a * share, ps), (k_b, pt))
            } else {
                ((k_a, pt), (k_b * share, ps))
            };
            let lam = v.laminar_dp;
            let leak = v.leakage;
            let (pa_old, pb_old) = (ch.p_a, ch.p_b);
            // Chamber A: dp/dt = beta/V (Q_in(p) - A ydot - leak (p - p_B)); backward Euler in p_A.
            let qa = |p: f64| {
                let (o, slope) = orifice_and_slope(port_a - p, lam);
                (
                    ka * o - g.area_a * yd - leak * (p - pb_old),
                    -ka * slope - leak,
                )
            };
            let p_a = implicit_pressure(pa_old, dt * self.beta / v_a, qa, cyl.relief);
            let qb = |p: f64| {
                let (o, slope) = orifice_and_slope(port_b - p, lam);
                (
                    kb * o + g.area_b * yd - leak * (p - pa_old),
                    -kb * slope - leak,
                )
            };
            let p_b = implicit_pressure(pb_old, dt * self.beta / v_b, qb, cyl.relief);
            let ch = &mut self.chambers[i];
            ch.p_a = p_a;
            ch.p_b = p_b;
            let friction = v.coulomb_friction[i] * (yd / 0.01).tanh() + v.viscous_friction[i] * yd;
            f[i] = p_a * g.area_a - p_b * g.area_b - friction;
        }
        f
    }
}

/// Orifice flow per unit K x, sign(dp) sqrt(|dp|) made laminar (linear) for |dp| below `lam` so that it is
/// smooth and strictly increasing through dp = 0, and its derivative in dp; one square root serves both.
#[inline]
fn orifice_and_slope(dp: f64, lam: f64) -> (f64, f64) {
    let s = dp.abs() + lam;
    let root = s.sqrt();
    (dp / root, (s - 0.5 * dp.abs()) / (s * root))
}

/// The orifice flow alone (`orifice_and_slope`).
#[inline]
fn orifice(dp: f64, lam: f64) -> f64 {
    dp / (dp.abs() + lam).sqrt()
}

/// Backward-Euler chamber update: find p with p - p_old - c q(p) = 0, where `q` gives the flow q(p) and its
/// derivative, q is decreasing in p (so the residual is increasing, with slope at least 1, and the root unique).
/// The port relief valve caps p at `relief`; cavitation floors it at 0. Newton starts at p_old, whose residual's
/// sign says which end of [0, relief] could hold the root, so only that end is tested (the other's residual has
/// the same sign as p_old's), and p_old's evaluation is the first iterate's.
fn implicit_pressure(p_old: f64, c: f64, q: impl Fn(f64) -> (f64, f64), relief: f64) -> f64 {
    let r = |p: f64| {
        let (flow, slope) = q(p);
        (p - p_old - c * flow, 1.0 - c * slope)
    };
    let (mut lo, mut hi) = (0.0, relief);
    let mut p = p_old.clamp(lo, hi);
    let (mut res, mut slope) = r(p);
    if res <= 0.0 && r(hi).0 <= 0.0 {
        return hi; // the relief valve opens and takes the excess flow
    }
    if res >= 0.0 && r(lo).0 >= 0.0 {
        return lo;
    }
    for _ in 0..60 {
        if res.abs() <= 1e-9 * relief {
            return p;
        }
        if res > 0.0 {
            hi = p;
        } else {
            lo = p;
        }
        let next = p - res / slope;
        p = if next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo < 1e-6 {
            break;
        }
        (res, slope) = r(p);
    }
    p
}
