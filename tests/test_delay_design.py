"""The delay-aware discrete design (lqg_core::delay, lqg_core::margins) against closed forms and
python-control/SciPy-built augmented models."""

from __future__ import annotations

import control
import numpy as np
import pytest
from excavator import lqg
from scipy import linalg

A = np.array([[0.0, 1.0], [-1e4, -200.0]])
B = np.array([[0.0], [1e4]])
C = np.array([[1.0, 0.0]])


def test_whole_sample_delays_match_python_controls_series_with_z_delays():
    dt = 0.01
    Ad, Bd, Cd, d, s = lqg.c2d_delayed(A, B, C, dt, 0.02, 0.01)
    assert (d, s) == (2, 1)
    plain = control.c2d(control.ss(A, B, C, 0), dt, method="zoh")
    # z^-3 = (2 + 1) samples of delay in series with the plain sampled plant
    delayed = plain * control.tf([1], [1, 0, 0, 0], dt)
    ours = control.ss(Ad, Bd, Cd, 0, dt)
    w = np.logspace(-1, np.log10(np.pi / dt) - 0.01, 50)
    np.testing.assert_allclose(
        ours(np.exp(1j * w * dt)), delayed(np.exp(1j * w * dt)), rtol=1e-9, atol=1e-12
    )


def test_fractional_input_delay_is_the_modified_z_transform():
    # First order dx/dt = -a x + a u(t - tau), tau = 0.5 dt: closed form of Astrom & Wittenmark.
    a, dt, tau = 3.0, 0.1, 0.05
    Ad, Bd, Cd, d, s = lqg.c2d_delayed([[-a]], [[a]], [[1.0]], dt, tau, 0.0)
    assert (d, s) == (1, 0)
    phi = np.exp(-a * dt)
    g1 = np.exp(-a * (dt - tau)) - phi  # the part of u[k-1] acting over the first tau
    g0 = 1.0 - np.exp(-a * (dt - tau))  # u[k] over the rest
    np.testing.assert_allclose(Ad, [[phi, g1], [0.0, 0.0]], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Bd, [[g0], [1.0]], rtol=1e-12)
    # Against a finely sampled simulation of the continuous delayed system.
    fine = 1000
    h = dt / fine
    u = np.array([0.0, 1.0, -0.5, 0.3, 0.0, 0.0])
    x = 0.0
    xs = [x]
    for k in range(len(u) - 1):
        for i in range(fine):
            t = k * dt + (i + 0.5) * h
            j = int(np.floor((t - tau) / dt + 1e-12))
            x += h * (-a * x + a * (u[j] if j >= 0 else 0.0))
        xs.append(x)
    xa = np.zeros(2)
    ours = [0.0]
    for k in range(len(u) - 1):
        xa = Ad @ xa + Bd[:, 0] * u[k]
        ours.append(xa[0])
    np.testing.assert_allclose(ours, xs, atol=2e-5)


def test_the_lqi_gain_solves_the_dare_of_the_augmented_model_built_with_scipy():
    dt, n_in, n_out = 0.01, 0.02, 0.01
    Ad, Bd, Cd, d, s = lqg.c2d_delayed(A, B, C, dt, n_in, n_out)
    Q = np.diag([1e5, 1.0])
    Qi, R = np.array([[1e5]]), np.array([[1.0]])
    W, V = np.diag([0.0, 1e-2]), np.array([[1e-6]])
    Kx, Ki, M, _ = lqg.dlqi_delayed(
        A, B, C, dt, Q, Qi, R, W, V, input_delay=n_in, output_delay=n_out
    )
    na = Ad.shape[0]
    # Integrator z+ = z - dt C_a x (SciPy's model, built by hand)
    Aa = np.block([[Ad, np.zeros((na, 1))], [-dt * Cd, np.eye(1)]])
    Ba = np.vstack([Bd, np.zeros((1, 1))])
    Qa = np.zeros((na + 1, na + 1))
    Qa[:2, :2] = Q
    Qa[-1, -1] = Qi[0, 0]
    X = linalg.solve_discrete_are(Aa, Ba, Qa, R)
    K = np.linalg.solve(R + Ba.T @ X @ Ba, Ba.T @ X @ Aa)
    np.testing.assert_allclose(np.hstack([Kx, Ki]), K, rtol=1e-7, atol=1e-9)
    # Filter gain from SciPy's DARE of the dual problem with Van Loan's Wd on the plant states.
    Wd = lqg.c2d_noise(A, W, dt)
    G = np.zeros((na, 2))
    G[:2, :2] = np.eye(2)
    P = linalg.solve_discrete_are(Ad.T, Cd.T, G @ Wd @ G.T, V)
    Mref = P @ Cd.T @ np.linalg.inv(Cd @ P @ Cd.T + V)
    np.testing.assert_allclose(M, Mref, rtol=1e-6, atol=1e-10)


