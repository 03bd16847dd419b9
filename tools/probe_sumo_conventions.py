#!/usr/bin/env python3
"""Measure the SUMO conventions and pitfalls that ``sumo_pf.sumo.backend`` relies on.

Builds a tiny network in a temporary directory with netconvert (a straight
2-lane 500 m road AB, a curved 2-lane edge BC, a junction C where the road
diverges into CD / CE, and a separate 4-edge ring R0..R3), then drives an ego
vehicle with ``vehicle.moveToXY`` through libsumo and prints measured facts.

Run:  python tools/probe_sumo_conventions.py
Raw SUMO API on purpose (no sumo_pf import): it measures SUMO, not our seam.
"""

from __future__ import annotations

import itertools
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import sumo
import libsumo as ls
from libsumo import constants as tc

DT = 0.1
BIN = Path(sumo.SUMO_HOME) / "bin"

NODES = """<nodes>
  <node id="A" x="0" y="0"/><node id="B" x="500" y="0"/><node id="C" x="600" y="100" type="priority"/>
  <node id="D" x="800" y="150"/><node id="E" x="800" y="50"/>
  <node id="r0" x="0" y="-300"/><node id="r1" x="200" y="-300"/>
  <node id="r2" x="200" y="-500"/><node id="r3" x="0" y="-500"/>
</nodes>"""
EDGES = """<edges>
  <edge id="AB" from="A" to="B" numLanes="2" speed="30"/>
  <edge id="BC" from="B" to="C" numLanes="2" speed="30" shape="500,0 550,8 585,35 600,100"/>
  <edge id="CD" from="C" to="D" numLanes="1" speed="30"/>
  <edge id="CE" from="C" to="E" numLanes="1" speed="30"/>
  <edge id="R0" from="r0" to="r1" speed="30"/><edge id="R1" from="r1" to="r2" speed="30"/>
  <edge id="R2" from="r2" to="r3" speed="30"/><edge id="R3" from="r3" to="r0" speed="30"/>
</edges>"""
ROUTES = """<routes>
  <vType id="car" length="4.2" minGap="2.5" maxSpeed="50" accel="2.6" decel="4.5"
         emergencyDecel="9" sigma="0" speedFactor="1"/>
  <route id="main" edges="AB BC CD"/>
  <route id="ring2" edges="R0 R1 R2 R3 R0 R1 R2 R3"/>
</routes>"""


def build(tmp: Path) -> tuple[Path, Path]:
    (tmp / "n.nod.xml").write_text(NODES)
    (tmp / "n.edg.xml").write_text(EDGES)
    (tmp / "r.rou.xml").write_text(ROUTES)
    net = tmp / "n.net.xml"
    subprocess.run([str(BIN / "netconvert"), "-n", str(tmp / "n.nod.xml"), "-e", str(tmp / "n.edg.xml"),
                    "-o", str(net), "--no-turnarounds", "--no-warnings"], check=True, capture_output=True)
    return net, tmp / "r.rou.xml"


class Sim:
    """One libsumo run with a log file, closed on exit."""

    def __init__(self, tmp: Path, net: Path, rou: Path, tag: str, extra: list[str] | None = None):
        self.log = tmp / f"{tag}.log"
        self._warn: Counter | None = None
        sys.stderr.flush()
        self._saved_fd = os.dup(2)  # SUMO echoes warnings on fd 2: keep the report readable
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        ls.start([str(BIN / "sumo"), "-n", str(net), "-r", str(rou), "--step-length", str(DT),
                  "--no-step-log", "true", "--log", str(self.log), "--collision.action", "warn",
                  "--duration-log.disable", "true"] + (extra or []))

    def __enter__(self) -> "Sim":
        return self

    def __exit__(self, *exc: object) -> None:
        ls.close()
        os.dup2(self._saved_fd, 2)
        os.close(self._saved_fd)

    def warnings(self) -> Counter:
        """Warnings by kind (ids/numbers blanked); valid after the simulation is closed."""
        c: Counter = Counter()
        for line in self.log.read_text().splitlines():
            if line.startswith("Warning:"):
                key = re.sub(r"'[^']*'", "'*'", line)
                key = re.sub(r"\(.*", "", key)
                key = re.sub(r"-?\d+(\.\d+)?", "#", key)
                c[key[9:90].strip()] += 1
        return c


