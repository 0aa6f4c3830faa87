"""The numbers the paper publishes (Table 1, sections 4 and 5), kept apart from the code.

Source: *Linear Quadratic Gaussian Control for Robotic Excavator*, Table 1 (identified joint
models ``1/(m s^2 + b s + c)``), section 4.2 (weights Q, R and the printed gain K), section 4.3
(noise covariances W, V and the printed gain L) and section 5 (results).
"""

from __future__ import annotations

JOINTS = ("boom", "stick", "bucket")

# Table 1 (the identified joint models) and the design weights Q, R, W, V of sections 4.2-4.3
# are data of the `paper` preset (`[paper.table1]`, `[paper.design]` in presets/paper.toml), read
# from there by excavator.design.design(); only what the paper prints as results stays here.

#: The printed gains. K is block diagonal: one (position, velocity) pair per joint.
K_PRINTED = {"boom": (386.30, 7.06), "stick": (386.30, 7.06), "bucket": (446.21, 4.46)}
#: L is block diagonal: the (position, velocity) column entries per joint. The boom's first
#: entry is printed 0.0651; the exact solution of the paper's own equation is 0.0642.
L_PRINTED = {"boom": (0.0651, -2.4979), "stick": (0.0626, -2.4980), "bucket": (0.0625, -2.4980)}

#: Section 5 and the conclusion.
RESULTS = {
    "fit_percent": 99.0,
    "levelling_error_m": {"x_max_abs": 0.04, "z_max_abs": 0.015},
    "pid_ideal_levelling_error_m": {"x_max_abs": 0.01, "z_max_abs": 0.001},
}
