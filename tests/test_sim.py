"""excavator.sim: physics of the plant, determinism, noise, statics, bad input and divergence.

Oracles are independent of the package: a numpy model of the planar arm written here from the
preset's masses, centres of mass, inertias and pin coordinates (frames, energy, gravity torques,
cylinder lengths including the bucket four-bar), scipy for the potential minimum and the exact
pendulum period (complete elliptic integral), and plain sample statistics for the noise.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import excavator
import numpy as np
import pytest
from excavator import config, sim, trajectory

sys.path.insert(0, str(Path(__file__).resolve().parent))

from arm_oracle import ArmOracle, rot  # noqa: E402
from scipy.optimize import minimize
from scipy.special import ellipk

BACKENDS = ("rapier", "analytic")
FREE_LIMITS = {"joint_limits_deg": {f"theta{i}": [-359.0, 359.0] for i in (1, 2, 3)}}
QUIET = {"noise": {"enabled": False}, "soil": {"model": "none"}}


@pytest.fixture(scope="module")
def oracle(paper):
    return ArmOracle(paper)


POSES = [np.radians(p) for p in ([20.0, -80.0, -40.0], [0.0, -60.0, 10.0], [30.0, -110.0, -60.0])]


# --- the numpy oracle and the simulator describe the same arm ------------------------------------


@pytest.mark.parametrize("k", range(len(POSES)))
def test_energy_tip_and_lengths_match_numpy_model(paper, oracle, k):
    s = sim.Simulator(paper, passive=True)
    q = POSES[k]
    qd = np.array([0.3, -0.5, 0.8])
    s.reset(q, qd)
    assert np.allclose(s.q, q, rtol=0, atol=1e-15)
    assert np.allclose(s.qd, qd, rtol=0, atol=1e-15)
    assert s.energy() == pytest.approx(oracle.energy(q, qd), rel=1e-12, abs=1e-9)
    o, a = oracle.frames(q)
    tip = o[2] + rot(a[2]) @ np.array([oracle.length[2], 0.0])
    assert np.allclose(s.tip(), tip, rtol=0, atol=1e-12)
    assert np.allclose(s.cylinder_lengths(), oracle.cylinder_lengths(q), rtol=0, atol=1e-12)
    assert np.allclose(s.cylinder_lengths_of(q), oracle.cylinder_lengths(q), rtol=0, atol=1e-12)
    # lengths -> angles inverts angles -> lengths
    assert np.allclose(s.joint_angles_of(oracle.cylinder_lengths(q)), q, rtol=0, atol=1e-9)


def test_initial_state_is_levelling_start_at_rest(paper):
    s = sim.Simulator(paper)
    lv = paper["levelling"]
    assert s.t == 0.0
    assert s.dt == paper["simulation"]["dt"]
    assert np.allclose(s.tip(), [lv["x_start"], lv["grade_z"]], atol=1e-12)
    assert np.sum(s.q) == pytest.approx(np.radians(lv["phi_deg"]), abs=1e-12)
    assert np.all(s.qd == 0.0)
    s.step(n=10)
    assert s.t == pytest.approx(10 * s.dt, rel=1e-12)


# --- passive arm: energy and the pendulum --------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("q0", [(-1.0, 0.4, 0.3), (-1.2, 0.2, -0.6)], ids=["swing-a", "swing-b"])
def test_passive_frictionless_arm_conserves_energy(paper, oracle, backend, q0):
    # At a stated step: semi-implicit Euler's energy error is O(dt) (bounded, not growing); at the
    # paper preset's default 1 ms it is 10x this (docs/design.md, "Physics step").
    cfg = paper.replace(
        {
            **FREE_LIMITS,
            **QUIET,
            "simulation": {"backend": backend, "joint_damping": [0.0] * 3, "dt": 1e-4},
        }
    )
    s = sim.Simulator(cfg, passive=True)
    q0 = np.array(q0)
    s.reset(q0)
    e0 = oracle.energy(q0, np.zeros(3))
    # energy scale: the swing energy above the potential minimum (scipy, on the numpy model)
    v_min = minimize(oracle.potential, np.radians([-90.0, 0.0, 0.0]), tol=1e-12).fun
    scale = e0 - v_min
    assert scale > 1e3
    worst = 0.0
    kinetic = 0.0
    while s.t < 5.0 - 1e-9:
        s.step(n=25)
        worst = max(worst, abs(oracle.energy(s.q, s.qd) - e0))
        kinetic = max(kinetic, oracle.kinetic(s.q, s.qd))
        assert np.all(np.abs(s.q) < np.radians(350.0)), "reached the widened joint limits"
    assert s.t == pytest.approx(5.0, abs=1e-9)
    assert kinetic > 0.5 * scale  # it really swung
    # measured: 2.6e-4 (swing-a), 1.2e-4 (swing-b), both backends
    assert worst / scale < 1e-3, f"energy drift {worst / scale:.2e} of {scale:.0f} J"


@pytest.mark.parametrize(
    "backend",
    [
        "rapier",
        "analytic",
    ],
)
def test_joint_stops_never_add_energy(paper, oracle, backend):
    cfg = paper.replace({**QUIET, "simulation": {"backend": backend}})
    s = sim.Simulator(cfg, passive=True)
    q0 = np.array([0.3, -1.2, -0.8])
    s.reset(q0)
    e0 = oracle.energy(q0, np.zeros(3))
    lo = np.radians([cfg["joint_limits_deg"][f"theta{i}"][0] for i in (1, 2, 3)])
    hi = np.radians([cfg["joint_limits_deg"][f"theta{i}"][1] for i in (1, 2, 3)])
    gain = -np.inf
    for _ in range(100):  # 2 s
        s.step(n=int(round(0.02 / s.dt)))
        assert np.all(s.q >= lo - 1e-3) and np.all(s.q <= hi + 1e-3), "joint passed its stop"
        gain = max(gain, oracle.energy(s.q, s.qd) - e0)
    assert np.isclose(s.q[0], lo[0], atol=1e-3), "the boom should rest on its lower stop"
    assert gain < 10.0, f"energy rose by {gain:.1f} J at the stops"


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("amplitude_deg", [5.0, 90.0])
def test_boom_alone_swings_with_the_exact_pendulum_period(paper, backend, amplitude_deg):
    """Stick and bucket reduced to 1 g with their centres of mass on their pins: the boom is a
    compound pendulum, T = 4 sqrt(I_O / (m g d)) K(sin^2(theta0 / 2))."""
    tiny = {"mass": 1e-3, "com": [0.0, 0.0], "inertia_com": 1e-4}
    cfg = paper.replace(
        {
            **FREE_LIMITS,
            **QUIET,
            "links": {"stick": tiny, "bucket": tiny},
            "simulation": {"backend": backend},
        }
    )
    boom = cfg["links"]["boom"]
    m, com, g = boom["mass"], np.array(boom["com"]), cfg["simulation"]["gravity"]
    d = np.linalg.norm(com)
    i_pivot = boom["inertia_com"] + m * d**2
    hanging = -np.pi / 2 - np.arctan2(com[1], com[0])
    theta0 = np.radians(amplitude_deg)
    expected = 4.0 * np.sqrt(i_pivot / (m * g * d)) * ellipk(np.sin(theta0 / 2) ** 2)

    s = sim.Simulator(cfg, passive=True)
    s.reset([hanging + theta0, 0.0, 0.0])
    t, th = [], []
    while s.t < 2.2 * expected:
        s.step(n=10)
        t.append(s.t)
        th.append(s.q[0] - hanging)
    t, th = np.array(t), np.array(th)
    i = np.flatnonzero(np.sign(th[:-1]) != np.sign(th[1:]))
    crossings = t[i] - th[i] * (t[i + 1] - t[i]) / (th[i + 1] - th[i])
    assert len(crossings) >= 4
    period = 2.0 * np.mean(np.diff(crossings))
    # measured: relative error 3e-6 (5 deg) and 3e-6 / 5e-7 (90 deg); the small-angle formula
    # would be 18 % off at 90 deg
    assert period == pytest.approx(expected, rel=5e-5)
    assert np.max(np.abs(th)) == pytest.approx(theta0, rel=1e-3)


def test_passive_arm_has_no_actuator_or_soil_force(paper):
    s = sim.Simulator(paper, passive=True)
    s.step(n=500)
    assert np.all(s.rod_forces() == 0.0)
    assert np.all(s.soil_force() == 0.0)
    assert np.any(s.qd != 0.0)  # it falls


# --- holding a pose with the hydraulics ----------------------------------------------------------


@pytest.mark.parametrize(
    ("preset", "seconds", "noise", "tolerance"),
    [
        ("paper", 10.0, True, 0.01),
        ("realistic", 60.0, True, 0.02),
        ("realistic", 60.0, False, 1e-3),
    ],
    ids=["paper-10s", "realistic-60s", "realistic-60s-noise-free"],
)
def test_hold_without_blow_up(preset, seconds, noise, tolerance):
    """Holding the start pose at the default step, soil as configured: the arm stays put and the
    pressures stay physical (a 60 s hold for the valve hydraulics)."""
    cfg = config.load(preset).replace({"noise": {"enabled": noise}})
    s = sim.Simulator(cfg, seed=3)
    q0 = s.q.copy()
    relief = cfg["hydraulics"]["relief_pressure"]
    worst = 0.0
    chunk = 5000
    history = []
    for _ in range(int(round(seconds / (chunk * s.dt)))):
        s.step(n=chunk)
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.pressures()))
        worst = max(worst, np.max(np.abs(s.q - q0)))
        history.append(s.pressures().ravel())
        if preset == "realistic":
            p = s.pressures()
            assert np.all(p >= 0.0) and np.all(p <= 1.05 * relief), p
    assert s.t == pytest.approx(seconds, abs=1e-6)
    # measured: 0.9 mrad (paper, 10 s, noisy), 10.9 mrad (realistic, 60 s, noisy: the boom's
    # slow loop under process noise), 0.63 mrad (realistic, noise-free)
    assert worst < tolerance
    assert np.max(np.abs(s.qd)) < 0.1
    if preset == "realistic" and not noise:
        # it settles: rates vanish and the pressures stop moving (measured < 0.1 % in 10 s)
        assert np.max(np.abs(s.qd)) < 1e-4
        history = np.array(history)
        assert np.allclose(history[-1], history[-21], rtol=0.01)


def test_paper_soil_force_along_the_levelling_pass(paper):
    """F_t = k_c b h against the tip velocity, F_n = psi F_t normal to it (upwards), with h the
    depth below the untouched flat ground ahead of the tip; 13.6 kN at h = 0.1 m."""
    cfg = paper.replace({"noise": {"enabled": False}})
    ref = trajectory.levelling(cfg, dt=1e-3)
    r = sim.run(cfg, ref, sim.pid(), seeds=[0])[0]
    soil, ground = cfg["soil"]["paper"], cfg["soil"]["terrain"]["ground_z"]
    mid = slice(2000, 8000)  # tip speed > 0.13 m/s: tanh(v / 0.01 m/s) = 1
    depth = ground - r.tip[mid, 1]
    assert np.allclose(r.cut_depth[mid], depth, atol=1e-4)
    v = np.gradient(r.tip, r.t, axis=0)[mid]
    along = v / np.linalg.norm(v, axis=1, keepdims=True)
    normal = np.stack([-along[:, 1], along[:, 0]], axis=1)
    normal *= np.sign(normal[:, 1:2])  # out of the soil
    f_t = soil["k_c"] * soil["b"] * r.cut_depth[mid]
    expected = -f_t[:, None] * along + soil["psi"] * f_t[:, None] * normal
    force = r.soil_force[mid]
    # measured: within 0.05 % of F_t
    assert np.max(np.linalg.norm(force - expected, axis=1) / f_t) < 2e-3
    assert np.mean(force[:, 0]) == pytest.approx(181.3e3 * 0.75 * 0.1, rel=5e-3)
    # no soil, no force: before the tip enters and with the model off
    off = sim.run(cfg.replace({"soil": {"model": "none"}}), short_levelling(cfg, 0.5), sim.pid())
    assert np.all(off[0].soil_force == 0.0)


@pytest.mark.parametrize(
    ("preset", "q_tol", "len_tol"), [("paper", 1e-9, 1e-9), ("realistic", 2e-3, 5e-4)]
)
def test_cylinder_command_drives_the_arm_to_that_pose(preset, q_tol, len_tol):
    """The input is the desired rod lengths: lengths computed here (numpy four-bar and pins) for a
    target pose bring the arm there. Measured after 2 s: 9e-15 rad (servo), 0.6 mrad and 0.16 mm
    (valve: Coulomb friction leaves a small dead band)."""
    cfg = config.load(preset).replace(QUIET)
    arm = ArmOracle(cfg)
    s = sim.Simulator(cfg)
    target = s.q + np.radians([3.0, -4.0, 5.0])
    u = arm.cylinder_lengths(target)
    s.step(u, n=int(round(2.0 / s.dt)))
    assert np.max(np.abs(s.q - target)) < q_tol
    assert np.max(np.abs(s.cylinder_lengths() - u)) < len_tol
    # a command beyond the stroke is clipped to the end stop, not an error
    s.step([10.0, 0.1, 1.5], n=10)


# --- statics: cylinder forces against gravity ----------------------------------------------------


@pytest.mark.parametrize("preset", ["paper", "realistic"])
@pytest.mark.parametrize("k", range(len(POSES)))
def test_static_rod_forces_balance_gravity(preset, k):
    cfg = config.load(preset).replace(QUIET)
    arm = ArmOracle(cfg)
    s = sim.Simulator(cfg)
    s.reset(POSES[k])
    s.step(n=int(round(2.0 / s.dt)))  # 2 s holding the reset pose
    q = s.q
    assert np.max(np.abs(s.qd)) < 1e-3
    torque = s.rod_forces() * arm.moment_arms(q)
    expected = arm.gravity_torque(q)
    # measured: 5e-10 (servo), 1.2e-4 (valve, friction and the remaining creep)
    rel = 1e-6 if preset == "paper" else 2e-3
    assert np.allclose(torque, expected, rtol=rel, atol=rel * np.max(np.abs(expected)))
    if preset == "realistic":
        # the force comes from the chamber pressures over the piston areas (less friction)
        cyl = cfg["cylinders"]
        p = s.pressures()
        for i, name in enumerate(("boom", "stick", "bucket")):
            bore, rod = cyl[name]["bore"], cyl[name]["rod_diameter"]
            a_cap, a_ann = np.pi * bore**2 / 4, np.pi * (bore**2 - rod**2) / 4
            hydraulic = p[i, 0] * a_cap - p[i, 1] * a_ann
            coulomb = cfg["hydraulics"]["valve"]["coulomb_friction"][i]
            assert abs(hydraulic - s.rod_forces()[i]) <= coulomb + 1e-6 * abs(hydraulic)


# --- determinism ---------------------------------------------------------------------------------


def short_levelling(cfg, seconds=1.0):
    ref = trajectory.levelling(cfg, dt=1e-3)
    n = int(round(seconds / ref.dt)) + 1
    return trajectory.Trajectory(
        t=ref.t[:n], q=ref.q[:n], qd=ref.qd[:n], qdd=ref.qdd[:n], tip=ref.tip[:n]
    )


FIELDS = [f for f in sim.RunResult.__dataclass_fields__ if f != "seed"]


def same_run(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS)


def test_simulator_same_seed_bit_identical(paper):
    def trace(seed):
        s = sim.Simulator(paper, seed=seed)
        out = []
        for _ in range(20):
            s.step(n=100)
            out.append(np.concatenate([s.q, s.qd, s.measure(), s.pressures().ravel()]))
        return np.array(out)

    a, b, c = trace(5), trace(5), trace(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("preset", ["paper", "realistic"])
def test_run_batch_equals_single_runs_bit_for_bit(preset):
    cfg = config.load(preset)
    ref = short_levelling(cfg)
    ctl = sim.pid()
    batch = sim.run(cfg, ref, ctl, seeds=[1, 2, 3])
    assert [r.seed for r in batch] == [1, 2, 3]
    singles = [sim.run(cfg, ref, ctl, seeds=[s])[0] for s in (1, 2, 3)]
    for a, b in zip(batch, singles, strict=True):
        assert same_run(a, b)
    again = sim.run(cfg, ref, ctl, seeds=[3, 2, 1])
    assert same_run(again[0], batch[2]) and same_run(again[2], batch[0])
    # different seeds differ, in the measurements and (process noise) in the true motion
    assert not np.array_equal(batch[0].q_measured, batch[1].q_measured)
    assert not np.array_equal(batch[0].q, batch[1].q)
    # the shapes the docstring promises
    n = len(ref.t)
    r = batch[0]
    assert r.t.shape == (n,) and np.allclose(r.t, ref.t, atol=1e-12)
    for name, cols in [("q", 3), ("tip", 2), ("pressures", 6), ("rod_force", 3)]:
        assert getattr(r, name).shape == (n, cols), name
    assert np.array_equal(r.q_desired, ref.q)


def test_batch_results_do_not_depend_on_the_thread_count(tmp_path):
    """The same seeded batch on 1 and on 2 rayon threads (fresh interpreters), bit for bit."""
    code = (
        "import sys, numpy as np\n"
        "from excavator import sim, config, trajectory\n"
        "cfg = config.load('paper')\n"
        "r = trajectory.levelling(cfg, dt=1e-3)\n"
        "r = trajectory.Trajectory(t=r.t[:501], q=r.q[:501], qd=r.qd[:501], qdd=r.qdd[:501],"
        " tip=r.tip[:501])\n"
        "runs = sim.run(cfg, r, sim.pid(), seeds=[1, 2, 3, 4, 5])\n"
        "np.savez(sys.argv[1], **{f'{x.seed}_{k}': getattr(x, k) for x in runs"
        " for k in ('q', 'q_measured', 'u', 'pressures')})\n"
    )
    out = {}
    for threads in ("1", "2"):
        path = tmp_path / f"threads{threads}.npz"
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        subprocess.run([sys.executable, "-c", code, str(path)], env=env, check=True, timeout=120)
        out[threads] = np.load(path)
    assert len(out["1"].files) == 20
    for key in out["1"].files:
        assert np.array_equal(out["1"][key], out["2"][key]), key


def test_noise_free_runs_do_not_depend_on_seed(paper):
    cfg = paper.replace({"noise": {"enabled": False}})
    ref = short_levelling(cfg, 0.5)
    a, b = sim.run(cfg, ref, sim.pid(), seeds=[1, 99])
    assert same_run(a, b)
    assert np.array_equal(a.q_measured, a.q)


# --- measurement noise statistics ----------------------------------------------------------------


def test_measurement_noise_matches_configured_variance(paper):
    variance = np.array([1e-6, 4e-6, 2.5e-5])
    cfg = paper.replace({"noise": {"measurement_variance": variance.tolist()}})
    s = sim.Simulator(cfg, seed=11)
    n = 20000
    err = np.array([s.measure() for _ in range(n)]) - s.q
    std = err.std(axis=0, ddof=1)
    # sampling error of a std from 20000 samples: 0.5 %; measured ratios 0.998, 0.988, 1.005
    assert np.allclose(std / np.sqrt(variance), 1.0, atol=0.03), std
    assert np.all(np.abs(err.mean(axis=0)) < 4 * np.sqrt(variance / n))
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 0.05)


def test_run_measurements_carry_the_configured_noise(paper):
    cfg = paper.replace({"noise": {"measurement_variance": [4e-6, 4e-6, 4e-6]}})
    r = sim.run(cfg, short_levelling(cfg, 2.0), sim.pid(), seeds=[4])[0]
    err = r.q_measured - r.q
    assert np.allclose(err.std(axis=0, ddof=1), 2e-3, rtol=0.08)


def test_noise_disabled_measures_truth(paper):
    s = sim.Simulator(paper.replace({"noise": {"enabled": False}}))
    s.step(n=50)
    assert np.array_equal(s.measure(), s.q)


# --- bad input -----------------------------------------------------------------------------------


@pytest.fixture
def plant(paper):
    return sim.Simulator(paper)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda s: s.step([1.5, 1.4]), "u"),
        (lambda s: s.step([1.5, 1.4, 1.6, 1.0]), "u"),
        (lambda s: s.step([np.nan, 1.4, 1.6]), "u"),
        (lambda s: s.reset([0.1, -1.0]), "q"),
        (lambda s: s.reset([0.1, -1.0, -0.5, 0.0]), "q"),
        (lambda s: s.reset([0.1, -1.0, -0.5], [0.0, 0.0]), "qd"),
        (lambda s: s.reset([0.1, np.inf, -0.5]), "q"),
        (lambda s: s.set_joint_command([0.1]), "q_desired"),
        (lambda s: s.cylinder_lengths_of([0.1, 0.2]), "q"),
        (lambda s: s.joint_angles_of([1.5]), "lengths"),
    ],
)
def test_wrong_length_or_non_finite_input_names_the_argument(plant, call, name):
    with pytest.raises(ValueError) as info:
        call(plant)
    assert str(info.value).startswith(f"{name} "), str(info.value)


@pytest.mark.parametrize("n", [0, -1, -100])
def test_step_count_must_be_positive(plant, n):
    t = plant.t
    with pytest.raises(ValueError, match="n must be"):
        plant.step(n=n)
    assert plant.t == t


def test_non_integer_step_count_is_rejected(plant):
    with pytest.raises((TypeError, ValueError)):
        plant.step(n=2.5)


def test_reset_outside_joint_limits(plant):
    with pytest.raises(ValueError, match="theta1.*outside its limits"):
        plant.reset([2.0, -1.0, -0.5])


def test_unreachable_inverse_kinematics(plant):
    with pytest.raises(ValueError, match="unreachable"):
        plant.inverse_kinematics(20.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        plant.inverse_kinematics(np.nan, 0.0, 0.0)


def test_cylinder_length_outside_stroke(plant):
    with pytest.raises(ValueError, match="boom"):
        plant.joint_angles_of([10.0, 1.4, 1.5])


def test_run_bad_inputs(paper):
    ref = short_levelling(paper, 0.1)
    with pytest.raises(ValueError, match="q0"):
        sim.run(paper, ref, sim.pid(), q0=[0.1, 0.2])
    with pytest.raises(ValueError, match="period"):
        sim.run(paper, ref, sim.pid(period=0.0))
    # A period that is not a whole number of physics steps (dt 1e-3 s) would run the controller at
    # a rate it was not designed for.
    for period in (1.5e-3, 5e-4):
        with pytest.raises(ValueError, match="whole number of physics steps"):
            sim.run(paper, ref, sim.pid(period=period))
    with pytest.raises(ValueError):
        sim.run(paper, ref, {"kind": "magic", "period": 1e-3})
    short = trajectory.Trajectory(
        t=ref.t[:1], q=ref.q[:1], qd=ref.qd[:1], qdd=ref.qdd[:1], tip=ref.tip[:1]
    )
    with pytest.raises(ValueError, match="lengths"):
        sim.run(paper, short, sim.pid())
    backwards = trajectory.Trajectory(
        t=ref.t[::-1].copy(), q=ref.q, qd=ref.qd, qdd=ref.qdd, tip=ref.tip
    )
    with pytest.raises(ValueError, match="increasing"):
        sim.run(paper, backwards, sim.pid())
    two_cols = trajectory.Trajectory(t=ref.t, q=ref.q[:, :2], qd=ref.qd, qdd=ref.qdd, tip=ref.tip)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        sim.run(paper, two_cols, sim.pid())
    with pytest.raises(ValueError, match="kp"):
        sim.pid(kp=[1.0, 2.0])


def _bad_reference(paper, edit):
    ref = short_levelling(paper, 0.1)
    q = edit(ref.q.copy())
    return trajectory.Trajectory(t=ref.t, q=q, qd=ref.qd, qdd=ref.qdd, tip=ref.tip)


@pytest.mark.parametrize(
    "call",
    [
        lambda c: sim.run(c, _bad_reference(c, lambda q: q * np.nan), sim.pid()),
        lambda c: sim.run(c, _bad_reference(c, lambda q: q + 5.0), sim.pid()),
        lambda c: sim.run(c, short_levelling(c, 0.1), {**sim.pid(), "kp": [np.nan] * 3}),
        lambda c: sim.run(c, short_levelling(c, 0.1), sim.pid(period=np.nan)),
        lambda c: sim.run(c, short_levelling(c, 0.1), sim.feedforward(models=[(1.0, 2.0, 3.0)])),
        lambda c: sim.run(
            c,
            short_levelling(c, 0.1),
            sim.discrete_lqg(
                np.full((6, 6), np.nan),
                np.zeros((6, 3)),
                np.zeros((3, 6)),
                np.zeros((3, 6)),
                np.zeros((6, 3)),
                1e-3,
            ),
        ),
        lambda c: trajectory.arm_pose(c, [np.nan, 0.0, 0.0]),
        lambda c: trajectory.cylinder_lengths(c, np.full((2, 3), np.nan)),
        lambda c: trajectory.levelling(c, dt=100.0),
    ],
    ids=[
        "nan-reference",
        "reference-beyond-limits",
        "nan-gain",
        "nan-period",
        "models-not-three",
        "nan-lqg-matrix",
        "nan-pose",
        "nan-lengths",
        "dt-longer-than-path",
    ],
)
def test_malformed_input_is_a_value_error_not_a_panic(paper, call):
    # a Rust panic would surface as pyo3's PanicException (a BaseException): not caught here
    with pytest.raises(ValueError):
        call(paper)


def test_extreme_but_finite_input_is_handled(paper):
    s = sim.Simulator(paper)
    s.step([1e300, 1e300, 1e300], n=10)  # clipped to the strokes
    assert np.all(np.isfinite(s.q))
    with pytest.raises(excavator.SimulationError):  # 1e10 rad/s: diverges at once, says so
        s.reset(s.q, [1e10, 0.0, 0.0])
        s.step(n=1)


@pytest.mark.parametrize("seed", [-1, 2**64], ids=["negative", "too-large"])
def test_bad_seed_is_a_value_error_naming_it(paper, seed):
    with pytest.raises(ValueError, match="seed"):
        sim.Simulator(paper, seed=seed)


# --- divergence ----------------------------------------------------------------------------------


def paper_lqg_matrices():
    """The paper's linear joint models (Table 1) and printed gains K, L, built here in numpy."""
    table = [(1.1285e-4, 0.020057, 1.0), (1.0065e-4, 0.020011, 1.0), (1.0001e-4, 0.020000, 1.0)]
    k_printed = [(386.30, 7.06), (386.30, 7.06), (446.21, 4.46)]
    l_printed = [(0.0651, -2.4979), (0.0626, -2.4980), (0.0625, -2.4980)]
    A, B, C = np.zeros((6, 6)), np.zeros((6, 3)), np.zeros((3, 6))
    K, L = np.zeros((3, 6)), np.zeros((6, 3))
    for i, (m, b, c) in enumerate(table):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[0.0, 1.0], [-c / m, -b / m]]
        B[2 * i + 1, i] = 1.0 / m
        C[i, 2 * i] = 1.0
        K[i, 2 * i : 2 * i + 2] = k_printed[i]
        L[2 * i : 2 * i + 2, i] = l_printed[i]
    return A, B, C, K, L


