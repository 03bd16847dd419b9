"""Delay compensation of the offset controller (StageSet's prediction, ``Observation.ahead``).

With a known actuator dead time T the offset law is evaluated on the state predicted
over T (kinematic model, the commands already given), so its feedforward uses the
curvature at s + v T: on a straight -> circle entry the delayed loop then steers as the
undelayed one. Without a dead time nothing changes, to the bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sumo_pf.core.controllers import OffsetController, StanleyController, make_controller
from sumo_pf.core.params import Actuator, Gains, Sensor, Vehicle
from sumo_pf.core.path import Path
from sumo_pf.core.pipeline import observe
from sumo_pf.core.stages import StageConfig, StageSet

VEH = Vehicle()
V = 15.0  # m/s
DT = 0.01  # s
S0 = 60.0  # m: straight, then the circle
R = 40.0  # m
KAPPA = 1.0 / R


def _entry_path() -> Path:
    return Path.from_curvature(lambda s: np.where(np.asarray(s) < S0, 0.0, KAPPA), 160.0, ds=0.05)


def _locate(path: Path):
    def locate(sel, x, y, s_guess):
        p = path.project(x, y, s_guess=s_guess)
        return p.s, p.e, p.psi, p.kappa
    return locate


def _run(actuator: Actuator, sensor: Sensor = Sensor(), duration: float = 7.0):
    """A core loop of one ego (StageSet: sense -> steer -> actuate -> move) from A on the
    straight, 40 m before the circle; per step: command, applied gamma, true and
    predicted (``a_``) s, e, theta."""
    path = _entry_path()
    locate = _locate(path)
    ctrl = OffsetController(Gains(-0.5, 0.1), name="offset-predicted", predicted=True)
    x, y, psi = np.array([S0 - 40.0]), np.array([0.0]), np.array([0.0])
    cfg = StageConfig(actuator=actuator, sensor=sensor)
    stages = StageSet([cfg], [VEH], ["ego"], [None], x, y, psi, np.array([S0 - 40.0]))
    s = np.array([S0 - 40.0])
    n = int(round(duration / DT))
    rec = {k: np.empty(n) for k in ("cmd", "applied", "s", "e", "theta", "a_s", "a_e", "a_theta")}
    for k in range(n):
        t = k * DT
        obs = observe(path, x, y, psi, np.array([V]), s)
        seen = stages.sense(obs, t, DT, locate)
        st = ctrl.steer(seen, VEH)
        gamma = stages.actuate(st.gamma, t, DT)
        rec["cmd"][k], rec["applied"][k] = st.gamma[0], gamma[0]
        rec["s"][k], rec["e"][k], rec["theta"][k] = obs.s[0], obs.e[0], obs.theta[0]
        ahead = seen.ahead
        for q in ("s", "e", "theta"):
            rec["a_" + q][k] = np.nan if ahead is None else getattr(ahead, q)[0]
        x, y, psi = stages.move(x, y, psi, gamma, np.array([V]), np.array([V * DT]), t, DT,
                                np.array([VEH.l]), np.array([VEH.d]))
        s = obs.s
    return rec


@pytest.mark.parametrize("T", [0.1, 0.3])
def test_prediction_is_the_state_a_dead_time_later(T):
    """What the offset law is shown (``ahead``) is the true state T later: its arc
    length, e and theta equal the loop's own T / dt steps on (kinematic plant, exact)."""
    rec = _run(Actuator(steer_delay=T, steer_tau=0.05), duration=5.0)
    k = int(round(T / DT))
    for q in ("s", "e", "theta"):
        np.testing.assert_allclose(rec["a_" + q][:-k], rec[q][k:], rtol=0, atol=1e-9)
    assert np.abs(rec["e"]).max() > 1e-2  # the circle entry's transient is in what was compared


