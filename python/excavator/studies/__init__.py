"""Design studies: Monte Carlo over soils, machines and noise, and sweeps over configuration keys
and controllers, on this machine or on any executor, a Dask cluster included.

The pipeline is the levelling study's (:mod:`excavator.study`): the controller is identified and
designed on the nominal machine, as an engineer would, then each run draws its own machine, soil
and noise seed from the configuration's ``[uncertainty]`` spreads (sampled in Rust) and from
``(seed, i)`` alone, and runs the levelling pass. A table is therefore the same bit for bit
whatever the executor, the number of workers or the chunking (every column but ``wall_time_s``).
A run that fails or diverges is a row with its ``status`` and ``error``; so is a run whose drawn
machine could not follow the reference (``status`` ``"stalled"``: a cylinder at its force limit
while the tip stopped, ``docs/studies.md``), which the percentiles leave out and count.

>>> from excavator import studies
>>> mc = studies.monte_carlo("paper", 4, uncertainty={"soil": {"k_c_cov": 0.25}})  # doctest: +SKIP
>>> mc.summary()["levelling_error_m"]["z_max_abs"]["p95"]  # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .. import sim, study
from .._json import json_text
from ..config import Config, load, presets
from . import _executors
from ._executors import DASK_MISSING, connect
from ._tasks import ERRORS, FITS, make_tasks, nominal_spec, sampled

__all__ = [
    "CONTROLLERS",
    "DASK_MISSING",
    "DEFAULT_CONTROLLER",
    "ERRORS",
    "FITS",
    "MonteCarloResult",
    "connect",
    "monte_carlo",
    "nominal",
    "percentiles",
    "sweep",
]

#: The controllers a study runs: the sampled ones (a study is many runs; the continuous LQG runs at
#: a 1e-5 s physics step).
CONTROLLERS = tuple(c for c in study.CONTROLLERS if c not in study.CONTINUOUS_CONTROLLERS)
#: The controller of a study when none is given.
DEFAULT_CONTROLLER = "lqi-discrete"
#: The percentiles of :meth:`MonteCarloResult.summary`.
PERCENTILES = {"p50": 50.0, "p95": 95.0, "p99": 99.0}

_designs: dict[tuple[str, str, float], dict] = {}


def _spec(cfg: Config, controller: str, rate: float) -> dict:
    """The controller designed on ``cfg``'s nominal machine, computed once per process."""
    key = (cfg.toml, controller, rate)
    if key not in _designs:
        _designs[key] = nominal_spec(cfg, controller, rate)
    return _designs[key]


def _check(controller: str, rate: float | None, cfg: Config) -> float:
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    rate = cfg["timing"]["controller_rate_hz"] if rate is None else rate
    if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a positive number of Hz, got {rate!r}")
    return float(rate)


def _count(name: str, n) -> int:
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"{name} must be a positive whole number, got {n!r}")
    return n


def percentiles(values: Iterable[float]) -> dict[str, float]:
    """p50, p95, p99 (numpy's linear interpolation) and max of ``values``; NaN when empty."""
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {**dict.fromkeys(PERCENTILES, math.nan), "max": math.nan}
    out = {k: float(np.percentile(v, p)) for k, p in PERCENTILES.items()}
    out["max"] = float(v.max())
    return out


def _table(rows: list[dict], order: Sequence[str]) -> pd.DataFrame:
    table = pd.DataFrame(rows)
    table = table.sort_values(list(order), kind="stable").reset_index(drop=True)
    return table


def _gather(tasks, executor, progress) -> tuple[list[dict], dict, dict]:
    """Every task's rows, and the envelopes and series by run index."""
    rows: list[dict] = []
    envelopes: dict = {}
    series: dict = {}
    for out in _executors.execute(tasks, executor, progress):
        rows.extend(out["rows"])
        envelopes.update(out["envelopes"])
        series.update(out["series"])
    return rows, envelopes, series


