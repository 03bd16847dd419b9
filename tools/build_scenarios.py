"""Build the small traffic-rule scenarios of issue 11 into networks/scenarios/ (committed).

Each scenario is a directory with ``net.net.xml`` (built here with netconvert from plain
nodes/edges) and ``routes.rou.xml``: background traffic plus egos ``ego0``, ``ego1``, ...
(plain SUMO vehicles: a run drives them with sumo_pf, the reference run leaves them to SUMO).

    python tools/build_scenarios.py            # all
    python tools/build_scenarios.py priority   # one

Scenarios: priority (minor road crossing a busy main road), right_before_left, traffic_light
(egos meeting red and yellow), yellow_turn (a light right before a sharp turn, 3 s of yellow),
stop (a stop in the route), zipper (two lanes merging),
roundabout (entry against circulating traffic), pedestrian (a crossing with priority,
given explicitly: netconvert guessed none here); and for lane changes: overtake (a slow car
ahead on a two-lane road), strategic (a turn from lane 1 only, behind two short edges),
cooperative (a lane ending: the ego makes room for the cars that must merge), abort (a car
enters the target lane beside the ego while it blends out: the change is aborted).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "networks" / "scenarios"

_CAR = '<vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>'

_CROSS_NODES = """<nodes>
  <node id="W" x="-300" y="0"/><node id="E" x="300" y="0"/>
  <node id="S" x="0" y="-300"/><node id="N" x="0" y="300"/>
  <node id="C" x="0" y="0" type="{type}"/>
</nodes>"""

_CROSS_EDGES = """<edges>
  <edge id="WC" from="W" to="C" priority="{main}" numLanes="1" speed="15"{sw}/>
  <edge id="CE" from="C" to="E" priority="{main}" numLanes="1" speed="15"{sw}/>
  <edge id="EC" from="E" to="C" priority="{main}" numLanes="1" speed="15"{sw}/>
  <edge id="CW" from="C" to="W" priority="{main}" numLanes="1" speed="15"{sw}/>
  <edge id="SC" from="S" to="C" priority="1" numLanes="1" speed="13.9"{sw}/>
  <edge id="CN" from="C" to="N" priority="1" numLanes="1" speed="13.9"{sw}/>
</edges>"""


def _arc(a0_deg: float, a1_deg: float, radius: float = 25.0, n: int = 12) -> str:
    """Shape points of a counter-clockwise arc around the origin (netconvert edge shape)."""
    import math

    pts = [(radius * math.cos(math.radians(a)), radius * math.sin(math.radians(a)))
           for a in (a0_deg + (a1_deg - a0_deg) * k / n for k in range(n + 1))]
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in pts)


def _egos(n: int, first: float, every: float, frm: str, to: str, extra: str = "") -> str:
    return "\n".join(f'  <trip id="ego{i}" type="car" depart="{first + i * every:g}" from="{frm}" to="{to}" '
                     f'departSpeed="max"{extra}/>' for i in range(n))


SCENARIOS: dict[str, dict] = {
    # main road priority 3, minor 1; cross traffic every 4 s at 15 m/s both ways
    "priority": dict(nodes=_CROSS_NODES.format(type="priority"), edges=_CROSS_EDGES.format(main=3, sw=""),
                     routes=f"""{_CAR}
  <flow id="we" type="car" begin="0" end="60" period="4" from="WC" to="CE" departSpeed="max"/>
  <flow id="ew" type="car" begin="2" end="60" period="4" from="EC" to="CW" departSpeed="max"/>
{_egos(3, 5, 4, "SC", "CN")}"""),
    # all arms equal: the car from the right goes first. Egos from 9 s: with SUMO's own
    # drivers their trips change by 0.1 s per 0.1 s of departure shift (+-0.2 s); the
    # earlier first departure 8 s was on the edge of a gap (7.9 s: ego0 waits, 91.1 s
    # against 44.7 s), too fine for a comparison to within 10 %.
    "right_before_left": dict(nodes=_CROSS_NODES.format(type="right_before_left"),
                              edges=_CROSS_EDGES.format(main=1, sw=""),
                              routes=f"""{_CAR}
  <flow id="ew" type="car" begin="0" end="60" period="5" from="EC" to="CW" departSpeed="max"/>
{_egos(3, 9, 6, "SC", "CN")}"""),
    # a static light (netconvert's default program); egos reach it on red, yellow and green
    "traffic_light": dict(nodes=_CROSS_NODES.format(type="traffic_light"), edges=_CROSS_EDGES.format(main=1, sw=""),
                          routes=f"""{_CAR}
  <flow id="we" type="car" begin="0" end="90" period="6" from="WC" to="CE" departSpeed="max"/>
{_egos(6, 0, 7, "SC", "CN")}"""),
    # issue 11: a light right before a sharp right turn (the curve cap brakes the ego for the
    # turn inside the junction, a braking SUMO's driver does not know of), 3 s of yellow, an
    # ego every 6.3 s (speed factor 1.25, as the Hamburg field's brisker drivers), each alone, at a phase of
    # the 60 s cycle 6.3 s on from the last: some meet the yellow where SUMO's driver can no longer stop and goes on
    "yellow_turn": dict(nodes=_CROSS_NODES.format(type="traffic_light"), edges="""<edges>
  <edge id="WC" from="W" to="C" priority="1" numLanes="1" speed="13.9"/>
  <edge id="CE" from="C" to="E" priority="1" numLanes="1" speed="13.9"/>
  <edge id="SC" from="S" to="C" priority="1" numLanes="1" speed="16.7"/>
  <edge id="CN" from="C" to="N" priority="1" numLanes="1" speed="13.9"/>
