"""Ego routes on a SUMO network: random generation, reading route files, writing route XML.

Every sumolib graph walk of the studies lives here (``sumo-pf evaluate`` and ``batch`` call
it): random origin/destination pairs routed by sumolib's shortest path (length cost) and
filtered for drivability, ego routes read from a SUMO route file, background flows, and the
route file of one evaluation run. Lengths in metres, traffic in vehicles per hour, times in
seconds. Warnings go to the logger ``sumo_pf.sumo.routes`` (the CLI prints them).
"""

from __future__ import annotations

import gzip
import logging
import math
import os
import random
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .errors import RouteError

if TYPE_CHECKING:
    import pandas as pd

    from .network import LanePath, RoadNetwork

_log = logging.getLogger(__name__)

__all__ = ["EgoRoute", "generate_routes", "routes_from_file", "write_route_file", "check_route", "departure_lanes",
           "background_flows", "roundabout_lanes", "lane_path_of"]


@dataclass(frozen=True)
class EgoRoute:
    """One ego route: id (``r0`` ...), edges, length [m], junctions crossed, source id."""

    route_id: str
    edges: tuple[str, ...]
    length: float
    n_junctions: int
    source: str = "random"
    via_roundabout: bool = False

    @property
    def vehicle_id(self) -> str:
        return f"ego_{self.route_id}"


def _drivable_edges(net: Any, vclass: str) -> list[Any]:
    return [e for e in net.getEdges(withInternal=False)
            if e.getFunction() not in ("internal", "walkingarea", "crossing", "connector")
            and e.allows(vclass) and any(l.allows(vclass) for l in e.getLanes())]


def _is_u_turn(a: Any, b: Any, radius: float) -> bool:
    """Geometric U-turn from edge a onto edge b: the lanes reverse direction (> 150 deg)
    within less than two vehicle radii [m] (a turn the vehicle cannot drive); node ids
    are not used, so a two-edge circuit A->B->A is no U-turn."""
    pa = np.asarray(a.getLanes()[0].getShape(), float)
    pb = np.asarray(b.getLanes()[0].getShape(), float)
    if len(pa) < 2 or len(pb) < 2:
        return False
    ta, tb = pa[-1] - pa[-2], pb[1] - pb[0]
    na, nb = float(np.hypot(*ta)), float(np.hypot(*tb))
    if na <= 0 or nb <= 0:
        return False
    cos = float(ta @ tb) / (na * nb)
    return cos < math.cos(math.radians(150.0)) and float(np.hypot(*(pb[0] - pa[-1]))) < 2.0 * radius


def departure_lanes(network: "RoadNetwork", edges: Sequence[Any], vclass: str | None = None) -> list[int]:
    """Lane indices of the route's first edge an ego may depart on with ``departLane="best"``
    (a superset of SUMO's choice, which also weighs occupancy): the lanes allowing
    ``vclass`` (default the network's) that connect straight to the second route edge
    (all allowed lanes for a one-edge route, or when none connects); ``[0]`` if none allows it."""
    vclass = vclass or network.vclass
    first = edges[0].getLanes()
    allowed = [ln for ln in first if ln.allows(vclass)]
    if len(edges) > 1:
        direct = [ln for ln in allowed if any(c.getTo() == edges[1] for c in ln.getOutgoing())]
        allowed = direct or allowed
    return [ln.getIndex() for ln in allowed] or [0]


def check_route(network: "RoadNetwork", edges: Sequence[Any], lap: bool = False, vclass: str | None = None) -> bool:
    """No repeated edges (a lap may end on its first edge), no geometric U-turns, lane
    connections all along (the loop's lane path), and no lane the vehicle cannot drive
    within (``LanePath.sharp``) on the lane chain of any lane it may depart on
    (:func:`departure_lanes`): the loop drives the chain of the lane SUMO puts it on."""
    ids = [e.getID() for e in edges]
    inner = ids[:-1] if lap and len(ids) > 2 and ids[0] == ids[-1] else ids
    if len(set(inner)) != len(inner):
        return False
    r_veh = 1.0 / network.vehicle.kappa_bar
    if any(_is_u_turn(a, b, r_veh) for a, b in zip(edges, edges[1:])):
        return False
    try:
        network.lane_sequence(ids, 0)
        paths = [network.lane_path(ids, k) for k in departure_lanes(network, edges, vclass)]
    except (RouteError, ValueError):
        return False
    return all(sh.drivable_in_lane for lp in paths for sh in lp.sharp)