def assert_says_when(message: str, t_max: float):
    import re

    match = re.search(r"t = ([0-9.eE+-]+) s", message)
    assert match, message
    assert 0.0 <= float(match.group(1)) <= t_max
    assert "q = [" in message  # and in which state


def test_exploding_servo_raises_simulation_error_from_step(paper):
    # omega_n dt = 10: the sampled servo is stable at any step but all but deadbeat here; asked
    # for a 0.5 rad jump of the stick, it drives the joint rate past the plant's 100 rad/s bound.
    bad = paper.replace(
        {"hydraulics": {"servo": {"omega_n": [1e4] * 3}}, "simulation": {"dt": 1e-3}}
    )
    s = sim.Simulator(bad)
    jump = s.q.copy()
    jump[1] += 0.5
    s.set_joint_command(jump)
    with pytest.raises(excavator.SimulationError) as info:
        s.step(n=1000)
    assert isinstance(info.value, RuntimeError)
    assert "diverged" in str(info.value)
    assert_says_when(str(info.value), 1.0)


def test_exploding_servo_raises_simulation_error_from_run(paper):
    bad = paper.replace(
        {"hydraulics": {"servo": {"omega_n": [1e4] * 3}}, "simulation": {"dt": 1e-3}}
    )
    with pytest.raises(excavator.SimulationError) as info:
        sim.run(bad, short_levelling(bad, 0.5), sim.pid(), seeds=[0, 1])
    assert "seed" in str(info.value)
    assert_says_when(str(info.value), 0.5)