</edges>""", yellow=3, routes=f"""{_CAR}
  <vType id="brisk" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" speedDev="0" speedFactor="1.25"/>
  <flow id="we" type="car" begin="0" end="90" period="6" from="WC" to="CN" departSpeed="max"/>
{_egos(40, 0, 6.3, "SC", "CE").replace('type="car"', 'type="brisk"')}"""),
    # a 15 s stop halfway along the route
    "stop": dict(nodes=_CROSS_NODES.format(type="priority"), edges=_CROSS_EDGES.format(main=3, sw=""),
                 routes=f"""{_CAR}
  <trip id="ego0" type="car" depart="0" from="SC" to="CN" departSpeed="max">
    <stop lane="SC_0" endPos="150" duration="15"/>
  </trip>
  <trip id="ego1" type="car" depart="3" from="SC" to="CN" departSpeed="max"/>"""),
    # two single-lane roads merging at a zipper node
    "zipper": dict(nodes="""<nodes>
  <node id="A" x="-300" y="-20"/><node id="B" x="-300" y="20"/>
  <node id="M" x="0" y="0" type="zipper"/><node id="E" x="300" y="0"/>
</nodes>""", edges="""<edges>
  <edge id="AM" from="A" to="M" numLanes="1" speed="13.9"/>
  <edge id="BM" from="B" to="M" numLanes="1" speed="13.9"/>
  <edge id="ME" from="M" to="E" numLanes="1" speed="13.9"/>
</edges>""", routes=f"""{_CAR}
  <flow id="b" type="car" begin="0" end="60" period="3" from="BM" to="ME" departSpeed="max"/>
{_egos(4, 1, 3, "AM", "ME")}"""),
    # a pedestrian crossing (with priority) over the egos' road just after the junction;
    # people walk over it every 7 s
    "pedestrian": dict(nodes=_CROSS_NODES.format(type="priority"), edges="""<edges>
  <edge id="WC" from="W" to="C" priority="1" numLanes="1" speed="13.9" sidewalkWidth="2"/>
  <edge id="CW" from="C" to="W" priority="1" numLanes="1" speed="13.9" sidewalkWidth="2"/>
  <edge id="SC" from="S" to="C" priority="3" numLanes="1" speed="13.9" sidewalkWidth="2"/>
  <edge id="CN" from="C" to="N" priority="3" numLanes="1" speed="13.9" sidewalkWidth="2"/>
</edges>""", connections="""<connections>
  <crossing node="C" edges="CN" priority="true"/>
