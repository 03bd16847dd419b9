"""Analysis against numerical linearisation and numerical maxima."""

import math

import numpy as np
import pytest

from sumo_pf.core.controllers import feedforward, gamma_sat, theta0_desired, wrapper
from sumo_pf.core.params import Gains, Limits, Vehicle
from sumo_pf.core.stability import (
    amplification,
    amplification_peak,
    check_gains,
    eigenvalues,
    k1_recommended,
    linear_model,
    prop1_conditions,
    prop1_k2_bound,
    routh_hurwitz,
)

VEH = Vehicle()
V = 20.0
GAINS = [Gains(-0.8, 0.02), Gains(0.8, -2.0), Gains(-1.285, 0.02), Gains(-3.0, 0.3)]


def _closed_loop(gains, k0, vehicle=VEH):
    th0 = theta0_desired(k0, vehicle)
    ff = feedforward(k0, vehicle)
    gs = gamma_sat(V, vehicle, Limits())
    l, d = vehicle.l, vehicle.d

    def f(z):
        e, th = z  # th is theta_hat = theta - theta0
        tg = np.tan(ff + wrapper(gains.k1 * (th + np.arctan(gains.k2 * e)), gs))
        return np.array([
            V * (np.sin(th + th0) + d / l * tg * np.cos(th + th0)),
            V / l * tg - V * k0 / (1 - e * k0) * (np.cos(th + th0) - d / l * tg * np.sin(th + th0)),
        ])
    return f


@pytest.mark.parametrize("gains", GAINS)
@pytest.mark.parametrize("frac", [0.0, 0.025, 0.5, 0.99])
def test_linear_model_matches_numerical_linearisation(gains, frac):
    k0 = frac * VEH.kappa_bar
    f = _closed_loop(gains, k0)
    assert np.allclose(f(np.zeros(2)), 0.0, atol=1e-12)  # eq. equil_D is an equilibrium
    h = 1e-6
    J = np.column_stack([(f(h * np.eye(2)[i]) - f(-h * np.eye(2)[i])) / (2 * h) for i in range(2)])
    A, B, C = linear_model(gains, k0, VEH, V)
    assert np.allclose(J, A, rtol=1e-6, atol=1e-6)
    ev = np.sort_complex(eigenvalues(gains, k0, VEH, V))
    assert np.allclose(ev, np.sort_complex(np.linalg.eigvals(J)), atol=1e-5)
    assert all(routh_hurwitz(gains, k0, VEH).values()) == bool(np.all(ev.real < 0))


def test_routh_hurwitz_equals_eigenvalue_sign_on_a_grid():
    for k1 in np.linspace(-4, 4, 17):
        for k2 in np.linspace(-1.5, 1.5, 13):
            if k1 == 0:
                continue
            g = Gains(k1, k2)
            for k0 in (0.0, 0.1, 0.2):
                ev = eigenvalues(g, k0, VEH, V)
                if np.min(np.abs(ev.real)) < 1e-9:
                    continue  # on the boundary
                assert all(routh_hurwitz(g, k0, VEH).values()) == bool(np.all(ev.real < 0))


@pytest.mark.parametrize("gains", [Gains(-0.8, 0.02), Gains(0.8, -2.0), Gains(-3.0, 0.3)])
@pytest.mark.parametrize("k0", [0.0, 0.1])
def test_m_max_is_peak_of_m_and_of_state_space_response(gains, k0):
    w = np.logspace(-3, 3, 200001)
    M = amplification(w, gains, k0, VEH, V)
    m_max, w_m = amplification_peak(gains, k0, VEH, V)
    i = int(np.argmax(M))
    assert math.isclose(M[i], m_max, rel_tol=1e-6)
    assert math.isclose(w[i], w_m, rel_tol=1e-3)
    # G(s) = C (sI - A)^-1 B s straight from the state-space model.
    A, B, C = linear_model(gains, k0, VEH, V)
    for wk in (0.05, w_m, 3.0):
        G = (C @ np.linalg.solve(1j * wk * np.eye(2) - A, B))[0, 0] * 1j * wk
        assert math.isclose(abs(G), amplification(wk, gains, k0, VEH, V), rel_tol=1e-9)


