"""The simulator against MuJoCo, closed-loop run time, and batch scaling (its speed targets).

Run from the repository root (``python benchmarks/sim.py --help``)::

    CARGO_TARGET_DIR=/tmp/simbench-target cargo build --release -p excavator_sim --example sim_bench
    python benchmarks/sim.py --rust-bin /tmp/simbench-target/release/examples/sim_bench
    python benchmarks/sim.py --quick --no-json            # a smoke run (about 20 s)

(``--rust-bin`` is optional: it adds the in-Rust times.) The ``paper`` preset's physics step
``simulation.dt`` is 1e-3 s (docs/design.md, "Physics step"); it was 1e-4 s. Every row says the dt
it ran at.

What it measures (the machine is shared: everything compared is timed in ONE run, interleaved
round-robin with the order rotated each round, reduced to medians over rounds and quoted as
ratios from the same run):

1. ``step``, at dt = 1e-4 s and at dt = 1e-3 s (the default), all cases of both dts in one
   round-robin, a table and ratios per dt: one physics step of the full active plant --
   multibody arm, servo hydraulics, soil (paper model) and noise -- at the levelling start pose,
   the tooth tip 0.1 m below the ground, for both arm backends (``rapier``, the default, and
   ``analytic``), as ``Simulator.step(n=N)`` (one FFI call for N steps, so nearly the Rust time)
   and, with ``--rust-bin``, inside Rust (``sim_bench --dt DT --only step``, a subprocess per
   round that times its own loop). Against it: MuJoCo stepping the same arm loaded from
   ``Simulator.to_urdf()`` with its timestep set to the same dt, with one position actuator per
   joint added through ``MjSpec`` (kp = M_ii omega_n^2, kv = 2 zeta omega_n M_ii from the preset's
   servo and the joint-space mass matrix at the start pose, the same gains at both dts, so it
   holds the pose like our servo does), from its C rollout (``mujoco.rollout``, one thread) and
   from a Python loop of ``mj_step``. MuJoCo uses its default (semi-implicit) Euler integrator;
   if that does not hold the pose at a dt (checked before timing), the output says so and the
   MuJoCo rows of that dt use ``implicitfast``, labelled. MuJoCo has no hydraulics and no soil:
   it steps the arm and three PD actuators only. Held at the start pose, our soil model makes
   its cut in the first step and the force is zero afterwards (the code still runs every step),
   so the step is also timed while cutting: the levelling pass from 4 s to 5 s under feedforward
   at 1 kHz (one ``sim.run`` call, 1 s of steps -- 10000 at 1e-4 s, 1000 at 1e-3 s -- soil force
   on throughout). That call includes the plant's construction and one recorded sample per
   1 ms; their cost is printed as the "sim.run fixed cost" (the same call over one 1 ms period),
   a larger share of a step at 1e-3 s than at 1e-4 s, and at 1e-3 s the 1 kHz feedforward and the
   recording run at every step. The plant alone while cutting is timed in Rust (``sim_bench --only
   cut``): the same run's commands replayed into the plant with the runner's calls (measure, set
   the joint command, step), the controller and the recording outside the timer, checked to end
   bit for bit where the run ended; that row is the physics step while cutting.
2. ``levelling``: the 10 s levelling pass in closed loop (``excavator.sim.run``, one seed,
   ``RAYON_NUM_THREADS=1``), paper preset, with the discrete LQG at 1 kHz
   (``study.design(cfg, None, rate=1000).discrete``) and the default PID at 1 kHz, both backends:
   the headline rows at the preset's default dt (1e-3 s, one physics step per controller period),
   and the same four at dt = 1e-4 s for information (one round-robin); and, for information, the
   paper's continuous LQG at dt = 1e-5 s with the controller at every physics step, as
   ``study.levelling_study`` runs it.
3. ``batch``, at the preset's default dt (1e-3 s): 1000 seeded closed-loop runs (discrete LQG,
   first ``--batch-duration`` s of the levelling pass, each backend) in fresh subprocesses with
   ``RAYON_NUM_THREADS=1`` and ``=2``, back to back, repeated; speed-up = time(1) / time(2) per
   repeat (best and median). The time is that of the ``sim.run`` call inside the worker (the
   runs plus the conversion of the results to numpy arrays), and the subprocess wall and CPU
   times are recorded too. With ``--rust-bin``, each repeat also runs the same batch in Rust
   (``sim_bench --only batch``: ``run_batch`` on a pool of 1 / 2 threads, no Python), which
   separates the runner's scaling from the machine's.

Writes a markdown summary to stdout and JSON to ``benchmarks/results/sim.json``.
"""

