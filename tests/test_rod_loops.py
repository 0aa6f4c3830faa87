"""The realistic preset's inner rod-position loops (target: "closed position loop of roughly
15-30 rad/s, load-dependent") and the measurement behind them (excavator.rod_loops): the frequency
response from a step against exact first- and second-order responses and against a direct sine
test on the nonlinear plant; and what the study makes of that plant (identification, levelling)."""

import warnings

import numpy as np
import pytest
from excavator import config, identification, rod_loops, sim, study, trajectory
from excavator.metrics import settling_time


def test_frequency_response_from_exact_step_responses():
    t = np.arange(1, 3001) * 1e-3
    w = np.array([1.0, 10.0, 25.0, 60.0])
    a = 20.0
    h = rod_loops.frequency_response(t, 1.0 - np.exp(-a * t), w)
    np.testing.assert_allclose(h, a / (a + 1j * w), atol=2e-3)
    wn, z = 30.0, 0.6
    wd = wn * np.sqrt(1 - z * z)
    y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z * wn / wd * np.sin(wd * t))
    exact = wn**2 / (wn**2 - w**2 + 2j * z * wn * w)
    np.testing.assert_allclose(rod_loops.frequency_response(t, y, w), exact, atol=3e-3)


def _sine_gain(cfg, cylinder, amplitude, w, q):
    """Steady-state amplitude ratio of the rod to a sinusoidal rod command (least-squares sine fit
    over the last four periods)."""
    cfg = cfg.replace({"noise": {"enabled": False}, "soil": {"model": "none"}})
    s = sim.Simulator(cfg)
    s.reset(q)
    s.step(n=round(0.2 / s.dt))
    y0 = np.array(s.cylinder_lengths())
    u = y0.copy()
    settle, n = 1.0, round((1.0 + 8 * np.pi / w) / 1e-3)
    chunk = round(1e-3 / s.dt)
    t = np.arange(1, n + 1) * 1e-3
    y = np.empty(n)
    for k in range(n):
        u[cylinder] = y0[cylinder] + amplitude * np.sin(w * (k + 0.5) * 1e-3)
        s.step(u, n=chunk)
        y[k] = s.cylinder_lengths()[cylinder] - y0[cylinder]
    m = t > settle
    basis = np.column_stack([np.sin(w * t[m]), np.cos(w * t[m]), np.ones(m.sum())])
    c = np.linalg.lstsq(basis, y[m], rcond=None)[0]
    return np.hypot(c[0], c[1]) / amplitude


def test_step_derived_gain_matches_a_sine_test_on_the_nonlinear_plant():
    cfg = config.load("realistic").replace({"simulation": {"backend": "analytic"}})
    q = trajectory.levelling(cfg, dt=1.0).q[0]
    t, y = rod_loops.step_response(cfg, 0, 1e-3, q)
    for w in (8.0, 20.0, 40.0):
        from_step = abs(rod_loops.frequency_response(t, y, [w])[0])
        direct = _sine_gain(cfg, 0, 1e-3, w, q)
        assert from_step == pytest.approx(direct, abs=0.06), w


POSES = (0.0, 0.5, 1.0)  # start, middle and end of the levelling pass
STEPS = (1e-3, -1e-3, 5e-3, -5e-3)


def _loops(cfg):
    path = trajectory.levelling(cfg.replace({"noise": {"enabled": False}}), dt=0.01).q
    return {
        (f, c, s): rod_loops.measure(cfg, c, s, path[round(f * (len(path) - 1))])
        for f in POSES
        for c in (0, 1, 2)
        for s in STEPS
    }


@pytest.fixture(scope="module")
def realistic_loops():
    return _loops(config.load("realistic"))


