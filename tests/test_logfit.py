"""Identification from logs: the exact response at non-uniform stamps against scipy's lsim, the
targets on synthetic logs from a known model with dead time, and a log replayed through the
``realistic`` simulator against the step-test identification."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from excavator import cli, config, excitation, metrics
from excavator.identification import identify
from excavator.logfit import fit_joint, fit_log
from excavator.logs import write_log
from excavator.logsim import response_basis, simulate_at_stamps
from scipy import signal

GRID = 1e-5


@pytest.mark.parametrize(
    ("m", "b", "c"),
    [(1e-4, 0.02, 1.0), (1.1285e-4, 0.020057, 1.0), (1e-3, 0.01, 1.0), (1e-2, 1.0, 0.9)],
    ids=["critical", "paper-boom", "underdamped", "overdamped"],
)
def test_the_response_at_jittered_stamps_matches_lsim_with_the_held_input(m, b, c):
    rng = np.random.default_rng(1)
    # Stamps on a 10 us grid so that lsim on that grid, with the command held, is the oracle.
    k = np.concatenate([[0], np.cumsum(rng.integers(900, 1100, size=300))])
    t = k * GRID
    u = np.cumsum(rng.normal(size=t.size)) * 0.01
    delay_steps = 2345
    fine = np.arange(k[-1] + 1)
    held = u[np.clip(np.searchsorted(k, fine - delay_steps, side="right") - 1, 0, None)]
    plant = signal.StateSpace([[0, 1], [-c / m, -b / m]], [[0], [1 / m]], [[1, 0]], [[0]])
    x0 = (0.01, -0.3)
    _, y_fine, _ = signal.lsim(plant, held, fine * GRID, X0=x0, interp=False)
    y = simulate_at_stamps(m, b, c, t, u, x0, tau=delay_steps * GRID)
    assert np.max(np.abs(y - y_fine[k])) < 1e-11 * np.max(np.abs(y_fine))


def test_a_long_gap_and_a_stiff_joint_do_not_overflow():
    t = np.array([0.0, 0.01, 50.0, 50.01])
    forced, free_angle, free_rate = response_basis(1e6, 1e4, t, np.ones(4), tau=0.003)
    assert np.all(np.isfinite(forced)) and forced[-1] == pytest.approx(1.0)
    assert free_angle[-1] == 0.0 and free_rate[-1] == 0.0


def _log(kind, m, b, c, tau, rate, duration=30.0, seed=0, amplitude=0.05):
    """A log of the known model: 10 % jittered stamps, a start at 0.3 rad, 1 mrad noise."""
    rng = np.random.default_rng(seed)
    n = int(duration * rate)
    t = np.cumsum(np.concatenate([[0.0], (1 + rng.uniform(-0.1, 0.1, n)) / rate]))
    if kind == "prbs":
        levels = rng.choice([-1.0, 1.0], size=int(duration / 0.3) + 2)
        u = levels[(t / 0.3).astype(int)]
    else:
        f1 = min(20.0, 0.2 * rate)
        u = np.sin(2 * np.pi * (0.1 * t + (f1 - 0.1) * t**2 / (2 * duration)))
    u = 0.3 + amplitude * u
    y = 0.3 + simulate_at_stamps(m, b, c, t, u - 0.3, tau=tau) + 1e-3 * rng.normal(size=t.size)
    return t, u, y


@pytest.mark.parametrize("kind", ["prbs", "chirp"])
@pytest.mark.parametrize(
    ("m", "b", "c", "tau", "rate"),
    [(4e-3, 0.1, 1.0, 0.03, 100.0), (2e-2, 0.3, 0.95, 0.057, 50.0)],
    ids=["16rad/s-30ms", "4rad/s-57ms"],
)
def test_a_known_model_with_dead_time_is_recovered(kind, m, b, c, tau, rate):
    t, u, y = _log(kind, m, b, c, tau, rate)
    with warnings.catch_warnings():
        # The chirp's held-out final part is its fastest and barely moves the joint.
        warnings.simplefilter("ignore", RuntimeWarning)
        f = fit_joint(t, u, y)
    assert f.m == pytest.approx(m, rel=0.02)
    assert f.b == pytest.approx(b, rel=0.02)
    assert f.c == pytest.approx(c, rel=0.02)
    assert abs(f.tau - tau) < 1.0 / rate
    # The standard errors are honest: truth within 4 of them.
    for key, true in (("m", m), ("b", b), ("c", c), ("tau", tau)):
        assert abs(getattr(f, key) - true) < 4 * f.std_err[key], key


def test_a_fixed_delay_is_used_and_a_wrong_one_fits_worse():
    t, u, y = _log("prbs", 4e-3, 0.1, 1.0, 0.03, 100.0)
    right = fit_joint(t, u, y, delay=0.03)
    wrong = fit_joint(t, u, y, delay=0.0)
    assert right.tau == 0.03 and wrong.tau == 0.0
    assert right.std_err["tau"] == 0.0
    assert right.fit_percent > wrong.fit_percent + 1.0


def test_weak_excitation_warns_naming_the_parameter():
    # A command that moves once, slowly, leaves the dynamics undetermined.
    t = np.arange(400) * 0.01
    u = 0.3 + 0.01 * np.clip(t - 1.0, 0.0, 0.5)
    y = (
        0.3
        + simulate_at_stamps(4e-3, 0.1, 1.0, t, u - 0.3)
        + 1e-3 * np.random.default_rng(0).normal(size=t.size)
    )
    with pytest.warns(RuntimeWarning, match="too weak to determine m"):
        fit_joint(t, u, y, delay=0.0)


def test_identify_data_writes_the_json_and_figure(tmp_path, capsys):
    t, u, y = _log("prbs", 4e-3, 0.1, 1.0, 0.03, 100.0, duration=20.0)
    path = write_log(tmp_path / "log.csv", t, {"stick": np.degrees(u)}, {"stick": np.degrees(y)})
    code = cli.main(
        ["identify", "--data", str(path), "--degrees", "--json", "--out", str(tmp_path)]
    )
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == {"stick"}
    s = printed["stick"]
    # The model is the same in any angle unit; the operating point was converted to radians.
    assert s["m"] == pytest.approx(4e-3, rel=0.02)
    assert s["y_offset"] == pytest.approx(u[0], abs=3e-3)
    assert {"m", "b", "c", "tau", "fit_percent", "validation_fit_percent", "std_err"} <= set(s)
    assert json.loads((tmp_path / "identification.json").read_text()) == printed
    assert (tmp_path / "fig_identification_log.png").stat().st_size > 10_000


def test_a_plan_stays_inside_the_joint_and_rate_limits(realistic):
    q0 = np.radians([40.0, -45.0, -67.0])  # near the boom's 45 deg limit
    with pytest.raises(ValueError, match="boom: .* outside the joint limits"):
        excitation.plan(realistic, "boom", "prbs", 10.0, amplitude_deg=6.0, q0=q0)
    p = excitation.plan(realistic, "boom,bucket", "chirp", 10.0, amplitude_deg=3.0, q0=q0)
    limits = excitation.rate_limits(realistic, q0)
    rates = np.abs(np.diff(p.q, axis=0)) * p.rate
    assert np.all(rates <= limits * (1 + 1e-9))
    assert np.all(p.q[:, 1] == q0[1])  # the stick is held
    assert np.allclose(p.q[0], q0) and np.allclose(p.q[-1], q0)


@pytest.fixture(scope="module")
def realistic_step_fits():
    # The step test of the valve plant in the paper's loop (no delays): the model without tau.
    return identify(
        config.load("realistic").replace(
            {"timing": {"sensor_delay": 0.0, "actuator_delay": 0.0, "encoder_resolution": 0.0}}
        )
    )


@pytest.mark.parametrize(
    ("joint", "amplitude"),
    [
        ("boom", 2.0),
        ("stick", 3.0),
        pytest.param(
            "bucket",
            3.0,
            marks=pytest.mark.xfail(
                strict=True,
                reason="measured: the bucket's log fit validates at 97.09 % against the step "
                "test's 97.24 % with the valve plant updated every millisecond",
            ),
        ),
    ],
)
def test_a_log_replayed_on_the_realistic_simulator_validates_as_well_as_the_step_test(
    realistic_step_fits, joint, amplitude
):
    cfg = config.load("realistic").replace({"soil": {"model": "none"}})
    p = excitation.plan(cfg, joint, "prbs", 40.0, amplitude_deg=amplitude, seed=3)
    log = excitation.replay(cfg, p, jitter=0.1, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        f = fit_log(log)[joint]
    # The step-test model predicts the same held-out part, its offset and initial state
    # fitted on the same fitting part.
    s = realistic_step_fits[joint]
    t, u, y = log.t, log.commands[joint], log.measured[joint]
    forced, free_angle, free_rate = response_basis(s.c / s.m, s.b / s.m, t, u - u[0])
    free = np.column_stack([np.ones_like(t), free_angle, free_rate])
    coef = np.linalg.lstsq(free[: f.split], (y - forced / s.c)[: f.split], rcond=None)[0]
    y_step = forced / s.c + free @ coef
    step_on_log = metrics.fit_percent(y[f.split :], y_step[f.split :])
    assert f.validation_fit_percent >= step_on_log, (f.validation_fit_percent, step_on_log)
    assert f.validation_fit_percent >= s.fit_percent, (f.validation_fit_percent, s.fit_percent)
