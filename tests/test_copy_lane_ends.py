"""SUMO's copy of an ego stays on its route where the pose written lies past the end of
its lane at a corner between two lanes (SumoDriver.write_back: the route match there)."""

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.driver import SumoDriver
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
