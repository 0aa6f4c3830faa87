"""The coupled model of a log: the subspace method against systems known exactly (SciPy's dlsim
as the oracle of their responses), the coupled model of logs simulated from known joint models
and of a log replayed through the ``realistic`` simulator against the per-joint models, and the
errors of bad options."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from excavator import cli, config, excitation, metrics
from excavator.logcoupled import fit_log_coupled, resample
from excavator.logfit import fit_log
from excavator.logs import Log, LogError, write_log
from excavator.logsim import simulate_at_stamps
from excavator.subspace import moesp, sample_limit
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import optimize, signal

#: Known joint models (m, b, c, tau) of the synthetic logs: natural frequencies 16, 22 and
#: 32 rad/s, dead times of three, one and no periods at 100 Hz.
MODELS = {
    "boom": (4e-3, 0.1, 1.0, 0.03),
    "stick": (2e-3, 0.08, 0.95, 0.01),
    "bucket": (1e-3, 0.05, 1.0, 0.0),
}


def _random_stable(rng, order, inputs, outputs, radius=0.95):
    """A random stable discrete system: poles (real, or conjugate pairs) of modulus in
    [0.3, radius], mixed by a random orthogonal basis; Gaussian B and C."""
    blocks, k = [], 0
    while k < order:
        r = rng.uniform(0.3, radius)
        if order - k >= 2 and rng.uniform() < 0.7:
            th = rng.uniform(0.05, 1.5)
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
            k += 2
        else:
            blocks.append(np.array([[r * rng.choice([-1.0, 1.0])]]))
            k += 1
    J = np.zeros((order, order))
    i = 0
    for b in blocks:
        J[i : i + len(b), i : i + len(b)] = b
        i += len(b)
    Q = np.linalg.qr(rng.normal(size=(order, order)))[0]
    return Q @ J @ Q.T, rng.normal(size=(order, inputs)), rng.normal(size=(outputs, order))


def _response(A, B, C, D, u):
    """SciPy's discrete simulation from rest."""
    return signal.dlsim((A, B, C, D, 1.0), u)[1]


def _matched_pole_error(true, estimated):
    """The largest distance between the poles, paired to minimise the total distance."""
    cost = np.abs(true[:, None] - estimated[None, :])
    rows, cols = optimize.linear_sum_assignment(cost)
    return float(cost[rows, cols].max())


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_known_six_state_system_is_recovered_from_noise_free_data(seed):
    rng = np.random.default_rng(seed)
    A, B, C = _random_stable(rng, 6, 3, 3)
    D = np.zeros((3, 3))
    u = rng.normal(size=(2000, 3))
    model = moesp(u, _response(A, B, C, D, u), 6)
    # Measured: 7e-16 to 2e-15.
    assert _matched_pole_error(np.linalg.eigvals(A), model.poles) < 1e-10
    fresh = rng.normal(size=(2000, 3))
    fit = metrics.fit_percent(
        _response(A, B, C, D, fresh), _response(model.A, model.B, model.C, model.D, fresh)
    )
    assert np.all(fit > 100.0 - 1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_with_little_noise_the_poles_match_and_fresh_data_fits_above_99_9_percent(seed):
    # Output noise of 0.1 % of each output's spread, 3000 samples. Measured: pole errors of
    # 1.5e-4 to 5.1e-4, fresh-data fits of 99.992 % to 99.996 % (simulated from rest, the
    # noise-free response of the true system as the reference).
    rng = np.random.default_rng(seed)
    A, B, C = _random_stable(rng, 6, 3, 3)
    D = np.zeros((3, 3))
    u = rng.normal(size=(3000, 3))
    y = _response(A, B, C, D, u)
    y = y + 1e-3 * y.std(axis=0) * rng.normal(size=y.shape)
    model = moesp(u, y, 6)
    assert _matched_pole_error(np.linalg.eigvals(A), model.poles) < 2e-3
    fresh = rng.normal(size=(3000, 3))
    fit = metrics.fit_percent(
        _response(A, B, C, D, fresh), _response(model.A, model.B, model.C, model.D, fresh)
    )
    assert np.all(fit > 99.9), fit


def test_a_feedthrough_is_estimated_when_asked_for():
    rng = np.random.default_rng(7)
    A, B, C = _random_stable(rng, 4, 2, 3)
    D = rng.normal(size=(3, 2))
    u = rng.normal(size=(1500, 2))
    model = moesp(u, _response(A, B, C, D, u), 4, feedthrough=True)
    assert np.allclose(model.D, D, atol=1e-8)
    assert _matched_pole_error(np.linalg.eigvals(A), model.poles) < 1e-10


@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    seed=st.integers(0, 2**32 - 1),
    order=st.integers(1, 5),
    inputs=st.integers(1, 3),
    outputs=st.integers(1, 3),
)
def test_any_random_stable_system_is_identified_from_noise_free_data(seed, order, inputs, outputs):
    # Exact data of an order-n system give the order-n model exactly (150 random draws: the
    # worst fit 100 - 1e-12 %).
    rng = np.random.default_rng(seed)
    A, B, C = _random_stable(rng, order, inputs, outputs)
    D = np.zeros((outputs, inputs))
    u = rng.normal(size=(800, inputs))
    model = moesp(u, _response(A, B, C, D, u), order, horizon=10)
    fresh = rng.normal(size=(800, inputs))
    fit = metrics.fit_percent(
        _response(A, B, C, D, fresh), _response(model.A, model.B, model.C, model.D, fresh)
    )
    assert np.all(fit > 100.0 - 1e-6), fit


