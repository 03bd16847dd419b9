"""Steering actuator: exact dead time, first-order lag, rate and angle limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.actuation import SteeringActuator, lag_segment
from sumo_pf.core.params import Actuator, ParameterError, Vehicle

V = Vehicle()


def _run(act, commands, dt, t0=0.0):
    st = act.reset(commands.shape[1])
    means, ends = [], []
    for k, u in enumerate(commands):
        g, st = act.step(st, u, t0 + k * dt, dt)
        means.append(g)
        ends.append(st.gamma)
    return np.array(means), np.array(ends)


def _held_mean(times, values, a, b):
    """Exact mean over [a, b] of the zero-order-hold signal values[i] from times[i]."""
    grid = np.linspace(a, b, 20001)
    idx = np.searchsorted(times, grid, side="right") - 1
    sig = np.where(idx >= 0, values[np.clip(idx, 0, None)], 0.0)
    return np.trapezoid(sig, grid) / (b - a)


@pytest.mark.parametrize("delay, dt", [(0.0123, 0.01), (0.003, 0.01), (0.237, 0.02), (0.05, 0.01)])
def test_pure_delay_shifts_the_applied_steering_by_exactly_the_delay(delay, dt):
    # A command sequence of random held values; the applied mean over each step must be
    # the mean of the command signal shifted by the delay (delays shorter, longer and
    # not multiples of the step included).
    rng = np.random.default_rng(1)
    n = 60
    u = rng.uniform(-0.3, 0.3, n)
    means, _ = _run(SteeringActuator(Actuator(steer_delay=delay), V), u[:, None], dt)
    times = np.arange(n) * dt
    for k in range(n):
        a, b = k * dt - delay, (k + 1) * dt - delay
        want = _held_mean(times, u, a, b)
        assert means[k, 0] == pytest.approx(want, abs=2e-4 * 0.3)


def test_delay_of_a_step_command_lands_at_the_delay():
    dt, delay = 0.01, 0.0123
    u = np.r_[0.0, np.full(9, 0.1)][:, None]
    means, ends = _run(SteeringActuator(Actuator(steer_delay=delay), V), u, dt)
    # The command starts at t = 0.01 and reaches the wheels at 0.0223: 77 % of the step
    # [0.02, 0.03) sees it.
    np.testing.assert_allclose(means[:4, 0], [0.0, 0.0, 0.077, 0.1], atol=1e-12)


@pytest.mark.parametrize("tau, dt", [(0.1, 0.01), (0.3, 0.007)])
def test_lag_step_response_reaches_63_percent_at_tau(tau, dt):
    n = int(round(3 * tau / dt))
    _, ends = _run(SteeringActuator(Actuator(steer_tau=tau), V), np.full((n, 1), 0.2), dt)
    t_end = (np.arange(n) + 1) * dt
    np.testing.assert_allclose(ends[:, 0], 0.2 * (1 - np.exp(-t_end / tau)), rtol=1e-12)
    assert np.interp(tau, t_end, ends[:, 0]) / 0.2 == pytest.approx(1 - math.exp(-1), abs=2e-3)


@pytest.mark.parametrize("tau", [0.0, 0.1])
def test_rate_limit_is_never_exceeded(tau):
    rate = math.radians(40.0)
    dt = 0.01
    rng = np.random.default_rng(2)
    u = rng.choice([-0.4, 0.4, 0.0], size=(400, 3))
    act = SteeringActuator(Actuator(steer_tau=tau, steer_rate_max=rate, steer_delay=0.013), V)
    means, ends = _run(act, u, dt)
    ends = np.vstack([np.zeros((1, 3)), ends])
    assert np.abs(np.diff(ends, axis=0)).max() <= rate * dt * (1 + 1e-12)
    assert np.abs(np.diff(means, axis=0)).max() <= rate * dt * (1 + 1e-12)
    # and it is active: the steps saturate at the limit
    assert np.abs(np.diff(ends, axis=0)).max() >= rate * dt * (1 - 1e-9)


def test_rate_limited_lag_segment_closed_form():
    # ramp at the limit until |u - y| = rate * tau, then the exponential
    tau, rate, u = 0.1, 1.0, 0.5
    t1 = (u - rate * tau) / rate
    y, integral = lag_segment(np.array([0.0]), np.array([u]), t1 + tau, tau, rate)
    assert y[0] == pytest.approx(u - rate * tau * math.exp(-1), rel=1e-12)
    want = 0.5 * rate * t1**2 + u * tau - rate * tau * tau * (1 - math.exp(-1))
    assert integral[0] == pytest.approx(want, rel=1e-12)


def test_angle_limit_and_ideal_passthrough():
    act = SteeringActuator(Actuator(), V)
    g, _ = act.step(act.reset(2), np.array([0.1, 2.0]), 0.0, 0.01)
    np.testing.assert_array_equal(g, [0.1, V.gamma_max])


def test_bad_parameters_are_one_line_errors():
    with pytest.raises(ParameterError, match="steer_delay"):
        Actuator(steer_delay=-0.1)
    with pytest.raises(ParameterError, match="steer_rate_max"):
        Actuator(steer_rate_max=0.0)


def test_take_keeps_the_remaining_egos_exactly():
    # egos leaving mid-run: the others continue as if alone
    act = SteeringActuator(Actuator(steer_delay=0.037, steer_tau=0.05), V)
    rng = np.random.default_rng(4)
    u = rng.uniform(-0.2, 0.2, (50, 3))
    st3, st1 = act.reset(3), act.reset(1)
    for k in range(50):
        if k == 20:
            st3 = st3.take(np.array([2]))
        g3, st3 = act.step(st3, u[k, 2:] if k >= 20 else u[k], k * 0.01, 0.01)
        g1, st1 = act.step(st1, u[k, 2:], k * 0.01, 0.01)
        np.testing.assert_array_equal(g3[-1:], g1)
