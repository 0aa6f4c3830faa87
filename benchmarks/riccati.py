"""Riccati solvers from Python: excavator.lqg against Drake, python-control and SciPy.

Run from the repository root (``python benchmarks/riccati.py --help``)::

    python benchmarks/riccati.py            # full run (about 10 minutes on 2 cores)
    python benchmarks/riccati.py --quick    # a smoke run (about a minute)

What it measures, all in ONE process with the solvers interleaved batch by batch (round-robin,
the order rotated every round), summarised by the median over rounds, and quoted as ratios to
Drake from the same run -- the machine is shared and absolute times drift:

1. The paper's model (``excavator.design.design("paper")``: 6 states, 3 inputs, A near -9e3,
   B near 1e4, R = 1e-5 I): continuous LQR, discrete LQR at 1 kHz (ZOH, ``excavator.lqg.c2d``,
   same Q and R) and the Kalman-Bucy gain L (``lqe(A, I, C, W, V)``).
2. Accuracy there: relative Frobenius error of the gain and of the Riccati solution against a
   60-digit reference (Newton-Kleinman / Newton-Hewer in mpmath, from ``tests/mp_riccati.py``
   when it is importable, else the small oracle below).
3. The Python-side overhead: a 1 x 1 ``lqr`` through ``excavator.lqg`` and straight through
   the extension ``excavator._core`` (compare with ``cargo bench -p lqg_core --bench riccati``).
4. Scale: random dense stabilisable CAREs with m = n / 4 at n = 20, 100, 200 (fewer rounds
   for large n); accuracy there is the relative residual, evaluated the same way for everyone.

BLAS threads are limited to one (threadpoolctl) unless ``--blas-threads`` says otherwise: on two
shared cores OpenBLAS's spinning worker threads otherwise steal the core from whichever solver
is timed next, and none of these problems is big enough to gain from threads.

python-control uses Slycot when it is importable; the script times ``control.lqr`` with
``method='scipy'`` always and with ``method='slycot'`` when Slycot is there. To keep Slycot out
of the test environment (it changes python-control's default), install it to a side folder::

    pip install --no-deps --target /tmp/bench-slycot slycot
    PYTHONPATH=/tmp/bench-slycot python benchmarks/riccati.py

Writes a markdown report to stdout and JSON to ``benchmarks/results/riccati.json``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.linalg as sla

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # for mp_riccati (the test-suite's oracle)

import excavator  # noqa: E402
import excavator._core as _core  # noqa: E402
import excavator.design  # noqa: E402
import excavator.lqg as xlqg  # noqa: E402
from _common import machine, package_versions, quartiles, rotated_rounds  # noqa: E402

# --------------------------------------------------------------------------------------------
# Optional competitors


def _optional_import(name):
    try:
        return __import__(name, fromlist=["_"])
    except Exception:  # noqa: BLE001 - a missing or broken package only drops that column
        return None


control = _optional_import("control")
HAVE_SLYCOT = importlib.util.find_spec("slycot") is not None
pydrake_controllers = _optional_import("pydrake.systems.controllers")
pydrake_estimators = _optional_import("pydrake.systems.estimators")
HAVE_DRAKE = pydrake_controllers is not None


# --------------------------------------------------------------------------------------------
# Extended-precision reference


def _load_oracle():
    """``tests/mp_riccati.py`` when it is there and has what we need, else the local oracle."""
    try:
        import mp_riccati  # type: ignore[import-not-found]

        for name in ("lqr_mp", "dlqr_mp", "lqe_mp", "rel_err"):
            getattr(mp_riccati, name)
        return mp_riccati, "tests/mp_riccati.py"
    except Exception:  # noqa: BLE001
        return _LocalOracle(), "benchmarks/riccati.py (local Newton oracle)"


class _LocalOracle:
    """Newton-Kleinman (CARE) / Newton-Hewer (DARE) at mp.dps = 60 through the Kronecker form,
    started from SciPy's solution; the float64 data are taken as exact. Small n only."""

    DPS = 60

    class Sol:
        def __init__(self, X, K):
            self.X_mp, self.K_mp = X, K

    @staticmethod
    def _mp(M):
        import mpmath

        a = np.atleast_2d(np.asarray(M, dtype=np.float64))
        return mpmath.matrix([[mpmath.mpf(float(v)) for v in row] for row in a])

    @staticmethod
    def _kron(A, B):
        import mpmath

        out = mpmath.matrix(A.rows * B.rows, A.cols * B.cols)
        for i in range(A.rows):
            for j in range(A.cols):
                if A[i, j] != 0:
                    for k in range(B.rows):
                        for m in range(B.cols):
                            out[i * B.rows + k, j * B.cols + m] = A[i, j] * B[k, m]
        return out

    def _linear(self, M, C, n):
        """Solve M vec(X) = vec(C) (column-major vec) and symmetrise."""
        import mpmath

        v = mpmath.matrix([C[i, j] for j in range(n) for i in range(n)])
        x = mpmath.lu_solve(M, v)
        X = mpmath.matrix(n, n)
        for j in range(n):
            for i in range(n):
                X[i, j] = x[j * n + i]
        return (X + X.T) / 2

    def _newton(self, A, B, Q, R, discrete, X0):
        import mpmath

        with mpmath.workdps(self.DPS):
            Am, Bm, Qm, Rm = (self._mp(M) for M in (A, B, Q, R))
            n = Am.rows
            eye = mpmath.eye(n)
            X = self._mp(X0)
            X = (X + X.T) / 2
            for _ in range(40):
                if discrete:
                    K = mpmath.lu_solve(Rm + Bm.T * X * Bm, Bm.T * X * Am)
                else:
                    K = mpmath.lu_solve(Rm, Bm.T * X)
                Ac = Am - Bm * K
                Qc = Qm + K.T * Rm * K
                if discrete:  # X = Ac' X Ac + Qc
                    M = mpmath.eye(n * n) - self._kron(Ac.T, Ac.T)
                    Xn = self._linear(M, Qc, n)
                else:  # Ac' X + X Ac + Qc = 0
                    M = self._kron(eye, Ac.T) + self._kron(Ac.T, eye)
                    Xn = self._linear(M, -Qc, n)
                step = mpmath.mnorm(Xn - X, "f") / mpmath.mnorm(Xn, "f")
                X = Xn
                if step < mpmath.mpf(10) ** (-(self.DPS - 15)):
                    break
            else:
                raise AssertionError("reference Newton iteration did not converge")
            if discrete:
                K = mpmath.lu_solve(Rm + Bm.T * X * Bm, Bm.T * X * Am)
            else:
                K = mpmath.lu_solve(Rm, Bm.T * X)
            return self.Sol(X, K)

    def lqr_mp(self, A, B, Q, R):
        return self._newton(A, B, Q, R, False, sla.solve_continuous_are(A, B, Q, R))

    def dlqr_mp(self, A, B, Q, R):
        return self._newton(A, B, Q, R, True, sla.solve_discrete_are(A, B, Q, R))

    def lqe_mp(self, A, G, C, W, V):
        import mpmath

        GWG = np.asarray(G) @ np.asarray(W) @ np.asarray(G).T  # G = I here: exact
        P0 = sla.solve_continuous_are(A.T, C.T, GWG, V)
        sol = self._newton(A.T, C.T, GWG, V, False, P0)
        with mpmath.workdps(self.DPS):
            return self.Sol(sol.X_mp, sol.K_mp.T)

    def rel_err(self, approx, ref):
        import mpmath

        with mpmath.workdps(self.DPS):
            a = self._mp(approx)
            return float(mpmath.mnorm(a - ref, "f") / mpmath.mnorm(ref, "f"))