def polyline(edges: list[str], lane_index: int = 0) -> np.ndarray:
    pts: list[tuple[float, float]] = []
    for e in edges:
        n = ls.edge.getLaneNumber(e)
        for p in ls.lane.getShape(f"{e}_{min(lane_index, n - 1)}"):
            if not pts or math.dist(pts[-1], p) > 1e-6:
                pts.append(p)
    return np.asarray(pts, float)


class Path2D:
    """Arc-length parameterised polyline: pose(s) -> x, y, math heading [rad]."""

    def __init__(self, pts: np.ndarray):
        self.p = pts
        seg = np.diff(pts, axis=0)
        self.len = np.hypot(seg[:, 0], seg[:, 1])
        self.s = np.concatenate([[0.0], np.cumsum(self.len)])
        self.head = np.arctan2(seg[:, 1], seg[:, 0])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def pose(self, s: float) -> tuple[float, float, float]:
        i = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.len) - 1))
        t = (s - self.s[i]) / self.len[i]
        x, y = self.p[i] + t * (self.p[i + 1] - self.p[i])
        return float(x), float(y), float(self.head[i])


def compass(psi: float) -> float:
    return (90.0 - math.degrees(psi)) % 360.0


def add_ego(vid: str, route: str, pos: float = 10.0, lane: int = 0, speed: float = 0.0) -> None:
    ls.vehicle.add(vid, route, typeID="car", departPos=str(pos), departLane=str(lane), departSpeed=str(speed))


def hdr(t: str) -> None:
    print(f"\n=== {t} ===")