def _path(net: Any, a: Any, b: Any, vclass: str, max_cost: float) -> tuple[list[Any] | None, float]:
    try:
        edges, cost = net.getShortestPath(a, b, maxCost=max_cost, vClass=vclass)
    except Exception:  # sumolib raises on odd graphs; treat as unreachable
        return None, math.inf
    if not edges:
        return None, math.inf
    return list(edges), float(cost)


def generate_routes(network: "RoadNetwork", n: int, seed: int = 0, min_length: float = 300.0,
                    max_length: float = 2000.0, min_junctions: int = 3, vclass: str = "passenger",
                    max_tries: int | None = None, prefix: str = "r") -> list[EgoRoute]:
    """``n`` random routes drivable by ``vclass`` on a :class:`~sumo_pf.sumo.network.RoadNetwork`.

    Origin and destination edges are drawn at random among the edges allowing the
    class and routed by sumolib's shortest path (length cost); a route is kept when it
    is ``min_length`` to ``max_length`` m long, crosses at least ``min_junctions``
    junctions, repeats no edge (a lap back to its first edge is allowed), makes no
    geometric U-turn and has no lane the vehicle cannot drive within, on the lane chain
    of every lane it may depart on (:func:`check_route`). The limits adapt
    to the map: ``max_length`` grows to three times the longest edge (freeways with
    edges of kilometres); on a map with roundabouts every second route is made to pass
    through one while that keeps working (the quota drops when the length does not
    allow it); a map too small for ``min_junctions`` (a circuit of two edges) gets laps
    with the junctions it has, with a warning. Deterministic for a seed. Raises
    :class:`RouteError` naming the flag that helps when the network has no such route.
    """
    net = network.net
    rng = random.Random(seed)
    edges = _drivable_edges(net, vclass)
    if len(edges) < 1 or (len(edges) < 2 and not edges[0].getOutgoing()):
        raise RouteError(f"network {network.file}: no drivable {vclass} route (only {len(edges)} edge(s) "
                         f"allow {vclass}): cannot build ego routes")
    rb_edges = []
    for rb in net.getRoundabouts():
        for eid in rb.getEdges():
            try:
                e = net.getEdge(eid)
            except KeyError:
                continue
            if e.allows(vclass):
                rb_edges.append(e)
    longest = max(e.getLength() for e in edges)
    max_len = max(max_length, 3.0 * longest)
    max_tries = max_tries or max(200, 60 * n)
    out: list[EgoRoute] = []
    seen: set[tuple[str, ...]] = set()
    rb_set = {e.getID() for e in rb_edges}

    def attempt(min_j: int, tries_left: int, use_rb: bool) -> int:
        tries = 0
        rb_fail = 0
        while len(out) < n and tries < tries_left:
            tries += 1
            a, b = rng.choice(edges), rng.choice(edges)
            lap = a is b
            via = use_rb and rb_edges and len(out) % 2 == 0 and rb_fail < 20 and rng.random() < 0.9
            if lap:  # a lap: out to a point of the map and back onto the first edge
                m = rng.choice(edges)
                if m is a:
                    continue
                p1, c1 = _path(net, a, m, vclass, max_len)
                p2, c2 = _path(net, m, a, vclass, max_len) if p1 else (None, math.inf)
                if not p1 or not p2:
                    continue
                route = p1 + p2[1:]
            elif via:
                m = rng.choice(rb_edges)
                p1, c1 = _path(net, a, m, vclass, max_len)
                p2, c2 = _path(net, m, b, vclass, max_len) if p1 else (None, math.inf)
                if not p1 or not p2:
                    rb_fail += 1
                    continue
                route = p1 + p2[1:]
            else:
                direct, _ = _path(net, a, b, vclass, max_len)
                if not direct:
                    continue
                route = direct
            length = sum(e.getLength() for e in route)
            if length < min_length or length > max_len or len(route) - 1 < min_j:
                if via:
                    rb_fail += 1
                continue
            ids = tuple(e.getID() for e in route)
            if ids in seen or not check_route(network, route, lap=lap, vclass=vclass):
                if via:
                    rb_fail += 1
                continue
            seen.add(ids)
            rb_fail = 0 if via else rb_fail
            out.append(EgoRoute(f"{prefix}{len(out)}", ids, float(length), len(route) - 1, "random",
                                bool(set(ids) & rb_set)))
        return tries

    tries = attempt(min_junctions, max_tries, True)
    if not out and min_junctions > 1:
        tries += attempt(1, max_tries, False)
        if out:
            _log.warning(f"network {network.file}: no route crosses {min_junctions} junctions; "
                         f"took routes with fewer (lower --min-junctions to silence this)")
    if not out:
        hint = (f"raise --max-length (its longest edge is {longest:.0f} m)" if longest * 2 > max_length
                else "lower --min-length / --min-junctions or raise --max-length")
        raise RouteError(f"network {network.file}: no drivable {vclass} route of {min_length:g}-{max_len:g} m "
                         f"crossing >= {min_junctions} junctions found in {tries} tries (is the network "
                         f"connected? {hint})")
    if len(out) < n:
        _log.warning(f"network {network.file}: found only {len(out)} of {n} routes "
                     "(lower --min-length / --min-junctions or raise --max-length for more)")
    return out