def test_claim2_gain_cancels_amplification_on_straight():
    g = Gains(k1_recommended(VEH), 0.02)
    assert math.isclose(g.k1, -VEH.l / VEH.d)
    assert amplification_peak(g, 0.0, VEH, V)[0] < 1e-12
    assert amplification_peak(Gains(-0.8, 0.02), 0.0, VEH, V)[0] > 0.1


def test_claim1_bounds():
    t = math.tan(VEH.gamma_max)
    # Steering at gamma_max puts A on a circle of curvature kappa_bar.
    R = VEH.l / t
    assert math.isclose(VEH.kappa_bar, 1 / math.hypot(R, VEH.d))
    assert math.isclose(feedforward(VEH.kappa_bar, VEH), VEH.gamma_max, rel_tol=1e-12)
    assert 0 < VEH.lambda1_bar <= 1


@pytest.mark.parametrize("veh", [VEH, Vehicle(d=-1.0), Vehicle(l=3.2, d=4.0, gamma_max=math.radians(35))])
def test_path_curvature_bound_keeps_a_steering_reserve(veh):
    """kappa_limit_for (core.params): the curvature A follows at 90 % of gamma_max, so the
    feedforward there is exactly 0.9 gamma_max; at the full angle it is kappa_bar."""
    from sumo_pf.core.params import kappa_limit_for

    k = kappa_limit_for(veh)
    assert math.isclose(feedforward(k, veh), 0.9 * veh.gamma_max, rel_tol=1e-12)
    assert math.isclose(kappa_limit_for(veh, 1.0), veh.kappa_bar, rel_tol=1e-12)
    assert k < veh.kappa_bar


def test_prop1_conditions_are_sufficient():
    # Whatever satisfies Proposition 1 is Routh-Hurwitz stable over all drivable curvature.
    for k1 in (-3.0, -1.0, -0.2, 0.3, 2.0):
        for k2 in (-3.0, -0.6, -0.1, 0.1, 0.2, 1.0):
            g = Gains(k1, k2)
            if any(prop1_conditions(g, VEH).values()):
                for k0 in np.linspace(0, VEH.kappa_bar, 30):
                    assert all(routh_hurwitz(g, k0, VEH).values())
    assert math.isclose(prop1_k2_bound(VEH), 2 / 2.57 * (1 / 3) / math.sqrt(2.57**2 + 4 / 3))


def test_gain_check_warns_and_suggests_stable_gains():
    rep = check_gains(Gains(-0.8, -0.6), VEH)
    assert not rep.stable and rep.messages and "stab_cond_nec_suff" in rep.messages[0]
    assert rep.suggestion is not None
    assert check_gains(rep.suggestion, VEH).stable
    assert any(prop1_conditions(rep.suggestion, VEH).values())
    ok = check_gains(Gains(-0.8, 0.02), VEH)
    assert ok.stable and not ok.messages and ok.notes  # paper gains: stable, Prop. 1 not met
    pos = check_gains(Gains(0.8, -2.0), VEH)
    assert pos.stable and any("positive feedback" in m for m in pos.messages)


def test_vectorised_region_equals_scalar_conditions():
    from sumo_pf.core.stability import amplification_peak_grid, stable_mask

    k1 = np.linspace(-4, 4, 22)  # even count: no k1 = 0 (Gains refuses it)
    k2 = np.linspace(-1.5, 1.5, 19)
    K1, K2 = np.meshgrid(k1, k2)
    for k0 in (0.0, 0.1):
        mask = stable_mask(K1, K2, k0, VEH)
        mm = amplification_peak_grid(K1, K2, k0, VEH)
        for i in range(len(k2)):
            for j in range(len(k1)):
                g = Gains(K1[i, j], K2[i, j])
                assert mask[i, j] == all(routh_hurwitz(g, k0, VEH).values())
                assert math.isclose(mm[i, j], amplification_peak(g, k0, VEH, V)[0], rel_tol=1e-12)