def test_the_disturbance_filter_solves_the_dare_of_the_extended_model_built_with_scipy():
    # The filter with an input-equivalent disturbance d: the augmented model extended by hand with
    # d entering the plant states through the undelayed ZOH Gamma, d a random walk of variance
    # Wd dt per sample; the regulator does not depend on it.
    dt, n_in, n_out = 0.01, 0.013, 0.01
    Ad, Bd, Cd, d, s = lqg.c2d_delayed(A, B, C, dt, n_in, n_out)
    Q, Qi, R = np.diag([1e5, 1.0]), np.array([[1e5]]), np.array([[1.0]])
    W, V, Wd = np.diag([0.0, 1e-2]), np.array([[1e-6]]), np.array([[1e-3]])
    args = (A, B, C, dt, Q, Qi, R, W, V)
    Kx, Ki, M, _ = lqg.dlqi_delayed(*args, input_delay=n_in, output_delay=n_out, Wd=Wd)
    Kx0, Ki0, M0, _ = lqg.dlqi_delayed(*args, input_delay=n_in, output_delay=n_out)
    np.testing.assert_array_equal(Kx, Kx0)
    np.testing.assert_array_equal(Ki, Ki0)
    na = Ad.shape[0]
    _, Gamma = lqg.c2d(A, B, dt)
    Ae = np.zeros((na + 1, na + 1))
    Ae[:na, :na] = Ad
    Ae[:2, na:] = Gamma
    Ae[na, na] = 1.0
    Ce = np.hstack([Cd, np.zeros((1, 1))])
    Wn = linalg.block_diag(lqg.c2d_noise(A, W, dt), Wd * dt)
    G = np.zeros((na + 1, 3))
    G[:2, :2] = np.eye(2)
    G[na, 2] = 1.0
    P = linalg.solve_discrete_are(Ae.T, Ce.T, G @ Wn @ G.T, V)
    Mref = P @ Ce.T @ np.linalg.inv(Ce @ P @ Ce.T + V)
    assert M.shape == (na + 1, 1) and M0.shape == (na, 1)
    np.testing.assert_allclose(M, Mref, rtol=1e-6, atol=1e-10)


