"""Machine logs: reading and validating them, and writing them.

A log is a table with a header row: ``t`` (time stamps, s, strictly increasing, not necessarily
uniform) and, for each joint present, ``<joint>_cmd`` (the commanded or desired angle) and
``<joint>`` (the measured angle), joints ``boom``, ``stick``, ``bucket``, any subset; radians
unless read with ``degrees=True``. Other columns are ignored. CSV, or Parquet when ``pyarrow`` is
installed (``pip install excavator[parquet]``); a mapping of column names to arrays (a pandas
``DataFrame`` is one) is read the same way. The format is documented in ``docs/logs.md``.

Every check raises :class:`LogError` with one line naming the file, the column and the row:
no header, missing or duplicated columns, time not strictly increasing, NaN or non-numeric cells,
fewer samples than a fit needs, a command that never moves, a gap between stamps longer than the
stated limit.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import paper
from .errors import ExcavatorError

Array = NDArray[np.float64]

__all__ = ["Log", "LogError", "parse_columns", "read_log", "write_log"]

#: A gap between consecutive stamps longer than this many median sample periods is refused
#: unless a limit is given: the model is simulated across a gap exactly, but a logger that lost
#: that many samples has usually also lost the command sent meanwhile.
DEFAULT_GAP_PERIODS = 10.0


class LogError(ExcavatorError, ValueError):
    """A log that cannot be read or fitted; the message names the column and row."""


@dataclass(frozen=True)
class Log:
    """A validated log: stamps ``t`` (s) and per joint the command ``u`` and measurement ``y``
    (rad), in the order boom, stick, bucket of the joints present."""

    t: Array
    commands: dict[str, Array]
    measured: dict[str, Array]
    source: str = "<log>"

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(self.commands)

    @property
    def period(self) -> float:
        """The median sample period (s)."""
        return float(np.median(np.diff(self.t)))


def parse_columns(text: str | None) -> dict[str, str]:
    """``"boom_cmd=u1,boom=y1,t=time"`` -> ``{"boom_cmd": "u1", ...}`` (log name -> file name).

    Examples
    --------
    >>> parse_columns("t=time, boom_cmd=u1,boom=y1")
    {'t': 'time', 'boom_cmd': 'u1', 'boom': 'y1'}
    """
    if not text:
        return {}
    known = {"t"} | {f"{j}{s}" for j in paper.JOINTS for s in ("", "_cmd")}
    mapping: dict[str, str] = {}
    for item in text.split(","):
        name, sep, column = (part.strip() for part in item.partition("="))
        if not sep or not name or not column:
            raise LogError(f"--columns: {item.strip()!r} is not NAME=COLUMN")
        if name not in known:
            raise LogError(f"--columns: unknown name {name!r}; allowed: {', '.join(sorted(known))}")
        if name in mapping:
            raise LogError(f"--columns: {name!r} is mapped twice")
        mapping[name] = column
    return mapping


def _read_csv(path: Path) -> tuple[list[str], list[list[str]], int]:
    """Header, data rows (as text) and the file line of the first data row."""
    with path.open(newline="") as handle:
        rows = [row for row in csv.reader(handle)]
    # Blank lines (a trailing newline, a blank line before the header) carry nothing.
    lines = [(i + 1, row) for i, row in enumerate(rows) if any(cell.strip() for cell in row)]
    if not lines:
        raise LogError(f"{path}: the log is empty")
    header_line, header = lines[0]
    # A header names columns; a number among its cells means the file starts with data.
    if any(_is_number(cell) for cell in header):
        raise LogError(
            f"{path}: no header: line {header_line} holds numbers; the first line must name the "
            "columns (t, boom_cmd, boom, ...)"
        )
    data = [row for _, row in lines[1:]]
    first = lines[1][0] if len(lines) > 1 else header_line + 1
    return [cell.strip() for cell in header], data, first


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _table(source: Any) -> tuple[str, list[str], dict[str, Any], int | None]:
    """(name, header, columns by name, file line of the first data row or None)."""
    if isinstance(source, str | Path):
        path = Path(source)
        if not path.is_file():
            raise LogError(f"{path}: no such file")
        if path.suffix.lower() in (".parquet", ".pq"):
            try:
                import pyarrow.parquet as pq
            except ImportError:
                raise LogError(
                    f"{path}: reading Parquet needs pyarrow (pip install excavator[parquet])"
                ) from None
            table = pq.read_table(path)
            header = list(table.column_names)
            return str(path), header, {n: table.column(n).to_numpy() for n in set(header)}, None
        header, rows, first = _read_csv(path)
        width = len(header)
        for i, row in enumerate(rows):
            if len(row) != width:
                raise LogError(f"{path}: line {first + i} has {len(row)} cells, the header {width}")
        columns = {name: [row[k] for row in rows] for k, name in enumerate(header)}
        return str(path), header, columns, first
    if hasattr(source, "columns") or isinstance(source, Mapping):
        header = [str(c) for c in source.columns] if hasattr(source, "columns") else list(source)
        return "<table>", header, {n: np.asarray(source[n]) for n in set(header)}, None
    raise LogError(f"a log is a CSV or Parquet path or a table of columns, got {type(source)}")


def _numeric(name: str, column: str, values: Any, where: str, first: int | None) -> Array:
    """The column as floats; a NaN or non-numeric cell raises naming its row and column."""
    out = np.empty(len(values))
    for i, cell in enumerate(values):
        try:
            out[i] = float(cell)
        except (TypeError, ValueError):
            out[i] = math.nan
        if not math.isfinite(out[i]):
            row = f"line {first + i}" if first is not None else f"row {i}"
            shown = cell.strip() if isinstance(cell, str) else cell
            kind = "not a finite number" if _is_number(str(cell)) else "not a number"
            raise LogError(f"{where}: {row}, column {column!r} ({name}): {shown!r} is {kind}")
    return out


def read_log(
    source: Any,
    *,
    columns: Mapping[str, str] | None = None,
    degrees: bool = False,
    joints: tuple[str, ...] | None = None,
    max_gap: float | None = None,
    min_samples: int = 3,
) -> Log:
    """Read and validate a log.

    Parameters
    ----------
    source : str, Path or table
        A CSV or Parquet file, or a mapping / DataFrame of columns.
    columns : mapping, optional
        Log names (``t``, ``boom_cmd``, ``boom``, ...) to the column names of the file.
    degrees : bool
        Angles in the file are in degrees (converted to radians).
    joints : tuple of str, optional
        The joints to read (default: every joint with columns in the log).
    max_gap : float, optional
        The longest allowed step between stamps (s); default :data:`DEFAULT_GAP_PERIODS` median
        periods.
    min_samples : int
        Fewer rows raise.

    Returns
    -------
    Log

    Raises
    ------
    LogError
        With one line naming the file, row and column.

    Examples
    --------
    >>> log = read_log({"t": [0.0, 0.01, 0.02, 0.03], "boom_cmd": [0.3, 0.31, 0.31, 0.3],
    ...                 "boom": [0.3, 0.3, 0.305, 0.309]})
    >>> log.joints, log.period
    (('boom',), 0.01)
    """
    name, header, table, first = _table(source)
    mapping = dict(columns or {})
    seen: set[str] = set()
    for column in header:
        if column in seen:
            raise LogError(f"{name}: column {column!r} appears twice in the header")
        seen.add(column)
    if len(set(mapping.values())) != len(mapping):
        raise LogError(f"{name}: --columns maps two names to one column")

    def column_of(key: str) -> str:
        return mapping.get(key, key)

    for key, column in mapping.items():
        if column not in seen:
            raise LogError(f"{name}: no column {column!r} (mapped from {key!r}); has {header}")
        if key != column and key in seen and key not in mapping.values():
            raise LogError(f"{name}: {key!r} is both a column and mapped to {column!r}")
    if column_of("t") not in seen:
        raise LogError(f"{name}: missing column {column_of('t')!r} (time stamps, s)")
    present = [j for j in paper.JOINTS if column_of(j) in seen or column_of(f"{j}_cmd") in seen]
    wanted = present if joints is None else list(joints)
    if not wanted:
        raise LogError(
            f"{name}: no joint columns; expected <joint>_cmd and <joint> for boom, stick, bucket"
        )
    for j in wanted:
        if j not in paper.JOINTS:
            raise LogError(f"unknown joint {j!r}; allowed: {', '.join(paper.JOINTS)}")
        for key in (f"{j}_cmd", j):
            if column_of(key) not in seen:
                raise LogError(f"{name}: missing column {column_of(key)!r} ({key} of joint {j})")
    t = _numeric("t", column_of("t"), table[column_of("t")], name, first)
    if t.size < min_samples:
        raise LogError(f"{name}: {t.size} samples; the fit needs at least {min_samples}")
    steps = np.diff(t)
    bad = np.nonzero(steps <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        row = f"line {first + i}" if first is not None else f"row {i}"
        raise LogError(
            f"{name}: {row}, column {column_of('t')!r}: time {t[i]:g} s does not increase "
            f"(previous {t[i - 1]:g} s)"
        )
    period = float(np.median(steps))
    limit = DEFAULT_GAP_PERIODS * period if max_gap is None else float(max_gap)
    gaps = np.nonzero(steps > limit)[0]
    if gaps.size:
        i = int(gaps[0]) + 1
        row = f"line {first + i}" if first is not None else f"row {i}"
        stated = "--max-gap" if max_gap is not None else f"{DEFAULT_GAP_PERIODS:g} median periods"
        raise LogError(
            f"{name}: {row}, column {column_of('t')!r}: a gap of {steps[i - 1]:.6g} s after "
            f"{t[i - 1]:g} s exceeds the limit {limit:.6g} s ({stated})"
        )
    scale = math.pi / 180.0 if degrees else 1.0
    commands, measured = {}, {}
    for j in paper.JOINTS:
        if j not in wanted:
            continue
        u = scale * _numeric(
            f"{j}_cmd", column_of(f"{j}_cmd"), table[column_of(f"{j}_cmd")], name, first
        )
        y = scale * _numeric(j, column_of(j), table[column_of(j)], name, first)
        if np.all(u == u[0]):
            raise LogError(
                f"{name}: column {column_of(f'{j}_cmd')!r}: the command of {j} never moves "
                f"(constant {u[0]:g} rad): nothing to identify (choose the joints to fit)"
            )
        commands[j], measured[j] = u, y
    return Log(t=t, commands=commands, measured=measured, source=name)


def write_log(
    path: str | Path,
    t: Array,
    commands: Mapping[str, Array],
    measured: Mapping[str, Array] | None = None,
    *,
    degrees: bool = False,
) -> Path:
    """Write a log (or, without ``measured``, a plan) as CSV in the format :func:`read_log`
    reads: ``t`` then per joint ``<joint>_cmd`` and ``<joint>``.

    Examples
    --------
    >>> import tempfile, os
    >>> p = write_log(os.path.join(tempfile.mkdtemp(), "log.csv"), np.array([0.0, 0.01]),
    ...               {"boom": np.array([0.3, 0.31])}, {"boom": np.array([0.3, 0.3])})
    >>> p.read_text().splitlines()[0]
    't,boom_cmd,boom'
    """
    path = Path(path)
    scale = 180.0 / math.pi if degrees else 1.0
    header = ["t"]
    data = [np.asarray(t, dtype=float)]
    for j in paper.JOINTS:
        if j in commands:
            header.append(f"{j}_cmd")
            data.append(scale * np.asarray(commands[j], dtype=float))
            if measured is not None:
                header.append(j)
                data.append(scale * np.asarray(measured[j], dtype=float))
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        # repr-exact floats: a log read back fits the same numbers that were written.
        writer.writerows([repr(float(v)) for v in row] for row in zip(*data, strict=True))
    return path
