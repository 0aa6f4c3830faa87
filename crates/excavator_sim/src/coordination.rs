//! Owns the coordination of `lqi-discrete`'s three joints through the tooth tip (`[lqi] coordination`).
//!
//! The levelling scores the tip's (x, z) only, so the three joints have one redundant direction (the bucket's
//! attitude, the sum of the joint angles), and the slow boom's error could be taken up by the faster stick and
//! bucket. Two ways of doing so, beside the per-joint design:
//!
//! * `task`: one LQI on the three joints' delay-augmented models side by side (each joint's own filter, as in the
//!   per-joint design; only the regulator is coupled). The joint-angle weight is the per-joint one plus
//!   `J' diag(1/e_x^2, 1/e_z^2) J` and the integrators' weight the per-joint one plus `J' diag(1/i_x^2, 1/i_z^2) J`
//!   (J the tip's 2 x 3 Jacobian at the reference): the tip's error is weighted, and the optimiser chooses which
//!   joint removes it; the per-joint terms keep the redundant direction bounded and the Riccati equation regular.
//!   The rates and the efforts keep their per-joint weights. J changes along the pass (the boom's z authority from
//!   4.0 to 2.2 m/rad, the stick's from 1.4 to -0.1), so the gains are designed at [`KNOTS`] instants of the pass
//!   and interpolated linearly in time between them. The integrators stay per joint (in joint angles), so that the
//!   clamping anti-windup of a limited joint and the bumpless start are the per-joint design's.
//! * `redistribute`: the per-joint design, and each sample the boom's measured angle error (against the reference
//!   it measured, low-passed) is cancelled at the tip by reference corrections of the stick and the bucket,
//!   `J_{23} dq_{23} = -J_1 e_1` (both tip coordinates), each bounded by `redistribution_limit`. The boom's loop
//!   is untouched and nothing feeds back from the stick and bucket to the boom, so every loop keeps its margins.
//!
//! The coupled design's margins are loop-at-a-time: each joint's loop broken at its input with the other two
//! closed, at every knot of the schedule (the smallest reported).

use lqg_core::delay::{DelayedLqi, DelayedModel, EstimatorModel};
use lqg_core::gains::lqi;
use lqg_core::margins::{loop_margins, Margins};
use nalgebra::{DMatrix, DVector};

use crate::config::Lqi as Weights;
use crate::error::{Result, SimError};
use crate::kinematics::Kinematics;
use crate::lqi::JointLqi;
use crate::trajectory::Reference;

/// Instants of the task design's schedule, evenly over the reference (11: every second of a 10 s pass, where the
/// Jacobian's entries change by at most 0.2 m/rad).
pub const KNOTS: usize = 11;

/// Time constant of the low-pass on the boom's measured error that `redistribute` hands on (s): it passes the
/// boom's swing in the cut (periods of about 2 s) and takes the 1 mrad sensor noise down to about 0.3 mrad.
pub const REDISTRIBUTION_FILTER: f64 = 0.05;

/// The tip's Jacobian at `q` as a 2 x 3 matrix: joint-angle errors to the tip's (x, z) error.
pub fn tip_jacobian(kin: &Kinematics, q: &[f64; 3]) -> DMatrix<f64> {
    let j = kin.tip_jacobian(q);
    DMatrix::from_row_slice(
        2,
        3,
        &[j[0][0], j[0][1], j[0][2], j[1][0], j[1][1], j[1][2]],
    )
}

/// Where each joint's augmented state starts in the stacked state (and the total order last).
pub fn offsets(joints: &[JointLqi; 3]) -> [usize; 4] {
    let mut o = [0; 4];
    for i in 0..3 {
        o[i + 1] = o[i] + joints[i].design.model.order();
    }
    o
}

fn block_diagonal(blocks: [&DMatrix<f64>; 3]) -> DMatrix<f64> {
    let rows: usize = blocks.iter().map(|b| b.nrows()).sum();
    let cols: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = DMatrix::zeros(rows, cols);
    let (mut r, mut c) = (0, 0);
    for b in blocks {
        out.view_mut((r, c), b.shape()).copy_from(b);
        r += b.nrows();
        c += b.ncols();
    }
    out
}

