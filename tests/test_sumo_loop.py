"""SUMO in the loop: real libsumo / TraCI, bundled networks."""

import numpy as np
import pytest

from sumo_pf.study.paper import run_paper
from sumo_pf.study.paper_sumo import run_paper_sumo
from sumo_pf.sumo.run import RunRequest, run_sumo
from sumo_pf.core.params import Scenario
from sumo_pf.sumo.loop import EgoSelector, LoopOptions
from sumo_pf.sumo.scenario import ScenarioFiles, bundled_config, bundled_networks_dir

pytestmark = pytest.mark.sumo

EGO_TYPE = """<vType id="ego_car" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0"/>
<vType id="car" vClass="passenger" length="4.5" minGap="2.5" maxSpeed="30" speedFactor="1" speedDev="0"/>"""


def _routes(tmp_path, body):
    f = tmp_path / "r.rou.xml"
    f.write_text(f"<routes>\n{EGO_TYPE}\n{body}\n</routes>\n")
    return f


@pytest.mark.parametrize("name", ["circle", "varying"])
def test_sumo_backend_reproduces_kinematic_backend(name):
    scen = Scenario(duration=40.0)
    for ctrl in ("offset", "rear-axle"):
        _, kin = run_paper(name, controller=ctrl, scenario=scen, dt=0.05)
        _, sumo = run_paper_sumo(name, controller=ctrl, scenario=scen, dt=0.05)
        a, b = kin[0].result, sumo[0].result
        assert len(a.t) == len(b.t)
        # Same start (e0 = -10 m), same closed loop: the lane centre (SUMO keeps shapes to 0.01 m,
        # smoothed by the path) is the paper path to ~1 mm, so the trajectories agree to that
        # (measured: 1.3e-3 m over the run, 2e-4 m late; bounds 2x).
        assert b["e"][0, 0] == pytest.approx(-10.0, abs=1e-6)
        assert np.abs(a["e"][:, 0] - b["e"][:, 0]).max() < 2.5e-3
        late = a.t > 20
        assert np.abs(b["e"][late, 0]).max() == pytest.approx(np.abs(a["e"][late, 0]).max(), abs=5e-4)


def test_ego_through_signalised_junctions_reaches_route_end(capfd):
    files = ScenarioFiles.from_config(bundled_config("urban"))
    req = RunRequest(files, EgoSelector(ids=frozenset({"ego"})), LoopOptions(), step_length=0.1)
    res, frame = run_sumo(req, keep_rows=True)
    (ego,) = res.egos
    assert ego.completed and ego.end_reason == "arrived"
    assert ego.rms_e < 0.1 and ego.max_abs_e < 0.5
    assert frame.lane_id.str.startswith(":").any()  # it drove through internal junction lanes
    assert frame.lane_id.nunique() >= 6
    # The route has a left and a right turn: heading changes by about +-90 deg twice.
    psi = np.unwrap(frame.psi.to_numpy())
    assert abs(psi.max() - psi.min()) > np.radians(80)
    err = capfd.readouterr().err
    # SUMO raised no warning about the ego, but for emergency brakings read from its pose where
    # its true speed braked within decel (sumo.safety.pose_brakings: the path's turn through a
    # junction off SUMO's internal lane)
    from sumo_pf.sumo.safety import parse_message_log

    rep = parse_message_log(err)
    pose = rep.pose_brakings("ego", frame.t.to_numpy(), frame.v.to_numpy(), 4.5)
    assert pose == rep.of("ego").emergency_brakings
    rest = [ln for ln in err.splitlines() if "Vehicle 'ego'" in ln and "performs emergency braking" not in ln]
    assert not rest, err


