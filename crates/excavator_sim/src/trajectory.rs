//! Owns the reference joint trajectory a controller tracks: samples of angle, rate and acceleration with linear
//! interpolation between them, and the paper's levelling pass (the tooth tip along the grade line at a constant
//! bucket angle under a quintic time law, by inverse kinematics, with rates and accelerations from the tip
//! Jacobian so that the reference is an exact trajectory of the kinematics).

use nalgebra::{DMatrix, DVector};

use crate::config::Config;
use crate::error::{Result, SimError};
use crate::kinematics::Kinematics;

/// A reference joint trajectory: samples of time, angle, rate and acceleration (rad, rad/s, rad/s^2).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 3]>,
    pub qd: Vec<[f64; 3]>,
    pub qdd: Vec<[f64; 3]>,
}

/// The reference at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    pub q: [f64; 3],
    pub qd: [f64; 3],
    pub qdd: [f64; 3],
}

impl Reference {
    /// Checks: equal lengths, at least two samples, strictly increasing finite times, finite values.
    pub fn new(
        t: Vec<f64>,
        q: Vec<[f64; 3]>,
        qd: Vec<[f64; 3]>,
        qdd: Vec<[f64; 3]>,
    ) -> Result<Self> {
        let n = t.len();
        if n < 2 || q.len() != n || qd.len() != n || qdd.len() != n {
            return Err(SimError::Shape(format!(
                "reference arrays need equal lengths >= 2: t {}, q {}, qd {}, qdd {}",
                n,
                q.len(),
                qd.len(),
                qdd.len()
            )));
        }
        if let Some(i) =
            (1..n).find(|&i| t[i] <= t[i - 1] || !t[i].is_finite() || !t[0].is_finite())
        {
            return Err(SimError::Shape(format!(
                "reference times must be finite and strictly increasing (index {i}: {} after {})",
                t[i],
                t[i - 1]
            )));
        }
        for (name, a) in [("q", &q), ("qd", &qd), ("qdd", &qdd)] {
            if let Some(i) = a.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
                return Err(SimError::Shape(format!(
                    "reference {name}[{i}] is not finite"
                )));
            }
        }
        Ok(Reference { t, q, qd, qdd })
    }

    pub fn t0(&self) -> f64 {
        self.t[0]
    }
    pub fn t_end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// Linear interpolation; held constant (at rest values of the ends) outside the time range.
    pub fn sample(&self, t: f64) -> RefSample {
        let n = self.t.len();
        if t <= self.t[0] {
            return RefSample {
                q: self.q[0],
                qd: self.qd[0],
                qdd: self.qdd[0],
            };
        }
        if t >= self.t[n - 1] {
            return RefSample {
                q: self.q[n - 1],
                qd: self.qd[n - 1],
                qdd: self.qdd[n - 1],
            };
        }
        let i = self.t.partition_point(|&x| x <= t).clamp(1, n - 1);
        let f = (t - self.t[i - 1]) / (self.t[i] - self.t[i - 1]);
        let lerp = |a: &[f64; 3], b: &[f64; 3]| [0, 1, 2].map(|j| a[j] + (b[j] - a[j]) * f);
        RefSample {
            q: lerp(&self.q[i - 1], &self.q[i]),
            qd: lerp(&self.qd[i - 1], &self.qd[i]),
            qdd: lerp(&self.qdd[i - 1], &self.qdd[i]),
        }
    }

    /// The paper's levelling pass from the configuration: the tooth tip along z = grade_z from x_start to x_end
    /// with the bucket angle held, a quintic (minimum-jerk) time law from rest to rest over `duration`, sampled
    /// every `dt`, through the inverse kinematics (rates and accelerations by the exact Jacobian relations).
    pub fn levelling(cfg: &Config, dt: f64) -> Result<Self> {
        let kin = Kinematics::from_config(cfg)?;
        let lv = &cfg.levelling;
        let phi = lv.phi_deg.to_radians();
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SimError::Shape(format!(
                "sample period must be positive, got {dt}"
            )));
        }
        let n = (lv.duration / dt).round() as usize + 1;
        let mut t = Vec::with_capacity(n);
        let mut q = Vec::with_capacity(n);
        let mut qd = Vec::with_capacity(n);
        let mut qdd = Vec::with_capacity(n);
        let dx = lv.x_end - lv.x_start;
        for k in 0..n {
            let tk = (k as f64 * dt).min(lv.duration);
            let s = tk / lv.duration;
            let (p, pd, pdd) = (
                10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5),
                (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / lv.duration,
                (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)) / (lv.duration * lv.duration),
            );
            let x = lv.x_start + dx * p;
            let qk = kin
                .inverse([x, lv.grade_z], phi)
                .map_err(crate::config::Levelling::out_of_reach)?;
            // [J_tip; 1 1 1] qd = [xdot, 0, 0]; qdd from the same system with the velocity-product terms.
            let xd = dx * pd;
            let xdd = dx * pdd;
            let qdk = solve_tip_rates(&kin, &qk, [xd, 0.0, 0.0])?;
            let h = 1e-6;
            let qp = [0, 1, 2].map(|i| qk[i] + h * qdk[i]);
            let jdot_qd = {
                let j0 = kin.tip_jacobian(&qk);
                let j1 = kin.tip_jacobian(&qp);
                [0, 1].map(|r| {
                    (0..3)
                        .map(|c| (j1[r][c] - j0[r][c]) / h * qdk[c])
                        .sum::<f64>()
                })
            };
            let qddk = solve_tip_rates(&kin, &qk, [xdd - jdot_qd[0], -jdot_qd[1], 0.0])?;
            t.push(tk);
            q.push(qk);
            qd.push(qdk);
            qdd.push(qddk);
        }
        Reference::new(t, q, qd, qdd)
    }
}

fn solve_tip_rates(kin: &Kinematics, q: &[f64; 3], rhs: [f64; 3]) -> Result<[f64; 3]> {
    let j = kin.tip_jacobian(q);
    let m = DMatrix::from_row_slice(
        3,
        3,
        &[
            j[0][0], j[0][1], j[0][2], j[1][0], j[1][1], j[1][2], 1.0, 1.0, 1.0,
        ],
    );
    let b = DVector::from_column_slice(&rhs);
    let x = m
        .lu()
        .solve(&b)
        .ok_or_else(|| SimError::Kinematics(format!("singular tip Jacobian at q = {q:?}")))?;
    Ok([x[0], x[1], x[2]])
}
