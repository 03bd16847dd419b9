"""Small SUMO networks with hard road geometry, built with netconvert from node/edge
files: hairpins and switchbacks (one lane, a curved edge of a given radius and turn), a
U-turn between two lanes a given gap apart, a closed circuit of two edges, and a right-angle
left-turn corner of multi-lane roads (each lane turns on its own internal lane).

Used by the tests (into pytest's tmp_path) and for measurements::

    python tools/road_nets.py OUT_DIR      # writes hairpin/switchback/uturn/circuit nets

Lanes use ``spreadType="center"`` so the drawn lane centre is the edge shape itself.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

__all__ = ["bend_net", "uturn_net", "circuit_net", "corner_net", "widen_net", "stretch_net", "kink_net", "bus_lane_net",
           "jog_net", "s_turn_net", "merge_net", "short_chain_net", "split_net", "straight_net", "tiny_lane_net",
           "netconvert_binary"]


def netconvert_binary() -> str:
    import sumolib

    return sumolib.checkBinary("netconvert")


def _shape(pts) -> str:
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in pts)


def _write(out: Path, name: str, nodes: list[tuple], edges: list[tuple], width: float,
           connections: list[tuple] = (), lanes: int = 1, spread: str = "center", speed: float = 13.89,
           allow: dict[tuple[str, int], str] | None = None) -> Path:
    """nodes: (id, x, y[, junction shape (None: netconvert's)[, node type (default priority)]]);
    edges: (id, from, to, shape points[, lanes[, length]]) (lanes 0 or absent: ``lanes``; length
    [m]: SUMO's length of the edge, apart from its shape's);
    connections: (from edge, to edge[, from lane, to lane[, internal lane shape[, its length]]]) added to
    netconvert's own (lanes 0 to 0 unless given); lanes: per edge unless the edge gives its
    own; spread: netconvert's spreadType; speed: the edges' speed limit [m/s]; allow: {(edge,
    lane index): SUMO's ``allow`` of that lane}. Returns the .net.xml."""
    out.mkdir(parents=True, exist_ok=True)
    nod = out / f"{name}.nod.xml"
    edg = out / f"{name}.edg.xml"
    nod.write_text("<nodes>\n" + "".join(f'    <node id="{n[0]}" x="{n[1]:.3f}" y="{n[2]:.3f}" '
                                         f'type="{n[4] if len(n) > 4 else "priority"}"'
                                         + (f' shape="{_shape(n[3])}"' if len(n) > 3 and n[3] else "") + "/>\n"
                                         for n in nodes) + "</nodes>\n")
    edg.write_text("<edges>\n" + "".join(
        f'    <edge id="{e[0]}" from="{e[1]}" to="{e[2]}" numLanes="{e[4] if len(e) > 4 and e[4] else lanes}" '
        f'speed="{speed:g}" width="{width:g}" spreadType="{spread}" shape="{_shape(e[3])}"'
        + (f' length="{e[5]:g}"' if len(e) > 5 else "")
        + ("".join(f'><lane index="{k}" allow="{v}"' + "/" for (ed, k), v in (allow or {}).items() if ed == e[0])
           + "></edge>\n" if any(ed == e[0] for ed, _ in (allow or {})) else "/>\n")
        for e in edges) + "</edges>\n")
    net = out / f"{name}.net.xml"
    extra = []
    if connections:
        con = out / f"{name}.con.xml"
        con.write_text("<connections>\n" + "".join(
            f'    <connection from="{c[0]}" to="{c[1]}" fromLane="{c[2] if len(c) > 2 else 0}" '
            f'toLane="{c[3] if len(c) > 3 else 0}"' + (f' shape="{_shape(c[4])}"' if len(c) > 4 else "")
            + (f' length="{c[5]:g}"' if len(c) > 5 else "") + "/>\n"
            for c in connections)
            + "</connections>\n")
        extra = ["-x", str(con)]
    subprocess.run([netconvert_binary(), "-n", str(nod), "-e", str(edg), *extra, "-o", str(net),
                    "--no-internal-links", "false", "--geometry.remove", "false"],
                   check=True, capture_output=True)
    return net


def bend_net(out: Path, radius: float, turn_deg: float, lead: float = 100.0, step: float = 0.5,
             width: float = 3.2, name: str = "bend") -> Path:
    """Straight ``lead`` m, a left arc of ``radius`` m turning ``turn_deg`` deg (a hairpin at
    180), straight ``lead`` m: edges in, bend, out (route ``in bend out``)."""
    turn = math.radians(turn_deg)
    n = max(int(math.ceil(radius * turn / step)), 2)
    arc = [(radius * math.sin(turn * k / n), radius * (1 - math.cos(turn * k / n))) for k in range(n + 1)]
    ex, ey = arc[-1]
    end = (ex + lead * math.cos(turn), ey + lead * math.sin(turn))
    nodes = [("a", -lead, 0.0), ("b", 0.0, 0.0), ("c", ex, ey), ("d", *end)]
    edges = [("in", "a", "b", [(-lead, 0.0), (0.0, 0.0)]), ("bend", "b", "c", arc),
             ("out", "c", "d", [(ex, ey), end])]
    return _write(out, name, nodes, edges, width)


def uturn_net(out: Path, gap: float = 4.6, length: float = 100.0, width: float = 3.2,
              through: bool = True, name: str = "uturn") -> Path:
    """A two-way road whose lanes are ``gap`` m apart, with a turnaround at its east end
    (route ``east west`` is a U-turn of radius ~gap/2); with ``through`` it goes on east
    (``east on`` and ``back west``), else the U-turn is the only way on."""
    h = 0.5 * gap
    nodes = [("w", 0.0, 0.0), ("e", length, 0.0)]
    edges = [("east", "w", "e", [(0.0, -h), (length, -h)]), ("west", "e", "w", [(length, h), (0.0, h)])]
    conns = [("east", "west")]
    if through:
        nodes.append(("f", 2 * length, 0.0))
        edges += [("on", "e", "f", [(length, -h), (2 * length, -h)]),
                  ("back", "f", "e", [(2 * length, h), (length, h)])]
        conns += [("east", "on"), ("back", "west")]
    return _write(out, name, nodes, edges, width, connections=conns)


def circuit_net(out: Path, radius: float = 60.0, step: float = 2.0, width: float = 3.2) -> Path:
    """A closed circuit of two edges: ``north`` (a -> b, upper half) and ``south`` (b -> a):
    the lap route ``north south north`` is A -> B -> A by node ids, no U-turn by geometry."""
    n = max(int(math.ceil(math.pi * radius / step)), 4)
    up = [(radius * math.cos(math.pi * k / n), radius * math.sin(math.pi * k / n)) for k in range(n + 1)]
    down = [(-radius * math.cos(math.pi * k / n), -radius * math.sin(math.pi * k / n)) for k in range(n + 1)]
    # counter-clockwise: a = (r, 0) -> over the top -> b = (-r, 0) -> under -> a
    nodes = [("a", radius, 0.0), ("b", -radius, 0.0)]
    edges = [("north", "a", "b", up), ("south", "b", "a", down)]
    return _write(out, "circuit", nodes, edges, width)


def corner_net(out: Path, width: float = 3.2, lanes: int = 2, length: float = 100.0, gap: float = 6.0,
               name: str = "corner") -> Path:
    """Edge ``in`` (east, ``lanes`` lanes of ``width`` m) turning left at a right angle onto
    ``up`` (north): route ``in up``. Both edges stop ``gap`` m short of the junction's corner,
    so netconvert draws each lane's own curved internal lane across it (lane k to lane k);
    the left lane's is the inner, tighter one."""
    nodes = [("a", -length, 0.0), ("j", 0.0, 0.0), ("b", 0.0, length)]
    edges = [("in", "a", "j", [(-length, 0.0), (-gap, 0.0)]), ("up", "j", "b", [(0.0, gap), (0.0, length)])]
    return _write(out, name, nodes, edges, width, lanes=lanes)


def widen_net(out: Path, speed: float = 30.0, width: float = 3.2, length: float = 100.0, name: str = "widen") -> Path:
    """Two-lane edge ``in`` (east) onto the three-lane ``out`` straight on at junction ``j``,
    lanes right of the edge line, speed limit ``speed`` [m/s]: ``in_0`` goes on to ``out_0``
    and ``in_1`` to ``out_2`` (route ``in out``), on the one internal edge ``:j_0`` whose
    two lanes SUMO gives one length, 8.4 m: ``:j_0_1`` runs straight on a shape of 8.0 m,
    ``:j_0_0`` bends across to ``out_0`` on 8.8 m."""
    nodes = [("a", -length, 0.0), ("j", 0.0, 0.0), ("b", length, 0.0)]
    edges = [("in", "a", "j", [(-length, 0.0), (0.0, 0.0)], 2), ("out", "j", "b", [(0.0, 0.0), (length, 0.0)], 3)]
    return _write(out, name, nodes, edges, width, connections=[("in", "out", 0, 0), ("in", "out", 1, 2)],
                  spread="right", speed=speed)


def stretch_net(out: Path, length: float = 43.0, shape: float = 20.0, speed: float = 13.89, width: float = 3.2,
                lead: float = 100.0, name: str = "stretch") -> Path:
    """One lane straight east: ``in`` (``lead`` m), ``long`` (a shape of ``shape`` m that SUMO
    gives the length ``length`` m, as netconvert's edge attribute ``length`` does: SUMO's lane
    positions there run length/shape times the distance driven), ``out`` (``lead`` m); speed
    limit ``speed`` [m/s]; route ``in long out``. Hamburg's ``51215083#1`` is 44.86 m on 20.85 m."""
    nodes = [("a", -lead, 0.0), ("b", 0.0, 0.0), ("c", shape, 0.0), ("d", shape + lead, 0.0)]
    edges = [("in", "a", "b", [(-lead, 0.0), (0.0, 0.0)]), ("long", "b", "c", [(0.0, 0.0), (shape, 0.0)], 0, length),
             ("out", "c", "d", [(shape, 0.0), (shape + lead, 0.0)])]
    return _write(out, name, nodes, edges, width, speed=speed)


def bus_lane_net(out: Path, length: float = 100.0, width: float = 3.2, name: str = "bus") -> Path:
    """Edge ``in`` (east, 2 lanes) straight on onto ``out`` (3 lanes) whose lane 0 is a bus
    lane (``allow="bus"``); ``in_0`` connects only onto it, ``in_1`` onto ``out_1`` and
    ``out_2`` (Hamburg's ``566711302`` onto ``566711298#0``): a car must leave ``in_0``."""
    nodes = [("a", 0.0, 0.0), ("j", length, 0.0), ("b", 2.0 * length, 0.0)]
    edges = [("in", "a", "j", [(0.0, 0.0), (length, 0.0)], 2),
             ("out", "j", "b", [(length, 0.0), (2.0 * length, 0.0)], 3)]
    conns = [("in", "out", 0, 0), ("in", "out", 1, 1), ("in", "out", 1, 2)]
    return _write(out, name, nodes, edges, width, connections=conns, spread="right", allow={("out", 0): "bus"})


def kink_net(out: Path, kink_deg: float = 30.0, gap: float = 6.0, length: float = 100.0, width: float = 3.2,
             name: str = "kink") -> Path:
    """Edge ``in`` (east) ends ``gap`` m before junction ``j``, where it goes straight on onto
    ``on`` (east) or turns left onto ``up`` (north, route ``in up``) on an internal lane whose
    shape starts ``kink_deg`` deg to the left of ``in``'s direction (a corner in the centre
    line where the two lanes meet, as Hamburg's ``39088967#0_2`` onto ``:94_6_0``): a point
    just past ``in``'s end on the outer (right) side of that corner lies beyond both lanes'
    perpendicular reach, while the straight-on internal lane runs past it."""
    k = math.radians(kink_deg)
    a = (-gap + 3.0 * math.cos(k), 3.0 * math.sin(k))
    turn = [(-gap, 0.0), a, (-0.5, 2.0), (0.0, gap)]
    nodes = [("w", -length, 0.0), ("j", 0.0, 0.0), ("e", length, 0.0), ("n", 0.0, length)]
    edges = [("in", "w", "j", [(-length, 0.0), (-gap, 0.0)]), ("on", "j", "e", [(gap, 0.0), (length, 0.0)]),
             ("up", "j", "n", [(0.0, gap), (0.0, length)])]
    return _write(out, name, nodes, edges, width, connections=[("in", "on"), ("in", "up", 0, 0, turn)])


def jog_net(out: Path, shift: float = 0.6, over: float = 4.0, length: float = 100.0, width: float = 3.2,
            speed: float = 13.89, name: str = "jog") -> Path:
    """One lane east: ``in`` (``length`` m) ends at the junction, ``out`` starts ``over`` m on
    and ``shift`` m to the left (speed limit ``speed`` [m/s]; route ``in out``): netconvert
    joins them by an internal lane that jogs ``shift`` m sideways in ``over`` m, as where two
    OSM ways meet with their lanes offset (Hamburg's ``gneE13_0`` -> ``:gneJ17_0_1``)."""
    nodes = [("a", -length, 0.0), ("j", 0.5 * over, 0.5 * shift), ("b", over + length, shift)]
    edges = [("in", "a", "j", [(-length, 0.0), (0.0, 0.0)]), ("out", "j", "b", [(over, shift), (over + length, shift)])]
    return _write(out, name, nodes, edges, width, speed=speed)


#: Hamburg's ``:122352_0_0`` (network.net.xml.gz), from its start: an S (right, then left)
#: of 11.17 m that SUMO gives the length of its internal edge, 9.87 m; the lanes before and
#: after it run at compass 121.6 and 106.2 deg
S_TURN = ((0.0, 0.0), (2.53, -2.11), (3.94, -4.08), (5.45, -5.79), (8.32, -7.15))


def s_turn_net(out: Path, length: float | None = 9.87, lead: float = 100.0, width: float = 3.2,
               name: str = "sturn") -> Path:
    """Edge ``in`` onto ``out`` (``lead`` m each, route ``in out``) through junction ``j``
    on the internal lane ``:j_0_0`` of Hamburg's ``:122352_0_0``: its centre line
    (:data:`S_TURN`, 11.17 m) and the lanes' headings before and after it, with SUMO's
    length ``length`` m (None: its shape's). SUMO's lane positions there run length/shape
    times the distance along the centre line. The junction's shape is a small triangle
    inside the S so that netconvert keeps the edges' ends where the S meets them."""
    a_in, a_out = math.radians(121.57), math.atan2(34.73, -10.10)  # compass [rad]
    p0, p1 = S_TURN[0], S_TURN[-1]
    start = (p0[0] - lead * math.sin(a_in), p0[1] - lead * math.cos(a_in))
    end = (p1[0] + lead * math.sin(a_out), p1[1] + lead * math.cos(a_out))
    mx, my = 0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1])
    nodes = [("a", *start), ("j", mx, my, [(mx - 0.5, my), (mx + 0.5, my), (mx, my + 0.5)]), ("b", *end)]
    edges = [("in", "a", "j", [start, p0]), ("out", "j", "b", [p1, end])]
    con = ("in", "out", 0, 0, list(S_TURN)) + ((length,) if length is not None else ())
    return _write(out, name, nodes, edges, width, connections=[con])


def split_net(out: Path, length: float = 300.0, width: float = 3.2, name: str = "split", pre: float = 0.0) -> Path:
    """Edge ``in`` (east, two lanes, ``length`` m) splitting at ``j``: its left lane goes on
    straight onto ``on`` (one lane), its right lane turns off onto ``off``: route ``in on``
    from the right lane needs a lane change on ``in``, into the left lane, whatever drives there.
    ``pre`` > 0: a two-lane edge ``pre`` of that length [m] before ``in`` (lane to lane; route
    ``pre in on``: the change is then on the route's second edge)."""
    nodes = [("a", -length, 0.0), ("j", 0.0, 0.0), ("b", 200.0, 0.0), ("c", 60.0, -60.0)]
    edges = [("in", "a", "j", [(-length, 0.0), (0.0, 0.0)], 2), ("on", "j", "b", [(0.0, 0.0), (200.0, 0.0)], 1),
             ("off", "j", "c", [(0.0, 0.0), (60.0, -60.0)], 1)]
    connections = [("in", "on", 1, 0), ("in", "off", 0, 0)]
    if pre > 0.0:
        nodes.append(("p", -length - pre, 0.0))
        edges.append(("pre", "p", "a", [(-length - pre, 0.0), (-length, 0.0)], 2))
        connections += [("pre", "in", 0, 0), ("pre", "in", 1, 1)]
    return _write(out, name, nodes, edges, width, connections=connections)


def merge_net(out: Path, width: float = 3.2, name: str = "merge") -> Path:
    """Hamburg's junction ``308`` (tavf_hamburg, shifted to the origin): edge ``in`` (east to
    west) goes straight on onto lane 1 of ``out`` through ``:j_1_0`` (Hamburg's ``:308_5_1``),
    and edge ``side`` (from the north, 8.33 m/s) turns onto the same lane through ``:j_0_0``
    (``:308_1_0``), the two internal lanes' shapes as Hamburg's (route ``in out``). SUMO 1.28's
    local match (keepRoute 2) puts a pose on ``:j_1_0``'s centre line 13.2-15.2 m along it,
    hinted there, on ``:j_0_0``."""
    a = [(57.22, 4.70), (53.36, 5.21), (48.94, 5.70), (43.58, 6.01), (36.89, 5.95)]
    b = [(49.24, 14.91), (48.03, 11.16), (45.57, 8.41), (41.86, 6.68), (36.89, 5.95)]
    nodes = [("a", 95.57, 0.0), ("b", 60.5, 97.87), ("j", 47.5, 1.81), ("c", 0.0, 6.11)]
    edges = [("in", "a", "j", [(95.57, 0.0), a[0]], 1), ("side", "b", "j", [(60.5, 97.87), b[0]], 1),
             ("out", "j", "c", [(36.83, 7.55), (0.0, 6.07)], 2)]
    cons = [("in", "out", 0, 1, a), ("side", "out", 0, 1, b)]
    net = _write(out, name, nodes, edges, width, connections=cons)
    return net


def _chain_net(out: Path, name: str, lanes: list[tuple[str, str, float]]) -> Path:
    """A SUMO network written directly (netconvert would rebuild the junction shapes): one lane
    per edge, ``lanes`` [(edge id, shape "x,y x,y ...", SUMO length [m])] in driving order,
    normal edges and the internal edges between them alternating (an internal edge's id
    starts with ":"), speed limit 13.89 m/s, priority junctions."""
    def lane(eid: str, shape: str, length: float, attrs: str) -> str:
        return (f'    <edge id="{eid}" {attrs}>\n        <lane id="{eid}_0" index="0" speed="13.89" '
                f'length="{length:.2f}" shape="{shape}"/>\n    </edge>\n')

    def xy(shape: str, k: int) -> tuple[float, float]:
        x, y = shape.split()[k].split(",")
        return float(x), float(y)

    def junction(jid: str, at: tuple[float, float], inc: str, internal: str) -> str:
        x, y = at
        req = '\n        <request index="0" response="0" foes="0" cont="0"/>\n    ' if internal else ""
        kind = "priority" if internal else "dead_end"
        return (f'    <junction id="{jid}" type="{kind}" x="{x:.2f}" y="{y:.2f}" incLanes="{inc}" '
                f'intLanes="{internal}" shape="{x - 1:.2f},{y - 1:.2f} {x + 1:.2f},{y - 1:.2f} '
                f'{x + 1:.2f},{y + 1:.2f}">{req}</junction>\n')

    normal = [k for k, (eid, _, _) in enumerate(lanes) if not eid.startswith(":")]
    edges, juncs, cons = [], [], []
    first, last = lanes[normal[0]], lanes[normal[-1]]
    juncs.append(junction(f"{name}_a", xy(first[1], 0), "", ""))
    frm = f"{name}_a"
    for k in normal:
        eid, shape, length = lanes[k]
        # a junction is named by its internal edges (":<junction>_<index>")
        to = f"{name}_b" if k == normal[-1] else lanes[k + 1][0][1:].rsplit("_", 1)[0]
        edges.append(lane(eid, shape, length, f'from="{frm}" to="{to}" priority="9"'))
        frm = to
        if k == normal[-1]:
            break
        via, vshape, vlen = lanes[k + 1]
        nxt = lanes[k + 2][0]
        edges.append(lane(via, vshape, vlen, 'function="internal"'))
        juncs.append(junction(to, xy(vshape, 0), f"{eid}_0", f"{via}_0"))
        cons.append(f'    <connection from="{eid}" to="{nxt}" fromLane="0" toLane="0" via="{via}_0" dir="s" '
                    f'state="M"/>\n    <connection from="{via}" to="{nxt}" fromLane="0" toLane="0" dir="s" '
                    f'state="M"/>\n')
    juncs.append(junction(f"{name}_b", xy(last[1], -1), f"{last[0]}_0", ""))
    pts = [xy(sh, k) for _, sh, _ in lanes for k in range(len(sh.split()))]
    box = (f"{min(p[0] for p in pts):.2f},{min(p[1] for p in pts):.2f},"
           f"{max(p[0] for p in pts):.2f},{max(p[1] for p in pts):.2f}")
    text = ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50">\n'
            f'    <location netOffset="0.00,0.00" convBoundary="{box}" origBoundary="{box}" projParameter="!"/>\n'
            + "".join(edges) + "".join(juncs) + "".join(cons) + "</net>\n")
    out.mkdir(parents=True, exist_ok=True)
    net = out / f"{name}.net.xml"
    net.write_text(text)
    return net


def short_chain_net(out: Path, name: str = "chain") -> Path:
    """Hamburg's lane 0 from ``596230215#0`` onto ``20439102#0`` (tavf_hamburg, its lane shapes
    and lengths, written as a SUMO network directly: :func:`_chain_net`): edge ``in`` (67.23 m)
    onto the 0.35 m edge ``mid`` (0.39 m of shape) through ``:j1_0_0``, SUMO's 0.26 m on 0.53 m
    of shape (a geometry node), then through junction ``j2``'s 45.64 m internal lane
    ``:j2_0_0`` onto ``out`` (24.5 m); route ``in mid out``."""
    return _chain_net(out, name, [
        ("in", "2127.98,1033.22 2091.26,1042.00 2074.79,1045.00 2062.00,1047.32", 67.23),
        (":j1_0", "2062.00,1047.32 2061.48,1047.41", 0.26),
        ("mid", "2061.48,1047.41 2061.09,1047.45", 0.35),
        (":j2_0", "2061.09,1047.45 2047.64,1048.17 2036.29,1047.58 2025.87,1046.54 2015.16,1045.91", 45.64),
        ("out", "2015.16,1045.91 2011.54,1045.87 1990.81,1045.39", 24.50)])


def straight_net(out: Path, length: float = 600.0, width: float = 3.2, name: str = "straight") -> Path:
    """One straight one-lane edge ``r`` of ``length`` m (east)."""
    return _write(out, name, [("a", 0.0, 0.0), ("b", length, 0.0)], [("r", "a", "b", [(0.0, 0.0), (length, 0.0)])],
                  width)


def tiny_lane_net(out: Path, gap: float = 0.19, length: float = 0.27, lead: float = 100.0, to_light: float = 15.0,
                  width: float = 3.2, name: str = "tiny") -> Path:
    """Edge ``in`` (``lead`` m) onto ``out`` (``to_light`` m) through junction ``j``, whose
    internal lane ``:j_0_0`` spans a ``gap`` m of shape with SUMO's length ``length`` m
    (Hamburg's ``:582609102_0_0``: 0.19 m of shape, 0.27 m long, a geometry node inside a
    street), then the traffic light ``b`` at the end of ``out`` and edge ``after`` (50 m):
    route ``in out after``."""
    x1 = lead + gap
    nodes = [("a", 0.0, 0.0), ("j", lead + 0.5 * gap, 0.0, [(lead, -1.6), (x1, -1.6), (x1, 1.6), (lead, 1.6)]),
             ("b", x1 + to_light, 0.0, None, "traffic_light"), ("c", x1 + to_light + 50.0, 0.0)]
    edges = [("in", "a", "j", [(0.0, 0.0), (lead, 0.0)]), ("out", "j", "b", [(x1, 0.0), (x1 + to_light, 0.0)]),
             ("after", "b", "c", [(x1 + to_light, 0.0), (x1 + to_light + 50.0, 0.0)])]
    return _write(out, name, nodes, edges, width, connections=[("in", "out", 0, 0, [(lead, 0.0), (x1, 0.0)], length)])


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python tools/road_nets.py OUT_DIR", file=sys.stderr)
        return 2
    out = Path(argv[0])
    from sumo_pf.core.params import Vehicle

    r = 1.0 / Vehicle().kappa_bar
    for f in (bend_net(out, 1.5 * r, 180.0, name="hairpin_1p5"), bend_net(out, 0.8 * r, 120.0, name="switchback_0p8"),
              uturn_net(out), circuit_net(out)):
        print(f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