def test_follower_brakes_for_slow_ego(tmp_path):
    net = bundled_networks_dir() / "paper" / "straight.net.xml"
    routes = _routes(tmp_path, """
<vehicle id="ego" type="ego_car" depart="0" departLane="3" departPos="60" departSpeed="8"><route edges="path"/></vehicle>
<vehicle id="follower" type="car" depart="0" departLane="3" departPos="0" departSpeed="20"><route edges="path"/></vehicle>""")
    files = ScenarioFiles.from_files(net, [routes])
    opts = LoopOptions(longitudinal="constant", speed=8.0, end=40.0)
    req = RunRequest(files, EgoSelector(ids=frozenset({"ego"})), opts, step_length=0.1,
                     extra_args=("--collision.action", "warn", "--lanechange.duration", "0"),
                     stop_when_egos_done=False)
    from sumo_pf.sumo.backend import open_backend
    from sumo_pf.sumo.loop import StepLoop
    from sumo_pf.sumo.network import load_network

    with open_backend("libsumo", req.sumo_args() + ["--lanechange-output", "/dev/null"]) as sim:
        loop = StepLoop(sim, load_network(net), req.selector, opts)
        speeds, gaps = [], []
        while sim.time < 40.0:
            loop.step()
            if "follower" in sim.vehicle_ids() and "ego" in loop.egos:
                sim.set_lane_change_mode("follower", 0)  # must stay behind, not overtake
                lead = sim.get_leader("follower", 200.0)
                if lead:
                    speeds.append(sim.get_speed("follower"))
                    gaps.append(lead[1])
                assert not sim.colliding_ids()
    assert speeds and min(gaps) > 0.0
    assert speeds[-1] == pytest.approx(8.0, abs=0.3)  # it settled to the ego's true speed


def test_several_egos_each_with_its_own_path(tmp_path):
    net = bundled_networks_dir() / "paper" / "varying.net.xml"
    routes = _routes(tmp_path, "\n".join(
        f'<vehicle id="ego{i}" type="ego_car" depart="{2 * i}" departLane="{i}" departPos="0" departSpeed="15">'
        f'<route edges="curve1 curve2 straight"/></vehicle>' for i in range(4)))
    files = ScenarioFiles.from_files(net, [routes])
    req = RunRequest(files, EgoSelector(types=frozenset({"ego_car"})), LoopOptions(end=200.0), step_length=0.1)
    res, frame = run_sumo(req, keep_rows=True)
    assert sorted(e.veh_id for e in res.egos) == [f"ego{i}" for i in range(4)]
    for e in res.egos:
        assert e.completed and e.max_abs_e < 0.05
    # Each ego follows its own lane: lane centres 3.5 m apart, SUMO's lane offset stays ~0.
    # (Only up to s = 950 m: the paper's path closes on itself, its final straight runs over
    # the first curve's lanes, and SUMO's own route matching may then pick those.)
    for i in range(4):
        g = frame[(frame.veh_id == f"ego{i}") & (frame.s < 950.0)]
        assert set(g.lane_id.str.rsplit("_", n=1).str[-1].astype(int)) == {i}
        # SUMO re-maps the bumper for a step or two where edges meet; the rest is on centre.
        assert g.lane_lat.abs().quantile(0.98) < 0.1


def test_traci_and_libsumo_give_the_same_trajectory():
    files = ScenarioFiles.from_config(bundled_config("roundabout"))
    frames = []
    for kind in ("libsumo", "traci"):
        req = RunRequest(files, EgoSelector(ids=frozenset({"ego"})), LoopOptions(end=45.0), backend=kind,
                         step_length=0.1, label=f"cmp_{kind}", stop_when_egos_done=False)
        frames.append(run_sumo(req, keep_rows=True)[1])
    a, b = frames
    assert len(a) == len(b) > 100
    for col in ("x", "y", "psi", "e", "gamma", "v"):
        assert np.abs(a[col].to_numpy() - b[col].to_numpy()).max() < 1e-9, col


def test_ego_removed_by_someone_else_is_recorded_and_the_others_go_on(tmp_path):
    from sumo_pf.sumo.backend import open_backend
    from sumo_pf.sumo.loop import StepLoop
    from sumo_pf.sumo.network import load_network

    net = bundled_networks_dir() / "paper" / "straight.net.xml"
    routes = _routes(tmp_path, "\n".join(
        f'<vehicle id="e{i}" type="ego_car" depart="0" departLane="{i}" departPos="0" departSpeed="20">'
        f'<route edges="path"/></vehicle>' for i in range(3)))
    files = ScenarioFiles.from_files(net, [routes])
    req = RunRequest(files, EgoSelector(types=frozenset({"ego_car"})), LoopOptions(end=30.0), step_length=0.1)
    with open_backend("libsumo", req.sumo_args()) as sim:
        loop = StepLoop(sim, load_network(net), req.selector, req.options)
        while sim.time < 30.0:
            loop.step()
            if abs(sim.time - 10.0) < 1e-6:
                sim.remove("e1", "vaporized")  # as another client or a collision would
        res = loop.run()
    by_id = {e.veh_id: e for e in res.egos}
    assert by_id["e1"].end_reason == "removed by SUMO" and not by_id["e1"].completed
    assert by_id["e0"].distance > 500 and by_id["e2"].distance > 500


