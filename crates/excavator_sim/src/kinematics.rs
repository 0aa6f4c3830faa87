//! Owns the arm's geometry: forward kinematics (joint angles -> pins, cylinder lengths, tooth tip, bucket angle
//! phi = theta1 + theta2 + theta3), inverse kinematics (tip and phi -> joint angles, the elbow-down branch of the
//! levelling path, theta2 < 0), cylinder lengths <-> joint angles, the cylinder moment arms dL/dtheta (virtual work),
//! the tip Jacobian, and the reachability / limit checks. World frame: origin at the boom foot pin, x away from the
//! tractor, z up.

use crate::config::Config;
use crate::error::{Result, SimError};
use crate::linkage::{
    absolute_angles, add, dot, norm, perp, rot, rot_sin_cos, sub, BucketLinkage, LinkageState, V2,
};

/// The geometry of the arm (everything kinematics needs, extracted from the configuration).
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// Boom, stick, bucket (pin L to tooth tip M) lengths, m.
    pub lengths: [f64; 3],
    /// Joint limits, rad, `[[min, max]; 3]`.
    pub limits: [[f64; 2]; 3],
    /// Boom cylinder: base in world, rod pin in boom.
    pub boom_base: V2,
    pub boom_rod: V2,
    /// Stick cylinder: base in boom, rod pin in stick.
    pub stick_base: V2,
    pub stick_rod: V2,
    pub bucket: BucketLinkage,
    /// Cylinder pin-to-pin length ranges, m.
    pub length_ranges: [[f64; 2]; 3],
}

/// All points of the arm at one pose, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    pub q: [f64; 3],
    /// Boom foot O, stick pin A, bucket pin L, tooth tip M.
    pub o: V2,
    pub a: V2,
    pub l: V2,
    pub tip: V2,
    /// Bucket angle phi = q1 + q2 + q3 (absolute, from +x).
    pub phi: f64,
    /// (base, rod) pins of the boom and stick cylinders; for the bucket: G and H.
    pub cylinder_pins: [[V2; 2]; 3],
    /// Rocker pivot J and bucket link pin K.
    pub j: V2,
    pub k: V2,
    pub cylinder_lengths: [f64; 3],
    /// dL_i / dtheta_i, m/rad (each cylinder length depends on its own joint only).
    pub moment_arms: [f64; 3],
}

const NAMES: [&str; 3] = ["theta1", "theta2", "theta3"];

/// What the plant needs of the arm's geometry at every step: the tooth tip (x, z), its Jacobian d(tip)/dq (rows x
/// and z), the bucket pin L, and the (sin, cos) of the absolute link angles they came from (the equations of
/// motion use the same ones, `ArmModel::terms_at`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipFrame {
    pub tip: V2,
    pub jacobian: [[f64; 3]; 2],
    pub bucket_pin: V2,
    pub sin_cos: [(f64, f64); 3],
}

impl Kinematics {
    pub fn from_config(cfg: &Config) -> Result<Self> {
        let l = &cfg.links;
        let c = &cfg.cylinders;
        let kin = Kinematics {
            lengths: [l.boom.length, l.stick.length, l.bucket.length],
            limits: cfg.joint_limits(),
            boom_base: c.boom.base,
            boom_rod: c.boom.rod,
            stick_base: c.stick.base,
            stick_rod: c.stick.rod,
            bucket: BucketLinkage::from_config(&c.bucket, l.stick.length),
            length_ranges: [
                c.boom.length_range,
                c.stick.length_range,
                c.bucket.length_range,
            ],
        };
        // The four-bar must close over the whole bucket range, or the arm has poses it cannot represent.
        let [lo, hi] = kin.limits[2];
        for i in 0..=64 {
            let th = lo + (hi - lo) * i as f64 / 64.0;
            kin.bucket.solve(th).map_err(|e| {
                SimError::config(
                    "cylinders.bucket",
                    format!("four-bar does not close over joint_limits_deg.theta3: {e}"),
                )
            })?;
        }
        Ok(kin)
    }

    /// Boom cylinder length and its moment arm at theta1.
    pub fn boom_cylinder(&self, q1: f64) -> (f64, f64) {
        self.boom_cylinder_at(q1.sin_cos())
    }

    /// `boom_cylinder` from the (sin, cos) of theta1 (the boom's absolute angle: `TipFrame::sin_cos[0]`).
    fn boom_cylinder_at(&self, sin_cos: (f64, f64)) -> (f64, f64) {
        let p = rot_sin_cos(self.boom_rod, sin_cos);
        let d = sub(p, self.boom_base);
        let len = norm(d);
        (len, dot(d, perp(p)) / len)
    }

    /// Stick cylinder length and its moment arm at theta2 (relative; computed in the boom frame).
    pub fn stick_cylinder(&self, q2: f64) -> (f64, f64) {
        let a = [self.lengths[0], 0.0];
        let r = rot(self.stick_rod, q2);
        let p = add(a, r);
        let d = sub(p, self.stick_base);
        let len = norm(d);
        (len, dot(d, perp(r)) / len)
    }