def _three_joint_log(seed=0, duration=30.0, rate=100.0, noise=1e-3, jitter=0.1, delays=True):
    """A log of the known models: a PRBS per joint (0.3 s bits, shifted per joint), stamps
    jittered by ``jitter`` of a period, a start at 0.3 rad, ``noise`` rad of sensor noise."""
    rng = np.random.default_rng(seed)
    n = int(duration * rate)
    t = np.cumsum(np.concatenate([[0.0], (1 + rng.uniform(-jitter, jitter, n)) / rate]))
    if jitter == 0:
        t = np.arange(n + 1) / rate
    log = {"t": t}
    for j, (m, b, c, tau) in MODELS.items():
        levels = rng.choice([-1.0, 1.0], size=int(duration / 0.3) + 2)
        u = 0.3 + 0.05 * levels[((t + rng.uniform(0.0, 0.3)) / 0.3).astype(int)]
        y = 0.3 + simulate_at_stamps(m, b, c, t, u - 0.3, tau=tau if delays else 0.0)
        log[f"{j}_cmd"], log[j] = u, y + noise * rng.normal(size=t.size)
    return log


def test_uniform_stamps_from_three_known_joints_are_modelled_exactly():
    # Three decoupled second-order joints sampled with the command held are exactly a 6-state
    # discrete system.
    log = _three_joint_log(noise=0.0, jitter=0.0, delays=False)
    fit = fit_log_coupled(log)
    assert not fit.resampled and fit.order == 6
    for j in MODELS:
        assert fit.validation_fit_percent[j] > 100.0 - 1e-6, j
    # The poles are the joints' own: exp(s dt) of each 1/(m s^2 + b s + c).
    true = np.concatenate([np.exp(0.01 * np.roots([m, b, c])) for m, b, c, _ in MODELS.values()])
    assert _matched_pole_error(true, fit.model.poles) < 1e-8


def test_the_mean_of_the_held_command_over_each_grid_step_is_exact():
    rng = np.random.default_rng(3)
    t = np.cumsum(np.concatenate([[0.0], 0.01 * (1 + rng.uniform(-0.3, 0.3, 200))]))
    u = rng.normal(size=t.size)
    log = Log(t=t, commands={"boom": u}, measured={"boom": np.sin(t)})
    grid, U, Y, resampled = resample(log)
    assert resampled and np.allclose(np.diff(grid), log.period)
    # The oracle: the held command sampled at 10^4 midpoints of each step, averaged (exact to
    # a 10^-4 fraction of a step's jump, at most 1e-3 here).
    fine = grid[:, None] + (np.arange(10_000) + 0.5) / 10_000 * log.period
    held = u[np.searchsorted(t, fine, side="right") - 1]
    assert np.max(np.abs(U[:, 0] - held.mean(axis=1))) < 1e-3
    assert np.allclose(Y[:, 0], np.interp(grid, t, np.sin(t)))


