#!/usr/bin/env python3
"""The two child processes of tools/bench.py's one-ego benchmarks (issue #13).

``record OUT.json -- <sumo-pf run arguments>``
    The ``sumo-pf run`` process (``sumo_pf.app.cli.main`` in this process), with the SUMO
    calls that matter for the floor recorded: the command libsumo is started with, per
    simulation step the egos taken over (speed mode; lane-change mode), every setSpeed/setPreviousSpeed +
    moveToXY with its arguments, and removals. Also the wall times of the first step
    and of every step (the loop). The recording appends a few lists per step.

``replay IN.json``
    The replay floor: a process that imports only libsumo and json, starts libsumo with
    the same command, and each step does the same calls with the recorded poses: the
    egos' subscription read (the plugin's variables), setSpeed (or setPreviousSpeed) and
    moveToXY with the same lane hints, keepRoute and radius, then simulationStep.

Both print one JSON line on stdout: ``first_step`` [s] (from ``$BENCH_T0``, the parent's
``time.time()`` before it started the process, to the end of the first simulation step),
``loop`` [s] (from the end of the first step that wrote an ego pose to the end of the last
step), ``loop_steps``, ``steps``.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time


def _t0() -> float:
    return float(os.environ.get("BENCH_T0", time.time()))


def record(out: str, argv: list[str]) -> int:
    t0 = _t0()
    import libsumo

    from sumo_pf.app import cli
    from sumo_pf.sumo import backend

    rec: dict = {"cmd": None, "steps": [], "times": [], "cpu": []}
    cur: list = []
    start = libsumo.start

    def start_rec(cmd, *a, **k):
        rec["cmd"] = list(cmd)
        return start(cmd, *a, **k)

    libsumo.start = start_rec
    B = backend.SumoBackend
    step0, move0, prep0, rem0 = B.step, B.set_speed_move_xy, B.prepare_ego, B.remove
    lcm0 = B.set_lane_change_mode

    def step(self):
        step0(self)
        rec["times"].append(time.time())
        rec["cpu"].append(time.process_time())
        rec["steps"].append(list(cur))
        cur.clear()

    import numpy as np

    def move(self, ids, speeds, edges, lanes, x, y, ang, keep_route=3, match_threshold=100.0, previous=False):
        n = len(ids)

        def lst(a, typ):
            if isinstance(a, np.ndarray) and a.shape == (n,):
                return a.tolist()
            return np.broadcast_to(np.asarray(a, dtype=typ), (n,)).tolist()
        cur.append(["m", list(ids), lst(speeds, float), list(edges), [int(i) for i in lanes], lst(x, float),
                    lst(y, float), lst(ang, float), lst(keep_route, int), lst(match_threshold, float),
                    bool(previous)])
        return move0(self, ids, speeds, edges, lanes, x, y, ang, keep_route, match_threshold, previous)

    def prep(self, veh_id, speed_mode=backend.SPEED_MODE_ALL_CHECKS_OFF):
        cur.append(["p", str(veh_id), int(speed_mode)])
        return prep0(self, veh_id, speed_mode)

    def rem(self, veh_id, reason="arrived"):
        cur.append(["r", str(veh_id), reason])
        return rem0(self, veh_id, reason)

    def lcm(self, veh_id, mode):  # (the egos' copies drive under SUMO's strategic lane-change mode)
        cur.append(["l", str(veh_id), int(mode)])
        return lcm0(self, veh_id, mode)

    B.step, B.set_speed_move_xy, B.prepare_ego, B.remove = step, move, prep, rem
    B.set_lane_change_mode = lcm
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        rc = cli.main(argv)
    with open(out, "w") as fh:
        json.dump(rec, fh)
    print(json.dumps({"rc": rc, **_times(t0, rec)}))
    return 0


def _times(t0: float, rec: dict) -> dict:
    times, cpu, steps = rec["times"], rec["cpu"], rec["steps"]
    first_move = next((k for k, ev in enumerate(steps) if any(e[0] == "m" for e in ev)), None)
    if first_move is None or not times:
        return {"first_step": (times[0] - t0) if times else None, "first_step_cpu": cpu[0] if cpu else None,
                "loop": None, "loop_cpu": None, "loop_steps": 0, "steps": len(steps)}
    return {"first_step": times[0] - t0, "first_step_cpu": cpu[0], "loop": times[-1] - times[first_move],
            "loop_cpu": cpu[-1] - cpu[first_move], "loop_steps": len(times) - 1 - first_move,
            "steps": len(steps)}


def replay(path: str) -> int:
    t0 = _t0()
    with open(path) as fh:
        rec = json.load(fh)
    import libsumo
    from libsumo import constants as tc

    variables = [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION,
                 tc.VAR_LANEPOSITION_LAT, tc.VAR_ROAD_ID, tc.VAR_ROUTE_INDEX]  # the plugin's EGO_VARIABLES
    cmd = list(rec["cmd"])
    tmp = tempfile.mkdtemp(prefix="bench_replay_")  # the run's own output files (safety log, SSM)
    for i, a in enumerate(cmd):
        if "sumo_pf_safety_" in a:
            cmd[i] = os.path.join(tmp, os.path.basename(a))
    libsumo.start(cmd)
    veh, simstep = libsumo.vehicle, libsumo.simulationStep
    read, set_speed, set_prev, move = (veh.getAllSubscriptionResults, veh.setSpeed, veh.setPreviousSpeed,
                                       veh.moveToXY)
    times, cpu = [], []
    egos = 0
    for events in rec["steps"]:
        res = read() if egos else None
        for ev in events:
            if ev[0] == "m":
                _, ids, v, edges, lanes, x, y, ang, kr, mt, prev = ev
                if res is None:  # an ego taken over in this step: its results are there at once
                    res = read()
                sp = set_prev if prev else set_speed
                for i, vid in enumerate(ids):
                    _ = res[vid][tc.VAR_POSITION]
                    sp(vid, v[i])
                    move(vid, edges[i], lanes[i], x[i], y[i], ang[i], kr[i], mt[i])
            elif ev[0] == "p":
                veh.setSpeedMode(ev[1], ev[2])
                veh.setLaneChangeMode(ev[1], 0)
                veh.subscribe(ev[1], variables)
                egos += 1
            elif ev[0] == "l":
                veh.setLaneChangeMode(ev[1], ev[2])
            else:  # unsubscribe first (else SUMO 1.28's next step fails, as in the plugin's backend)
                veh.unsubscribe(ev[1])
                veh.remove(ev[1], tc.REMOVE_ARRIVED)
                egos -= 1
        simstep()
        times.append(time.time())
        cpu.append(time.process_time())
    libsumo.close()
    print(json.dumps(_times(t0, {"times": times, "cpu": cpu, "steps": rec["steps"]})))
    return 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "record":
        argv = sys.argv[3:]
        sys.exit(record(sys.argv[2], argv[1:] if argv[:1] == ["--"] else argv))
    if len(sys.argv) == 3 and sys.argv[1] == "replay":
        sys.exit(replay(sys.argv[2]))
    sys.exit("usage: bench_replay.py record OUT.json -- <sumo-pf run args> | replay IN.json")
