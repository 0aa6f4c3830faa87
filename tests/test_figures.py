"""excavator.plotting and excavator.animation: what each figure must tell a reader.

Checked on the matplotlib objects themselves (titles, legend texts, artists, axis limits), on
synthetic data where the point is a layout rule and on a real study where it is the wiring; the
GIF is read back with Pillow for its frame durations.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from excavator import animation, config, outputs, plotting, study
from matplotlib.patches import Rectangle
from matplotlib.text import Annotation
from PIL import Image, ImageSequence

BOUNDS_M = (0.04, 0.015)  # the paper's levelling bounds, x and z


def legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None, ax.get_title()
    return [t.get_text() for t in legend.get_texts()]


def panels(fig):
    """Panels (a) and (b) of Fig. 6 (the colour bar is an axes too)."""
    by_title = {ax.get_title()[:3]: ax for ax in fig.axes}
    return by_title["(a)"], by_title["(b)"]


def suptitle(fig) -> str:
    assert fig._suptitle is not None
    return fig._suptitle.get_text()


def fake_fits():
    """Step responses where model and response agree to 1e-6 deg, as on the paper preset."""
    t = np.arange(300) * 1e-3
    u = np.where(t >= 0.01, np.radians(1.0), 0.0)
    y = u * (1.0 - np.exp(-np.maximum(t - 0.01, 0.0) / 0.02))
    return {
        j: SimpleNamespace(t=t, u=u, y=y, y_model=y + 1e-8, fit_percent=100.0)
        for j in plotting.JOINT_LABELS
    }


def levelling_error(e_max_cm: tuple[float, float]):
    t = np.arange(10001) * 1e-3
    desired = np.column_stack([np.linspace(4.0, 2.2, len(t)), np.full(len(t), -1.2)])
    wave = np.sin(2 * np.pi * t / 10.0)
    tip = desired + np.column_stack([e_max_cm[0] * wave, e_max_cm[1] * wave]) / 100.0
    return t, tip, desired


# --- provenance ----------------------------------------------------------------------------------


def test_provenance_names_preset_controller_and_seed():
    assert plotting.provenance("paper", "lqg", 0) == "preset paper, controller lqg, seed 0"
    assert plotting.provenance("/tmp/my_machine.toml", "pid", 7) == (
        "config my_machine.toml, controller pid, seed 7"
    )
    metrics = {"preset": None, "config": "/x/site.toml", "controller": "lqg-discrete", "seed": 2}
    assert plotting.study_provenance(metrics) == "config site.toml, controller lqg-discrete, seed 2"


# --- Fig. 2 --------------------------------------------------------------------------------------


def test_fig2_names_the_identification_fit_and_shows_the_model(paper):
    note = plotting.identification_note(paper)
    fig = plotting.identification_figure(fake_fits(), subtitle="preset paper", note=note)
    assert "preset paper" in suptitle(fig)
    for ax in fig.axes[:3]:
        assert "identification fit 100.00 %" in ax.get_title()
        assert legend_texts(ax) == ["desired", "actual (nonlinear arm)", "linear model"]
        (model,) = [line for line in ax.get_lines() if line.get_label() == "linear model"]
        # Visible where it lies on the response: dashed, with markers, drawn above it.
        assert model.get_linestyle() == "--" and model.get_marker() == "o"
        (actual,) = [line for line in ax.get_lines() if line.get_label().startswith("actual")]
        assert model.get_zorder() >= actual.get_zorder()
        assert actual.get_linewidth() > 2 * model.get_linewidth()
    assert fig._supxlabel.get_text() == note


def test_identification_note_only_for_the_servo_of_table1(paper):
    assert "Table 1's model by construction" in plotting.identification_note(paper)
    assert plotting.identification_note(config.load("realistic")) is None
    other = paper.replace({"hydraulics": {"servo": {"omega_n": [50.0, 50.0, 50.0]}}})
    note = plotting.identification_note(other)
    assert "by construction" in note and "Table 1" not in note


# --- Fig. 4 --------------------------------------------------------------------------------------


def test_fig4_shows_direction_of_travel_and_names_cylinders_and_linkage(paper, paper_reference):
    poses = [outputs.pose_segments(paper, paper_reference.q[k]) for k in (0, -1)]
    lv = paper["levelling"]
    fig = plotting.path_figure(
        paper_reference.tip, poses, lv["ground_z"], lv["grade_z"], subtitle="preset paper, seed 0"
    )
    (ax,) = fig.axes
    assert "preset paper, seed 0" in suptitle(fig)
    texts = legend_texts(ax)
    for entry in ("hydraulic cylinders", "bucket linkage (rocker, link)", "desired tooth-tip path"):
        assert entry in texts
    (arrow,) = [c for c in ax.get_children() if isinstance(c, Annotation)]
    # From the start of the pass towards the machine.
    assert arrow.xyann[0] == pytest.approx(4.0) and arrow.xy[0] == pytest.approx(2.2)
    assert any("x = 4.0 → 2.2 m" in t.get_text() for t in ax.texts)
    # Three cylinders and two linkage bars per pose are drawn.
    assert len(poses[0]["cylinders"]) == 3 and len(poses[0]["linkage"]) == 2


# --- Fig. 5 --------------------------------------------------------------------------------------


def test_fig5_has_the_subtitle(paper_reference):
    q = paper_reference.q
    fig = plotting.joints_figure(paper_reference.t, q, q + 1e-3, None, subtitle="controller pid")
    assert "controller pid" in suptitle(fig)


# --- Fig. 6 --------------------------------------------------------------------------------------


def test_fig6_small_error_is_scaled_to_the_data_with_the_bounds_in_an_inset():
    t, tip, desired = levelling_error((0.3, 0.1))
    fig = plotting.levelling_error_figure(t, tip, desired, BOUNDS_M, subtitle="preset paper")
    ax_a, ax_b = panels(fig)
    assert "preset paper" in suptitle(fig)
    # Scaled to the error (0.3 / 0.1 cm), not to the 4 / 1.5 cm bound.
    assert ax_a.get_xlim()[1] == pytest.approx(1.25 * 0.3, rel=0.01)
    assert ax_a.get_ylim()[1] == pytest.approx(1.25 * 0.1, rel=0.01)
    assert ax_b.get_ylim()[1] < 1.0
    assert any("paper's bound" in s and "off scale" in s for s in legend_texts(ax_a))
    b_texts = legend_texts(ax_b)
    assert "paper's bound x ±4 cm (off scale)" in b_texts
    assert "paper's bound z ±1.5 cm (off scale)" in b_texts
    (inset,) = ax_a.child_axes
    (box,) = [p for p in inset.patches if isinstance(p, Rectangle)]
    assert (box.get_width(), box.get_height()) == pytest.approx((8.0, 3.0))
    assert inset.get_xlim()[1] >= 4.0 and inset.get_ylim()[1] >= 1.5


def test_fig6_bounds_near_the_data_are_drawn_in_place():
    t, tip, desired = levelling_error((2.8, 1.2))
    fig = plotting.levelling_error_figure(t, tip, desired, BOUNDS_M)
    ax_a, ax_b = panels(fig)
    assert ax_a.get_xlim()[1] > 4.0 and ax_a.get_ylim()[1] > 1.5
    assert not ax_a.child_axes
    assert all("off scale" not in s for s in legend_texts(ax_a))
    assert ax_b.get_ylim()[1] > 4.0
    assert "paper's bound z ±1.5 cm" in legend_texts(ax_b)
    assert "paper's bound x ±4 cm" in legend_texts(ax_b)


def test_fig6_one_bound_in_place_the_other_off_scale():
    # The realistic preset's kind of result: z beyond its bound, x well inside its own.
    t, tip, desired = levelling_error((0.5, 3.3))
    fig = plotting.levelling_error_figure(t, tip, desired, BOUNDS_M)
    ax_a, ax_b = panels(fig)
    assert ax_a.get_ylim()[1] > 3.3 and ax_a.get_xlim()[1] < 1.0
    assert len(ax_a.child_axes) == 1
    # Panel (b) shares one axis between e_x and e_z: at 3.3 cm the 4 cm bound is near enough.
    assert ax_b.get_ylim()[1] == pytest.approx(1.1 * 4.0)
    assert {"paper's bound z ±1.5 cm", "paper's bound x ±4 cm"} <= set(legend_texts(ax_b))


# --- the GIF -------------------------------------------------------------------------------------


def test_frame_durations_add_up_to_the_frames_times():
    # Irregular spacing and 1/60-s steps that do not round to whole centiseconds.
    times = np.linspace(0.0, 10.0, 60)
    d = animation.frame_durations_ms(times)
    assert all(x % 10 == 0 for x in d)
    assert sum(d) == 10_000
    assert max(abs(a - 10_000 / 59) for a in d[1:-1]) <= 10
    with pytest.raises(ValueError, match="real time"):
        animation.frame_durations_ms(np.arange(100) * 0.01)


def test_frame_indices_sample_every_tenth_of_a_second():
    t = np.arange(10001) * 1e-3
    idx = animation.frame_indices(t, fps=10)
    assert len(idx) == 101 and idx[-1] == 10000
    assert np.allclose(np.diff(t[idx]), 0.1)


@pytest.fixture(scope="module")
def gif_pass(paper, paper_reference, tmp_path_factory):
    frames = animation.frame_indices(paper_reference.t)
    poses = [outputs.pose_segments(paper, paper_reference.q[k]) for k in frames]
    lv = paper["levelling"]
    args = (poses, paper_reference.tip, paper_reference.tip[frames], paper_reference.t[frames])
    out = tmp_path_factory.mktemp("gif") / "pass.gif"
    scene = (*args, lv["ground_z"], lv["grade_z"])
    with animation.PassAnimation(*scene, subtitle="preset paper") as gif:
        gif.save(out)
    return args, out, lv


def test_gif_plays_in_real_time(gif_pass):
    (_, _, _, times), out, lv = gif_pass
    with Image.open(out) as gif:
        durations = [frame.info["duration"] for frame in ImageSequence.Iterator(gif)]
    assert len(durations) == len(times)
    one_frame_ms = 1e3 * float(np.median(np.diff(times)))
    assert one_frame_ms == pytest.approx(100.0)
    assert abs(sum(durations) - 1e3 * lv["duration"]) < one_frame_ms
    assert set(durations[1:-1]) == {100}


def test_gif_frames_carry_a_time_stamp_and_the_subtitle(gif_pass):
    args, _, lv = gif_pass
    times = args[3]
    with animation.PassAnimation(*args, lv["ground_z"], lv["grade_z"], subtitle="seed 4") as anim:
        assert "seed 4" in anim.ax.get_title()
        for k in (0, len(times) // 2, len(times) - 1):
            anim.draw(k)
            assert anim.stamp.get_text() == f"t = {times[k]:5.2f} s"
        assert anim.stamp.get_text().strip() == f"t = {lv['duration']:.2f} s"
        assert "hydraulic cylinders" in legend_texts(anim.ax)


# --- the study's figures -------------------------------------------------------------------------


def test_study_figures_say_preset_controller_and_seed(tmp_path, monkeypatch):
    """The wiring: every figure the levelling study writes carries its run's provenance."""
    result = study.levelling_study("paper", controller="pid", seed=3)
    figures = {}
    save = plotting.save

    def keep(fig, path):
        figures[path.name] = suptitle(fig)
        return save(fig, path)

    monkeypatch.setattr(plotting, "save", keep)
    outputs.write_outputs(result, tmp_path)
    assert set(figures) == {
        "fig2_identification.png",
        "fig4_path.png",
        "fig5_joints.png",
        "fig6_levelling_error.png",
    }
    for name, title in figures.items():
        assert "preset paper, controller pid, seed 3" in title, name