def test_unstable_controller_raises_simulation_error(paper):
    """The paper's continuous K through a 1 kHz zero-order hold is unstable (spectral radius ~58,
    docs/reference/boreks2201.md): the controller's output runs to infinity; the run must stop and
    say when."""
    A, B, C, K, L = paper_lqg_matrices()
    ctl = sim.continuous_lqg(A, B, C, K, L, period=1e-3)
    with pytest.raises(excavator.SimulationError) as info:
        sim.run(paper, short_levelling(paper, 1.0), ctl, seeds=[0])
    message = str(info.value)
    assert "not finite" in message
    assert_says_when(message, 1.0)


def test_study_refines_the_physics_step_to_the_controller_period(paper):
    from excavator.study import at_controller_period

    assert paper["simulation"]["dt"] == 1e-3
    assert at_controller_period(paper, 2e-3) is paper
    assert at_controller_period(paper, 1e-3) is paper
    assert at_controller_period(paper, 5e-4)["simulation"]["dt"] == pytest.approx(5e-4, rel=1e-15)
    # 300 Hz: four steps of 0.8333 ms, not three of 1.111 ms (never a longer step).
    assert at_controller_period(paper, 1 / 300)["simulation"]["dt"] == pytest.approx(1 / 1200)
    fine = at_controller_period(paper, 1 / 300)
    ref = short_levelling(fine, 0.05)
    r = sim.run(fine, ref, sim.pid(period=1 / 300), seeds=[0])[0]
    assert np.allclose(np.diff(r.t), 1 / 300)