@dataclass
class MonteCarloResult:
    """A Monte Carlo study: :attr:`table` has one row per run (the drawn parameters, the noise
    ``seed``, the ``controller``, the levelling errors ``x_max_abs``, ``z_max_abs``, ``x_rmse``,
    ``z_rmse`` in m, the tracking fits ``fit_boom`` ... in percent, ``status`` (``ok``,
    ``stalled``, ``diverged``, ``failed``), ``error`` (what stalled, or the error) and
    ``wall_time_s``); :attr:`envelope_t` (s) and :attr:`envelope_e` (runs, samples, 2) the tip
    error e_x, e_z (m) of the successful runs at a few hundred instants; :attr:`series` the whole
    time series (``sim.RunResult`` by run index) if ``keep_series``."""

    table: pd.DataFrame
    config: Config
    controller: str
    seed: int
    rate_hz: float
    preset: str | None
    wall_time_s: float
    envelope_t: np.ndarray
    envelope_e: np.ndarray
    series: dict[int, sim.RunResult] = field(default_factory=dict)

    @property
    def ok(self) -> pd.DataFrame:
        """The rows of the runs that finished."""
        return self.table[self.table["status"] == "ok"]

    def summary(self) -> dict:
        """The content of ``summary.json``: ``runs``, ``seed``, ``controller``, ``preset``,
        ``levelling_error_m`` (p50 / p95 / p99 / max of each error over the runs of status
        ``ok``), ``stalled`` (runs whose machine could not follow the reference), ``failures``
        (runs that did not finish) and ``wall_time_s``."""
        ok = self.ok
        stalled = int((self.table["status"] == "stalled").sum())
        return {
            "runs": len(self.table),
            "seed": self.seed,
            "controller": self.controller,
            "controller_rate_hz": self.rate_hz,
            "preset": self.preset,
            "config": self.config.source,
            "levelling_error_m": {k: percentiles(ok[k]) for k in ERRORS},
            "stalled": stalled,
            "failures": int(len(self.table) - len(ok) - stalled),
            "wall_time_s": self.wall_time_s,
        }

    def plot(self, directory: str | Path) -> list[Path]:
        """Write ``fig_mc_errors.png`` (the distributions of the maximum errors against the
        paper's bounds) and ``fig_mc_envelope.png`` (percentile bands of e_x(t), e_z(t)) into
        ``directory``; returns their paths."""
        from ._plots import envelope_figure, errors_figure

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        return [errors_figure(self, directory), envelope_figure(self, directory)]

    def write(self, directory: str | Path) -> list[Path]:
        """``runs.parquet`` (or ``runs.csv`` without pyarrow), ``summary.json`` and the figures."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        written = [write_table(self.table, directory / "runs")]
        summary = directory / "summary.json"
        summary.write_text(json_text(self.summary()))
        return [*written, summary, *self.plot(directory)]


def write_table(table: pd.DataFrame, stem: Path) -> Path:
    """``stem.parquet`` with pyarrow, else ``stem.csv``."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        path = stem.with_suffix(".csv")
        table.to_csv(path, index=False)
        return path
    path = stem.with_suffix(".parquet")
    table.to_parquet(path, index=False)
    return path


def nominal(cfg: Config) -> Config:
    """``cfg`` without its ``[uncertainty]`` section: only the noise seed varies between runs."""
    lines, keep = [], True
    for line in cfg.toml.splitlines():
        if line.startswith("["):
            keep = not line.strip("[] ").startswith("uncertainty")
        if keep:
            lines.append(line)
    return Config("\n".join(lines) + "\n", f"{cfg.source} without [uncertainty]")


def _with_uncertainty(cfg: Config, uncertainty: Mapping | bool | None) -> Config:
    if uncertainty is None or uncertainty is True:
        return cfg
    if uncertainty is False:
        return nominal(cfg)
    if not isinstance(uncertainty, Mapping):
        raise TypeError(
            "uncertainty must be None, False or a mapping like {'soil': {'k_c_cov': 0.25}}, "
            f"got {type(uncertainty).__name__}"
        )
    return cfg.replace({"uncertainty": uncertainty})


