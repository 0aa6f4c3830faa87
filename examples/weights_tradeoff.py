"""The LQR weights' trade-off between levelling error and valve effort on the realistic machine:
the input weight R of [paper.design] scaled, the discrete LQG redesigned for each, and the valve
effort measured as the RMS spool opening the rod-position loops ask for, kp (y_d - y), clipped
to the spool's stroke of 1.

    python examples/weights_tradeoff.py [--quick] [--out DIR]
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from excavator import config, studies  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--quick", action="store_true", help="a short pass and few runs (tests)")
parser.add_argument("--out", default="out/examples")
args = parser.parse_args()
# Quick: a fifth of the pass in a fifth of the time (the valves and the pump set the speed).
QUICK = ["levelling.x_end=3.64", "levelling.duration=2.0"]

# The weights alone: the nominal machine, noise on (no [uncertainty] draws).
base = studies.nominal(config.load("realistic", sets=QUICK if args.quick else []))
r0 = np.asarray(base["paper"]["design"]["R_diag"])
kp = np.asarray(base["hydraulics"]["valve"]["kp"])
scales = [0.3, 3.0] if args.quick else [0.01, 0.1, 1.0, 10.0, 100.0]
rows = []
for scale in scales:
    cfg = base.replace({"paper": {"design": {"R_diag": (scale * r0).tolist()}}})
    mc = studies.monte_carlo(cfg, 2 if args.quick else 8, keep_series=True, chunk_size=2)
    effort = [
        np.sqrt(np.mean(np.clip(kp * (r.cylinder_command - r.cylinder_length), -1, 1) ** 2))
        for r in mc.series.values()
    ]
    rows.append((scale, mc.ok["z_max_abs"].mean(), mc.ok["x_max_abs"].mean(), np.mean(effort)))
    print(
        f"R x {scale:<5g} max|e_z| {1e3 * rows[-1][1]:6.2f} mm, max|e_x| "
        f"{1e3 * rows[-1][2]:6.2f} mm, RMS spool {rows[-1][3]:.3f}"
    )

fig, ax = plt.subplots(figsize=(6, 4))
s, ez, ex, eff = map(np.array, zip(*rows, strict=True))
ax.plot(eff, 1e3 * ez, "o-")
for si, x, y in zip(s, eff, 1e3 * ez, strict=True):
    ax.annotate(f"R x {si:g}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
ax.set_xlabel("valve effort: RMS spool opening (fraction of stroke)")
ax.set_ylabel("max |e_z| (mm), mean over runs")
out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "weights_tradeoff.png", dpi=120, bbox_inches="tight")
print(f"wrote {out / 'weights_tradeoff.png'}")