from __future__ import annotations

import os

# The closed-loop runs use rayon's global pool: its size is read once, when it is first used.
# Parts 1 and 2 are one-core measurements; part 3 sets the variable per subprocess.
os.environ.setdefault("RAYON_NUM_THREADS", "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _common import machine, package_versions, quartiles, rotated_rounds  # noqa: E402
from excavator import _core, config, sim, study, trajectory  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BACKENDS = ("rapier", "analytic")


def cfg_for(backend: str, dt: float | None = None):
    overrides: dict = {"simulation": {"backend": backend}}
    if dt is not None:
        overrides["simulation"]["dt"] = dt
    return config.load("paper").replace(overrides)


def round_robin(cases: dict, rounds: int) -> dict[str, dict]:
    """Each case is a callable returning the seconds per unit it measured itself; round-robin,
    the order rotated every round; one warm-up call each first."""
    names = list(cases)
    for k in names:
        cases[k]()

    def sample(k: str) -> float:
        seconds = cases[k]()
        gc.collect()
        return seconds

    samples = rotated_rounds(names, rounds, sample)
    return {k: quartiles(v) for k, v in samples.items()}


# --- 1. one physics step ----------------------------------------------------------------------

# Physics steps of part 1: the preset's old default (kept for comparison) and its default, 1 ms.
STEP_DTS = (1e-4, 1e-3)
# Part 2's information rows run at this step too.
FINE_DT = 1e-4
# MuJoCo "holds the pose" when, after the warm-up, no joint is further than this from the start.
HOLD_TOL_RAD = 1e-2


def default_dt() -> float:
    return float(config.load("paper")["simulation"]["dt"])


def fmt_dt(dt: float) -> str:
    """1e-4, 1e-3, 2.5e-4: the step as the labels print it."""
    mantissa, exp = f"{dt:.6e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exp)}"


def mujoco_model(plant: sim.Simulator, integrator: str = "euler"):
    """The simulator's URDF in MuJoCo at the same dt, with a position actuator per joint."""
    import mujoco

    spec = mujoco.MjSpec.from_string(plant.to_urdf())
    spec.option.timestep = plant.dt
    spec.option.integrator = {
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }[integrator]
    q0 = np.asarray(plant.q)
    probe = spec.copy().compile()
    d = mujoco.MjData(probe)
    d.qpos[:] = q0
    mujoco.mj_forward(probe, d)
    full = np.zeros((probe.nv, probe.nv))
    mujoco.mj_fullM(probe, d, full)
    servo = plant.config["hydraulics"]["servo"]
    joints = [j.name for j in spec.joints]
    for i, name in enumerate(joints):
        w, z, m = servo["omega_n"][i], servo["zeta"][i], full[i, i]
        act = spec.add_actuator()
        act.name = f"servo_{name}"
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=m * w * w, kv=2.0 * z * w * m)
    model = spec.compile()
    return model, q0, joints


def mujoco_start_state(model, data, q0) -> np.ndarray:
    """Put ``data`` at rest at ``q0`` with the actuators' targets there; its full physics state."""
    import mujoco

    data.qpos[:] = q0
    data.ctrl[:] = q0
    mujoco.mj_forward(model, data)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    return state


