"""The whole path a user with a machine takes: a plan, run on the simulator as the machine, its
log, the fit, the design from the fit, the controller file, the Rust controller running from that
file, and the design validated in closed loop on the simulator."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from excavator import cli, config, excitation, sim, study, trajectory
from excavator.controller_file import load_fit, step
from excavator.logs import write_log

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A three-joint PRBS on the realistic arm (soil off, noise on), logged at 100 Hz with 10 %
    jitter, fitted by the CLI."""
    out = tmp_path_factory.mktemp("e2e")
    cfg = config.load("realistic").replace({"soil": {"model": "none"}})
    p = excitation.plan(cfg, "boom,stick,bucket", "prbs", 40.0, amplitude_deg=2.0, seed=5)
    log = excitation.replay(cfg, p, jitter=0.1, seed=2)
    path = write_log(out / "log.csv", log.t, log.commands, log.measured)
    assert cli.main(["identify", "--data", str(path), "--out", str(out)]) == 0
    return out


def test_the_fit_of_all_three_joints_validates(fitted):
    fit = json.loads((fitted / "identification.json").read_text())
    assert set(fit) == {"boom", "stick", "bucket"}
    for joint, f in fit.items():
        assert f["validation_fit_percent"] > 85.0, joint
        assert 0.9 < f["c"] < 1.1, joint


def test_design_from_the_fit_writes_a_controller_file(fitted, capsys):
    out = fitted / "controller.json"
    code = cli.main(
        ["design", "--preset", "realistic", "--model", str(fitted / "identification.json"),
         "--rate", "1000", "--json", "--out", str(out)]
    )  # fmt: skip
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    file = json.loads(out.read_text())
    fit = load_fit(fitted / "identification.json")
    assert file["format"] == "excavator-controller" and file["version"] == 1
    assert file["delays_s"] == [fit[j]["tau"] for j in ("boom", "stick", "bucket")]
    assert file["discrete"]["K"] == printed["discrete"]["K"]
    assert file["models"][0]["m"] == fit["boom"]["m"]


def test_the_fitted_design_tracks_the_levelling_pass_on_the_simulator(fitted):
    fit = load_fit(fitted / "identification.json")
    cfg = config.load("realistic").replace({"noise": {"enabled": True}})
    from excavator.design import design

    d = design(cfg, {j: (f["m"], f["b"], f["c"]) for j, f in fit.items()}, rate=1000.0)
    dd = d.discrete
    ref = trajectory.levelling(cfg, dt=1e-3)
    controller = sim.discrete_lqg(dd["Ad"], dd["Bd"], d.C, dd["K"], dd["M"], period=1e-3)
    r = sim.run(study.at_controller_period(cfg, 1e-3), ref, controller)[0]
    error = np.abs(r.q - r.q_desired).max(axis=0)
    assert np.all(error < np.radians(1.0)), np.degrees(error)


@pytest.mark.skipif(shutil.which("cargo") is None, reason="needs cargo")
def test_the_rust_example_runs_the_file_as_python_does(fitted, capsys):
    out = fitted / "controller.json"
    if not out.exists():
        cli.main(
            ["design", "--preset", "realistic", "--model", str(fitted / "identification.json"),
             "--out", str(out)]
        )  # fmt: skip
        capsys.readouterr()
    file = json.loads(out.read_text())
    rng = np.random.default_rng(0)
    y = np.array(file["operating_point"]["y"]) + 1e-3 * rng.normal(size=(50, 3))
    measurements = fitted / "measurements.csv"
    write_log(measurements, np.arange(50.0), {j: y[:, i] for i, j in enumerate(file["joints"])})
    # The example reads the angles only: drop the time column.
    lines = measurements.read_text().splitlines()
    measurements.write_text("\n".join(line.split(",", 1)[1] for line in lines) + "\n")
    run = subprocess.run(
        ["cargo", "run", "-q", "-p", "lqg_core", "--example", "run_controller", "--",
         str(out), str(measurements)],
        cwd=ROOT, capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    rows = np.array([[float(v) for v in line.split(",")[1:]] for line in run.stdout.split()[1:]])
    x = np.zeros(6)
    ref = np.zeros(6)
    ref[0::2] = file["operating_point"]["y"]
    expected = []
    for k in range(50):
        u, x = step(file, x, y[k], ref, ref)
        expected.append(u)
    assert rows.shape == (50, 3)
    np.testing.assert_allclose(rows, np.array(expected), rtol=1e-9, atol=1e-12)
