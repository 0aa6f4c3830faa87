//! Mechanics and actuators: pendulum period, energy conservation of the passive frictionless arm (both backends, and
//! rapier against the closed-form model), static cylinder forces against gravity over the moment arm, a 60 s hold
//! with valve hydraulics at the default step, the paper servo's step response.

#![allow(clippy::needless_range_loop)]

use excavator_sim::config::{ArmBackend, Config, SoilModel};
use excavator_sim::Plant;

fn free_limits(cfg: &mut Config) {
    cfg.joint_limits_deg.theta1 = [-360.0, 360.0];
    cfg.joint_limits_deg.theta2 = [-360.0, 360.0];
    cfg.joint_limits_deg.theta3 = [-360.0, 360.0];
}

fn quiet(name: &str) -> Config {
    let mut cfg = Config::preset(name).unwrap();
    cfg.noise.enabled = false;
    cfg.soil.model = SoilModel::None;
    cfg
}

#[test]
fn single_pendulum_small_angle_period() {
    for backend in [ArmBackend::Analytic, ArmBackend::Rapier] {
        let mut cfg = quiet("paper");
        free_limits(&mut cfg);
        cfg.simulation.backend = backend;
        // rapier's unoptimised pipeline is slow in debug tests: a coarser step keeps this test short.
        if backend == ArmBackend::Rapier {
            cfg.simulation.dt = 5e-4;
        }
        // Stick and bucket reduced to negligible point masses at their pins: the boom is a physical pendulum.
        for l in [&mut cfg.links.stick, &mut cfg.links.bucket] {
            l.mass = 1e-3;
            l.com = [0.0, 0.0];
            l.inertia_com = 1e-6;
        }
        let b = cfg.links.boom.clone();
        let d = b.com[0].hypot(b.com[1]);
        let i_o = b.inertia_com + b.mass * d * d;
        let g = cfg.simulation.gravity;
        let period = 2.0 * std::f64::consts::PI * (i_o / (b.mass * g * d)).sqrt();
        let mut plant = Plant::new(&cfg, 0, true).unwrap();
        // Hanging equilibrium: the COM straight below O.
        let eq = -std::f64::consts::FRAC_PI_2 - b.com[1].atan2(b.com[0]);
        let amp = 0.01;
        plant.reset(&[eq + amp, -0.5, 0.0], None).unwrap();
        // Time the upward zero crossings of (q - eq).
        let mut prev = amp;
        let mut crossings = Vec::new();
        let dt = plant.dt();
        while plant.t() < 2.2 * period {
            plant.step(None, 1).unwrap();
            let x = plant.q()[0] - eq;
            if prev < 0.0 && x >= 0.0 {
                crossings.push(plant.t() - dt * x / (x - prev));
            }
            prev = x;
        }
        assert!(crossings.len() >= 2);
        let measured =
            (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
        let err = (measured - period).abs() / period;
        eprintln!(
            "{backend:?}: pendulum period {measured:.6} s vs {period:.6} s, rel. error {err:.2e}"
        );
        assert!(err < 1e-3, "{backend:?}: {measured} vs {period}");
    }
}

/// The free, frictionless swing from [-1.0, 0.4, 0.3] rad over 5 s at step `dt`: the largest energy error over
/// the swing energy (above the hanging rest state), sampled every `every` steps, and the final joint angles.
fn free_swing_energy_drift(backend: ArmBackend, dt: f64, every: usize) -> (f64, [f64; 3]) {
    let mut cfg = quiet("paper");
    free_limits(&mut cfg);
    cfg.simulation.backend = backend;
    cfg.simulation.dt = dt;
    let mut plant = Plant::new(&cfg, 0, true).unwrap();
    plant.reset(&[-1.0, 0.4, 0.3], None).unwrap();
    let e0 = plant.energy();
    let hang = plant
        .arm_model()
        .energy(&[-std::f64::consts::FRAC_PI_2, 0.0, 0.0], &[0.0; 3]);
    let scale = e0 - hang.min(e0);
    let mut worst: f64 = 0.0;
    while plant.t() < 5.0 - 0.5 * dt {
        plant.step(None, every).unwrap();
        worst = worst.max((plant.energy() - e0).abs());
    }
    (worst / scale, plant.q())
}

#[test]
fn passive_frictionless_arm_conserves_energy() {
    let mut finals = Vec::new();
    for backend in [ArmBackend::Analytic, ArmBackend::Rapier] {
        // The check is on the integrators at a stated step (semi-implicit Euler's energy error is O(dt)); the
        // paper preset's default step (1e-3 s) drifts more; docs/design.md, "Physics step", gives the numbers.
        let dt = if backend == ArmBackend::Rapier {
            2.5e-4
        } else {
            1e-4
        };
        let (drift, q) = free_swing_energy_drift(backend, dt, 4);
        eprintln!(
            "{backend:?}: max energy error {:.4} % of the swing energy",
            100.0 * drift
        );
        assert!(drift < 1e-3, "{backend:?}: drift {drift}");
        finals.push(q);
    }
    // The two backends integrate the same equations.
    eprintln!("analytic {:?} rapier {:?}", finals[0], finals[1]);
}

/// The energy error of the free swing is the integrator's, first order in the step: ten times the step gives
/// about ten times the error on both backends (a modelling error, say a wrong velocity-product term, would not
/// shrink with the step). At the paper preset's 1 ms default the drift is 0.23-0.26 % of the swing energy.
#[test]
fn passive_arm_energy_error_is_first_order_in_the_step() {
    for backend in [ArmBackend::Analytic, ArmBackend::Rapier] {
        let (coarse, _) = free_swing_energy_drift(backend, 1e-3, 1);
        let (fine, _) = free_swing_energy_drift(backend, 1e-4, 1);
        let order = (coarse / fine).log10();
        eprintln!("{backend:?}: energy drift {coarse:.2e} at 1 ms, {fine:.2e} at 0.1 ms, order {order:.3}");
        assert!(fine < 5e-4, "{backend:?}: {fine}");
        assert!((0.9..1.1).contains(&order), "{backend:?}: order {order}");
    }
}

#[test]
fn rapier_and_closed_form_model_agree() {
    // 0.3 s of free fall from a pose. At 0.1 ms the two backends agree to 1e-4 rad; at the paper preset's default
    // 1 ms step each is within 1e-3 rad of the 0.1 ms solution (first-order integrators; rapier's position update
    // differs from semi-implicit Euler in detail, so the two differ by 2.6e-4 rad there).
    let fall = |backend, dt: f64| {
        let mut cfg = quiet("paper");
        cfg.simulation.backend = backend;
        cfg.simulation.dt = dt;
        let mut plant = Plant::new(&cfg, 0, true).unwrap();
        plant.reset(&[0.3, -1.2, -0.8], None).unwrap();
        plant.step(None, (0.3 / dt).round() as usize).unwrap();
        plant.q()
    };
    let fine = [
        fall(ArmBackend::Analytic, 1e-4),
        fall(ArmBackend::Rapier, 1e-4),
    ];
    for i in 0..3 {
        assert!((fine[0][i] - fine[1][i]).abs() < 1e-4, "{fine:?}");
    }
    for backend in [ArmBackend::Analytic, ArmBackend::Rapier] {
        let coarse = fall(backend, 1e-3);
        eprintln!(
            "{backend:?} at 1 ms: {coarse:?}, analytic at 0.1 ms: {:?}",
            fine[0]
        );
        for i in 0..3 {
            assert!(
                (coarse[i] - fine[0][i]).abs() < 1e-3,
                "{backend:?}: {coarse:?}"
            );
        }
    }
}

#[test]
fn static_cylinder_forces_equal_gravity_torque_over_moment_arm() {
    // Valve hydraulics: after settling, p_A A_A - p_B A_B carries the gravity torque through the moment arm.
    let cfg = quiet("realistic");
    let mut plant = Plant::new(&cfg, 0, false).unwrap();
    let q0 = [0.35, -1.3, -0.6];
    plant.reset(&q0, None).unwrap();
    plant.step(None, 20000).unwrap();
    let q = plant.q();
    let pose = plant.kinematics().forward(&q).unwrap();
    let g = plant.arm_model().gravity_torques(&q);
    let f = plant.rod_forces();
    for i in 0..3 {
        let expect = g[i] / pose.moment_arms[i];
        eprintln!(
            "cylinder {i}: force {:.1} N, gravity/arm {:.1} N, q drift {:.2e}",
            f[i],
            expect,
            q[i] - q0[i]
        );
        assert!(
            (f[i] - expect).abs() < 0.01 * expect.abs() + 50.0,
            "cyl {i}: {} vs {expect}",
            f[i]
        );
        assert!((q[i] - q0[i]).abs() < 5e-3);
    }
    // rapier holds still under exactly those torques.
    let mut cfg = quiet("paper");
    cfg.simulation.backend = ArmBackend::Rapier;
    let mut arm = excavator_sim::arm::Arm::new(&cfg).unwrap();
    arm.set_state(&q0, &[0.0; 3]).unwrap();
    let g = arm.model().gravity_torques(&q0);
    for _ in 0..2000 {
        arm.step(1e-4, &g);
    }
    for i in 0..3 {
        assert!((arm.q()[i] - q0[i]).abs() < 1e-6, "{:?}", arm.q());
    }
}

#[test]
fn valve_hydraulics_hold_60_s_at_default_step() {
    let mut cfg = Config::preset("realistic").unwrap();
    cfg.simulation.backend = ArmBackend::Analytic;
    let mut plant = Plant::new(&cfg, 7, false).unwrap();
    let q0 = plant.q();
    let n = (60.0 / plant.dt()).round() as usize;
    plant.step(None, n).unwrap();
    let q = plant.q();
    let p = plant.pressures();
    eprintln!(
        "after 60 s: q - q0 = {:?}, pressures {:?}",
        [q[0] - q0[0], q[1] - q0[1], q[2] - q0[2]],
        p
    );
    for i in 0..3 {
        assert!((q[i] - q0[i]).abs() < 0.02);
    }
    assert!(p
        .iter()
        .all(|x| x.is_finite() && *x >= 0.0 && *x <= cfg.hydraulics.relief_pressure));
}

#[test]
fn paper_servo_step_response_matches_table1() {
    // A 0.01 rad step on each joint alone: rise to 63 % and overshoot of omega^2/(s^2 + 2 zeta omega s + omega^2).
    let cfg = quiet("paper");
    for j in 0..3 {
        let mut plant = Plant::new(&cfg, 0, false).unwrap();
        let q0 = plant.q();
        let mut qd = q0;
        qd[j] += 0.01;
        plant.set_joint_command(&qd).unwrap();
        let mut peak: f64 = 0.0;
        let mut t63 = None;
        while plant.t() < 0.2 {
            plant.step(None, 1).unwrap();
            let x = (plant.q()[j] - q0[j]) / 0.01;
            peak = peak.max(x);
            if t63.is_none() && x >= 1.0 - (-1f64).exp() {
                t63 = Some(plant.t());
            }
        }
        let w = cfg.hydraulics.servo.as_ref().unwrap().omega_n[j];
        // For zeta = 1, 1 - (1 + w t) e^{-w t} = 0.632 at w t = 2.146.
        let t63 = t63.unwrap();
        eprintln!(
            "joint {j}: t63 {t63:.5} s (critically damped model {:.5}), peak {peak:.4}",
            2.146 / w
        );
        assert!((t63 - 2.146 / w).abs() < 0.15 * 2.146 / w);
        assert!(peak < 1.02);
        assert!((plant.q()[j] - qd[j]).abs() < 2e-4);
    }
}

#[test]
fn valve_pressures_stay_bounded_at_a_ten_times_coarser_step() {
    // The backward-Euler chamber update does not need the step to resolve the oil's stiffness.
    let mut cfg = Config::preset("realistic").unwrap();
    cfg.simulation.dt = 1e-3;
    let mut plant = Plant::new(&cfg, 3, false).unwrap();
    let q0 = plant.q();
    plant.step(None, 10_000).unwrap();
    let p = plant.pressures();
    assert!(p
        .iter()
        .all(|x| x.is_finite() && *x >= 0.0 && *x <= cfg.hydraulics.relief_pressure));
    for i in 0..3 {
        assert!((plant.q()[i] - q0[i]).abs() < 0.02);
    }
}

#[test]
fn sampled_servo_places_the_exact_poles_and_first_sample() {
    use excavator_sim::hydraulics::SampledServo;
    // Against the closed forms: poles exp(s dt) of s^2 + 2 zeta omega s + omega^2, and the first sample of the
    // unit step response of the sampled loop (dt^2 k_p alpha) equal to the continuous step response at dt.
    for (omega, zeta) in [(94.1346, 0.94403), (100.0, 1.0), (50.0, 1.5), (20.0, 0.3)] {
        for dt in [1e-5, 1e-4, 1e-3, 1e-2] {
            let g = SampledServo::new(omega, zeta, dt);
            let tr = 2.0 - dt * g.k_d - dt * dt * g.k_p;
            let det = 1.0 - dt * g.k_d;
            let sigma = zeta * omega;
            let (sum, product, first) = if zeta < 1.0 {
                let wd = omega * (1.0 - zeta * zeta).sqrt();
                let e = (-sigma * dt).exp();
                (
                    2.0 * e * (wd * dt).cos(),
                    e * e,
                    1.0 - e * ((wd * dt).cos() + sigma / wd * (wd * dt).sin()),
                )
            } else if zeta == 1.0 {
                let e = (-omega * dt).exp();
                (2.0 * e, e * e, 1.0 - e * (1.0 + omega * dt))
            } else {
                let r = omega * (zeta * zeta - 1.0).sqrt();
                let (z1, z2) = (((-sigma + r) * dt).exp(), ((-sigma - r) * dt).exp());
                // Step response 1 + (s2 e^{s1 t} - s1 e^{s2 t}) / (s1 - s2).
                let (s1, s2) = (-sigma + r, -sigma - r);
                (z1 + z2, z1 * z2, 1.0 + (s2 * z1 - s1 * z2) / (s1 - s2))
            };
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-6);
            assert!(
                close(tr, sum),
                "omega {omega} zeta {zeta} dt {dt}: trace {tr} vs {sum}"
            );
            assert!(close(det, product), "det {det} vs {product}");
            assert!(
                (dt * dt * g.k_p * g.alpha - first).abs() <= 1e-9 * first.max(1e-12) + 1e-15,
                "omega {omega} zeta {zeta} dt {dt}: first sample {} vs {first}",
                dt * dt * g.k_p * g.alpha
            );
        }
        // Finite at the far end of the configuration's ranges (cosh would overflow there).
        for (w, z) in [(1e4, 10.0), (1e4, 0.01), (1e-2, 10.0)] {
            let g = SampledServo::new(w, z, 1e-2);
            assert!(
                g.k_p.is_finite() && g.k_d.is_finite() && g.alpha.is_finite(),
                "{w} {z}: {g:?}"
            );
        }
        // The continuous limit.
        let g = SampledServo::new(omega, zeta, 1e-6);
        assert!((g.k_p / (omega * omega) - 1.0).abs() < 1e-3, "{g:?}");
        assert!((g.k_d / (2.0 * zeta * omega) - 1.0).abs() < 1e-3, "{g:?}");
        assert!((g.alpha - 0.5).abs() < 1e-3, "{g:?}");
    }
}

