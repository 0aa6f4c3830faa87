"""A loop of paper-model calls for instruction counts: run it under callgrind with two call counts
and take the difference, which cancels imports and first-call costs::

    PYTHONHASHSEED=0 valgrind --tool=callgrind python benchmarks/riccati_callgrind.py lqr 200
    PYTHONHASHSEED=0 valgrind --tool=callgrind python benchmarks/riccati_callgrind.py lqr 2200

(the per-call count is the difference of the "Collected" totals over 2000). Garbage collection is
off and the hash seed fixed so that the interpreter's own work does not vary between runs.
``lqr`` / ``dlqr`` time ``excavator.lqg``, ``core-lqr`` the extension alone.
"""

from __future__ import annotations

import argparse
import gc

import excavator.design
import excavator.lqg as xlqg


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("call", choices=["lqr", "dlqr", "core-lqr"])
    parser.add_argument("count", type=int)
    args = parser.parse_args()
    d = excavator.design.design("paper")
    A, B, Q, R = d.A, d.B, d.Q, d.R
    Ad, Bd = xlqg.c2d(A, B, 1e-3)
    call = {
        "lqr": lambda: xlqg.lqr(A, B, Q, R),
        "dlqr": lambda: xlqg.dlqr(Ad, Bd, Q, R),
        "core-lqr": lambda: xlqg._core.lqr(A, B, Q, R, None),
    }[args.call]
    gc.disable()
    for _ in range(args.count):
        call()


if __name__ == "__main__":
    main()