</connections>""", netconvert=("--walkingareas", "true"), routes=f"""{_CAR}
  <personFlow id="p" begin="0" end="60" period="7" departPos="3">
    <walk from="CW" to="CN" arrivalPos="30"/>
  </personFlow>
{_egos(3, 5, 6, "SC", "CN")}"""),
    # a one-lane roundabout (radius 25 m, arcs as shapes), circulating traffic from the west
    # arm past the south entry every 8 s; egos enter from the south and must yield to it
    "roundabout": dict(nodes="""<nodes>
  <node id="W" x="-300" y="0"/><node id="S" x="0" y="-300"/><node id="E" x="300" y="0"/><node id="N" x="0" y="300"/>
  <node id="RW" x="-25" y="0"/><node id="RS" x="0" y="-25"/><node id="RE" x="25" y="0"/><node id="RN" x="0" y="25"/>
</nodes>""", edges=f"""<edges>
  <edge id="Win" from="W" to="RW" numLanes="1" speed="13.9"/>
  <edge id="Wout" from="RW" to="W" numLanes="1" speed="13.9"/>
  <edge id="Sin" from="S" to="RS" numLanes="1" speed="13.9"/>
  <edge id="Sout" from="RS" to="S" numLanes="1" speed="13.9"/>
  <edge id="Ein" from="E" to="RE" numLanes="1" speed="13.9"/>
  <edge id="Eout" from="RE" to="E" numLanes="1" speed="13.9"/>
  <edge id="Nin" from="N" to="RN" numLanes="1" speed="13.9"/>
  <edge id="Nout" from="RN" to="N" numLanes="1" speed="13.9"/>
  <edge id="rWS" from="RW" to="RS" numLanes="1" speed="8.33" shape="{_arc(180, 270)}"/>
  <edge id="rSE" from="RS" to="RE" numLanes="1" speed="8.33" shape="{_arc(270, 360)}"/>
  <edge id="rEN" from="RE" to="RN" numLanes="1" speed="8.33" shape="{_arc(0, 90)}"/>
  <edge id="rNW" from="RN" to="RW" numLanes="1" speed="8.33" shape="{_arc(90, 180)}"/>
  <roundabout nodes="RW RS RE RN" edges="rWS rSE rEN rNW"/>
</edges>""", routes=f"""{_CAR}
  <flow id="circ" type="car" begin="0" end="60" period="8" from="Win" to="Nout" departSpeed="max"/>
{_egos(3, 5, 6, "Sin", "Nout")}"""),
    # issue 11 item 4: a straight two-lane road, a slow car (4 m/s) on the right lane ahead of
    # the ego: SUMO's lane-change model passes it on the left (speed gain) and comes back right
    "overtake": dict(nodes="""<nodes>
  <node id="W" x="0" y="0"/><node id="E" x="700" y="0"/>
</nodes>""", edges="""<edges>
  <edge id="WE" from="W" to="E" numLanes="2" speed="13.9"/>
</edges>""", routes=f"""{_CAR}
  <vType id="slow" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0" maxSpeed="4"/>
  <trip id="slow" type="slow" depart="0" from="WE" to="WE" departLane="0" departPos="100" departSpeed="max"/>
  <trip id="ego0" type="car" depart="0" from="WE" to="WE" departLane="0" departSpeed="max"/>"""),
    # issue 11 item 4: the left turn at J is made from lane 1 only, two short (~20 m) edges
    # before it; the ego starts on lane 0: it must change on the long first edge
    "strategic": dict(nodes="""<nodes>
  <node id="W" x="0" y="0"/><node id="A" x="400" y="0"/><node id="B" x="425" y="0"/>
  <node id="J" x="450" y="0"/><node id="N" x="450" y="300"/><node id="E" x="750" y="0"/>
</nodes>""", edges="""<edges>
  <edge id="WA" from="W" to="A" numLanes="2" speed="13.9"/>
  <edge id="AB" from="A" to="B" numLanes="2" speed="13.9"/>
  <edge id="BJ" from="B" to="J" numLanes="2" speed="13.9"/>
  <edge id="JN" from="J" to="N" numLanes="1" speed="13.9"/>
  <edge id="JE" from="J" to="E" numLanes="1" speed="13.9"/>
