//! Kinematics: round trips, the levelling path's joint and cylinder ranges (docs/reference/boreks2201.md), the four-bar's moment
//! arm against finite differences and against its pin forces.

#![allow(clippy::needless_range_loop)]

use excavator_sim::config::Config;
use excavator_sim::kinematics::Kinematics;

fn kin() -> Kinematics {
    Kinematics::from_config(&Config::preset("paper").unwrap()).unwrap()
}

#[test]
fn forward_inverse_round_trip() {
    let k = kin();
    for &q in &[
        [0.3, -1.2, -0.8],
        [0.1, -0.6, -0.3],
        [0.5, -2.0, -1.2],
        [-0.4, -1.5, 0.3],
    ] {
        let (tip, phi) = k.tip(&q);
        let q2 = k.inverse(tip, phi).unwrap();
        for i in 0..3 {
            assert!((q[i] - q2[i]).abs() < 1e-10, "{q:?} -> {q2:?}");
        }
        let len = k.cylinder_lengths(&q).unwrap();
        let q3 = k.joint_angles_from_lengths(&len).unwrap();
        for i in 0..3 {
            assert!((q[i] - q3[i]).abs() < 1e-9, "{q:?} -> {q3:?}");
        }
    }
}

/// docs/reference/boreks2201.md quotes theta1 6.8..32.1, theta2 -120.2..-29.0, theta3 -77.8..-11.9 deg along the levelling path.
/// Those ends are reproduced by the line z = grade_z from x = 2.2 to x = 4.2 m; the toml's x_start = 4.0 m gives
/// 13.0 / -45.6 / -67.4 deg at the far end. Both are checked here (the discrepancy is in the reference notes).
#[test]
fn levelling_path_ranges_match_reference() {
    let cfg = Config::preset("paper").unwrap();
    let k = kin();
    let lv = &cfg.levelling;
    let phi = lv.phi_deg.to_radians();
    let (lo, hi, _, _) = ranges(&k, lv.x_end, 4.2, lv.grade_z, phi);
    let expect = [[6.8, 32.1], [-120.2, -29.0], [-77.8, -11.9]];
    for j in 0..3 {
        assert!(
            (lo[j] - expect[j][0]).abs() < 0.1,
            "joint {j}: {} vs {}",
            lo[j],
            expect[j][0]
        );
        assert!(
            (hi[j] - expect[j][1]).abs() < 0.1,
            "joint {j}: {} vs {}",
            hi[j],
            expect[j][1]
        );
    }
    let (lo, hi, llo, lhi) = ranges(&k, lv.x_end, lv.x_start, lv.grade_z, phi);
    let toml_path = [[12.98, 32.13], [-120.18, -45.57], [-67.41, -11.95]];
    for j in 0..3 {
        assert!((lo[j] - toml_path[j][0]).abs() < 0.01 && (hi[j] - toml_path[j][1]).abs() < 0.01);
        let r = k.length_ranges[j];
        assert!(
            llo[j] >= r[0] && lhi[j] <= r[1],
            "cylinder {j}: [{}, {}] not in {r:?}",
            llo[j],
            lhi[j]
        );
    }
}

type Ranges = ([f64; 3], [f64; 3], [f64; 3], [f64; 3]);

fn ranges(k: &Kinematics, xa: f64, xb: f64, z: f64, phi: f64) -> Ranges {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut llo = [f64::INFINITY; 3];
    let mut lhi = [f64::NEG_INFINITY; 3];
    for i in 0..=200 {
        let x = xa + (xb - xa) * i as f64 / 200.0;
        let q = k.inverse([x, z], phi).unwrap();
        let l = k.cylinder_lengths(&q).unwrap();
        for j in 0..3 {
            lo[j] = lo[j].min(q[j].to_degrees());
            hi[j] = hi[j].max(q[j].to_degrees());
            llo[j] = llo[j].min(l[j]);
            lhi[j] = lhi[j].max(l[j]);
        }
    }
    (lo, hi, llo, lhi)
}

