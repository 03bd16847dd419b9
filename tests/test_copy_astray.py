"""SUMO's local match leaves the hinted lane at a merge; from then on the route match writes
there (SumoDriver._strayed, SumoDriver.astray).

tools/road_nets.py merge: Hamburg's junction 308. SUMO 1.28's local match (keepRoute 2) puts a
pose on the centre line of the straight-on lane ``:j_1_0``, hinted there, on ``:j_0_0`` (a turn
from another approach merging into the same lane, limit 9.25 m/s) 13.2-15.2 m along it, whatever
the hint or the angle; the route match keeps the hinted lane. SUMO reads the copy's move there
as a braking to 9.25 m/s in a step: an emergency braking of every ego that goes through at more
than 10 m/s (Hamburg's 900 s run: 7 of the egos' 24, up to 38 m/s^2).
"""

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.safety import read_safety, safety_args

from test_evaluate import _road_nets

pytestmark = pytest.mark.sumo

STRAIGHT, TURN = ":j_1_0", ":j_0_0"


def test_the_route_match_writes_where_sumos_local_match_was_seen_to_leave_the_hinted_lane(tmp_path):
    """Four egos, one after the other, straight on at 12 m/s: the first one's copy is put on the
    turn (SUMO reads its emergency brakings there), the lane is then written with the route match,
    and no copy after it goes astray or brakes so (before: each of the four)."""
    net = _road_nets().merge_net(tmp_path)
    n = 4
    rou = tmp_path / "r.rou.xml"
    veh = "".join(f'<vehicle id="ego{i}" type="t" route="r" depart="{6 * i}" departSpeed="12"/>' for i in range(n))
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   f'<route id="r" edges="in out"/>{veh}</routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    on_turn: set[str] = set()  # egos whose copy SUMO read on the turn
    on_straight: set[str] = set()
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset(f"ego{i}" for i in range(n))),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=6.0 * n + 20.0))
        for _ in range(10 * (6 * n + 20)):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            ids = list(loop.egos)
            for vid, lane in zip(ids, sim.ego_states(ids).lane_id):
                (on_turn if lane == TURN else on_straight if lane == STRAIGHT else set()).add(vid)
        driver = loop.longitudinal.driver
        res = loop.run()
    assert sorted(e.end_reason for e in res.egos) == ["arrived"] * n
    assert on_straight == {f"ego{i}" for i in range(n)}  # every copy went through on the straight lane
    assert on_turn == {"ego0"}, sorted(on_turn)
    assert driver.astray == {STRAIGHT}
    # the first copy's brakings on the turn (SUMO gave it the turn's route, which the route match
    # then follows for the steps it is on the turn), none after it
    braking = [line for line in log.read_text().splitlines() if "emergency braking" in line]
    assert braking and all("'ego0'" in line for line in braking), braking
    assert read_safety(log).emergency_brakings() == len(braking)