</edges>""", connections="""<connections>
  <connection from="BJ" to="JE" fromLane="0" toLane="0"/>
  <connection from="BJ" to="JN" fromLane="1" toLane="0"/>
</connections>""", routes=f"""{_CAR}
  <route id="left" edges="WA AB BJ JN"/>
  <vehicle id="ego0" type="car" depart="0" route="left" departLane="0" departSpeed="max"/>"""),
    # issue 11 item 4: three lanes narrowing to two (the right lane ends), a car every 2 s on
    # it; the ego on the middle lane: SUMO's model moves it left to let them in (cooperative)
    "cooperative": dict(nodes="""<nodes>
  <node id="W" x="0" y="0"/><node id="M" x="400" y="0"/><node id="E" x="800" y="0"/>
</nodes>""", edges="""<edges>
  <edge id="WM" from="W" to="M" numLanes="3" speed="13.9"/>
  <edge id="ME" from="M" to="E" numLanes="2" speed="13.9"/>
</edges>""", connections="""<connections>
  <connection from="WM" to="ME" fromLane="1" toLane="0"/>
  <connection from="WM" to="ME" fromLane="2" toLane="1"/>
</connections>""", routes=f"""{_CAR}
  <flow id="m" type="car" begin="0" end="60" period="2" from="WM" to="ME" departLane="0" departSpeed="max"/>
  <trip id="ego0" type="car" depart="5" from="WM" to="ME" departLane="1" departSpeed="max"/>"""),
    # issue 11 (lane changes re-checked in the blend): the overtake road; a fast car passes
    # on the left first (the model waits for it), then, while the ego blends out behind the
    # slow car, a car enters the left lane beside it: the target side turns blocked
    "abort": dict(nodes="""<nodes>
  <node id="W" x="0" y="0"/><node id="E" x="700" y="0"/>
</nodes>""", edges="""<edges>
  <edge id="WE" from="W" to="E" numLanes="2" speed="13.9"/>
</edges>""", routes=f"""{_CAR}
  <vType id="slow" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0" maxSpeed="4"/>
  <vType id="fast" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0" speedFactor="1.8"/>
  <trip id="slow" type="slow" depart="0" from="WE" to="WE" departLane="0" departPos="100" departSpeed="max"/>
  <trip id="ego0" type="car" depart="0" from="WE" to="WE" departLane="0" departSpeed="max"/>
  <trip id="fast" type="fast" depart="4.5" from="WE" to="WE" departLane="1" departSpeed="25"/>
  <trip id="beside" type="car" depart="10.6" from="WE" to="WE" departLane="1" departPos="118" departSpeed="8"/>"""),
}


def build(name: str) -> Path:
    sc = SCENARIOS[name]
    out = ROOT / name
    out.mkdir(parents=True, exist_ok=True)
    from sumo_pf.sumo.backend import sumo_binary

    netconvert = str(Path(sumo_binary()).with_name("netconvert"))
    with tempfile.TemporaryDirectory() as tmp:
        nod, edg = Path(tmp) / "n.nod.xml", Path(tmp) / "n.edg.xml"
        nod.write_text(sc["nodes"])
        edg.write_text(sc["edges"])
        con = []
        if "connections" in sc:
            (Path(tmp) / "n.con.xml").write_text(sc["connections"])
            con = ["-x", str(Path(tmp) / "n.con.xml")]
        subprocess.run([netconvert, "-n", str(nod), "-e", str(edg), *con, "-o", str(out / "net.net.xml"),
                        "--no-turnarounds", "true", "--tls.default-type", "static", "--tls.cycle.time", "60",
                        "--tls.yellow.time", str(sc.get("yellow", 4)), "--output.street-names", "false",
                        *sc.get("netconvert", ())], check=True, capture_output=True, text=True)
    (out / "routes.rou.xml").write_text(f"<routes>\n  {sc['routes'].strip()}\n</routes>\n")
    return out


def main(argv: list[str]) -> int:
    names = argv or list(SCENARIOS)
    for n in names:
        if n not in SCENARIOS:
            print(f"unknown scenario {n!r}: choose from {', '.join(SCENARIOS)}", file=sys.stderr)
            return 2
        print(build(n))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