/// Boom pressures after `reset` and in the middle of a slow rod ramp (+1 extends), realistic preset, analytic arm.
fn boom_pressures_hold_and_ramp(area_matched: bool, direction: f64) -> ([f64; 2], [f64; 2]) {
    let mut cfg = quiet("realistic");
    cfg.simulation.backend = ArmBackend::Analytic;
    let valve = cfg.hydraulics.valve.as_mut().unwrap();
    valve.area_matched_edges = area_matched;
    valve.leakage = 0.0; // the leak across the piston shifts the balance by a few per cent of the flow
    let mut plant = Plant::new(&cfg, 0, false).unwrap();
    plant.reset(&[0.35, -1.3, -0.6], None).unwrap();
    let p = plant.pressures();
    let hold = [p[0], p[1]];
    let mut u = plant.cylinder_lengths().unwrap();
    let (speed, dt) = (0.02, plant.dt());
    let steps = (1.0 / dt) as usize;
    let mut mean = [0.0; 2];
    for k in 0..steps {
        u[0] += direction * speed * dt;
        plant.step(Some(&u), 1).unwrap();
        // the last 0.3 s, once the loop follows the ramp at constant speed
        if k >= steps * 7 / 10 {
            let p = plant.pressures();
            mean[0] += p[0] / (steps - steps * 7 / 10) as f64;
            mean[1] += p[1] / (steps - steps * 7 / 10) as f64;
        }
    }
    (hold, mean)
}