def rollout_timer(model, q0, n: int):
    """A callable timing MuJoCo's C rollout of ``n`` steps from rest at ``q0`` (seconds per
    step), and the rollout's state array (the last call's trajectory)."""
    import mujoco
    from mujoco import rollout

    data = mujoco.MjData(model)
    state0 = mujoco_start_state(model, mujoco.MjData(model), q0)
    control = np.tile(q0, (1, n, 1))
    out = np.empty((1, n, state0.size))

    def f():
        t0 = time.perf_counter()
        rollout.rollout(model, data, state0[None], control, nstep=n, state=out)
        return (time.perf_counter() - t0) / n

    return f, out


def held_step_timer(plant: sim.Simulator, q0, n: int):
    """A callable timing ``plant.step(n=n)`` from a reset at ``q0`` (seconds per step)."""

    def f():
        plant.reset(q0)
        t0 = time.perf_counter()
        plant.step(n=n)
        return (time.perf_counter() - t0) / n

    return f


def mujoco_holds(model, q0, n: int) -> tuple[bool, np.ndarray]:
    """Step n times from q0 with the actuators' targets at q0: does the arm stay there (finite, no
    MuJoCo instability warning, within HOLD_TOL_RAD)?"""
    import mujoco

    d = mujoco.MjData(model)
    d.qpos[:] = q0
    d.ctrl[:] = q0
    for _ in range(n):
        mujoco.mj_step(model, d)
    bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0
    finite = bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
    ok = finite and not bad and float(np.max(np.abs(d.qpos - q0))) < HOLD_TOL_RAD
    return ok, d.qpos.copy()


def levelling_window(cfg, t0: float, t1: float) -> trajectory.Trajectory:
    """The levelling reference (1 kHz samples) restricted to t0 <= t <= t1."""
    full = trajectory.levelling(cfg, dt=1e-3)
    keep = (full.t >= t0 - 1e-9) & (full.t <= t1 + 1e-9)
    return trajectory.Trajectory(
        t=full.t[keep], q=full.q[keep], qd=full.qd[keep], qdd=full.qdd[keep], tip=full.tip[keep]
    )


def _rust_us(stdout: str, dt: float) -> float:
    """Seconds per step from a sim_bench ``--only step|cut`` line, checking the dt it printed."""
    printed = float(stdout.rsplit("dt = ", 1)[1].split(" s")[0])
    assert abs(printed - dt) <= 1e-12 * dt, (stdout, dt)
    return float(stdout.split(":")[1].split("us")[0]) * 1e-6