@pytest.mark.parametrize("backend, tol", [("analytic", 1e-5), ("rapier", 1e-4)])
@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_paper_servo_step_is_table1_zoh_response(backend, tol, dt):
    """The paper preset's joint servo, on the nonlinear arm, answers a 1 deg step of one desired
    angle with SciPy's zero-order-hold response of Table 1's 1/(m s^2 + b s + c) at the samples,
    whatever the physics step (hydraulics.rs, SampledServo). The preset stores Table 1's omega
    and zeta to 5-6 digits; rapier's own integration differs from semi-implicit Euler in detail."""
    from scipy import signal

    cfg = config.load("paper").replace(
        {
            "noise": {"enabled": False},
            "soil": {"model": "none"},
            "simulation": {"dt": dt, "backend": backend},
        }
    )
    table1 = cfg["paper"]["table1"]
    q0 = trajectory.levelling(cfg, dt=1.0).q[0]
    step = np.radians(1.0)
    n = int(round(0.2 / dt))
    t = np.arange(n) * dt
    for i, joint in enumerate(("boom", "stick", "bucket")):
        plant = sim.Simulator(cfg)
        plant.reset(q0)
        command = q0.copy()
        command[i] += step
        plant.set_joint_command(command)
        y = np.empty(n)
        for k in range(n):
            y[k] = plant.q[i] - q0[i]
            plant.step()
        m, b, c = (table1[joint][k] for k in "mbc")
        _, expected, _ = signal.lsim(signal.lti([c], [m, b, c]), np.full(n, step), t, interp=False)
        err = np.max(np.abs(y - expected)) / step
        assert err < tol, f"{joint}: {err:.2e} of the step"
