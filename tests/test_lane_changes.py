"""Issue 11 item 4: lane changes from SUMO's lane-change model.

Scenarios from tools/build_scenarios.py (networks/scenarios/overtake, strategic): a slow car
ahead on a two-lane road (SUMO's model passes it: speed gain), and a left turn made from
lane 1 only behind two short edges (the strategic change must be made on the long edge).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sumo_pf.core.params import ParameterError
from sumo_pf.sumo.backend import LANE_CHANGE_BITS as B, open_backend
from sumo_pf.sumo.lanechange import LaneChangeOptions, wish_of
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.scenario import ScenarioFiles

ROOT = Path(__file__).resolve().parents[1] / "networks" / "scenarios"
DT = 0.1


def _files(name):
    return ScenarioFiles.from_files(ROOT / name / "net.net.xml", [ROOT / name / "routes.rou.xml"])


def _args(name, log=None):
    args = list(_files(name).sumo_args) + ["--step-length", str(DT), "--no-step-log", "true"]
    return args + (["--message-log", str(log)] if log else [])


def reference_trip(name):
    """The ego's trip [s] and the lanes it used, driven by SUMO itself."""
    lanes, dep = set(), None
    with open_backend("libsumo", _args(name)) as sim:
        while sim.min_expected_number() > 0 and sim.time < 300:
            sim.step()
            if "ego0" in sim.departed_ids():
                dep = sim.time
            if "ego0" in sim.arrived_ids():
                return sim.time - dep, lanes
            if "ego0" in sim.vehicle_ids():
                lanes.add(sim.get_lane_id("ego0"))
    raise AssertionError("ego0 did not arrive")


def drive(name, lane_change, log=None):
    """ego0 driven by sumo_pf: (summary, log frame, the loop, its last lane path: read off the
    ego while it drives)."""
    rows = []
    net = load_network(ROOT / name / "net.net.xml")
    path = None
    with open_backend("libsumo", _args(name, log)) as sim:
        loop = StepLoop(sim, net, EgoSelector(ids=frozenset({"ego0"})),
                        LoopOptions(end=300.0, lane_change=lane_change), sink=rows.append, warn=lambda m: None)
        try:
            while not loop.finished(stop_when_egos_done=True):
                loop.step()
                if "ego0" in loop.egos:
                    path = loop.egos["ego0"].lane_path
        finally:
            loop.finish_all()
        res = loop.result()
    frame = pd.concat([pd.DataFrame({k: np.asarray(v) for k, v in r.items()}) for r in rows], ignore_index=True)
    (ego,) = res.egos
    return ego, frame, loop, path


def test_wish_is_a_direction_with_a_reason_not_blocked():
    assert wish_of(B.left | B.speed_gain, 1).reasons == ("speed_gain",)
    assert wish_of(B.right | B.keep_right, -1).direction == -1
    assert wish_of(B.left | B.strategic | B.urgent, 1).reasons == ("strategic", "urgent")
    assert wish_of(B.left | B.speed_gain | B.blocked, 1) is None  # blocked: no change now
    assert wish_of(B.left, 1) is None  # a direction without a reason
    assert wish_of(B.right | B.speed_gain, 1) is None  # the other direction
    with pytest.raises(ParameterError, match="lane_change must be one of"):
        LaneChangeOptions("maybe")


def test_strategic_change_is_planned_on_the_long_edge_for_the_whole_route():
    """The left turn needs lane 1 at the end of BJ (21 m), behind AB (25 m): the route's plan
    changes on WA (400 m) with a full 60 m blend, not on the short edge before the turn."""
    net = load_network(ROOT / "strategic" / "net.net.xml")
    lp = net.lane_path(["WA", "AB", "BJ", "JN"], 0)
    ((a, b),) = lp.blends
    assert b < 400.0 and b - a == pytest.approx(60.0, abs=0.5)
    assert [p.lane_id for p in lp.pieces if not p.internal] == ["WA_0", "WA_1", "AB_1", "BJ_1", "JN_0"]


