//! `lqi-discrete` as a controller, outside the plant: the bumpless start with and without the disturbance estimate
//! (the first command is the held one although the model's static gain is not one, and with the estimate it stays
//! there while the machine does), the clamping anti-windup
//! (a limited joint neither integrates nor moves its disturbance estimate, so a persistent error no longer drives
//! the command), and a disturbance intensity of zero being the plain LQI.

use excavator_sim::config::{Config, JointModel};
use excavator_sim::controller::Controller;
use excavator_sim::lqi::{design, Lqi};
use excavator_sim::trajectory::Reference;

const PERIOD: f64 = 0.01;
/// Models of the valve machine's joints (m, b, c) with a static gain off one (c != 1), and dead times.
const MODELS: [JointModel; 3] = [
    JointModel {
        m: 2.2e-3,
        b: 0.075,
        c: 1.04,
    },
    JointModel {
        m: 6.9e-4,
        b: 0.062,
        c: 1.006,
    },
    JointModel {
        m: 2.2e-4,
        b: 0.048,
        c: 0.99,
    },
];
const TAU: [f64; 3] = [0.061, 0.028, 0.035];
const Q0: [f64; 3] = [-0.3, -1.6, -1.2];

fn config(input_disturbance_psd: f64) -> Config {
    let mut cfg = Config::preset("realistic").unwrap();
    let mut w = cfg.lqi.clone().unwrap_or_default();
    w.input_disturbance_psd = [input_disturbance_psd; 3];
    cfg.lqi = Some(w);
    cfg
}

/// At rest at Q0 for two seconds.
fn rest() -> Reference {
    let t: Vec<f64> = (0..=200).map(|k| k as f64 * PERIOD).collect();
    let n = t.len();
    Reference::new(t, vec![Q0; n], vec![[0.0; 3]; n], vec![[0.0; 3]; n]).unwrap()
}

fn controller(psd: f64) -> Lqi {
    Lqi::new(&config(psd), &MODELS, &TAU, None, PERIOD).unwrap()
}

#[test]
fn the_first_command_is_the_held_one_with_and_without_the_disturbance_estimate() {
    let reference = rest();
    for psd in [0.0, 1e-4] {
        let mut c = controller(psd);
        c.reset(0.0, &Q0, &reference).unwrap();
        let u = c.control(0.0, &Q0, &reference);
        for i in 0..3 {
            assert!(
                (u[i] - Q0[i]).abs() < 1e-12,
                "psd {psd}, joint {i}: {} vs {}",
                u[i],
                Q0[i]
            );
        }
    }
}

#[test]
fn at_rest_the_disturbance_estimate_holds_the_command_where_the_plain_lqi_moves_it() {
    // The machine holds still at Q0 under the held command Q0; the models say the rest input is c Q0. The
    // disturbance estimate carries the difference, so nothing moves; the plain LQI's filter explains the
    // difference by a state the model cannot hold, and its command walks off until the integrator sees an error.
    let reference = rest();
    let settle = |psd: f64| {
        let mut c = controller(psd);
        c.reset(0.0, &Q0, &reference).unwrap();
        let mut u = [0.0; 3];
        for k in 0..100 {
            u = c.control(k as f64 * PERIOD, &Q0, &reference);
        }
        u
    };
    let (plain, dob) = (settle(0.0), settle(1e-4));
    for i in 0..3 {
        assert!(
            (dob[i] - Q0[i]).abs() < 1e-9,
            "joint {i} moved to {}",
            dob[i]
        );
    }
    // The boom, whose static gain is 4 % off, moves by millimetres at the tip.
    assert!((plain[0] - Q0[0]).abs() > 1e-3, "{}", plain[0]);
}

#[test]
fn a_limited_joint_stops_integrating_and_holds_its_disturbance_estimate() {
    let reference = rest();
    // The machine stays 5 mrad short of the reference (a valve at full stroke cannot do better).
    let y = [Q0[0] - 5e-3, Q0[1] - 5e-3, Q0[2] - 5e-3];
    for psd in [0.0, 1e-4] {
        let run = |limited: bool| {
            let mut c = controller(psd);
            c.reset(0.0, &Q0, &reference).unwrap();
            c.actuator_limited([limited; 3]);
            (0..200)
                .map(|k| c.control(k as f64 * PERIOD, &y, &reference))
                .collect::<Vec<_>>()
        };
        let (free, clamped) = (run(false), run(true));
        for i in 0..3 {
            // Clamped: the filter's own states settle and the command with them.
            let settled = (clamped[199][i] - clamped[198][i]).abs();
            assert!(
                settled < 1e-9,
                "psd {psd}, joint {i}: still moving by {settled}"
            );
            // Free: the integral (and the disturbance estimate) keep pushing.
            let pushing = (free[199][i] - free[198][i]).abs();
            assert!(pushing > 1e-6, "psd {psd}, joint {i}: {pushing}");
            assert!((free[199][i] - Q0[i]).abs() > (clamped[199][i] - Q0[i]).abs());
        }
    }
}

#[test]
fn an_intensity_of_zero_is_the_plain_lqi_and_the_regulator_does_not_depend_on_it() {
    let plain = design(&config(0.0), &MODELS, &TAU, None, PERIOD).unwrap();
    let dob = design(&config(1e-4), &MODELS, &TAU, None, PERIOD).unwrap();
    for (p, d) in plain.iter().zip(&dob) {
        assert_eq!(p.design.estimator.disturbances, 0);
        assert_eq!(p.design.estimator.a, p.design.model.a);
        assert_eq!(d.design.estimator.disturbances, 1);
        assert_eq!(p.design.k_x, d.design.k_x);
        assert_eq!(p.design.k_i, d.design.k_i);
    }
}