@pytest.mark.parametrize("cylinder", [0, 1, 2], ids=["boom", "stick", "bucket"])
def test_realistic_rod_position_loops(realistic_loops, cylinder):
    """Every loop at every pose and step: -3 dB bandwidth in 15-30 rad/s (the target), well damped
    (no resonance peak, overshoot at most 10 %), the step reached to 3 %."""
    for (f, c, s), r in realistic_loops.items():
        if c != cylinder:
            continue
        where = f"pass {f}, step {s * 1e3:+.0f} mm: {r}"
        assert 15.0 <= r.bandwidth <= 30.0, where
        assert r.overshoot <= 0.10 and r.peak <= 1.05, where
        assert abs(r.final - 1.0) <= 0.03, where


def test_realistic_rod_loops_tolerate_a_twice_slower_spool():
    """Robustness: with the spool's time constant doubled (5 -> 10 ms) every loop stays stable and
    damped (resonance peak <= 1.3, overshoot <= 25 %) and keeps 15 rad/s of bandwidth."""
    cfg = config.load("realistic")
    lag = cfg["hydraulics"]["valve"]["spool_time_constant"]
    slow = cfg.replace(
        {
            "simulation": {"backend": "analytic"},
            "hydraulics": {"valve": {"spool_time_constant": 2.0 * lag}},
        }
    )
    for key, r in _loops(slow).items():
        assert r.bandwidth >= 15.0 and r.peak <= 1.3 and r.overshoot <= 0.25, (key, r)


def test_rod_loops_reject_bad_arguments():
    with pytest.raises(ValueError, match="cylinder"):
        rod_loops.step_response("realistic", 3, 1e-3)
    with pytest.raises(ValueError, match="step"):
        rod_loops.step_response("realistic", 0, 0.0)
    with pytest.raises(ValueError, match="duration"):
        rod_loops.step_response("realistic", 0, 1e-3, duration=0.1)


def _untimed():
    """The valve plant in the paper's loop (1 kHz, no delay, ideal encoder): the step test that
    waits for each joint to settle (the preset's own timing takes the timed path, tested in
    test_realistic_loop.py)."""
    return config.load("realistic").replace(
        {
            "timing": {
                "controller_rate_hz": 1000.0,
                "sensor_delay": 0.0,
                "actuator_delay": 0.0,
                "encoder_resolution": 0.0,
            }
        }
    )


def test_realistic_identification_waits_for_the_boom_to_settle():
    """The study's identification on the valve plant: a position loop holds its position, so each
    joint's static gain 1/c is 1 to within the loops' few per cent; the boom's identified natural
    frequency and damping agree with its rod loop's second-order fit (12-17 rad/s, 0.6-0.9). Each
    window ends once its response has stayed within 0.1 % of the step for as long as it took to
    get there (measured: boom 3.5 s, stick 0.9 s, bucket 1.6 s); the servo's stay at 0.3 s."""
    fits = identification.identify(_untimed())
    for joint, f in fits.items():
        assert 1.0 / f.c == pytest.approx(1.0, abs=0.05), joint
        settling = settling_time(
            f.t, f.y, 0.01, identification.IDENTIFY_SETTLE_BAND * np.radians(1.0)
        )
        assert f.t[-1] - 0.01 >= 2.0 * settling, (joint, f.t[-1], settling)
    boom = fits["boom"]
    assert boom.t[-1] > 2.0
    wn, zeta = np.sqrt(boom.c / boom.m), boom.b / (2 * np.sqrt(boom.m * boom.c))
    assert 12.0 <= wn <= 17.0 and 0.6 <= zeta <= 0.9, (wn, zeta)
    for f in identification.identify("paper").values():
        assert len(f.t) == 300  # 0.3 s at the paper preset's 1 ms


def test_identification_rejects_bad_arguments():
    with pytest.raises(ValueError, match="step_deg"):
        identification.identify("paper", step_deg=0.0)
    with pytest.raises(ValueError, match="settle"):
        identification.identify("paper", settle=float("nan"))
    with pytest.raises(ValueError, match="duration"):
        identification.identify("paper", duration=0.005)


