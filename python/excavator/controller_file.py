"""The controller file of ``excavator design --out controller.json`` and the fitted models that
``excavator design --model FIT.json`` designs from.

The file (format ``excavator-controller``, version 1, documented in ``docs/logs.md``) holds what
a controller on the machine needs: the discrete design (``Ad, Bd, C, K, M``) at ``rate_hz``, the
continuous one (``A, B, C, K, L``), the per-joint feedforward models and dead times, and the
operating point of the fitted models. ``lqg_core::controller_file`` reads it (serde) and runs the
discrete LQG from it without allocating per step.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from . import paper
from .design import Design

__all__ = ["FORMAT", "VERSION", "controller_dict", "load_fit", "step"]

FORMAT = "excavator-controller"
VERSION = 1


def load_fit(path: str | Path) -> dict[str, dict[str, float]]:
    """The joint models of a fit (``excavator identify --json`` or ``--data ... --json``):
    ``{joint: {"m", "b", "c", "tau", "u_offset", "y_offset"}}`` for boom, stick and bucket (the
    dead time and the operating point are 0 where the fit has none).

    Examples
    --------
    >>> import json, os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "fit.json")
    >>> fit = {j: {"m": 1e-4, "b": 0.02, "c": 1.0} for j in ("boom", "stick", "bucket")}
    >>> _ = open(p, "w").write(json.dumps(fit))
    >>> load_fit(p)["stick"]["tau"]
    0.0
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(
            f"--model {path}: no such file (expected table1, identified or a fit JSON)"
        ) from None
    except json.JSONDecodeError as error:
        raise ValueError(f"--model {path}: not JSON ({error.msg} at line {error.lineno})") from None
    if not isinstance(data, dict):
        raise ValueError(f"--model {path}: expected an object keyed by joint")
    out = {}
    for joint in paper.JOINTS:
        if joint not in data:
            raise ValueError(
                f"--model {path}: no model for {joint}; the design needs boom, stick and bucket"
            )
        entry = data[joint]
        model = {}
        for key, default in (("m", None), ("b", None), ("c", None), ("tau", 0.0),
                             ("u_offset", 0.0), ("y_offset", 0.0)):  # fmt: skip
            value = entry.get(key, default) if isinstance(entry, dict) else None
            if not isinstance(value, int | float) or not np.isfinite(value):
                raise ValueError(f"--model {path}: {joint}.{key} must be a finite number")
            model[key] = float(value)
        for key in ("m", "b", "c"):
            if model[key] <= 0:
                raise ValueError(f"--model {path}: {joint}.{key} must be positive")
        if model["tau"] < 0:
            raise ValueError(f"--model {path}: {joint}.tau must be >= 0")
        out[joint] = model
    return out


def controller_dict(
    d: Design, weights: dict, fit: dict[str, dict[str, float]] | None, source: str
) -> dict[str, Any]:
    """The controller file of a design with a discrete part (``design(..., rate=...)``)."""
    if not d.discrete:
        raise ValueError("the controller file needs the discrete design (a rate)")
    dd = d.discrete
    fit = fit or {j: {"tau": 0.0, "u_offset": 0.0, "y_offset": 0.0} for j in paper.JOINTS}
    return {
        "format": FORMAT,
        "version": VERSION,
        "joints": list(paper.JOINTS),
        "rate_hz": float(dd["rate_hz"]),
        "period_s": 1.0 / float(dd["rate_hz"]),
        "models": [
            {"joint": j, **dict(zip("mbc", d.models[j], strict=True)), "tau": fit[j]["tau"]}
            for j in paper.JOINTS
        ],
        "delays_s": [fit[j]["tau"] for j in paper.JOINTS],
        "operating_point": {
            "u": [fit[j]["u_offset"] for j in paper.JOINTS],
            "y": [fit[j]["y_offset"] for j in paper.JOINTS],
        },
        "continuous": {k: getattr(d, k).tolist() for k in ("A", "B", "C", "K", "L")},
        "discrete": {
            "Ad": dd["Ad"].tolist(),
            "Bd": dd["Bd"].tolist(),
            "C": d.C.tolist(),
            "K": dd["K"].tolist(),
            "M": dd["M"].tolist(),
        },
        "weights": {k: weights[k] for k in ("Q_diag", "R_diag", "W_diag", "V_diag")},
        "source": source,
    }


def step(file: dict, x_prior: np.ndarray, y, x_ref, x_ref_next) -> tuple[np.ndarray, np.ndarray]:
    """One sample of the file's controller, as ``lqg_core::controller_file`` runs it: returns
    ``(u, x_prior_next)`` (absolute command; the estimate in deviations).

    Examples
    --------
    >>> from excavator.design import design
    >>> d = design("paper", rate=1000.0)
    >>> weights = dict.fromkeys(("Q_diag", "R_diag", "W_diag", "V_diag"), [])
    >>> f = controller_dict(d, weights, None, "paper")
    >>> u, _ = step(f, np.zeros(6), np.zeros(3), np.zeros(6), np.zeros(6))
    >>> bool(np.allclose(u, 0.0))
    True
    """
    dd = file["discrete"]
    Ad, Bd, C, K, M = (np.asarray(dd[k]) for k in ("Ad", "Bd", "C", "K", "M"))
    u_op = np.asarray(file["operating_point"]["u"])
    op = np.zeros(Ad.shape[0])
    op[0::2] = file["operating_point"]["y"]
    x_post = x_prior + M @ (np.asarray(y) - op[0::2] - C @ x_prior)
    ref, ref_next = np.asarray(x_ref) - op, np.asarray(x_ref_next) - op
    u = np.linalg.pinv(Bd) @ (ref_next - Ad @ ref) - K @ (x_post - ref)
    return u + u_op, Ad @ x_post + Bd @ u
