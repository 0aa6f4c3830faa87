//! The idealised rod-length servo of the `paper` preset: the inverse-dynamics rod force that makes each joint follow
//! Table 1's second-order response from its desired angle, sampled at the arm's step (`SampledServo`), with the
//! estimate of the external (soil) load cancelled.

use super::{ActuatorContext, Cylinders};
use crate::config::ServoParams;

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

/// The servo of all three joints.
#[derive(Debug, Clone)]
pub(super) struct ServoActuators {
    params: ServoParams,
    /// The sampled servo of each joint and the step it was computed for (the step is known only when stepping).
    gains: Option<(f64, [SampledServo; 3])>,
    /// Desired joint angles of the previous step (the sampled servo's zero), rad; none before the first hold or
    /// step.
    prev_des: Option<[f64; 3]>,
    /// The estimate of the external joint torques, N m.
    load_estimate: [f64; 3],
}

impl ServoActuators {
    pub(super) fn new(params: &ServoParams) -> Self {
        ServoActuators {
            params: params.clone(),
            gains: None,
            prev_des: None,
            load_estimate: [0.0; 3],
        }
    }

    pub(super) fn reset_hold(&mut self, q_hold: &[f64; 3]) {
        self.load_estimate = [0.0; 3];
        self.prev_des = Some(*q_hold);
    }

    /// Advance the load estimate by `dt` and return the rod forces for this step (N).
    pub(super) fn step(&mut self, cyl: &Cylinders, dt: f64, ctx: &ActuatorContext) -> [f64; 3] {
        let s = &self.params;
        // Exact first-order lag: stable at any step.
        for i in 0..3 {
            let follow = 1.0 - (-s.load_rejection[i] * dt).exp();
            self.load_estimate[i] += follow * (ctx.external[i] - self.load_estimate[i]);
        }
        let gains = match self.gains {
            Some((at, gains)) if at == dt => gains,
            _ => {
                let gains = [0, 1, 2].map(|i| SampledServo::new(s.omega_n[i], s.zeta[i], dt));
                self.gains = Some((dt, gains));
                gains
            }
        };
        let prev = self.prev_des.unwrap_or(*ctx.q_des);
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
                let [lo, hi] = cyl.force_limits(i);
                f[i] = f[i].clamp(lo, hi);
            }
        }
        self.prev_des = Some(*ctx.q_des);
        f
    }
}

/// The chamber pressures (p_A, p_B) per cylinder that carry the rod forces `force` with the other chamber at tank
/// pressure, Pa: the servo has no chamber states, so this is what it reports.
pub(super) fn carrying_pressures(cyl: &Cylinders, force: &[f64; 3]) -> [f64; 6] {
    let mut p = [0.0; 6];
    for i in 0..3 {
        let g = cyl.geom[i];
        let f = force[i];
        let (a, b) = if f >= 0.0 {
            ((f + cyl.tank * g.area_b) / g.area_a, cyl.tank)
        } else {
            (cyl.tank, (cyl.tank * g.area_a - f) / g.area_b)
        };
        p[2 * i] = a;
        p[2 * i + 1] = b;
    }
    p
}
