"""Levelling error against soil hardness: the paper's LQG (designed once on the nominal machine)
and the PID baseline over the cutting coefficient k_c, a few noise seeds per point.

    python examples/error_vs_soil.py [--quick] [--out DIR]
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

cfg = config.load("paper", sets=["levelling.duration=2.0"] if args.quick else [])
k_c = [5e4, 1e5, 1.8e5, 3e5] if not args.quick else [1e5, 3e5]
grid = {"soil.paper.k_c": k_c, "controller": ["lqg-discrete", "pid"]}
table = studies.sweep(cfg, grid, seeds=range(2 if args.quick else 8))
mean = table.groupby(["controller", "soil.paper.k_c"])["z_max_abs"].mean().unstack(0)
print((1e3 * mean).round(2).to_string(header=True), "\n(max |e_z| in mm, mean over seeds)")

fig, ax = plt.subplots(figsize=(6, 4))
for ctl in mean.columns:
    ax.plot(mean.index / 1e3, 1e3 * mean[ctl], "o-", label=ctl)
ax.set_xlabel("k_c (kN/m^2)")
ax.set_ylabel("max |e_z| (mm), mean over seeds")
ax.legend()
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "error_vs_soil.png", dpi=120, bbox_inches="tight")
print(f"wrote {out / 'error_vs_soil.png'}")
