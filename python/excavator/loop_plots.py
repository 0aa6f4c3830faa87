"""Figure 7: each joint's loop broken at the plant input (:mod:`excavator.loops`) as a Bode
diagram, with the gain and phase crossovers and the margins marked."""

from __future__ import annotations

import numpy as np


def _response(AL, BL, CL, dt, w):
    n = AL.shape[0]
    z = np.exp(1j * w * dt)
    return np.array([(CL @ np.linalg.solve(zk * np.eye(n) - AL, BL))[0, 0] for zk in z])


def loops_figure(loops: dict[str, dict], subtitle: str = ""):
    """Bode magnitude and phase of every joint's loop ``L(e^{j w T})`` up to Nyquist."""
    import matplotlib.pyplot as plt

    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for joint, d in loops.items():
        AL, BL, CL = d["loop"]
        dt = d["dt"]
        w = np.logspace(-2, np.log10(np.pi / dt) - 1e-4, 800)
        L = _response(AL, BL, CL, dt, w)
        (line,) = ax_m.semilogx(w, 20 * np.log10(np.abs(L)), label=joint)
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(L))), color=line.get_color())
        wc = d["gain_crossover_rad_s"]
        if np.isfinite(wc):
            ax_m.plot([wc], [0.0], "o", color=line.get_color())
            label = (
                f"{joint}: GM {d['gain_margin_db']:.1f} dB, PM {d['phase_margin_deg']:.0f} deg, "
                f"DM {1000 * d['delay_margin_s']:.0f} ms"
            )
        else:
            label = f"{joint}: GM {d['gain_margin_db']:.1f} dB, no gain crossover"
        ax_p.plot([], [], color=line.get_color(), label=label)
    ax_m.axhline(0.0, color="0.5", lw=0.8)
    ax_p.axhline(-180.0, color="0.5", lw=0.8)
    ax_m.set_ylabel("|L| (dB)")
    ax_p.set_ylabel("phase of L (deg)")
    ax_p.set_xlabel("frequency (rad/s), up to Nyquist")
    ax_m.legend(loc="upper right")
    ax_p.legend(loc="lower left", fontsize=8)
    ax_m.set_title(
        "Fig. 7: each joint's loop broken at the plant input"
        + (f"\n{subtitle}" if subtitle else ""),
        fontsize=10,
    )
    fig.tight_layout()
    return fig
