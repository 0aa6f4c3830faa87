"""The study's figures (matplotlib, Agg backend): each function takes arrays and returns a
``Figure``; :func:`save` writes it. Angles are plotted in degrees, lengths in m or cm as labelled.

Figure numbers follow the paper: 2 identification, 4 path and arm, 5 joints, 6 levelling error.
Every figure takes a ``subtitle`` naming the run that produced it (:func:`provenance`), so a
figure read on its own still says which preset, controller and seed it shows. The animation of
the pass is in :mod:`excavator.animation`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

JOINT_LABELS = ("boom", "stick", "bucket")
_COLOURS = ("tab:blue", "tab:orange", "tab:green")
#: A paper bound further than this factor outside the data's own range is not drawn in the
#: data-scaled axes (it would flatten the data again) but in an inset drawn to the bound's scale.
_BOUND_REACH = 2.0
#: Where the inset of Fig. 6 (a) may go, in axes fractions (x0, y0, width, height); the legend
#: holds the upper right.
_INSET_SLOTS = ((0.03, 0.03, 0.3, 0.3), (0.67, 0.03, 0.3, 0.3), (0.03, 0.64, 0.3, 0.3))


def save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def provenance(config: str | None, controller: str | None = None, seed: int | None = None) -> str:
    """The subtitle of a figure: ``"preset paper, controller lqg, seed 0"``.

    ``config`` is a preset name or a configuration file's path (shown by its file name); the
    parts given as None are left out."""
    parts = []
    if config is not None:
        from .config import presets

        name = str(config)
        parts.append(f"preset {name}" if name in presets() else f"config {Path(name).name}")
    if controller is not None:
        parts.append(f"controller {controller}")
    if seed is not None:
        parts.append(f"seed {seed}")
    return ", ".join(parts)


def study_provenance(metrics: Mapping[str, object]) -> str:
    """:func:`provenance` of a levelling study from its ``metrics.json`` content."""
    config = metrics.get("preset") or metrics.get("config")
    return provenance(config, metrics.get("controller"), metrics.get("seed"))


def _title(fig: Figure, title: str, subtitle: str | None) -> None:
    fig.suptitle(title if not subtitle else f"{title}\n{subtitle}")


def _panel(ax: Axes, title: str, xlabel: str, ylabel: str, legend_loc: str | None = None) -> None:
    """A panel's title and axis labels, its light grid and its small legend (``legend_loc``:
    matplotlib's default placement if None)."""
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc=legend_loc)


def identification_note(config) -> str | None:
    """What the figure of the identification must say about the actuator model of ``config``
    (an :class:`excavator.config.Config`): with the servo hydraulics whose omega_n and zeta are
    Table 1's, the identified joint *is* Table 1's model by construction, so the model and the
    response coincide (that is expected, not a sign of a fitted curve plotted over itself)."""
    hydraulics = config["hydraulics"]
    if hydraulics.get("model") != "servo":
        return None
    servo = hydraulics["servo"]
    try:
        table1 = config["paper"]["table1"]
    except KeyError:
        table1 = None
    if table1 is not None:
        omega = [np.sqrt(table1[j]["c"] / table1[j]["m"]) for j in JOINT_LABELS]
        zeta = [
            table1[j]["b"] / (2.0 * np.sqrt(table1[j]["m"] * table1[j]["c"])) for j in JOINT_LABELS
        ]
        if np.allclose(servo["omega_n"], omega, rtol=1e-4) and np.allclose(
            servo["zeta"], zeta, rtol=1e-4
        ):
            return (
                "Servo hydraulics: each joint follows Table 1's model by construction, "
                "so the linear model and the response coincide."
            )
    return (
        "Servo hydraulics: each joint follows a second-order model (the configuration's "
        "omega_n, zeta) by construction."
    )


