//! Owns the actuators: the three cylinders as force elements along their pin lines, driven from desired rod lengths.
//! Two models (chosen by `hydraulics.model`):
//! - `servo` (preset `paper`): an idealised stiff, well-damped rod-length servo. Real hydraulics of this machine
//!   cannot reach the paper's 94-100 rad/s (docs/reference/soil-and-hydraulics.md), so, as a motion-driven joint in Simscape, the
//!   rod force is the inverse-dynamics force that makes each joint follow omega^2 / (s^2 + 2 zeta omega s +
//!   omega^2) from its desired angle (the desired rod length mapped through the exact cylinder kinematics), limited
//!   to what the bore and relief pressure allow. That is the paper's Table 1 with c = 1.
//! - `valve` (preset `realistic`): valve-controlled double-acting cylinders (Merritt): orifice flows, chamber
//!   pressures with the bulk modulus, port relief valves, the pump's flow limit, Coulomb and viscous friction, and
//!   the inner rod-position loop x_v = kp (y_d - y) - kv dy/dt - kpf highpass(p_L), saturated at the spool stroke,
//!   through a first-order spool. The pressures are stiff, so each chamber is updated by backward Euler (a
//!   monotone scalar equation solved by safeguarded Newton), which is stable at any step. A hold starts at the
//!   valve's null pressures (`hold_pressures`).
//!
//! The rod force F of a cylinder acts equal and opposite on its two pins; the plant maps it to the joint torque
//! F dL/dtheta by virtual work (through the four-bar for the bucket).

use crate::config::{Config, HydraulicsModel, ServoParams, ValveParams};
use crate::error::{Result, SimError};

/// Areas and stroke of one cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderGeom {
    /// Piston (bore-side) area, m^2.
    pub area_a: f64,
    /// Annulus (rod-side) area, m^2.
    pub area_b: f64,
    /// Pin-to-pin length at full retraction / extension, m.
    pub y_min: f64,
    pub y_max: f64,
}

/// What the mechanics tells the actuators each step (joint space, per joint).
#[derive(Debug, Clone, Copy)]
pub struct ActuatorContext<'a> {
    pub q: &'a [f64; 3],
    pub qd: &'a [f64; 3],
    /// Desired joint angles matching the desired rod lengths.
    pub q_des: &'a [f64; 3],
    /// Mass matrix, velocity-product and gravity forces of the arm.
    pub mass: &'a [[f64; 3]; 3],
    pub coriolis: &'a [f64; 3],
    pub gravity: &'a [f64; 3],
    /// dL_i/dtheta_i, m/rad.
    pub moment_arms: &'a [f64; 3],
    /// Current and desired rod lengths, rod speeds.
    pub y: &'a [f64; 3],
    pub y_des: &'a [f64; 3],
    pub y_dot: &'a [f64; 3],
    /// External joint torques (soil), N m, of the previous step.
    pub external: &'a [f64; 3],
}

/// The valve model's per-cylinder state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Chambers {
    p_a: f64,
    p_b: f64,
    spool: f64,
    /// Low-passed load pressure (p_A A_A - p_B A_B) / A_A of the pressure feedback, Pa.
    p_load_lp: f64,
}

/// The actuators of all three cylinders.
#[derive(Debug, Clone)]
pub struct Hydraulics {
    pub geom: [CylinderGeom; 3],
    relief: f64,
    tank: f64,
    pump_flow: f64,
    beta: f64,
    model: HydraulicsModel,
    servo: Option<ServoParams>,
    valve: Option<ValveParams>,
    /// Valve model: flow coefficient K_v of the bore-side and the annulus-side metering edges per cylinder,
    /// m^3/(s Pa^0.5) at full spool stroke (constants of the configuration).
    edge_gains: [[f64; 2]; 3],
    chambers: [Chambers; 3],
    /// Last rod forces, N.
    force: [f64; 3],
    /// Last spool openings (valve model), normalised.
    spool: [f64; 3],
    /// The servo's estimate of the external joint torques, N m.
    load_estimate: [f64; 3],
    /// The sampled servo of each joint and the step it was computed for.
    servo_gains: Option<(f64, [SampledServo; 3])>,
    /// Desired joint angles of the previous step (the sampled servo's zero), rad.
    servo_prev_des: Option<[f64; 3]>,
}

