"""Simulator.to_urdf: the exported arm, read back with xml.etree and loaded in MuJoCo, Drake
and pybullet (the URDF is to load in all three).

Oracles: the preset's numbers (joint limits in radians, masses, centres of mass, inertias,
link lengths), a numpy model of the planar arm written here (frames, centres of mass, gravity
torques, mass matrix from the kinetic energy), each engine's own mass matrix and gravity
torques at three poses, and MuJoCo's multibody dynamics for a short passive motion compared
with ``Simulator(passive=True)``. Drake (``pip install drake``) and pybullet are in the test
extra; each engine's tests skip if it is not installed.

MuJoCo loads the URDF unmodified. Only for the tooth-tip check a ``<mujoco><compiler
fusestatic="false"/></mujoco>`` element is inserted, so that MuJoCo keeps the massless
``tooth_tip`` body (it otherwise fuses fixed-joint children into their parent).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from excavator import config, sim

sys.path.insert(0, str(Path(__file__).resolve().parent))

from arm_oracle import ArmOracle  # noqa: E402

try:
    import mujoco
except ImportError:  # pragma: no cover - mujoco is in the test extra
    mujoco = None

needs_mujoco = pytest.mark.skipif(mujoco is None, reason="mujoco not installed")

LINKS = ("boom", "stick", "bucket")
JOINTS = ("theta1", "theta2", "theta3")
POSES = [np.radians(p) for p in ([20.0, -80.0, -40.0], [0.0, -60.0, 10.0], [30.0, -110.0, -60.0])]


@pytest.fixture(scope="module")
def cfg():
    return config.load("paper").replace({"noise": {"enabled": False}})


@pytest.fixture(scope="module")
def urdf(cfg):
    return sim.Simulator(cfg, passive=True).to_urdf()


@pytest.fixture(scope="module")
def root(urdf):
    return ET.fromstring(urdf)


# --- the XML itself ------------------------------------------------------------------------------


def test_parses_as_urdf(root):
    assert root.tag == "robot"
    names = [link.get("name") for link in root.findall("link")]
    for name in LINKS:
        assert name in names


def test_three_revolute_joints_in_a_chain(root, cfg):
    revolute = [j for j in root.findall("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in revolute] == list(JOINTS)
    chain = [(j.find("parent").get("link"), j.find("child").get("link")) for j in revolute]
    assert (
        chain[0][1] == "boom" and chain[1] == ("boom", "stick") and chain[2] == ("stick", "bucket")
    )
    # all other joints are fixed (the tooth tip)
    others = [j for j in root.findall("joint") if j.get("type") != "revolute"]
    assert all(j.get("type") == "fixed" for j in others)


def test_joint_limits_equal_the_preset_in_radians(root, cfg):
    limits = cfg["joint_limits_deg"]
    for joint in root.findall("joint"):
        name = joint.get("name")
        if name not in JOINTS:
            continue
        lim = joint.find("limit")
        lo, hi = np.radians(limits[name])
        assert float(lim.get("lower")) == pytest.approx(lo, abs=1e-12), name
        assert float(lim.get("upper")) == pytest.approx(hi, abs=1e-12), name


def test_joint_origins_and_axes(root, cfg):
    joints = {j.get("name"): j for j in root.findall("joint")}
    lengths = [0.0, cfg["links"]["boom"]["length"], cfg["links"]["stick"]["length"]]
    for name, x in zip(JOINTS, lengths, strict=True):
        xyz = [float(v) for v in joints[name].find("origin").get("xyz").split()]
        assert np.allclose(xyz, [x, 0.0, 0.0]), name
        axis = [float(v) for v in joints[name].find("axis").get("xyz").split()]
        # (0, -1, 0): a positive angle turns +x towards +z, as in the simulator
        assert np.allclose(axis, [0.0, -1.0, 0.0]), name
    tip = [j for j in joints.values() if j.get("type") == "fixed"]
    assert len(tip) == 1
    xyz = [float(v) for v in tip[0].find("origin").get("xyz").split()]
    assert np.allclose(xyz, [cfg["links"]["bucket"]["length"], 0.0, 0.0])


def test_link_inertials_equal_the_preset(root, cfg):
    links = {link.get("name"): link for link in root.findall("link")}
    for name in LINKS:
        inertial = links[name].find("inertial")
        ref = cfg["links"][name]
        assert float(inertial.find("mass").get("value")) == ref["mass"], name
        xyz = [float(v) for v in inertial.find("origin").get("xyz").split()]
        # link-frame (x, z) of the plane -> URDF (x, 0, z)
        assert np.allclose(xyz, [ref["com"][0], 0.0, ref["com"][1]], atol=1e-12), name
        inertia = inertial.find("inertia")
        # the plane's normal is y: iyy is the planar moment about the centre of mass
        assert float(inertia.get("iyy")) == pytest.approx(ref["inertia_com"]), name
        ixx, iyy, izz = (float(inertia.get(k)) for k in ("ixx", "iyy", "izz"))
        assert ixx > 0 and izz > 0 and ixx + izz >= iyy  # physically valid
        for k in ("ixy", "ixz", "iyz"):
            assert float(inertia.get(k)) == 0.0


# --- MuJoCo --------------------------------------------------------------------------------------


def full_mass_matrix(model, data) -> np.ndarray:
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo >= 4
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)
    return M


@pytest.fixture(scope="module")
def mj(urdf):
    if mujoco is None:
        pytest.skip("mujoco not installed")
    model = mujoco.MjModel.from_xml_string(urdf)
    return model


def test_mujoco_loads_the_urdf(mj, cfg):
    assert (mj.nq, mj.nv, mj.njnt) == (3, 3, 3)
    assert [mj.joint(i).name for i in range(3)] == list(JOINTS)
    assert np.allclose(
        [mj.body(n).mass[0] for n in LINKS], [cfg["links"][n]["mass"] for n in LINKS]
    )
    assert np.allclose(
        mj.jnt_range, np.radians([cfg["joint_limits_deg"][n] for n in JOINTS]), atol=1e-12
    )
    assert np.allclose(mj.opt.gravity, [0.0, 0.0, -cfg["simulation"]["gravity"]])
    assert np.all(mj.dof_damping == 0.0) and np.all(mj.dof_armature == 0.0)


@pytest.mark.parametrize("k", range(len(POSES)))
def test_mujoco_kinematics_and_gravity_match_numpy(mj, cfg, k):
    arm = ArmOracle(cfg)
    q = POSES[k]
    data = mujoco.MjData(mj)
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(mj, data)
    origins, _ = arm.frames(q)
    ids = [mj.body(n).id for n in LINKS]
    assert np.allclose(data.xpos[ids][:, [0, 2]], origins, atol=1e-12)
    assert np.allclose(data.xpos[ids][:, 1], 0.0, atol=1e-12)
    assert np.allclose(data.xipos[ids][:, [0, 2]], arm.coms(q), atol=1e-12)
    # at zero velocity the bias force is the gravity torque dV/dq
    assert np.allclose(data.qfrc_bias, arm.gravity_torque(q), rtol=1e-10, atol=1e-8)
    assert np.allclose(full_mass_matrix(mj, data), arm.mass_matrix(q), rtol=1e-10, atol=1e-8)


@needs_mujoco
def test_mujoco_tooth_tip_matches_simulator(urdf, cfg):
    keep_tip = urdf.replace(
        '<robot name="backhoe">',
        '<robot name="backhoe"><mujoco><compiler fusestatic="false"/></mujoco>',
    )
    assert keep_tip != urdf
    model = mujoco.MjModel.from_xml_string(keep_tip)
    data = mujoco.MjData(model)
    s = sim.Simulator(cfg, passive=True)
    for q in POSES:
        s.reset(q)
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        tip = data.xpos[model.body("tooth_tip").id]
        assert np.allclose(tip[[0, 2]], s.tip(), atol=1e-12)
        assert np.allclose(tip[[0, 2]], ArmOracle(cfg).tip(q), atol=1e-12)


@pytest.mark.parametrize("backend", ["rapier", "analytic"])
@pytest.mark.parametrize(
    "q0", [(10.0, -70.0, -30.0), (25.0, -100.0, -20.0)], ids=["pose-a", "pose-b"]
)
def test_short_passive_motion_matches_mujoco(mj, cfg, backend, q0):
    """0.2 s of free fall at 0.1 ms, away from the joint stops, MuJoCo at the same step. Measured:
    rapier 9.5e-6 rad, analytic 1e-16 rad (both semi-implicit Euler; at 1 ms rapier's own
    position update differs from it by 1e-4 rad, which would hide a URDF error of that size)."""
    c = cfg.replace({"simulation": {"backend": backend, "dt": 1e-4}})
    s = sim.Simulator(c, passive=True)
    q0 = np.radians(q0)
    s.reset(q0)
    model = mujoco.MjModel.from_xml_string(s.to_urdf())
    model.opt.timestep = s.dt
    data = mujoco.MjData(model)
    data.qpos[:] = q0
    worst = 0.0
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    chunk = int(round(0.01 / s.dt))
    for _ in range(20):
        s.step(n=chunk)
        mujoco.mj_step(model, data, nstep=chunk)
        assert np.all(data.qpos > lo + 1e-3) and np.all(data.qpos < hi - 1e-3), "hit a stop"
        worst = max(worst, np.max(np.abs(s.q - data.qpos)))
    assert s.t == pytest.approx(0.2, abs=1e-12)
    assert np.max(np.abs(s.q - q0)) > np.radians(2.0)  # it moved
    assert worst < 1e-3, f"max joint-angle difference {worst:.2e} rad"
    assert np.allclose(s.qd, data.qvel, atol=1e-3)  # measured 1.7e-4 rad/s (rapier)


@pytest.mark.parametrize("backend", ["rapier", "analytic"])
def test_free_swing_energy_error_at_the_default_step_is_mujocos(mj, cfg, backend):
    """The frictionless free swing over 5 s at the paper preset's 1 ms step, against MuJoCo's
    default (semi-implicit Euler) integrator on the same URDF at the same step: both lose or gain
    the same 0.2-0.3 % of the swing energy (measured: MuJoCo 2.32e-3, analytic 2.32e-3, rapier
    2.64e-3), first-order integration error, not the model's (MuJoCo's RK4 keeps it to 2e-9). The
    target of 0.1 % is met at a finer step (tests/test_sim.py, 0.1 ms)."""
    free = {
        "joint_limits_deg": {j: [-359.0, 359.0] for j in JOINTS},
        "noise": {"enabled": False},
        "soil": {"model": "none"},
        "simulation": {"backend": backend, "joint_damping": [0.0] * 3},
    }
    c = cfg.replace(free)
    assert c["simulation"]["dt"] == 1e-3
    s = sim.Simulator(c, passive=True)
    q0 = np.array([-1.0, 0.4, 0.3])
    s.reset(q0)
    arm = ArmOracle(c)
    spec = mujoco.MjSpec.from_string(s.to_urdf())
    spec.option.timestep = s.dt
    for j in spec.joints:
        j.limited = 0
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = q0
    scale = arm.energy(q0, np.zeros(3)) - arm.energy(np.array([-np.pi / 2, 0.0, 0.0]), np.zeros(3))
    e0 = arm.energy(q0, np.zeros(3))
    ours = theirs = 0.0
    for _ in range(5000):
        s.step()
        mujoco.mj_step(model, data)
        ours = max(ours, abs(arm.energy(s.q, s.qd) - e0))
        theirs = max(theirs, abs(arm.energy(data.qpos, data.qvel) - e0))
    ours, theirs = ours / scale, theirs / scale
    assert 1e-3 < theirs < 5e-3, theirs
    assert 0.8 < ours / theirs < 1.25, (ours, theirs)


# --- Drake and pybullet ---------------------------------------------------------------------


def test_drake_loads_the_urdf_and_matches_numpy(urdf, cfg):
    """Drake's MultibodyPlant parses the URDF unmodified (its root link welded to the world, as
    MuJoCo and pybullet do by default); joints, limits, masses, mass matrix and gravity torques
    equal the numpy model."""
    pytest.importorskip("pydrake")
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(urdf, "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link"))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cfg["simulation"]["gravity"]])
    plant.Finalize()
    assert (plant.num_positions(), plant.num_velocities()) == (3, 3)
    joints = [plant.GetJointByName(n) for n in JOINTS]
    assert [j.position_start() for j in joints] == [0, 1, 2]
    limits = np.radians([cfg["joint_limits_deg"][n] for n in JOINTS])
    assert np.allclose([j.position_lower_limits()[0] for j in joints], limits[:, 0], atol=1e-12)
    assert np.allclose([j.position_upper_limits()[0] for j in joints], limits[:, 1], atol=1e-12)
    masses = [plant.GetBodyByName(n).default_mass() for n in LINKS]
    assert np.allclose(masses, [cfg["links"][n]["mass"] for n in LINKS])
    arm = ArmOracle(cfg)
    context = plant.CreateDefaultContext()
    for q in POSES:
        plant.SetPositions(context, q)
        # Drake's gravity generalized force is -dV/dq; the holding torque is its negative.
        gravity = -plant.CalcGravityGeneralizedForces(context)
        assert np.allclose(gravity, arm.gravity_torque(q), rtol=1e-10, atol=1e-8)
        assert np.allclose(plant.CalcMassMatrix(context), arm.mass_matrix(q), rtol=1e-10, atol=1e-8)
        tip = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("tooth_tip")).translation()
        assert np.allclose(tip[[0, 2]], arm.tip(q), atol=1e-12)
        assert abs(tip[1]) < 1e-12


def test_pybullet_loads_the_urdf_and_moves_like_the_simulator(urdf, cfg, tmp_path):
    """pybullet loads the URDF file unmodified with a fixed base and
    ``flags=URDF_USE_INERTIA_FROM_FILE`` (without it pybullet replaces the inertias by those of
    the collision shapes, which this arm has none of): its three revolute joints carry the
    preset's names, limits, masses, centres of mass and inertias, and 0.2 s of free fall from a
    pose matches the simulator's (both at 0.1 ms, pybullet's default joint motors and link
    damping switched off). pybullet's mass-matrix and inverse-dynamics calls refuse this arm:
    they demand an exactly symmetric inertia after their own parallel-axis shift, which rounding
    breaks for the bucket (I(2,0) - I(0,2) = 1.8e-15); stepping the multibody does not."""
    pb = pytest.importorskip("pybullet")
    path = tmp_path / "backhoe.urdf"
    path.write_text(urdf)
    client = pb.connect(pb.DIRECT)
    try:
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        body = pb.loadURDF(str(path), useFixedBase=True, flags=flags, physicsClientId=client)
        count = pb.getNumJoints(body, physicsClientId=client)
        info = [pb.getJointInfo(body, j, physicsClientId=client) for j in range(count)]
        revolute = [i[0] for i in info if i[2] == pb.JOINT_REVOLUTE]
        assert [info[j][1].decode() for j in revolute] == list(JOINTS)
        limits = np.radians([cfg["joint_limits_deg"][n] for n in JOINTS])
        assert np.allclose([[info[j][8], info[j][9]] for j in revolute], limits, atol=1e-12)
        for j, name in zip(revolute, LINKS, strict=True):
            mass, _, inertia, com = pb.getDynamicsInfo(body, j, physicsClientId=client)[:4]
            link = cfg["links"][name]
            assert mass == pytest.approx(link["mass"])
            assert np.allclose(com, [link["com"][0], 0.0, link["com"][1]], atol=1e-12)
            # The planar arm turns about y: inertia_com is the URDF's iyy.
            assert inertia[1] == pytest.approx(link["inertia_com"])
        dt = 1e-4
        pb.setTimeStep(dt, physicsClientId=client)
        pb.setGravity(0.0, 0.0, -cfg["simulation"]["gravity"], physicsClientId=client)
        pb.setJointMotorControlArray(
            body, revolute, pb.VELOCITY_CONTROL, forces=[0.0] * 3, physicsClientId=client
        )
        for j in range(-1, count):
            pb.changeDynamics(
                body,
                j,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                physicsClientId=client,
            )
        q0 = np.radians([10.0, -70.0, -30.0])
        for j, q in zip(revolute, q0, strict=True):
            pb.resetJointState(body, j, q, 0.0, physicsClientId=client)
        plant = sim.Simulator(cfg.replace({"simulation": {"dt": dt}}), passive=True)
        plant.reset(q0)
        worst = 0.0
        for _ in range(20):
            for _ in range(100):
                pb.stepSimulation(physicsClientId=client)
            plant.step(n=100)
            states = pb.getJointStates(body, revolute, physicsClientId=client)
            q = np.array([st[0] for st in states])
            worst = max(worst, np.max(np.abs(q - plant.q)))
        assert np.max(np.abs(plant.q - q0)) > np.radians(2.0)  # it moved
        print(f"pybullet vs simulator: max joint-angle difference {worst:.2e} rad")
        # measured 9.5e-6 rad (both semi-implicit Euler at 0.1 ms)
        assert worst < 1e-4, f"max joint-angle difference {worst:.2e} rad"
    finally:
        pb.disconnect(client)