def monte_carlo(
    config: Config | str,
    runs: int,
    *,
    controller: str = DEFAULT_CONTROLLER,
    seed: int = 0,
    uncertainty: Mapping | bool | None = None,
    redesign: bool = False,
    executor=None,
    keep_series: bool = False,
    rate: float | None = None,
    chunk_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> MonteCarloResult:
    """``runs`` levelling passes, run i on the machine, soil and noise drawn from ``(seed, i)``.

    Parameters
    ----------
    config : Config or str
        The nominal machine: a preset, a TOML path or a :class:`~excavator.config.Config`; its
        ``[uncertainty]`` section gives the spreads.
    runs : int
        Number of runs.
    controller : str
        One of :data:`CONTROLLERS`, at ``rate`` Hz (default: the configuration's
        ``timing.controller_rate_hz``).
    seed : int
        The study's seed.
    uncertainty : mapping or False, optional
        Merged into the configuration's ``[uncertainty]`` (``docs/configuration.md``);
        ``False`` drops it (the nominal machine and soil, only the noise seed varies).
    redesign : bool
        Identify and design the controller on each run's drawn machine instead of once on the
        nominal one (much slower: an identification per run).
    executor : None, concurrent.futures.Executor or dask.distributed.Client
        ``None`` runs in Rust on every core here; otherwise each task of ``chunk_size`` runs goes
        to the executor as plain data and runs on one of its cores.
    keep_series : bool
        Keep every run's time series (:attr:`MonteCarloResult.series`); without it only the
        metrics and a thinned error envelope are kept (about 7 kB per run).
    progress : callable, optional
        Called with the number of runs each finished task held.

    Returns
    -------
    MonteCarloResult

    See Also
    --------
    sweep : a full grid over configuration keys and controllers.
    excavator.study.levelling_study : one run with its baselines and figures.

    Examples
    --------
    >>> from excavator import studies
    >>> cfg = "paper"
    >>> mc = studies.monte_carlo(cfg, 2, uncertainty={"soil": {"k_c_cov": 0.2}})  # doctest: +SKIP
    >>> list(mc.table["status"])  # doctest: +SKIP
    ['ok', 'ok']
    """
    started = time.perf_counter()
    runs = _count("runs", runs)
    sim._seed(seed)
    base = _with_uncertainty(load(config), uncertainty)
    rate = _check(controller, rate, base)
    spec = None if redesign else _spec(base, controller, rate)
    cfg = sampled(base, rate)
    size = _count("chunk_size", chunk_size or _executors.default_chunk(executor))
    job = {"controller": controller, "rate": rate, "spec": spec, "seed": seed}
    tasks = make_tasks(cfg, range(runs), size, **job, keep_series=keep_series)
    rows, envelopes, series = _gather(tasks, executor, progress)
    table = _table(rows, ["index"])
    ok = [i for i in table["index"][table["status"] == "ok"] if i in envelopes]
    if ok:
        envelope_t = envelopes[ok[0]][:, 0]
        envelope_e = np.stack([envelopes[i][:, 1:] for i in ok])
    else:
        envelope_t, envelope_e = np.zeros(0), np.zeros((0, 0, 2))
    fields = sim.RunResult.__dataclass_fields__
    kept = {i: sim.RunResult(**{k: s[k] for k in fields}) for i, s in sorted(series.items())}
    preset = config if isinstance(config, str) and config in presets() else None
    return MonteCarloResult(
        table=table,
        config=base,
        controller=controller,
        seed=int(seed),
        rate_hz=rate,
        preset=preset,
        wall_time_s=time.perf_counter() - started,
        envelope_t=envelope_t,
        envelope_e=envelope_e,
        series=kept,
    )


def _toml_value(v) -> str:
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if isinstance(v, list | tuple | np.ndarray):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"a grid value must be a number, string, boolean or list, got {v!r}")


#: Grid keys that are not configuration keys.
STUDY_KEYS = ("controller", "rate")


def sweep(
    config: Config | str,
    grid: Mapping[str, Sequence],
    *,
    controller: str = DEFAULT_CONTROLLER,
    seeds: Iterable[int] = range(1),
    seed: int = 0,
    rate: float | None = None,
    redesign: bool = False,
    executor=None,
    chunk_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Every point of ``grid`` (dotted configuration keys, and ``controller`` and ``rate`` (Hz),
    each with its list of values), each run for the runs ``seeds`` of the study of seed
    ``seed`` (run i draws from ``(seed, i)``: the same noise and draws at every point).

    The controller is designed once per controller and rate on the nominal ``config``
    (``redesign=True``: on each grid point's configuration). Returns a DataFrame with the grid's
    columns then :func:`monte_carlo`'s, in grid order then run order.

    See Also
    --------
    monte_carlo : many runs of one configuration.

    Examples
    --------
    >>> from excavator import studies
    >>> grid = {"soil.paper.k_c": [1e5, 3e5], "controller": ["lqg-discrete", "pid"]}
    >>> table = studies.sweep("paper", grid, seeds=range(2))  # doctest: +SKIP
    >>> len(table)  # doctest: +SKIP
    8
    """
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError("grid must be a non-empty mapping of keys to lists of values")
    values = {}
    for key, vals in grid.items():
        vals = list(vals) if not isinstance(vals, str) else [vals]
        if not vals:
            raise ValueError(f"grid key {key!r} has no values")
        values[key] = vals
    indices = [int(i) for i in seeds]
    for i in indices:
        sim._seed(i)
    if not indices:
        raise ValueError("seeds must hold at least one run index")
    sim._seed(seed)
    base = load(config)
    size = _count("chunk_size", chunk_size or _executors.default_chunk(executor))
    tasks = []
    for point, combo in enumerate(itertools.product(*values.values())):
        columns = dict(zip(values, combo, strict=True))
        ctl = columns.get("controller", controller)
        sets = [f"{k}={_toml_value(v)}" for k, v in columns.items() if k not in STUDY_KEYS]
        cfg = base.set(*sets)
        hz = _check(ctl, columns.get("rate", rate), cfg)
        spec = _spec(cfg if redesign else base, ctl, hz)
        job = {"controller": ctl, "rate": hz, "spec": spec, "seed": seed}
        grid_point = {k: v for k, v in columns.items() if k != "controller"}
        tasks += make_tasks(
            sampled(cfg, hz), indices, size, **job, columns={"_point": point, **grid_point}
        )
    rows, _, _ = _gather(tasks, executor, progress)
    table = _table(rows, ["_point", "index"])
    grid_columns = [k for k in values if k != "controller"]
    rest = [c for c in table.columns if c not in grid_columns and c != "_point"]
    return table[grid_columns + rest]
