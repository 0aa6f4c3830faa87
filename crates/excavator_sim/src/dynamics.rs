//! Owns the closed-form rigid-body model of the planar 3-link arm: mass matrix M(q), velocity-product (Coriolis and
//! centripetal) forces, gravity, energy, and the generalized force of a point force. The rapier multibody in
//! `arm.rs` integrates the same equations; this model is what the servo uses for its inertia scaling and gravity
//! feed-forward, what the tests check energy with, and the `analytic` backend (a faster integrator behind the same
//! `Arm` interface, kept because rapier's per-step pipeline costs several microseconds, see `arm.rs`).

use crate::config::Config;
use crate::linkage::{absolute_angles, add, cross, perp, rot, rot_sin_cos, V2};

/// Inertial parameters of the three links.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmModel {
    pub lengths: [f64; 3],
    pub masses: [f64; 3],
    /// COM in each link frame.
    pub coms: [V2; 3],
    /// About the COM.
    pub inertias: [f64; 3],
    /// m/s^2 along -z.
    pub gravity: f64,
}

impl ArmModel {
    pub fn from_config(cfg: &Config) -> Self {
        let l = &cfg.links;
        ArmModel {
            lengths: [l.boom.length, l.stick.length, l.bucket.length],
            masses: [l.boom.mass, l.stick.mass, l.bucket.mass],
            coms: [l.boom.com, l.stick.com, l.bucket.com],
            inertias: [
                l.boom.inertia_com,
                l.stick.inertia_com,
                l.bucket.inertia_com,
            ],
            gravity: cfg.simulation.gravity,
        }
    }

    /// World positions of the joints (O, A, L).
    pub fn joint_positions(&self, q: &[f64; 3]) -> [V2; 3] {
        let a = absolute_angles(q);
        let p1 = [0.0, 0.0];
        let p2 = rot([self.lengths[0], 0.0], a[0]);
        let p3 = add(p2, rot([self.lengths[1], 0.0], a[1]));
        [p1, p2, p3]
    }

    /// World positions of the centres of mass.
    pub fn com_positions(&self, q: &[f64; 3]) -> [V2; 3] {
        let a = absolute_angles(q);
        let p = self.joint_positions(q);
        [0, 1, 2].map(|i| add(p[i], rot(self.coms[i], a[i])))
    }

    /// Mass matrix, velocity-product forces c(q, qd) and gravity forces g(q) with M qdd + c + g = tau.
    pub fn terms(&self, q: &[f64; 3], qd: &[f64; 3]) -> Terms {
        self.terms_at(&absolute_angles(q).map(f64::sin_cos), qd)
    }

    /// `terms`, given the (sin, cos) of the absolute link angles (the plant has them from `Kinematics::tip_frame`).
    pub fn terms_at(&self, sc: &[(f64, f64); 3], qd: &[f64; 3]) -> Terms {
        let w = [qd[0], qd[0] + qd[1], qd[0] + qd[1] + qd[2]];
        // Chain vectors: w_k = R(a_k) v_k; link i's COM is sum_{k<i} (l_k along link k) + R(a_i) c_i.
        // One sine and cosine per absolute angle serve both the segments and the centres of mass.
        let seg: [V2; 3] = [0, 1, 2].map(|k| rot_sin_cos([self.lengths[k], 0.0], sc[k]));
        let com: [V2; 3] = [0, 1, 2].map(|k| rot_sin_cos(self.coms[k], sc[k]));
        let mut m = [[0.0; 3]; 3];
        let mut c = [0.0; 3];
        let mut g = [0.0; 3];
        for i in 0..3 {
            // Jacobian of COM i: column j = sum over chain vectors whose absolute angle includes q_j (k >= j).
            let mut jac = [[0.0; 2]; 3];
            let mut centripetal = [0.0; 2];
            for k in 0..=i {
                let v = if k == i { com[i] } else { seg[k] };
                let pv = perp(v);
                for col in jac.iter_mut().take(k + 1) {
                    col[0] += pv[0];
                    col[1] += pv[1];
                }
                centripetal[0] -= w[k] * w[k] * v[0];
                centripetal[1] -= w[k] * w[k] * v[1];
            }
            let mi = self.masses[i];
            for r in 0..3 {
                for s in 0..3 {
                    let rot_r = if r <= i { 1.0 } else { 0.0 };
                    let rot_s = if s <= i { 1.0 } else { 0.0 };
                    m[r][s] += mi * (jac[r][0] * jac[s][0] + jac[r][1] * jac[s][1])
                        + self.inertias[i] * rot_r * rot_s;
                }
                c[r] += mi * (jac[r][0] * centripetal[0] + jac[r][1] * centripetal[1]);
                g[r] += mi * self.gravity * jac[r][1];
            }
        }
        (m, c, g)
    }

