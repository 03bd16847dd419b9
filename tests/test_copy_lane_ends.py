"""SUMO's copy of an ego stays on its route where the pose written lies past the end of
its lane at a corner between two lanes (SumoDriver.write_back: the route match there)."""

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.driver import SumoDriver
from sumo_pf.sumo.loop import SMALL_MAX
from sumo_pf.sumo.safety import read_safety, safety_args

from test_evaluate import _road_nets

pytestmark = pytest.mark.sumo


def test_pose_past_a_lane_end_at_a_corner_keeps_the_copy_on_its_route(tmp_path):
    """tools/road_nets.py kink: ``in_0`` ends where the left turn's internal lane ``:j_1_0``
    starts 30 deg to the left of it, and the straight-on ``:j_0_0`` runs on from the same
    point. A pose 0.05 m past ``in_0``'s end and 0.2 m right of it (the corner's outer side)
    is past the end of both lanes of the route; SUMO's local match (keepRoute 2, the
    write-back's choice on an edge visited once) then put the copy on ``:j_0_0`` with the
    route ``in on`` (Hamburg: PKW410 off the road with a 2-edge route, an emergency stop).
    Written with the route match there, the copy stays on ``in up``, on ``:j_1_0``."""
    net = _road_nets().kink_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1"/>'
                   '<route id="r" edges="in up"/>'
                   '<vehicle id="e" type="t" route="r" depart="0" departPos="91.5" departSpeed="5"/></routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    seen = []
    with open_backend("libsumo", args) as sim:
        sim.step()
        drv = SumoDriver(sim)
        drv.prepare("e")
        # poses along in_0 at 5 m/s (0.5 m a step), then past its end on the corner's outer side
        for x, y, angle, edge in ((92.0, -0.05, 89.0, "in"), (92.5, -0.1, 88.0, "in"), (93.0, -0.13, 87.0, "in"),
                                  (93.5, -0.16, 85.0, "in"), (94.05, -0.2, 80.0, ":j_1")):
            now = sim.get_lane_id("e")
            drv.write_back(["e"], [5.0], [edge], [0], [x], [y], [angle], 2, 5.0, [now])
            sim.step()
            seen.append((sim.get_lane_id("e"), tuple(sim.get_route("e"))))
    assert seen[-1] == (":j_1_0", ("in", "up")), seen
    assert all(route == ("in", "up") for _, route in seen), seen
    assert sum(v.emergency_stops for v in read_safety(log).vehicles.values()) == 0, log.read_text()[-600:]


def test_a_copy_whose_route_sumo_cut_gets_it_back_on_the_next_edge(tmp_path):
    """SUMO's local match sets the route of a copy it maps onto another route's lane to that
    lane's two edges (Hamburg: ``:308_1_0`` beside the path's ``:308_5_1``); back on the path
    the copy's route ends an edge on, and SUMO's driver slows it to a stop there. Cut here by
    hand (``in long`` of ``in long out``, tools/road_nets.py stretch at 20 m on 20 m) while the
    copy is on ``in``: on entering ``long`` the write-back gives it ``long out`` again, and
    the ego drives through at the limit (cut, SUMO's driver stopped it at the end of ``long``)."""
    from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
    from sumo_pf.sumo.network import load_network

    net = _road_nets().stretch_net(tmp_path, length=20.0, shape=20.0)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   '<route id="r" edges="in long out"/>'
                   '<vehicle id="e" type="t" route="r" depart="0" departSpeed="max"/></routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    on_long: list[tuple[str, ...]] = []
    speeds: list[float] = []
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset({"e"})),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=30.0))
        cut = False
        for _ in range(300):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            if "e" not in loop.egos:
                continue
            lane = sim.get_lane_id("e")
            if not cut and lane == "in_0" and sim.get_lane_position("e") > 50.0:
                sim.set_route("e", ["in", "long"])
                cut = True
            if lane == "long_0":
                on_long.append(tuple(sim.get_route("e")))
                speeds.append(sim.get_speed("e"))
        res = loop.run()
    assert cut and on_long
    assert len(on_long) >= 10 and all(r[-1] == "out" for r in on_long[1:]), on_long  # given back on the next write
    assert [e.end_reason for e in res.egos] == ["arrived"]
    assert min(speeds) > 13.0, speeds  # at the limit, 13.89 m/s, not braking for a route's end
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]


@pytest.mark.parametrize("small_max", [SMALL_MAX, 0])
def test_no_emergency_braking_where_the_pose_passes_a_lane_end_onto_the_route_s_turn(tmp_path, small_max):
    """tools/road_nets.py kink, route ``in up``: the pose just past ``in_0``'s end is 0.07 m
    from the straight-on ``:j_0_0`` and 0.32 m from the turn ``:j_1_0``; SUMO puts the copy
    on the turn (the route's lane), 0.1 m less far along than on the straight lane. The
    write-back's prediction of SUMO's reading (SumoDriver._stalls) took the nearest lane and
    read no stall, so SUMO read the copy's step as a braking at emergencyDecel, one for every
    ego; predicted on the route's lane, none. Both the few-ego float step and the vectorised one."""
    from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
    from sumo_pf.sumo.network import load_network

    net = _road_nets().kink_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    veh = "".join(f'<vehicle id="e{i}" type="t" route="r" depart="{6 * i}" departSpeed="max"/>' for i in range(4))
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1.2" speedDev="0"/>'
                   f'<route id="r" edges="in up"/>{veh}</routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset(f"e{i}" for i in range(4))),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=60.0))
        loop.small_max = small_max
        res = loop.run()
    assert [e.end_reason for e in res.egos] == ["arrived"] * 4
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]
