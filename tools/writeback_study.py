#!/usr/bin/env python3
"""How to write an ego's pose back to SUMO: cost and correctness of the options (issue #5).

Usage::

    python tools/writeback_study.py            # the table of the README (about a minute)
    python tools/writeback_study.py --quick    # fewer steps

A 3-lane ring of radius 200 m is built with netconvert; its lanes carry many shape
points (as accurate curved lanes do). Five vehicles drive on the middle lane, 0.3 m
left of its centre, at 20 m/s (dt 0.1 s, speed mode 0, setSpeed each step); every
step each is placed at its exact next pose on the circle by one write-back option:

* ``xy3``: moveToXY keepRoute 3 (match against the route, exact x/y), hints, 100 m;
* ``xy2``: moveToXY keepRoute 2 (local match, exact x/y), edge/lane hints, 100 m;
* ``xy2-5m``: the same with matchThreshold 5 m (what sumo_pf's "auto" uses);
* ``moveTo+lat``: vehicle.moveTo(lane, pos) + setLateralLanePosition (lane based).

Measured per call (libsumo, median over steps) and after each step: the position
error of SUMO's vehicle against the target [m], the lateral-offset error, the heading
error [deg] while the target heading swings by +-2.9 deg about the lane direction,
and SUMO's route index after more than a lap (right = it counts the laps).
Raw SUMO API on purpose: it measures SUMO, not our seam.
"""
from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

R = 200.0
LANES = 3
V = 20.0
DT = 0.1
LAT = 0.3
N_VEH = 5


def sumo_bin(name: str) -> str:
    import sumo

    return str(Path(sumo.SUMO_HOME) / "bin" / name)


def build_ring(tmp: Path, edges: int, points: int, laps: int) -> tuple[Path, Path]:
    """Ring of ``edges`` arcs with ``points`` shape points each; route ``laps`` laps."""
    nodes, eds = [], []
    for k in range(edges):
        a = 2 * math.pi * k / edges
        nodes.append(f'<node id="n{k}" x="{R * math.cos(a):.4f}" y="{R * math.sin(a):.4f}" type="priority"/>')
    for k in range(edges):
        t = np.linspace(2 * math.pi * k / edges, 2 * math.pi * (k + 1) / edges, points)
        shape = " ".join(f"{R * math.cos(u):.4f},{R * math.sin(u):.4f}" for u in t)
        eds.append(f'<edge id="e{k}" from="n{k}" to="n{(k + 1) % edges}" numLanes="{LANES}" speed="30" '
                   f'shape="{shape}"/>')
    tag = f"{edges}x{points}x{laps}"
    (tmp / f"{tag}.nod.xml").write_text("<nodes>" + "".join(nodes) + "</nodes>\n")
    (tmp / f"{tag}.edg.xml").write_text("<edges>" + "".join(eds) + "</edges>\n")
    net = tmp / f"{tag}.net.xml"
    subprocess.run([sumo_bin("netconvert"), "-n", str(tmp / f"{tag}.nod.xml"), "-e", str(tmp / f"{tag}.edg.xml"),
                    "-o", str(net), "--no-turnarounds", "true", "--offset.disable-normalization", "true"],
                   check=True, capture_output=True)
    route = " ".join(f"e{k % edges}" for k in range(edges * laps))
    vs = "\n".join(f'<vehicle id="v{i}" type="t" route="r" depart="0" departLane="1" departPos="{5 + 12 * i}" '
                   f'departSpeed="{V}"/>' for i in range(N_VEH))
    rou = tmp / f"{tag}.rou.xml"
    rou.write_text(f'<routes><vType id="t" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0"/>'
                   f'<route id="r" edges="{route}"/>\n{vs}\n</routes>\n')
    return net, rou