/// The joint servo sampled at the arm's step: a = k_p (alpha q_des + (1 - alpha) q_des_prev - q) - k_d qd, with
/// q_des_prev the desired angle of the previous step, integrated by the arm's semi-implicit Euler step dt
/// (qd' = qd + dt a, q' = q + dt qd'). The sampled loop's transfer function from q_des to q is
/// dt^2 k_p (alpha z + 1 - alpha) / (z^2 - (2 - dt k_d - dt^2 k_p) z + (1 - dt k_d)); (k_p, k_d, alpha) make it
/// the exact zero-order-hold discretisation of omega^2 / (s^2 + 2 zeta omega s + omega^2) (poles exp(s dt), and
/// the ZOH zero), so the joint's response to its desired angle has Table 1's dynamics at the samples whatever the
/// step. The continuous gains omega^2 and 2 zeta omega applied explicitly would not: the identified natural
/// frequency comes out 9 % high at a 1 ms step. All three tend to (omega^2, 2 zeta omega, 1/2) as dt -> 0.
/// Exact with `simulation.joint_damping` = 0 (the paper preset): the inverse dynamics cancel the mass matrix,
/// Coriolis and gravity terms but not a joint damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledServo {
    pub k_p: f64,
    pub k_d: f64,
    pub alpha: f64,
}

impl SampledServo {
    pub fn new(omega: f64, zeta: f64, dt: f64) -> Self {
        let sigma = zeta * omega;
        let decay = (-sigma * dt).exp();
        // omega_s: the damped (zeta < 1) or overdamped (zeta > 1) frequency. sum and product are those of the
        // sampled poles; first_sample the step response at dt.
        let omega_s = omega * (zeta * zeta - 1.0).abs().sqrt();
        let x = omega_s * dt;
        let (sum, first_sample) = if zeta < 1.0 {
            // 1 - exp(-sigma t) (cos(omega_s t) + sigma sin(omega_s t) / omega_s)
            let s_over = if x > 1e-9 { x.sin() / omega_s } else { dt };
            (
                2.0 * decay * x.cos(),
                1.0 - decay * (x.cos() + sigma * s_over),
            )
        } else if x > 1e-9 {
            // Real poles s1,2 = -sigma +- omega_s, from their exponentials (cosh would overflow where the decay
            // underflows): 1 + (s2 e^{s1 t} - s1 e^{s2 t}) / (s1 - s2).
            let (s1, s2) = (-sigma + omega_s, -sigma - omega_s);
            let (e1, e2) = ((s1 * dt).exp(), (s2 * dt).exp());
            (e1 + e2, 1.0 + (s2 * e1 - s1 * e2) / (s1 - s2))
        } else {
            // Critical damping: 1 - exp(-omega t) (1 + omega t).
            (2.0 * decay, 1.0 - decay * (1.0 + sigma * dt))
        };
        let product = decay * decay;
        let dc = 1.0 - sum + product;
        SampledServo {
            k_p: dc / (dt * dt),
            k_d: (1.0 - product) / dt,
            alpha: first_sample / dc,
        }
    }
}

impl Hydraulics {
    pub fn new(cfg: &Config) -> Result<Self> {
        let c = &cfg.cylinders;
        let area = |d: f64| std::f64::consts::PI * d * d / 4.0;
        let mk = |bore: f64, rod: f64, r: [f64; 2]| CylinderGeom {
            area_a: area(bore),
            area_b: area(bore) - area(rod),
            y_min: r[0],
            y_max: r[1],
        };
        let h = &cfg.hydraulics;
        let mut hy = Hydraulics {
            geom: [
                mk(c.boom.bore, c.boom.rod_diameter, c.boom.length_range),
                mk(c.stick.bore, c.stick.rod_diameter, c.stick.length_range),
                mk(c.bucket.bore, c.bucket.rod_diameter, c.bucket.length_range),
            ],
            relief: h.relief_pressure,
            tank: h.tank_pressure,
            pump_flow: h.pump_flow,
            beta: h.bulk_modulus,
            model: h.model,
            servo: h.servo.clone(),
            valve: h.valve.clone(),
            edge_gains: [[0.0; 2]; 3],
            chambers: [Chambers {
                p_a: h.tank_pressure,
                p_b: h.tank_pressure,
                spool: 0.0,
                p_load_lp: 0.0,
            }; 3],
            force: [0.0; 3],
            spool: [0.0; 3],
            load_estimate: [0.0; 3],
            servo_gains: None,
            servo_prev_des: None,
        };
        if let Some(v) = &hy.valve {
            for i in 0..3 {
                let g = hy.geom[i];
                let k = v.valve_flow_nominal[i] / v.valve_dp_nominal.sqrt();
                let k_b = if v.area_matched_edges {
                    k * g.area_b / g.area_a
                } else {
                    k
                };
                hy.edge_gains[i] = [k, k_b];
            }
        }
        match hy.model {
            HydraulicsModel::Servo if hy.servo.is_none() => Err(SimError::config(
                "hydraulics.servo",
                "section required when hydraulics.model = \"servo\"",
            )),
            HydraulicsModel::Valve if hy.valve.is_none() => Err(SimError::config(
                "hydraulics.valve",
                "section required when hydraulics.model = \"valve\"",
            )),
            _ => Ok(hy),
        }
    }