def test_replanned_blend_is_c2_with_the_quintic_curvature():
    """A re-plan's blend (two on one edge: out and back) is the quintic smoothstep: curvature
    continuous and at most 5.7735 w / L^2 (its closed-form peak), on the lane centre outside."""
    net = load_network(ROOT / "overtake" / "net.net.xml")
    lp = net.lane_path(["WE"], 0, {0: [(1, 100.0, 160.0), (0, 300.0, 360.0)]})
    s = np.linspace(0.0, lp.length, 7001)
    k = lp.path.evaluate(s).kappa
    w = 3.2  # lane width = centre distance
    assert np.max(np.abs(k)) == pytest.approx(5.7735 * w / 60.0**2, rel=0.02)
    assert np.max(np.abs(np.diff(k))) < 1e-4  # no curvature step (0.1 m samples)
    assert np.max(np.abs(lp.path_offset(s[~lp.in_lane_change(s)]))) < 0.01
    assert [p.lane_id for p in lp.pieces] == ["WE_0", "WE_1", "WE_0"]


def test_ego_passes_the_slow_car_like_sumo_and_stays_behind_without_lane_changes():
    t_ref, lanes_ref = reference_trip("overtake")
    assert "WE_1" in lanes_ref  # SUMO's own driver passes on the left
    ego, frame, loop, final = drive("overtake", "sumo")
    assert ego.completed
    trip = ego.end_time - ego.depart_time
    assert abs(trip - t_ref) <= 0.1 * t_ref, (trip, t_ref)
    assert (frame.lane_id == "WE_1").any() and frame.lane_id.iloc[-1] == "WE_0"  # out and back (keep right)
    # lane_dev follows the re-planned lanes: small outside the blends of the final path
    made = list(loop.lane_changer.made)
    assert [(r.from_lane, r.to_lane, r.kind) for r in made] == [(0, 1, "change"), (1, 0, "change")]
    assert "speed_gain" in made[0].reasons and "keep_right" in made[1].reasons
    assert loop.lane_changer.counts == {"change": 2, "abort": 0}
    assert len(final.blends) == 2
    out = ~final.in_lane_change(frame.s.to_numpy())
    assert np.abs(frame.lane_dev.to_numpy()[out]).max() < 0.05
    assert np.abs(frame.e).max() < 0.05  # the path swap is no jump for the controller
    from sumo_pf.study.evaluate import segment_metrics

    seg = {r["segment"]: r for r in segment_metrics(frame, 2.5, lane_path=final)}
    assert "lane_change" in seg and seg["straight"]["max_abs_lane_dev"] < 0.05
    ego_none, frame_none, _, _ = drive("overtake", "none")
    assert not (frame_none.lane_id == "WE_1").any()
    assert ego_none.end_time - ego_none.depart_time > 1.5 * t_ref  # stuck behind the 4 m/s car


def test_strategic_change_reaches_the_turn_lane_in_time_without_warnings(tmp_path):
    log = tmp_path / "messages.log"
    ego, frame, _, _ = drive("strategic", "sumo", log)
    assert ego.completed
    lanes = frame.lane_id.tolist()
    k = lanes.index(":J_1_0")
    assert lanes[k - 1] == "BJ_1"  # on the turn lane before the junction
    assert "AB_1" in lanes and "AB_0" not in lanes and "BJ_0" not in lanes
    text = log.read_text()
    for bad in ("emergency stop", "no connection", "teleport"):
        assert bad not in text.lower(), text


@pytest.mark.parametrize("flag, changes", [((), True), (("--lane-change", "none"), False)])
def test_cli_net_runs_change_lanes_by_default(tmp_path, capsys, flag, changes):
    """``sumo-pf run --net/--routes`` takes SUMO's lane changes unless told ``none``."""
    from sumo_pf.app.cli import main

    out = tmp_path / "log.csv"
    sc = ROOT / "overtake"
    assert main(["run", "--net", str(sc / "net.net.xml"), "--routes", str(sc / "routes.rou.xml"), "--ego", "ego0",
                 "--step-length", "0.1", "--end", "30", "--out", str(out), *flag]) == 0
    lanes = set(pd.read_csv(out).lane_id)
    assert ("WE_1" in lanes) == changes


