"""Closed-loop kinematic results against the paper's analysis and closed forms."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sumo_pf.study.paper import run_paper
from sumo_pf.core.controllers import gamma_sat, make_controller, wrapper
from sumo_pf.core.params import Gains, Limits, Vehicle
from sumo_pf.core.path import Path
from sumo_pf.core.simulate import InitialState, simulate_continuous, simulate_sampled, summarize
from sumo_pf.core.stability import eigenvalues

VEH = Vehicle()


def _late_max(result, t0=20.0):
    return float(np.abs(result["e"][result.t >= t0, 0]).max())


def rear_axle_circle_offset(rho, vehicle=VEH, gains=Gains(), v=20.0):
    """Steady state of the sensor-ignorant law on a circle: A on a concentric circle of
    radius r_A = rho - e, R on radius sqrt(r_A^2 - d^2), theta = -asin(d / r_A)."""
    gs = gamma_sat(v, vehicle, Limits())

    def f(e):
        ra = rho - e
        rr = math.sqrt(ra**2 - vehicle.d**2)
        th = -math.asin(vehicle.d / ra)
        return (math.atan(vehicle.l / rr) - math.atan(vehicle.l / rho)
                - wrapper(gains.k1 * (th + math.atan(gains.k2 * e)), gs))

    return brentq(f, -0.5 * rho, 0.5 * rho)


def test_circle_offset_converges_rear_axle_keeps_closed_form_offset():
    _, runs = run_paper("circle", compare=True)
    rear, off = runs[0].result, runs[1].result
    assert abs(off["e"][-1, 0]) < 1e-4
    assert abs(off["theta"][-1, 0] - off["theta0"][-1, 0]) < 1e-5
    assert abs(off["gamma_fb"][-1, 0]) < 1e-5  # feedforward carries the curve
    e_ss = rear_axle_circle_offset(200.0)
    assert e_ss > 0.3  # a real, visible offset (inside the curve)
    assert rear["e"][-1, 0] == pytest.approx(e_ss, abs=1e-4)


def test_varying_curvature_offset_centimetre_rear_axle_sways():
    _, runs = run_paper("varying", compare=True)
    rear, off = runs[0].result, runs[1].result
    assert _late_max(off) < 0.02  # centimetre accuracy after the transient
    assert 0.5 < _late_max(rear) < 2.0  # sways by about a metre


def test_claim2_gain_beats_paper_gain_on_varying_path():
    _, base = run_paper("varying")
    _, runs = run_paper("gains")
    best = runs[0]
    assert best.gains.k1 == pytest.approx(-VEH.l / VEH.d)
    assert _late_max(best.result) < 0.6 * _late_max(base[0].result)


def test_positive_feedback_tracks_late_but_saturates_early():
    _, runs = run_paper("gains")
    pos = runs[1].result
    assert _late_max(pos, 45.0) < 0.05
    gs = gamma_sat(20.0, VEH, Limits())
    early = pos.t < 30
    # Saturation: the feedback term runs close to its bound g_sat early on.
    assert np.abs(pos["gamma_fb"][early, 0]).max() > 0.8 * gs


def test_straight_no_overshoot_and_monotone_approach():
    _, runs = run_paper("straight")
    e = runs[0].result["e"][:, 0]
    assert e.max() <= 1e-3
    assert np.all(np.diff(e) >= -1e-9)  # approaches from the right only
    row = summarize(runs[0].result)[0]
    assert row["settling_time"] < 20.0


def test_straight_mirror_symmetry():
    p = Path.straight(800.0)
    c = make_controller("offset")
    a = simulate_sampled(p, c, VEH, 20.0, InitialState(0.0, -10.0, 0.2), 20.0, 0.01)
    b = simulate_sampled(p, c, VEH, 20.0, InitialState(0.0, 10.0, -0.2), 20.0, 0.01)
    assert np.allclose(a["e"], -b["e"], atol=1e-9)
    assert np.allclose(a["gamma"], -b["gamma"], atol=1e-12)


def test_left_and_right_circles_mirror():
    left = Path.circle(150.0, 900.0, left=True)
    right = Path.circle(150.0, 900.0, left=False)
    c = make_controller("offset")
    a = simulate_sampled(left, c, VEH, 15.0, InitialState(0.0, -5.0, 0.0), 40.0, 0.02)
    b = simulate_sampled(right, c, VEH, 15.0, InitialState(0.0, 5.0, 0.0), 40.0, 0.02)
    assert np.allclose(a["e"], -b["e"], atol=1e-6)
    assert np.allclose(a["y"], -b["y"], atol=1e-6)


def test_sampled_converges_to_continuous_linearly_in_dt():
    p = Path.varying_curvature()
    c = make_controller("offset")
    ref = simulate_continuous(p, c, VEH, 20.0, InitialState(), 40.0)
    errs = []
    for dt in (0.02, 0.005):
        s = simulate_sampled(p, c, VEH, 20.0, InitialState(), 40.0, dt)
        errs.append(np.abs(np.interp(ref.t, s.t, s["e"][:, 0]) - ref["e"][:, 0]).max())
    assert errs[1] < errs[0] / 2.5  # first order: 4x smaller step, ~4x smaller error
    assert errs[1] < 3e-3


def test_linear_decay_rate_matches_slow_eigenvalue():
    # Small initial error on a straight: e decays at the slow eigenvalue of lin_model.
    p = Path.straight(1000.0)
    g = Gains(-0.8, 0.02)
    r = simulate_continuous(p, make_controller("offset", g), VEH, 20.0, InitialState(0.0, -0.05, 0.0), 30.0)
    ev = np.sort(eigenvalues(g, 0.0, VEH, 20.0).real)
    t, e = r.t, np.abs(r["e"][:, 0])
    sel = (t > 15) & (t < 25)
    rate = np.polyfit(t[sel], np.log(e[sel]), 1)[0]
    assert rate == pytest.approx(ev[-1], rel=1e-3)


def _circle_steady_e(name: str, rho: float) -> float:
    """Lateral deviation of A at each law's equilibrium on a circle (concentric circles, gamma held).

    pure pursuit (goal on the path at Euclidean distance L_d from R): the arc it steers onto
    passes through the goal, so R drives on the path itself and A, d ahead, is outside it;
    Stanley: e_F = 0 with theta_F = -gamma, so the front axle F (l ahead of R) is on the path;
    rear-axle: the equilibrium of rear_axle_circle_offset (0.499 m on rho = 200 m)."""
    l, d = VEH.l, VEH.d
    if name == "pure-pursuit":
        return rho - math.hypot(rho, d)
    if name == "stanley":
        return rho - math.sqrt(rho**2 - l**2 + d**2)
    return rear_axle_circle_offset(rho)


@pytest.mark.parametrize("name", ["pure-pursuit", "stanley", "rear-axle"])
def test_every_controller_reaches_its_circle_equilibrium(name):
    p = Path.circle(200.0, 1400.0)
    r = simulate_sampled(p, make_controller(name), VEH, 20.0, InitialState(0.0, -3.0, 0.0), 60.0, 0.02)
    assert np.all(np.isfinite(r["gamma"]))
    assert np.abs(r["gamma"]).max() <= VEH.gamma_max + 1e-12
    assert r["e"][-1, 0] == pytest.approx(_circle_steady_e(name, 200.0), abs=1e-8)


@pytest.mark.parametrize("name", ["linear", "offset"])
def test_sensor_aware_laws_converge_onto_a_circle_at_the_slow_eigenvalue(name):
    # e = 0 is the equilibrium; from e0 = -3 m the slow mode of lin_model decays as exp(lambda_slow t)
    p = Path.circle(200.0, 1400.0)
    r = simulate_sampled(p, make_controller(name), VEH, 20.0, InitialState(0.0, -3.0, 0.0), 60.0, 0.02)
    assert np.abs(r["gamma"]).max() <= VEH.gamma_max + 1e-12
    lam = float(np.max(eigenvalues(Gains(), 1 / 200.0, VEH, 20.0).real))
    t, e = r.t, np.abs(r["e"][:, 0])
    assert e[-1] < 2 * 3.0 * math.exp(lam * 60.0)  # ~6e-11 m
    sel = t > 40
    assert np.polyfit(t[sel], np.log(e[sel]), 1)[0] == pytest.approx(lam, rel=0.02)


def test_feedback_bounded_by_gamma_sat_far_from_path():
    p = Path.straight(2000.0)
    r = simulate_sampled(p, make_controller("offset"), VEH, 20.0,
                         InitialState(400.0, 50.0, math.radians(170)), 60.0, 0.02)
    gs = gamma_sat(20.0, VEH, Limits())
    assert np.abs(r["gamma_fb"]).max() <= gs + 1e-12
    assert np.all(np.isfinite(r["e"]))
    assert abs(r["e"][-1, 0]) < 0.05
