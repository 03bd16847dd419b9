"""The rear-axle law fed measurements transformed from A to R keeps R, not A, on the path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.controllers import make_controller, rear_axle_from_sensor
from sumo_pf.core.params import Vehicle
from sumo_pf.core.path import Path
from sumo_pf.core.simulate import InitialState, simulate_sampled

V = Vehicle()


@pytest.mark.parametrize("rho, e_r, th", [(200.0, 0.0, 0.0), (200.0, 0.5, 0.03), (-50.0, -1.2, -0.1),
                                           (1e9, 0.3, 0.05)])
def test_transform_recovers_the_rear_axle_deviation_and_yaw_error(rho, e_r, th):
    path = Path.circle(abs(rho), 400.0) if rho < 1e8 else Path.straight(400.0)
    if rho < 0:  # a right-hand circle: the left one mirrored in y
        path = Path(path.s, path.x, -path.y, -path.psi, -path.kappa, -path.dkappa)
    p = path.evaluate(np.array([100.0]))
    psi = p.psi[0] + th
    xr = p.x[0] - e_r * math.sin(p.psi[0])
    yr = p.y[0] + e_r * math.cos(p.psi[0])
    xa, ya = xr + V.d * math.cos(psi), yr + V.d * math.sin(psi)
    pa = path.project(np.array([xa]), np.array([ya]), s_guess=np.array([102.0]))
    got_e, got_th = rear_axle_from_sensor(pa.e, psi - pa.psi, pa.kappa, V.d)
    pr = path.project(np.array([xr]), np.array([yr]), s_guess=np.array([100.0]))
    assert got_e[0] == pytest.approx(pr.e[0], abs=1e-9)
    assert got_th[0] == pytest.approx(psi - pr.psi[0], abs=1e-9)


def test_closed_loop_puts_R_on_the_circle_and_A_outside_it():
    rho = 100.0
    path = Path.circle(rho, 20.0 * 40 + 100)
    res = simulate_sampled(path, make_controller("rear-axle-transformed"), V, 20.0,
                           InitialState(0.0, -1.0, 0.0), 40.0, 0.01)
    # A on the tangent d ahead of R on the circle: radius sqrt(rho^2 + d^2)
    assert res["e"][-1, 0] == pytest.approx(-(math.hypot(rho, V.d) - rho), rel=1e-4)
    # feedback has died out: the steering is the rear-axle feedforward atan(l kappa)
    assert res["gamma"][-1, 0] == pytest.approx(math.atan(V.l / rho), rel=1e-6)