    /// Bucket cylinder (four-bar) at theta3.
    pub fn bucket_cylinder(&self, q3: f64) -> Result<LinkageState> {
        self.bucket.solve(q3)
    }

    /// Tooth tip (x, z) and bucket angle.
    pub fn tip(&self, q: &[f64; 3]) -> (V2, f64) {
        (self.tip_frame(q).tip, absolute_angles(q)[2])
    }

    /// d(tip x, z)/dq, rows x and z.
    pub fn tip_jacobian(&self, q: &[f64; 3]) -> [[f64; 3]; 2] {
        self.tip_frame(q).jacobian
    }

    /// The tooth tip, its Jacobian and the bucket pin at q, from one sine and cosine per absolute link angle.
    pub fn tip_frame(&self, q: &[f64; 3]) -> TipFrame {
        let [l1, l2, l3] = self.lengths;
        let sin_cos = absolute_angles(q).map(f64::sin_cos);
        let [(s1, c1), (s2, c2), (s3, c3)] = sin_cos;
        let jacobian = [
            [-l1 * s1 - l2 * s2 - l3 * s3, -l2 * s2 - l3 * s3, -l3 * s3],
            [l1 * c1 + l2 * c2 + l3 * c3, l2 * c2 + l3 * c3, l3 * c3],
        ];
        TipFrame {
            // x = sum l_k cos a_k is the Jacobian's dz/dtheta1, z = sum l_k sin a_k minus its dx/dtheta1.
            tip: [jacobian[1][0], -jacobian[0][0]],
            jacobian,
            bucket_pin: [l1 * c1 + l2 * c2, l1 * s1 + l2 * s2],
            sin_cos,
        }
    }

    /// Full forward kinematics (fails only if the four-bar cannot close).
    pub fn forward(&self, q: &[f64; 3]) -> Result<ArmPose> {
        check_finite(q, "joint angles")?;
        let [l1, l2, _] = self.lengths;
        let a12 = q[0] + q[1];
        let o = [0.0, 0.0];
        let a = rot([l1, 0.0], q[0]);
        let l = add(a, rot([l2, 0.0], a12));
        let (tip, phi) = self.tip(q);
        let to_stick = |p: V2| add(a, rot(p, a12));
        let (len1, arm1) = self.boom_cylinder(q[0]);
        let (len2, arm2) = self.stick_cylinder(q[1]);
        let bs = self.bucket.solve(q[2])?;
        Ok(ArmPose {
            q: *q,
            o,
            a,
            l,
            tip,
            phi,
            cylinder_pins: [
                [self.boom_base, rot(self.boom_rod, q[0])],
                [rot(self.stick_base, q[0]), to_stick(self.stick_rod)],
                [to_stick(self.bucket.g), to_stick(bs.h)],
            ],
            j: to_stick(self.bucket.j),
            k: to_stick(bs.k),
            cylinder_lengths: [len1, len2, bs.length],
            moment_arms: [arm1, arm2, bs.dlength],
        })
    }

    /// Cylinder pin-to-pin lengths at q.
    pub fn cylinder_lengths(&self, q: &[f64; 3]) -> Result<[f64; 3]> {
        check_finite(q, "joint angles")?;
        Ok([
            self.boom_cylinder(q[0]).0,
            self.stick_cylinder(q[1]).0,
            self.bucket.solve(q[2])?.length,
        ])
    }

    /// Cylinder lengths and moment arms dL_i/dtheta_i at q.
    pub fn cylinders(&self, q: &[f64; 3]) -> Result<([f64; 3], [f64; 3])> {
        self.cylinders_at(q, q[0].sin_cos())
    }

    /// `cylinders`, given the (sin, cos) of theta1 (`TipFrame::sin_cos[0]` at the same q).
    pub fn cylinders_at(
        &self,
        q: &[f64; 3],
        sin_cos_1: (f64, f64),
    ) -> Result<([f64; 3], [f64; 3])> {
        let (l1, m1) = self.boom_cylinder_at(sin_cos_1);
        let (l2, m2) = self.stick_cylinder(q[1]);
        let b = self.bucket.solve(q[2])?;
        Ok(([l1, l2, b.length], [m1, m2, b.dlength]))
    }