def step_cases(args, dt: float, cases: dict, labels: dict) -> dict:
    """Part 1's cases at one physics step dt, added to ``cases`` (labels[key] = (dt, row name))."""
    import mujoco

    n = args.steps
    lab = f"dt {fmt_dt(dt)}"
    plants = {b: sim.Simulator(cfg_for(b, dt), seed=0) for b in BACKENDS}
    q0 = {b: np.asarray(p.q).copy() for b, p in plants.items()}
    info = {}
    for b, p in plants.items():
        info[b] = {
            "q0": q0[b].tolist(),
            "tip": p.tip().tolist(),
            "ground_z": p.config["soil"]["terrain"]["ground_z"],
        }

    # MuJoCo's default (semi-implicit) Euler integrator, with the actuators' gains as computed from
    # the servo; only if that does not hold the pose at this dt, implicitfast (same gains).
    integrator, note = "euler", ""
    model, mq0, joints = mujoco_model(plants["rapier"], integrator)
    euler_ok, euler_q = mujoco_holds(model, mq0, n)
    if not euler_ok:
        integrator = "implicitfast"
        note = (
            f"MuJoCo's Euler integrator with these actuator gains does not hold the pose at dt"
            f" {fmt_dt(dt)} s (q after {n} steps {np.round(euler_q, 4)}); the MuJoCo rows at this"
            f" dt use its implicitfast integrator instead"
        )
        print(f"\nNOTE: {note}")
        model, mq0, joints = mujoco_model(plants["rapier"], integrator)
        ok, q_if = mujoco_holds(model, mq0, n)
        if not ok:
            print(f"NOTE: implicitfast does not hold it either (q {np.round(q_if, 4)})")
    mj_tag = "" if integrator == "euler" else ", implicitfast (Euler unstable at this dt)"
    data = mujoco.MjData(model)
    spec_state = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = mujoco_start_state(model, data, mq0)

    def ours(b):
        return held_step_timer(plants[b], q0[b], n)

    mj_rollout, out_state = rollout_timer(model, mq0, n)

    def mj_loop():
        mujoco.mj_setState(model, data, state0, spec_state)
        data.ctrl[:] = mq0
        step, m, d = mujoco.mj_step, model, data
        t0 = time.perf_counter()
        for _ in range(n):
            step(m, d)
        return (time.perf_counter() - t0) / n

    cut_force: dict[str, float] = {}

    def cutting(b):
        # Mid-pass (levelling 4-5 s) under feedforward at 1 kHz: the tip moves through virgin soil,
        # so the soil force is on at every step. One sim.run call: 1 s of physics steps in Rust
        # (plant construction and the per-sample recording included; see the fixed cost printed).
        cfg = cfg_for(b, dt)
        window = levelling_window(cfg, 4.0, 5.0)
        spec = sim.feedforward(period=1e-3)
        steps = (len(window.t) - 1) * int(round(1e-3 / dt))

        def f():
            t0 = time.perf_counter()
            r = sim.run(cfg, window, spec, seeds=[0])[0]
            s = time.perf_counter() - t0
            cut_force[b] = float(np.mean(r.soil_force[:, 0]))
            return s / steps

        return f

    def fixed_cost(b):
        # The same sim.run call over one controller period (4.000-4.001 s): its cost per call is
        # what the cutting rows include besides the steps themselves.
        cfg = cfg_for(b, dt)
        window = levelling_window(cfg, 4.0, 4.001)
        spec = sim.feedforward(period=1e-3)

        def f():
            t0 = time.perf_counter()
            sim.run(cfg, window, spec, seeds=[0])
            return time.perf_counter() - t0

        return f

    rows = {
        "excavator rapier, Simulator.step(n)": ours("rapier"),
        "excavator analytic, Simulator.step(n)": ours("analytic"),
        f"MuJoCo rollout (C){mj_tag}": mj_rollout,
        f"MuJoCo mj_step, Python loop{mj_tag}": mj_loop,
        "excavator rapier, cutting (sim.run feedforward)": cutting("rapier"),
        "excavator analytic, cutting (sim.run feedforward)": cutting("analytic"),
    }
    if args.rust_bin:

        def rust(what, b):
            cmd = [args.rust_bin, "--dt", repr(dt), "--only", what, b]
            if what == "step":
                cmd.append(str(args.rust_steps))

            def f():
                out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
                return _rust_us(out, dt)

            return f

        rows["excavator rapier, in Rust"] = rust("step", "rapier")
        rows["excavator analytic, in Rust"] = rust("step", "analytic")
        rows["excavator rapier, cutting, plant only, in Rust"] = rust("cut", "rapier")
        rows["excavator analytic, cutting, plant only, in Rust"] = rust("cut", "analytic")
    for name, f in rows.items():
        key = f"{lab}: {name}"
        cases[key] = f
        labels[key] = (dt, name)
    for b in BACKENDS:
        key = f"{lab}: sim.run fixed cost, {b}"
        cases[key] = fixed_cost(b)
        labels[key] = (dt, None)
    return {
        "dt": dt,
        "plants": plants,
        "q0": q0,
        "info": info,
        "model": model,
        "mq0": mq0,
        "joints": joints,
        "out_state": out_state,
        "cut_force": cut_force,
        "integrator": integrator,
        "euler_holds_pose": euler_ok,
        "note": note,
        "mj_rollout": f"MuJoCo rollout (C){mj_tag}",
        "mj_loop": f"MuJoCo mj_step, Python loop{mj_tag}",
    }