def test_the_loop_with_a_disturbance_estimate_is_the_controller_built_by_hand():
    # u = -[Kx, 1] x[k|k] - Ki z on the extended filter, in series with the plant (python-control),
    # against the loop the design returns, on the unit circle.
    dt = 0.01
    Q, Qi, R = np.diag([1e5, 1.0]), np.array([[1e5]]), np.array([[1.0]])
    W, V, Wd = np.diag([0.0, 1e-2]), np.array([[1e-6]]), np.array([[1e-3]])
    Kx, Ki, M, (AL, BL, CL) = lqg.dlqi_delayed(
        A, B, C, dt, Q, Qi, R, W, V, input_delay=0.02, output_delay=0.01, Wd=Wd
    )
    Ad, Bd, Cd, _, _ = lqg.c2d_delayed(A, B, C, dt, 0.02, 0.01)
    na = Ad.shape[0]
    _, Gamma = lqg.c2d(A, B, dt)
    Ae = np.block([[Ad, np.vstack([Gamma, np.zeros((na - 2, 1))])], [np.zeros((1, na)), 1.0]])
    Be = np.vstack([Bd, [[0.0]]])
    Ce = np.hstack([Cd, [[0.0]]])
    K = np.hstack([Kx, [[1.0]]])
    imc = np.eye(na + 1) - M @ Ce
    # Controller from y to u, states [x_prior; z].
    Ac = np.block([[Ae @ imc - Be @ K @ imc, -Be @ Ki], [np.zeros((1, na + 1)), np.eye(1)]])
    Bc = np.vstack([Ae @ M - Be @ K @ M, -dt * np.eye(1)])
    Cc = np.hstack([-K @ imc, -Ki])
    Dc = -K @ M
    ctrl = control.ss(Ac, Bc, Cc, Dc, dt)
    plant = control.ss(Ad, Bd, Cd, 0, dt)
    ref = -ctrl * plant
    ours = control.ss(AL, BL, CL, 0, dt)
    z = np.exp(1j * np.logspace(-1, np.log10(np.pi / dt) - 0.01, 60) * dt)
    np.testing.assert_allclose(ours(z), ref(z), rtol=1e-8, atol=1e-12)


def _loop_and_reference():
    dt = 0.01
    Kx, Ki, M, (AL, BL, CL) = lqg.dlqi_delayed(
        A,
        B,
        C,
        dt,
        np.diag([1e5, 1.0]),
        [[1e5]],
        [[1.0]],
        np.diag([0.0, 1e-2]),
        [[1e-6]],
        input_delay=0.02,
        output_delay=0.01,
    )
    return dt, AL, BL, CL


def test_margins_match_python_controls_stability_margins_on_the_same_discrete_loop():
    dt, AL, BL, CL = _loop_and_reference()
    ours = lqg.loop_margins(AL, BL, CL, dt)
    # python-control's own frequency response of the discrete loop (its polynomial method is
    # ill-conditioned on an 11-state loop spanning six decades), on a dense grid to Nyquist.
    w = np.logspace(-3, np.log10(np.pi / dt) - 1e-6, 20000)
    frd = control.frd(control.ss(AL, BL, CL, 0, dt), w)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(frd)
    assert ours["phase_margin_deg"] == pytest.approx(pm, rel=1e-4)
    assert ours["gain_crossover"] == pytest.approx(wgc, rel=1e-4)
    assert ours["gain_margin"] == pytest.approx(gm, rel=1e-4)
    assert ours["phase_crossover"] == pytest.approx(wpc, rel=1e-4)
    assert ours["delay_margin"] == pytest.approx(np.radians(pm) / wgc, rel=1e-4)


def test_the_delay_margin_is_the_delay_that_destabilises_the_loop():
    dt, AL, BL, CL = _loop_and_reference()
    dm = lqg.loop_margins(AL, BL, CL, dt)["delay_margin"]
    k = int(np.floor(dm / dt))

    # Extra whole-sample delays in the loop: stable below the margin, unstable above it.
    def radius(samples):
        sys = control.ss(AL, BL, CL, 0, dt) * control.tf([1], [1] + [0] * samples, dt)
        closed = control.feedback(sys, 1)
        return np.max(np.abs(np.linalg.eigvals(closed.A)))

    assert radius(k) < 1.0
    assert radius(k + 1) > 1.0


def test_margins_of_a_closed_form_loop():
    # L(z) = g / (z - 1): the integrator loop; |L| = 1 at 2 sin(w dt / 2) = g.
    g, dt = 0.5, 0.01
    m = lqg.loop_margins([[1.0]], [[1.0]], [[g]], dt)
    w = 2 * np.arcsin(g / 2) / dt
    assert m["gain_crossover"] == pytest.approx(w, rel=1e-8)
    # phase of 1/(e^{jwT} - 1) is -(pi/2 + wT/2)
    assert m["phase_margin_deg"] == pytest.approx(np.degrees(np.pi / 2 - w * dt / 2), rel=1e-8)
    assert m["delay_margin"] == pytest.approx(np.radians(m["phase_margin_deg"]) / w, rel=1e-12)
