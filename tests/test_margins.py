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


# --- designed gains: the defaults of run / evaluate / batch ---------------------------------
_PROP1 = "1: k1 < 0 and k2 > (d/l) tan^2(gmax)/sqrt(l^2 + d^2 tan^2(gmax))"
_CASES = [  # (actuator, sensor, step [s], top speed [m/s])
    (Actuator(), Sensor(), 0.1, 14.0),
    (Actuator(steer_delay=0.1, steer_tau=0.1), Sensor(), 0.1, 14.0),
    (Actuator(steer_delay=0.05), Sensor(delay=0.05, rate=20.0), 0.05, 25.0),
]


@pytest.mark.parametrize("act, sens, dt, v_top", _CASES)
def test_designed_gains_satisfy_claim2_prop1_and_the_delay_headroom_by_construction(act, sens, dt, v_top):
    from sumo_pf.core.stability import design_speeds, prop1_conditions

    speeds = design_speeds(v_top)
    des = design_gains(V, speeds, act, sens, dt)
    assert des.feasible and des.speeds == speeds
    g = des.gains
    assert prop1_conditions(g, V)[_PROP1]  # stable on every constant curvature
    configured = act.steer_delay + sens.delay
    need = max(2.0 * configured, 0.1)
    assert des.required_delay_margin_s == pytest.approx(need)
    for v in np.linspace(speeds[0], speeds[-1], 7):  # between the design speeds too
        m = loop_margins(g, V, float(v), actuator=act, sensor=sens, dt=dt)
        assert m.nominally_stable and m.delay_margin_s >= need * (1 - 1e-3)
        assert m.stable_with_delay and m.phase_margin_deg >= 30.0 * (1 - 1e-3)
    # Claim 2 (k1 = -l/d) is kept whenever some k2 meets the constraints with it
    assert des.claim2 == (g.k1 == pytest.approx(-V.l / V.d))
    if not des.claim2:
        claim = [Gains(-V.l / V.d, float(k2)) for k2 in np.geomspace(1.05 * 0.0921, 1.0, 16)]
        for c in claim:
            ms = [loop_margins(c, V, v, actuator=act, sensor=sens, dt=dt) for v in speeds]
            assert min(m.delay_margin_s for m in ms) < need or min(m.phase_margin_deg for m in ms) < 30.0


def test_designed_gains_settle_the_simulated_loop_with_1_9x_the_configured_delay():
    # The headroom is physical: the nonlinear sampled loop at the top speed, with the
    # lag of the design and 1.9x its dead time, still settles from a 0.3 m offset (slowly:
    # 1.9x is near the margin); at 2.2x, beyond the 2x the design guarantees (and its
    # delay margin), it does not.
    from sumo_pf.core.stability import design_speeds

    act, dt, v = Actuator(steer_delay=0.1, steer_tau=0.1), 0.01, 14.0
    des = design_gains(V, design_speeds(v), act, Sensor(), dt)
    dm = loop_margins(des.gains, V, v, actuator=act, dt=dt).delay_margin_s
    assert 0.2 <= dm < 0.22

    def late(factor: float, duration: float = 50.0) -> float:
        path = Path.straight(v * duration + 100.0)
        try:
            res = simulate_sampled(path, make_controller("offset", des.gains), V, v, InitialState(0.0, -0.3, 0.0),
                                   duration, dt, actuator=Actuator(steer_delay=factor * act.steer_delay,
                                                                   steer_tau=act.steer_tau))
        except LoopDiverged:
            return math.inf
        return float(np.abs(res["e"][res.t >= duration - 5.0, 0]).max())

    assert late(1.9) < 0.01 * 0.3
    assert late(2.2) > 0.1 * 0.3


