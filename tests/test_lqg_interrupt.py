"""Ctrl-C stops a long Riccati solve: the core polls Python's signal handlers in every iteration
(also while it runs without the GIL), and the handler's KeyboardInterrupt is raised from the call.

Run in a subprocess, which sends SIGINT to itself from a timer thread: the call must run the
handler while it is still computing (a handler that only records the time runs well before the
call returns), and with Python's default handler the call must raise KeyboardInterrupt long
before an uninterrupted solve would have finished.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent(
    """
    import json, os, signal, sys, threading, time
    import numpy as np
    from excavator import lqg

    discrete = sys.argv[1] == "dare"
    solver = lqg.solve_dare if discrete else lqg.solve_care
    rng = np.random.default_rng(0)
    n = 200  # above the order from which the solve runs without the GIL
    A = rng.standard_normal((n, n)) / np.sqrt(n) * (0.9 if discrete else 1.0)
    B = rng.standard_normal((n, n))
    Q, R = np.eye(n), np.eye(n)

    def timed(delay=None):
        if delay is not None:
            threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT)).start()
        start = time.perf_counter()
        try:
            solver(A, B, Q, R)
            return "returned", start, time.perf_counter()
        except KeyboardInterrupt:
            return "interrupted", start, time.perf_counter()

    _, start, end = timed()
    full = end - start
    handled = []
    signal.signal(signal.SIGINT, lambda *_: handled.append(time.perf_counter()))
    outcome, start, end = timed(full / 4)
    polled_for = end - handled[0] if handled else None
    signal.signal(signal.SIGINT, signal.default_int_handler)
    interrupted, start, end = timed(full / 4)
    print(json.dumps(dict(full=full, outcome=outcome, polled_for=polled_for,
                          interrupted=interrupted, stopped_after=end - start)))
    """
)


@pytest.mark.parametrize("equation", ["care", "dare"])
def test_ctrl_c_stops_a_long_riccati_solve(equation):
    run = subprocess.run(
        [sys.executable, "-c", CHILD, equation], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout.strip().splitlines()[-1])
    # The recording handler does not raise, so the solve goes on to return normally; it ran
    # inside the call, a good part of the solve before its end (a handler that Python runs only
    # once the call is over runs within microseconds of its return).
    assert out["outcome"] == "returned"
    assert out["polled_for"] is not None and out["polled_for"] > 0.2 * out["full"], out
    # Python's own handler: KeyboardInterrupt from the call, well before the solve's end.
    assert out["interrupted"] == "interrupted", out
    assert out["stopped_after"] < 0.75 * out["full"], out