def test_a_jittered_noise_free_log_keeps_the_held_out_fit_above_99_5_percent():
    # Resampling a log whose stamps drift against the grid by 10 % of a period per sample:
    # measured 99.58 % to 99.85 % held out over seeds 0-2 (the per-joint models, simulated at
    # the stamps exactly, fit 100 %).
    fit = fit_log_coupled(_three_joint_log(noise=0.0, delays=False))
    assert fit.resampled
    for j in MODELS:
        assert fit.validation_fit_percent[j] > 99.5, j


@pytest.fixture(scope="module")
def synthetic():
    """A noisy, jittered log of the known models with dead time, fitted both ways."""
    log = _three_joint_log(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        per_joint = fit_log(log)
    return log, per_joint, fit_log_coupled(log, per_joint=per_joint)


def test_the_coupled_model_of_a_noisy_log_validates_close_to_the_per_joint_models(synthetic):
    # Measured (seed 0): held out 96.42 / 97.88 / 97.87 % coupled against 97.59 / 97.91 /
    # 97.88 % per joint; the 1 mrad noise bounds both near 98 %. The boom's 30 ms (three-period)
    # dead time is what the six states cannot hold: without dead times the two agree within
    # 0.03 points.
    _, _, fit = synthetic
    for j in MODELS:
        assert fit.validation_fit_percent[j] > 96.0, j
        assert fit.validation_fit_percent[j] > fit.per_joint_validation_fit_percent[j] - 1.5, j


def test_the_per_joint_comparison_uses_the_held_out_part_s_own_initial_state(synthetic):
    # Re-estimating the angle and rate at the start of the held-out part changes a good
    # per-joint model's held-out fit little (its state carried from the log's start is right).
    _, per_joint, fit = synthetic
    for j, f in per_joint.items():
        assert abs(fit.per_joint_validation_fit_percent[j] - f.validation_fit_percent) < 0.5, j


@pytest.fixture(scope="module")
def replayed():
    """A three-joint PRBS on the realistic arm (soil off, noise on), logged at 100 Hz with 10 %
    jitter."""
    cfg = config.load("realistic").replace({"soil": {"model": "none"}})
    p = excitation.plan(cfg, "boom,stick,bucket", "prbs", 40.0, amplitude_deg=2.0, seed=5)
    return excitation.replay(cfg, p, jitter=0.1, seed=2)


def test_a_log_replayed_on_the_realistic_simulator_validates_as_the_per_joint_models(replayed):
    # The preset's loop delays (10 ms sensor, 20 ms actuator, three samples at 100 Hz) need states
    # of their own: measured, held out, order 6: 94.4 / 89.8 / 95.6 % coupled; order 8: 94.91 /
    # 95.56 / 96.00 % against 94.65 / 95.19 / 95.82 % per joint (from the same re-estimated
    # initial state), the sensor noise bounding both.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fit = fit_log_coupled(replayed, order=8)
    assert fit.order == 8 and fit.resampled
    assert np.max(np.abs(fit.model.poles)) < 1.0
    for j in ("boom", "stick", "bucket"):
        assert fit.validation_fit_percent[j] > 94.0, j
        assert fit.validation_fit_percent[j] > fit.per_joint_validation_fit_percent[j] - 1.0, j


@pytest.mark.parametrize("order", [0, -1, 2.5, 58, True])
def test_an_order_out_of_range_is_refused_naming_it(order):
    u = np.random.default_rng(0).normal(size=(500, 3))
    with pytest.raises(ValueError, match=r"order must be an integer in 1\.\.57"):
        moesp(u, u, order)
    log = _three_joint_log(duration=10.0, noise=0.0, delays=False)
    with pytest.raises(LogError, match=r"--order must be an integer in 1\.\.57"):
        fit_log_coupled(log, order=order)


def test_too_few_samples_are_refused_naming_the_count_needed():
    need = sample_limit(6, 3, 3)
    u = np.random.default_rng(0).normal(size=(need - 1, 3))
    with pytest.raises(ValueError, match=rf"samples: {need - 1}; .* needs at least {need}"):
        moesp(u, u, 6)
    log = _three_joint_log(duration=3.0, noise=0.0, delays=False)
    with pytest.raises(LogError, match=rf"samples in the fitting part; .* at least {need}"):
        fit_log_coupled(log)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"horizon": 1}, "horizon must be an integer >= 2"),
        ({"dt": 0.0}, "dt must be a positive step"),
    ],
)
def test_other_bad_arguments_are_refused_naming_them(kwargs, message):
    u = np.random.default_rng(0).normal(size=(500, 2))
    with pytest.raises(ValueError, match=message):
        moesp(u, u, 2, **kwargs)