/// The three joints' augmented models side by side.
fn stacked(joints: &[JointLqi; 3]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let m = joints.each_ref().map(|j| &j.design.model);
    (
        block_diagonal(m.map(|m| &m.a)),
        block_diagonal(m.map(|m| &m.b)),
        block_diagonal(m.map(|m| &m.c)),
    )
}

/// The coupled regulator at one pose: `u = -K_x x - K_i z` on the stacked augmented state `x` and the per-joint
/// integrators `z`.
#[derive(Debug, Clone)]
pub struct TaskGain {
    pub k_x: DMatrix<f64>,
    pub k_i: DMatrix<f64>,
}

/// The task-space LQI at the pose `q` (see the module's documentation).
pub fn task_gain(joints: &[JointLqi; 3], w: &Weights, j_tip: &DMatrix<f64>) -> Result<TaskGain> {
    let (a, b, c) = stacked(joints);
    let o = offsets(joints);
    let n = o[3];
    // The per-joint design's weights plus the tip's (x, z) through J.
    let weight = |joint: &[f64; 3], tip: [f64; 2]| {
        let d = DVector::from_column_slice(&[tip[0].powi(-2), tip[1].powi(-2)]);
        let own = DVector::from_iterator(3, joint.iter().map(|v| v.powi(-2)));
        DMatrix::from_diagonal(&own) + j_tip.transpose() * DMatrix::from_diagonal(&d) * j_tip
    };
    let angles = weight(&w.max_angle_error, w.max_tip_error);
    let integrals = weight(&w.max_integral, w.max_tip_integral);
    let mut q = DMatrix::zeros(n + 3, n + 3);
    for i in 0..3 {
        for k in 0..3 {
            q[(o[i], o[k])] = angles[(i, k)];
            q[(n + i, n + k)] = integrals[(i, k)];
        }
        q[(o[i] + 1, o[i] + 1)] = w.max_rate_error[i].powi(-2);
    }
    let r = DMatrix::from_diagonal(&DVector::from_iterator(
        3,
        w.max_effort.iter().map(|e| e.powi(-2)),
    ));
    let dt = joints[0].design.model.dt;
    let g = lqi(&a, &b, &c, &q, &r, None, Some(dt))?;
    Ok(TaskGain {
        k_x: g.gain.columns(0, n).into_owned(),
        k_i: g.gain.columns(n, 3).into_owned(),
    })
}

/// The task design's gains at [`KNOTS`] instants of the reference, interpolated linearly in time.
#[derive(Debug, Clone)]
pub struct Schedule {
    times: Vec<f64>,
    gains: Vec<TaskGain>,
}

