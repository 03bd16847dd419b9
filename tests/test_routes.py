"""sumo/routes.py: random ego routes are checked on the lanes they are driven on."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from sumo_pf.sumo.errors import RouteError
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.routes import check_route, departure_lanes, generate_routes


def _road_nets():
    spec = importlib.util.spec_from_file_location("road_nets", Path(__file__).parents[1] / "tools" / "road_nets.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_route_is_refused_when_a_lane_it_may_depart_on_turns_too_sharp(tmp_path):
    """A right-angle left turn of two 2.5 m lanes: lane 0's (outer) turn is sharper than the
    vehicle turns but the path's departure fits in the lane; lane 1's (inner) needs a radius
    of ~3.3 m, below the vehicle's minimum (~4.9 m), and the path must leave that lane by
    more than the lane leaves room for. SUMO may depart the ego on either lane
    (both connect straight on), and the loop drives the chain of the lane it is on: the
    route is refused. Checking lane 0 only (the defect of issue #10) kept it."""
    net = load_network(_road_nets().corner_net(tmp_path, width=2.5))
    edges = [net.edge("in"), net.edge("up")]
    assert departure_lanes(net, edges) == [0, 1]
    assert all(s.drivable_in_lane for s in net.lane_path(["in", "up"], 0).sharp)
    bad = [s for s in net.lane_path(["in", "up"], 1).sharp if not s.drivable_in_lane]
    assert len(bad) == 1 and bad[0].lane_id == ":j_0_1"
    assert bad[0].needed_radius < bad[0].vehicle_radius
    assert bad[0].max_deviation + 0.5 * net.vehicle_width > 0.5 * 2.5  # the body leaves the lane
    assert not check_route(net, edges)
    with pytest.raises(RouteError, match="--"):
        generate_routes(net, 2, seed=0, min_length=50.0, min_junctions=1)


def test_the_same_corner_with_wider_lanes_is_kept(tmp_path):
    """3.2 m lanes: lane 1's turn is still sharper than the vehicle turns, but the path's
    departure fits in the lane: the route is found."""
    net = load_network(_road_nets().corner_net(tmp_path, width=3.2))
    sharp = net.lane_path(["in", "up"], 1).sharp
    assert sharp and all(s.drivable_in_lane for s in sharp)
    routes = generate_routes(net, 1, seed=0, min_length=50.0, min_junctions=1)
    assert [r.edges for r in routes] == [("in", "up")]
