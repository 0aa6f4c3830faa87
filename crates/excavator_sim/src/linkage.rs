//! Owns the bucket four-bar (cylinder G -> H, rocker J-H on the stick, link H-K to the bucket): its exact closed-form
//! position solution, the cylinder length as a function of the bucket angle theta3, the velocity ratio
//! dL/dtheta3 (the moment arm by virtual work) and the static forces on the pins. All points in the stick frame.

use crate::config::BucketCylinder;
use crate::error::{Result, SimError};

pub(crate) type V2 = [f64; 2];

#[inline]
pub(crate) fn sub(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
pub(crate) fn add(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
pub(crate) fn scale(a: V2, s: f64) -> V2 {
    [a[0] * s, a[1] * s]
}
#[inline]
pub(crate) fn dot(a: V2, b: V2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
pub(crate) fn norm(a: V2) -> f64 {
    a[0].hypot(a[1])
}
/// The vector turned +90 deg: the velocity of a point at `a` from its pivot per unit angular rate.
#[inline]
pub(crate) fn perp(a: V2) -> V2 {
    [-a[1], a[0]]
}
/// 2-D cross product (z component).
#[inline]
pub(crate) fn cross(a: V2, b: V2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
#[inline]
pub(crate) fn rot(a: V2, angle: f64) -> V2 {
    rot_sin_cos(a, angle.sin_cos())
}
/// Absolute link angles of the arm from its joint angles (boom absolute, stick and bucket relative).
#[inline]
pub(crate) fn absolute_angles(q: &[f64; 3]) -> [f64; 3] {
    [q[0], q[0] + q[1], q[0] + q[1] + q[2]]
}
/// `rot` with the angle's (sin, cos) already computed.
#[inline]
pub(crate) fn rot_sin_cos(a: V2, (s, c): (f64, f64)) -> V2 {
    [c * a[0] - s * a[1], s * a[0] + c * a[1]]
}

/// The four-bar geometry, in the stick frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BucketLinkage {
    /// G: cylinder base on the stick
    pub g: V2,
    /// J: rocker pivot on the stick
    pub j: V2,
    /// L: bucket pin on the stick, (stick_length, 0)
    pub l: V2,
    /// K in the bucket frame
    pub k_bucket: V2,
    pub rocker: f64,
    pub link: f64,
}

/// The solved linkage at one bucket angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkageState {
    /// Points in the stick frame.
    pub h: V2,
    pub k: V2,
    /// Cylinder length |H - G|, m.
    pub length: f64,
    /// dL/dtheta3, m/rad: the cylinder force F produces the bucket torque F * dlength.
    pub dlength: f64,
    /// Rocker rate per unit bucket rate, d(angle of J->H)/dtheta3.
    pub rocker_ratio: f64,
}

impl BucketLinkage {
    pub fn from_config(c: &BucketCylinder, stick_length: f64) -> Self {
        BucketLinkage {
            g: c.base,
            j: c.rocker_pivot,
            l: [stick_length, 0.0],
            k_bucket: c.bucket_pin,
            rocker: c.rocker_length,
            link: c.link_length,
        }
    }

    /// Exact position solution at bucket angle `theta3` (relative to the stick).
    pub fn solve(&self, theta3: f64) -> Result<LinkageState> {
        let k = add(self.l, rot(self.k_bucket, theta3));
        let jk = sub(k, self.j);
        let d = norm(jk);
        let cos_a =
            (d * d + self.rocker * self.rocker - self.link * self.link) / (2.0 * d * self.rocker);
        if d.is_nan() || d <= 0.0 || !cos_a.is_finite() || cos_a.abs() > 1.0 {
            return Err(SimError::Kinematics(format!(
                "bucket four-bar cannot close at theta3 = {:.4} rad ({:.2} deg): |J-K| = {d:.4} m, rocker {} m, link {} m",
                theta3,
                theta3.to_degrees(),
                self.rocker,
                self.link
            )));
        }
        // H on the G side (z > 0 of the stick frame): J->K turned counter-clockwise by alpha.
        let alpha = cos_a.acos();
        let h = add(self.j, scale(rot(jk, alpha), self.rocker / d));
        let gh = sub(h, self.g);
        let length = norm(gh);
        // Velocity analysis: K moves about L at unit rate; H moves about J at w_r; |H-K| is rigid.
        let v_k = perp(sub(k, self.l));
        let hk = sub(h, k);
        let denom = dot(perp(sub(h, self.j)), hk);
        if denom.abs() < 1e-9 {
            return Err(SimError::Kinematics(format!(
                "bucket four-bar at a toggle (singular) position at theta3 = {theta3:.4} rad"
            )));
        }
        let w_r = dot(v_k, hk) / denom;
        let v_h = scale(perp(sub(h, self.j)), w_r);
        let dlength = dot(gh, v_h) / length;
        Ok(LinkageState {
            h,
            k,
            length,
            dlength,
            rocker_ratio: w_r,
        })
    }

    /// Forces on the bodies (stick frame) produced by a cylinder force `f` (N, positive pushes G and H apart):
    /// returns (force on the bucket at K, force on the stick at J, force on the stick at G). The massless rocker is
    /// in equilibrium, so the three sum to zero and the bucket torque about L equals `f * dlength`.
    pub fn pin_forces(&self, s: &LinkageState, f: f64) -> (V2, V2, V2) {
        let u_gh = scale(sub(s.h, self.g), 1.0 / s.length);
        let u_kh = scale(sub(s.h, s.k), 1.0 / self.link);
        // Rocker moment about J: (H-J) x (f u_gh) + (H-J) x (t u_kh) = 0, t = link compression (the compressed
        // link pushes H away from K).
        let r = sub(s.h, self.j);
        let t = -cross(r, scale(u_gh, f)) / cross(r, u_kh);
        let on_bucket = scale(u_kh, -t); // the compressed link pushes K away from H
        let on_rocker_from_cyl = scale(u_gh, f);
        let on_rocker_from_link = scale(u_kh, t);
        // Pivot reaction on the rocker balances it; the stick receives its opposite.
        let on_stick_j = add(on_rocker_from_cyl, on_rocker_from_link);
        let on_stick_g = scale(u_gh, -f);
        (on_bucket, on_stick_j, on_stick_g)
    }
}