def test_cooperative_change_makes_room_like_sumo():
    """The right lane ends: SUMO's own driver moves the ego from the middle lane to the left one
    to let the merging cars in (a cooperative wish, the ego's own route needs no change); the
    sumo_pf ego does the same, and keeps the middle lane with lane changes off."""
    _, lanes_ref = reference_trip("cooperative")
    assert "WM_2" in lanes_ref
    ego, frame, loop, _ = drive("cooperative", "sumo")
    assert ego.completed
    first = loop.lane_changer.made[0]
    assert (first.from_lane, first.to_lane) == (1, 2) and "cooperative" in first.reasons
    assert "WM_2" in set(frame.lane_id) and frame.lane_id.iloc[-1] == "ME_1"
    _, frame_none, _, _ = drive("cooperative", "none")
    assert "WM_2" not in set(frame_none.lane_id)


def _drive_abort(abort, log):
    """ego0 on the abort scenario (abort re-check on or off): (summary, frame, loop, samples of
    (t, SUMO's lane of ego0, x of ego0 minus x of the car beside) while both drive)."""
    from sumo_pf.sumo.lanechange import LaneChanger

    rows, beside = [], []
    net = load_network(ROOT / "abort" / "net.net.xml")
    with open_backend("libsumo", _args("abort", log) + ["--collision.check-junctions", "true"]) as sim:
        loop = StepLoop(sim, net, EgoSelector(ids=frozenset({"ego0"})), LoopOptions(end=120.0, lane_change="sumo"),
                        sink=rows.append, warn=lambda m: None)
        loop.lane_changer = LaneChanger(net, LaneChangeOptions("sumo", abort=abort))
        try:
            while not loop.finished(stop_when_egos_done=True):
                loop.step()
                ids = set(sim.vehicle_ids())
                if {"ego0", "beside"} <= ids:
                    beside.append((sim.time, sim.get_lane_id("ego0"),
                                   sim.get_position("ego0")[0] - sim.get_position("beside")[0]))
        finally:
            loop.finish_all()
        res = loop.result()
    frame = pd.concat([pd.DataFrame({k: np.asarray(v) for k, v in r.items()}) for r in rows], ignore_index=True)
    (ego,) = res.egos
    return ego, frame, loop, beside


def test_change_is_aborted_when_a_car_arrives_beside_in_the_blend(tmp_path):
    """Behind the slow car the model asks for the left lane (speed gain) once the fast car has
    passed; while the ego blends out, a car enters the left lane beside it (t = 10.6 s) and
    the model's state for the left turns blocked. The change is aborted: the ego returns to
    its lane on a C2 path from where it is (no jump: |e| stays at the controller's few cm),
    at most 0.45 of the lane-centre distance out, its copy never on the left lane while the
    car is beside it; the change is made again once that car has gone on, and no vehicle
    brakes hard or collides. Without the re-check the blend goes on into that car's lane."""
    log = tmp_path / "abort.log"
    ego, frame, loop, beside = _drive_abort(True, log)
    assert ego.completed
    made = list(loop.lane_changer.made)
    assert [(r.from_lane, r.to_lane, r.kind) for r in made[:3]] == [(0, 1, "change"), (1, 0, "abort"), (0, 1, "change")]
    assert "speed_gain" in made[1].reasons and 10.6 <= made[1].time <= 11.6
    assert loop.lane_changer.counts["abort"] == 1
    during = frame[(frame.t >= made[0].time) & (frame.t < made[2].time)]
    out = np.abs(during.lane_dev.to_numpy())
    assert 0.1 < out.max() <= 0.45 * 3.2 + 0.02, out.max()  # it had started; it stays nearer its own lane
    assert out[-1] < 0.02  # back on the lane centre before it tries again
    assert np.abs(frame.e).max() < 0.05
    alongside = [lane for t, lane, dx in beside if abs(dx) < 15.0 and t < made[2].time]
    assert alongside and set(alongside) == {"WE_0"}
    text = log.read_text()
    for bad in ("collision", "emergency braking", "emergency stop", "teleport"):
        assert bad not in text.lower(), text
    _, _, loop_off, beside_off = _drive_abort(False, tmp_path / "off.log")
    assert loop_off.lane_changer.counts["abort"] == 0
    # without it the blend goes on into the left lane, the car just ahead (30 m at the crossing)
    assert any(lane == "WE_1" and t < made[2].time for t, lane, _ in beside_off)