def _open_xml(path: FsPath) -> ET.Element:
    if str(path).endswith(".gz"):
        with gzip.open(path) as fh:
            return ET.parse(fh).getroot()
    return ET.parse(path).getroot()


def routes_from_file(network: "RoadNetwork", route_file: str | os.PathLike[str],
                     vclass: str = "passenger") -> list[EgoRoute]:
    """Ego routes from a SUMO route file: every ``<vehicle>`` (inline ``<route>`` or
    ``route=`` id), every ``<trip>``/``<flow>`` with from/to (routed by sumolib), or,
    with none of those, every top-level ``<route>``. Routes that do not fit the network
    are skipped with a warning; none left raises :class:`RouteError`."""
    path = FsPath(route_file)
    if not path.exists():
        raise RouteError(f"route file {path} does not exist")
    try:
        root = _open_xml(path)
    except (ET.ParseError, OSError, EOFError) as exc:
        raise RouteError(f"route file {path} is not valid XML: {exc}") from None
    named = {str(r.get("id")): r.get("edges", "") for r in root.findall("route") if r.get("id")}
    net = network.net
    cands: list[tuple[str, list[str]]] = []
    for el in root:
        if el.tag == "vehicle":
            inner = el.find("route")
            edges = inner.get("edges", "") if inner is not None else named.get(el.get("route", ""), "")
            cands.append((el.get("id", "?"), edges.split()))
        elif el.tag in ("trip", "flow") and el.get("from") and el.get("to"):
            try:
                stops = [net.getEdge(el.get("from"))] + [net.getEdge(v) for v in el.get("via", "").split()] \
                    + [net.getEdge(el.get("to"))]
            except KeyError:
                cands.append((el.get("id", "?"), []))
                continue
            route: list = [stops[0]]
            for a, b in zip(stops, stops[1:]):
                seg, _ = _path(net, a, b, vclass, math.inf)
                if not seg:
                    route = []
                    break
                route += seg[1:]
            cands.append((el.get("id", "?"), [e.getID() for e in route]))
        elif el.tag == "flow" and (inline := el.find("route")) is not None:
            cands.append((el.get("id", "?"), inline.get("edges", "").split()))
    if not cands:
        cands = [(rid, edges.split()) for rid, edges in named.items()]
    out: list[EgoRoute] = []
    for src, ids in cands:
        if not ids:
            _log.warning(f"{path}: {src!r} has no route on {network.file}; skipped")
            continue
        try:
            network.lane_sequence(ids, 0)
        except RouteError as exc:
            _log.warning(f"{path}: {src!r} skipped: {exc}")
            continue
        length = sum(net.getEdge(e).getLength() for e in ids)
        out.append(EgoRoute(f"r{len(out)}", tuple(ids), float(length), len(ids) - 1, src))
    if not out:
        raise RouteError(f"route file {path} has no vehicle, trip or route drivable on {network.file}")
    return out