def test_scheduled_gains_at_each_grid_speed_are_that_speeds_design_and_keep_the_margins_between():
    from sumo_pf.core.params import GainSchedule
    from sumo_pf.core.stability import design_schedule, schedule_speeds

    act, dt = Actuator(steer_delay=0.1, steer_tau=0.1), 0.1
    grid = schedule_speeds(14.0)
    assert grid == (2.5, 5.0, 7.5, 10.0, 12.5, 15.0)  # up to the first grid speed >= the top speed
    sched, designs = design_schedule(V, grid, act, Sensor(), dt)
    assert isinstance(sched, GainSchedule) and sched.speeds == grid
    for v, d in zip(grid, designs):
        alone = design_gains(V, (v,), act, Sensor(), dt).gains  # the design at that speed alone
        k1, k2 = sched.at(v)
        assert (float(k1), float(k2)) == (alone.k1, alone.k2) == (d.gains.k1, d.gains.k2)
    # vectorised per ego: one call for many speeds
    vs = np.array([1.0, 2.5, 3.0, 7.5, 14.9, 40.0])
    k1, k2 = sched.at(vs)
    idx = [0, 0, 1, 2, 5, 5]  # the grid speed at or above each speed (held beyond the ends)
    np.testing.assert_array_equal(k1, [designs[i].gains.k1 for i in idx])
    np.testing.assert_array_equal(k2, [designs[i].gains.k2 for i in idx])
    # between grid speeds the margins required still hold (gains for a higher speed)
    need = designs[0].required_delay_margin_s
    for v in np.linspace(1.0, grid[-1], 29):
        m = loop_margins(sched.gains(float(v)), V, float(v), actuator=act, dt=dt)
        assert m.delay_margin_s >= need * (1 - 1e-3) and m.phase_margin_deg >= 30.0 * (1 - 1e-3)
    # the schedule uses the bandwidth a single design over the range gives away at low speed
    fixed = design_gains(V, grid, act, Sensor(), dt).gains
    assert all(abs(d.gains.k1) >= abs(fixed.k1) - 1e-12 for d in designs)
    assert abs(designs[0].gains.k1) > 2.0 * abs(fixed.k1)


def test_gain_designer_resolves_requests_once_per_ego_kind_and_rounds_the_top_speed_up():
    from sumo_pf.core.params import GainSchedule
    from sumo_pf.core.stability import DesignedGains, GainDesigner, design_speeds

    des = GainDesigner()
    assert des.top_speed(13.2) == 14.0 and des.top_speed(14.0) == 14.0 and des.top_speed(math.inf) == 1.0
    g, ds = des.resolve(DesignedGains(), V, Actuator(), Sensor(), 0.1, 13.2)
    assert ds[0].speeds == design_speeds(14.0) and g == ds[0].gains
    again, _ = des.resolve(DesignedGains(), V, Actuator(), Sensor(), 0.1, 13.9)
    assert again is g  # cached: same vehicle, stages, step and rounded top speed
    s, sds = des.resolve(DesignedGains(scheduled=True), V, Actuator(), Sensor(), 0.1, 13.2)
    assert isinstance(s, GainSchedule) and len(sds) == len(s.speeds) == 6


def test_rate_check_is_the_lag_closed_form_and_marks_where_the_rate_limit_starts_to_act():
    # With a lag tau the wheel angle's rate after a lateral step e is largest at the step:
    # (gamma_cmd - gamma)/tau = |k1 k2| e / tau. The linear loop scales with e, so a limit
    # r acts for steps above e r / rate: below that the rate-limited loop is the linear one,
    # above it is not (the margins, which leave the rate limit out, hold only below).
    from sumo_pf.core.stability import rate_check

    # 5 m/s: the wrapper's bound (gamma_sat = 0.39 rad) leaves the loop nearly linear here
    g, v, tau, dt = Gains(-1.285, 0.2), 5.0, 0.1, 0.01
    lim = math.radians(50.0)
    rc = rate_check(g, V, v, Actuator(steer_tau=tau, steer_rate_max=lim), e_step=0.1, dt=dt)
    assert rc.rate_rad_s == pytest.approx(abs(g.k1 * g.k2) * 0.1 / tau, rel=1e-9)
    assert rc.e_onset_m == pytest.approx(0.1 * lim / rc.rate_rad_s, rel=1e-12) and rc.within
    # no lag: the command jumps by k1 k2 e at the step, a rate of that over the step
    rc0 = rate_check(g, V, v, Actuator(steer_rate_max=lim), e_step=0.1, dt=dt)
    assert rc0.rate_rad_s >= abs(g.k1 * g.k2) * 0.1 / dt

    def run(e0: float, limited: bool) -> np.ndarray:
        act = Actuator(steer_tau=tau, steer_rate_max=lim if limited else math.inf)
        res = simulate_sampled(Path.straight(v * 20.0 + 100.0), make_controller("offset", g), V, v,
                               InitialState(0.0, e0, 0.0), 20.0, dt, actuator=act)
        return np.asarray(res["e"][:, 0])

    below, above = 0.9 * rc.e_onset_m, 1.5 * rc.e_onset_m
    np.testing.assert_array_equal(run(below, True), run(below, False))
    assert np.abs(run(above, True) - run(above, False)).max() > 1e-4 * above
    # at 14 m/s gamma_sat is 0.052 rad: 2 gamma_sat / tau = 1.05 rad/s; a 60 deg/s limit
    # (1.047 rad/s) can act, a 61 deg/s one never does however large the step
    fast = rate_check(g, V, 14.0, Actuator(steer_tau=tau, steer_rate_max=math.radians(61.0)), dt=dt)
    assert fast.wrapper_bound_rad_s == pytest.approx(2 * math.atan(4.0 * V.l / 14.0**2) / tau)
    assert fast.within and fast.e_onset_m == math.inf


