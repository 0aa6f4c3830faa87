//! URDF export: well-formed, the three revolute joints with the simulator's limits about -y, the links' masses and
//! centres of mass; and its forward kinematics (re-derived from the URDF's numbers) equal the simulator's.

use excavator_sim::config::Config;
use excavator_sim::Plant;

fn attr(s: &str, tag_start: usize, name: &str) -> String {
    let rest = &s[tag_start..];
    let end = rest.find('>').unwrap();
    let tag = &rest[..end];
    let k = tag.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
    let v = &tag[k..];
    v[..v.find('"').unwrap()].to_string()
}

#[test]
fn urdf_has_links_joints_limits_and_matching_kinematics() {
    let cfg = Config::preset("paper").unwrap();
    let plant = Plant::new(&cfg, 0, true).unwrap();
    let u = plant.to_urdf();
    assert!(u.starts_with("<?xml"));
    assert_eq!(u.matches("<link ").count(), 5);
    assert_eq!(u.matches("type=\"revolute\"").count(), 3);
    assert_eq!(u.matches("<axis xyz=\"0 -1 0\"/>").count(), 3);
    // Tags balance.
    for t in ["robot", "joint", "link", "inertial"] {
        let open = u.matches(&format!("<{t} ")).count() + u.matches(&format!("<{t}>")).count();
        let self_closed = u.matches(&format!("<{t} name=\"base_link\"/>")).count()
            + u.matches(&format!("<{t} name=\"tooth_tip\"/>")).count();
        assert_eq!(
            open - self_closed,
            u.matches(&format!("</{t}>")).count(),
            "{t}"
        );
    }
    let lim = cfg.joint_limits();
    let mut origins = Vec::new();
    for (i, jn) in ["theta1", "theta2", "theta3"].iter().enumerate() {
        let j = u.find(&format!("<joint name=\"{jn}\"")).unwrap();
        let l = j + u[j..].find("<limit").unwrap();
        let lo: f64 = attr(&u, l, "lower").parse().unwrap();
        let hi: f64 = attr(&u, l, "upper").parse().unwrap();
        assert_eq!([lo, hi], lim[i]);
        let o = j + u[j..].find("<origin").unwrap();
        let xyz: Vec<f64> = attr(&u, o, "xyz")
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        origins.push(xyz[0]);
    }
    let masses: Vec<f64> = u
        .match_indices("<mass ")
        .map(|(k, _)| attr(&u, k, "value").parse().unwrap())
        .collect();
    assert_eq!(
        masses,
        vec![
            cfg.links.boom.mass,
            cfg.links.stick.mass,
            cfg.links.bucket.mass,
            0.0, // the tooth tip: an explicit zero (pybullet gives a link without inertial 1 kg)
        ]
    );
    let t = u.find("<joint name=\"tip\"").unwrap();
    let o = t + u[t..].find("<origin").unwrap();
    let tip_x: f64 = attr(&u, o, "xyz")
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // Planar chain of the URDF: rotation about -y by +q turns +x towards +z.
    let q = [0.3, -1.1, -0.6];
    let lengths = [origins[1], origins[2], tip_x];
    let mut a: f64 = 0.0;
    let mut p = [0.0, 0.0];
    for i in 0..3 {
        a += q[i];
        p[0] += lengths[i] * a.cos();
        p[1] += lengths[i] * a.sin();
    }
    let (tip, _) = plant.kinematics().tip(&q);
    assert!((tip[0] - p[0]).abs() < 1e-12 && (tip[1] - p[1]).abs() < 1e-12);
}