def test_identification_warns_when_a_joint_has_not_settled(monkeypatch):
    monkeypatch.setattr(identification, "IDENTIFY_MAX_WINDOW", 0.6)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fits = identification.identify(_untimed())
    messages = [str(w.message) for w in caught if w.category is RuntimeWarning]
    # all three need more than 0.6 s (boom 3.5 s, stick 0.9 s, bucket 1.6 s)
    assert any("boom has not settled within 0.6 s (band 0.1% of the step)" in m for m in messages)
    assert len(fits["boom"].t) == 6000


def test_realistic_levelling_with_the_discrete_lqg():
    """The paper's design on the identified valve plant, discrete at 1 kHz, with soil and noise:
    every joint tracks its reference (fit above 97 %) and the levelling error stays within 3 cm
    along x and 2 cm along z (measured at seed 0: 1.98 / 1.47 cm against the paper's 4 / 1.5 cm;
    seeds 1-3: 1.83-2.22 / 1.25-1.55 cm)."""
    result = study.levelling_study(_untimed(), controller="lqg-discrete")
    metrics = result.metrics
    assert min(metrics["fit_percent"].values()) > 97.0, metrics["fit_percent"]
    assert metrics["levelling_error_m"]["x_max_abs"] < 0.03, metrics["levelling_error_m"]
    assert metrics["levelling_error_m"]["z_max_abs"] < 0.02, metrics["levelling_error_m"]


# --- tuning -------------------------------------------------------------------------------------


def test_tune_brings_a_detuned_loop_into_the_band():
    """The stick with a third of its gain and little damping feedback runs at 8-10 rad/s; 30
    evaluations of the search at the start pose bring it to 15-30 rad/s (measured 28-31 after 40),
    damped, on target, and only the stick's gains change."""
    base = config.load("realistic")
    detuned = base.replace(
        {
            "hydraulics": {
                "valve": {
                    "kp": [128.0, 30.0, 80.0],
                    "velocity_feedback": [8.3, 0.5, 0.1],
                    "pressure_feedback": [4.85e-8, 1e-8, 1e-7],
                }
            }
        }
    )
    q = rod_loops.pass_poses(detuned, (0.0,))
    before = min(rod_loops.measure(detuned, 1, s, q[0]).bandwidth for s in (1e-3, -1e-3))
    assert before < 12.0
    tuning = rod_loops.tune(detuned, 1, poses=q, max_evaluations=30)
    assert tuning.evaluations <= 40
    assert len(tuning.loops) == 2 and tuning.poses.shape == (1, 3)
    assert 15.0 <= tuning.bandwidth and max(r.bandwidth for r in tuning.loops) <= 33.0
    for r in tuning.loops:
        assert r.overshoot <= 0.1 and r.peak <= 1.06 and abs(r.final - 1.0) <= 0.03, r
    valve = detuned.replace(tuning.overrides(detuned))["hydraulics"]["valve"]
    assert valve["kp"][0] == 128.0 and valve["kp"][2] == 80.0
    assert valve["pressure_feedback"][0] == 4.85e-8 and valve["pressure_feedback"][2] == 1e-7
    for key in rod_loops.GAINS:  # through the configuration's TOML: the last digit may round
        assert valve[key][1] == pytest.approx(getattr(tuning, key), rel=1e-15), key


def test_tune_rejects_bad_arguments():
    with pytest.raises(ValueError, match="valve"):
        rod_loops.tune("paper", 0)
    with pytest.raises(ValueError, match="cylinder"):
        rod_loops.tune("realistic", 3)
    with pytest.raises(ValueError, match="poses"):
        rod_loops.tune("realistic", 0, poses=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="max_evaluations"):
        rod_loops.tune("realistic", 0, max_evaluations=0)
    with pytest.raises(ValueError, match="max_bandwidth"):
        rod_loops.tune("realistic", 0, max_bandwidth=float("nan"))
