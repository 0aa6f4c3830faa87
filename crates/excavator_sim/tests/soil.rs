//! Soil: the paper's force against its formula at a known depth and velocity, the cut leaving the grade behind,
//! the swept-area cap, and the FEE regression numbers of docs/reference/soil-and-hydraulics.md.

#![allow(clippy::needless_range_loop)]

use excavator_sim::config::{Config, FeeSoil, SoilModel};
use excavator_sim::soil::{fee, Soil};

#[test]
fn paper_force_matches_formula_at_known_depth_and_velocity() {
    let cfg = Config::preset("paper").unwrap();
    let mut soil = Soil::new(&cfg).unwrap();
    let ground = cfg.soil.terrain.ground_z;
    let h = 0.1;
    let v = [-0.2, 0.0];
    let tip = [3.0, ground - h];
    let f = soil.step(tip, v, [3.1, ground + 0.8]);
    let p = &cfg.soil.paper;
    let ft = p.k_c * p.b * h * (0.2f64 / cfg.soil.velocity_smoothing).tanh();
    // F_t opposes the velocity (+x here), F_n = psi F_t pushes up.
    assert!((f[0] - ft).abs() < 1e-9 * ft, "{f:?} vs {ft}");
    assert!((f[1] - p.psi * ft).abs() < 1e-9 * ft, "{f:?}");
    assert!((ft - 13_597.5).abs() < 1.0); // the paper's 13.6 kN
                                          // Moving on along the grade: same depth ahead, the surface behind is cut to the tooth path.
    let mut x = tip[0];
    for _ in 0..1000 {
        x += v[0] * 1e-3;
        let f2 = soil.step([x, tip[1]], v, [x + 0.1, ground + 0.8]);
        assert!((f2[0] - ft).abs() < 1e-6 * ft);
    }
    assert!((soil.terrain.height(2.9) - tip[1]).abs() < 1e-9);
    assert!((soil.terrain.height(x - 0.1) - ground).abs() < 1e-12);
    // At rest the smoothed force vanishes; above the ground there is none.
    assert_eq!(soil.step([x, tip[1]], [0.0, 0.0], [x, 0.0]), [0.0, 0.0]);
    assert_eq!(soil.step([x, ground + 0.2], v, [x, 0.0]), [0.0, 0.0]);
}

#[test]
fn swept_area_grows_with_the_cut_and_is_capped() {
    let mut cfg = Config::preset("paper").unwrap();
    cfg.soil.model = SoilModel::Swept;
    let mut soil = Soil::new(&cfg).unwrap();
    let ground = cfg.soil.terrain.ground_z;
    let v = [-0.2, 0.0];
    let mut x = 4.0;
    let mut last = [0.0; 2];
    for _ in 0..=100 {
        last = soil.step([x, ground - 0.1], v, [x, 0.0]);
        x -= 0.001;
    }
    // 0.1 m of travel at 0.1 m depth: A = 0.01 m^2.
    assert!(
        (soil.swept_area() - 0.01).abs() < 1e-9,
        "{}",
        soil.swept_area()
    );
    let k_s = cfg.soil.swept.as_ref().unwrap().k_s;
    let expect = k_s * cfg.soil.paper.b * 0.01 * (0.2f64 / 0.01).tanh();
    assert!((last[0] - expect).abs() < 1e-6 * expect);
    for _ in 0..10_000 {
        soil.step([x, ground - 0.1], v, [x, 0.0]);
        x -= 0.001;
        if x < -0.5 {
            break;
        }
    }
    let cap = cfg.machine.bucket_capacity / cfg.soil.paper.b;
    assert!((soil.swept_area() - cap).abs() < 1e-12);
}