impl Schedule {
    pub fn new(
        joints: &[JointLqi; 3],
        w: &Weights,
        kin: &Kinematics,
        reference: &Reference,
    ) -> Result<Self> {
        if joints.iter().any(|j| j.design.estimator.disturbances > 0) {
            return Err(SimError::config(
                "lqi.coordination",
                "\"task\" runs without the input-disturbance estimate: set lqi.input_disturbance_psd to 0",
            ));
        }
        let (t0, t1) = (reference.t0(), reference.t_end());
        let times: Vec<f64> = (0..KNOTS)
            .map(|k| t0 + (t1 - t0) * k as f64 / (KNOTS - 1) as f64)
            .collect();
        let gains = times
            .iter()
            .map(|&t| task_gain(joints, w, &tip_jacobian(kin, &reference.sample(t).q)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Schedule { times, gains })
    }

    pub fn gains(&self) -> &[TaskGain] {
        &self.gains
    }

    /// The gains at `t` (held beyond the first and last knots).
    pub fn at(&self, t: f64) -> TaskGain {
        let n = self.times.len();
        let k = self.times.partition_point(|&x| x <= t);
        if k == 0 {
            return self.gains[0].clone();
        }
        if k >= n {
            return self.gains[n - 1].clone();
        }
        let f = (t - self.times[k - 1]) / (self.times[k] - self.times[k - 1]);
        let (a, b) = (&self.gains[k - 1], &self.gains[k]);
        TaskGain {
            k_x: &a.k_x * (1.0 - f) + &b.k_x * f,
            k_i: &a.k_i * (1.0 - f) + &b.k_i * f,
        }
    }
}

/// A loop broken at one plant input, as a discrete state space (A, B, C; no feedthrough), `L = -C(z) P(z)`.
pub type BrokenLoop = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// The coupled loop, loop at a time: joint i's loop broken at its input with the other two loops closed, on the
/// stacked design model with the per-joint filters and the coupled gain.
pub fn coupled_loops(joints: &[JointLqi; 3], gain: &TaskGain) -> [BrokenLoop; 3] {
    let (a, b, c) = stacked(joints);
    let e = joints.each_ref().map(|j| &j.design.estimator);
    let design = DelayedLqi {
        model: DelayedModel {
            a,
            b,
            c,
            dt: joints[0].design.model.dt,
            plant_states: 6,
            input_samples: 0,
            output_samples: 0,
            gamma: DMatrix::zeros(6, 3),
        },
        k_x: gain.k_x.clone(),
        k_i: gain.k_i.clone(),
        k_d: DMatrix::zeros(3, 0),
        estimator: EstimatorModel {
            a: block_diagonal(e.map(|e| &e.a)),
            b: block_diagonal(e.map(|e| &e.b)),
            c: block_diagonal(e.map(|e| &e.c)),
            disturbances: 0,
        },
        filter_gain: block_diagonal(joints.each_ref().map(|j| &j.design.filter_gain)),
        regulator_radius: f64::NAN,
        estimator_radius: f64::NAN,
    };
    let (al, bl, cl) = design.loop_at_input();
    std::array::from_fn(|i| {
        let mut closed = al.clone();
        for k in (0..3).filter(|&k| k != i) {
            // the loop's output is -u: closing joint k feeds u_k = -y_k back into its input
            closed -= bl.column(k) * cl.row(k);
        }
        let bi = DMatrix::from_column_slice(bl.nrows(), 1, bl.column(i).as_slice());
        let ci = DMatrix::from_iterator(1, cl.ncols(), cl.row(i).iter().copied());
        (closed, bi, ci)
    })
}

/// Each joint's loop-at-a-time margins over the schedule: at every knot [`coupled_loops`], and per joint the loop
/// of the knot with the smallest delay margin (a loop without gain crossover counts as an unbounded one).
pub fn scheduled_loops(
    joints: &[JointLqi; 3],
    schedule: &Schedule,
) -> Result<[(BrokenLoop, Margins); 3]> {
    let dt = joints[0].design.model.dt;
    let mut worst: [Option<(BrokenLoop, Margins)>; 3] = [None, None, None];
    for gain in schedule.gains() {
        for (i, l) in coupled_loops(joints, gain).into_iter().enumerate() {
            let m = loop_margins(&l.0, &l.1, &l.2, dt)?;
            let key = |m: &Margins| {
                if m.delay_margin.is_nan() {
                    f64::INFINITY
                } else {
                    m.delay_margin
                }
            };
            if worst[i].as_ref().map_or(true, |(_, w)| key(&m) < key(w)) {
                worst[i] = Some((l, m));
            }
        }
    }
    Ok(worst.map(|w| w.expect("a schedule has knots")))
}

/// The stick's and bucket's reference corrections that cancel, at the tip, the boom's angle error `boom_error`
/// at the pose `q`: `J_{23} dq = -J_1 e_1`, each bounded by `limit` (the boom's own correction is 0).
pub fn redistribute(kin: &Kinematics, q: &[f64; 3], boom_error: f64, limit: f64) -> [f64; 3] {
    let j = kin.tip_jacobian(q);
    let det = j[0][1] * j[1][2] - j[0][2] * j[1][1];
    if det.abs() <= 1e-9 || det.is_nan() || !boom_error.is_finite() {
        return [0.0; 3];
    }
    let (rx, rz) = (-j[0][0] * boom_error, -j[1][0] * boom_error);
    let stick = (rx * j[1][2] - j[0][2] * rz) / det;
    let bucket = (j[0][1] * rz - j[1][1] * rx) / det;
    [0.0, stick.clamp(-limit, limit), bucket.clamp(-limit, limit)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, Coordination, JointModel};
    use crate::controller::Controller;
    use crate::lqi::{design, margins, Lqi};

    const PERIOD: f64 = 0.01;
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

    fn task_config() -> Config {
        let mut cfg = Config::preset("realistic").unwrap();
        let mut w = cfg.lqi.clone().unwrap_or_default();
        w.coordination = Coordination::Task;
        cfg.lqi = Some(w);
        cfg
    }

    #[test]
    fn uncoupled_gains_give_each_joint_its_own_loop() {
        // The stacked loop closed around the other joints, with block-diagonal gains, is each joint's own loop:
        // the per-joint margins, computed on the per-joint models.
        let cfg = Config::preset("realistic").unwrap();
        let joints = design(&cfg, &MODELS, &TAU, None, PERIOD).unwrap();
        let gain = TaskGain {
            k_x: block_diagonal(joints.each_ref().map(|j| &j.design.k_x)),
            k_i: block_diagonal(joints.each_ref().map(|j| &j.design.k_i)),
        };
        let own = margins(&joints).unwrap();
        for (i, l) in coupled_loops(&joints, &gain).iter().enumerate() {
            let m = loop_margins(&l.0, &l.1, &l.2, PERIOD).unwrap();
            let rel = (m.delay_margin - own[i].delay_margin).abs() / own[i].delay_margin;
            assert!(
                rel < 1e-9,
                "joint {i}: {} vs {}",
                m.delay_margin,
                own[i].delay_margin
            );
            assert!((m.gain_margin - own[i].gain_margin).abs() < 1e-9 * own[i].gain_margin);
        }
    }

    #[test]
    fn the_task_design_couples_the_joints_and_keeps_delay_margins() {
        let cfg = task_config();
        let joints = design(&cfg, &MODELS, &TAU, None, PERIOD).unwrap();
        let reference = Reference::levelling(&cfg, PERIOD).unwrap();
        let kin = Kinematics::from_config(&cfg).unwrap();
        let schedule = Schedule::new(&joints, cfg.lqi.as_ref().unwrap(), &kin, &reference).unwrap();
        let g = &schedule.gains()[0];
        let o = offsets(&joints);
        // the stick's command reacts to the boom's angle (the tip's error through J), unlike the per-joint design
        assert!(
            g.k_x[(1, o[0])].abs() > 1e-3 * g.k_x[(1, o[1])].abs(),
            "{}",
            g.k_x
        );
        for (i, (_, m)) in scheduled_loops(&joints, &schedule)
            .unwrap()
            .iter()
            .enumerate()
        {
            assert!(m.delay_margin > 0.06, "joint {i}: {m:?}");
        }
        // interpolation: at a knot the knot's gains, between two knots between them
        let mid = schedule.at(0.5 * (schedule.times[0] + schedule.times[1]));
        let (a, b) = (&schedule.gains()[0].k_i, &schedule.gains()[1].k_i);
        assert!((&mid.k_i - (a + b) * 0.5).norm() < 1e-12 * a.norm());
    }

    #[test]
    fn the_task_design_starts_bumpless() {
        let cfg = task_config();
        let q0 = [-0.3, -1.6, -1.2];
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * PERIOD).collect();
        let n = t.len();
        let rest = Reference::new(t, vec![q0; n], vec![[0.0; 3]; n], vec![[0.0; 3]; n]).unwrap();
        let mut c = Lqi::new(&cfg, &MODELS, &TAU, None, PERIOD).unwrap();
        c.reset(0.0, &q0, &rest).unwrap();
        let u = c.control(0.0, &q0, &rest);
        for i in 0..3 {
            assert!(
                (u[i] - q0[i]).abs() < 1e-12,
                "joint {i}: {} vs {}",
                u[i],
                q0[i]
            );
        }
    }

    #[test]
    fn redistribution_cancels_the_boom_error_at_the_tip_within_its_bound() {
        let cfg = Config::preset("realistic").unwrap();
        let kin = Kinematics::from_config(&cfg).unwrap();
        let q = Reference::levelling(&cfg, PERIOD).unwrap().sample(2.0).q;
        let e = 1e-3;
        let d = redistribute(&kin, &q, e, 1.0);
        let j = kin.tip_jacobian(&q);
        for row in j {
            let tip = row[0] * e + row[1] * d[1] + row[2] * d[2];
            assert!(tip.abs() < 1e-15, "{tip}");
        }
        assert_eq!(d[0], 0.0);
        let bounded = redistribute(&kin, &q, e, 1e-4);
        assert!(bounded.iter().all(|v| v.abs() <= 1e-4), "{bounded:?}");
    }
}
