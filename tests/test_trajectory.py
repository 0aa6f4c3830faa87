"""excavator.trajectory: the paper's levelling pass, arm poses and cylinder lengths.

Oracles: forward kinematics and the bucket four-bar written here in numpy from the preset,
finite differences of the sampled path (rates, accelerations), the quintic time law evaluated
here, and the joint ranges and peak rates printed in docs/reference/boreks2201.md.
"""

from __future__ import annotations

import numpy as np
import pytest
from excavator import config, sim, trajectory


def rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def forward(paper: config.Config, q) -> dict[str, np.ndarray]:
    """Pins and tip of the arm at joint angles q, from the preset's geometry (numpy oracle)."""
    links, cyl = paper["links"], paper["cylinders"]
    a1, a2, a3 = np.cumsum(q)
    o = np.zeros(2)
    a = o + rot(a1) @ [links["boom"]["length"], 0.0]
    pin = a + rot(a2) @ [links["stick"]["length"], 0.0]
    tip = pin + rot(a3) @ [links["bucket"]["length"], 0.0]
    bucket = cyl["bucket"]
    # four-bar in the stick frame
    G = np.array(bucket["base"])
    J = np.array(bucket["rocker_pivot"])
    K = np.array([links["stick"]["length"], 0.0]) + rot(q[2]) @ np.array(bucket["bucket_pin"])
    r, link = bucket["rocker_length"], bucket["link_length"]
    jk = K - J
    djk = np.linalg.norm(jk)
    H = J + r * (rot(np.arccos((djk**2 + r**2 - link**2) / (2 * djk * r))) @ (jk / djk))
    to_world = lambda p: a + rot(a2) @ p  # noqa: E731
    boom_rod = rot(a1) @ np.array(cyl["boom"]["rod"])
    stick_base = rot(a1) @ np.array(cyl["stick"]["base"])
    stick_rod = a + rot(a2) @ np.array(cyl["stick"]["rod"])
    lengths = np.array(
        [
            np.linalg.norm(boom_rod - np.array(cyl["boom"]["base"])),
            np.linalg.norm(stick_rod - stick_base),
            np.linalg.norm(H - G),
        ]
    )
    return {
        "a": a,
        "l": pin,
        "tip": tip,
        "j": to_world(J),
        "k": to_world(K),
        "g": to_world(G),
        "h": to_world(H),
        "lengths": lengths,
    }


@pytest.fixture(scope="module")
def tips(paper, paper_reference):
    return np.array([forward(paper, q)["tip"] for q in paper_reference.q])


def test_sampling(paper, paper_reference):
    lv = paper["levelling"]
    n = int(round(lv["duration"] / 1e-3)) + 1
    assert paper_reference.t.shape == (n,)
    for name in ("q", "qd", "qdd"):
        assert getattr(paper_reference, name).shape == (n, 3)
    assert paper_reference.tip.shape == (n, 2)
    assert paper_reference.t[0] == 0.0 and paper_reference.t[-1] == pytest.approx(
        lv["duration"], abs=1e-12
    )
    assert np.allclose(np.diff(paper_reference.t), 1e-3, rtol=0, atol=1e-12)
    assert paper_reference.dt == pytest.approx(1e-3)


def test_tip_on_grade_line_with_constant_bucket_angle(paper, paper_reference, tips):
    lv = paper["levelling"]
    # measured: 6.7e-16 m and 2.2e-16 rad
    assert np.max(np.abs(tips[:, 1] - lv["grade_z"])) < 1e-9
    assert np.max(np.abs(paper_reference.q.sum(axis=1) - np.radians(lv["phi_deg"]))) < 1e-9
    # the tip the module reports is the tip of its joint angles
    assert np.max(np.abs(paper_reference.tip - tips)) < 1e-9


def test_starts_and_ends_at_rest(paper, paper_reference, tips):
    lv = paper["levelling"]
    assert tips[0, 0] == pytest.approx(lv["x_start"], abs=1e-9)
    assert tips[-1, 0] == pytest.approx(lv["x_end"], abs=1e-9)
    for k in (0, -1):
        assert np.max(np.abs(paper_reference.qd[k])) < 1e-9
        assert np.max(np.abs(paper_reference.qdd[k])) < 1e-9
    # x is monotone, towards the machine
    assert np.all(np.diff(tips[:, 0]) <= 1e-15)


def test_tip_follows_a_quintic_time_law(paper, paper_reference, tips):
    lv = paper["levelling"]
    s = paper_reference.t / lv["duration"]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    x = lv["x_start"] + (lv["x_end"] - lv["x_start"]) * blend
    assert np.max(np.abs(tips[:, 0] - x)) < 1e-9


def test_rates_and_accelerations_agree_with_finite_differences(paper_reference):
    fd_qd = np.gradient(paper_reference.q, paper_reference.t, axis=0, edge_order=2)
    fd_qdd = np.gradient(paper_reference.qd, paper_reference.t, axis=0, edge_order=2)
    # measured: 4.3e-8 rad/s of a 0.24 rad/s peak, 2.6e-8 rad/s^2 of 0.098
    assert np.max(np.abs(fd_qd - paper_reference.qd)) < 1e-6
    assert np.max(np.abs(fd_qdd - paper_reference.qdd)) < 1e-6
    assert np.max(np.abs(paper_reference.qd)) > 0.1  # not trivially zero


