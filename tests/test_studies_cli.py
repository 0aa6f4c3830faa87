"""``excavator montecarlo`` and ``excavator sweep`` write their files and summaries; bad
arguments exit 2 with one line; every script in ``examples/`` runs in its quick mode."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from excavator.cli import main

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))
SHORT = ["--set", "levelling.duration=2.0"]


def test_montecarlo_writes_runs_summary_and_figures(tmp_path, capsys):
    code = main(
        ["montecarlo", "--preset", "paper", *SHORT, "--runs", "3", "--out", str(tmp_path), "--json"]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["runs"] == 3 and summary["failures"] == 0
    assert summary["controller"] == "lqi-discrete" and summary["preset"] is None
    assert set(summary["levelling_error_m"]) == {"x_max_abs", "z_max_abs", "x_rmse", "z_rmse"}
    assert set(summary["levelling_error_m"]["z_max_abs"]) == {"p50", "p95", "p99", "max"}
    names = {p.name for p in tmp_path.iterdir()}
    assert {"summary.json", "fig_mc_errors.png", "fig_mc_envelope.png"} <= names
    assert names & {"runs.parquet", "runs.csv"}


def test_sweep_writes_its_table(tmp_path, capsys):
    code = main(
        [
            "sweep",
            "--preset",
            "paper",
            *SHORT,
            "--grid",
            "soil.paper.k_c=1e5,3e5",
            "--grid",
            "controller=lqg-discrete,pid",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert len(summary["points"]) == 4
    assert {p["soil.paper.k_c"] for p in summary["points"]} == {1e5, 3e5}


@pytest.mark.parametrize(
    "argv",
    [
        ["montecarlo", "--runs", "0"],
        ["sweep", "--grid", "nokey"],
        ["sweep"],
        ["montecarlo", "--preset", "paper", "--set", "uncertainty.soil.k_c_cov=3", "--runs", "1"],
    ],
)
def test_bad_arguments_exit_2(argv, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("excavator: error:")


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_in_quick_mode(script, tmp_path):
    done = subprocess.run(
        [sys.executable, str(script), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert any(tmp_path.iterdir())