def test_abort_path_continues_the_blend_c2_and_returns_within_the_peak():
    """abort_path: the path with the change up to the abort point (same offset, heading and
    curvature there: the ego on it stays on it), then a quintic back to the origin lane's
    centre, curvature continuous, peak within the bound; None once no return fits."""
    from sumo_pf.sumo.lanechange import abort_path

    net = load_network(ROOT / "overtake" / "net.net.xml")
    change = net.lane_path(["WE"], 0, {0: [(1, 100.0, 160.0)]})
    base = net.lane_path(["WE"], 0)
    ((a, e),) = change.blends
    w = 3.2
    for s_ab, bounded in ((105.0, True), (115.0, True), (122.0, True), (127.0, False)):
        ab = abort_path(base, a, e, s_ab, w, 0.45, 20.0)
        if not bounded:
            assert ab is None  # the blend is 0.58 of the way out there: committed
            continue
        s = np.linspace(0.0, ab.path.length, 14001)
        p = ab.path.evaluate(s)
        off = base.lane_offset(p.x, p.y, s)
        assert 0.0 <= off.max() <= 0.45 * w + 1e-3 and abs(off[-1]) < 1e-6
        # C2: the curvature has no step (its largest change between samples halves with the spacing)
        k2 = ab.path.evaluate(np.linspace(0.0, ab.path.length, 28001)).kappa
        assert np.max(np.abs(np.diff(k2))) < 0.6 * np.max(np.abs(np.diff(p.kappa)))
        sc = np.linspace(a, s_ab, 40)
        pc, pa = change.path.evaluate(sc), ab.path.evaluate(sc)
        assert np.hypot(pc.x - pa.x, pc.y - pa.y).max() < 0.01  # the change's own path up to the abort
        assert np.abs(pc.kappa[-1] - pa.kappa[-1]) < 2e-3
        assert [pc.lane_id for pc in ab.pieces] == ["WE_0"] and ab.in_lane_change(np.array([s_ab]))[0]


def test_a_change_replans_the_route_from_its_edge_on_the_same_path_ahead():
    """A change's path covers the route from the edge of the change on (the route behind is
    not planned again): ahead of that edge it is the whole route's path with the same change,
    to the sub-millimetre of the two polylines' own resampling, on the same lanes with the
    same blend; the route coverage carried over from the old path (``before``) makes a drive
    over both paths one whole route."""
    net = load_network(Path(__file__).resolve().parents[1] / "networks" / "urban" / "urban.net.xml")
    route = ["w0_c00", "c00_c10", "c10_c20", "c20_e0"]
    base = net.lane_path(route, 0)
    k = 2  # the change on the third edge, from the lane the path is on there
    first = next(p for p in base.pieces if p.route_index == k and not p.internal)
    change = (1 - first.lane_index, 50.0, 110.0)
    whole = net.lane_path(route, 0, {k: [change]})
    part = net.lane_path(route[k:], first.lane_index, {0: [change]})
    s_cut = next(p.s_start for p in whole.pieces if p.route_index == k and not p.internal)
    assert abs(s_cut - first.s_start) < 1e-3  # the two paths agree up to the change's edge
    assert [(p.lane_id, p.route_index + k, p.internal) for p in part.pieces] == \
        [(p.lane_id, p.route_index, p.internal) for p in whole.pieces if p.s_start >= s_cut - 1e-9]
    assert len(part.blends) == 1 and len(whole.blends) == 1
    assert np.allclose(np.array(part.blends[0]) + s_cut, whole.blends[0], atol=5e-3)
    assert abs(part.length + s_cut - whole.length) < 5e-3
    s = np.linspace(20.0, part.length, 2000)  # away from the part's pinned start
    p = part.path.evaluate(s)
    w = whole.path.project(p.x, p.y, s_guess=s + s_cut, window=10.0)
    assert np.max(np.abs(w.e)) < 1e-3, np.max(np.abs(w.e))
    # lane-true on its own lanes, as the whole route's path (outside the blend)
    out = ~part.in_lane_change(s) & ~part.in_sharp_lane(s, 1.0)
    assert np.max(np.abs(part.path_offset(s[out]))) < 0.02
    # route coverage over the two paths: the whole route's
    from sumo_pf.core.params import Vehicle

    veh = Vehicle()
    ahead = veh.rear_to_bumper - veh.d
    before = (whole.lane_length_covered(0.0, s_cut), whole.lane_length_covered(0.0, s_cut))
    assert before[0] > 300.0
    cov = part.route_coverage(0.0, part.length - ahead, veh, before=before)
    assert cov == pytest.approx(whole.route_coverage(veh.length - ahead, whole.length - ahead, veh), abs=1e-3)
    assert cov == pytest.approx(1.0, abs=2e-3)
    half = part.route_coverage(0.0, 0.0, veh, before=(0.5 * before[1], before[1]))
    expect = (0.5 * before[1] + part.lane_length_covered(0.0, ahead)) / (before[1] + part.lane_length)
    assert half == pytest.approx(expect, abs=1e-12)  # the front bumper is ``ahead`` of A