# ---------------------------------------------------------------------------------------------
def e1_timing(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E1 when does moveToXY take effect")
    with Sim(tmp, net, rou, "e1"):
        add_ego("ego", "main", pos=20.0)
        ls.simulationStep()
        x0, y0 = ls.vehicle.getPosition("ego")
        ls.vehicle.moveToXY("ego", "AB", 0, x0 + 2.0, y0, 90.0, 1)
        x1, _ = ls.vehicle.getPosition("ego")
        t_call = ls.simulation.getTime()
        ls.simulationStep()
        x2, _ = ls.vehicle.getPosition("ego")
        ls.simulationStep()  # no new move: SUMO's own model takes over again
        x3, _ = ls.vehicle.getPosition("ego")
        print(f"bumper x before={x0:.3f}, right after call={x1:.3f} (old pose), after 1 step={x2:.3f} "
              f"(target {x0 + 2:.3f}); time at call={t_call:.1f}s")
        print(f"one step later without a new moveToXY: x={x3:.3f} (SUMO drives again, "
              f"speed={ls.vehicle.getSpeed('ego'):.3f} m/s)")


def e2_lateral(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E2 keepRoute bits and lateral offset (target 0.60 m left of lane centre; curve: 0.30 m)")
    for extra, label in (([], "default (no sublane)"), (["--lateral-resolution", "0.4"], "--lateral-resolution 0.4")):
        for kr in (0, 1, 2, 3, 4, 5, 6):
            with Sim(tmp, net, rou, f"e2_{kr}", extra):
                add_ego("ego", "main", pos=50.0)
                ls.simulationStep()
                path = Path2D(polyline(["AB", "BC"], 0))
                out = []
                for s, off in ((60.0, 0.6), (560.0, 0.3)):
                    x, y, psi = path.pose(s)
                    tx, ty = x - off * math.sin(psi), y + off * math.cos(psi)
                    try:
                        ls.vehicle.moveToXY("ego", "", 0, tx, ty, compass(psi), kr)
                        ls.simulationStep()
                        px, py = ls.vehicle.getPosition("ego")
                        err = math.hypot(px - tx, py - ty)
                        out.append(f"err={err:.3f}m lat={ls.vehicle.getLateralLanePosition('ego'):+.3f} "
                                   f"lane={ls.vehicle.getLaneID('ego')} ang={ls.vehicle.getAngle('ego'):.2f}"
                                   f"/{compass(psi):.2f}")
                    except ls.TraCIException as ex:
                        out.append(f"TraCIException {ex}")
                print(f"[{label}] keepRoute={kr}: straight {out[0]} | curve {out[1]}")


def _drive(vid: str, path: Path2D, s0: float, speeds: list[float], kr: int, hint: bool = True,
           set_speed: bool = False) -> list[tuple[float, float, float]]:
    """moveToXY along path; returns (true speed, reported speed, reported accel) per step."""
    res = []
    s = s0
    for v in speeds:
        s += v * DT
        x, y, psi = path.pose(s)
        if set_speed:
            ls.vehicle.setSpeed(vid, v)
        edge = ls.vehicle.getRoadID(vid) if hint else ""
        ls.vehicle.moveToXY(vid, edge if not edge.startswith(":") else "", -1 if not hint else 0,
                            x, y, compass(psi), kr)
        ls.simulationStep()
        res.append((v, ls.vehicle.getSpeed(vid), ls.vehicle.getAcceleration(vid)))
    return res


def e3_speed(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E3 speed SUMO reports after moveToXY "
        "(dt=0.1 s, vType maxSpeed 50, decel 4.5, emergencyDecel 9, lane limit 30)")
    profile = [20.0] * 20 + [5.0] * 10 + [40.0] * 10 + [70.0] * 5
    pick = {19: "cruise 20", 20: "1st step 20->5 (-150 m/s^2)", 29: "cruise 5",
            30: "1st step 5->40", 39: "cruise 40 (>lane 30)", 44: "70 (>maxSpeed 50)"}
    for sm, set_speed in ((None, False), (0, False), (None, True), (0, True), (32, True)):
        with Sim(tmp, net, rou, "e3") as sim:
            add_ego("ego", "main", pos=100.0, lane=1, speed=20.0)
            ls.simulationStep()
            ls.vehicle.setLaneChangeMode("ego", 0)
            if sm is not None:
                ls.vehicle.setSpeedMode("ego", sm)
            path = Path2D(polyline(["AB", "BC", "CD"], 1))
            s0 = ls.vehicle.getLanePosition("ego")
            r = _drive("ego", path, s0, profile, kr=1, set_speed=set_speed)
        parts = [f"{lbl}: true {r[i][0]:.1f} rep {r[i][1]:.2f}" for i, lbl in pick.items()]
        print(f"speedMode={'default(31)' if sm is None else sm}, setSpeed(v) before move={set_speed}:")
        print("   " + "; ".join(parts))
        print(f"   warnings: {dict(sim.warnings()) or '{}'}")


def e3b_follower(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E3b what a SUMO follower sees: ego moved at 10 m/s, follower 30 m behind at 14 m/s (accelerates to 30)")
    for set_speed in (False, True):
        with Sim(tmp, net, rou, "e3b") as sim:
            add_ego("ego", "main", pos=80.0, lane=0, speed=10.0)
            ls.simulationStep()
            add_ego("fol", "main", pos=50.0, lane=0, speed=14.0)
            ls.simulationStep()
            assert "fol" in ls.vehicle.getIDList(), "follower not inserted"
            ls.vehicle.setLaneChangeMode("ego", 0)
            ls.vehicle.setLaneChangeMode("fol", 0)
            ls.vehicle.setSpeedMode("ego", 0)
            path = Path2D(polyline(["AB"], 0))
            s = ls.vehicle.getLanePosition("ego")
            gaps = []
            sim_coll = 0
            for _ in range(60):
                s += 10.0 * DT
                x, y, psi = path.pose(s)
                if set_speed:
                    ls.vehicle.setSpeed("ego", 10.0)
                ls.vehicle.moveToXY("ego", "AB", 0, x, y, compass(psi), 1)
                ls.simulationStep()
                sim_coll += ls.simulation.getCollidingVehiclesNumber()
                lead = ls.vehicle.getLeader("fol", 100.0) if "fol" in ls.vehicle.getIDList() else None
                gaps.append(lead[1] if lead and lead[0] == "ego" else math.nan)
            rep = ls.vehicle.getSpeed("ego")
            vf = ls.vehicle.getSpeed("fol") if "fol" in ls.vehicle.getIDList() else math.nan
        min_gap = np.nanmin(gaps) if np.isfinite(gaps).any() else math.nan
        print(f"setSpeed(10) each step={set_speed}: ego reported speed={rep:.2f} (true 10), follower speed "
              f"after 6 s={vf:.2f}, min gap={min_gap:.2f} m, collisions={sim_coll}; "
              f"warnings={dict(sim.warnings()) or '{}'}")


def e4_warnings(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E4 warnings of a moveToXY loop along AB->BC->CD lane centre at 15 m/s, 3 SUMO followers")
    configs = [
        ("plain kr=1 (lane 1 = route lane)", dict(kr=1, sm=None, lcm=None, set_speed=False, lane=1)),
        ("kr=1, lcm=0", dict(kr=1, sm=None, lcm=0, set_speed=False, lane=1)),
        ("kr=1, lcm=0, sm=0", dict(kr=1, sm=0, lcm=0, set_speed=False, lane=1)),
        ("kr=1, lcm=0, sm=0, setSpeed", dict(kr=1, sm=0, lcm=0, set_speed=True, lane=1)),
        ("kr=2+edge hint, lcm=0, sm=0, setSpeed", dict(kr=2, sm=0, lcm=0, set_speed=True, lane=1)),
        ("kr=3+edge hint, lcm=0, sm=0, setSpeed", dict(kr=3, sm=0, lcm=0, set_speed=True, lane=1)),
        ("kr=3 no hint, lcm=0, sm=0, setSpeed", dict(kr=3, sm=0, lcm=0, set_speed=True, lane=1, nohint=True)),
        ("kr=1, lcm=0, sm=0, setSpeed, lane 0 (BC_0 has no link to CD)",
         dict(kr=1, sm=0, lcm=0, set_speed=True, lane=0)),
    ]
    for name, c in configs:
        with Sim(tmp, net, rou, "e4") as sim:
            add_ego("ego", "main", pos=30.0, lane=c["lane"], speed=15.0)
            for k in range(3):
                add_ego(f"f{k}", "main", pos=5.0, lane=k % 2, speed=15.0)
                ls.simulationStep()
            if c["lcm"] is not None:
                ls.vehicle.setLaneChangeMode("ego", c["lcm"])
            if c["sm"] is not None:
                ls.vehicle.setSpeedMode("ego", c["sm"])
            path = Path2D(polyline(["AB", "BC", "CD"], c["lane"]))
            s = ls.vehicle.getLanePosition("ego")
            lanes = set()
            while s < path.length - 30:
                s += 15.0 * DT
                x, y, psi = path.pose(s)
                if c["set_speed"]:
                    ls.vehicle.setSpeed("ego", 15.0)
                road = ls.vehicle.getRoadID("ego")
                hint = road if (c["kr"] & 2 and not c.get("nohint") and not road.startswith(":")) else ""
                ls.vehicle.moveToXY("ego", hint, ls.vehicle.getLaneIndex("ego") if hint else -1,
                                    x, y, compass(psi), c["kr"])
                ls.simulationStep()
                lanes.add(ls.vehicle.getLaneID("ego"))
        print(f"{name}: lanes={sorted(lanes)}; warnings={dict(sim.warnings()) or '{}'}")


def e5_route_end(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E5 route end (route AB BC CD, ego moved at 15 m/s along lane 1/1/0 up to and past the end of CD)")
    for mode in ("push past end kr=1", "push past end kr=3", "remove(REMOVE_ARRIVED) at end",
                 "release 15 m before end"):
        kr = 3 if "kr=3" in mode else 1
        arrived: list[tuple[float, str]] = []
        note = ""
        with Sim(tmp, net, rou, "e5") as sim:
            add_ego("ego", "main", pos=300.0, lane=1, speed=15.0)
            ls.simulationStep()
            ls.vehicle.setSpeedMode("ego", 0)
            ls.vehicle.setLaneChangeMode("ego", 0)
            path = Path2D(polyline(["AB", "BC", "CD"], 1))
            s = 300.0
            for _ in range(400):
                if "ego" not in ls.vehicle.getIDList():
                    break
                s += 15.0 * DT
                if mode.startswith("release") and s > path.length - 15.0:
                    ls.vehicle.setSpeed("ego", -1)  # give control back to SUMO
                    ls.vehicle.setSpeedMode("ego", 31)
                elif mode.startswith("remove") and s >= path.length - 0.5:
                    ls.vehicle.remove("ego", tc.REMOVE_ARRIVED)
                    note = (f"getArrivedIDList right after remove()={ls.simulation.getArrivedIDList()}, "
                            "after the next step=")
                else:
                    x, y, psi = path.pose(min(s, path.length - 1e-6))
                    if s > path.length:  # extrapolate straight beyond the end
                        x += (s - path.length) * math.cos(psi)
                        y += (s - path.length) * math.sin(psi)
                    ls.vehicle.setSpeed("ego", 15.0)
                    try:
                        ls.vehicle.moveToXY("ego", "", -1, x, y, compass(psi), kr)
                    except ls.TraCIException as ex:
                        note = f"moveToXY raised at s-end={s - path.length:+.1f} m: {ex}"
                        break
                ls.simulationStep()
                arrived += [(s - path.length, v) for v in ls.simulation.getArrivedIDList()]
                if note.endswith("step="):
                    note += str(ls.simulation.getArrivedIDList())
                if mode.startswith("push") and s > path.length + 30.0:
                    note = (f"at s-end=+{s - path.length:.1f} m still in sim: road={ls.vehicle.getRoadID('ego')!r} "
                            f"lanePos={ls.vehicle.getLanePosition('ego'):.2f} "
                            f"(CD_0 length {ls.lane.getLength('CD_0'):.2f})")
                    break
            gone = "ego" not in ls.vehicle.getIDList()
        print(f"{mode}: arrived list={[(round(d, 2), v) for d, v in arrived]}, gone={gone}; {note}; "
              f"warnings={dict(sim.warnings()) or '{}'}")


def e6_loop(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E6 looped route R0 R1 R2 R3 R0 R1 R2 R3 (ring driven twice at 10 m/s, then released)")
    for kr, hint in ((1, False), (1, True), (0, False), (2, True), (2, False), (3, True)):
        err = ""
        idx: list[int] = []
        with Sim(tmp, net, rou, "e6") as sim:
            add_ego("ego", "ring2", pos=5.0, speed=10.0)
            ls.simulationStep()
            ls.vehicle.setSpeedMode("ego", 0)
            ls.vehicle.setLaneChangeMode("ego", 0)
            ring = ["R0", "R1", "R2", "R3"]
            path = Path2D(polyline(ring + ring, 0))
            s = 5.0
            while s < path.length - 20.0:
                s += 10.0 * DT
                x, y, psi = path.pose(s)
                road = ls.vehicle.getRoadID("ego")
                h = road if (hint and not road.startswith(":")) else ""
                try:
                    ls.vehicle.setSpeed("ego", 10.0)
                    ls.vehicle.moveToXY("ego", h, 0 if h else -1, x, y, compass(psi), kr)
                except ls.TraCIException as ex:
                    err = str(ex)
                    break
                ls.simulationStep()
                idx.append(ls.vehicle.getRouteIndex("ego"))
            route_len = len(ls.vehicle.getRoute("ego"))
            ls.vehicle.setSpeed("ego", -1)
            arrived_after = None
            for k in range(600):
                ls.simulationStep()
                if "ego" in ls.simulation.getArrivedIDList():
                    arrived_after = (k + 1) * DT
                    break
        mono = all(b >= a for a, b in zip(idx, idx[1:]))
        seq = [k for k, _ in itertools.groupby(idx)]
        print(f"keepRoute={kr} hint={'edge' if hint else 'none'}: route index sequence={seq} monotone={mono} "
              f"route len={route_len}; released 20 m before end -> arrived after "
              f"{arrived_after if arrived_after is None else round(arrived_after, 1)} s {err}; "
              f"warnings={dict(sim.warnings()) or '{}'}")


def e7_cost(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E7 cost per call (libsumo, same process; median of 5 x 2000 calls)")
    with Sim(tmp, net, rou, "e7"):
        add_ego("ego", "main", pos=100.0, speed=10.0)
        ls.simulationStep()
        x, y = ls.vehicle.getPosition("ego")
        calls = {
            "moveToXY kr=1, no hint": lambda: ls.vehicle.moveToXY("ego", "", -1, x + 1, y, 90.0, 1),
            "moveToXY kr=1, edge hint": lambda: ls.vehicle.moveToXY("ego", "AB", 0, x + 1, y, 90.0, 1),
            "moveToXY kr=2, edge hint": lambda: ls.vehicle.moveToXY("ego", "AB", 0, x + 1, y, 90.0, 2),
            "moveToXY kr=2, no hint": lambda: ls.vehicle.moveToXY("ego", "", -1, x + 1, y, 90.0, 2),
            "moveToXY kr=0, no hint": lambda: ls.vehicle.moveToXY("ego", "", -1, x + 1, y, 90.0, 0),
            "moveTo(lane, pos)": lambda: ls.vehicle.moveTo("ego", "AB_0", 101.0),
            "setSpeed": lambda: ls.vehicle.setSpeed("ego", 10.0),
            "getPosition": lambda: ls.vehicle.getPosition("ego"),
        }
        for name, f in calls.items():
            ts = []
            for _ in range(5):
                t0 = time.perf_counter()
                for _ in range(2000):
                    f()
                ts.append((time.perf_counter() - t0) / 2000 * 1e6)
            print(f"{name:28s} {np.median(ts):7.2f} us")
        ls.vehicle.subscribe("ego", [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED])
        ls.simulationStep()
        t0 = time.perf_counter()
        for _ in range(2000):
            ls.vehicle.getSubscriptionResults("ego")
        print(f"{'getSubscriptionResults(3 var)':28s} {(time.perf_counter() - t0) / 2000 * 1e6:7.2f} us")
    import traci  # socket TraCI for comparison (separate SUMO process)

    traci.start([str(BIN / "sumo"), "-n", str(net), "-r", str(rou), "--no-step-log", "true", "--no-warnings", "true"],
                label="probe_cost", doSwitch=False)
    conn = traci.getConnection("probe_cost")
    try:
        conn.vehicle.add("ego", "main", typeID="car", departPos="100", departSpeed="10")
        conn.simulationStep()
        x, y = conn.vehicle.getPosition("ego")
        t0 = time.perf_counter()
        for _ in range(1000):
            conn.vehicle.moveToXY("ego", "AB", 0, x + 1, y, 90.0, 3)
        print(f"{'socket TraCI moveToXY kr=3':28s} {(time.perf_counter() - t0) / 1000 * 1e6:7.2f} us")
    finally:
        conn.close()


def e8_bumper(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E8 position convention (vehicle inserted at lanePos 100 on AB_0, length 4.2)")
    with Sim(tmp, net, rou, "e8"):
        add_ego("ego", "main", pos=100.0, speed=0.0)
        ls.vehicle.setSpeed("ego", 0.0)
        ls.simulationStep()
        x, y = ls.vehicle.getPosition("ego")
        print(f"getLanePosition={ls.vehicle.getLanePosition('ego'):.3f}, getPosition x={x:.3f} "
              f"(lane starts at x={ls.lane.getShape('AB_0')[0][0]:.3f}) => position is the FRONT bumper; "
              f"getAngle={ls.vehicle.getAngle('ego'):.2f} deg for an eastbound lane (compass: 0=N, 90=E)")
        ls.vehicle.moveToXY("ego", "", -1, x, y, float(np.float32(90.0)), 1)
        try:
            ls.vehicle.moveToXY("ego", "", np.int64(0), x, y, 90.0, 1)
            print("numpy.int64 laneIndex accepted")
        except TypeError as ex:
            print(f"numpy.int64 laneIndex rejected by libsumo: TypeError ({str(ex).splitlines()[0][:80]})")
        try:
            ls.vehicle.moveToXY("ego", "", -1, np.float32(x), y, 90.0, 1)
            print("numpy.float32 x accepted")
        except TypeError as ex:
            print(f"numpy.float32 x rejected by libsumo: TypeError ({str(ex).splitlines()[0][:80]})")
        try:
            ls.vehicle.getSpeed("nope")
        except ls.TraCIException as ex:
            print(f"unknown id -> libsumo.TraCIException: {ex}")
        ls.simulationStep()  # flush the pending moveToXY (see E9)


def e9_stale(tmp: Path, net: Path, rou: Path) -> None:
    hdr("E9 libsumo: close() with a moveToXY still pending (no step after it), then a new simulation")
    for flush in (False, True):
        with Sim(tmp, net, rou, "e9a"):
            add_ego("ego", "main", pos=100.0)
            ls.simulationStep()
            x, y = ls.vehicle.getPosition("ego")
            ls.vehicle.moveToXY("ego", "", -1, x + 1.0, y, 90.0, 1)
            if flush:
                ls.simulationStep()
        with Sim(tmp, net, rou, "e9b"):
            add_ego("ego", "main", pos=20.0)
            add_ego("other", "main", pos=40.0)
            for _ in range(3):
                ls.simulationStep()
            print(f"step after last move before close={flush}: vehicles in 2nd sim={ls.vehicle.getIDList()} "
                  f"(expected ('ego', 'other')); getPosition('ego')={ls.vehicle.getPosition('ego')}")


def main(argv: list[str] | None = None) -> int:
    import argparse

    first = (__doc__ or "").strip().split("\n\n")[0]
    argparse.ArgumentParser(
        prog="probe_sumo_conventions.py", description=first,
        epilog="Takes no options: it builds its network in a temporary folder, prints what it measured "
               "(about a minute) and leaves nothing behind.").parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="sumo_probe_") as d:
        tmp = Path(d)
        net, rou = build(tmp)
        print(f"network built in {tmp}; step length {DT} s")
        for f in (e8_bumper, e1_timing, e2_lateral, e3_speed, e3b_follower, e4_warnings, e5_route_end, e6_loop,
                  e7_cost, e9_stale):
            f(tmp, net, rou)
    return 0


if __name__ == "__main__":
    sys.exit(main())
