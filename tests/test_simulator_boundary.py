"""A simulator at the boundary: its step count bounded, a long step stopped by a signal, and one
simulator shared by threads."""

from __future__ import annotations

import signal
import threading

import numpy as np
import pytest
from excavator import sim


class _Alarm(Exception):
    pass


@pytest.fixture
def analytic(paper):
    return sim.Simulator(paper.replace({"simulation": {"backend": "analytic"}}))


@pytest.mark.parametrize("n", [sim.MAX_STEPS + 1, 2**63, 2**64, 2**70])
def test_a_step_count_beyond_the_bound_names_it(analytic, n):
    with pytest.raises(ValueError, match=rf"n must be .*\[1, {sim.MAX_STEPS}\]"):
        analytic.step(n=n)
    assert analytic.t == 0.0


def test_the_binding_refuses_a_count_beyond_the_bound_too(analytic):
    # The compiled plant checks the same bound, whoever calls it.
    with pytest.raises(ValueError, match="n must be"):
        analytic._plant.step(None, sim.MAX_STEPS + 1)


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs POSIX interval timers")
def test_a_long_step_stops_at_a_signal(analytic):
    def handler(signum, frame):
        raise _Alarm

    previous = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(_Alarm):
            analytic.step(n=sim.MAX_STEPS)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    # Stopped between two chunks of steps, long before the end, and the plant still steps.
    steps = round(analytic.t / analytic.dt)
    assert 0 < steps < sim.MAX_STEPS
    assert steps % 4096 == 0
    analytic.step(n=3)
    assert round(analytic.t / analytic.dt) == steps + 3


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs POSIX interval timers")
def test_a_signal_handler_that_uses_the_stepping_simulator_gets_an_error(analytic):
    # The handler runs on the thread that holds the plant: waiting for it would never end.
    def handler(signum, frame):
        analytic.tip()

    previous = signal.signal(signal.SIGALRM, handler)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(RuntimeError, match="in a step on this thread"):
            analytic.step(n=sim.MAX_STEPS)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    # Once the step has returned, the same thread uses the simulator as before.
    assert analytic.tip().shape == (2,)
    analytic.step(n=2)


def test_chunked_steps_equal_single_steps(paper):
    # A long step runs in chunks between looks at the signals: the same states as step by step.
    cfg = paper.replace({"simulation": {"backend": "analytic"}})
    a, b = sim.Simulator(cfg, seed=3), sim.Simulator(cfg, seed=3)
    u = np.array(a.cylinder_lengths()) + [0.01, -0.005, 0.004]
    a.step(u, n=10_000)
    b.step(u, n=1)
    for _ in range(9_999):
        b.step(n=1)
    assert a.t == b.t
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)
    assert np.array_equal(a.pressures(), b.pressures())


def test_threads_sharing_a_simulator_take_turns(analytic):
    errors: list[BaseException] = []
    calls, steps = 20, 2_000

    def stepper():
        try:
            for _ in range(calls):
                analytic.step(n=steps)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    def reader():
        try:
            for _ in range(200):
                # Each call sees the plant between whole calls of the other threads.
                assert round(analytic.t / analytic.dt) % steps == 0
                analytic.tip()
                analytic.cylinder_lengths_of(analytic.q)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=f) for f in (stepper, stepper, reader)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert round(analytic.t / analytic.dt) == 2 * calls * steps