    /// Gravity generalized forces only (what a static actuator must supply).
    pub fn gravity_torques(&self, q: &[f64; 3]) -> [f64; 3] {
        self.terms(q, &[0.0; 3]).2
    }

    /// Joint accelerations for applied joint torques.
    pub fn forward_dynamics(&self, q: &[f64; 3], qd: &[f64; 3], tau: &[f64; 3]) -> [f64; 3] {
        accelerations(&self.terms(q, qd), tau)
    }

    /// Kinetic plus potential energy (potential zero at z = 0).
    pub fn energy(&self, q: &[f64; 3], qd: &[f64; 3]) -> f64 {
        let (m, _, _) = self.terms(q, qd);
        let mut t = 0.0;
        for r in 0..3 {
            for s in 0..3 {
                t += 0.5 * qd[r] * m[r][s] * qd[s];
            }
        }
        let coms = self.com_positions(q);
        let v: f64 = (0..3)
            .map(|i| self.masses[i] * self.gravity * coms[i][1])
            .sum();
        t + v
    }

    /// Generalized forces of a world force `f` acting at world point `p` fixed to link `link` (0, 1, 2).
    pub fn point_force_torques(&self, q: &[f64; 3], link: usize, p: V2, f: V2) -> [f64; 3] {
        let joints = self.joint_positions(q);
        let mut tau = [0.0; 3];
        for j in 0..=link.min(2) {
            tau[j] = cross([p[0] - joints[j][0], p[1] - joints[j][1]], f);
        }
        tau
    }
}

/// The equations of motion at one state: mass matrix M, velocity-product forces c and gravity forces g.
pub type Terms = ([[f64; 3]; 3], [f64; 3], [f64; 3]);

/// Joint accelerations M^-1 (tau - c - g) from the terms at a state.
pub fn accelerations(terms: &Terms, tau: &[f64; 3]) -> [f64; 3] {
    accelerations_with(&Cholesky3::new(&terms.0), terms, tau)
}

/// `accelerations`, given the Cholesky factor of the terms' mass matrix.
pub fn accelerations_with(factor: &Cholesky3, terms: &Terms, tau: &[f64; 3]) -> [f64; 3] {
    let (_, c, g) = terms;
    let rhs = [0, 1, 2].map(|i| tau[i] - c[i] - g[i]);
    factor.solve(&rhs)
}

/// The equations of motion at one state and, once someone asks for it, the Cholesky factor of its mass matrix:
/// within a physics step the implicit soil force and the arm's update solve with the same matrix, and a
/// factorisation (three square roots) is a few percent of a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateTerms {
    pub terms: Terms,
    factor: Option<Cholesky3>,
}

impl StateTerms {
    pub fn new(terms: Terms) -> Self {
        StateTerms {
            terms,
            factor: None,
        }
    }

    /// The Cholesky factor of the mass matrix.
    pub fn factor(&mut self) -> Cholesky3 {
        *self
            .factor
            .get_or_insert_with(|| Cholesky3::new(&self.terms.0))
    }
}

/// Cholesky factor of a symmetric positive definite 3x3 matrix (the mass matrix always is one),
/// for several solves with one factorisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cholesky3 {
    l: [[f64; 3]; 3],
}

impl Cholesky3 {
    pub fn new(m: &[[f64; 3]; 3]) -> Self {
        let l00 = m[0][0].sqrt();
        let l10 = m[1][0] / l00;
        let l20 = m[2][0] / l00;
        let l11 = (m[1][1] - l10 * l10).sqrt();
        let l21 = (m[2][1] - l20 * l10) / l11;
        let l22 = (m[2][2] - l20 * l20 - l21 * l21).sqrt();
        Cholesky3 {
            l: [[l00, 0.0, 0.0], [l10, l11, 0.0], [l20, l21, l22]],
        }
    }

    pub fn solve(&self, b: &[f64; 3]) -> [f64; 3] {
        let l = &self.l;
        let y0 = b[0] / l[0][0];
        let y1 = (b[1] - l[1][0] * y0) / l[1][1];
        let y2 = (b[2] - l[2][0] * y0 - l[2][1] * y1) / l[2][2];
        let x2 = y2 / l[2][2];
        let x1 = (y1 - l[2][1] * x2) / l[1][1];
        let x0 = (y0 - l[1][0] * x1 - l[2][0] * x2) / l[0][0];
        [x0, x1, x2]
    }
}

/// Solve a symmetric positive definite 3x3 system by Cholesky (the mass matrix always is one).
pub fn solve3(m: &[[f64; 3]; 3], b: &[f64; 3]) -> [f64; 3] {
    Cholesky3::new(m).solve(b)
}
