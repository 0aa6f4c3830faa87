"""The ``excavator`` command line.

``excavator design [--json]`` prints the paper's linear model, the gains K and L and the
closed-loop poles, beside the numbers the paper prints. Bad arguments give one line on stderr
and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import paper
from .design import continuous_design
from .errors import ExcavatorError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _poles(values) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in sorted(values, key=lambda v: (v.real, v.imag))]


def _design(args: argparse.Namespace) -> int:
    d = continuous_design()
    if args.json:
        out = {
            "model": {j: dict(zip("mbc", paper.TABLE1[j], strict=True)) for j in paper.JOINTS},
            "A": d.A.tolist(),
            "B": d.B.tolist(),
            "C": d.C.tolist(),
            "Q_diag": list(paper.Q_DIAG),
            "R_diag": list(paper.R_DIAG),
            "W_diag": list(paper.W_DIAG),
            "V_diag": list(paper.V_DIAG),
            "K": d.K.tolist(),
            "L": d.L.tolist(),
            "regulator_poles": _poles(d.regulator_poles),
            "estimator_poles": _poles(d.estimator_poles),
            "paper": {"K": paper.K_PRINTED, "L": paper.L_PRINTED},
        }
        print(json.dumps(out, indent=2))
        return 0
    np.set_printoptions(precision=5, suppress=False, linewidth=120)
    print("Linear joint models 1/(m s^2 + b s + c) (Table 1):")
    for j in paper.JOINTS:
        m, b, c = paper.TABLE1[j]
        wn = np.sqrt(c / m)
        print(
            f"  {j:<7} m = {m:.4e}  b = {b:.6f}  c = {c:.3f}   "
            f"wn = {wn:6.2f} rad/s  zeta = {b / (2 * np.sqrt(m * c)):.3f}"
        )
    print("\nRegulator gain K = lqr(A, B, Q, R)        (paper's print in brackets)")
    for i, j in enumerate(paper.JOINTS):
        kp, kd = d.K[i, 2 * i], d.K[i, 2 * i + 1]
        pp, pd = paper.K_PRINTED[j]
        off = np.abs(np.delete(d.K[i], [2 * i, 2 * i + 1])).max()
        print(f"  {j:<7} [{kp:9.4f} {kd:8.4f}]   [{pp:.2f} {pd:.2f}]   max |off-block| = {off:.1e}")
    print("\nEstimator gain L = lqe(A, I, C, W, V)     (paper's print in brackets)")
    for i, j in enumerate(paper.JOINTS):
        lp, lv = d.L[2 * i, i], d.L[2 * i + 1, i]
        pp, pv = paper.L_PRINTED[j]
        note = "  (printed value differs from the exact solution)" if j == "boom" else ""
        print(f"  {j:<7} [{lp:8.4f} {lv:8.4f}]   [{pp:.4f} {pv:.4f}]{note}")
    print("\nClosed-loop poles of A - B K (rad/s):")
    print(
        "  "
        + ", ".join(
            f"{p.real:.5g}{p.imag:+.5g}j" for p in sorted(d.regulator_poles, key=lambda v: v.real)
        )
    )
    print("Estimator poles of A - L C (rad/s):")
    print(
        "  "
        + ", ".join(
            f"{p.real:.5g}{p.imag:+.5g}j" for p in sorted(d.estimator_poles, key=lambda v: v.real)
        )
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="excavator", description="LQG control of a hydraulic excavator")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    design = sub.add_parser("design", help="print the paper's model, K, L and closed-loop poles")
    design.add_argument("--json", action="store_true", help="print JSON instead of a table")
    design.set_defaults(run=_design)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ExcavatorError, ValueError, OSError) as error:
        sys.stderr.write(f"excavator: error: {error}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
