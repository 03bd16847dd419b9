#!/usr/bin/env python3
"""Cost of the loop's foot-point projection on a real curvy route (issue #13 item 1).

Usage::

    python tools/projection_bench.py                 # Wildau (../shared/nets), dt 0.02 s
    python tools/projection_bench.py --egos 1 100 1000 --repeats 3

1. Drives one ego with ``StepLoop`` along a route of a real map (default: a Wildau trip
   through its roundabouts, routed by SUMO) and keeps its path and its per-step log
   (A = x, y and the foot point s); prints the loop's CPU time per step.
2. Replays the loop's projection call (``PathSet.project`` with the previous step's s as
   the window centre and its segment as the hint, what ``sumo_pf.core.pipeline.project``
   does) on that trajectory: for n = 1, 100, 1000 egos (ego i runs the trajectory shifted
   by i * 37 steps, all on the route's path) and prints microseconds per step, and per
   ego and step, plus how many points needed the window search.

Works against any checkout on PYTHONPATH (before/after comparisons): the tracking start
(``start=``) is passed only where ``PathSet.project`` takes it.
"""
from __future__ import annotations

import argparse
import inspect
import sys
import tempfile
import time
from pathlib import Path as FsPath

import numpy as np

ROOT = FsPath(__file__).resolve().parents[1]
NETS = ROOT.parent / "shared" / "nets"
WILDAU_TRIP = """<routes>
  <vType id="egot" vClass="passenger" length="4.5" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0"/>
  <trip id="ego" type="egot" depart="0" departLane="best" departSpeed="max" from="-311298662#0"
        to="-4935286#0" via="-880140407 -4935286#1"/>
</routes>
"""


def drive(net: str, routes: str, dt: float):
    """One ego along its route: (path, rows of the log, loop wall time per step [s])."""
    from sumo_pf.sumo.backend import open_backend
    from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
    from sumo_pf.sumo.network import load_network

    rows: list = []
    args = ["-n", net, "-r", routes, "--step-length", repr(dt), "--no-step-log", "true", "--no-warnings", "true",
            "--duration-log.disable", "true"]
    path = None
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset({"ego"})), LoopOptions(longitudinal="sumo"),
                        sink=rows.append)
        while not loop.egos:
            loop.step()
        path = loop.egos["ego"].lane_path.path
        t0 = time.process_time()
        n0 = loop.steps
        while loop.egos:
            loop.step()
        wall = (time.process_time() - t0) / max(loop.steps - n0, 1)
    return path, rows, wall


def replay(path, rows, n: int, dt: float, repeats: int, steps: int | None = None):
    """us per step of the loop's projection for n egos on the logged trajectory."""
    from sumo_pf.core.pathset import PathSet

    ps = PathSet([path])
    X = np.array([float(r["x"][0]) for r in rows])
    Y = np.array([float(r["y"][0]) for r in rows])
    S = np.array([float(r["s"][0]) for r in rows])
    E = np.array([float(r["e"][0]) for r in rows])
    V = np.array([float(r["v"][0]) for r in rows])
    T = len(X)
    K = T if steps is None else min(T, steps + 1)  # replayed steps + 1
    idx = (np.arange(n)[:, None] * 37 + np.arange(T)[None, :]) % T  # ego i, step k -> log row
    pid = np.zeros(n, dtype=np.intp)
    has_start = "start" in inspect.signature(ps.project).parameters
    best = []
    worst_err = 0.0
    for _ in range(repeats):
        k0 = idx[:, 0]
        s = S[k0].copy()
        g = ps.segment(pid, s)
        e_abs = np.abs(E[k0])
        t0 = time.process_time()
        for k in range(1, K):
            j = idx[:, k]
            jp = idx[:, k - 1]
            sg = np.where(j > jp, s, S[j])  # a wrapped replay starts over at a logged foot point
            # the loop's call: tracked from the last foot point + the distance driven (a checkout
            # older than the tracker: its small-window fast path)
            kw = ({"start": sg + V[jp] * dt} if has_start
                  else {"small": 2.0 * e_abs + np.abs(V[jp]) * dt + 1.0})
            out = ps.project(pid, X[j], Y[j], sg, hint=g, **kw)
            s, g, e_abs = out[0], out[7], np.abs(out[1])
        best.append((time.process_time() - t0) / (K - 1) * 1e6)
        worst_err = max(worst_err, float(np.max(np.abs(s - S[idx[:, K - 1]]))))
    return min(best), worst_err


def certified(path, rows, dt: float) -> None:
    """How many of the one-ego run's steps incremental tracking certified (where the
    checkout has it)."""
    try:
        from sumo_pf.core.projection import track_one
    except ImportError:
        return
    from sumo_pf.core.pathset import PathSet

    ps = PathSet([path])
    g = int(ps.segment(np.zeros(1, dtype=np.intp), np.array([float(rows[0]["s"][0])]))[0])
    ok = 0
    for r0, r1 in zip(rows[:-1], rows[1:]):
        sg, v = float(r0["s"][0]), float(r0["v"][0])
        res = track_one(ps, 0, float(r1["x"][0]), float(r1["y"][0]), sg + v * dt, g, max(sg - ps.window, 0.0),
                        min(sg + ps.window, path.length), ps.window)
        if res is not None:
            ok += 1
            g = res[1]
    print(f"tracking certified {ok} of {len(rows) - 1} steps of the one-ego run")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--net", default=str(NETS / "wildau" / "net.net.xml.gz"))
    ap.add_argument("--routes", default=None, help="route file with a vehicle 'ego' (default: a Wildau trip)")
    ap.add_argument("--dt", type=float, default=0.02)
    ap.add_argument("--egos", type=int, nargs="*", default=[1, 100, 1000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=None, help="replay only the first STEPS steps (default: all)")
    a = ap.parse_args(argv)
    if not FsPath(a.net).exists():
        print(f"network {a.net} not found (../shared/nets is needed, or pass --net)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        routes = a.routes
        if routes is None:
            routes = str(FsPath(tmp) / "ego.rou.xml")
            FsPath(routes).write_text(WILDAU_TRIP)
        path, rows, wall = drive(a.net, routes, a.dt)
    print(f"route path {path.length:.0f} m, {len(path)} samples; {len(rows)} steps of {a.dt:g} s; "
          f"StepLoop.step {wall * 1e3:.3f} ms CPU/step (one ego, libsumo)")
    certified(path, rows, a.dt)
    for n in a.egos:
        us, err = replay(path, rows, n, a.dt, a.repeats, a.steps)
        print(f"projection, {n:5d} ego(s): {us:9.1f} us CPU/step  {us / n:7.2f} us/ego/step  "
              f"(last foot point vs the loop's: {err:.1e} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