# --------------------------------------------------------------------------------------------
# Timing


# The clock of the timed batches: wall time, or with --cpu-time this process's CPU time (on a
# loaded machine the time the process is not scheduled then does not count).
CLOCK = time.perf_counter


def _calibrate(fn: Callable[[], object], batch_seconds: float) -> int:
    """Calls per batch so that one batch takes about ``batch_seconds``."""
    fn()
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-7)
    return max(1, int(batch_seconds / once))


def interleaved(
    cases: dict[str, Callable[[], object]], rounds: int, batch_seconds: float
) -> dict[str, dict]:
    """Time every case in batches, round-robin, the order rotated each round; per-call stats."""
    names = list(cases)
    if batch_seconds > 0:  # small problems: calibrate (which also warms up), then time batches
        numbers = {k: _calibrate(cases[k], batch_seconds) for k in names}
    else:  # large problems: one call per batch, the caller has already run each once
        numbers = {k: 1 for k in names}

    def sample(k: str) -> float:
        fn, number = cases[k], numbers[k]
        t0 = CLOCK()
        for _ in range(number):
            fn()
        return (CLOCK() - t0) / number

    samples = rotated_rounds(names, rounds, sample)
    return {
        k: {**quartiles(samples[k]), "rounds": rounds, "calls_per_batch": numbers[k]} for k in names
    }


