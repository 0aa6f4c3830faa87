"""The figures of a Monte Carlo study: the distributions of the maximum levelling errors against
the paper's bounds, and the percentile bands of the tip error over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import paper
from ..plotting import plt, provenance, save

#: Percentile bands of the envelope figure (outer to inner), and the median.
BANDS = ((1.0, 99.0), (5.0, 95.0), (25.0, 75.0))


def _subtitle(mc) -> str:
    return (
        f"{provenance(mc.preset or mc.config.source, mc.controller, mc.seed)}; "
        f"{len(mc.table)} runs, {int((mc.table['status'] == 'stalled').sum())} stalled, "
        f"{int((~mc.table['status'].isin(['ok', 'stalled'])).sum())} failed"
    )


def errors_figure(mc, directory: Path) -> Path:
    """Histograms of |e_x|max and |e_z|max (mm) over the runs, with the paper's bounds."""
    bounds = paper.RESULTS["levelling_error_m"]
    ok = mc.ok
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in zip(axes, ("x_max_abs", "z_max_abs"), ("x", "z"), strict=True):
        values = 1e3 * ok[key].to_numpy(dtype=float)
        if values.size:
            ax.hist(values, bins=min(40, max(5, values.size // 5)), color="C0", alpha=0.8)
            for p, style in ((50, ":"), (95, "--"), (99, "-.")):
                ax.axvline(np.percentile(values, p), color="k", ls=style, lw=1, label=f"p{p}")
        ax.axvline(1e3 * bounds[key], color="C3", lw=2, label="paper's result")
        ax.set_xlabel(f"max |e_{label}| over the pass (mm)")
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
    fig.suptitle(f"Levelling error over the runs\n{_subtitle(mc)}", fontsize=10)
    return save(fig, directory / "fig_mc_errors.png")


def envelope_figure(mc, directory: Path) -> Path:
    """e_x(t), e_z(t) (mm): the median and the 50 / 90 / 98 % bands over the finished runs."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    t, e = mc.envelope_t, 1e3 * mc.envelope_e
    for ax, col, label in zip(axes, (0, 1), ("e_x", "e_z"), strict=True):
        if e.shape[0]:
            for (lo, hi), alpha in zip(BANDS, (0.2, 0.35, 0.5), strict=True):
                ax.fill_between(
                    t,
                    np.percentile(e[:, :, col], lo, axis=0),
                    np.percentile(e[:, :, col], hi, axis=0),
                    color="C0",
                    alpha=alpha,
                    lw=0,
                    label=f"p{lo:g}-p{hi:g}",
                )
            ax.plot(t, np.median(e[:, :, col], axis=0), color="k", lw=1, label="median")
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_ylabel(f"{label} (mm)")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"Tip error over time, percentile bands\n{_subtitle(mc)}", fontsize=10)
    return save(fig, directory / "fig_mc_envelope.png")
