"""sumo-pf evaluate: route generation, segment metrics, runs on a bundled map, errors."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from sumo_pf.app.cli import main
from sumo_pf.study.evaluate import (EvalOptions, comfort_signals, evaluate, generate_routes, resolve_network,
                                  routes_from_file, segment_metrics, summarize)
from sumo_pf.sumo.errors import NetworkError, RouteError
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.scenario import bundled_config, bundled_networks_dir


@pytest.fixture(scope="module")
def roundabout_table(tmp_path_factory):
    opts = EvalOptions(controllers=("offset", "pure-pursuit"), routes=2, seed=3, step_length=0.1)
    return evaluate(["roundabout"], opts, tmp_path_factory.mktemp("eval"), progress=False)


def test_table_columns_and_sane_values(roundabout_table):
    t = roundabout_table
    for c in ("net", "route_id", "controller", "segment", "rms_e", "p95_abs_e", "max_abs_e", "completed",
              "rms_lane_lat", "max_abs_dtheta", "max_abs_a_lat", "max_abs_jerk", "max_gamma_rate",
              "max_abs_gamma"):
        assert c in t.columns, c
    a = t[t.segment == "all"]
    assert len(a) == 4  # 2 routes x 2 controllers
    assert a.completed.all()
    off = a[a.controller == "offset"]
    assert (off.rms_e < 0.1).all() and (off.max_abs_e < 0.5).all()
    pp = a[a.controller == "pure-pursuit"]
    assert off.rms_e.median() < pp.rms_e.median()  # the paper's controller tracks tighter
    segs = set(t.segment)
    assert {"all", "straight", "curve", "junction", "roundabout"} <= segs
    assert segs <= {"all", "straight", "curve", "junction", "roundabout", "lane_change", "sharp_lane",
                    "curve:<0.01", "curve:0.01-0.05", "curve:>0.05"}
    # lane-true columns: A against the network's lanes beside e against the path
    assert (a.route_coverage >= 0.99).all() and (a.lane_departures == 0).all()
    st = t[t.segment == "straight"]
    assert (st.p95_abs_lane_dev <= st.p95_abs_e + 0.03).all() and (st.path_dev <= 0.02).all()
    assert (t.p95_abs_e <= t.max_abs_e + 1e-12).all() and (t.rms_e <= t.max_abs_e + 1e-12).all()
    assert (a.max_abs_jerk < 20).all() and (a.max_abs_a_lat < 6).all()
    s = summarize(t)
    assert set(s.controller) == {"offset", "pure-pursuit"} and (s.completion_rate == 1).all()
    # the summary's path_dev is the lane-true bound's (drivable lanes, 2 cm); sharp lanes apart
    assert (s.max_path_dev <= 0.02).all() and "max_path_dev_sharp" in s


def test_random_routes_are_long_valid_and_deterministic():
    net = load_network(bundled_config("urban").parent / "urban.net.xml")
    r1 = generate_routes(net, 4, seed=5)
    r2 = generate_routes(net, 4, seed=5)
    assert [r.edges for r in r1] == [r.edges for r in r2]
    for r in r1:
        assert r.length >= 300 and r.n_junctions >= 3 and len(set(r.edges)) == len(r.edges)
        net.lane_sequence(r.edges, 0)  # connected lane by lane
    rb = load_network(bundled_networks_dir() / "roundabout" / "roundabout.net.xml")
    assert generate_routes(rb, 2, seed=1)[0].via_roundabout


def test_routes_from_file_takes_the_vehicles():
    d = bundled_networks_dir() / "urban"
    net = load_network(d / "urban.net.xml")
    routes = routes_from_file(net, d / "urban.rou.xml")
    ego = [r for r in routes if r.source == "ego"]
    assert ego and ego[0].edges == ("w1_c01", "c01_c11", "c11_c12", "c12_c22", "c22_e2")


def test_comfort_filter_constant_turn_has_no_jerk():
    t = np.arange(0, 20, 0.1)
    a, j = comfort_signals(t, np.full(len(t), 10.0), np.full(len(t), 0.05), l=2.57)
    assert np.allclose(a, 100 * math.tan(0.05) / 2.57) and np.abs(j).max() < 1e-9
    # a step in steering: the 0.5 Hz filter spreads it, so the jerk stays bounded
    g = np.where(t > 10, 0.05, 0.0)
    a, j = comfort_signals(t, np.full(len(t), 10.0), g, l=2.57)
    assert abs(a[-1] - 100 * math.tan(0.05) / 2.57) < 0.05 and np.abs(j).max() < 4.0


def test_segment_metrics_classes():
    n = 100
    f = pd.DataFrame({"t": np.arange(n) * 0.1, "veh_id": "x", "x": np.arange(n), "y": 0.0, "psi": 0.0,
                      "s": np.arange(n), "e": np.where(np.arange(n) < 50, 0.1, -0.3), "theta": 0.0,
                      "theta0": 0.0, "kappa": np.where(np.arange(n) < 50, 0.0, 0.03), "gamma": 0.0,
                      "gamma_ff": 0.0, "gamma_fb": 0.0, "v": 10.0,
                      "lane_id": ["a_0"] * 50 + [":j_0_0"] * 50, "lane_lat": 0.0})
    rows = {r["segment"]: r for r in segment_metrics(f, 2.57, roundabout_lanes={":j_0_0"})}
    assert set(rows) == {"all", "straight", "curve", "curve:0.01-0.05", "junction", "roundabout"}
    assert rows["straight"]["max_abs_e"] == pytest.approx(0.1)
    assert rows["junction"]["rms_e"] == pytest.approx(0.3) and rows["junction"]["x_max_e"] == 50
    assert rows["all"]["rms_e"] == pytest.approx(math.sqrt((0.01 + 0.09) / 2))


def test_segment_comfort_columns_are_the_limits_against_the_closed_form():
    # 30 s at 15 m/s: straight, then a steady turn with a = v^2 tan(gamma)/l = 4 m/s^2 > 3,
    # then straight again; the filtered a_lat reaches the closed form on the turn, the worst
    # jerk sits at the turn's ends, and a = 4 fails UN R79's 3 m/s^2 only on the turn.
    l, v, dt = 2.57, 15.0, 0.05
    t = np.arange(0.0, 30.0, dt)
    a_turn = 4.0
    g_turn = math.atan(a_turn * l / v**2)
    turn = (t >= 10.0) & (t < 20.0)
    gamma = np.where(turn, g_turn, 0.0)
    n = len(t)
    f = pd.DataFrame({"t": t, "veh_id": "x", "x": v * t, "y": 0.0, "psi": 0.0, "s": v * t, "e": 0.0,
                      "theta": 0.0, "theta0": 0.0, "kappa": np.where(turn, a_turn / v**2, 0.0), "gamma": gamma,
                      "gamma_ff": gamma, "gamma_fb": 0.0, "v": v, "lane_id": ["a_0"] * n, "lane_lat": 0.0})
    rows = {r["segment"]: r for r in segment_metrics(f, l)}
    cur, st, al = rows["curve"], rows["straight"], rows["all"]
    from scipy.signal import butter, filtfilt

    b, a = butter(2, 0.5 / (0.5 / dt))  # the evaluation's filter, applied independently
    ref = filtfilt(b, a, v**2 * np.tan(gamma) / l, padlen=6)
    assert cur["worst_abs_a_lat"] == pytest.approx(np.abs(ref[turn]).max(), rel=1e-9)
    # the zero-phase Butterworth's step overshoots by a few per cent, never below the level
    assert a_turn <= cur["worst_abs_a_lat"] <= 1.05 * a_turn and not cur["a_lat_ok"]
    assert 10.0 < cur["t_worst_a_lat"] < 20.0 and cur["x_worst_a_lat"] == pytest.approx(v * cur["t_worst_a_lat"])
    assert st["worst_abs_a_lat"] < 3.0 and st["a_lat_ok"]  # the filter's tails stay under the limit here
    assert not al["a_lat_ok"] and al["worst_abs_a_lat"] == pytest.approx(cur["worst_abs_a_lat"])
    # the 0.5 Hz filter of a 4 m/s^2 step: jerk peaks near the step, same value both ends
    assert min(abs(al["t_worst_jerk"] - 10.0), abs(al["t_worst_jerk"] - 20.0)) < 1.0
    assert 0.0 < al["worst_abs_jerk"] < 5.0 and al["jerk_ok"]
    s = summarize(pd.DataFrame([{"net": "n", "controller": "c", "route_id": "r", "rms_e": 0.0, "max_abs_e": 0.0,
                                 "rms_lane_lat": 0.0, "p95_abs_lane_dev": 0.0, "path_dev": 0.0,
                                 "route_coverage": 1.0, "lane_departures": 0, "completed": True, **al}]))
    assert s.a_lat_ok_rate.iloc[0] == 0.0 and s.jerk_ok_rate.iloc[0] == 1.0


def test_errors_name_the_file(tmp_path, capsys):
    with pytest.raises(NetworkError, match="nope.net.xml"):
        resolve_network(str(tmp_path / "nope.net.xml"))
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge id=")
    assert main(["evaluate", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.net.xml" in err and len(err.splitlines()) == 1
    # a single straight road: no route crosses a junction -> a row saying so (issue 10:
    # one net without routes no longer aborts the evaluation of the others)
    t = evaluate(["paper/straight"], EvalOptions(routes=1), tmp_path, progress=False)
    assert len(t) == 1 and not t.completed.iloc[0] and "no drivable" in t.end_reason.iloc[0]


def test_cli_writes_table_and_figures(tmp_path, capsys):
    out = tmp_path / "eval.csv"
    rc = main(["evaluate", "roundabout", "--routes", "1", "--seed", "2", "--controller", "offset",
               "--out", str(out), "--plot-dir", str(tmp_path / "fig")])
    assert rc == 0
    t = pd.read_csv(out)
    # e (against the path) beside the lane-true columns (against the network's lanes)
    assert list(t.columns[:12]) == ["net", "route_id", "controller", "segment", "rms_e", "p95_abs_e",
                                    "max_abs_e", "rms_lane_dev", "p95_abs_lane_dev", "max_abs_lane_dev",
                                    "path_dev", "completed"]
    assert {"route_coverage", "lane_departures"} <= set(t.columns)
    assert (tmp_path / "fig" / "rms_e.png").exists() and (tmp_path / "fig" / "worst_roundabout.png").exists()
    assert "median_rms_e" in capsys.readouterr().out


# ------------------------------------------------------------------ hard geometry (tools/road_nets.py)
def _road_nets():
    import importlib.util
    from pathlib import Path as _P

    spec = importlib.util.spec_from_file_location("road_nets", _P(__file__).parents[1] / "tools" / "road_nets.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_uturn_route_is_refused_geometrically(tmp_path):
    rn_mod = _road_nets()
    net = load_network(rn_mod.uturn_net(tmp_path, gap=4.6))
    lp = net.lane_path(["east", "west"], 0)
    bad = [s for s in lp.sharp if not s.drivable_in_lane]
    assert len(bad) == 1 and "east -> west" in bad[0].describe()
    assert bad[0].needed_radius < bad[0].vehicle_radius  # tighter than the car turns
    routes = generate_routes(net, 4, seed=0, min_length=50.0, min_junctions=1)
    for r in routes:
        assert all((a, b) != ("east", "west") and (a, b) != ("back", "west") or a == "back"
                   for a, b in zip(r.edges, r.edges[1:]))
        assert "east" not in r.edges or "west" not in r.edges[r.edges.index("east"):]
    only = load_network(rn_mod.uturn_net(tmp_path / "only", through=False, name="only_uturn"))
    with pytest.raises(RouteError, match="--"):
        generate_routes(only, 2, seed=0, min_length=50.0, min_junctions=1)


def test_circuit_lap_is_a_valid_route(tmp_path):
    net = load_network(_road_nets().circuit_net(tmp_path, radius=60.0))
    from sumo_pf.sumo.routes import check_route as _check_route

    routes = generate_routes(net, 2, seed=0)  # default flags still find routes on a circuit
    assert routes and all(r.length >= 300.0 for r in routes)
    e = {x.getID(): x for x in net.net.getEdges()}
    # A -> B -> A by node ids, a lap by geometry: valid (the old node-id check refused it)
    assert _check_route(net, [e["north"], e["south"], e["north"]], lap=True)
    assert not _check_route(net, [e["north"], e["south"], e["north"]], lap=False)


def test_net_without_routes_is_a_row_and_names_come_from_folders(tmp_path):
    rn_mod = _road_nets()
    f = rn_mod.uturn_net(tmp_path / "lonely", through=False, name="net")
    en = resolve_network(str(f))
    assert en.name == "lonely"  # the stem 'net' says nothing: the folder does
    assert resolve_network(f"mine={f}").name == "mine"
    t = evaluate([str(f)], EvalOptions(routes=1, min_length=50.0, min_junctions=1), tmp_path / "w", progress=False)
    assert len(t) == 1 and not bool(t.completed.iloc[0])
    assert t.end_reason.iloc[0].startswith("no routes")


def test_lane_metrics_of_an_offset_trajectory_have_their_closed_forms(tmp_path):
    from sumo_pf.study.evaluate import lane_departures
    from sumo_pf.core.params import Vehicle

    veh = Vehicle()
    net = load_network(_road_nets().bend_net(tmp_path, radius=30.0, turn_deg=90.0, lead=100.0))
    lp = net.lane_path(["in", "bend", "out"], 0)
    s = np.arange(0.0, lp.length, 0.5)
    p = lp.path.evaluate(s)
    # A a constant delta left of the lane centre (the path is on it: a drivable bend)
    delta = np.where((s > 40) & (s < 60), 1.0, np.where((s > 130) & (s < 150), -1.0, 0.4))
    x, y = p.x - delta * np.sin(p.psi), p.y + delta * np.cos(p.psi)
    np.testing.assert_allclose(lp.lane_offset(x, y, s), delta, atol=0.03)
    assert np.max(np.abs(lp.path_offset(s))) <= 0.02
    # body 1.8 m wide in a 3.2 m lane: a corner is out when |delta| > 0.7 m -> two departures
    frame = pd.DataFrame({"t": s, "x": x, "y": y, "psi": p.psi, "s": s})
    assert lane_departures(frame, lp, veh) == 2
    frame0 = frame.assign(x=p.x - 0.6 * np.sin(p.psi), y=p.y + 0.6 * np.cos(p.psi))
    assert lane_departures(frame0, lp, veh) == 0
    # coverage: body from its rear bumper at the start to its front bumper at the end
    ahead = veh.rear_to_bumper - veh.d
    assert lp.route_coverage(veh.length - ahead, lp.length - ahead, veh) == pytest.approx(1.0, abs=1e-9)
    half = lp.route_coverage(veh.length - ahead, 0.5 * lp.length - ahead, veh)
    assert half == pytest.approx(0.5, abs=0.01)


def _offset_fb(frame, gains, vehicle):
    """The offset law's feedback steering [rad] on the logged observations of A."""
    from sumo_pf.core.controllers import Observation, make_controller

    obs = Observation(x=frame.x.to_numpy(), y=frame.y.to_numpy(), psi=frame.psi.to_numpy(), v=frame.v.to_numpy(),
                      s=frame.s.to_numpy(), e=frame.e.to_numpy(), theta=frame.theta.to_numpy(),
                      kappa=frame.kappa.to_numpy(), path=None)
    return make_controller("offset", gains).steer(obs, vehicle).gamma_fb