    /// Joint angles from cylinder lengths (each length is monotone in its joint over the joint range; solved by
    /// bracketing and Newton on the exact length function). Errors name the cylinder and the reachable range.
    pub fn joint_angles_from_lengths(&self, lengths: &[f64; 3]) -> Result<[f64; 3]> {
        check_finite(lengths, "cylinder lengths")?;
        let mut q = [0.0; 3];
        for i in 0..3 {
            let f = |th: f64| -> Result<(f64, f64)> {
                match i {
                    0 => Ok(self.boom_cylinder(th)),
                    1 => Ok(self.stick_cylinder(th)),
                    _ => self.bucket.solve(th).map(|s| (s.length, s.dlength)),
                }
            };
            q[i] = invert_monotone(&f, lengths[i], self.limits[i]).map_err(|reach| {
                SimError::Kinematics(format!(
                    "cylinder {} length {:.4} m is outside the reachable range [{:.4}, {:.4}] m over the joint limits",
                    ["boom", "stick", "bucket"][i],
                    lengths[i],
                    reach[0],
                    reach[1]
                ))
            })??;
        }
        Ok(q)
    }

    /// Inverse kinematics: tooth tip (x, z) and bucket angle phi -> joint angles on the elbow-down branch
    /// (theta2 < 0, as along the levelling path), checked against the joint limits.
    pub fn inverse(&self, tip: V2, phi: f64) -> Result<[f64; 3]> {
        if !(tip[0].is_finite() && tip[1].is_finite() && phi.is_finite()) {
            return Err(SimError::Kinematics(format!(
                "non-finite target tip ({}, {}), phi {}",
                tip[0], tip[1], phi
            )));
        }
        let [l1, l2, l3] = self.lengths;
        let w = sub(tip, [l3 * phi.cos(), l3 * phi.sin()]);
        let d2 = dot(w, w);
        let c2 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if c2.abs() > 1.0 {
            return Err(SimError::Kinematics(format!(
                "tip ({:.4}, {:.4}) with phi {:.2} deg is unreachable: bucket pin at distance {:.4} m, reach [{:.4}, {:.4}] m",
                tip[0],
                tip[1],
                phi.to_degrees(),
                d2.sqrt(),
                (l1 - l2).abs(),
                l1 + l2
            )));
        }
        let q2 = -c2.acos();
        let q1 = w[1].atan2(w[0]) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
        let q3 = wrap(phi - q1 - q2);
        let q = [wrap(q1), q2, q3];
        self.check_limits(&q)?;
        Ok(q)
    }

    /// Error if any joint angle is outside its limits (names the joint, the value and the range, in degrees).
    pub fn check_limits(&self, q: &[f64; 3]) -> Result<()> {
        check_finite(q, "joint angles")?;
        for i in 0..3 {
            let [lo, hi] = self.limits[i];
            if q[i] < lo - 1e-12 || q[i] > hi + 1e-12 {
                return Err(SimError::Kinematics(format!(
                    "{} = {:.3} deg is outside its limits [{:.1}, {:.1}] deg (q = [{:.3}, {:.3}, {:.3}] deg)",
                    NAMES[i],
                    q[i].to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees(),
                    q[0].to_degrees(),
                    q[1].to_degrees(),
                    q[2].to_degrees()
                )));
            }
        }
        Ok(())
    }
}

/// Wrap an angle into (-pi, pi].
pub(crate) fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut x = a % two_pi;
    if x > std::f64::consts::PI {
        x -= two_pi;
    } else if x <= -std::f64::consts::PI {
        x += two_pi;
    }
    x
}

fn check_finite(v: &[f64; 3], what: &str) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(SimError::Shape(format!(
            "non-finite {what}: [{}, {}, {}]",
            v[0], v[1], v[2]
        )))
    }
}

/// Solve f(th) = target over [lo, hi] for a monotone f (value, derivative). Outer `Err` carries the reachable
/// range; inner `Err` is a kinematics failure of f itself.
#[allow(clippy::type_complexity)]
fn invert_monotone(
    f: &dyn Fn(f64) -> Result<(f64, f64)>,
    target: f64,
    [lo, hi]: [f64; 2],
) -> std::result::Result<Result<f64>, [f64; 2]> {
    let (flo, fhi) = match (f(lo), f(hi)) {
        (Ok(a), Ok(b)) => (a.0, b.0),
        (Err(e), _) | (_, Err(e)) => return Ok(Err(e)),
    };
    let (mn, mx) = (flo.min(fhi), flo.max(fhi));
    if target < mn - 1e-12 || target > mx + 1e-12 {
        return Err([mn, mx]);
    }
    let increasing = fhi > flo;
    let (mut a, mut b) = (lo, hi);
    let mut x = lo + (hi - lo) * (target - flo) / (fhi - flo);
    for _ in 0..100 {
        let (v, dv) = match f(x) {
            Ok(r) => r,
            Err(e) => return Ok(Err(e)),
        };
        let r = v - target;
        if r.abs() < 1e-13 {
            return Ok(Ok(x));
        }
        if (r < 0.0) == increasing {
            a = x;
        } else {
            b = x;
        }
        let newton = x - r / dv;
        x = if dv != 0.0 && newton > a && newton < b {
            newton
        } else {
            0.5 * (a + b)
        };
        if (b - a).abs() < 1e-15 {
            break;
        }
    }
    Ok(Ok(x))
}
