//! Owns the soil: the terrain height profile z(x) the bucket cuts (the tooth tip below the surface removes the soil
//! above it, so the surface behind the bucket is the cut grade) and the soil-tool force models at the tooth tip:
//! - `paper`: F_t = k_c b h with the current cut depth h, F_n = psi F_t (the paper's section 5, read as a force);
//! - `swept`: F_t = k_s b A with A = integral of h dx (the soil prism ahead of and inside the bucket), b A capped
//!   at the bucket capacity, F_n = psi F_t; the coefficient k_s (N/m^3) is its own documented parameter;
//! - `fee`: the Fundamental Earthmoving Equation (Reece 1965, McKyes factors), failure angle by 1-D minimisation.
//!
//! F_t opposes the tip velocity, its sign smoothed by tanh(|v| / velocity_smoothing) so it does not chatter at
//! rest; F_n is normal to the velocity and pushes the bucket out of the soil. The FEE's vertical force acts
//! downwards on the tool (the soil wedge bears on its face), its horizontal force opposes the travel. No
//! controller sees any of these forces.

use crate::config::{Config, FeeSoil, SoilModel};
use crate::error::Result;

/// Terrain profile on a uniform grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    pub x_min: f64,
    pub resolution: f64,
    pub z: Vec<f64>,
    initial: Vec<f64>,
}

impl Terrain {
    pub fn flat(x_min: f64, x_max: f64, resolution: f64, ground_z: f64) -> Self {
        let n = ((x_max - x_min) / resolution).ceil() as usize + 1;
        let z = vec![ground_z; n];
        Terrain {
            x_min,
            resolution,
            initial: z.clone(),
            z,
        }
    }

    pub fn reset(&mut self) {
        self.z.clone_from(&self.initial);
    }

    /// Linear interpolation of the current surface at x (clamped to the grid).
    pub fn height(&self, x: f64) -> f64 {
        self.interpolate(&self.z, x)
    }

    /// Number of grid nodes.
    pub fn len(&self) -> usize {
        self.z.len()
    }

    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }

    /// x of grid node `i`, m.
    pub fn x(&self, i: usize) -> f64 {
        self.x_min + i as f64 * self.resolution
    }

    /// Linear interpolation at x (clamped to the grid) of `values` given at the grid nodes.
    fn interpolate(&self, values: &[f64], x: f64) -> f64 {
        let s = ((x - self.x_min) / self.resolution).clamp(0.0, (values.len() - 1) as f64);
        let i = (s.floor() as usize).min(values.len() - 2);
        let f = s - i as f64;
        values[i] * (1.0 - f) + values[i + 1] * f
    }

    /// Height of the first grid node ahead of x in the direction `dir` (+1 or -1): the soil not yet cut.
    fn ahead(&self, x: f64, dir: f64) -> f64 {
        let s = ((x - self.x_min) / self.resolution).clamp(0.0, (self.z.len() - 1) as f64);
        let i = if dir >= 0.0 { s.ceil() } else { s.floor() } as usize;
        self.z[i.min(self.z.len() - 1)]
    }

    /// Lower the surface to the tooth path between (x0, z0) and (x1, z1).
    fn cut(&mut self, x0: f64, z0: f64, x1: f64, z1: f64) {
        let (xa, za, xb, zb) = if x0 <= x1 {
            (x0, z0, x1, z1)
        } else {
            (x1, z1, x0, z0)
        };
        let n = self.z.len();
        let ia = ((xa - self.x_min) / self.resolution).ceil().max(0.0) as usize;
        let ib = (((xb - self.x_min) / self.resolution).floor().max(-1.0)) as i64;
        if ib < 0 {
            return;
        }
        for i in ia..=(ib as usize).min(n - 1) {
            let x = self.x_min + i as f64 * self.resolution;
            let f = if xb > xa { (x - xa) / (xb - xa) } else { 0.0 };
            let zc = za + (zb - za) * f;
            if zc < self.z[i] {
                self.z[i] = zc;
            }
        }
    }
}