    pub fn model(&self) -> HydraulicsModel {
        self.model
    }

    /// Push / pull force limits of cylinder i at relief pressure, N.
    pub fn force_limits(&self, i: usize) -> [f64; 2] {
        let g = &self.geom[i];
        [
            -(self.relief * g.area_b - self.tank * g.area_a),
            self.relief * g.area_a - self.tank * g.area_b,
        ]
    }

    /// Initialise the chamber pressures so that the cylinders hold the static forces `f` (N) with closed valves,
    /// the servo holding the joint angles `q_hold` (rad).
    pub fn reset_hold(&mut self, f: &[f64; 3], q_hold: &[f64; 3]) {
        for i in 0..3 {
            let (p_a, p_b) = self.hold_pressures(i, f[i]);
            let g = self.geom[i];
            self.chambers[i] = Chambers {
                p_a,
                p_b,
                spool: 0.0,
                p_load_lp: (p_a * g.area_a - p_b * g.area_b) / g.area_a,
            };
            self.force[i] = f[i];
        }
        self.spool = [0.0; 3];
        self.load_estimate = [0.0; 3];
        self.servo_prev_des = Some(*q_hold);
    }

    /// Chamber pressures that hold the rod force `f` of cylinder i at rest. A closed critically lapped valve traps
    /// any pair with p_A A_A - p_B A_B = f; the one chosen is where a valve with a small symmetric underlap (or
    /// null leakage) settles: each port balances its supply and tank edges, (p_S - p_A)(p_S - p_B) = (p_A - p_T)
    /// (p_B - p_T), i.e. p_A + p_B = p_S + p_T, whatever the edges' sizes. It is also where an area-matched valve's
    /// pressures stay in slow motion in either direction, so the loop starts at its small-signal operating point
    /// rather than at one chamber's tank pressure, where the meter-out edge has no flow gain. Where that pair
    /// leaves [p_T, relief], the low chamber sits at tank pressure.
    fn hold_pressures(&self, i: usize, f: f64) -> (f64, f64) {
        let g = self.geom[i];
        let (pt, relief) = (self.tank, self.relief);
        let sum = relief + pt;
        let mut p_a = (f + sum * g.area_b) / (g.area_a + g.area_b);
        let mut p_b = sum - p_a;
        if p_b < pt {
            p_b = pt;
            p_a = (f + pt * g.area_b) / g.area_a;
        } else if p_a < pt {
            p_a = pt;
            p_b = (pt * g.area_a - f) / g.area_b;
        }
        (p_a.clamp(0.0, relief), p_b.clamp(0.0, relief))
    }

    /// Chamber pressures (p_A, p_B) per cylinder, Pa. The servo model reports the pressures that would carry its
    /// force with the other chamber at tank pressure.
    pub fn pressures(&self) -> [f64; 6] {
        let mut p = [0.0; 6];
        for i in 0..3 {
            let (a, b) = match self.model {
                HydraulicsModel::Valve => (self.chambers[i].p_a, self.chambers[i].p_b),
                HydraulicsModel::Servo => {
                    let g = self.geom[i];
                    let f = self.force[i];
                    if f >= 0.0 {
                        ((f + self.tank * g.area_b) / g.area_a, self.tank)
                    } else {
                        (self.tank, (self.tank * g.area_a - f) / g.area_b)
                    }
                }
            };
            p[2 * i] = a;
            p[2 * i + 1] = b;
        }
        p
    }

    /// Last rod forces, N (positive extends the cylinder).
    pub fn forces(&self) -> [f64; 3] {
        self.force
    }

    /// Last normalised spool openings (valve model; zero for the servo).
    pub fn spool(&self) -> [f64; 3] {
        self.spool
    }

    /// Advance the actuator states by `dt` and return the rod forces for this step (N). `passive` gives zero force.
    pub fn step(&mut self, dt: f64, ctx: &ActuatorContext) -> [f64; 3] {
        self.force = match self.model {
            HydraulicsModel::Servo => {
                if let Some(s) = &self.servo {
                    // Exact first-order lag: stable at any step.
                    for i in 0..3 {
                        let follow = 1.0 - (-s.load_rejection[i] * dt).exp();
                        self.load_estimate[i] += follow * (ctx.external[i] - self.load_estimate[i]);
                    }
                    if self.servo_gains.map_or(true, |(at, _)| at != dt) {
                        let gains =
                            [0, 1, 2].map(|i| SampledServo::new(s.omega_n[i], s.zeta[i], dt));
                        self.servo_gains = Some((dt, gains));
                    }
                }
                let f = self.servo_force(ctx);
                self.servo_prev_des = Some(*ctx.q_des);
                f
            }
            HydraulicsModel::Valve => self.valve_step(dt, ctx),
        };
        self.force
    }

