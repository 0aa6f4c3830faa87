"""Reading machine logs: the format, the column map, degrees, and one test per malformed log
(one line on stderr, exit status 2, no traceback)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from excavator import cli
from excavator.logs import LogError, parse_columns, read_log, write_log

GOOD = [
    "t,boom_cmd,boom,extra",
    *(f"{0.01 * k:.2f},{0.3 + 0.01 * (k % 7 > 3):.3f},{0.3 + 0.001 * k:.4f},x" for k in range(60)),
]


def _write(tmp_path, lines, name="log.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_log_is_read_with_its_joints_and_period(tmp_path):
    log = read_log(_write(tmp_path, GOOD))
    assert log.joints == ("boom",)
    assert log.t.size == 60
    assert log.period == pytest.approx(0.01)
    assert log.measured["boom"][5] == pytest.approx(0.305)


def test_the_column_map_and_degrees(tmp_path):
    lines = ["time,u1,y1", *(f"{k * 0.1},{10.0 * (k % 2)},{5.0}" for k in range(10))]
    log = read_log(
        _write(tmp_path, lines), columns=parse_columns("t=time,boom_cmd=u1,boom=y1"), degrees=True
    )
    assert log.commands["boom"][1] == pytest.approx(math.radians(10.0))
    assert log.measured["boom"][0] == pytest.approx(math.radians(5.0))


def test_a_written_log_reads_back_exactly(tmp_path):
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.009, 0.011, 50))
    u, y = rng.normal(size=50), rng.normal(size=50)
    log = read_log(write_log(tmp_path / "w.csv", t, {"stick": u}, {"stick": y}))
    assert np.array_equal(log.t, t) and np.array_equal(log.commands["stick"], u)
    assert np.array_equal(log.measured["stick"], y)


def test_a_table_of_columns_is_read_like_a_file():
    t = np.arange(10) * 0.1
    log = read_log({"t": t, "bucket_cmd": np.sin(t), "bucket": np.cos(t)})
    assert log.joints == ("bucket",)


def _malformed(tmp_path, capsys, lines, *extra):
    path = _write(tmp_path, lines)
    code = cli.main(["identify", "--data", str(path), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


def test_no_header(tmp_path, capsys):
    err = _malformed(tmp_path, capsys, GOOD[1:])
    assert "no header" in err and "line 1" in err


def test_missing_column(tmp_path, capsys):
    lines = [row.split(",", 2)[0] + "," + row.split(",", 2)[1] for row in GOOD]
    err = _malformed(tmp_path, capsys, lines)
    assert "missing column 'boom'" in err


def test_missing_time_column(tmp_path, capsys):
    lines = [",".join(row.split(",")[1:]) for row in GOOD]
    err = _malformed(tmp_path, capsys, lines)
    assert "missing column 't'" in err


def test_duplicated_column(tmp_path, capsys):
    lines = [GOOD[0].replace("extra", "boom"), *GOOD[1:]]
    err = _malformed(tmp_path, capsys, lines)
    assert "'boom' appears twice" in err


def test_time_not_increasing(tmp_path, capsys):
    lines = list(GOOD)
    lines[11] = lines[11].replace("0.10,", "0.09,", 1)
    err = _malformed(tmp_path, capsys, lines)
    assert "line 12" in err and "does not increase" in err and "'t'" in err


def test_nan_cell(tmp_path, capsys):
    lines = list(GOOD)
    cells = lines[21].split(",")
    cells[2] = "nan"
    lines[21] = ",".join(cells)
    err = _malformed(tmp_path, capsys, lines)
    assert "line 22" in err and "column 'boom'" in err and "not a finite number" in err


def test_non_numeric_cell(tmp_path, capsys):
    lines = list(GOOD)
    cells = lines[31].split(",")
    cells[1] = "high"
    lines[31] = ",".join(cells)
    err = _malformed(tmp_path, capsys, lines)
    assert "line 32" in err and "column 'boom_cmd'" in err and "'high' is not a number" in err


def test_fewer_samples_than_the_fit_needs(tmp_path, capsys):
    err = _malformed(tmp_path, capsys, GOOD[:20])
    assert "19 samples" in err and "needs at least" in err


def test_a_command_that_never_moves(tmp_path, capsys):
    lines = [GOOD[0], *(f"{0.01 * k:.2f},0.3,{0.3 + 0.001 * k}," for k in range(60))]
    err = _malformed(tmp_path, capsys, lines)
    assert "never moves" in err and "'boom_cmd'" in err


def test_a_gap_longer_than_the_limit(tmp_path, capsys):
    lines = list(GOOD)
    lines[41:] = [f"{0.5 + float(r.split(',')[0])},{r.split(',', 1)[1]}" for r in lines[41:]]
    err = _malformed(tmp_path, capsys, lines, "--max-gap", "0.1")
    assert "line 42" in err and "gap of 0.51 s" in err and "--max-gap" in err


def test_a_gap_against_the_default_limit(tmp_path, capsys):
    lines = list(GOOD)
    lines[41:] = [f"{0.5 + float(r.split(',')[0])},{r.split(',', 1)[1]}" for r in lines[41:]]
    err = _malformed(tmp_path, capsys, lines)
    assert "10 median periods" in err


def test_a_ragged_row(tmp_path, capsys):
    lines = list(GOOD)
    lines[5] += ",1"
    err = _malformed(tmp_path, capsys, lines)
    assert "line 6 has 5 cells" in err


def test_an_empty_file_and_a_missing_file(tmp_path, capsys):
    _malformed(tmp_path, capsys, [""])
    assert cli.main(["identify", "--data", str(tmp_path / "nope.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_bad_column_maps_and_options(tmp_path, capsys):
    for extra in (["--columns", "boom=y1,boom=y2"], ["--columns", "nonsense"], ["--delay", "x"]):
        err = _malformed(tmp_path, capsys, GOOD, *extra)
        assert extra[0] in err
    with pytest.raises(LogError, match="unknown name 'speed'"):
        parse_columns("speed=v")


def test_excite_writes_a_plan_that_reads_back_as_commands(tmp_path, capsys):
    out = tmp_path / "plan.csv"
    code = cli.main(
        ["excite", "--joint", "stick", "--kind", "steps", "--duration", "8", "--out", str(out)]
    )
    assert code == 0 and "Wrote" in capsys.readouterr().out
    header = out.read_text().splitlines()[0]
    assert header == "t,boom_cmd,stick_cmd,bucket_cmd"


def test_excite_refuses_a_plan_outside_the_joint_limits(tmp_path, capsys):
    code = cli.main(
        ["excite", "--joint", "boom", "--kind", "steps", "--duration", "40",
         "--amplitude-deg", "60", "--out", str(tmp_path / "p.csv")]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "outside the joint limits" in err