def test_tip_velocity_is_along_the_grade(paper, paper_reference, tips):
    """Jacobian check without the package's Jacobian: d(tip)/dt by differences is horizontal."""
    v = np.gradient(tips, paper_reference.t, axis=0, edge_order=2)
    assert np.max(np.abs(v[:, 1])) < 1e-9
    assert np.min(v[:, 0]) <= -0.2  # peak 1.875 * 1.8 m / 10 s = 0.3375 m/s
    assert np.max(np.abs(v[:, 0])) == pytest.approx(1.875 * 1.8 / 10.0, rel=1e-4)


def test_inverse_kinematics_round_trip(paper, paper_reference):
    s = sim.Simulator(paper, passive=True)
    for q in paper_reference.q[::500]:
        tip = forward(paper, q)["tip"]
        back = s.inverse_kinematics(tip[0], tip[1], float(np.sum(q)))
        assert np.allclose(back, q, rtol=0, atol=1e-9)
    # and from targets: IK, then numpy FK, returns the target
    for x in np.linspace(2.2, 4.2, 9):
        q = s.inverse_kinematics(x, -1.2, np.radians(-100.0))
        assert np.allclose(forward(paper, q)["tip"], [x, -1.2], rtol=0, atol=1e-9)
        assert np.sum(q) == pytest.approx(np.radians(-100.0), abs=1e-9)


def test_cylinder_lengths_match_geometry_and_stay_in_range(paper, paper_reference):
    lengths = trajectory.cylinder_lengths(paper, paper_reference.q)
    assert lengths.shape == paper_reference.q.shape
    expected = np.array([forward(paper, q)["lengths"] for q in paper_reference.q[::100]])
    assert np.allclose(lengths[::100], expected, rtol=0, atol=1e-9)
    for i, name in enumerate(("boom", "stick", "bucket")):
        lo, hi = paper["cylinders"][name]["length_range"]
        assert np.all(lengths[:, i] >= lo) and np.all(lengths[:, i] <= hi), name


def test_arm_pose_points(paper, paper_reference):
    q = paper_reference.q[3000]
    pose = trajectory.arm_pose(paper, q)
    mine = forward(paper, q)
    assert np.allclose(pose["o"], [0.0, 0.0])
    for key in ("a", "l", "tip", "j", "k"):
        assert np.allclose(pose[key], mine[key], rtol=0, atol=1e-12), key
    assert np.allclose(pose["cylinder_pins"][2][0], mine["g"], atol=1e-12)
    assert np.allclose(pose["cylinder_pins"][2][1], mine["h"], atol=1e-12)
    assert np.allclose(pose["cylinder_pins"][0][0], paper["cylinders"]["boom"]["base"])
    assert pose["phi"] == pytest.approx(np.sum(q), abs=1e-15)
    assert np.allclose(pose["cylinder_lengths"], mine["lengths"], atol=1e-12)
    # the rocker and link keep their lengths (the four-bar closes)
    bucket = paper["cylinders"]["bucket"]
    assert np.linalg.norm(mine["h"] - np.array(pose["j"])) == pytest.approx(bucket["rocker_length"])
    assert np.linalg.norm(mine["h"] - np.array(pose["k"])) == pytest.approx(bucket["link_length"])


def test_joint_ranges_match_the_reference_document(paper):
    """docs/reference/boreks2201.md: theta1 6.8..32.1, theta2 -120.2..-29.0, theta3 -77.8..-11.9
    deg. Those numbers are for x from 4.2 to 2.2 m (the table's path says 4.0; at 4.0 theta1
    starts at 13.0 deg and theta2 ends at -45.6 deg)."""
    paper_reference = trajectory.levelling(paper.replace({"levelling": {"x_start": 4.2}}), dt=1e-2)
    lo = np.degrees(paper_reference.q.min(axis=0))
    hi = np.degrees(paper_reference.q.max(axis=0))
    assert np.allclose(lo, [6.8, -120.2, -77.8], atol=0.5), lo
    assert np.allclose(hi, [32.1, -29.0, -11.9], atol=0.5), hi


def test_peak_joint_rates_match_the_reference_document(paper_reference):
    """docs/reference/boreks2201.md: peak joint rates 4.3 / 13.5 / 9.6 deg/s along the levelling
    path."""
    peak = np.degrees(np.max(np.abs(paper_reference.qd), axis=0))
    assert np.allclose(peak, [4.3, 13.5, 9.6], atol=0.1), peak


def test_path_outside_the_workspace(paper):
    with pytest.raises(ValueError) as info:
        trajectory.levelling(paper.replace({"levelling": {"x_start": 9.0}}))
    message = str(info.value)
    assert "unreachable" in message and "9.0" in message, message


def test_path_beyond_joint_limits(paper):
    with pytest.raises(ValueError, match=r"theta2 .* outside its limits"):
        trajectory.levelling(paper.replace({"levelling": {"x_end": 0.0}}))


def test_grade_below_reach(paper):
    with pytest.raises(ValueError, match="unreachable"):
        trajectory.levelling(paper.replace({"levelling": {"grade_z": -5.0}}))


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_sampling_step(paper, dt):
    with pytest.raises(ValueError, match="dt"):
        trajectory.levelling(paper, dt=dt)


def test_arm_pose_wrong_length(paper):
    with pytest.raises(ValueError):
        trajectory.arm_pose(paper, [0.1, 0.2])
