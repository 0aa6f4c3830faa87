"""Levelling error against the loop's delay on the realistic machine: lqi-discrete and the paper's
lqg-discrete, both designed once for the nominal loop (100 Hz, 10 ms sensor and 20 ms actuator
delay), run on loops whose actuator delay is shorter or longer; and lqi-discrete on loops whose
measurements arrive a controller sample late with a given probability (the sensor delay varying
by a sample, [uncertainty.timing]). Nominal machine and soil, a few noise seeds per point.

    python examples/error_vs_delay.py [--quick] [--out DIR]
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from excavator import config, studies  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--quick", action="store_true", help="a short pass and few runs (tests)")
parser.add_argument("--out", default="out/examples")
args = parser.parse_args()

# Quick: a fifth of the pass in a fifth of the time (the valves and the pump set the speed).
QUICK = ["levelling.x_end=3.64", "levelling.duration=2.0"]
cfg = studies.nominal(config.load("realistic", sets=QUICK if args.quick else []))
seeds = range(1 if args.quick else 3)

delays = [0.0, 0.06] if args.quick else [0.0, 0.01, 0.02, 0.04, 0.06, 0.08]
by_delay = studies.sweep(
    cfg,
    {"timing.actuator_delay": delays, "controller": ["lqi-discrete", "lqg-discrete"]},
    seeds=seeds,
)
late = [0.0, 0.3] if args.quick else [0.0, 0.05, 0.1, 0.2, 0.3]
by_late = studies.sweep(cfg, {"uncertainty.timing.sensor_late_probability": late}, seeds=seeds)


def report(table, key):
    """Runs per status and the mean maximum errors of the finished runs, by ``key``."""
    print(table.groupby([key, "status"]).size().unstack(fill_value=0).to_string(), "\n(runs)")
    ok = table[table["status"] == "ok"]
    mean = ok.groupby(["controller", key])[["x_max_abs", "z_max_abs"]].mean()
    print((1e3 * mean).round(2).to_string(), "\n(max |e| in mm, mean over seeds)\n")
    return mean


panels = [
    (
        report(by_delay, "timing.actuator_delay"),
        1e3,
        "actuator delay (ms)",
    ),
    (
        report(by_late, "uncertainty.timing.sensor_late_probability"),
        1.0,
        "probability of a measurement a sample late",
    ),
]
fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
for ax, (mean, scale, label) in zip(axes, panels, strict=True):
    for ctl in mean.index.get_level_values("controller").unique():
        rows = mean.xs(ctl, level="controller")
        for metric, style in (("x_max_abs", "o-"), ("z_max_abs", "s--")):
            ax.plot(
                scale * rows.index.to_numpy(), 1e3 * rows[metric], style, label=f"{ctl}: {metric}"
            )
    ax.set_xlabel(label)
    ax.legend(fontsize=8)
axes[0].set_ylabel("max levelling error (mm), mean over seeds")
axes[0].axvline(20.0, color="0.6", lw=1, ls=":")  # the delay the design assumes
fig.suptitle("Realistic machine, designed for 10 ms sensor and 20 ms actuator delay", fontsize=10)
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "error_vs_delay.png", dpi=120, bbox_inches="tight")
print(f"wrote {out / 'error_vs_delay.png'}")
