"""The study's figures (matplotlib, Agg backend): each function takes arrays and returns a
``Figure``; :func:`save` writes it. Angles are plotted in degrees, lengths in m or cm as labelled.

Figure numbers follow the paper: 2 identification, 4 path and arm, 5 joints, 6 levelling error.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

JOINT_LABELS = ("boom", "stick", "bucket")
_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def identification_figure(fits: Mapping[str, object]) -> Figure:
    """Figure 2: desired and actual joint angle per joint for the step tests (a-c) and the
    errors of the linear models (d). ``fits`` maps joint name to a
    :class:`excavator.identification.JointFit` (deviations from the start pose)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for ax, (letter, joint) in zip(
        axes.flat[:3], zip("abc", JOINT_LABELS, strict=True), strict=True
    ):
        fit = fits[joint]
        t_ms = fit.t * 1e3
        ax.plot(t_ms, np.degrees(fit.u), "k--", lw=1.2, label="desired")
        ax.plot(t_ms, np.degrees(fit.y), color="tab:blue", lw=1.6, label="actual (nonlinear)")
        ax.plot(
            t_ms, np.degrees(fit.y_model), color="tab:red", lw=1.0, ls=":", label="linear model"
        )
        ax.set_title(f"({letter}) {joint}: fit {fit.fit_percent:.2f} %")
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("joint angle step (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    ax = axes.flat[3]
    for joint, colour in zip(JOINT_LABELS, _COLOURS, strict=True):
        fit = fits[joint]
        ax.plot(fit.t * 1e3, np.degrees(fit.y - fit.y_model), color=colour, label=joint)
    ax.set_title("(d) actual minus linear model")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("model error (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(
        "Fig. 2 - step responses of each joint and the identified models 1/(m s^2 + b s + c)"
    )
    return fig


def path_figure(
    path: np.ndarray,
    poses: Sequence[Mapping[str, Sequence[tuple[float, float]]]],
    ground_z: float,
    grade_z: float,
) -> Figure:
    """Figure 4: the desired tooth-tip path with arm configurations drawn to scale.

    Each pose maps ``"links"`` to the polyline O-A-L-M (boom foot, stick pin, bucket pin, tooth
    tip) and ``"cylinders"`` to a list of (start, end) segments (cylinders and linkage bars).
    """
    fig, ax = plt.subplots(figsize=(10, 6), constrained_layout=True)
    x_lo = min(-1.0, float(np.min(path[:, 0])) - 0.5)
    x_hi = float(np.max(path[:, 0])) + 1.0
    ax.fill_between([x_lo, x_hi], ground_z, ground_z - 0.8, color="#d9c7a7", alpha=0.6, lw=0)
    ax.axhline(ground_z, color="saddlebrown", lw=1.2, label="ground")
    ax.axhline(grade_z, color="saddlebrown", lw=1.0, ls="--", label="grade (target)")
    ax.plot(path[:, 0], path[:, 1], color="tab:red", lw=2.5, label="desired tooth-tip path")
    styles = (("tab:blue", "initial configuration"), ("tab:purple", "final configuration"))
    for pose, (colour, label) in zip(poses, styles, strict=False):
        links = np.asarray(pose["links"])
        ax.plot(links[:, 0], links[:, 1], "-o", color=colour, lw=3, ms=5, label=label)
        for start, end in pose["cylinders"]:
            ax.plot([start[0], end[0]], [start[1], end[1]], color=colour, lw=1.5, alpha=0.7)
    ax.plot([0.0], [0.0], "ks", ms=8)
    ax.set_aspect("equal")
    ax.set_xlim(x_lo, x_hi)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("Fig. 4 - desired bucket-edge path and extreme configurations (to scale)")
    return fig


def joints_figure(
    t: np.ndarray, q_desired: np.ndarray, q_actual: np.ndarray, q_measured: np.ndarray | None
) -> Figure:
    """Figure 5: desired, actual and measured angle per joint (a-c), tracking errors (d)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for i, (ax, letter, joint) in enumerate(zip(axes.flat[:3], "abc", JOINT_LABELS, strict=True)):
        if q_measured is not None:
            ax.plot(t, np.degrees(q_measured[:, i]), color="0.75", lw=0.5, label="measured")
        ax.plot(t, np.degrees(q_desired[:, i]), "k--", lw=1.5, label="desired")
        ax.plot(t, np.degrees(q_actual[:, i]), color=_COLOURS[i], lw=1.3, label="actual")
        ax.set_title(f"({letter}) {joint}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("joint angle (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax = axes.flat[3]
    for i, joint in enumerate(JOINT_LABELS):
        ax.plot(t, np.degrees(q_desired[:, i] - q_actual[:, i]), color=_COLOURS[i], label=joint)
    ax.set_title("(d) tracking error, desired minus actual")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Fig. 5 - joint trajectories of the levelling pass")
    return fig


def levelling_error_figure(
    t: np.ndarray, tip: np.ndarray, tip_desired: np.ndarray, limits_m: tuple[float, float]
) -> Figure:
    """Figure 6: levelling error in the x-z plane (a) and per coordinate (b), in cm, with the
    paper's bounds (``limits_m`` = (x, z) in m) drawn for comparison."""
    e = (tip - tip_desired) * 100.0
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    sc = ax_a.scatter(e[:, 0], e[:, 1], c=t, s=3, cmap="viridis")
    fig.colorbar(sc, ax=ax_a, label="time (s)")
    lx, lz = limits_m[0] * 100, limits_m[1] * 100
    ax_a.add_patch(
        plt.Rectangle(
            (-lx, -lz),
            2 * lx,
            2 * lz,
            fill=False,
            ls="--",
            color="tab:red",
            label="paper's bound (4 cm x, 1.5 cm z)",
        )
    )
    ax_a.set_xlabel("e_x (cm)")
    ax_a.set_ylabel("e_z (cm)")
    ax_a.set_title("(a) levelling error in the x-z plane")
    ax_a.grid(alpha=0.3)
    ax_a.legend(fontsize=8, loc="upper right")
    ax_b.plot(t, e[:, 0], color="tab:blue", label="e_x")
    ax_b.plot(t, e[:, 1], color="tab:green", label="e_z")
    for bound, colour in ((lx, "tab:blue"), (lz, "tab:green")):
        ax_b.axhline(bound, color=colour, ls=":", lw=0.8)
        ax_b.axhline(-bound, color=colour, ls=":", lw=0.8)
    ax_b.set_xlabel("time (s)")
    ax_b.set_ylabel("tooth tip minus desired (cm)")
    ax_b.set_title("(b) levelling error per coordinate")
    ax_b.grid(alpha=0.3)
    ax_b.legend(fontsize=8)
    fig.suptitle("Fig. 6 - levelling error")
    return fig


def save_animation(
    poses: Sequence[Mapping[str, Sequence[tuple[float, float]]]],
    path: np.ndarray,
    tips: np.ndarray,
    ground_z: float,
    grade_z: float,
    out: str | Path,
    fps: int = 12,
) -> Path:
    """An animated GIF of the pass: the arm at each pose, the desired path and the tip's trace."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    x_lo, x_hi = min(-1.0, float(path[:, 0].min()) - 0.5), float(path[:, 0].max()) + 1.0
    ax.fill_between([x_lo, x_hi], ground_z, ground_z - 0.8, color="#d9c7a7", alpha=0.6, lw=0)
    ax.axhline(ground_z, color="saddlebrown", lw=1.2)
    ax.axhline(grade_z, color="saddlebrown", lw=1.0, ls="--")
    ax.plot(path[:, 0], path[:, 1], color="tab:red", lw=2, label="desired path")
    (arm,) = ax.plot([], [], "-o", color="tab:blue", lw=3, ms=4, label="arm")
    bars = [ax.plot([], [], color="tab:blue", lw=1.2, alpha=0.7)[0] for _ in poses[0]["cylinders"]]
    (trace,) = ax.plot([], [], color="k", lw=1, label="tooth tip")
    ax.set_aspect("equal")
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(ground_z - 0.8, 2.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("Levelling pass")

    def draw(k: int):
        links = np.asarray(poses[k]["links"])
        arm.set_data(links[:, 0], links[:, 1])
        for bar, (start, end) in zip(bars, poses[k]["cylinders"], strict=True):
            bar.set_data([start[0], end[0]], [start[1], end[1]])
        trace.set_data(tips[: k + 1, 0], tips[: k + 1, 1])
        return [arm, trace, *bars]

    animation = FuncAnimation(fig, draw, frames=len(poses), blit=True)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    animation.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out
