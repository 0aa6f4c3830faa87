"""The command line: `excavator design` output and error exits."""

from __future__ import annotations

import json
import subprocess
import sys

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