def background_flows(network: "RoadNetwork", traffic: float, seed: int, n_flows: int = 8,
                     vclass: str = "passenger") -> list[tuple[tuple[str, ...], float]]:
    """Background flows [(edges, veh/h)] totalling ``traffic`` veh/h (routes like the ego's,
    shorter ones allowed)."""
    if traffic <= 0:
        return []
    try:
        routes = generate_routes(network, n_flows, seed=seed + 7919, min_length=100.0, max_length=3000.0,
                                 min_junctions=1, vclass=vclass, prefix="bg")
    except RouteError:
        return []
    return [(r.edges, traffic / len(routes)) for r in routes]


def write_route_file(path: str | os.PathLike[str], route: EgoRoute, depart: float = 0.0,
                     background: Sequence[tuple[Sequence[str], float]] = (),
                     background_end: float = 3600.0) -> FsPath:
    """A SUMO route file with the ego ``ego_<route_id>`` (vType ``ego_car``, passenger,
    like the bundled maps' ego) departing at ``depart`` [s] on the best lane, and
    background flows (edges, veh/h) of vType ``car`` from t=0 to ``background_end`` [s]."""
    path = FsPath(path)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<!-- generated by sumo-pf evaluate -->", "<routes>",
             '    <vType id="ego_car" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" '
             'speedFactor="1" speedDev="0" color="1,0,0"/>',
             '    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" maxSpeed="36" speedDev="0.1" '
             'color="1,1,0"/>']
    items: list[tuple[float, str]] = []
    for i, (edges, vph) in enumerate(background):
        items.append((0.0, f'    <flow id="bg{i}" begin="0" end="{background_end:g}" vehsPerHour="{vph:.6g}" '
                           f'type="car" departLane="best" departSpeed="max">\n'
                           f'        <route edges="{" ".join(edges)}"/>\n    </flow>'))
    items.append((depart, f'    <vehicle id="{route.vehicle_id}" type="ego_car" depart="{depart:g}" '
                          f'departLane="best">\n        <route edges="{" ".join(route.edges)}"/>\n    </vehicle>'))
    items.sort(key=lambda it: it[0])
    lines += [it[1] for it in items] + ["</routes>", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    return path


def roundabout_lanes(network: "RoadNetwork") -> frozenset[str]:
    """Ids of the lanes of every roundabout netconvert detected (``net.getRoundabouts()``),
    internal lanes of its junctions included."""
    net = network.net
    lanes: set[str] = set()
    nodes: set[str] = set()
    for rb in net.getRoundabouts():
        nodes.update(rb.getNodes())
        for eid in rb.getEdges():
            try:
                lanes.update(l.getID() for l in net.getEdge(eid).getLanes())
            except KeyError:
                pass
    for e in net.getEdges(withInternal=True):
        if e.getFunction() == "internal" and e.getID()[1:].rsplit("_", 1)[0] in nodes:
            lanes.update(l.getID() for l in e.getLanes())
    return frozenset(lanes)


def lane_path_of(network: "RoadNetwork", route: EgoRoute, frame: "pd.DataFrame") -> "LanePath | None":
    """The LanePath the loop drove (its first lane index from the log's first lane id),
    or None when there is no log."""
    if len(frame) == 0:
        return None
    first = str(frame.sort_values("t")["lane_id"].iloc[0])
    lane = 0
    if not first.startswith(":") and "_" in first:
        try:
            lane = int(first.rsplit("_", 1)[1])
        except ValueError:
            lane = 0
    try:
        return network.lane_path(list(route.edges), lane)
    except (RouteError, ValueError):
        return None
