"""The real-ego stages (steering actuator, sensor, plant) with SUMO in the loop."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from sumo_pf.study.paper import run_paper
from sumo_pf.study.paper_sumo import run_paper_sumo
from sumo_pf.sumo.run import RunRequest, run_sumo
from sumo_pf.core.actuation import ActuatorState, SteeringActuator
from sumo_pf.core.params import Actuator, Gains, Scenario, Sensor, Vehicle
from sumo_pf.core.stability import loop_margins
from sumo_pf.core.stages import StageConfig
from sumo_pf.log import SUMO_COLUMNS, STAGE_COLUMNS
from sumo_pf.sumo.egos import EgoConfig, EgoSelector, stages_from_values
from sumo_pf.sumo.loop import LoopOptions
from sumo_pf.sumo.scenario import ScenarioFiles, bundled_networks_dir

V = Vehicle()
G = Gains()


# -- pure parts ---------------------------------------------------------------------------
def test_stage_params_take_command_line_units():
    cfg = stages_from_values({"steer_delay": "0.12", "steer_rate_max": "40", "noise_heading": "0.5",
                              "sensor_rate": "20", "plant": "dynamic", "seed": "7"})
    assert cfg.actuator.steer_delay == 0.12
    assert cfg.actuator.steer_rate_max == pytest.approx(math.radians(40.0))
    assert cfg.sensor.noise_heading == pytest.approx(math.radians(0.5))
    assert cfg.sensor.rate == 20.0 and cfg.sensor.seed == 7 and cfg.plant == "dynamic"
    assert stages_from_values({}).ideal
    assert EgoSelector(overrides={"steer_delay": 0.1}).staged
    assert not EgoSelector(overrides={"steer_delay": 0.0, "k1": -1.0}).staged


def test_actuator_state_concat_keeps_each_egos_delayed_input():
    """An ego joining mid-run (fresh state) next to one with a history: both go on exactly
    as they would alone (the merged history holds each ego's own commands)."""
    act = SteeringActuator(Actuator(steer_delay=0.037, steer_tau=0.05), V)
    dt = 0.01
    a = act.reset(1)
    cmd_a = lambda t: 0.1 * math.sin(3.0 * t)
    cmd_b = lambda t: -0.05 + 0.02 * t
    for k in range(30):
        _, a = act.step(a, np.array([cmd_a(k * dt)]), k * dt, dt)
    b = act.reset(1, gamma0=0.02)
    joint = ActuatorState.concat([a, b])
    alone_a, alone_b = a, b
    for k in range(30, 90):
        t = k * dt
        ga, alone_a = act.step(alone_a, np.array([cmd_a(t)]), t, dt)
        gb, alone_b = act.step(alone_b, np.array([cmd_b(t)]), t, dt)
        gj, joint = act.step(joint, np.array([cmd_a(t), cmd_b(t)]), t, dt)
        np.testing.assert_allclose(gj, [ga[0], gb[0]], rtol=0, atol=1e-15)
    back = joint.take(np.array([1]))
    np.testing.assert_allclose(back.gamma, alone_b.gamma, atol=1e-15)


# -- SUMO in the loop -----------------------------------------------------------------------

def _paper_late_e(tmp_path, tau):
    from sumo_pf.app.cli import main

    out = tmp_path / f"straight_sumo_{tau:.4f}.csv"
    rc = main(["paper", "straight", "--backend", "sumo", "--dt", "0.005", "--e0", "-0.3",
               "--steer-delay", f"{tau}", "--duration", "20", "--out", str(out)])
    assert rc == 0
    df = pd.read_csv(out)
    assert set(STAGE_COLUMNS) <= set(df.columns)
    meta = json.loads(open(str(out) + ".meta.json").read())
    return df.loc[df.t >= 15.0, "e"].abs().max(), df, meta


@pytest.mark.sumo
def test_paper_straight_through_sumo_converges_inside_the_delay_margin_and_not_beyond(tmp_path):
    dm = loop_margins(G, V, 20.0, dt=0.005).delay_margin_s
    assert dm == pytest.approx(0.23, abs=0.01)  # the estimate
    inside, df_in, meta = _paper_late_e(tmp_path, 0.6 * dm)
    beyond, _, _ = _paper_late_e(tmp_path, 1.2 * dm)
    assert inside < 1e-2 * 0.3  # the slow pole (-0.41 1/s) leaves < 1 mm at 15 s
    assert beyond > 0.1 * 0.3  # a sustained oscillation of several cm
    # the parameters are in the log's metadata
    params = json.loads(meta["sumo_pf.params"])
    assert params["backend"] == "sumo"
    assert params["actuator"]["steer_delay"] == pytest.approx(0.6 * dm)


@pytest.mark.sumo
def test_pure_steering_delay_through_sumo_matches_the_kinematic_backend():
    """Same delay (0.12 s: not a multiple of the step), same closed loop: the tolerance of
    the ideal-ego comparison in test_sumo_loop (lane centre = paper path to < 1 mm)."""
    scen = Scenario(duration=40.0)
    act = Actuator(steer_delay=0.12)
    _, kin = run_paper("varying", controller="offset", scenario=scen, dt=0.05, actuator=act)
    _, sumo = run_paper_sumo("varying", controller="offset", scenario=scen, dt=0.05,
                             stages=StageConfig(actuator=act))
    a, b = kin[0].result, sumo[0].result
    assert len(a.t) == len(b.t)
    assert np.abs(a["e"][:, 0] - b["e"][:, 0]).max() < 0.02
    late = a.t > 20
    assert np.abs(b["e"][late, 0]).max() == pytest.approx(np.abs(a["e"][late, 0]).max(), abs=5e-3)
    # the delay is in the SUMO run: applied gamma is the command shifted by 0.12 s
    # (mean over each step of the held, delayed command)
    g_cmd, g = b["gamma_cmd"][:, 0], b["gamma"][:, 0]
    k = 2  # 0.12 s = 2.4 steps: gamma_k = 0.4 u_{k-3} + 0.6 u_{k-2}
    np.testing.assert_allclose(g[10:], 0.4 * g_cmd[10 - k - 1:-k - 1] + 0.6 * g_cmd[10 - k:-k], atol=1e-12)
    # and the delay changes the run: it is not the ideal ego's
    _, ideal = run_paper("varying", controller="offset", scenario=scen, dt=0.05)
    assert np.abs(ideal[0].result["gamma"][:, 0] - g).max() > 1e-3


EGO_TYPE = ('<vType id="ego_car" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" '
            'speedFactor="1" speedDev="0"/>')


def _two_ego_run(tmp_path, vehicles: str, name: str, ids):
    routes = tmp_path / f"{name}.rou.xml"
    routes.write_text(f"<routes>\n{EGO_TYPE}\n{vehicles}\n</routes>\n")
    net = bundled_networks_dir() / "paper" / "straight.net.xml"
    stages = StageConfig(Actuator(steer_delay=0.15, steer_tau=0.08, steer_rate_max=math.radians(40.0)),
                         Sensor(delay=0.04, noise_e=0.01, noise_heading=math.radians(0.2), seed=3))
    sel = EgoSelector(ids=frozenset(ids), base=EgoConfig(stages=stages))
    opts = LoopOptions(longitudinal="constant", speed=20.0, curve_cap=False, initial_e=-0.3, end=14.0)
    req = RunRequest(ScenarioFiles.from_files(net, [routes]), sel, opts, step_length=0.02,
                     stop_when_egos_done=False)
    _, frame = run_sumo(req, keep_rows=True)
    return frame


@pytest.mark.sumo
def test_stage_states_are_per_ego_and_survive_other_egos_coming(tmp_path):
    first = '<vehicle id="ego" type="ego_car" depart="0" departLane="3" departPos="0" departSpeed="20"><route edges="path"/></vehicle>'
    second = '<vehicle id="ego2" type="ego_car" depart="4" departLane="3" departPos="0" departSpeed="20"><route edges="path"/></vehicle>'
    both = _two_ego_run(tmp_path, first + "\n" + second, "both", {"ego", "ego2"})
    alone1 = _two_ego_run(tmp_path, first, "alone1", {"ego"})
    alone2 = _two_ego_run(tmp_path, second, "alone2", {"ego2"})
    assert tuple(both.columns) == SUMO_COLUMNS + STAGE_COLUMNS
    for vid, alone in (("ego", alone1), ("ego2", alone2)):
        a = alone[alone.veh_id == vid].reset_index(drop=True)
        b = both[both.veh_id == vid].reset_index(drop=True)
        assert len(a) == len(b) > 400
        np.testing.assert_allclose(b.t, a.t, atol=1e-9)
        for c in ("e", "theta", "gamma", "gamma_cmd", "e_meas", "theta_meas"):
            np.testing.assert_allclose(b[c], a[c], rtol=0, atol=1e-9, err_msg=f"{vid} {c}")
        # the stages are on: the measurement is noisy, the applied angle lags the command
        assert np.std(b.e_meas - b.e) > 0.005
        assert np.abs(b.gamma - b.gamma_cmd).max() > 1e-4
    # the two egos' noise streams are independent (seeded by the seed and the ego id)
    n1 = both[both.veh_id == "ego"].set_index("t").e_meas - both[both.veh_id == "ego"].set_index("t").e
    n2 = both[both.veh_id == "ego2"].set_index("t").e_meas - both[both.veh_id == "ego2"].set_index("t").e
    common = n1.index.intersection(n2.index)
    assert abs(np.corrcoef(n1[common], n2[common])[0, 1]) < 0.2


@pytest.mark.sumo
def test_route_file_stage_params_are_per_ego_and_the_command_line_wins(tmp_path):
    """``sumo_pf.steer_delay`` on a vehicle gives the run of the same delay set in the
    selector; an override (the command line) replaces it."""
    net = bundled_networks_dir() / "paper" / "straight.net.xml"

    def run(param: str, base: StageConfig, overrides: dict, name: str):
        routes = tmp_path / f"{name}.rou.xml"
        routes.write_text(f"<routes>\n{EGO_TYPE}\n<vehicle id=\"ego\" type=\"ego_car\" depart=\"0\" departLane=\"3\" "
                          f"departPos=\"0\" departSpeed=\"20\">{param}<route edges=\"path\"/></vehicle>\n</routes>\n")
        sel = EgoSelector(ids=frozenset({"ego"}), base=EgoConfig(stages=base), overrides=overrides)
        opts = LoopOptions(longitudinal="constant", speed=20.0, curve_cap=False, initial_e=-0.3, end=6.0)
        warnings: list[str] = []
        _, frame = run_sumo(RunRequest(ScenarioFiles.from_files(net, [routes]), sel, opts, step_length=0.02,
                                       stop_when_egos_done=False), keep_rows=True, warn=warnings.append)
        return frame, warnings

    p = '<param key="sumo_pf.steer_delay" value="0.17"/><param key="sumo_pf.steer_rate_max" value="30"/>'
    on = StageConfig(Actuator(steer_delay=0.17, steer_rate_max=math.radians(30.0)))
    from_route, warns = run(p, StageConfig(), {}, "route")
    from_selector, _ = run("", on, {}, "selector")
    ideal, _ = run("", StageConfig(), {}, "ideal")
    overridden, _ = run(p, StageConfig(), {"steer_delay": 0.0, "steer_rate_max": None}, "override")
    np.testing.assert_allclose(from_route.e, from_selector.e, rtol=0, atol=1e-12)
    assert np.abs(from_route.e - ideal.e).max() > 1e-3
    np.testing.assert_allclose(overridden.e, ideal.e, rtol=0, atol=1e-12)
    # stages only from the route file: the log keeps its columns, and says why
    assert tuple(from_route.columns) == SUMO_COLUMNS
    assert any("route-file params" in w for w in warns)
    assert tuple(from_selector.columns) == SUMO_COLUMNS + STAGE_COLUMNS


@pytest.mark.sumo
def test_paper_through_sumo_counts_sumos_warnings_instead_of_printing_them(capfd):
    """The e(0) = -10 m start places the ego 10 m off the paper road's one lane: SUMO warns of
    the implied speed of that first move. The warning stays in SUMO's log (off file
    descriptor 2, where libsumo writes it) and the summary counts it by kind."""
    from sumo_pf.app.cli import main

    rc = main(["paper", "straight", "--backend", "sumo", "--duration", "1"])
    out, err = capfd.readouterr()
    assert rc == 0
    assert "Warning:" not in err and "Warning:" not in out
    assert "SUMO warnings (in its log, not shown one by one): 1 x implied speed" in out
