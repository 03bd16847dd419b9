"""An ego whose leader stops dead brakes as SUMO's driver plans, not ahead of it
(SumoDriver.speed: the lift of a braking beyond decel that the copy's lead error explains).

SUMO's copy of an ego is written a step's distance ahead of it (SumoDriver.lead), predicted
at constant acceleration; at a braking onset the copy stands further on than the ego will,
so SUMO's choice for it is harder than the ego needs: the driver lifts it toward decel by
at most that error, summed over the braking. Refilled at every step that did not fit, the
bound let the ego brake at 9 and 4.5 m/s^2 in alternate steps (Hamburg, 507 s: the car
behind it read the jumps and braked at 9 m/s^2 too) and run ahead of SUMO's plan: it stopped
1.99 m behind the leader, inside the vType's minGap (2.5 m), where SUMO's own driver stops.
"""

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network

from test_evaluate import _road_nets

pytestmark = pytest.mark.sumo

MIN_GAP = 2.5  # [m] SUMO's default vType minGap: where its driver stops behind a standing car
LENGTH = 5.0  # [m] the default vType's length


@pytest.mark.parametrize("dt", [0.1, 0.05])
def test_an_ego_stops_no_closer_to_a_leader_that_stops_dead_than_sumos_driver(tmp_path, dt):
    """The leader (13.89 m/s, 16 m ahead at departure) stops within 0.2 s at 15 s (speed mode
    0); the ego follows at SUMO's gap. SUMO's driver asks near emergencyDecel; the ego comes to
    rest at minGap behind it (SUMO's own car: 2.501 m at both steps), never closer (before: 1.99 m
    at 0.1 s and 2.29 m at 0.05 s), and with no collision."""
    import libsumo

    net = _road_nets().straight_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   '<route id="r" edges="r"/>'
                   '<vehicle id="lead" type="t" route="r" depart="0" departPos="60" departSpeed="13.89"/>'
                   '<vehicle id="ego" type="t" route="r" depart="0" departPos="44" departSpeed="13.89"/></routes>')
    args = ["-n", str(net), "-r", str(rou), "--step-length", str(dt), "--no-step-log", "true",
            "--collision.action", "warn", "--collision.mingap-factor", "0"]
    gaps, decel = [], []
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset({"ego"})),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=40.0))
        v_last = None
        for _ in range(round(30.0 / dt)):
            loop.step()
            if sim.time >= 15.0 - 1e-9:
                libsumo.vehicle.setSpeedMode("lead", 0)
                libsumo.vehicle.setSpeed("lead", max(libsumo.vehicle.getSpeed("lead") - 100.0 * dt, 0.0))
            if "ego" in loop.egos:
                v = float(loop.registry.arrays().v[0])  # the ego's true speed [m/s]
                if v_last is not None:
                    decel.append((v_last - v) / dt)
                v_last = v
                gaps.append(libsumo.vehicle.getLanePosition("lead") - LENGTH
                            - libsumo.vehicle.getLanePosition("ego"))
        assert libsumo.simulation.getCollidingVehiclesNumber() == 0
        res = loop.run()
    assert max(decel) > 8.0  # SUMO asked for a near-emergency braking: the case is exercised
    assert v_last is not None and v_last < 0.01  # the ego stands behind the leader
    assert min(gaps) >= MIN_GAP - 0.01, min(gaps)
    assert res.egos[0].max_decel <= 9.0 + 1e-9  # emergencyDecel