#[test]
fn valve_holds_at_the_null_pressures_and_area_matched_edges_keep_them_in_slow_motion() {
    // The hold: p_A + p_B = p_S + p_T (the null of a valve whose ports balance their supply and tank edges), with
    // the force balance. In steady motion an area-matched valve keeps exactly that sum (A_A v = K x sqrt(p_S - p_A)
    // and A_B v = (A_B / A_A) K x sqrt(p_B - p_T) give p_S - p_A = p_B - p_T), so the pressures move only by the
    // friction force; four equal edges push both chambers up by several MPa in one direction of motion.
    let cfg = quiet("realistic");
    let sum = cfg.hydraulics.relief_pressure + cfg.hydraulics.tank_pressure;
    for direction in [1.0, -1.0] {
        let (hold, moving) = boom_pressures_hold_and_ramp(true, direction);
        eprintln!("matched, direction {direction}: hold {hold:?}, moving {moving:?}");
        assert!((hold[0] + hold[1] - sum).abs() < 1e-6 * sum, "{hold:?}");
        assert!((moving[0] + moving[1] - sum).abs() < 0.2e6, "{moving:?}");
    }
    let (_, moving) = boom_pressures_hold_and_ramp(false, -1.0);
    eprintln!("equal edges, retracting: {moving:?}");
    assert!(moving[0] + moving[1] - sum > 2e6, "{moving:?}");
}