def _split_run(tmp_path, mode, cooperate=True, small_max=None, car_pos=10.0):
    """tools/road_nets.py split: the ego departs on lane 0 of ``in`` beside a car on lane 1
    (``car_pos`` [m]; the ego at 10 m), both at the speed limit; its route goes on from lane 1
    only. Returns (end time of the ego's trip [s], emergency brakings of all vehicles, SUMO's
    collisions, the changer, the ego's lane changes in SUMO's lane-change state terms)."""
    from sumo_pf.sumo.safety import read_safety, safety_args

    from test_evaluate import _road_nets

    net = _road_nets().split_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   + "".join(f'<vehicle id="{v}" type="t" depart="0" departLane="{k}" departPos="{p}" '
                             'departSpeed="max"><route edges="in on"/></vehicle>'
                             for v, k, p in (("ego", 0, 10.0), ("car", 1, car_pos)))
                   + "</routes>")
    log = tmp_path / f"log_{mode}.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", str(DT), "--no-step-log", "true", *safety_args(log)]
    with open_backend("libsumo", args) as sim:
        if mode == "alone":  # the reference: the same two cars driven by SUMO
            end = None
            while sim.min_expected_number() > 0 and sim.time < 60.0:
                sim.step()
                if end is None and "ego" in sim.arrived_ids():
                    end = sim.time
            changer = None
        else:
            loop = StepLoop(sim, load_network(net, line_store=None), EgoSelector(ids=frozenset({"ego"})),
                            LoopOptions(longitudinal="sumo", lane_change=mode, lane_change_cooperate=cooperate, end=60.0),
                            warn=lambda m: None)
            if small_max is not None:
                loop.small_max = small_max
            res = loop.run()
            (ego,) = res.egos
            assert ego.end_reason == "arrived"
            end, changer = ego.end_time, loop.lane_changer
    safety = read_safety(log)
    return end, safety.emergency_brakings(), safety.collisions, changer