#[test]
fn cylinder_lengths_monotone_and_within_range_over_joint_limits() {
    let k = kin();
    for j in 0..3 {
        let [a, b] = k.limits[j];
        let mut prev: Option<f64> = None;
        let mut sign = 0.0;
        for i in 0..=400 {
            let th = a + (b - a) * i as f64 / 400.0;
            let mut q = [0.2, -1.0, -0.5];
            q[j] = th;
            let l = k.cylinder_lengths(&q).unwrap()[j];
            let r = k.length_ranges[j];
            assert!(
                l > r[0] - 0.02 && l < r[1] + 0.02,
                "cyl {j} at {th}: {l} vs {r:?}"
            );
            if let Some(p) = prev {
                let s = (l - p).signum();
                if sign == 0.0 {
                    sign = s;
                }
                assert_eq!(s, sign, "cylinder {j} not monotone at {th}");
            }
            prev = Some(l);
        }
    }
}

#[test]
fn moment_arms_match_finite_differences_and_pin_forces() {
    let k = kin();
    let q = [0.3, -1.1, -0.7];
    let pose = k.forward(&q).unwrap();
    let h = 1e-6;
    for j in 0..3 {
        let mut qp = q;
        let mut qm = q;
        qp[j] += h;
        qm[j] -= h;
        let fd =
            (k.cylinder_lengths(&qp).unwrap()[j] - k.cylinder_lengths(&qm).unwrap()[j]) / (2.0 * h);
        assert!(
            (fd - pose.moment_arms[j]).abs() < 1e-7,
            "joint {j}: {fd} vs {}",
            pose.moment_arms[j]
        );
    }
    // Bucket: torque about L from the link force at K equals F * dL/dtheta3 (virtual work through the four-bar).
    let s = k.bucket_cylinder(q[2]).unwrap();
    let f = 1.0e4;
    let (on_bucket, on_j, on_g) = k.bucket.pin_forces(&s, f);
    let r = [s.k[0] - k.bucket.l[0], s.k[1] - k.bucket.l[1]];
    let torque = r[0] * on_bucket[1] - r[1] * on_bucket[0];
    assert!(
        (torque - f * s.dlength).abs() < 1e-6 * f,
        "{torque} vs {}",
        f * s.dlength
    );
    let sum = [
        on_bucket[0] + on_j[0] + on_g[0],
        on_bucket[1] + on_j[1] + on_g[1],
    ];
    assert!(sum[0].abs() < 1e-8 * f && sum[1].abs() < 1e-8 * f);
}

#[test]
fn unreachable_and_out_of_limits_are_errors() {
    let k = kin();
    let e = k.inverse([9.0, 0.0], 0.0).unwrap_err().to_string();
    assert!(e.contains("unreachable"), "{e}");
    let e = k.check_limits(&[0.0, 0.0, 0.0]).unwrap_err().to_string();
    assert!(e.contains("theta2"), "{e}");
    let e = k
        .joint_angles_from_lengths(&[3.0, 1.2, 1.5])
        .unwrap_err()
        .to_string();
    assert!(e.contains("boom"), "{e}");
    assert!(k.inverse([f64::NAN, 0.0], 0.0).is_err());
}

#[test]
fn levelling_reference_rates_match_finite_differences() {
    use excavator_sim::trajectory::Reference;
    let cfg = Config::preset("paper").unwrap();
    let dt = 1e-3;
    let r = Reference::levelling(&cfg, dt).unwrap();
    let k = kin();
    for i in (1..r.t.len() - 1).step_by(97) {
        for j in 0..3 {
            let fd = (r.q[i + 1][j] - r.q[i - 1][j]) / (2.0 * dt);
            let fdd = (r.qd[i + 1][j] - r.qd[i - 1][j]) / (2.0 * dt);
            assert!(
                (fd - r.qd[i][j]).abs() < 1e-5,
                "qd {i} {j}: {fd} vs {}",
                r.qd[i][j]
            );
            assert!(
                (fdd - r.qdd[i][j]).abs() < 1e-4,
                "qdd {i} {j}: {fdd} vs {}",
                r.qdd[i][j]
            );
        }
        let (tip, phi) = k.tip(&r.q[i]);
        assert!((tip[1] - cfg.levelling.grade_z).abs() < 1e-12);
        assert!((phi - cfg.levelling.phi_deg.to_radians()).abs() < 1e-12);
    }
    assert_eq!(r.qd[0], [0.0; 3]);
}
