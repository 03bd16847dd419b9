"""Loop margins broken at the steering command: closed forms, python-control, and the
onset of instability of the simulated nonlinear loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sumo_pf.core.controllers import make_controller
from sumo_pf.core.params import Actuator, Gains, Sensor, Vehicle
from sumo_pf.core.path import Path
from sumo_pf.core.simulate import InitialState, LoopDiverged, simulate_sampled
from sumo_pf.core.stability import design_gains, linear_model, loop_margins, loop_plant

V = Vehicle()
G = Gains()


def _closed_form(gains, speed):
    """Straight path: L(s) = -k1 V ((1 + k2 d) s + k2 V) / (l s^2)."""
    c = -gains.k1 * speed / V.l
    a, b = 1.0 + gains.k2 * V.d, gains.k2 * speed

    def mag(w):
        return c * math.hypot(a * w, b) / w**2 - 1.0

    wc = brentq(mag, 1e-3, 1e3)
    pm = math.atan2(a * wc, b)
    return wc, pm, pm / wc


def test_paper_gains_at_20_mps_margins_match_the_closed_form_and_the_issue():
    m = loop_margins(G, V, 20.0)
    wc, pm, dm = _closed_form(G, 20.0)
    assert m.crossover_rad_s == pytest.approx(wc, rel=1e-9)
    assert math.radians(m.phase_margin_deg) == pytest.approx(pm, rel=1e-9)
    assert m.delay_margin_s == pytest.approx(dm, rel=1e-9)
    # the numbers the issue quotes: ~6.5 rad/s, ~87 deg, ~0.23 s
    assert (round(wc, 1), round(math.degrees(pm)), round(dm, 2)) == (6.5, 87, 0.23)


def test_plant_and_feedback_rebuild_the_papers_closed_loop_matrix():
    for kappa0 in (0.0, 0.004, -0.01):
        A, B, K = loop_plant(G, kappa0, V, 20.0)
        np.testing.assert_allclose(A + np.outer(B, K), linear_model(G, kappa0, V, 20.0)[0],
                                   rtol=1e-12, atol=1e-12)


def test_lag_and_holds_agree_with_python_control_pade():
    ct = pytest.importorskip("control")
    act, dt = Actuator(steer_tau=0.1), 0.01
    sens = Sensor(rate=100.0, bandwidth=8.0)
    m = loop_margins(G, V, 20.0, actuator=act, sensor=sens, dt=dt)
    A, B, K = loop_plant(G, 0.0, V, 20.0)
    L = ct.ss(A, B.reshape(2, 1), -K.reshape(1, 2), 0)
    L = L * ct.tf([1], [0.1, 1]) * ct.tf([1], [1 / (2 * math.pi * 8.0), 1])
    # holds of dt and 1/rate: half a period of delay each (their sinc magnitude,
    # 1 - 1.3e-4 at the crossover, is left out), as a 3rd-order Pade
    L = L * ct.tf(*ct.pade(dt / 2 + 0.5 / 100.0, 3))
    gm, pm, wg, wp = ct.margin(L)
    assert m.crossover_rad_s == pytest.approx(wp, rel=5e-4)
    assert m.phase_margin_deg == pytest.approx(pm, abs=0.1)


def test_configured_delay_verdict_and_delay_margin_are_consistent():
    m0 = loop_margins(G, V, 20.0, dt=0.01)
    inside = loop_margins(G, V, 20.0, actuator=Actuator(steer_delay=0.5 * m0.delay_margin_s), dt=0.01)
    beyond = loop_margins(G, V, 20.0, actuator=Actuator(steer_delay=0.6 * m0.delay_margin_s),
                          sensor=Sensor(delay=0.6 * m0.delay_margin_s), dt=0.01)
    assert inside.stable_with_delay and inside.phase_margin_with_delay_deg > 0
    assert inside.delay_margin_s == m0.delay_margin_s
    assert not beyond.stable_with_delay and beyond.phase_margin_with_delay_deg < 0


def _settles(delay, dt=0.01, duration=30.0, e0=-0.3):
    """True when the nonlinear sampled-data kinematic loop settles onto the path at
    the given steering dead time. Beyond the margin it does not: the wrapper g (its
    bound is only 1.5 deg at 20 m/s) turns the instability into a sustained
    oscillation of a few cm, or the run diverges."""
    path = Path.straight(20.0 * duration + 100.0)
    try:
        res = simulate_sampled(path, make_controller("offset", G), V, 20.0,
                               InitialState(0.0, e0, 0.0), duration, dt,
                               actuator=Actuator(steer_delay=delay))
    except LoopDiverged:
        return False
    late = np.abs(res["e"][res.t >= duration - 5.0, 0]).max()
    return late < 0.01 * abs(e0)


def test_delay_margin_matches_the_onset_of_instability_of_the_simulated_loop():
    dt = 0.01
    dm = loop_margins(G, V, 20.0, dt=dt).delay_margin_s
    assert _settles(0.95 * dm, dt)
    assert not _settles(1.05 * dm, dt)


def test_designed_gains_keep_the_constraints():
    act = Actuator(steer_delay=0.1, steer_tau=0.1)
    des = design_gains(V, speeds=(10.0, 30.0), actuator=act, dt=0.01)
    assert des.feasible
    g = des.gains
    # Proposition 1, condition 1
    from sumo_pf.core.stability import prop1_conditions

    assert prop1_conditions(g, V)["1: k1 < 0 and k2 > (d/l) tan^2(gmax)/sqrt(l^2 + d^2 tan^2(gmax))"]
    for v in (10.0, 20.0, 30.0):
        m = loop_margins(g, V, v, actuator=act, dt=0.01)
        assert m.delay_margin_s >= 2.0 * 0.1 * (1 - 1e-6)
    # without delays Claim 2's k1 = -l/d is kept
    free = design_gains(V, speeds=(20.0,), dt=0.01)
    assert free.gains.k1 == pytest.approx(-V.l / V.d)


def _paper_late_e(tmp_path, tau, capsys):
    from sumo_pf.app.cli import main
    import pandas as pd

    out = tmp_path / f"straight_{tau:.4f}.csv"
    rc = main(["paper", "straight", "--backend", "kinematic", "--dt", "0.005", "--e0", "-0.3",
               "--steer-delay", f"{tau}", "--duration", "20", "--out", str(out)])
    assert rc == 0
    df = pd.read_csv(out)
    return df.loc[df.t >= 15.0, "e"].abs().max(), capsys.readouterr().err


def test_paper_straight_converges_inside_the_delay_margin_and_not_beyond(tmp_path, capsys):
    dm = loop_margins(G, V, 20.0, dt=0.005).delay_margin_s
    inside, err_in = _paper_late_e(tmp_path, 0.6 * dm, capsys)
    beyond, err_out = _paper_late_e(tmp_path, 1.2 * dm, capsys)
    assert inside < 1e-2 * 0.3  # the slow pole (-0.41 1/s) leaves 7e-4 m at 15 s
    assert beyond > 0.1 * 0.3  # a sustained oscillation of several cm
    assert "exceed the delay margin" in err_out and "exceed the delay margin" not in err_in


def test_unstable_gains_on_the_circle_end_with_the_predicted_instability(capsys):
    from sumo_pf.app.cli import main

    rc = main(["paper", "circle", "--backend", "kinematic", "--k1", "0.8", "--k2", "0.02"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "diverged at t=" in err and "the linear analysis predicted it" in err
