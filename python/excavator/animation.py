"""The animated GIF of a levelling pass, played in real time with a time stamp on every frame.

Each frame stands for the simulated time closer to it than to its neighbours (from the midpoint
with the previous frame to the midpoint with the next; the first and the last frame from the
start and to the end of the pass), so the GIF plays the pass at its own speed and one loop lasts
the pass. GIF frame durations are whole centiseconds: the frame boundaries are rounded, not the
durations, so the rounding errors do not accumulate.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from . import plotting
from .plotting import plt  # the Agg backend, selected by plotting

#: Browsers replace GIF frame durations below 20 ms by 100 ms, which would break real-time play.
MIN_FRAME_S = 0.02


def frame_indices(t: np.ndarray, fps: float = 10.0) -> np.ndarray:
    """Indices of the samples of ``t`` nearest to every ``1 / fps`` s from ``t[0]``, the last
    sample always included: the frames of a real-time animation at ``fps`` frames per second."""
    t = np.asarray(t, dtype=float)
    fastest = 0.5 / MIN_FRAME_S  # the first and last frames last half an interval
    if not (np.isfinite(fps) and 0 < fps <= fastest):
        raise ValueError(f"fps must be in (0, {fastest:g}], got {fps!r}")
    if t.ndim != 1 or len(t) == 0:
        raise ValueError("t must be a non-empty 1-D array of times")
    targets = t[0] + np.arange(0.0, t[-1] - t[0], 1.0 / fps)
    idx = np.clip(np.searchsorted(t, targets), 0, len(t) - 1)
    before = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[before] - targets) < np.abs(t[idx] - targets), before, idx)
    return np.unique(np.append(idx, len(t) - 1))


def frame_durations_ms(times: np.ndarray) -> list[int]:
    """Display time of each frame in ms (multiples of 10), from the midpoint with the previous
    frame's time to the midpoint with the next one's; they add up to ``times[-1] - times[0]``."""
    times = np.asarray(times, dtype=float)
    if len(times) < 2 or np.any(np.diff(times) <= 0):
        raise ValueError("an animation needs at least two frames at increasing times")
    edges = np.concatenate([times[:1], 0.5 * (times[1:] + times[:-1]), times[-1:]])
    edges_cs = np.round((edges - times[0]) * 100.0).astype(int)
    durations = np.diff(edges_cs) * 10
    if np.any(durations < MIN_FRAME_S * 1e3):
        raise ValueError(f"frames closer than {MIN_FRAME_S * 1e3:g} ms do not play in real time")
    return [int(d) for d in durations]


class PassAnimation:
    """The figure of the animation and its moving parts; :meth:`draw` sets frame ``k``,
    :meth:`save` writes the GIF. A context manager: leaving it closes the figure.

    ``poses`` are the arm's segments per frame (as for :func:`excavator.plotting.path_figure`),
    ``tips`` the tooth tip per frame and ``times`` the simulated time of each frame (s).

    Examples
    --------
    >>> with PassAnimation(poses, path, tips, times, ground_z, grade_z) as a:  # doctest: +SKIP
    ...     a.save("levelling.gif")
    """

    def __init__(
        self,
        poses: Sequence[Mapping[str, Sequence[tuple[float, float]]]],
        path: np.ndarray,
        tips: np.ndarray,
        times: np.ndarray,
        ground_z: float,
        grade_z: float,
        *,
        subtitle: str | None = None,
    ):
        if not (len(poses) == len(tips) == len(times)):
            raise ValueError("poses, tips and times need one entry per frame")
        self.poses, self.tips = poses, np.asarray(tips)
        self.times = np.asarray(times, dtype=float)
        self.figure, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
        plotting.draw_site(ax, path, ground_z, grade_z, label_path="desired path")
        plotting.draw_travel_arrow(ax, path, grade_z - 0.2)
        (self.arm,) = ax.plot([], [], "-o", color="tab:blue", lw=3, ms=4, label="arm")
        first = poses[0]
        self.cylinders = [
            ax.plot([], [], color="tab:blue", lw=5, alpha=0.35)[0] for _ in first["cylinders"]
        ]
        self.linkage = [
            ax.plot([], [], color="tab:blue", lw=1.2)[0] for _ in first.get("linkage", ())
        ]
        if self.cylinders:
            self.cylinders[0].set_label("hydraulic cylinders")
        if self.linkage:
            self.linkage[0].set_label("bucket linkage")
        (self.trace,) = ax.plot([], [], color="k", lw=1, label="tooth tip")
        ax.set_ylim(ground_z - 0.8, 2.5)
        ax.legend(fontsize=8, loc="upper right")
        ax.set_title("Levelling pass" + (f"\n{subtitle}" if subtitle else ""))
        self.stamp = ax.text(
            0.02, 0.96, "", transform=ax.transAxes, fontsize=11, family="monospace", va="top"
        )
        self.ax = ax
        self._moving = [self.arm, *self.cylinders, *self.linkage, self.trace, self.stamp]
        for artist in self._moving:
            artist.set_animated(True)  # left out of the full draw: blitted over the background
        self._background = None

    def __len__(self) -> int:
        return len(self.times)

    def draw(self, k: int) -> None:
        pose = self.poses[k]
        links = np.asarray(pose["links"])
        self.arm.set_data(links[:, 0], links[:, 1])
        for lines, key in ((self.cylinders, "cylinders"), (self.linkage, "linkage")):
            for line, (start, end) in zip(lines, pose.get(key, ()), strict=True):
                line.set_data([start[0], end[0]], [start[1], end[1]])
        self.trace.set_data(self.tips[: k + 1, 0], self.tips[: k + 1, 1])
        self.stamp.set_text(f"t = {self.times[k]:5.2f} s")

    def frame_image(self, k: int):
        """Frame ``k`` as a palette image for the GIF. The static scene (soil, path, legend, axes)
        is rendered once and only the moving parts are drawn over it per frame: a full draw of
        the figure costs about ten times more, mostly in text layout."""
        from PIL import Image

        canvas = self.figure.canvas
        if self._background is None:
            canvas.draw()
            self.figure.set_layout_engine("none")  # the layout is fixed from here on
            self._background = canvas.copy_from_bbox(self.figure.bbox)
        self.draw(k)
        canvas.restore_region(self._background)
        for artist in self._moving:
            self.ax.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        return Image.fromarray(rgba[..., :3]).quantize(colors=128)

    def save(self, out: str | Path) -> Path:
        """Write the GIF of the pass: the arm at each pose, the desired path, the tip's trace and
        the time stamp, each frame shown for the simulated time until the next."""
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        durations = frame_durations_ms(self.times)
        frames = [self.frame_image(k) for k in range(len(self))]
        frames[0].save(out, save_all=True, append_images=frames[1:], duration=durations, loop=0)
        return out

    def close(self) -> None:
        plt.close(self.figure)

    def __enter__(self) -> PassAnimation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
