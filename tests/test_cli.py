"""The command line: `excavator design` output and error exits."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from excavator import cli


def test_design_json_reports_the_paper_gains(capsys):
    assert cli.main(["design", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    K = out["K"]
    assert round(K[0][0], 2) == 386.30 and round(K[0][1], 2) == 7.06
    assert round(K[2][4], 2) == 446.21 and round(K[2][5], 2) == 4.46
    assert round(out["L"][0][0], 4) == 0.0642  # printed 0.0651, see docs/results.md
    assert len(out["regulator_poles"]) == 6
    assert all(re < 0 for re, _ in out["regulator_poles"] + out["estimator_poles"])


def test_design_table_is_printed(capsys):
    assert cli.main(["design"]) == 0
    text = capsys.readouterr().out
    assert "386.2996" in text and "Estimator poles" in text


def test_unknown_command_exits_2_with_one_line():
    result = subprocess.run(
        [sys.executable, "-m", "excavator.cli", "frobnicate"], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("argv", [["design", "--bogus"], []])
def test_bad_arguments_exit_2(argv):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2


# --- levelling and identify -------------------------------------------------------------------

PAPER_TABLE1 = {
    "boom": (1.1285e-4, 0.020057, 1.0),
    "stick": (1.0065e-4, 0.020011, 1.0),
    "bucket": (1.0001e-4, 0.020000, 1.0),
}


@pytest.fixture(scope="module")
def levelling_out(tmp_path_factory):
    """One run of the README's main job (default preset and controller), shared by the tests."""
    out = tmp_path_factory.mktemp("levelling")
    result = subprocess.run(
        [sys.executable, "-m", "excavator.cli", "levelling", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    return out, json.loads(result.stdout)


def test_levelling_writes_metrics_figures_and_series(levelling_out):
    out, printed = levelling_out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics == printed
    for name in (
        "fig2_identification.png",
        "fig4_path.png",
        "fig5_joints.png",
        "fig6_levelling_error.png",
        "timeseries.npz",
    ):
        assert (out / name).stat().st_size > 1000, name
    for key in (
        "preset",
        "seed",
        "controller",
        "fit_percent",
        "levelling_error_m",
        "baselines",
        "paper",
        "wall_time_s",
    ):
        assert key in metrics
    assert metrics["preset"] == "paper" and metrics["controller"] == "lqg"
    assert set(metrics["fit_percent"]) == {"boom", "stick", "bucket"}
    assert set(metrics["levelling_error_m"]) == {"x_max_abs", "z_max_abs", "x_rmse", "z_rmse"}
    assert set(metrics["baselines"]) == {"pid_ideal", "pid"}


def test_levelling_meets_the_papers_accuracy(levelling_out):
    """The paper's accuracy on the default preset: fit >= 99 % per joint, levelling error
    within 4 cm (x) and 1.5 cm (z)."""
    _, m = levelling_out
    assert all(f >= 99.0 for f in m["fit_percent"].values()), m["fit_percent"]
    assert m["levelling_error_m"]["x_max_abs"] <= 0.04
    assert m["levelling_error_m"]["z_max_abs"] <= 0.015
    # The RMSE cannot exceed the maximum.
    e = m["levelling_error_m"]
    assert e["x_rmse"] <= e["x_max_abs"] and e["z_rmse"] <= e["z_max_abs"]


def test_levelling_series_reproduce_the_metrics(levelling_out):
    """The stored time series give the reported numbers (metric definitions recomputed here).

    The PID baselines are stored at every controller sample, so their series give their metrics
    exactly. The continuous LQG's metrics come from its full-rate recording (every 1e-5 s); what
    is stored is that recording thinned to 1 kHz, so its error can only be at most the metric.
    """
    import numpy as np

    out, m = levelling_out
    with np.load(out / "timeseries.npz") as series:
        e = series["pid/tip"] - series["pid/tip_desired"]
        q, qd = series["pid/q"], series["pid/q_desired"]
        e_main = series["main/tip"] - series["main/tip_desired"]
        t_main = series["main/t"]
    pid = m["baselines"]["pid"]
    assert np.max(np.abs(e[:, 0])) == pytest.approx(pid["levelling_error_m"]["x_max_abs"])
    assert np.sqrt(np.mean(e[:, 1] ** 2)) == pytest.approx(pid["levelling_error_m"]["z_rmse"])
    fit = 100 * (
        1 - np.linalg.norm(qd[:, 2] - q[:, 2]) / np.linalg.norm(qd[:, 2] - qd[:, 2].mean())
    )
    assert fit == pytest.approx(pid["fit_percent"]["bucket"])
    assert np.max(np.abs(e_main[:, 0])) <= m["levelling_error_m"]["x_max_abs"]
    assert np.max(np.abs(e_main[:, 1])) <= m["levelling_error_m"]["z_max_abs"]
    assert np.allclose(np.diff(t_main), 1e-3)


def test_every_stored_series_ends_at_the_end_of_the_pass(levelling_out):
    import numpy as np

    out, m = levelling_out
    with np.load(out / "timeseries.npz") as series:
        for run in ("main", "pid_ideal", "pid"):
            t = series[f"{run}/t"]
            assert t[0] == 0.0 and t[-1] == pytest.approx(10.0, abs=1e-9), run
            assert len(t) == 10001, run


def test_rate_does_not_change_the_continuous_lqg_nor_its_baselines(levelling_out, tmp_path):
    """``--rate`` applies to the discrete controllers only; each run reports the rate it used."""
    _, default = levelling_out
    result = subprocess.run(
        [sys.executable, "-m", "excavator", "levelling", "--rate", "200", "--json"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    assert "ignores the controller rate 200 Hz" in result.stderr
    m = json.loads(result.stdout)
    assert m["levelling_error_m"] == default["levelling_error_m"]
    assert m["baselines"] == default["baselines"]
    assert m["controller_rate_hz"] == 1e5
    assert default["baselines"]["pid"]["controller_rate_hz"] == 1000.0


def test_identify_json_matches_table1_within_the_issue_bounds(capsys):
    assert cli.main(["identify", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for joint, (m, b, c) in PAPER_TABLE1.items():
        fit = out[joint]
        assert abs(fit["m"] - m) <= 0.15 * m
        assert abs(fit["b"] - b) <= 0.15 * b
        assert abs(fit["c"] - c) <= 0.05 * c
        assert fit["fit_percent"] > 99.0
        assert {"m_se", "b_se", "c_se"} <= set(fit)


def test_discrete_lqg_study_runs(tmp_path, capsys):
    assert cli.main(["levelling", "--controller", "lqg-discrete", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "lqg-discrete" in text and "levelling error" in text
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["design"]["discrete"]["regulator_spectral_radius"] < 1.0
    assert metrics["design"]["discrete"]["continuous_K_sampled_spectral_radius"] > 1.0
    assert metrics["physics_dt_s"] == 1e-3 and metrics["controller_rate_hz"] == 1000.0


def test_study_records_the_refined_physics_step(tmp_path):
    # 3 kHz does not divide the paper preset's 1 ms step: the study runs at 1/3000 s and says so
    argv = ["levelling", "--controller", "pid", "--rate", "3000", "--out", str(tmp_path)]
    assert cli.main(argv) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["physics_dt_s"] == pytest.approx(1.0 / 3000.0, rel=1e-12)


def _run_cli(*argv):
    return subprocess.run(
        [sys.executable, "-m", "excavator.cli", *argv], capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["levelling", "--preset", "bogus"], "bogus"),
        (["levelling", "--config", "/nonexistent/machine.toml"], "machine.toml"),
        (["levelling", "--seed", "-1"], "seed"),
        (["levelling", "--controller", "mpc"], "controller"),
        (["levelling", "--rate", "-5", "--controller", "lqg-discrete"], "rate"),
        (["identify", "--preset", "nope"], "nope"),
    ],
)
def test_bad_arguments_give_one_line_and_status_2(argv, fragment):
    result = _run_cli(*argv)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], result.stderr


def test_bad_configuration_file_gives_one_line_and_status_2(tmp_path):
    from excavator import config

    text = config.load("paper").toml.replace("mass = 480.0", "mass = -480.0", 1)
    assert "mass = -480.0" in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    result = _run_cli("identify", "--config", str(bad))
    assert result.returncode == 2
    assert "links.boom.mass" in result.stderr and "Traceback" not in result.stderr
    broken = tmp_path / "broken.toml"
    broken.write_text("[links\nmass = ")
    result = _run_cli("identify", "--config", str(broken))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1


def test_gif_on_request(tmp_path):
    assert (
        cli.main(["levelling", "--controller", "pid", "--gif", "--json", "--out", str(tmp_path)])
        == 0
    )
    gif = (tmp_path / "levelling.gif").read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and len(gif) > 10_000


# --- rod loops ------------------------------------------------------------------------------


def test_rod_loops_json_has_every_pose_cylinder_and_step(capsys):
    assert cli.main(["rod-loops", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 3 * 3 * 4
    assert {(r["pass_fraction"], r["cylinder"]) for r in rows} == {
        (f, c) for f in (0.0, 0.5, 1.0) for c in ("boom", "stick", "bucket")
    }
    # SI units: the steps are 1 and 5 mm in metres
    assert {abs(r["step"]) for r in rows} == {1e-3, 5e-3}
    assert all(15.0 <= r["bandwidth"] for r in rows if abs(r["step"]) == 1e-3)


def test_tune_rod_loop_prints_gains_for_one_cylinder(capsys):
    assert cli.main(["tune-rod-loop", "--cylinder", "bucket", "--evaluations", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cylinder"] == "bucket" and 4 <= out["evaluations"] <= 10
    assert len(out["loops"]) == 6 and len(out["poses"]) == 3
    assert all(out[k] > 0 for k in ("kp", "velocity_feedback", "pressure_feedback"))
    assert cli.main(["tune-rod-loop", "--cylinder", "bucket", "--evaluations", "2"]) == 0
    text = capsys.readouterr().out
    assert "[hydraulics.valve]" in text and "kp = [128, 100," in text


def test_tune_rod_loop_rejects_the_servo_preset_and_unknown_cylinders(capsys):
    assert cli.main(["tune-rod-loop", "--preset", "paper", "--cylinder", "boom"]) == 2
    assert "valve" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["tune-rod-loop", "--cylinder", "arm"])
    assert exit_info.value.code == 2


# --- entry points and messages ------------------------------------------------------------------


def test_version_is_printed_by_the_script_and_by_python_m():
    import excavator

    for argv in (["excavator", "--version"], [sys.executable, "-m", "excavator", "--version"]):
        result = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, result.stderr
        assert result.stdout.strip() == f"excavator {excavator.__version__}"


def test_the_package_namespace_exports_only_its_own_names():
    import excavator

    assert set(excavator.__all__) == {
        "ConfigError",
        "ExcavatorError",
        "RiccatiError",
        "SimulationError",
        "__version__",
    }
    public = {n for n in vars(excavator) if not n.startswith("_")}
    assert not public & {"PackageNotFoundError", "annotations", "version", "metadata"}


def test_an_unwritable_out_is_refused_before_any_work(tmp_path, capsys):
    import time

    blocker = tmp_path / "file"
    blocker.write_text("")
    started = time.perf_counter()
    assert cli.main(["levelling", "--out", str(blocker / "sub")]) == 2
    assert time.perf_counter() - started < 2.0
    err = capsys.readouterr().err
    assert str(blocker / "sub") in err and "--out" in err and "Errno" not in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["tune-rod-loop", "--cylinder", "boom", "--evaluations", "0"], "--evaluations"),
        (["tune-rod-loop", "--cylinder", "boom", "--max-bandwidth", "-3"], "--max-bandwidth"),
        (["levelling", "--rate", "0"], "--rate"),
        (["design", "--rate", "-5"], "--rate"),
    ],
)
def test_errors_name_the_flag_the_user_typed(argv, flag, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"excavator: error: {flag} must be")


def test_a_controller_period_off_the_physics_grid_has_its_own_message():
    from excavator import config, sim, trajectory

    cfg = config.load("paper")
    ref = trajectory.levelling(cfg, dt=0.01)
    with pytest.raises(ValueError) as info:
        sim.run(cfg, ref, sim.pid(period=1.5e-3))
    message = str(info.value)
    assert "shape" not in message
    assert message.startswith("controller period 1.5e-3 s is not a whole number of physics steps")


def test_design_prints_the_continuous_and_discrete_designs_of_a_configuration(capsys):
    assert cli.main(["design", "--preset", "realistic", "--rate", "100", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["config"] == "realistic" and out["model_source"] == "table1"
    d = out["discrete"]
    assert d["rate_hz"] == 100.0
    assert len(d["regulator_poles"]) == 6 and len(d["estimator_poles"]) == 6
    # z-plane poles of a stabilising design lie inside the unit circle
    assert all(np.hypot(re, im) < 1.0 for re, im in d["regulator_poles"] + d["estimator_poles"])
    assert max(np.hypot(re, im) for re, im in d["regulator_poles"]) == pytest.approx(
        d["regulator_spectral_radius"]
    )
    assert np.array(d["K"]).shape == (3, 6) and np.array(d["M"]).shape == (6, 3)
    assert cli.main(["design", "--rate", "250"]) == 0
    text = capsys.readouterr().out
    assert "Discrete design at 250 Hz" in text and "[386.30 7.06]" in text


def test_tune_rod_loop_prints_an_overlay_that_loads_as_printed(capsys, tmp_path):
    from excavator import config

    assert cli.main(["tune-rod-loop", "--cylinder", "stick", "--evaluations", "1"]) == 0
    text = capsys.readouterr().out
    assert "--config" in text
    overlay = text[text.index('base = "realistic"') :]
    (tmp_path / "tuned.toml").write_text(overlay)
    tuned = config.load(str(tmp_path / "tuned.toml"))
    base = config.load("realistic")
    valve, tuned_valve = base["hydraulics"]["valve"], tuned["hydraulics"]["valve"]
    for key in ("kp", "velocity_feedback", "pressure_feedback"):
        assert tuned_valve[key][0] == valve[key][0] and tuned_valve[key][2] == valve[key][2]
        assert tuned_valve[key][1] == pytest.approx(valve[key][1], rel=0.6)
    assert tuned["links"] == base["links"]


def test_a_levelling_pass_above_the_ground_is_refused_naming_the_key(capsys):
    assert cli.main(["levelling", "--set", "levelling.grade_z=-1.0", "--out", "/tmp/x"]) == 2
    err = capsys.readouterr().err
    assert "levelling.grade_z" in err and "below levelling.ground_z" in err


def test_progress_is_silent_when_stderr_is_not_a_terminal(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "excavator", "identify"], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0
    assert result.stderr == ""


def test_progress_is_drawn_on_a_terminal():
    import os
    import pty

    master, slave = pty.openpty()
    try:
        result = subprocess.run(
            [sys.executable, "-m", "excavator", "identify"],
            stdout=subprocess.DEVNULL,
            stderr=slave,
            timeout=300,
        )
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
    assert result.returncode == 0
    drawn = b"".join(chunks).decode(errors="replace")
    assert "identified boom" in drawn and "/3 [" in drawn