def test_an_input_that_never_moves_and_mismatched_lengths_are_refused():
    u = np.random.default_rng(0).normal(size=(500, 2))
    u[:, 1] = 0.3
    with pytest.raises(ValueError, match="u: input 1 never moves"):
        moesp(u, u, 2)
    with pytest.raises(ValueError, match="as many samples"):
        moesp(u, u[:-1], 2)
    with pytest.raises(ValueError, match="y must be finite; row 4"):
        y = u.copy()
        y[4, 0] = np.nan
        moesp(u, y, 2)


def test_identify_coupled_prints_the_comparison_and_writes_its_json(tmp_path, capsys):
    log = _three_joint_log(duration=20.0, delays=False)
    path = write_log(tmp_path / "log.csv", log["t"], {j: log[f"{j}_cmd"] for j in MODELS},
                     {j: log[j] for j in MODELS})  # fmt: skip
    args = ["identify", "--data", str(path), "--delay", "0", "--coupled", "--order", "6"]
    assert cli.main([*args, "--json", "--out", str(tmp_path)]) == 0
    printed = json.loads(capsys.readouterr().out)
    coupled = printed["coupled"]
    assert {"order", "A", "B", "C", "D", "dt", "fit_percent", "validation_fit_percent"} <= set(
        coupled
    )
    assert coupled["order"] == 6 and np.shape(coupled["A"]) == (6, 6)
    assert np.shape(coupled["B"]) == (6, 3) and np.shape(coupled["C"]) == (3, 6)
    assert coupled["dt"] == pytest.approx(0.01, rel=0.01)
    assert set(coupled["validation_fit_percent"]) == set(MODELS)
    assert json.loads((tmp_path / "identification.json").read_text()) == printed
    # A design reads the per-joint models of that file, the coupled entry beside them.
    assert cli.main(["design", "--model", str(tmp_path / "identification.json")]) == 0
    capsys.readouterr()
    assert cli.main(args) == 0
    table = capsys.readouterr().out
    assert "coupled model (PO-MOESP): order 6" in table
    assert "per-joint held-out %" in table


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--coupled"], "--coupled fits a log: give --data LOG"),
        (["--data", "LOG", "--order", "4"], "--order is an option of the coupled model"),
        (["--data", "LOG", "--coupled", "--order", "0"], "--order must be an integer in 1..57"),
        (["--data", "LOG", "--coupled", "--horizon", "1"], "--horizon must be an integer >= 2"),
    ],
)
def test_bad_coupled_options_give_one_line_and_exit_2(tmp_path, capsys, args, message):
    log = _three_joint_log(duration=10.0, noise=0.0, delays=False)
    path = write_log(tmp_path / "log.csv", log["t"], {j: log[f"{j}_cmd"] for j in MODELS},
                     {j: log[j] for j in MODELS})  # fmt: skip
    args = [str(path) if a == "LOG" else a for a in args]
    assert cli.main(["identify", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
