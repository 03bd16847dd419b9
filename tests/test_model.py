"""Kinematic bicycle with sensor offset: exact step vs a fine ODE solution, conversions."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sumo_pf.core.model import move_along_axis, rates, step_exact, wrap_angle


@pytest.mark.parametrize("gamma", [0.0, 1e-9, 0.05, -0.3, 0.5])
@pytest.mark.parametrize("d", [0.0, 2.0, -1.0, 4.0])
def test_exact_step_matches_fine_ode(gamma, d):
    l, V, dt = 2.57, 20.0, 0.7
    x0 = np.array([3.0, -1.0, 2.9])
    sol = solve_ivp(lambda t, z: rates(t, z, gamma, V, l, d), (0, dt), x0, rtol=1e-12, atol=1e-12)
    x, y, psi = step_exact(x0[0], x0[1], x0[2], gamma, V * dt, l, d)
    assert abs(x - sol.y[0, -1]) < 1e-8 and abs(y - sol.y[1, -1]) < 1e-8
    assert abs(wrap_angle(psi - sol.y[2, -1])) < 1e-10


def test_exact_step_vectorised_and_full_circle_closes():
    l, d = 2.57, 2.0
    gamma = np.array([0.2, -0.2])
    radius = l / np.tan(0.2)
    circumference = 2 * np.pi * radius
    x, y, psi = np.zeros(2), np.zeros(2), np.zeros(2)
    for _ in range(10):
        x, y, psi = step_exact(x, y, psi, gamma, circumference / 10, l, d)
    assert np.allclose([x, y], 0.0, atol=1e-9)
    assert np.allclose(wrap_angle(psi), 0.0, atol=1e-12)


def test_sensor_point_radius_on_steady_turn():
    # A sits on a circle of radius sqrt(R^2 + d^2) about the turn centre.
    l, d, gamma = 2.57, 2.0, 0.3
    R = l / np.tan(gamma)
    pts = [step_exact(0.0, 0.0, 0.0, gamma, s, l, d) for s in np.linspace(0.1, 30, 25)]
    xr0, yr0 = move_along_axis(0.0, 0.0, 0.0, -d)
    cx, cy = xr0, yr0 + R
    r = [np.hypot(px - cx, py - cy) for px, py, _ in pts]
    assert np.allclose(r, np.hypot(R, d), atol=1e-9)


def test_axis_conversions_round_trip():
    x, y = move_along_axis(1.0, 2.0, 0.7, 3.47)
    xb, yb = move_along_axis(x, y, 0.7, -3.47)
    assert np.allclose([xb, yb], [1.0, 2.0])


def test_wrap_angle_range():
    a = wrap_angle(np.array([np.pi, -np.pi, 3 * np.pi, 0.1, -7.0]))
    assert np.all(a >= -np.pi) and np.all(a < np.pi)
    assert np.isclose(a[0], -np.pi)


def test_wrap_angle_just_below_minus_pi_stays_in_range():
    # (a + pi) mod 2pi rounds to 2pi here; the documented range [-pi, pi) still holds.
    for a in (-np.pi - 4e-16, -np.pi - 1e-15, -3 * np.pi - 1e-15, np.pi - 1e-16):
        w = float(wrap_angle(a))
        assert -np.pi <= w < np.pi, a
        assert np.sin(w) == pytest.approx(np.sin(a), abs=1e-14) and np.cos(w) == pytest.approx(np.cos(a))
    w = wrap_angle(np.array([-np.pi - 4e-16, np.pi, 2 * np.pi]))
    np.testing.assert_array_equal(w, [-np.pi, -np.pi, 0.0])


def test_conventions_wrap_is_the_model_wrap():
    from sumo_pf.sumo import conventions

    assert conventions.wrap_pi is wrap_angle