def test_an_undrivable_route_leaves_that_ego_to_sumo_and_drives_the_others(tmp_path, monkeypatch):
    from sumo_pf.sumo.errors import RouteError
    from sumo_pf.sumo.network import RoadNetwork

    real = RoadNetwork.lane_path

    def picky(self, route, first_lane=0):
        if first_lane == 1:  # as if e1's route had no lane connection sumolib could follow
            raise RouteError("route edge 'path' has no connection to the next route edge")
        return real(self, route, first_lane)

    monkeypatch.setattr(RoadNetwork, "lane_path", picky)
    net = bundled_networks_dir() / "paper" / "straight.net.xml"
    routes = _routes(tmp_path, "\n".join(
        f'<vehicle id="e{i}" type="ego_car" depart="0" departLane="{i}" departPos="0" departSpeed="20">'
        f'<route edges="path"/></vehicle>' for i in range(3)))
    req = RunRequest(ScenarioFiles.from_files(net, [routes]), EgoSelector(types=frozenset({"ego_car"})),
                     LoopOptions(end=20.0), step_length=0.1)
    warnings = []
    res, _ = run_sumo(req, keep_rows=True, warn=warnings.append)
    by_id = {e.veh_id: e for e in res.egos}
    assert by_id["e1"].end_reason.startswith("not driven") and not by_id["e1"].completed
    assert any("e1 is left to SUMO" in w for w in warnings)
    assert by_id["e0"].distance > 300 and by_id["e2"].distance > 300


def test_write_back_auto_equals_route_match_and_keeps_the_route_index(capfd):
    """'auto' places the ego with SUMO's local match only where it equals the route match:
    the ego's own trajectory is the same either way, SUMO puts it on the same lanes, and
    on a looped route (the paper circle: three laps of q0..q3) SUMO's route index still
    counts the laps."""
    from sumo_pf.sumo.backend import open_backend
    from sumo_pf.sumo.loop import StepLoop
    from sumo_pf.sumo.network import load_network

    files = ScenarioFiles.from_config(bundled_config("urban"))
    # "follow": a speed that does not react to SUMO's reading of the written pose (with SUMO's own
    # driver, "sumo", the two matches' lane positions differ in the last digits, so do the speeds)
    runs = {m: run_sumo(RunRequest(files, EgoSelector(ids=frozenset({"ego"})),
                                   LoopOptions(write_back=m, longitudinal="follow"),
                                   step_length=0.1), keep_rows=True) for m in ("route", "auto")}
    (a,), (b,) = runs["route"][0].egos, runs["auto"][0].egos
    assert a.rms_e == b.rms_e and a.max_abs_e == b.max_abs_e and a.distance == b.distance
    fa, fb = runs["route"][1], runs["auto"][1]
    assert len(fa) == len(fb)
    # same lanes (also through the lane change: the hint switches lanes where the path crosses
    # the lane boundary), up to a step at the boundary itself
    assert (fa.lane_id.to_numpy() != fb.lane_id.to_numpy()).sum() <= 3
    assert "Vehicle 'ego'" not in capfd.readouterr().err

    net = bundled_networks_dir() / "paper" / "circle.net.xml"
    rn = load_network(net)
    lp = rn.lane_path(["q0", "q1", "q2", "q3"] * 3, 0)
    assert not lp.single_visit.any()  # every edge is visited three times
    assert rn.lane_path(["q0", "q1", "q2", "q3"], 0).single_visit.all()
    sumocfg = bundled_networks_dir() / "paper" / "circle.sumocfg"
    with open_backend("libsumo", ["-c", str(sumocfg), "--no-step-log", "true"]) as sim:
        loop = StepLoop(sim, rn, EgoSelector(), LoopOptions(longitudinal="constant", speed=20.0, write_back="auto"))
        idx = []
        while len(idx) < 2000 and (sim.min_expected_number() > 0 or loop.egos):
            loop.step()
            if loop.egos:
                idx.append(sim.get_route_index(next(iter(loop.egos))))
    assert np.all(np.diff(idx) >= 0) and max(idx) >= 5  # past the first lap, never back