def test_dead_time_compensated_steers_as_the_undelayed_loop():
    """Pure dead time T, kinematic plant: the state predicted over T with the commands
    already given is exact, so the applied steering at every time equals the undelayed
    loop's (to the projection's tolerance), through the circle entry's transient; the
    uncompensated delayed loop does not."""
    T = 0.15
    ideal = _run(Actuator())
    comp = _run(Actuator(steer_delay=T))
    plain = _run_uncompensated(T)
    np.testing.assert_allclose(comp["applied"], ideal["applied"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(comp["e"], ideal["e"], rtol=0, atol=1e-9)
    assert np.abs(plain["applied"] - ideal["applied"]).max() > 1e-2  # rad: the entry's ff step, T late
    assert np.abs(plain["e"]).max() > 1.1 * np.abs(ideal["e"]).max()


def _run_uncompensated(T: float):
    """The delayed loop with the paper's law on the measured state (no ahead)."""
    path = _entry_path()
    ctrl = OffsetController(Gains(-0.5, 0.1))
    from sumo_pf.core.actuation import SteeringActuator
    from sumo_pf.core.model import step_exact

    act = SteeringActuator(Actuator(steer_delay=T), VEH)
    ast = act.reset(1)
    x, y, psi, s = np.array([S0 - 40.0]), np.array([0.0]), np.array([0.0]), np.array([S0 - 40.0])
    es, gs = [], []
    for k in range(700):
        obs = observe(path, x, y, psi, np.array([V]), s)
        st = ctrl.steer(obs, VEH)
        gamma, ast = act.step(ast, st.gamma, k * DT, DT)
        es.append(obs.e[0])
        gs.append(gamma[0])
        x, y, psi = (np.asarray(a, float) for a in step_exact(x, y, psi, gamma, V * DT, VEH.l, VEH.d))
        s = obs.s
    return {"e": np.array(es), "applied": np.array(gs)}


def test_no_delay_no_prediction_exactly():
    """An ego without actuator delay (only sensor noise): nothing ahead, the paper's law
    to the bit; an ``ahead`` equal to the observation gives the same Steering to the bit;
    Stanley, the standard law, never reads ``ahead``."""
    for act in (Actuator(), Actuator(steer_tau=0.1)):  # no dead time: nothing predicted
        rec = _run(act, Sensor(noise_e=0.01, seed=3), duration=1.0)
        assert np.all(np.isnan(rec["a_e"]))
    path = _entry_path()
    obs = observe(path, np.array([50.0, 58.0, 70.0]), np.array([0.1, -0.2, 1.5]), np.array([0.01, -0.02, 0.3]),
                  np.full(3, V))
    same = replace(obs, ahead=replace(obs))
    ctrl = make_controller("offset-predicted", Gains(-0.5, 0.1))
    a, b = ctrl.steer(obs, VEH), ctrl.steer(same, VEH)
    other = replace(obs, ahead=replace(obs, e=obs.e + 1.0, theta=obs.theta + 0.2))
    sa, sb = StanleyController().steer(obs, VEH), StanleyController().steer(other, VEH)
    for f in ("gamma", "gamma_ff", "gamma_fb", "theta0"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        np.testing.assert_array_equal(getattr(sa, f), getattr(sb, f))
    assert np.abs(ctrl.steer(other, VEH).gamma - a.gamma).min() > 1e-3  # the predicted law does read it
    paper = OffsetController(Gains(-0.5, 0.1))  # the paper's law (``offset``) does not
    np.testing.assert_array_equal(paper.steer(other, VEH).gamma, a.gamma)


def test_the_kinematic_loop_says_it_does_not_predict():
    """simulate_sampled has no prediction stage: offset-predicted with a dead time is warned
    about (it steers as offset there), and gives exactly offset's trajectory; without a dead
    time there is nothing to predict and no warning."""
    import warnings

    from sumo_pf.core.simulate import InitialState, simulate_sampled

    path, init = _entry_path(), InitialState(0.0, 0.1, 0.0)
    act = Actuator(steer_delay=0.05)
    with pytest.warns(UserWarning, match="only in the SUMO loop"):
        a = simulate_sampled(path, make_controller("offset-predicted"), VEH, V, init, 2.0, DT, actuator=act)
    b = simulate_sampled(path, make_controller("offset"), VEH, V, init, 2.0, DT, actuator=act)
    assert np.array_equal(a["e"], b["e"]) and np.array_equal(a["gamma"], b["gamma"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate_sampled(path, make_controller("offset-predicted"), VEH, V, init, 2.0, DT)