    fn servo_force(&self, ctx: &ActuatorContext) -> [f64; 3] {
        let (Some(s), Some((_, gains))) = (&self.servo, &self.servo_gains) else {
            return [0.0; 3];
        };
        let prev = self.servo_prev_des.unwrap_or(*ctx.q_des);
        let mut a = [0.0; 3];
        for i in 0..3 {
            let g = gains[i];
            let target = g.alpha * ctx.q_des[i] + (1.0 - g.alpha) * prev[i];
            a[i] = g.k_p * (target - ctx.q[i]) - g.k_d * ctx.qd[i];
        }
        let mut f = [0.0; 3];
        for i in 0..3 {
            let mut tau: f64 = (0..3).map(|j| ctx.mass[i][j] * a[j]).sum::<f64>() + ctx.coriolis[i];
            if s.gravity_compensation {
                tau += ctx.gravity[i];
            }
            // The estimate of the external torque (which acts on the arm with its own sign) is cancelled.
            tau -= self.load_estimate[i];
            let r = ctx.moment_arms[i];
            f[i] = if r.abs() > 1e-9 { tau / r } else { 0.0 };
            if s.force_limit {
                let [lo, hi] = self.force_limits(i);
                f[i] = f[i].clamp(lo, hi);
            }
        }
        f
    }

    fn valve_step(&mut self, dt: f64, ctx: &ActuatorContext) -> [f64; 3] {
        let Some(v) = &self.valve else {
            return [0.0; 3];
        };
        let ps = self.relief;
        let pt = self.tank;
        // Spool positions from the inner rod-position loop.
        let mut x = [0.0; 3];
        let lp = 1.0 - (-dt / v.pressure_feedback_tau).exp();
        let spool_decay = if v.spool_time_constant > 0.0 {
            (-dt / v.spool_time_constant).exp()
        } else {
            0.0
        };
        for i in 0..3 {
            let g = self.geom[i];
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
            let g = self.geom[i];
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
            let qa = |p: f64| ka * orifice(port_a - p, lam) - g.area_a * yd - leak * (p - pb_old);
            let dqa = |p: f64| -ka * orifice_slope(port_a - p, lam) - leak;
            let p_a = implicit_pressure(pa_old, dt * self.beta / v_a, qa, dqa, self.relief);
            let qb = |p: f64| kb * orifice(port_b - p, lam) + g.area_b * yd - leak * (p - pa_old);
            let dqb = |p: f64| -kb * orifice_slope(port_b - p, lam) - leak;
            let p_b = implicit_pressure(pb_old, dt * self.beta / v_b, qb, dqb, self.relief);
            let ch = &mut self.chambers[i];
            ch.p_a = p_a;
            ch.p_b = p_b;
            let friction = v.coulomb_friction[i] * (yd / 0.01).tanh() + v.viscous_friction[i] * yd;
            f[i] = p_a * g.area_a - p_b * g.area_b - friction;
            self.spool[i] = xi;
        }
        f
    }
}

/// Orifice flow per unit K x: sign(dp) sqrt(|dp|), made laminar (linear) for |dp| below `lam` so that it is smooth
/// and strictly increasing through dp = 0.
#[inline]
fn orifice(dp: f64, lam: f64) -> f64 {
    dp / (dp.abs() + lam).sqrt()
}

#[inline]
fn orifice_slope(dp: f64, lam: f64) -> f64 {
    let s = dp.abs() + lam;
    (s - 0.5 * dp.abs()) / (s * s.sqrt())
}

/// Backward-Euler chamber update: find p with p - p_old - c q(p) = 0, where q is decreasing in p (so the residual
/// is increasing and the root unique). The port relief valve caps p at `relief`; cavitation floors it at 0.
fn implicit_pressure(
    p_old: f64,
    c: f64,
    q: impl Fn(f64) -> f64,
    dq: impl Fn(f64) -> f64,
    relief: f64,
) -> f64 {
    let r = |p: f64| p - p_old - c * q(p);
    let (mut lo, mut hi) = (0.0, relief);
    if r(hi) <= 0.0 {
        return hi; // the relief valve opens and takes the excess flow
    }
    if r(lo) >= 0.0 {
        return lo;
    }
    let mut p = p_old.clamp(lo, hi);
    for _ in 0..60 {
        let res = r(p);
        if res.abs() <= 1e-9 * relief {
            return p;
        }
        if res > 0.0 {
            hi = p;
        } else {
            lo = p;
        }
        let slope = 1.0 - c * dq(p);
        let next = p - res / slope;
        p = if next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo < 1e-6 {
            break;
        }
    }
    p
}