def run_option(net: Path, rou: Path, edges: int, option: str, steps: int) -> dict:
    import libsumo as ls
    import sumolib

    snet = sumolib.net.readNet(str(net), withInternal=True)
    ls.start([sumo_bin("sumo"), "-n", str(net), "-r", str(rou), "--step-length", str(DT), "--no-step-log", "true",
              "--no-warnings", "true", "--duration-log.disable", "true"])
    veh = ls.vehicle
    try:
        ls.simulationStep()
        ids = list(veh.getIDList())
        for v in ids:
            veh.setSpeedMode(v, 0)
            veh.setLaneChangeMode(v, 0)
        ls.simulationStep()
        r_lane = {}
        state = {}
        for v in ids:
            x, y = veh.getPosition(v)
            lane = veh.getLaneID(v)
            sh = snet.getLane(lane).getShape()
            r_lane[v] = math.hypot(*sh[len(sh) // 2])
            state[v] = math.atan2(y, x)
        cost, pos_err, lat_err, ang_err = [], [], [], []
        for k in range(steps):
            th = 0.05 * math.sin(0.05 * k)  # heading about the tangent [rad]
            targets = []
            for v in ids:
                r = r_lane[v] - LAT  # left of a counter-clockwise ring is inwards
                state[v] += V * DT / r
                phi = state[v]
                x, y = r * math.cos(phi), r * math.sin(phi)
                ang = (90.0 - math.degrees(phi + math.pi / 2 + th)) % 360.0
                e = int((phi % (2 * math.pi)) // (2 * math.pi / edges))
                lane = f"e{e}_1"
                pos = None
                if option == "moveTo+lat":  # lane position of the target (not timed: the plugin knows it)
                    ln = snet.getLane(lane)
                    pos = min(ln.getClosestLanePosAndDist((x, y))[0], ln.getLength() - 0.01)
                targets.append((v, x, y, ang, f"e{e}", lane, pos))
            t0 = time.perf_counter()
            for v, x, y, ang, edge, lane, pos in targets:
                veh.setSpeed(v, V)
                if option == "xy3":
                    veh.moveToXY(v, edge, 1, x, y, ang, 3, 100.0)
                elif option == "xy2":
                    veh.moveToXY(v, edge, 1, x, y, ang, 2, 100.0)
                elif option == "xy2-5m":
                    veh.moveToXY(v, edge, 1, x, y, ang, 2, 5.0)
                else:
                    veh.moveTo(v, lane, pos)
                    veh.setLateralLanePosition(v, LAT)
            cost.append((time.perf_counter() - t0) / len(ids))
            ls.simulationStep()
            if k >= 3:
                for v, x, y, _ang, _edge, _lane, _pos in targets:
                    px, py = veh.getPosition(v)
                    pos_err.append(math.hypot(px - x, py - y))
                    lat_err.append(abs(veh.getLateralLanePosition(v) - LAT))
                    ang_err.append(abs((veh.getAngle(v) - ang + 180.0) % 360.0 - 180.0))
        ridx = [veh.getRouteIndex(v) for v in ids]
        expect = [int(state[v] // (2 * math.pi / edges)) for v in ids]  # edges passed so far
        return dict(cost=statistics.median(cost) * 1e6, pos=float(np.median(pos_err)), pos_max=max(pos_err),
                    lat=max(lat_err), ang=max(ang_err), laps=min(state.values()) / (2 * math.pi),
                    ridx_ok=all(abs(a - b) <= 1 for a, b in zip(ridx, expect)))
    finally:
        ls.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="60 steps only (less than a lap)")
    a = ap.parse_args(argv)
    lap_steps = int(2 * math.pi * R / (V * DT))
    configs = [(4, 400, 20), (4, 40, 20), (80, 20, 1)]
    options = ["xy3", "xy2", "xy2-5m", "moveTo+lat"]
    tmp = Path(tempfile.mkdtemp(prefix="sumo_pf_wb_"))
    print(f"# write-back study: {LANES}-lane ring R={R:g} m, {N_VEH} vehicles 0.3 m off the middle lane centre, "
          f"{V:g} m/s, dt {DT:g} s (libsumo); looped routes driven for 1.1 laps")
    print(f"{'edges x points, route':28} {'option':11} {'us/call':>8} {'pos err med/max [m]':>20} "
          f"{'lat err [m]':>11} {'heading err [deg]':>17} {'route index':>12}")
    for edges, points, laps in configs:
        net, rou = build_ring(tmp, edges, points, laps)
        # looped routes: more than a lap (does the route index count the laps?); one lap: 90% of it
        steps = 60 if a.quick else int(1.1 * lap_steps) if laps > 1 else int(0.9 * lap_steps)
        for opt in options:
            r = run_option(net, rou, edges, opt, steps)
            ri = "right" if r["ridx_ok"] else f"wrong ({r['laps']:.1f} laps)"
            label = f"{edges} x {points}, {edges * laps}-edge route"
            print(f"{label:28} {opt:11} {r['cost']:8.1f} {r['pos']:9.3f} / {r['pos_max']:7.3f} "
                  f"{r['lat']:11.3f} {r['ang']:17.2f} {ri:>12}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