/// The soil and its force model.
#[derive(Debug, Clone)]
pub struct Soil {
    pub model: SoilModel,
    pub terrain: Terrain,
    smoothing: f64,
    k_c: f64,
    width: f64,
    psi: f64,
    k_s: f64,
    swept_psi: f64,
    /// |(1, psi)| of the paper and the swept model: the force bound per unit F_t (constants of a run).
    psi_norm: f64,
    swept_psi_norm: f64,
    capacity: f64,
    fee: Option<(FeeSoil, f64, f64)>,
    swept_area: f64,
    /// Factor on the soil force at each terrain node (a soil that varies along the path), if any.
    strength: Option<Vec<f64>>,
    /// Failure angle of the last FEE evaluation (warm start).
    fee_beta: Option<f64>,
    last_tip: Option<[f64; 2]>,
    dir: f64,
    depth: f64,
    /// d force / d tip velocity at the last step (depth and swept area held), N s/m.
    velocity_jacobian: [[f64; 2]; 2],
    /// The largest force the model gives at the last step's depth (its smoothing saturated), N.
    force_bound: f64,
}

impl Soil {
    pub fn new(cfg: &Config) -> Result<Self> {
        let s = &cfg.soil;
        let t = &s.terrain;
        let fee = match (&s.fee, s.model) {
            (Some(f), SoilModel::Fee) => {
                Some((f.resolve()?, f.surcharge, f.rake_offset_deg.to_radians()))
            }
            _ => None,
        };
        Ok(Soil {
            model: s.model,
            terrain: Terrain::flat(t.x_min, t.x_max, t.resolution, t.ground_z),
            smoothing: s.velocity_smoothing,
            k_c: s.paper.k_c,
            width: s.paper.b,
            psi: s.paper.psi,
            k_s: s.swept.as_ref().map_or(0.0, |w| w.k_s),
            swept_psi: s.swept.as_ref().map_or(0.0, |w| w.psi),
            psi_norm: s.paper.psi.hypot(1.0),
            swept_psi_norm: s.swept.as_ref().map_or(0.0, |w| w.psi).hypot(1.0),
            capacity: cfg.machine.bucket_capacity,
            fee,
            swept_area: 0.0,
            strength: None,
            fee_beta: None,
            last_tip: None,
            dir: -1.0,
            depth: 0.0,
            velocity_jacobian: [[0.0; 2]; 2],
            force_bound: 0.0,
        })
    }

    /// Fresh terrain, empty bucket.
    pub fn reset(&mut self) {
        self.terrain.reset();
        self.swept_area = 0.0;
        self.fee_beta = None;
        self.last_tip = None;
        self.dir = -1.0;
        self.depth = 0.0;
        self.velocity_jacobian = [[0.0; 2]; 2];
        self.force_bound = 0.0;
    }