def part_step(args, report):
    n = args.steps
    cases: dict = {}
    labels: dict = {}
    setups = [step_cases(args, dt, cases, labels) for dt in STEP_DTS]
    # Every case at both dts in one round-robin.
    res_all = round_robin(cases, args.rounds)
    report["step"] = {
        "steps_per_sample": n,
        "rounds": args.rounds,
        "dts": list(STEP_DTS),
        "default_dt": default_dt(),
        "per_dt": {},
    }
    for st in setups:
        dt, plants, model = st["dt"], st["plants"], st["model"]
        res = {name: res_all[k] for k, (d, name) in labels.items() if d == dt and name is not None}
        fixed = {
            b: res_all[f"dt {fmt_dt(dt)}: sim.run fixed cost, {b}"]["median_s"] for b in BACKENDS
        }
        mj = res[st["mj_rollout"]]["median_s"]
        mj_loop = res[st["mj_loop"]]["median_s"]
        for v in res.values():
            v["ratio_to_mujoco_rollout"] = v["median_s"] / mj
            v["ratio_to_mujoco_loop"] = v["median_s"] / mj_loop
        # Sanity: after n steps the MuJoCo arm still holds the pose (its actuators work).
        final = st["out_state"][0, -1, 1 : 1 + model.nq]
        plants["rapier"].reset(st["q0"]["rapier"])
        plants["rapier"].step(n=n)
        default = ", the preset's default" if dt == default_dt() else ""
        report["step"]["per_dt"][fmt_dt(dt)] = {
            "dt": dt,
            "start_pose": st["info"],
            "soil_force_after_n_steps_N": plants["rapier"].soil_force().tolist(),
            "cutting_mean_soil_force_x_N": st["cut_force"],
            "sim_run_fixed_cost_s": fixed,
            "mujoco": {
                "nq": model.nq,
                "nu": model.nu,
                "timestep": float(model.opt.timestep),
                "integrator": st["integrator"],
                "euler_holds_pose": st["euler_holds_pose"],
                "note": st["note"],
                "kp": model.actuator_gainprm[:, 0].tolist(),
                "kv": (-model.actuator_biasprm[:, 2]).tolist(),
                "q_after_n_steps": final.tolist(),
                "ours_q_after_n_steps": np.asarray(plants["rapier"].q).tolist(),
                "joints": st["joints"],
            },
            "results": res,
        }
        print(
            f"\n## 1. One physics step, dt = {fmt_dt(dt)} s{default} ({n} steps per sample,"
            f" {args.rounds} rounds; our plant and MuJoCo both at dt {fmt_dt(dt)} s, MuJoCo"
            f" integrator {st['integrator']})\n"
        )
        print(
            "| what | dt | time per step (median) | IQR | ratio to MuJoCo rollout | ratio to MuJoCo"
            " Python loop |"
        )
        print("|---|---|---|---|---|---|")
        for k, v in res.items():
            print(
                f"| {k} | {fmt_dt(dt)} | {v['median_s'] * 1e6:.3f} us"
                f" | {v['q1_s'] * 1e6:.3f}-{v['q3_s'] * 1e6:.3f} "
                f"| {v['ratio_to_mujoco_rollout']:.2f}x | {v['ratio_to_mujoco_loop']:.2f}x |"
            )
        if st["note"]:
            print(f"\nNote: {st['note']}.")
        steps = int(round(1.0 / dt))
        print(
            f"\nsim.run fixed cost (one 1 ms period, dt {fmt_dt(dt)}): "
            + ", ".join(
                f"{b} {fixed[b] * 1e3:.3f} ms per call"
                f" = {fixed[b] / steps * 1e6:.3f} us per step of the {steps}-step cutting sample"
                for b in BACKENDS
            )
        )
        print(
            f"Mean soil force x while cutting: {st['cut_force']} N (held at the start pose:"
            f" {plants['rapier'].soil_force().tolist()} N after {n} steps)"
        )
        print(
            f"MuJoCo q after {n} steps {np.round(final, 4)}, ours"
            f" {np.round(plants['rapier'].q, 4)} (start {np.round(st['mq0'], 4)})"
        )