def test_run_by_default_steers_with_gains_designed_for_the_ego_not_table_1(tmp_path, capsys):
    import re

    from sumo_pf.core.params import Actuator, Gains, Sensor, Vehicle
    from sumo_pf.core.stability import design_gains, design_speeds

    out = tmp_path / "run.csv"
    assert main(["run", "roundabout", "--end", "60", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    m = re.search(r"gains of ego: designed for ([\d.]+)-([\d.]+) m/s: k1=(\S+) k2=(\S+)", text)
    assert m, text
    v_lo, v_top, k1, k2 = (float(x) for x in m.groups())
    # the design for the ego's vehicle, top speed, ideal stages and the run's 0.05 s step,
    # redone here from the functions of the analysis
    des = design_gains(Vehicle(), design_speeds(v_top), Actuator(), Sensor(), 0.05)
    assert des.speeds[0] == pytest.approx(v_lo, rel=1e-3) and 8.0 < v_top <= 31.0
    assert (k1, k2) == (pytest.approx(des.gains.k1, rel=1e-3), pytest.approx(des.gains.k2, rel=1e-3))
    # and these gains, not Table I's, made the logged feedback steering
    df = pd.read_csv(out)
    df = df[df.veh_id == "ego"]
    # the law's wrapper bound uses the speed of the step it steers (the next row's v)
    df = df.assign(v=df.v.shift(-1)).iloc[:-1]
    df = df[df.v > 1.0]
    fb = df.gamma_fb.to_numpy()
    assert np.abs(fb).max() > 1e-4  # there is feedback to tell the gains apart
    designed = _offset_fb(df, des.gains, Vehicle())
    table1 = _offset_fb(df, Gains(), Vehicle())
    err_d, err_t = np.abs(designed - fb).max(), np.abs(table1 - fb).max()
    assert err_d < 1e-4 * np.abs(fb).max()  # the log's CSV precision
    assert err_t > 100.0 * err_d and err_t > 0.05 * np.abs(fb).max()


def test_paper_noise_through_sumo_has_the_kinematic_backends_noise_physics():
    # The same study through SUMO: starting on the path, 0.5 deg white heading noise every
    # 0.01 s step reaches the steering as on the kinematic backend (the noise streams
    # differ: the rms steering rate, from ~500 samples each, agrees within its spread);
    # without noise the ego stays on the path on both.
    from sumo_pf.core.params import Scenario
    from sumo_pf.study.paper import noise_study

    scen = Scenario(duration=10.0)
    kw = dict(controllers=("offset",), scenario=scen, dt=0.01, realisations=1)
    sumo = {r["sigma_deg"]: r for r in noise_study((0.0, 0.5), backend="sumo", **kw)}
    kin = {r["sigma_deg"]: r for r in noise_study((0.0, 0.5), backend="kinematic", **kw)}
    assert sumo[0.0]["rms_e_m"] < 0.02 and kin[0.0]["rms_e_m"] < 0.02
    assert sumo[0.5]["rms_rate_deg_s"] == pytest.approx(kin[0.5]["rms_rate_deg_s"], rel=0.15)
    assert sumo[0.5]["rms_rate_deg_s"] > 20.0 * max(sumo[0.0]["rms_rate_deg_s"], 0.1)