def identification_figure(
    fits: Mapping[str, object], *, subtitle: str | None = None, note: str | None = None
) -> Figure:
    """Figure 2: desired and actual joint angle per joint for the step tests (a-c) and the
    errors of the linear models (d). ``fits`` maps joint name to a
    :class:`excavator.identification.JointFit` (deviations from the start pose). The model is
    drawn dashed with markers so that it stays visible where it lies on the response; ``note``
    (:func:`identification_note`) is printed under the panels."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.4), constrained_layout=True)
    for ax, (letter, joint) in zip(
        axes.flat[:3], zip("abc", JOINT_LABELS, strict=True), strict=True
    ):
        fit = fits[joint]
        t_ms = fit.t * 1e3
        ax.plot(t_ms, np.degrees(fit.u), "k:", lw=1.2, label="desired")
        ax.plot(
            t_ms,
            np.degrees(fit.y),
            color="tab:blue",
            lw=4,
            alpha=0.45,
            label="actual (nonlinear arm)",
        )
        ax.plot(
            t_ms,
            np.degrees(fit.y_model),
            color="tab:red",
            lw=1.2,
            ls="--",
            marker="o",
            ms=4,
            mfc="none",
            markevery=max(1, len(t_ms) // 25),
            label="linear model",
        )
        title = f"({letter}) {joint}: identification fit {fit.fit_percent:.2f} %"
        _panel(ax, title, "time (ms)", "joint angle step (deg)", "lower right")
    ax = axes.flat[3]
    for joint, colour in zip(JOINT_LABELS, _COLOURS, strict=True):
        fit = fits[joint]
        ax.plot(fit.t * 1e3, np.degrees(fit.y - fit.y_model), color=colour, label=joint)
    _panel(ax, "(d) actual minus linear model", "time (ms)", "model error (deg)")
    _title(
        fig,
        "Fig. 2 - step responses of each joint and the identified models 1/(m s^2 + b s + c)",
        subtitle,
    )
    if note:
        fig.supxlabel(note, fontsize=9, style="italic")
    return fig


def draw_site(
    ax: Axes, path: np.ndarray, ground_z: float, grade_z: float, *, label_path: str
) -> tuple[float, float]:
    """The soil, the ground and grade lines and the desired tooth-tip path; returns the x range
    that shows the machine and the path (shared by Fig. 4 and the animation)."""
    x_lo = min(-1.0, float(np.min(path[:, 0])) - 0.5)
    x_hi = float(np.max(path[:, 0])) + 1.0
    ax.fill_between([x_lo, x_hi], ground_z, ground_z - 0.8, color="#d9c7a7", alpha=0.6, lw=0)
    ax.axhline(ground_z, color="saddlebrown", lw=1.2, label="ground")
    ax.axhline(grade_z, color="saddlebrown", lw=1.0, ls="--", label="grade (target)")
    ax.plot(path[:, 0], path[:, 1], color="tab:red", lw=2.5, label=label_path)
    ax.set_aspect("equal")
    ax.set_xlim(x_lo, x_hi)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    return x_lo, x_hi


def draw_travel_arrow(ax: Axes, path: np.ndarray, z: float) -> None:
    """An arrow at height ``z`` from the path's first to its last x, labelled with both."""
    x0, x1 = float(path[0, 0]), float(path[-1, 0])
    ax.annotate(
        "",
        xy=(x1, z),
        xytext=(x0, z),
        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5, "mutation_scale": 15},
    )
    ax.text(
        0.5 * (x0 + x1),
        z - 0.06,
        f"direction of travel: x = {x0:.1f} → {x1:.1f} m",
        ha="center",
        va="top",
        fontsize=9,
    )


def path_figure(
    path: np.ndarray,
    poses: Sequence[Mapping[str, Sequence[tuple[float, float]]]],
    ground_z: float,
    grade_z: float,
    *,
    subtitle: str | None = None,
) -> Figure:
    """Figure 4: the desired tooth-tip path with arm configurations drawn to scale.

    Each pose maps ``"links"`` to the polyline O-A-L-M (boom foot, stick pin, bucket pin, tooth
    tip), ``"cylinders"`` to the (base, rod) pin segments of the hydraulic cylinders and
    ``"linkage"`` (optional) to the bars of the bucket's four-bar (rocker and link).
    """
    fig, ax = plt.subplots(figsize=(10, 6.3), constrained_layout=True)
    draw_site(ax, path, ground_z, grade_z, label_path="desired tooth-tip path")
    styles = (("tab:blue", "initial configuration"), ("tab:purple", "final configuration"))
    for pose, (colour, label) in zip(poses, styles, strict=False):
        links = np.asarray(pose["links"])
        ax.plot(links[:, 0], links[:, 1], "-o", color=colour, lw=3, ms=5, label=label)
        for start, end in pose["cylinders"]:
            ax.plot([start[0], end[0]], [start[1], end[1]], color=colour, lw=5, alpha=0.35)
        for start, end in pose.get("linkage", ()):
            ax.plot([start[0], end[0]], [start[1], end[1]], color=colour, lw=1.2, ls="-")
    handles, labels = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], color="0.4", lw=5, alpha=0.35),
        Line2D([], [], color="0.4", lw=1.2),
        Line2D([], [], color="k", marker="s", ls="none", ms=7),
    ]
    labels += ["hydraulic cylinders", "bucket linkage (rocker, link)", "boom foot pin O"]
    ax.plot([0.0], [0.0], "ks", ms=8)
    draw_travel_arrow(ax, path, grade_z - 0.2)
    ax.grid(alpha=0.3)
    ax.legend(handles, labels, fontsize=8, loc="upper right")
    _title(fig, "Fig. 4 - desired bucket-edge path and extreme configurations (to scale)", subtitle)
    return fig