    /// A soil that varies along the path: the force of every model multiplied by `factor` (one positive finite
    /// value per terrain node, interpolated linearly between them); it outlives `reset`.
    pub fn set_strength(&mut self, factor: Vec<f64>) -> Result<()> {
        if factor.len() != self.terrain.len() {
            return Err(crate::SimError::Shape(format!(
                "soil strength profile has {} values, the terrain {} nodes",
                factor.len(),
                self.terrain.len()
            )));
        }
        if let Some(bad) = factor.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
            return Err(crate::SimError::Shape(format!(
                "soil strength factors must be positive and finite, got {bad}"
            )));
        }
        self.strength = Some(factor);
        Ok(())
    }

    /// The strength factor along the path, if set.
    pub fn strength(&self) -> Option<&[f64]> {
        self.strength.as_deref()
    }

    /// Current cut depth at the tip, m.
    pub fn depth(&self) -> f64 {
        self.depth
    }

    /// Soil swept into the prism so far, m^2 (swept model).
    pub fn swept_area(&self) -> f64 {
        self.swept_area
    }

    /// Derivative of the last force with respect to the tip velocity (depth and swept area held), N s/m:
    /// `d[i][j] = dF_i / dv_j`. The velocity smoothing makes it stiff near rest (F_t / velocity_smoothing), which
    /// is why the plant applies the force linearly implicitly (see `Plant`).
    pub fn velocity_jacobian(&self) -> [[f64; 2]; 2] {
        self.velocity_jacobian
    }

    /// The magnitude the last step's force tends to as the speed grows (the smoothing saturated), N:
    /// a bound for the force applied implicitly.
    pub fn force_bound(&self) -> f64 {
        self.force_bound
    }

    /// One step: the force on the tooth tip at `tip` moving with `vel` (bucket pin at `pin`), then the cut.
    pub fn step(&mut self, tip: [f64; 2], vel: [f64; 2], pin: [f64; 2]) -> [f64; 2] {
        if vel[0].abs() > 1e-9 {
            self.dir = vel[0].signum();
        }
        let surface = self.terrain.ahead(tip[0], self.dir);
        let h = (surface - tip[1]).max(0.0);
        self.depth = h;
        let prev = self.last_tip.replace(tip);
        let mut f = [0.0; 2];
        let mut d = [[0.0; 2]; 2];
        let mut bound = 0.0;
        if h > 0.0 && self.model != SoilModel::None {
            let speed = vel[0].hypot(vel[1]);
            match self.model {
                SoilModel::Paper => {
                    let ft = self.k_c * self.width * h;
                    (f, d) = tangential_normal_at(ft, self.psi, vel, speed, self.smoothing);
                    bound = ft * self.psi_norm;
                }
                SoilModel::Swept => {
                    if let Some(p) = prev {
                        self.swept_area += h * (tip[0] - p[0]).abs();
                    }
                    let cap = self.capacity / self.width;
                    self.swept_area = self.swept_area.min(cap);
                    let ft = self.k_s * self.width * self.swept_area;
                    (f, d) = tangential_normal_at(ft, self.swept_psi, vel, speed, self.smoothing);
                    bound = ft * self.swept_psi_norm;
                }
                SoilModel::Fee => {
                    if let Some((soil, q, offset)) = self.fee {
                        let u = [pin[0] - tip[0], pin[1] - tip[1]];
                        let rho = (u[1].atan2(-self.dir * u[0]) + offset)
                            .clamp(5f64.to_radians(), 90f64.to_radians());
                        let r = match self.fee_beta {
                            Some(b) => fee_near(&soil, self.width, h, rho, q, b),
                            None => fee(&soil, self.width, h, rho, q),
                        };
                        self.fee_beta = Some(r.beta);
                        let (sm, dsm) = smoothed_sign(speed, self.smoothing);
                        let dir = [-self.dir * r.f_h, -r.f_v];
                        bound = r.f_h.hypot(r.f_v);
                        f = [dir[0] * sm, dir[1] * sm];
                        // Only the smoothing depends on the velocity: dF/dv = dir (dsm t)'.
                        // At rest, the limit along the direction of travel.
                        let t = if speed > 0.0 {
                            [vel[0] / speed, vel[1] / speed]
                        } else {
                            [self.dir, 0.0]
                        };
                        d = [0, 1].map(|i| [0, 1].map(|j| dir[i] * dsm * t[j]));
                    }
                }
                SoilModel::None => {}
            }
        }
        if let Some(factor) = &self.strength {
            let m = self.terrain.interpolate(factor, tip[0]);
            f = f.map(|v| v * m);
            d = d.map(|row| row.map(|v| v * m));
            bound *= m;
        }
        if let Some(p) = prev {
            self.terrain.cut(p[0], p[1], tip[0], tip[1]);
        }
        self.velocity_jacobian = d;
        self.force_bound = bound;
        f
    }
}

/// tanh(speed / smoothing) and its derivative with respect to the speed.
fn smoothed_sign(speed: f64, smoothing: f64) -> (f64, f64) {
    let th = (speed / smoothing).tanh();
    (th, (1.0 - th * th) / smoothing)
}

/// The paper's force law: tangential magnitude `ft` opposing the velocity (sign smoothed), normal psi ft pushing
/// out of the soil (the perpendicular of the velocity with a positive z component). Returns the force and its
/// derivative with respect to the velocity (`ft` held), `d[i][j] = dF_i / dv_j`.
pub fn tangential_normal(
    ft: f64,
    psi: f64,
    vel: [f64; 2],
    smoothing: f64,
) -> ([f64; 2], [[f64; 2]; 2]) {
    tangential_normal_at(ft, psi, vel, vel[0].hypot(vel[1]), smoothing)
}

/// `tangential_normal`, given the speed |vel| (the soil's step has it already).
fn tangential_normal_at(
    ft: f64,
    psi: f64,
    vel: [f64; 2],
    speed: f64,
    smoothing: f64,
) -> ([f64; 2], [[f64; 2]; 2]) {
    if speed < 1e-12 {
        // The limit of the tangential part at rest; the normal part's direction is undefined there and its
        // magnitude vanishes with the speed.
        let k = -ft / smoothing;
        return ([0.0; 2], [[k, 0.0], [0.0, k]]);
    }
    let t = [vel[0] / speed, vel[1] / speed];
    let mut n = [-t[1], t[0]];
    if n[1] < 0.0 {
        n = [-n[0], -n[1]];
    }
    let (sm, dsm) = smoothed_sign(speed, smoothing);
    let ftm = ft * sm;
    let fnm = psi * ftm;
    let force = [-ftm * t[0] + fnm * n[0], -ftm * t[1] + fnm * n[1]];
    // With f(s) = ft tanh(s / smoothing): d(f t)/dv = f' t t' + (f / s) n n', d(f n)/dv = f' n t' - (f / s) t n'.
    let df = ft * dsm;
    let fs = ftm / speed;
    let d = [0, 1].map(|i| {
        [0, 1].map(|j| {
            -df * t[i] * t[j] - fs * n[i] * n[j] + psi * (df * n[i] * t[j] - fs * t[i] * n[j])
        })
    });
    (force, d)
}