# --- 2. the 10 s levelling pass ---------------------------------------------------------------


def part_levelling(args, report):
    ref = {b: trajectory.levelling(cfg_for(b), dt=1e-3) for b in BACKENDS}
    des = study.design(config.load("paper"), None, rate=1000)
    d = des.discrete
    lqg_d = sim.discrete_lqg(d["Ad"], d["Bd"], des.C, d["K"], d["M"], period=1e-3)
    pid = sim.pid(period=1e-3)
    duration = float(ref["rapier"].t[-1] - ref["rapier"].t[0])
    dt0 = default_dt()

    def case(b, spec, cfg, reference=None):
        reference = reference or ref[b]

        def f():
            t0 = time.perf_counter()
            r = sim.run(cfg, reference, spec, seeds=[0])[0]
            s = time.perf_counter() - t0
            assert len(r.t) > 0
            return s

        return f

    # Headline: the preset's default step; information: the old default, 1e-4 s. One round-robin.
    groups = {"headline": dt0}
    if abs(FINE_DT - dt0) > 1e-12 * dt0:
        groups["information"] = FINE_DT
    cases, row_dt, row_group = {}, {}, {}
    for g, dt in groups.items():
        for b in BACKENDS:
            cfg = cfg_for(b, dt)
            for name, spec in (("discrete LQG 1 kHz", lqg_d), ("PID 1 kHz", pid)):
                key = f"{b}, {name}, dt {fmt_dt(dt)}"
                cases[key] = case(b, spec, cfg)
                row_dt[key], row_group[key] = dt, g
    res = round_robin(cases, args.run_rounds)
    print(
        f"\n## 2. {duration:.0f} s levelling run, closed loop, one thread"
        f" (RAYON_NUM_THREADS={os.environ['RAYON_NUM_THREADS']}), {args.run_rounds} rounds;"
        f" headline rows at the preset's default dt {fmt_dt(dt0)} s, the others for information\n"
    )
    print("| run | physics dt | wall time (median) | IQR | x real time | us per physics step |")
    print("|---|---|---|---|---|---|")

    def row(k, v, dt, tag):
        v["dt"] = dt
        v["x_real_time"] = duration / v["median_s"]
        v["us_per_physics_step"] = v["median_s"] / round(duration / dt) * 1e6
        print(
            f"| {k}{tag} | {fmt_dt(dt)} s | {v['median_s']:.3f} s"
            f" | {v['q1_s']:.3f}-{v['q3_s']:.3f} | {v['x_real_time']:.0f}x"
            f" | {v['us_per_physics_step']:.2f} |"
        )

    headline = {k: v for k, v in res.items() if row_group[k] == "headline"}
    fine = {k: v for k, v in res.items() if row_group[k] == "information"}
    for k, v in headline.items():
        row(k, v, row_dt[k], " (headline, the preset's default)")
    for k, v in fine.items():
        row(k, v, row_dt[k], " (information)")
    cont = {}
    if args.continuous_rounds > 0:
        lqg_c = sim.continuous_lqg(des.A, des.B, des.C, des.K, des.L, period=1e-5)
        cc = {}
        for b in BACKENDS:
            fine_cfg = cfg_for(b, dt=1e-5)
            fine_ref = trajectory.levelling(fine_cfg, dt=1e-4)
            cc[f"{b}, continuous LQG at every step, dt 1e-5"] = case(b, lqg_c, fine_cfg, fine_ref)
        cont = round_robin(cc, args.continuous_rounds)
        for k, v in cont.items():
            row(k, v, 1e-5, " (information)")
    report["levelling"] = {
        "duration_s": duration,
        "default_dt": dt0,
        "rounds": args.run_rounds,
        "continuous_rounds": args.continuous_rounds,
        "RAYON_NUM_THREADS": os.environ["RAYON_NUM_THREADS"],
        "results": headline,
        "information": fine,
        "continuous": cont,
    }


# --- 3. batch scaling -------------------------------------------------------------------------


