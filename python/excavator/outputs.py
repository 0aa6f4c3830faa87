"""What a levelling study writes: ``metrics.json``, the figures, the time series and, on request,
the animation (``docs/outputs.md`` documents each)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import animation, plotting, trajectory
from ._json import json_text
from .config import Config

if TYPE_CHECKING:
    from .study import StudyResult


def pose_segments(cfg: Config, q) -> dict:
    """The arm at joint angles ``q`` (rad): links, cylinders and bucket linkage as segments."""
    p = trajectory.arm_pose(cfg, q)
    (g, h) = p["cylinder_pins"][2]
    return {
        "links": [p["o"], p["a"], p["l"], p["tip"]],
        "cylinders": list(p["cylinder_pins"]),
        "linkage": [(p["j"], h), (h, p["k"])],
    }


def output_steps(gif: bool = False) -> tuple[str, ...]:
    """The steps of :func:`write_outputs`, in order, as reported to its ``progress`` callback."""
    return ("figures", "time series", *(("animation",) if gif else ()))


def write_outputs(
    result: StudyResult,
    out: Path,
    *,
    gif: bool = False,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """metrics.json, the four figures, the time series (NPZ) and, on request, an animation.

    Returns the paths written. ``progress`` is called with each label of :func:`output_steps`.
    """

    def tick(label: str) -> None:
        if progress is not None:
            progress(label)

    out.mkdir(parents=True, exist_ok=True)
    cfg = result.config
    written = [out / "metrics.json"]
    (out / "metrics.json").write_text(json_text(result.metrics))
    subtitle = plotting.study_provenance(result.metrics)
    written.append(
        plotting.save(
            plotting.identification_figure(
                result.fits, subtitle=subtitle, note=plotting.identification_note(cfg)
            ),
            out / "fig2_identification.png",
        )
    )
    lv = cfg["levelling"]
    poses = [
        pose_segments(cfg, result.reference.q[0]),
        pose_segments(cfg, result.reference.q[-1]),
    ]
    written.append(
        plotting.save(
            plotting.path_figure(
                result.reference.tip, poses, lv["ground_z"], lv["grade_z"], subtitle=subtitle
            ),
            out / "fig4_path.png",
        )
    )
    main = result.runs["main"]
    written.append(
        plotting.save(
            plotting.joints_figure(
                main.t, main.q_desired, main.q, main.q_measured, subtitle=subtitle
            ),
            out / "fig5_joints.png",
        )
    )
    bounds = result.metrics["paper"]["levelling_error_m"]
    written.append(
        plotting.save(
            plotting.levelling_error_figure(
                main.t,
                main.tip,
                main.tip_desired,
                (bounds["x_max_abs"], bounds["z_max_abs"]),
                subtitle=subtitle,
            ),
            out / "fig6_levelling_error.png",
        )
    )
    if result.loops:
        from .loop_plots import loops_figure

        written.append(
            plotting.save(loops_figure(result.loops, subtitle=subtitle), out / "fig7_loops.png")
        )
    tick("figures")
    series = {}
    for name, run in result.runs.items():
        for key in run.__dataclass_fields__:
            series[f"{name}/{key}"] = getattr(run, key)
    np.savez_compressed(out / "timeseries.npz", **series)
    written.append(out / "timeseries.npz")
    tick("time series")
    if gif:
        frames = animation.frame_indices(main.t)
        poses = [pose_segments(cfg, main.q[k]) for k in frames]
        with animation.PassAnimation(
            poses,
            result.reference.tip,
            main.tip[frames],
            main.t[frames],
            lv["ground_z"],
            lv["grade_z"],
            subtitle=subtitle,
        ) as gif_pass:
            written.append(gif_pass.save(out / "levelling.gif"))
        tick("animation")
    return written
