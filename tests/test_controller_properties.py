"""Property tests: every controller is finite and within gamma_max for any finite state."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sumo_pf.core.controllers import CONTROLLER_NAMES, Observation, gamma_sat, make_controller
from sumo_pf.core.params import Gains, Limits, Vehicle
from sumo_pf.core.path import Path

PATH = Path.varying_curvature()
fin = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(
    name=st.sampled_from(CONTROLLER_NAMES),
    e=st.floats(-1e4, 1e4, **fin),
    theta=st.floats(-math.pi, math.pi, **fin),
    kappa=st.floats(-5.0, 5.0, **fin),
    v=st.floats(0.0, 80.0, **fin),
    s=st.floats(0.0, 1400.0, **fin),
    d=st.floats(-3.0, 6.0, **fin),
    k1=st.floats(-10, 10, **fin).filter(lambda k: abs(k) > 1e-3),
    k2=st.floats(-5, 5, **fin),
)
def test_gamma_finite_and_bounded(name, e, theta, kappa, v, s, d, k1, k2):
    veh = Vehicle(d=d)
    ctrl = make_controller(name, Gains(k1, k2), Limits())
    p = PATH.evaluate(np.array([s]))
    x = p.x - e * np.sin(p.psi)
    y = p.y + e * np.cos(p.psi)
    obs = Observation(x=x, y=y, psi=p.psi + theta, v=np.array([v]), s=np.array([s]), e=np.array([e]),
                      theta=np.array([theta]), kappa=np.array([kappa]), path=PATH)
    st_ = ctrl.steer(obs, veh)
    for part in (st_.gamma, st_.gamma_ff, st_.gamma_fb, st_.theta0):
        assert np.all(np.isfinite(part))
    assert np.all(np.abs(st_.gamma) <= veh.gamma_max + 1e-12)
    if name in ("offset", "rear-axle"):
        assert np.all(np.abs(st_.gamma_fb) <= gamma_sat(v, veh, Limits()) + 1e-12)


@settings(max_examples=60, deadline=None)
@given(e=st.floats(-50, 50, **fin), theta=st.floats(-3, 3, **fin), kappa=st.floats(-0.2, 0.2, **fin))
def test_offset_controller_is_odd(e, theta, kappa):
    # Mirror symmetry: (e, theta, kappa) -> (-e, -theta, -kappa) flips gamma.
    ctrl = make_controller("offset")
    veh = Vehicle()

    def g(e_, th_, k_):
        z = np.zeros(1)
        return ctrl.steer(Observation(z, z, z, np.array([20.0]), z, np.array([e_]), np.array([th_]),
                                      np.array([k_])), veh).gamma[0]

    assert g(e, theta, kappa) == -g(-e, -theta, -kappa) or abs(g(e, theta, kappa) + g(-e, -theta, -kappa)) < 1e-12
