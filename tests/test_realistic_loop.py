"""The realistic loop: lqi-discrete on the realistic preset with its timing (100 Hz, 10 ms sensor,
20 ms actuator delay, 14-bit encoder), seeds 0-9 in one batched run, against the targets; twice the
nominal delays; the loop margins; the delay lines' behaviour inside the runner."""

from __future__ import annotations

import numpy as np
import pytest
from excavator import config, loops, paper, sim, trajectory, tune_lqg
from excavator.identification import identify, sim_at_period
from excavator.metrics import levelling_error

PERIOD = 0.01
SEEDS = list(range(10))


@pytest.fixture(scope="module")
def realistic():
    cfg = config.load("realistic")
    with pytest.warns(RuntimeWarning):  # the bucket's m is weakly excited (11 %)
        fits = identify(cfg)
    models = {j: (f.m, f.b, f.c) for j, f in fits.items()}
    tau = {j: f.tau for j, f in fits.items()}
    return cfg, models, tau


def _worst(cfg, spec):
    runs = sim.run(
        sim_at_period(cfg, PERIOD), trajectory.levelling(cfg, dt=PERIOD), spec, seeds=SEEDS
    )
    stats = [levelling_error(r.tip, r.tip_desired)[1].as_dict() for r in runs]
    return {k: max(s[k] for s in stats) for k in stats[0]}


def _spec(models, tau, sensor_delay=None):
    return sim.lqi(
        [models[j] for j in paper.JOINTS],
        [tau[j] for j in paper.JOINTS],
        PERIOD,
        sensor_delay=sensor_delay,
    )


def test_the_identification_sees_the_loops_dead_time(realistic):
    _, _, tau = realistic
    # At least the configured 10 ms + 20 ms; the valve's own lag adds to it.
    assert all(0.03 - 0.005 <= t <= 0.1 for t in tau.values()), tau


def test_every_joint_has_twice_the_nominal_delay_as_delay_margin(realistic):
    cfg, models, tau = realistic
    m = loops.public(loops.lqi_loops(sim_at_period(cfg, PERIOD), models, tau, PERIOD))
    assert min(v["delay_margin_s"] for v in m.values()) >= 0.060, m


@pytest.mark.xfail(
    strict=True,
    reason="measured over seeds 0-9: max |e_z| 1.38 cm, max |e_x| "
    "2.64 cm, z RMSE 0.58 cm (targets 1.0 / 2.0 / 0.4 cm)",
)
def test_lqi_discrete_meets_the_levelling_targets_for_seeds_0_to_9(realistic):
    cfg, models, tau = realistic
    e = _worst(cfg, _spec(models, tau))
    assert e["z_max_abs"] <= 0.010 and e["x_max_abs"] <= 0.020 and e["z_rmse"] <= 0.004, e


def test_the_task_design_keeps_twice_the_nominal_delay_loop_at_a_time(realistic):
    # The coupled regulator: each joint's loop broken at its input with the other two closed, at
    # the instant of the pass with the smallest delay margin.
    cfg, models, tau = realistic
    task = cfg.replace({"lqi": {"coordination": "task"}})
    m = loops.public(loops.lqi_loops(sim_at_period(task, PERIOD), models, tau, PERIOD))
    assert min(v["delay_margin_s"] for v in m.values()) >= 0.060, m


@pytest.mark.parametrize("mode", ["task", "redistribute"])
@pytest.mark.xfail(
    strict=True,
    reason="measured over seeds 0-9 with the preset's weights: task max |e_z| 1.38 cm, max |e_x| "
    "2.64 cm, z RMSE 0.60 cm; redistribute 2.92 / 5.72 / 1.13 cm (targets 1.0 / 2.0 / 0.4 cm)",
)
def test_a_coordinated_design_meets_the_levelling_targets(realistic, mode):
    cfg, models, tau = realistic
    e = _worst(cfg.replace({"lqi": {"coordination": mode}}), _spec(models, tau))
    assert e["z_max_abs"] <= 0.010 and e["x_max_abs"] <= 0.020 and e["z_rmse"] <= 0.004, e


def test_twice_the_nominal_delays_stay_stable(realistic):
    cfg, models, tau = realistic
    doubled = cfg.replace({"timing": {"sensor_delay": 0.02, "actuator_delay": 0.04}})
    e = _worst(doubled, _spec(models, tau, sensor_delay=0.01))
    assert e["z_max_abs"] < 0.05, e  # bounded: no divergence, no growing oscillation