def joints_figure(
    t: np.ndarray,
    q_desired: np.ndarray,
    q_actual: np.ndarray,
    q_measured: np.ndarray | None,
    *,
    subtitle: str | None = None,
) -> Figure:
    """Figure 5: desired, actual and measured angle per joint (a-c), tracking errors (d)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for i, (ax, letter, joint) in enumerate(zip(axes.flat[:3], "abc", JOINT_LABELS, strict=True)):
        if q_measured is not None:
            ax.plot(t, np.degrees(q_measured[:, i]), color="0.75", lw=0.5, label="measured")
        ax.plot(t, np.degrees(q_desired[:, i]), "k--", lw=1.5, label="desired")
        ax.plot(t, np.degrees(q_actual[:, i]), color=_COLOURS[i], lw=1.3, label="actual")
        _panel(ax, f"({letter}) {joint}", "time (s)", "joint angle (deg)")
    ax = axes.flat[3]
    for i, joint in enumerate(JOINT_LABELS):
        ax.plot(t, np.degrees(q_desired[:, i] - q_actual[:, i]), color=_COLOURS[i], label=joint)
    _panel(ax, "(d) tracking error, desired minus actual", "time (s)", "error (deg)")
    _title(fig, "Fig. 5 - joint trajectories of the levelling pass", subtitle)
    return fig


def _half_range(data_max: float, bound: float) -> tuple[float, bool]:
    """Half-width of a data-scaled axis, and whether ``bound`` is drawn inside it: a bound near
    the data widens the axis to show it, one far outside is left out of these axes."""
    half = max(1.25 * data_max, 1e-3)
    if bound <= _BOUND_REACH * half:
        return max(half, 1.1 * bound), True
    return half, False


def _emptiest_slot(u: np.ndarray, v: np.ndarray) -> tuple[float, float, float, float]:
    """The inset slot that hides the fewest points at axes fractions (u, v)."""

    def hidden(slot):
        x0, y0, w, h = slot
        return int(np.count_nonzero((u >= x0) & (u <= x0 + w) & (v >= y0) & (v <= y0 + h)))

    return min(_INSET_SLOTS, key=hidden)


def levelling_error_figure(
    t: np.ndarray,
    tip: np.ndarray,
    tip_desired: np.ndarray,
    limits_m: tuple[float, float],
    *,
    subtitle: str | None = None,
) -> Figure:
    """Figure 6: levelling error in the x-z plane (a) and per coordinate (b), in cm.

    The axes are scaled to the error itself. The paper's bounds (``limits_m`` = (x, z) in m) are
    drawn where they fall inside those axes; a bound far outside them is named in the legend as
    off scale, and panel (a) then carries an inset drawn to the bounds' scale with the error in
    it, so the comparison stays visible without flattening the error."""
    e = (tip - tip_desired) * 100.0
    lx, lz = limits_m[0] * 100, limits_m[1] * 100
    ex, ez = float(np.max(np.abs(e[:, 0]))), float(np.max(np.abs(e[:, 1])))
    hx, x_in = _half_range(ex, lx)
    hz, z_in = _half_range(ez, lz)
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)

    sc = ax_a.scatter(e[:, 0], e[:, 1], c=t, s=3, cmap="viridis")
    fig.colorbar(sc, ax=ax_a, label="time (s)")
    box_label = f"paper's bound (x ±{lx:g} cm, z ±{lz:g} cm)"
    if not (x_in and z_in):
        box_label += ", off scale: inset"
    ax_a.add_patch(
        Rectangle((-lx, -lz), 2 * lx, 2 * lz, fill=False, ls="--", color="tab:red", label=box_label)
    )
    ax_a.set_xlim(-hx, hx)
    ax_a.set_ylim(-hz, hz)
    _panel(ax_a, "(a) levelling error in the x-z plane", "e_x (cm)", "e_z (cm)", "upper right")
    if not (x_in and z_in):
        inset = ax_a.inset_axes(_emptiest_slot(e[:, 0] / (2 * hx) + 0.5, e[:, 1] / (2 * hz) + 0.5))
        inset.add_patch(Rectangle((-lx, -lz), 2 * lx, 2 * lz, fill=False, ls="--", color="tab:red"))
        inset.scatter(e[:, 0], e[:, 1], c=t, s=1, cmap="viridis")
        inset.set_xlim(-1.15 * max(lx, ex), 1.15 * max(lx, ex))
        inset.set_ylim(-1.15 * max(lz, ez), 1.15 * max(lz, ez))
        inset.set_title("inset: error and bound to scale", fontsize=7)
        # the bound's numbers are in the legend; tick labels would spill over the main axes
        inset.tick_params(labelleft=False, labelbottom=False)
        inset.set_facecolor("white")

    ax_b.plot(t, e[:, 0], color="tab:blue", label="e_x")
    ax_b.plot(t, e[:, 1], color="tab:green", label="e_z")
    h = max(_half_range(max(ex, ez), b)[0] for b in (lx, lz))
    for name, bound, colour in (("x", lx, "tab:blue"), ("z", lz, "tab:green")):
        shown = bound <= h
        label = f"paper's bound {name} ±{bound:g} cm" + ("" if shown else " (off scale)")
        ax_b.axhline(bound, color=colour, ls=":", lw=1.2, label=label)
        ax_b.axhline(-bound, color=colour, ls=":", lw=1.2)
    ax_b.set_ylim(-h, h)
    _panel(
        ax_b,
        "(b) levelling error per coordinate",
        "time (s)",
        "tooth tip minus desired (cm)",
        "upper left",
    )
    _title(fig, "Fig. 6 - levelling error", subtitle)
    return fig