/// Result of the Fundamental Earthmoving Equation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeeResult {
    /// Total soil force on the tool, N.
    pub f: f64,
    /// Horizontal (opposing travel) and vertical (downwards) components, N.
    pub f_h: f64,
    pub f_v: f64,
    /// Failure-plane angle that minimises F, rad.
    pub beta: f64,
}

/// F = w (gamma d^2 N_gamma + c d N_c + c_a d N_a + q d N_q), minimised over the failure angle beta.
pub fn fee(s: &FeeSoil, w: f64, d: f64, rho: f64, q: f64) -> FeeResult {
    fee_search(s, w, d, rho, q, None).0
}

/// As [`fee`], searching first within +-0.1 rad of `beta_hint` (the previous step's angle: the rake and depth
/// change little per step, so 25 golden-section iterations there replace 45 over the whole range); the full range
/// is searched if the minimum sits at the edge of that bracket.
pub fn fee_near(s: &FeeSoil, w: f64, d: f64, rho: f64, q: f64, beta_hint: f64) -> FeeResult {
    match fee_search(s, w, d, rho, q, Some((beta_hint - 0.1, beta_hint + 0.1))) {
        (r, false) => r,
        _ => fee_search(s, w, d, rho, q, None).0,
    }
}

/// The minimisation; the flag is true if a given bracket was empty or its minimum sat at one of its edges.
fn fee_search(
    s: &FeeSoil,
    w: f64,
    d: f64,
    rho: f64,
    q: f64,
    bracket: Option<(f64, f64)>,
) -> (FeeResult, bool) {
    let cot = |a: f64| a.cos() / a.sin();
    let eval = |beta: f64| -> f64 {
        let den = (rho + s.delta).cos() + (rho + s.delta).sin() * cot(beta + s.phi);
        if den <= 1e-9 {
            return f64::INFINITY;
        }
        let n_gamma = (cot(rho) + cot(beta)) / (2.0 * den);
        let n_q = 2.0 * n_gamma;
        let n_c = (1.0 + cot(beta) * cot(beta + s.phi)) / den;
        let n_a = (1.0 - cot(rho) * cot(beta + s.phi)) / den;
        w * (s.gamma * d * d * n_gamma + s.cohesion * d * n_c + s.adhesion * d * n_a + q * d * n_q)
    };
    // A failure wedge exists only while den > 0, i.e. beta + phi + rho + delta < pi; a tool steeper than that is
    // treated at the steepest rake that still has one.
    let pi = std::f64::consts::PI;
    let rho = rho.min(pi - s.phi - s.delta - 0.05);
    // Golden-section search on (0, pi - phi - rho - delta), where F(beta) is finite and unimodal.
    let (lo, hi) = (1e-3, pi - s.phi - rho - s.delta - 1e-3);
    let (mut a, mut b, iterations) = match bracket {
        Some((x, y)) if x.max(lo) < y.min(hi) => (x.max(lo), y.min(hi), 25),
        Some(_) => {
            let none = FeeResult {
                f: 0.0,
                f_h: 0.0,
                f_v: 0.0,
                beta: 0.0,
            };
            return (none, true);
        }
        None => (lo, hi, 45),
    };
    let (a0, b0) = (a, b);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut e = a + g * (b - a);
    let (mut fc, mut fe) = (eval(c), eval(e));
    // 45 iterations shrink the bracket by 0.618^45 ~ 4e-10 of its width.
    for _ in 0..iterations {
        if fc < fe {
            b = e;
            e = c;
            fe = fc;
            c = b - g * (b - a);
            fc = eval(c);
        } else {
            a = c;
            c = e;
            fc = fe;
            e = a + g * (b - a);
            fe = eval(e);
        }
    }
    let beta = 0.5 * (a + b);
    let f = eval(beta);
    let ca = s.adhesion * d * w;
    let tol = 1e-4;
    let at_edge = bracket.is_some() && (beta - a0 < tol || b0 - beta < tol);
    let r = FeeResult {
        f,
        f_h: f * (rho + s.delta).sin() + ca * cot(rho),
        f_v: f * (rho + s.delta).cos() - ca,
        beta,
    };
    (r, at_edge)
}