#[test]
fn fee_regression_numbers() {
    let w = 0.75;
    let d = 0.1;
    // Stiff clay at rho = 60 deg: F about 13.4 kN, F_h about 13.8 kN.
    let s = FeeSoil::preset("stiff_clay").unwrap();
    let r = fee(&s, w, d, 60f64.to_radians(), 0.0);
    eprintln!(
        "stiff clay rho 60: F {:.0} N, F_h {:.0} N, F_v {:.0} N, beta {:.1} deg",
        r.f,
        r.f_h,
        r.f_v,
        r.beta.to_degrees()
    );
    assert!((r.f - 13.4e3).abs() < 0.03 * 13.4e3);
    assert!((r.f_h - 13.8e3).abs() < 0.03 * 13.8e3);
    // k_eq = F/(w d) and F_v/F_h at rho = 45 deg (table of docs/reference/soil-and-hydraulics.md).
    let table = [
        ("loose_sand", 2.2, 0.47),
        ("dense_sand", 3.4, 0.36),
        ("sandy_loam", 25.0, 0.26),
        ("silty_loam", 44.0, 0.30),
        ("firm_clay", 73.0, 0.36),
        ("stiff_clay", 141.0, 0.36),
    ];
    for (name, k_eq, ratio) in table {
        let s = FeeSoil::preset(name).unwrap();
        let r = fee(&s, w, d, 45f64.to_radians(), 0.0);
        let k = r.f / (w * d) / 1e3;
        let q = r.f_v / r.f_h;
        eprintln!("{name}: k_eq {k:.1} kPa (table {k_eq}), F_v/F_h {q:.2} (table {ratio})");
        assert!((k - k_eq).abs() < 0.05 * k_eq + 0.1, "{name}: {k}");
        assert!((q - ratio).abs() < 0.02, "{name}: {q}");
    }
}

#[test]
fn warm_started_fee_matches_the_full_search() {
    use excavator_sim::soil::fee_near;
    let s = FeeSoil::preset("firm_clay").unwrap();
    for rho in [30.0f64, 50.0, 70.0, 88.0] {
        let full = fee(&s, 0.75, 0.08, rho.to_radians(), 1e3);
        for hint in [full.beta - 0.05, full.beta + 0.08, 0.3, 1.4] {
            let near = fee_near(&s, 0.75, 0.08, rho.to_radians(), 1e3, hint);
            assert!(
                (near.f - full.f).abs() < 1e-6 * full.f,
                "rho {rho} hint {hint}: {} vs {}",
                near.f,
                full.f
            );
        }
    }
}

/// The force one step after a fresh start at `tip0`, moving to `tip1` with velocity `v`, and its velocity Jacobian.
fn second_step(cfg: &Config, v: [f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
    let ground = cfg.soil.terrain.ground_z;
    let mut soil = Soil::new(cfg).unwrap();
    soil.step([3.0, ground - 0.08], [-0.3, 0.0], [3.3, ground + 0.6]);
    let f = soil.step([2.98, ground - 0.085], v, [3.28, ground + 0.6]);
    (f, soil.velocity_jacobian())
}

#[test]
fn velocity_jacobian_matches_central_differences() {
    // The plant applies the soil force linearly implicitly through this Jacobian (stable at a 1 ms step), so
    // every model's analytic derivative is checked against the force law itself.
    for model in [SoilModel::Paper, SoilModel::Swept, SoilModel::Fee] {
        let mut cfg = Config::preset("paper").unwrap();
        cfg.soil.model = model;
        if model == SoilModel::Fee && cfg.soil.fee.is_none() {
            continue;
        }
        let s = cfg.soil.velocity_smoothing;
        for v in [
            [-0.3, 0.05],
            [-0.6 * s, -0.4 * s],
            [-2.0 * s, 0.7 * s],
            [-0.05, -0.2],
        ] {
            let (f, d) = second_step(&cfg, v);
            assert!(f.iter().any(|x| *x != 0.0), "{model:?}: no force");
            let speed = v[0].hypot(v[1]);
            let h = 1e-6 * speed;
            let mut worst: f64 = 0.0;
            let scale = d.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
            for j in 0..2 {
                let mut vp = v;
                let mut vm = v;
                vp[j] += h;
                vm[j] -= h;
                let fp = second_step(&cfg, vp).0;
                let fm = second_step(&cfg, vm).0;
                for i in 0..2 {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    worst = worst.max((fd - d[i][j]).abs());
                }
            }
            eprintln!(
                "{model:?} v {v:?}: |F| {:.1} N, |dF/dv| {scale:.3e}, error {worst:.2e}",
                f[0].hypot(f[1])
            );
            // Where the smoothing has saturated, dF/dv can vanish: measure against |F| / speed as well.
            let tol = 1e-5 * scale.max(f[0].hypot(f[1]) / speed);
            assert!(
                worst < tol,
                "{model:?} v {v:?}: error {worst:e} of {scale:e}"
            );
        }
    }
}