@pytest.mark.parametrize("mode,small_max,car_pos", [("none", None, 10.0), ("sumo", None, 10.0), ("none", 0, 10.0)])
def test_the_route_plans_lane_change_is_led_by_sumos_strategic_model(tmp_path, mode, small_max, car_pos):
    """A route-plan change into a lane where a car drives alongside, level with the ego. SUMO
    alone: its LC2013 asks the car to let the ego in (the car slows to 11.1 m/s) and changes
    without an emergency braking. The ego's blind blend (no
    ``cooperate``) cut in and the car braked at 9 m/s^2 (the negative-gap cut-ins of the
    Hamburg run). Led by SUMO's model (the copy's strategic wish kept, the blend started when
    SUMO's state says the lane is free): no emergency braking, no collision, the ego's trip
    within 10 % of SUMO's (the few-ego float step and the array step, small_max 0)."""
    t_ref, eb_ref, coll_ref, _ = _split_run(tmp_path / "alone", "alone", car_pos=car_pos)
    assert eb_ref == 0 and not coll_ref and t_ref is not None
    _, eb_blind, _, _ = _split_run(tmp_path / "blind", mode, cooperate=False, car_pos=car_pos)
    assert eb_blind >= 1  # the case arises without it
    end, eb, coll, changer = _split_run(tmp_path / "coop", mode, small_max=small_max, car_pos=car_pos)
    assert eb == 0 and not coll
    assert abs(end - t_ref) <= 0.1 * t_ref, (end, t_ref)
    route = [r for r in changer.made if r.kind == "route"]
    assert route and route[0].from_lane == 0 and route[0].to_lane == 1  # started early, when SUMO said free


def test_route_change_options_are_validated():
    with pytest.raises(ParameterError, match="postpone_time"):
        LaneChangeOptions(postpone_time=-1.0)


def test_a_change_on_a_later_edge_keeps_the_log_along_the_route(tmp_path):
    """tools/road_nets.py split with a 150 m two-lane edge ``pre`` before ``in``: the route plan's
    change is on the route's second edge, so the re-planned path starts there (Replan.s_cut is
    that edge's start on the old path). The log's ``s`` goes on along the route (Ego.s_offset):
    it never steps back and grows by the distance driven, so the admission path's segments
    (``evaluate``) still read it; the ego completes its route (the coverage carried over)."""
    from test_evaluate import _road_nets

    net = _road_nets().split_net(tmp_path, pre=150.0)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   '<vehicle id="ego" type="t" depart="0" departLane="0" departPos="0" departSpeed="max">'
                   '<route edges="pre in on"/></vehicle></routes>')
    rows = []
    with open_backend("libsumo", ["-n", str(net), "-r", str(rou), "--step-length", str(DT), "--no-step-log",
                                  "true"]) as sim:
        loop = StepLoop(sim, load_network(net, line_store=None), EgoSelector(ids=frozenset({"ego"})),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=60.0), sink=rows.append,
                        warn=lambda m: None)
        last = None
        while not loop.finished(stop_when_egos_done=True):
            loop.step()
            if "ego" in loop.egos:
                last = loop.egos["ego"].lane_path
        loop.finish_all()
        res = loop.result()
    (ego,) = res.egos
    assert ego.completed and ego.route_coverage >= 0.99, (ego.end_reason, ego.route_coverage)
    made = [r for r in loop.lane_changer.made if r.kind in ("route", "postpone")]
    assert made and made[0].edge_id == "in"
    assert last is not None and last.route[0] == "in"  # the path of the change starts on its edge
    s = np.concatenate([np.asarray(r["s"]) for r in rows])
    v = np.concatenate([np.asarray(r["v"]) for r in rows])
    ds = np.diff(s)
    assert ds.min() > -1e-6, ds.min()  # never back (the new path's s is offset by the route behind)
    # each step's advance is the step's distance along the path (the blend's few cm of extra
    # arc length aside: a step of a 60 m blend over 3.2 m is at most 0.3 % longer)
    # (from the third row on: the first two are the admission's, before the first pose is driven)
    err = np.abs(ds - v[:-1] * DT)[2:]
    assert err.max() < 0.01 * 14.0 * DT + 0.05, err.max()
    base = load_network(net, line_store=None).lane_path(["pre", "in", "on"], 0)
    assert abs(s[-1] - base.length) < 5.0  # the end of the route, in the admission path's coordinates
    # the coverage carried over is the one the admission path gives for the log's span
    from sumo_pf.core.params import Vehicle

    veh = Vehicle()
    ahead = veh.rear_to_bumper - veh.d
    lo, hi = max(s[0] + ahead - veh.length, 0.0), min(s[-1] + v[-1] * DT + ahead, base.length)
    assert ego.route_coverage == pytest.approx(base.lane_length_covered(lo, hi) / base.lane_length, abs=2e-3)
