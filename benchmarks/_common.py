"""Shared by the benchmark scripts: round-robin timing with rotated order, quartile summaries,
and what the JSON records about the machine and the software."""

from __future__ import annotations

import gc
import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def rotated_rounds(names: list[str], rounds: int, sample: Callable[[str], float]) -> dict:
    """``rounds`` rounds over ``names``, the order rotated by one each round, garbage collection
    off while timing; ``sample(name)`` returns one measurement. The samples per name."""
    samples: dict[str, list[float]] = {k: [] for k in names}
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(rounds):
            shift = r % len(names)
            for k in names[shift:] + names[:shift]:
                samples[k].append(sample(k))
    finally:
        if gc_was_enabled:
            gc.enable()
    return samples


def quartiles(samples: list[float]) -> dict:
    """Median, quartiles, extremes and count of a list of times (seconds)."""
    s = sorted(samples)
    q = statistics.quantiles(s, n=4) if len(s) >= 2 else [s[0]] * 3
    return {
        "median_s": statistics.median(s),
        "q1_s": q[0],
        "q3_s": q[2],
        "min_s": s[0],
        "max_s": s[-1],
        "n": len(s),
    }


def package_versions(names: tuple[str, ...]) -> dict:
    """Installed versions (None when a package is absent), with Python's."""
    v: dict = {"python": platform.python_version()}
    for name in names:
        try:
            v[name] = version(name)
        except Exception:  # noqa: BLE001
            v[name] = None
    return v


def machine(extension_file: str) -> dict:
    """Core count, CPU model, platform, git commit and the compiled extension's build time."""
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=False,
        ).stdout.strip()
    except OSError:
        commit = None
    so = Path(extension_file)
    return {
        "nproc": os.cpu_count(),
        "cpu": model,
        "platform": platform.platform(),
        "git_commit": commit,
        "extension": str(so.relative_to(ROOT)) if so.is_relative_to(ROOT) else str(so),
        "extension_mtime_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(so.stat().st_mtime)),
    }
