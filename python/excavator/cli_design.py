"""``excavator design``: a configuration's joint models and the LQG designs on them.

``--model FIT.json`` designs from a fit (``excavator identify --json``, from the simulator or a
log) and ``--out`` writes the controller file (:mod:`excavator.controller_file`).

The continuous design (K from the CARE, L from the filter Riccati equation) and the discrete one
at ``--rate`` (ZOH model, K from the DARE, the current-estimate Kalman gain M) with the weights of
the configuration's ``[paper.design]``. On the ``paper`` preset's Table 1 the continuous gains are
printed beside the paper's own print.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from . import paper
from .config import load
from .design import Design, design


def _poles(values) -> list[list[float]]:
    """Poles as [re, im] pairs, sorted by real then imaginary part."""
    return [[float(v.real), float(v.imag)] for v in sorted(values, key=lambda v: (v.real, v.imag))]


def _pole_line(values, fmt: str = ".5g") -> str:
    return ", ".join(
        f"{p.real:{fmt}}{p.imag:+{fmt}}j" for p in sorted(values, key=lambda v: (v.real, v.imag))
    )


def design_dict(d: Design, weights: dict, source: str) -> dict:
    """The JSON of ``excavator design``: the model, the continuous design at the top level (K,
    L and their poles, rad/s) and the discrete design under ``discrete`` (poles in the z-plane)."""
    dd = d.discrete
    return {
        "config": source,
        "model_source": d.source,
        "model": {j: dict(zip("mbc", d.models[j], strict=True)) for j in paper.JOINTS},
        "A": d.A.tolist(),
        "B": d.B.tolist(),
        "C": d.C.tolist(),
        **{key: weights[key] for key in ("Q_diag", "R_diag", "W_diag", "V_diag")},
        "K": d.K.tolist(),
        "L": d.L.tolist(),
        "regulator_poles": _poles(d.regulator_poles),
        "estimator_poles": _poles(d.estimator_poles),
        "discrete": {
            "rate_hz": dd["rate_hz"],
            "Ad": dd["Ad"].tolist(),
            "Bd": dd["Bd"].tolist(),
            "K": dd["K"].tolist(),
            "M": dd["M"].tolist(),
            "regulator_poles": _poles(dd["regulator_poles"]),
            "estimator_poles": _poles(dd["estimator_poles"]),
            "regulator_spectral_radius": dd["regulator_spectral_radius"],
            "estimator_spectral_radius": dd["estimator_spectral_radius"],
            "continuous_K_sampled_spectral_radius": dd["continuous_K_sampled_spectral_radius"],
        },
        "paper": {"K": paper.K_PRINTED, "L": paper.L_PRINTED},
    }


def run_design(args: argparse.Namespace) -> int:
    from .cli import _config_of, _positive

    _positive("--rate", args.rate, "controller rate in Hz")
    name = _config_of(args)
    cfg = load(name)
    if "paper" not in cfg:
        raise ValueError(
            f"{name}: the configuration has no [paper] section (design weights and Table 1)"
        )
    models, fit = None, None
    if args.model == "identified":
        from .identification import identify

        models = {j: (f.m, f.b, f.c) for j, f in identify(cfg).items()}
    elif args.model != "table1":
        from .controller_file import load_fit

        fit = load_fit(args.model)
        models = {j: (f["m"], f["b"], f["c"]) for j, f in fit.items()}
    d = design(cfg, models, rate=args.rate)
    weights = cfg["paper"]["design"]
    if args.out is not None:
        from pathlib import Path

        from .controller_file import controller_dict

        source = f"{cfg.source}, models {args.model}"
        text = json.dumps(controller_dict(d, weights, fit, source), indent=2) + "\n"
        Path(args.out).write_text(text)
    if args.json:
        print(json.dumps(design_dict(d, weights, cfg.source), indent=2))
        return 0
    # The paper's print is of its own Table 1 and weights: compare only with those.
    printed = name == "paper" and d.source == "table1"
    np.set_printoptions(precision=5, suppress=False, linewidth=120)
    print(f"Configuration {cfg.source}; joint models 1/(m s^2 + b s + c) ({d.source}):")
    for j in paper.JOINTS:
        m, b, c = d.models[j]
        wn = np.sqrt(c / m)
        print(
            f"  {j:<7} m = {m:.4e}  b = {b:.6f}  c = {c:.3f}   "
            f"wn = {wn:6.2f} rad/s  zeta = {b / (2 * np.sqrt(m * c)):.3f}"
        )
    note = "        (paper's print in brackets)" if printed else ""
    print(f"\nContinuous design. Regulator gain K = lqr(A, B, Q, R){note}")
    for i, j in enumerate(paper.JOINTS):
        kp, kd = d.K[i, 2 * i], d.K[i, 2 * i + 1]
        off = np.abs(np.delete(d.K[i], [2 * i, 2 * i + 1])).max()
        ref = "   [{:.2f} {:.2f}]".format(*paper.K_PRINTED[j]) if printed else ""
        print(f"  {j:<7} [{kp:9.4f} {kd:8.4f}]{ref}   max |off-block| = {off:.1e}")
    print(f"Estimator gain L = lqe(A, I, C, W, V){note}")
    for i, j in enumerate(paper.JOINTS):
        lp, lv = d.L[2 * i, i], d.L[2 * i + 1, i]
        ref = ""
        if printed:
            pp, pv = paper.L_PRINTED[j]
            differs = "  (printed value differs from the exact solution)" if j == "boom" else ""
            ref = f"   [{pp:.4f} {pv:.4f}]{differs}"
        print(f"  {j:<7} [{lp:8.4f} {lv:8.4f}]{ref}")
    print("Closed-loop poles of A - B K (rad/s):")
    print("  " + _pole_line(d.regulator_poles))
    print("Estimator poles of A - L C (rad/s):")
    print("  " + _pole_line(d.estimator_poles))

    dd = d.discrete
    print(f"\nDiscrete design at {dd['rate_hz']:g} Hz (ZOH model; K = dlqr, M = dlqe filter gain)")
    for i, j in enumerate(paper.JOINTS):
        kp, kd = dd["K"][i, 2 * i], dd["K"][i, 2 * i + 1]
        mp, mv = dd["M"][2 * i, i], dd["M"][2 * i + 1, i]
        print(f"  {j:<7} K [{kp:9.4f} {kd:8.4f}]   M [{mp:8.5f} {mv:9.4f}]")
    print(
        f"Closed-loop poles of Ad - Bd K (z-plane), spectral radius "
        f"{dd['regulator_spectral_radius']:.4f}:"
    )
    print("  " + _pole_line(dd["regulator_poles"], ".4f"))
    print(f"Estimator spectral radius {dd['estimator_spectral_radius']:.4f}; the continuous K")
    print(
        f"sampled at this rate would give {dd['continuous_K_sampled_spectral_radius']:.3g} "
        "(unstable above 1)."
    )
    return 0
