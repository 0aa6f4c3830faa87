"""Levelling error against the controller rate: the discrete LQG redesigned at each rate (DARE on
the zero-order-hold model) on the paper's machine, with its noise.

    python examples/error_vs_rate.py [--quick] [--out DIR]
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
rates = [100.0, 250.0, 1000.0] if args.quick else [50.0, 100.0, 200.0, 500.0, 1000.0]
table = studies.sweep(cfg, {"rate": rates}, seeds=range(2 if args.quick else 8))
ok = table[table["status"] == "ok"]
mean = ok.groupby("rate")[["x_max_abs", "z_max_abs"]].mean()
print((1e3 * mean).round(2).to_string(), "\n(mm, mean over seeds)")
print(f"failed runs: {int((table['status'] != 'ok').sum())}")

fig, ax = plt.subplots(figsize=(6, 4))
for key in mean.columns:
    ax.semilogx(mean.index, 1e3 * mean[key], "o-", label=key)
ax.set_xlabel("controller rate (Hz)")
ax.set_ylabel("levelling error (mm), mean over seeds")
ax.legend()
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "error_vs_rate.png", dpi=120, bbox_inches="tight")
print(f"wrote {out / 'error_vs_rate.png'}")