def _same_design(a, b):
    """Two GainDesigns equal to the last digit (repr compares floats exactly, nan and inf too)."""
    return a.gains.k1 == b.gains.k1 and a.gains.k2 == b.gains.k2 and repr(a) == repr(b)


@pytest.mark.parametrize("vehicle", [Vehicle(), Vehicle(l=2.9, d=1.2), Vehicle(l=3.6, d=4.0, length=5.5)])
def test_stored_design_is_the_reference_design_to_the_last_digit(tmp_path, vehicle):
    # A design read back from disk (a fresh store on the same directory) is the searched one:
    # same k1, k2 and margins, over vehicles, speeds, delays (an infeasible one included) and steps.
    from sumo_pf.core.stability import DesignStore, design_speeds

    cases = [(design_speeds(14.0), Actuator(), Sensor(), 0.05),
             (design_speeds(30.0), Actuator(steer_delay=0.1, steer_tau=0.1), Sensor(delay=0.05), 0.01),
             ((8.0,), Actuator(steer_tau=0.2), Sensor(rate=20.0), 0.1),
             ((40.0,), Actuator(steer_delay=0.6), Sensor(), None)]
    for speeds, act, sens, dt in cases:
        ref = design_gains(vehicle, speeds, act, sens, dt)
        first = DesignStore(tmp_path).design(vehicle, speeds, act, sens, dt)
        read = DesignStore(tmp_path).design(vehicle, speeds, act, sens, dt)
        assert _same_design(first, ref) and _same_design(read, ref)
    assert len(list(tmp_path.glob("*.json"))) == len(cases)  # one file per distinct input


def test_design_store_reads_instead_of_searching_and_ignores_bad_files(tmp_path, monkeypatch):
    import sumo_pf.core.stability as stab

    ref = design_gains(V, (10.0, 20.0), Actuator(steer_tau=0.1), Sensor(), 0.02)
    store = stab.DesignStore(tmp_path)
    key = store.key(V, (10.0, 20.0), Actuator(steer_tau=0.1), Sensor(), 0.02, {})
    assert store.get(key) is None
    store.design(V, (10.0, 20.0), Actuator(steer_tau=0.1), Sensor(), 0.02)

    def no_search(*a, **k):
        raise AssertionError("searched although stored")

    monkeypatch.setattr(stab, "design_gains", no_search)
    assert _same_design(store.design(V, (10.0, 20.0), Actuator(steer_tau=0.1), Sensor(), 0.02), ref)
    # another input (a step of 0.02000001 s) is another key: searched, not read
    with pytest.raises(AssertionError, match="searched"):
        store.design(V, (10.0, 20.0), Actuator(steer_tau=0.1), Sensor(), 0.02000001)
    monkeypatch.undo()
    (tmp_path / f"{key}.json").write_text("{not json")  # a damaged file: designed again
    assert _same_design(store.design(V, (10.0, 20.0), Actuator(steer_tau=0.1), Sensor(), 0.02), ref)


def test_gain_designer_with_a_store_resolves_the_same_gains(tmp_path):
    from sumo_pf.core.stability import DesignedGains, DesignStore, GainDesigner

    for req in (DesignedGains(), DesignedGains(scheduled=True)):
        plain = GainDesigner().resolve(req, V, Actuator(), Sensor(), 0.05, 12.3)
        for _ in range(2):  # written, then read by a new designer (a new run)
            stored = GainDesigner(store=DesignStore(tmp_path)).resolve(req, V, Actuator(), Sensor(), 0.05, 12.3)
            assert stored[0] == plain[0] and all(_same_design(a, b) for a, b in zip(stored[1], plain[1]))


def test_design_store_default_follows_the_cache_environment(tmp_path, monkeypatch):
    from sumo_pf.core.stability import DesignStore

    monkeypatch.setenv("SUMO_PF_CACHE_DIR", str(tmp_path))
    assert DesignStore.default().directory == tmp_path / "gain-designs"
    monkeypatch.setenv("SUMO_PF_CACHE_DIR", "off")
    assert DesignStore.default() is None
    monkeypatch.delenv("SUMO_PF_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert DesignStore.default().directory == tmp_path / "sumo_pf" / "gain-designs"
