"""Plants: the single-track model against its closed-form steady state and the
kinematic limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.dynamics import KinematicPlant, SingleTrackPlant, steady_state_cornering
from sumo_pf.core.params import SingleTrack, Vehicle

V = Vehicle()
P = SingleTrack()


def _closed_form(u, gamma):
    """Steady cornering of the linear single-track model from the force and moment
    balance: r = u tan(gamma)/(l + K u^2), K = (m/l)(b/Cf - a/Cr); beta from the rear
    slip angle."""
    a = P.cog_to_front
    b = V.l - a
    m, cf, cr = P.mass, P.cornering_front, P.cornering_rear
    K = m / V.l * (b / cf - a / cr)
    r = u * math.tan(gamma) / (V.l + K * u * u)
    vy = b * r - m * u * u * r * a / (V.l * cr)
    return r, vy / u


def _drive(plant, u, gamma, seconds, dt=0.01):
    st = plant.reset(1, 0.0, 0.0, 0.0)
    for k in range(int(round(seconds / dt))):
        _, st = plant.step(st, gamma, k * dt, dt, u)
    return st


@pytest.mark.parametrize("u", [5.0, 20.0, 30.0])
def test_steady_state_cornering_equals_the_single_track_closed_form(u):
    gamma = 0.02
    r_cf, beta_cf = _closed_form(u, gamma)
    st = _drive(SingleTrackPlant(V, P), u, gamma, 8.0)
    assert st.r[0] == pytest.approx(r_cf, rel=1e-9)
    assert st.vy[0] / u == pytest.approx(beta_cf, rel=1e-8)
    assert steady_state_cornering(P, V, u, gamma) == pytest.approx((r_cf, beta_cf), rel=1e-12)
    # this car understeers: less yaw rate than the kinematic model at speed
    assert r_cf < u * math.tan(gamma) / V.l


def test_the_circle_driven_has_the_steady_state_radius():
    u, gamma, dt = 20.0, 0.03, 0.01
    plant = SingleTrackPlant(V, P)
    st = _drive(plant, u, gamma, 5.0, dt)  # settle
    xs, ys = [], []
    for k in range(400):
        _, st = plant.step(st, gamma, k * dt, dt, u)
        xs.append(st.x[0])
        ys.append(st.y[0])
    r, beta = _closed_form(u, gamma)
    # A moves on a circle about the turn centre O; in the body frame at G,
    # O = (-v_y/r, u/r) and A = (d - b, 0).
    b = V.l - P.cog_to_front
    radius = math.hypot(V.d - b + u * beta / r, u / r)
    x, y = np.array(xs), np.array(ys)
    A = np.c_[2 * x, 2 * y, np.ones_like(x)]
    cx, cy, c = np.linalg.lstsq(A, x**2 + y**2, rcond=None)[0]
    assert math.sqrt(c + cx**2 + cy**2) == pytest.approx(radius, rel=1e-6)


def test_steady_state_tends_to_the_kinematic_one_as_speed_goes_to_zero():
    # r and beta differ from the kinematic r = u tan(gamma)/l, beta = b tan(gamma)/l by
    # terms of order u^2 (understeer and rear slip): the difference / u^2 is constant.
    gamma = 0.2
    b = V.l - P.cog_to_front
    rel = []
    for u in (2.0, 1.0, 0.5, 0.25):
        r, beta = steady_state_cornering(P, V, u, gamma)
        rel.append((r / (u * math.tan(gamma) / V.l) - 1, beta / (b * math.tan(gamma) / V.l) - 1))
    rel = np.array(rel)
    scaled = rel / np.array([2.0, 1.0, 0.5, 0.25])[:, None] ** 2
    np.testing.assert_allclose(scaled, np.broadcast_to(scaled[-1], scaled.shape), rtol=5e-3)
    assert np.abs(rel[-1]).max() < 1e-3


@pytest.mark.parametrize("u", [1.0, 0.3, 0.05])
def test_plant_motion_tends_to_the_kinematic_model_as_speed_goes_to_zero(u):
    gamma = 0.2
    dyn = _drive(SingleTrackPlant(V, P), u, gamma, 3.0)
    kin = _drive(KinematicPlant(V), u, gamma, 3.0)
    dist = 3.0 * u
    # understeer shortens the turn by ~K u^2/l: the end points differ by O(u^2) * dist
    assert math.hypot(dyn.x[0] - kin.x[0], dyn.y[0] - kin.y[0]) < 0.02 * dist * u**2 + 1e-12


def test_take_keeps_the_remaining_egos_exactly():
    plant = SingleTrackPlant(V, P)
    st2 = plant.reset(2, [0.0, 5.0], [0.0, 1.0], [0.0, 0.3])
    st1 = plant.reset(1, 5.0, 1.0, 0.3)
    for k in range(30):
        if k == 10:
            st2 = st2.take(np.array([1]))
        g = 0.01 * math.sin(k / 5)
        _, st2 = plant.step(st2, np.full(st2.x.shape, g), k * 0.01, 0.01, np.full(st2.x.shape, 15.0))
        _, st1 = plant.step(st1, g, k * 0.01, 0.01, 15.0)
    np.testing.assert_allclose(st2.x[-1], st1.x[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(st2.psi[-1], st1.psi[0], rtol=0, atol=1e-12)