def fmt_time(t: float) -> str:
    if t < 1e-3:
        return f"{t * 1e6:.1f} us"
    if t < 1:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


# --------------------------------------------------------------------------------------------
# The solvers, each returning (gain, Riccati solution)


def care_solvers(A, B, Q, R):
    s = {
        "excavator.lqg.lqr": lambda: xlqg.lqr(A, B, Q, R)[:2],
    }
    if HAVE_DRAKE:
        s["Drake LinearQuadraticRegulator"] = lambda: pydrake_controllers.LinearQuadraticRegulator(
            A, B, Q, R
        )
    if control is not None:
        if HAVE_SLYCOT:
            s["python-control lqr (slycot)"] = lambda: control.lqr(A, B, Q, R, method="slycot")[:2]
        s["python-control lqr (scipy)"] = lambda: control.lqr(A, B, Q, R, method="scipy")[:2]

    def scipy_care():
        X = sla.solve_continuous_are(A, B, Q, R)
        return np.linalg.solve(R, B.T @ X), X

    s["SciPy solve_continuous_are + gain"] = scipy_care
    return s


def dare_solvers(A, B, Q, R):
    s = {
        "excavator.lqg.dlqr": lambda: xlqg.dlqr(A, B, Q, R)[:2],
    }
    if HAVE_DRAKE:
        s["Drake DiscreteTimeLinearQuadraticRegulator"] = lambda: (
            pydrake_controllers.DiscreteTimeLinearQuadraticRegulator(A, B, Q, R)
        )
    if control is not None:
        if HAVE_SLYCOT:
            s["python-control dlqr (slycot)"] = lambda: control.dlqr(A, B, Q, R, method="slycot")[
                :2
            ]
        s["python-control dlqr (scipy)"] = lambda: control.dlqr(A, B, Q, R, method="scipy")[:2]

    def scipy_dare():
        X = sla.solve_discrete_are(A, B, Q, R)
        return np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A), X

    s["SciPy solve_discrete_are + gain"] = scipy_dare
    return s


def lqe_solvers(A, C, W, V):
    n = A.shape[0]
    eye = np.eye(n)
    s = {
        "excavator.lqg.lqe": lambda: xlqg.lqe(A, eye, C, W, V)[:2],
    }
    if HAVE_DRAKE and pydrake_estimators is not None:

        def drake_kf():
            # SteadyStateKalmanFilter returns only L; P from the dual LQR for the accuracy column.
            return pydrake_estimators.SteadyStateKalmanFilter(A, C, W, V), None

        s["Drake SteadyStateKalmanFilter"] = drake_kf
    if control is not None:
        if HAVE_SLYCOT:
            s["python-control lqe (slycot)"] = lambda: control.lqe(
                A, eye, C, W, V, method="slycot"
            )[:2]
        s["python-control lqe (scipy)"] = lambda: control.lqe(A, eye, C, W, V, method="scipy")[:2]

    def scipy_lqe():
        P = sla.solve_continuous_are(A.T, C.T, W, V)
        return np.linalg.solve(V, C @ P).T, P

    s["SciPy dual solve_continuous_are + gain"] = scipy_lqe
    return s


# --------------------------------------------------------------------------------------------
# Problems


def paper_problems():
    d = excavator.design.design("paper")
    A, B, C, Q, R, W, V = d.A, d.B, d.C, d.Q, d.R, d.W, d.V
    Ad, Bd = xlqg.c2d(A, B, 1e-3)
    return {"A": A, "B": B, "C": C, "Q": Q, "R": R, "W": W, "V": V, "Ad": Ad, "Bd": Bd}