def test_twice_the_nominal_delays_keep_the_z_error_within_2_cm(realistic):
    cfg, models, tau = realistic
    doubled = cfg.replace({"timing": {"sensor_delay": 0.02, "actuator_delay": 0.04}})
    e = _worst(doubled, _spec(models, tau, sensor_delay=0.01))
    assert e["z_max_abs"] <= 0.020, e


def test_the_tuning_search_keeps_only_measured_improvements(realistic):
    # Two evaluations on one seed: the start and its first step; the result is the better of the
    # two, and its cost is what evaluate() measures for the weights returned.
    cfg, _, _ = realistic
    start = dict(cfg["lqi"])
    with pytest.warns(RuntimeWarning):  # the identification's weakly excited bucket m
        t = tune_lqg.tune(cfg, evaluations=2, seeds=[0])
    assert t.evaluations == 2
    with pytest.warns(RuntimeWarning):
        fits = identify(cfg)
    cost, e, _ = tune_lqg.evaluate(cfg, fits, t.weights, seeds=[0])
    assert cost == pytest.approx(t.cost, rel=1e-12) and e == t.levelling_error_m
    first, _, _ = tune_lqg.evaluate(cfg, fits, start, seeds=[0])
    assert t.cost <= first
    changed = [k for k in tune_lqg.KNOBS if list(t.weights[k]) != list(start[k])]
    assert len(changed) <= 1 and len(t.steps) == len(changed)


def test_the_actuator_delay_shifts_the_applied_command_by_whole_samples():
    # The plant's applied command (cylinder_command) lags the controller's output by exactly the
    # actuator delay, and holds the last command in between: never an older one again.
    cfg = config.load("realistic").replace(
        {
            "soil": {"model": "none"},
            "noise": {"enabled": False},
            "timing": {"sensor_delay": 0.0, "actuator_delay": 0.02, "encoder_resolution": 0.0},
            "levelling": {"duration": 1.0},
        }
    )
    s = sim_at_period(cfg, PERIOD)
    ref = trajectory.levelling(cfg, dt=PERIOD)
    r = sim.run(s, ref, sim.feedforward(period=PERIOD), seeds=[0])[0]
    sim_plant = sim.Simulator(s)
    lengths = np.array([sim_plant.cylinder_lengths_of(u) for u in r.u])
    np.testing.assert_array_equal(r.cylinder_command[2:], lengths[:-2])
    # the first two samples: the pose's own command, held
    np.testing.assert_array_equal(r.cylinder_command[0], r.cylinder_command[1])


def test_the_sensor_delay_and_encoder_act_on_what_the_controller_sees():
    cfg = config.load("realistic").replace(
        {
            "soil": {"model": "none"},
            "noise": {"enabled": False},
            "timing": {"sensor_delay": 0.01, "actuator_delay": 0.0, "encoder_resolution": 1e-3},
            "levelling": {"duration": 1.0},
        }
    )
    s = sim_at_period(cfg, PERIOD)
    r = sim.run(s, trajectory.levelling(cfg, dt=PERIOD), sim.feedforward(period=PERIOD), seeds=[0])[
        0
    ]
    np.testing.assert_allclose(r.q_measured[1:], np.round(r.q[:-1] / 1e-3) * 1e-3, atol=1e-15)


def test_a_delay_between_physics_steps_is_refused_naming_the_key():
    cfg = config.load("realistic").replace({"timing": {"actuator_delay": 0.01505}})
    ref = trajectory.levelling(cfg, dt=PERIOD)
    with pytest.raises(Exception, match="timing.actuator_delay"):
        sim.run(sim_at_period(cfg, PERIOD), ref, sim.feedforward(period=PERIOD), seeds=[0])


def test_the_search_takes_the_task_designs_tip_knobs_first_and_writes_the_mode():
    task = tune_lqg.coordinates({"coordination": "task"})
    assert task[:4] == [
        ("x", "max_tip_error", 0),
        ("z", "max_tip_error", 1),
        ("x", "max_tip_integral", 0),
        ("z", "max_tip_integral", 1),
    ]
    assert task[4:] == tune_lqg.coordinates({"coordination": "joint"})
    assert len(task[4:]) == 3 * len(tune_lqg.KNOBS)
    t = tune_lqg.Tuning({"coordination": "task", "max_tip_error": [0.01, 0.04]}, 1.0, 1, {}, {}, [])
    text = tune_lqg.overlay(t, "realistic", "excavator tune-lqg")
    assert 'coordination = "task"' in text and "max_tip_error = [0.01, 0.04]" in text
    assert (
        config.load("realistic").replace(
            {"lqi": {"coordination": "task", "max_tip_error": [0.01, 0.04]}}
        )["lqi"]["coordination"]
        == "task"
    )
