"""An ego's path leaves a lane whose only connection onward leads onto a lane its vehicle
class may not use (RoadNetwork.lane_sequence): SUMO's driver stops its copy at that lane's end."""

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.safety import read_safety, safety_args

from test_evaluate import _road_nets

pytestmark = pytest.mark.sumo


def test_an_ego_leaves_a_lane_that_connects_only_onto_a_bus_lane(tmp_path):
    """tools/road_nets.py bus_lane: ``in_0`` connects only onto the bus lane ``out_0``. The
    path took that connection (a lane's connections onto lanes its vehicle class may not use
    counted as usable when it had no other), SUMO's best lanes end at ``in_0``'s end, and
    SUMO's driver stopped the copy there for good (Hamburg ``566711302_0``: PKW210 stood from
    112 s until teleported "wrong lane" at 414 s, then an emergency stop "no connection to
    the next edge"). The path now changes to ``in_1`` and the ego drives through."""
    net = _road_nets().bus_lane_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   '<route id="r" edges="in out"/>'
                   '<vehicle id="e" type="t" route="r" depart="0" departLane="0" departSpeed="max"/></routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    lanes = []
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset({"e"})),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=40.0))
        for _ in range(400):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            if "e" in loop.egos:
                lanes.append(sim.get_lane_id("e"))
        res = loop.run()
    assert "in_0" in lanes and "out_1" in lanes, sorted(set(lanes))  # left in_0, drove onto out_1
    assert not {":j_0_0", "out_0"} & set(lanes)
    assert [e.end_reason for e in res.egos] == ["arrived"]
    assert sum(v.emergency_stops for v in read_safety(log).vehicles.values()) == 0, log.read_text()[-600:]
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]