def random_care(n: int, seed: int):
    """Dense random CARE with m = n / 4: A ~ N(0, 1/n) (about half its eigenvalues unstable),
    B ~ N(0, 1), Q = M'M / n + 1e-2 I, R = I. Generic B makes (A, B) controllable."""
    rng = np.random.default_rng(seed)
    m = max(1, n // 4)
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    B = rng.standard_normal((n, m))
    M = rng.standard_normal((n, n))
    Q = M.T @ M / n + 1e-2 * np.eye(n)
    Q = (Q + Q.T) / 2
    R = np.eye(m)
    return A, B, Q, R


def care_relative_residual(A, B, Q, R, X):
    """||A'X + XA - XBR^-1B'X + Q||_F / (sum of the terms' norms), as lqg_core reports it."""
    t1 = A.T @ X
    t2 = X @ A
    XB = X @ B
    t3 = XB @ np.linalg.solve(R, XB.T)
    res = t1 + t2 - t3 + Q
    return float(np.linalg.norm(res) / sum(np.linalg.norm(t) for t in (t1, t2, t3, Q)))


# --------------------------------------------------------------------------------------------


def _versions():
    return package_versions(
        ("numpy", "scipy", "excavator", "control", "slycot", "drake", "mpmath", "threadpoolctl")
    )


def _machine():
    return {
        **machine(_core.__file__),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE"),
    }


def _rust_bench(quick: bool) -> dict | None:
    """Median Rust times in ns from the riccati bench's JSON line, or None if it cannot run."""
    cmd = ["cargo", "bench", "-q", "-p", "lqg_core", "--bench", "riccati"]
    if quick:
        cmd += ["--", "--quick"]
    try:
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"cargo bench failed: {e}")
        return None
    for line in out.splitlines():
        if line.startswith("JSON "):
            return json.loads(line[5:])["median_ns"]
    return None


def _accuracy(results, oracle, ref, gain_index=0, with_solution=True):
    """Relative errors of each solver's (gain, solution) against the reference."""
    acc = {}
    for name, (K, X) in results.items():
        entry = {"gain_rel_err": oracle.rel_err(np.asarray(K, dtype=float), ref.K_mp)}
        if with_solution and X is not None:
            entry["solution_rel_err"] = oracle.rel_err(np.asarray(X, dtype=float), ref.X_mp)
        else:
            entry["solution_rel_err"] = None
        acc[name] = entry
    return acc


