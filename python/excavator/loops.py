"""Each joint's control loop broken at the plant input, and its margins.

The plant is the identified joint model ``e^{-s tau} / (m s^2 + b s + c)`` sampled at the
controller's period with the loop's delays as states (:func:`excavator.lqg.c2d_delayed`: the
configured sensor delay at the measurement, the rest of ``tau`` at the input); the controller is
the discrete design as it runs (filter, regulator, integrator). Their series connection, sign
reversed, is ``L(z)``, closed as ``1 + L``; :func:`excavator.lqg.loop_margins` gives the gain,
phase and delay margins (computed in Rust). The loop of a design that ignores the delays is
formed with the delays it ignores, so its margins are those of the real loop.
"""

from __future__ import annotations

import numpy as np

from . import _core, lqg, paper
from .config import Config


def plant_model(model: tuple[float, float, float], tau: float, sensor_delay: float, dt: float):
    """Discrete (A, B, C) of one joint with its delays: ``min(sensor_delay, tau)`` at the
    output, the rest of ``tau`` at the input."""
    m, b, c = model
    A = np.array([[0.0, 1.0], [-c / m, -b / m]])
    B = np.array([[0.0], [1.0 / m]])
    C = np.array([[1.0, 0.0]])
    sensor = min(sensor_delay, tau)
    Ad, Bd, Cd, _, _ = lqg.c2d_delayed(A, B, C, dt, tau - sensor, sensor)
    return Ad, Bd, Cd


def broken_loop(plant, controller, dt: float):
    """``L = -K(z) P(z)`` as a state space. ``controller = (Ad, Bd, Cd, Kx, Ki, M)`` is a
    current-estimate filter on the model ``(Ad, Bd, Cd)`` with ``u = -Kx x[k|k] - Ki z``,
    ``z[k+1] = z[k] - dt y`` (``Ki = None``: no integrator); the filter's model may extend the
    plant's (a disturbance estimate), ``Kx`` then acting on all of its state."""
    Ap, Bp, Cp = plant
    Ad, Bd, Cd, Kx, Ki, M = controller
    na, p, nu = Ad.shape[0], Cd.shape[0], Bd.shape[1]
    imc = np.eye(na) - M @ Cd
    cx = -Kx @ imc
    dc = -Kx @ M
    nz = 0 if Ki is None else p
    Ac = np.zeros((na + nz, na + nz))
    Bc = np.zeros((na + nz, p))
    Cc = np.zeros((nu, na + nz))
    Ac[:na, :na] = Ad @ imc + Bd @ cx
    Bc[:na] = Ad @ M + Bd @ dc
    Cc[:, :na] = cx
    if Ki is not None:
        Ac[:na, na:] = -Bd @ Ki
        Ac[na:, na:] = np.eye(p)
        Bc[na:] = -dt * np.eye(p)
        Cc[:, na:] = -Ki
    n = Ap.shape[0]
    AL = np.block([[Ap, np.zeros((n, na + nz))], [Bc @ Cp, Ac]])
    BL = np.vstack([Bp, np.zeros((na + nz, nu))])
    CL = np.hstack([-dc @ Cp, -Cc])
    return AL, BL, CL


def _summary(AL, BL, CL, dt: float) -> dict:
    m = lqg.loop_margins(AL, BL, CL, dt)
    gm = m["gain_margin"]
    return {
        "gain_margin_db": float(20 * np.log10(gm)) if np.isfinite(gm) else float("inf"),
        "phase_margin_deg": float(m["phase_margin_deg"]),
        "delay_margin_s": float(m["delay_margin"]),
        "gain_crossover_rad_s": float(m["gain_crossover"]),
        "loop": (AL, BL, CL),
        "dt": dt,
    }


def lqi_loops(cfg: Config, models: dict, tau: dict, period: float) -> dict[str, dict]:
    """The loops of ``lqi-discrete`` on the identified plant, per joint. With ``[lqi]
    coordination = "task"`` the joints' regulators are coupled and each loop is the one the Rust
    design forms (``excavator_sim::lqi::loop_set``): broken at its joint's input with the other
    two loops closed (loop at a time), at the instant of the levelling pass with the smallest
    delay margin."""
    tuples = [tuple(models[j]) for j in paper.JOINTS]
    designs = _core.lqi_design(cfg._rust, tuples, [float(tau[j]) for j in paper.JOINTS], period)
    sensor = cfg["timing"]["sensor_delay"]
    coupled = "lqi" in cfg and cfg["lqi"].get("coordination") == "task"
    out = {}
    for j, d in zip(paper.JOINTS, designs, strict=True):
        if coupled:
            out[j] = _summary(d["A_L"], d["B_L"], d["C_L"], period)
            continue
        plant = plant_model(models[j], tau[j], sensor, period)
        # the filter runs on its own model (with the disturbance estimate, if any), the regulator
        # on all of it
        gain = np.hstack([d["K_x"], d["K_d"]])
        ctl = (d["A_e"], d["B_e"], d["C_e"], gain, d["K_i"], d["M"])
        out[j] = _summary(*broken_loop(plant, ctl, period), period)
    return out


def lqg_loops(cfg: Config, design, models: dict, tau: dict, period: float) -> dict[str, dict]:
    """The loops of the paper's ``lqg-discrete`` (block-diagonal, so one loop per joint) on the
    identified plant with its delays."""
    d = design.discrete
    sensor = cfg["timing"]["sensor_delay"]
    out = {}
    for i, j in enumerate(paper.JOINTS):
        s = slice(2 * i, 2 * i + 2)
        ctl = (
            d["Ad"][s, s],
            d["Bd"][s, i : i + 1],
            design.C[i : i + 1, s],
            d["K"][i : i + 1, s],
            None,
            d["M"][s, i : i + 1],
        )
        plant = plant_model(models[j], tau[j], sensor, period)
        out[j] = _summary(*broken_loop(plant, ctl, period), period)
    return out


def public(loops: dict[str, dict]) -> dict[str, dict]:
    """The margins of ``loops`` as ``metrics.json`` records them (``None`` where undefined: no
    gain crossover below Nyquist)."""
    keys = ("gain_margin_db", "phase_margin_deg", "delay_margin_s", "gain_crossover_rad_s")
    return {j: {k: (None if np.isnan(v[k]) else v[k]) for k in keys} for j, v in loops.items()}
