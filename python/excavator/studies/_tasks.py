"""The work of a study as plain data, and the function that does it on a worker.

A task is a dict of plain values (the configuration's TOML text, the controller's name and rate,
its ``sim.run`` specification of numpy arrays or ``None`` to design on each run's own machine, the
study's seed, a list of run indices, extra columns): it pickles, it crosses any executor, and
:func:`run_task` turns it into rows. Every column of a row is a pure function of the task's data
and the run's index except ``wall_time_s``.
"""

from __future__ import annotations

import numpy as np

from .. import _core, paper, trajectory
from ..config import Config
from ..design import design
from ..identification import identify
from ..metrics import fit_percent, levelling_error
from ..study import at_controller_period, controller_spec

#: Samples of the levelling error kept per run for the percentile envelope (the metrics use every
#: sample; the envelope is a picture).
ENVELOPE_SAMPLES = 400
#: The error metrics of a run, in the table's order.
ERRORS = ("x_max_abs", "z_max_abs", "x_rmse", "z_rmse")
#: The tracking fits of a run (percent, MATLAB ``compare``), one per joint.
FITS = tuple(f"fit_{j}" for j in paper.JOINTS)


def nominal_spec(cfg: Config, controller: str, rate: float) -> dict:
    """The controller's specification, identified and designed on ``cfg``'s nominal machine."""
    if controller == "pid":
        return controller_spec(None, "pid", 1.0 / rate)
    fits = identify(cfg)
    des = design(cfg, {j: (f.m, f.b, f.c) for j, f in fits.items()}, rate=rate)
    spec = controller_spec(des, controller, 1.0 / rate, {j: f.tau for j, f in fits.items()})
    if spec["kind"] == "lqi":
        # The LQI is assembled on each run's own configuration; pinning the sensor delay keeps it
        # the nominal design when a study draws or sweeps the timing.
        spec["sensor_delay"] = float(cfg["timing"]["sensor_delay"])
    return spec


def sampled(cfg: Config, rate: float) -> Config:
    """The configuration whose physics step divides the controller period."""
    return at_controller_period(cfg, 1.0 / rate)


def make_tasks(
    cfg: Config,
    indices: list[int],
    chunk_size: int,
    *,
    controller: str,
    rate: float,
    spec: dict | None,
    seed: int,
    keep_series: bool = False,
    columns: dict | None = None,
) -> list[dict]:
    """One task per ``chunk_size`` runs of ``indices``, all of the same controller, specification,
    study seed and extra ``columns``."""
    return [
        {
            "config": cfg.toml,
            "source": cfg.source,
            "controller": controller,
            "rate": float(rate),
            "spec": spec,
            "seed": int(seed),
            "indices": [int(i) for i in chunk],
            "keep_series": bool(keep_series),
            "columns": dict(columns or {}),
            "threads": 0,
        }
        for chunk in _chunks(list(indices), chunk_size)
    ]


def _chunks(indices: list[int], size: int) -> list[list[int]]:
    return [indices[i : i + size] for i in range(0, len(indices), size)]


def _envelope_index(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, ENVELOPE_SAMPLES)).round().astype(int))


def _row(task: dict, raw: dict) -> tuple[dict, np.ndarray | None, dict | None]:
    row = {
        "index": raw["index"],
        "seed": raw["noise_seed"],
        "controller": task["controller"],
        "rate_hz": task["rate"],
        **task["columns"],
        **raw["values"],
        **dict.fromkeys(ERRORS, np.nan),
        **dict.fromkeys(FITS, np.nan),
        "status": raw["status"],
        "error": raw["error"],
        "wall_time_s": raw["wall_time_s"],
    }
    run = raw["run"]
    if run is None:
        return row, None, None
    e, stats = levelling_error(run["tip"], run["tip_desired"])
    row.update(stats.as_dict())
    for i, name in enumerate(FITS):
        row[name] = float(fit_percent(run["q_desired"][:, i], run["q"][:, i]))
    k = _envelope_index(len(run["t"]))
    envelope = np.column_stack([run["t"][k], e[k]])
    return row, envelope, (run if task["keep_series"] else None)


def _design_on_draw(task: dict, cfg: Config, index: int) -> dict:
    """The controller identified and designed on run ``index``'s own drawn machine."""
    drawn = Config._wrap(
        _core.uncertainty_draw(cfg._rust, task["seed"], index)["config"], cfg.source
    )
    return nominal_spec(drawn, task["controller"], task["rate"])


def run_task(task: dict) -> dict:
    """Do a task: ``{"rows": [...], "envelopes": {index: (n, 3) t, e_x, e_z}, "series": {...}}``.
    A run that fails or diverges is a row with its ``status`` and ``error``."""
    cfg = Config(task["config"], task["source"])
    reference = trajectory.levelling(cfg, dt=1.0 / task["rate"]).arrays()
    batches: list[tuple[dict, list[int]]] = []
    if task["spec"] is not None:
        batches.append((task["spec"], task["indices"]))
    for index in task["indices"] if task["spec"] is None else ():
        batches.append((_design_on_draw(task, cfg, index), [index]))
    rows, envelopes, series = [], {}, {}
    for spec, indices in batches:
        raws = _core.run_study(
            cfg._rust, reference, spec, task["seed"], indices, threads=task["threads"]
        )
        for raw in raws:
            row, envelope, run = _row(task, raw)
            rows.append(row)
            if envelope is not None:
                envelopes[row["index"]] = envelope
            if run is not None:
                series[row["index"]] = run
    return {"rows": rows, "envelopes": envelopes, "series": series}


__all__ = ["ERRORS", "FITS", "make_tasks", "nominal_spec", "run_task", "sampled"]