def _table(title, timing, accuracy, baseline, extra_cols=()):
    lines = [f"\n### {title}\n"]
    base = timing[baseline]["median_s"] if baseline in timing else None
    header = "| solver | time per call (median) | IQR |" + (" ratio to Drake |" if baseline else "")
    rule = "|---|---|---|" + ("---|" if baseline else "")
    if accuracy is not None:
        header += " rel. error of gain | rel. error of solution |"
        rule += "---|---|"
    lines += [header, rule]
    for name, t in timing.items():
        iqr = f"{fmt_time(t['q1_s'])} - {fmt_time(t['q3_s'])}"
        row = f"| {name} | {fmt_time(t['median_s'])} | {iqr} |"
        if baseline:
            row += f" {t['median_s'] / base:.3f}x |" if base else " - |"
        if accuracy is not None:
            a = accuracy.get(name, {})
            g = a.get("gain_rel_err")
            x = a.get("solution_rel_err")
            row += f" {g:.1e} |" if g is not None else " - |"
            row += f" {x:.1e} |" if x is not None else " - |"
        lines.append(row)
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="few rounds, n = 20 and 100 only")
    ap.add_argument("--rounds", type=int, default=None, help="rounds on the paper's model")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="n of the scale study")
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "riccati.json")
    ap.add_argument("--no-json", action="store_true")
    ap.add_argument(
        "--cpu-time", action="store_true", help="time batches by process CPU time, not wall time"
    )
    ap.add_argument(
        "--rust",
        action="store_true",
        help="also run `cargo bench -p lqg_core --bench riccati` (Rust-side times) "
        "right after the Python-side overhead table",
    )
    args = ap.parse_args(argv)
    if args.cpu_time:
        global CLOCK
        CLOCK = time.process_time

    rounds = args.rounds or (7 if args.quick else 41)
    batch = 0.01 if args.quick else 0.02
    sizes = args.sizes if args.sizes is not None else ([20, 100] if args.quick else [20, 100, 200])

    try:
        from threadpoolctl import threadpool_info, threadpool_limits

        limiter = threadpool_limits(limits=args.blas_threads)
        blas = [
            {k: i.get(k) for k in ("internal_api", "version", "architecture", "num_threads")}
            for i in threadpool_info()
        ]
    except ImportError:
        limiter, blas = None, "threadpoolctl not installed: BLAS threads not limited"
    warnings.simplefilter("ignore")

    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    report: dict = {
        "date": started,
        "command": " ".join([Path(sys.executable).name] + sys.argv),
        "machine": _machine(),
        "versions": _versions(),
        "blas": blas,
        "rounds_paper": rounds,
        "method": "interleaved round-robin batches, order rotated per round; median per call",
    }
    print(f"# Riccati benchmarks ({started})\n")
    print(f"machine: {report['machine']}\nversions: {report['versions']}\nBLAS: {blas}")
    if not HAVE_DRAKE:
        print("WARNING: pydrake not importable (pip install drake): ratios to Drake are missing")

    p = paper_problems()
    A, B, C, Q, R, W, V, Ad, Bd = (p[k] for k in ("A", "B", "C", "Q", "R", "W", "V", "Ad", "Bd"))
    oracle, oracle_name = _load_oracle()
    report["reference"] = oracle_name
    t0 = time.perf_counter()
    ref_care = oracle.lqr_mp(A, B, Q, R)
    ref_dare = oracle.dlqr_mp(Ad, Bd, Q, R)
    ref_lqe = oracle.lqe_mp(A, np.eye(6), C, W, V)
    print(f"reference: {oracle_name}, {time.perf_counter() - t0:.1f} s")

    sections = {}
    md = []
    for key, title, solvers, ref, base in (
        (
            "care",
            "Continuous LQR, paper model (n = 6, m = 3)",
            care_solvers(A, B, Q, R),
            ref_care,
            "Drake LinearQuadraticRegulator",
        ),
        (
            "dare",
            "Discrete LQR, paper model at 1 kHz (ZOH)",
            dare_solvers(Ad, Bd, Q, R),
            ref_dare,
            "Drake DiscreteTimeLinearQuadraticRegulator",
        ),
        (
            "lqe",
            "Kalman-Bucy gain L, paper model (G = I, W = 0.1 I, V = 0.02 I)",
            lqe_solvers(A, C, W, V),
            ref_lqe,
            "Drake SteadyStateKalmanFilter",
        ),
    ):
        outputs = {name: fn() for name, fn in solvers.items()}
        accuracy = _accuracy(outputs, oracle, ref)
        timing = interleaved(solvers, rounds, batch)
        sections[key] = {"timing": timing, "accuracy": accuracy, "baseline": base}
        md.append(_table(title, timing, accuracy, base))
        print(md[-1])

    # Python overhead: a 1 x 1 problem, through the Python front and straight into _core.
    one = np.ones((1, 1))
    overhead_cases = {
        "excavator.lqg.lqr 1x1 (ndarrays)": lambda: xlqg.lqr(one, one, one, one),
        "excavator._core.lqr 1x1 (no Python wrapper)": lambda: _core.lqr(one, one, one, one, None),
        "excavator.lqg.lqr 1x1 (lists)": lambda: xlqg.lqr([[1.0]], [[1.0]], [[1.0]], [[1.0]]),
        "excavator.lqg.lqr paper model": lambda: xlqg.lqr(A, B, Q, R),
        "excavator._core.lqr paper model": lambda: _core.lqr(A, B, Q, R, None),
        "excavator.lqg.dlqr paper model": lambda: xlqg.dlqr(Ad, Bd, Q, R),
        "np.linalg.solve 1x1 (a numpy call, for scale)": lambda: np.linalg.solve(one, one),
    }
    overhead = interleaved(overhead_cases, rounds, batch)
    sections["overhead"] = {"timing": overhead}
    md.append(
        _table(
            "Python-side cost (compare with `cargo bench -p lqg_core --bench riccati`)",
            overhead,
            None,
            None,
        )
    )
    print(md[-1])
    if args.rust:
        sections["rust"] = _rust_bench(args.quick)
        if sections["rust"]:
            rows = [
                "\n### Rust-side time (`cargo bench -p lqg_core --bench riccati`, run next)\n",
                "| case | Rust time per call (median) |",
                "|---|---|",
            ]
            rows += [f"| {k} | {fmt_time(v * 1e-9)} |" for k, v in sections["rust"].items()]
            md.append("\n".join(rows))
            print(md[-1])

    # Scale.
    scale = {}
    for n in sizes:
        An, Bn, Qn, Rn = random_care(n, seed=n)
        solvers = care_solvers(An, Bn, Qn, Rn)
        outputs = {}
        for name, fn in list(solvers.items()):
            try:
                outputs[name] = fn()
            except Exception as e:  # noqa: BLE001 - a failure is a result
                print(f"n = {n}: {name} failed: {type(e).__name__}: {e}")
                outputs[name] = None
                del solvers[name]
        acc = {
            name: {"relative_residual": care_relative_residual(An, Bn, Qn, Rn, np.asarray(o[1]))}
            for name, o in outputs.items()
            if o is not None
        }
        ks = [np.asarray(o[0]) for o in outputs.values() if o is not None]
        kref = ks[0]
        for name, o in outputs.items():
            if o is not None:
                acc[name]["gain_rel_diff_to_excavator"] = float(
                    np.linalg.norm(np.asarray(o[0]) - kref) / np.linalg.norm(kref)
                )
        n_rounds = 3 if args.quick else (11 if n <= 20 else 5 if n <= 100 else 3)
        timing = interleaved(solvers, n_rounds, 0.0 if n >= 100 else batch)
        scale[n] = {
            "timing": timing,
            "accuracy": acc,
            "failed": [k for k, o in outputs.items() if o is None],
        }
        lines = [
            f"\n### Random dense CARE, n = {n}, m = {max(1, n // 4)} ({n_rounds} rounds)\n",
            "| solver | time per call (median) | ratio to Drake | rel. residual"
            " | rel. diff. of K to excavator |",
            "|---|---|---|---|---|",
        ]
        base = timing.get("Drake LinearQuadraticRegulator", {}).get("median_s")
        for name, t in timing.items():
            ratio = f"{t['median_s'] / base:.2f}x" if base else "-"
            a = acc[name]
            lines.append(
                f"| {name} | {fmt_time(t['median_s'])} | {ratio} | "
                f"{a['relative_residual']:.1e} | {a['gain_rel_diff_to_excavator']:.1e} |"
            )
        for k in scale[n]["failed"]:
            lines.append(f"| {k} | failed | - | - | - |")
        md.append("\n".join(lines))
        print(md[-1])
    sections["scale"] = {str(k): v for k, v in scale.items()}

    # The solvers' speed and accuracy targets.
    care_t, dare_t = sections["care"]["timing"], sections["dare"]["timing"]
    targets = {}
    if HAVE_DRAKE:
        r1 = (
            care_t["excavator.lqg.lqr"]["median_s"]
            / care_t["Drake LinearQuadraticRegulator"]["median_s"]
        )
        r2 = (
            dare_t["excavator.lqg.dlqr"]["median_s"]
            / dare_t["Drake DiscreteTimeLinearQuadraticRegulator"]["median_s"]
        )
        targets["lqr_vs_drake"] = {"ratio": r1, "target": 0.2, "met": r1 <= 0.2}
        targets["dlqr_vs_drake"] = {"ratio": r2, "target": 0.5, "met": r2 <= 0.5}
    ek = sections["care"]["accuracy"]["excavator.lqg.lqr"]["gain_rel_err"]
    el = sections["lqe"]["accuracy"]["excavator.lqg.lqe"]["gain_rel_err"]
    ed = sections["dare"]["accuracy"]["excavator.lqg.dlqr"]["gain_rel_err"]
    targets["K_rel_err"] = {"value": ek, "target": 1e-12, "met": ek <= 1e-12}
    targets["L_rel_err"] = {"value": el, "target": 1e-12, "met": el <= 1e-12}
    targets["dlqr_K_rel_err"] = {"value": ed, "target": 1e-12, "met": ed <= 1e-12}
    sections["targets"] = targets
    lines = ["\n### Targets (this run)\n", "| target | measured | met |", "|---|---|---|"]
    for k, t in targets.items():
        val = t.get("ratio", t.get("value"))
        shown = f"{val:.3f}x Drake" if "ratio" in t else f"{val:.1e}"
        lines.append(
            f"| {k} <= {t['target']:g}{'x' if 'ratio' in t else ''} | {shown} | "
            f"{'yes' if t['met'] else 'NO'} |"
        )
    md.append("\n".join(lines))
    print(md[-1])

    report.update(sections)
    report["markdown"] = "\n".join(md)
    if limiter is not None:
        limiter.restore_original_limits()
    if not args.no_json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")
        shown = args.json.relative_to(ROOT) if args.json.is_relative_to(ROOT) else args.json
        print(f"\nwrote {shown}")


if __name__ == "__main__":
    main()