def batch_worker(args):
    """One batch in this process (started by part_batch with RAYON_NUM_THREADS set)."""
    cfg = cfg_for(args.backend)
    reference = levelling_window(cfg, 0.0, args.batch_duration)
    des = study.design(config.load("paper"), None, rate=1000)
    d = des.discrete
    spec = sim.discrete_lqg(d["Ad"], d["Bd"], des.C, d["K"], d["M"], period=1e-3)
    seeds = list(range(args.batch_runs))
    t0 = time.perf_counter()
    runs = sim.run(cfg, reference, spec, seeds=seeds)
    s = time.perf_counter() - t0
    assert len(runs) == len(seeds)
    print(
        "RESULT "
        + json.dumps(
            {
                "seconds": s,
                "runs": len(runs),
                "samples_per_run": len(runs[0].t),
                "threads": os.environ.get("RAYON_NUM_THREADS"),
                "dt": cfg["simulation"]["dt"],
                "tip_end": runs[-1].tip[-1].tolist(),
            }
        )
    )


def part_batch(args, report):
    out = {}
    dt0 = default_dt()
    uptime = Path("/proc/loadavg").read_text().split()[:3]
    print(
        f"\n## 3. Batch scaling: {args.batch_runs} seeded runs, discrete LQG at 1 kHz, physics dt"
        f" {fmt_dt(dt0)} s (the preset's default), first {args.batch_duration} s of the levelling"
        f" pass, {args.batch_repeats} repeats (load average before: {' '.join(uptime)})\n"
    )
    print(
        "| backend | repeat | 1 thread | 2 threads | speed-up | CPU s (1 / 2 threads) | load avg"
        " (1 min) before | in Rust, 1 / 2 threads |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for b in args.batch_backends:
        reps = []
        for r in range(args.batch_repeats):
            row = {"load_before": float(Path("/proc/loadavg").read_text().split()[0])}
            order = (1, 2) if r % 2 == 0 else (2, 1)
            for threads in order:
                env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
                cmd = [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    "--batch-worker",
                    "--backend",
                    b,
                    "--batch-runs",
                    str(args.batch_runs),
                    "--batch-duration",
                    str(args.batch_duration),
                ]
                ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
                wall = time.perf_counter() - t0
                ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                line = next(x for x in p.stdout.splitlines() if x.startswith("RESULT "))
                res = json.loads(line[7:])
                assert res["dt"] == dt0, (res["dt"], dt0)
                res["process_wall_s"] = wall
                # CPU seconds of the whole subprocess (user + sys): equal for 1 and 2 threads means
                # no parallel overhead; wall / CPU shows how much of a second core it got.
                res["process_cpu_s"] = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
                res["load_after"] = float(Path("/proc/loadavg").read_text().split()[0])
                row[f"t{threads}"] = res
            if args.rust_bin:
                # The same batch in Rust (run_batch, a pool of 1 / 2 threads, no Python).
                for threads in order:
                    stdout = subprocess.run(
                        [
                            args.rust_bin,
                            "--only",
                            "batch",
                            b,
                            str(threads),
                            str(args.batch_runs),
                            str(args.batch_duration),
                        ],
                        capture_output=True,
                        text=True,
                        check=True,
                    ).stdout
                    printed = float(stdout.rsplit("dt = ", 1)[1].split(" s")[0])
                    assert abs(printed - dt0) <= 1e-12 * dt0, (stdout, dt0)
                    row[f"rust_t{threads}"] = float(stdout.split(":")[1].split(" s ")[0])
                row["rust_speedup"] = row["rust_t1"] / row["rust_t2"]
            row["speedup"] = row["t1"]["seconds"] / row["t2"]["seconds"]
            row["speedup_process"] = row["t1"]["process_wall_s"] / row["t2"]["process_wall_s"]
            reps.append(row)
            print(
                f"| {b} | {r + 1} | {row['t1']['seconds']:.2f} s | {row['t2']['seconds']:.2f} s "
                f"| {row['speedup']:.2f}x | {row['t1']['process_cpu_s']:.1f} /"
                f" {row['t2']['process_cpu_s']:.1f} "
                f"| {row['load_before']:.2f} |"
                + (
                    f" {row['rust_t1']:.2f} s / {row['rust_t2']:.2f} s ="
                    f" {row['rust_speedup']:.2f}x |"
                    if args.rust_bin
                    else " - |"
                )
            )
        sp = [x["speedup"] for x in reps]
        if args.rust_bin:
            rs = [x["rust_speedup"] for x in reps]
            print(
                f"{b} in Rust: speed-up best {max(rs):.2f}x, median {statistics.median(rs):.2f}x,"
                f" worst {min(rs):.2f}x\n"
            )
        out[b] = {
            "repeats": reps,
            "rust_speedup_median": statistics.median(x["rust_speedup"] for x in reps)
            if args.rust_bin
            else None,
            "speedup_best": max(sp),
            "speedup_median": statistics.median(sp),
            "speedup_worst": min(sp),
            "t1_median_s": statistics.median(x["t1"]["seconds"] for x in reps),
            "t2_median_s": statistics.median(x["t2"]["seconds"] for x in reps),
            "samples_per_run": reps[0]["t1"]["samples_per_run"],
        }
        print(
            f"\n{b}: speed-up best {max(sp):.2f}x, median {statistics.median(sp):.2f}x, worst"
            f" {min(sp):.2f}x\n"
        )
    report["batch"] = {
        "dt": dt0,
        "runs": args.batch_runs,
        "duration_s": args.batch_duration,
        "repeats": args.batch_repeats,
        "results": out,
    }


# --- main --------------------------------------------------------------------------------------


def _versions():
    v = package_versions(("numpy", "excavator", "mujoco"))
    try:
        v["rustc"] = subprocess.run(
            ["rustc", "--version"], capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        v["rustc"] = None
    return v


def _machine():
    return {
        **machine(_core.__file__),
        "loadavg_start": Path("/proc/loadavg").read_text().split()[:3],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run: few rounds, small batch")
    ap.add_argument("--parts", nargs="*", default=["step", "levelling", "batch"])
    ap.add_argument("--steps", type=int, default=10_000, help="physics steps per timed sample")
    ap.add_argument("--rounds", type=int, default=41, help="rounds of part 1")
    ap.add_argument("--rust-bin", default=None, help="path of the built sim_bench example")
    ap.add_argument("--rust-steps", type=int, default=100_000)
    ap.add_argument(
        "--run-rounds", type=int, default=7, help="rounds of part 2 (default dt and dt 1e-4)"
    )
    ap.add_argument("--continuous-rounds", type=int, default=3, help="rounds of the dt 1e-5 runs")
    ap.add_argument("--batch-runs", type=int, default=1000)
    ap.add_argument(
        "--batch-duration", type=float, default=1.0, help="s of the levelling pass per run"
    )
    ap.add_argument("--batch-repeats", type=int, default=3)
    ap.add_argument("--batch-backends", nargs="*", default=list(BACKENDS))
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "sim.json")
    ap.add_argument("--no-json", action="store_true")
    ap.add_argument("--batch-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--backend", default="rapier", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.batch_worker:
        return batch_worker(args)
    if args.quick:
        args.rounds, args.run_rounds, args.continuous_rounds = 5, 1, 0
        args.batch_runs, args.batch_repeats = 50, 1
    report = {
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "versions": _versions(),
        "machine": _machine(),
        "argv": sys.argv[1:] if argv is None else argv,
    }
    print(
        f"# Simulator benchmark, {report['date_utc']}, commit {report['machine']['git_commit']},"
        f" load {report['machine']['loadavg_start']}"
    )
    if "step" in args.parts:
        part_step(args, report)
    if "levelling" in args.parts:
        part_levelling(args, report)
    if "batch" in args.parts:
        part_batch(args, report)
    report["loadavg_end"] = Path("/proc/loadavg").read_text().split()[:3]
    if not args.no_json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")
        print(f"\nJSON: {args.json}")


if __name__ == "__main__":
    main()
