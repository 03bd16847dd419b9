#!/usr/bin/env python3
"""Benchmark of the step loop against a hand-written libsumo / TraCI floor (issue #5).

Usage::

    python tools/bench.py            # full run (several minutes)
    python tools/bench.py --quick    # short version (1 repeat, fewer steps, no TraCI 100)

Everything is built in a temp dir (netconvert / netgenerate of the eclipse-sumo wheel):
a straight 10-lane road of 6 km (the scaling table: up to 1000 egos, 50 m apart per
lane, constant 20 m/s) and a 20 000-lane grid (lane-path build times).

Timed per configuration (backend, step length, number of egos), on the same network
and demand, medians of ``--repeats`` fresh SUMO runs, after the egos were admitted:

* floor: a minimal loop of raw libsumo / traci calls doing only what cannot be
  avoided: read the subscribed state (the plugin's own subscription), setSpeed,
  moveToXY with precomputed poses (the lane centre at 20 m/s; keepRoute 2, 5 m: the
  call write-back "auto" makes there), simulationStep;
* plugin: ``StepLoop.step()`` with the offset controller, a log sink that drops
  the rows (so the log columns are built), longitudinal "constant" (and "sumo": SUMO's own
  driver, and "follow": the earlier leader + light subset);
* before: the per-ego reference loop (``StepLoop(vectorised=False)``, the code
  before issue #5), up to ``--before-max`` egos.

Loop times are CPU times of the process on libsumo (SUMO runs in it) and wall times on
TraCI (SUMO is another process); the "steps/s" and "RTF" columns derive from them.

Also: a curvy ring (SUMO's moveToXY map matching costs with the number of lane shape
points; the floor with keepRoute 3 and 2 against the plugin's write-back modes "route"
and "auto"), controller + projection + integration alone for 1000 egos (vectorised
core cost), lane-path build times, and memory (tracemalloc over a long run).
"""
from __future__ import annotations

import argparse
import contextlib
import gc
import io
import math
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path as FsPath

import numpy as np

ROOT = FsPath(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sumo_pf.core.controllers import Observation, OffsetController  # noqa: E402
from sumo_pf.core.model import step_exact, wrap_angle  # noqa: E402
from sumo_pf.core.params import Vehicle  # noqa: E402
from sumo_pf.core.path import Path  # noqa: E402
from sumo_pf.core.pathset import PathSet  # noqa: E402
from sumo_pf.sumo.backend import EGO_VARIABLES, open_backend  # noqa: E402
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop  # noqa: E402
from sumo_pf.sumo.network import load_network  # noqa: E402

LANES = 10
ROAD = 6000.0
SPACING = 50.0
SPEED = 20.0


def sumo_bin(name: str) -> str:
    import sumo

    return str(FsPath(sumo.SUMO_HOME) / "bin" / name)


def build_straight(tmp: FsPath) -> FsPath:
    (tmp / "s.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/><node id="b" x="%g" y="0"/></nodes>\n' % ROAD)
    (tmp / "s.edg.xml").write_text(
        f'<edges><edge id="road" from="a" to="b" numLanes="{LANES}" speed="30"/></edges>\n')
    net = tmp / "straight.net.xml"
    subprocess.run([sumo_bin("netconvert"), "-n", str(tmp / "s.nod.xml"), "-e", str(tmp / "s.edg.xml"),
                    "-o", str(net), "--offset.disable-normalization", "true"], check=True, capture_output=True)
    return net


def write_routes(tmp: FsPath, n: int, background: int = 0) -> FsPath:
    """n egos (ids v0..), 50 m apart per lane; ``background`` SUMO-driven cars (ids b0..)
    50 m apart per lane, starting 200 m ahead of the egos, same speed."""
    per_lane = int((ROAD - 1000.0) // SPACING)
    if n > per_lane * LANES or background > per_lane * LANES:
        raise SystemExit(f"at most {per_lane * LANES} egos (and as many background cars) fit")
    lines = ['<routes><vType id="ego" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0">'
             '<param key="sumo_pf.controller" value="offset"/></vType>'
             '<vType id="car" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0" sigma="0"/>']
    for k in range(n):
        lane, j = k % LANES, k // LANES
        lines.append(f'<vehicle id="v{k}" type="ego" depart="0" departLane="{lane}" departPos="{10 + j * SPACING:g}" '
                     f'departSpeed="{SPEED:g}"><route edges="road"/></vehicle>')
    start = 10 + SPACING * math.ceil(n / LANES) + 200.0
    if background and start + (background // LANES) * SPACING > ROAD - 500.0:
        raise SystemExit("the background traffic does not fit behind the egos: fewer egos or cars")
    for k in range(background):
        lane, j = k % LANES, k // LANES
        lines.append(f'<vehicle id="b{k}" type="car" depart="0" departLane="{lane}" '
                     f'departPos="{start + j * SPACING:g}" departSpeed="{SPEED:g}"><route edges="road"/></vehicle>')
    f = tmp / f"r{n}_{background}.rou.xml"
    f.write_text("\n".join(lines) + "\n</routes>\n")
    return f


def sumo_args(net, routes, dt):
    return ["-n", str(net), "-r", str(routes), "--step-length", repr(dt), "--no-step-log", "true",
            "--no-warnings", "true", "--duration-log.disable", "true"]


# --------------------------------------------------------------------- the floor
def clock(kind: str) -> float:
    """The loop timer: CPU time of this process for libsumo (SUMO runs in it; the shared
    machine's load barely moves it), wall time for TraCI (SUMO is another process)."""
    return time.process_time() if kind == "libsumo" else time.perf_counter()


def prepare_floor(veh, sim, n):
    """Insert, then set up the n egos (ids v...) like the plugin does: speed mode 0,
    no lane changes, its subscription. Returns (ids, subscription results)."""
    sim.step()
    ids = [v for v in veh.getIDList() if v.startswith("v")]  # the egos, not the background
    assert len(ids) == n, (len(ids), n)
    for v in ids:
        veh.setSpeedMode(v, 0)
        veh.setLaneChangeMode(v, 0)
        veh.subscribe(v, list(EGO_VARIABLES))
    sim.step()
    return ids, veh.getAllSubscriptionResults()


def time_floor(kind, net, routes, dt, n, steps):
    if kind == "libsumo":
        import libsumo as conn

        conn.start([sumo_bin("sumo")] + sumo_args(net, routes, dt))
        close = conn.close
    else:
        import traci

        with contextlib.redirect_stdout(io.StringIO()):  # traci prints " Retrying in 1 seconds"
            traci.start([sumo_bin("sumo")] + sumo_args(net, routes, dt), label="floor")
        conn = traci.getConnection("floor")
        close = conn.close
    try:
        veh, sim = conn.vehicle, conn.simulation
        from traci import constants as tc

        ids, res = prepare_floor(veh, sim, n)
        start = {v: res[v][tc.VAR_POSITION] for v in ids}
        lanes = {v: int(res[v][tc.VAR_LANE_ID].rsplit("_", 1)[1]) for v in ids}
        # precomputed poses: the lane centre at SPEED
        poses = [[(v, start[v][0] + SPEED * dt * (k + 1), start[v][1]) for v in ids] for k in range(steps)]
        set_speed, move, read, step = veh.setSpeed, veh.moveToXY, veh.getAllSubscriptionResults, sim.step
        t0 = clock(kind)
        for k in range(steps):
            res = read()
            for v, x, y in poses[k]:
                _ = res[v][tc.VAR_POSITION]
                set_speed(v, SPEED)
                move(v, "road", lanes[v], x, y, 90.0, 2, 5.0)  # what write-back "auto" sends here
            step()
        wall = clock(kind) - t0
    finally:
        close()
    return wall


# -------------------------------------------------------------------- the plugin
def make_loop(sim, net, longitudinal, vectorised, sink):
    opts = (LoopOptions(longitudinal="constant", speed=SPEED) if longitudinal == "constant"
            else LoopOptions(longitudinal=longitudinal))
    if not vectorised:  # "before": the per-ego reference loop, kept in the tests (issue #14)
        import pathlib

        sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
        from reference_loop import ReferenceLoop

        return ReferenceLoop(sim, load_network(net), EgoSelector(types=frozenset({"ego"})), opts, sink=sink)
    return StepLoop(sim, load_network(net), EgoSelector(types=frozenset({"ego"})), opts, sink=sink)


def time_plugin(kind, net, routes, dt, n, steps, longitudinal="constant", vectorised=True):
    with contextlib.redirect_stdout(io.StringIO()):  # traci prints " Retrying in 1 seconds"
        sim = open_backend(kind, sumo_args(net, routes, dt), label="plugin")
    with sim:
        loop = make_loop(sim, net, longitudinal, vectorised, sink=lambda row: None)
        for _ in range(3):  # insertion + admission (lane paths, envelopes) are not timed
            loop.step()
        assert len(loop.egos) == n, (len(loop.egos), n)
        t0 = clock(kind)
        for _ in range(steps):
            loop.step()
        wall = clock(kind) - t0
        assert len(loop.egos) == n
    return wall


# ------------------------------------------------------------ curvy ring: write-back
RING_R, RING_EDGES, RING_POINTS = 200.0, 80, 20


def build_ring(tmp: FsPath, n: int) -> tuple[FsPath, FsPath]:
    """3-lane ring (radius RING_R, RING_EDGES arcs of RING_POINTS shape points); n egos,
    each on a route of RING_EDGES - 1 distinct edges starting on its own edge."""
    nodes, eds = [], []
    E = RING_EDGES
    for k in range(E):
        a = 2 * math.pi * k / E
        nodes.append(f'<node id="n{k}" x="{RING_R * math.cos(a):.4f}" y="{RING_R * math.sin(a):.4f}" '
                     'type="priority"/>')
        t = np.linspace(a, 2 * math.pi * (k + 1) / E, RING_POINTS)
        shape = " ".join(f"{RING_R * math.cos(u):.4f},{RING_R * math.sin(u):.4f}" for u in t)
        eds.append(f'<edge id="e{k}" from="n{k}" to="n{(k + 1) % E}" numLanes="3" speed="30" shape="{shape}"/>')
    (tmp / "ring.nod.xml").write_text("<nodes>" + "".join(nodes) + "</nodes>\n")
    (tmp / "ring.edg.xml").write_text("<edges>" + "".join(eds) + "</edges>\n")
    net = tmp / "ring.net.xml"
    subprocess.run([sumo_bin("netconvert"), "-n", str(tmp / "ring.nod.xml"), "-e", str(tmp / "ring.edg.xml"),
                    "-o", str(net), "--no-turnarounds", "true", "--offset.disable-normalization", "true"],
                   check=True, capture_output=True)
    if n > 3 * (E // 2):
        raise SystemExit(f"at most {3 * (E // 2)} egos fit on the ring")
    lines = ['<routes><vType id="ego" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0"/>']
    for i in range(n):
        k0 = 2 * (i // 3)
        route = " ".join(f"e{(k0 + j) % E}" for j in range(E - 1))
        lines.append(f'<vehicle id="v{i}" type="ego" depart="0" departLane="{i % 3}" departPos="5" '
                     f'departSpeed="{SPEED:g}"><route edges="{route}"/></vehicle>')
    rou = tmp / f"ring{n}.rou.xml"
    rou.write_text("\n".join(lines) + "\n</routes>\n")
    return net, rou


def time_ring_floor(net, routes, dt, n, steps, keep_route, threshold):
    """The floor on the ring: read the subscribed state, setSpeed, moveToXY of the lane
    centre at SPEED (precomputed), step; keepRoute / matchThreshold as given."""
    import libsumo as conn
    from traci import constants as tc

    conn.start([sumo_bin("sumo")] + sumo_args(net, routes, dt))
    try:
        veh, sim = conn.vehicle, conn.simulation
        ids, res = prepare_floor(veh, sim, n)
        poses = [[] for _ in range(steps)]
        for v in ids:
            x, y = res[v][tc.VAR_POSITION]
            r, phi = math.hypot(x, y), math.atan2(y, x)
            lane = int(res[v][tc.VAR_LANE_ID].rsplit("_", 1)[1])
            for k in range(steps):
                p = phi + SPEED * dt * (k + 1) / r
                edge = f"e{int((p % (2 * math.pi)) // (2 * math.pi / RING_EDGES))}"
                ang = (90.0 - math.degrees(p + math.pi / 2)) % 360.0
                poses[k].append((v, edge, lane, r * math.cos(p), r * math.sin(p), ang))
        set_speed, move, read, step = veh.setSpeed, veh.moveToXY, veh.getAllSubscriptionResults, sim.step
        t0 = time.process_time()
        for k in range(steps):
            res = read()
            for v, edge, lane, x, y, ang in poses[k]:
                _ = res[v][tc.VAR_POSITION]
                set_speed(v, SPEED)
                move(v, edge, lane, x, y, ang, keep_route, threshold)
            step()
        return time.process_time() - t0
    finally:
        conn.close()


def time_ring_plugin(net, routes, dt, n, steps, write_back):
    with open_backend("libsumo", sumo_args(net, routes, dt)) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(types=frozenset({"ego"})),
                        LoopOptions(longitudinal="constant", speed=SPEED, write_back=write_back),
                        sink=lambda row: None)
        for _ in range(3):
            loop.step()
        assert len(loop.egos) == n, (len(loop.egos), n)
        t0 = time.process_time()
        for _ in range(steps):
            loop.step()
        return time.process_time() - t0


def ring_table(tmp: FsPath, n: int, steps: int, repeats: int, dt: float = 0.1) -> None:
    net, routes = build_ring(tmp, n)
    modes = [("floor keepRoute 3", lambda: time_ring_floor(net, routes, dt, n, steps, 3, 100.0)),
             ("floor keepRoute 2, 5 m", lambda: time_ring_floor(net, routes, dt, n, steps, 2, 5.0)),
             ("plugin write-back route", lambda: time_ring_plugin(net, routes, dt, n, steps, "route")),
             ("plugin write-back auto", lambda: time_ring_plugin(net, routes, dt, n, steps, "auto"))]
    res: dict[str, list] = {}
    for _ in range(repeats):
        for name, fn in modes:
            res.setdefault(name, []).append(fn())
    base = statistics.median(res["floor keepRoute 3"])
    print(f"\n# curvy ring: 3 lanes, R {RING_R:g} m, {RING_EDGES} edges x {RING_POINTS} shape points, {n} egos on "
          f"{RING_EDGES - 1}-edge routes, dt {dt:g} s, libsumo")
    print(f"{'mode':26} {'us/ego/step':>12} {'x floor kr3':>12} {'steps/s':>9}")
    for name, _ in modes:
        w = statistics.median(res[name])
        print(f"{name:26} {w / steps / n * 1e6:12.2f} {w / base:12.2f} {steps / w:9.1f}", flush=True)


# ------------------------------------------------------------------- core cost
def core_cost(n=1000, reps=200):
    """Projection + controller + step_exact for n egos on a ring (vectorised), us per ego."""
    path = Path.circle(200.0, 2 * math.pi * 200.0 * 3)
    ps = PathSet([path])
    veh = Vehicle()
    ctrl = OffsetController()
    pid = np.zeros(n, dtype=np.intp)
    s = np.linspace(10.0, 3000.0, n)
    _, x, y, psi, _, _ = ps.evaluate(pid, s)
    x = x - 0.3 * np.sin(psi)
    y = y + 0.3 * np.cos(psi)
    v = np.full(n, SPEED)
    dt = 0.1
    g = ps.segment(pid, s)
    t0 = time.process_time()
    for _ in range(reps):  # the loop's projection: tracked from the last foot point + the distance driven
        s, e, _, _, ppsi, kap, _, g = ps.project(pid, x, y, s, hint=g, start=s + v * dt)
        theta = wrap_angle(psi - ppsi)
        st = ctrl.steer(Observation(x, y, psi, v, s, e, theta, kap, None), veh)
        x, y, psi = step_exact(x, y, psi, st.gamma, v * dt, veh.l, veh.d)
    vec = (time.process_time() - t0) / reps / n * 1e6
    # the old way: one Path.project per ego on a 1-element array
    t0 = time.process_time()
    m = 50
    for i in range(m):
        path.project(np.array([x[i]]), np.array([y[i]]), s_guess=np.array([s[i]]))
    one = (time.process_time() - t0) / m * 1e6
    return vec, one


# -------------------------------------------------------------- lane paths
def lane_path_times(tmp: FsPath, quick: bool):
    grid = 35 if quick else 50
    net = tmp / "grid.net.xml"
    subprocess.run([sumo_bin("netgenerate"), "--grid", "--grid.number", str(grid), "--grid.length", "100",
                    "--default.lanenumber", "2", "-o", str(net), "--no-turnarounds", "true"],
                   check=True, capture_output=True)
    t0 = time.perf_counter()
    rn = load_network(net, line_store=None)
    t_load = time.perf_counter() - t0
    edges = [e for e in rn.net.getEdges(withInternal=False)]
    lanes = [(e.getID(), ln.getIndex()) for e in edges for ln in e.getLanes()]
    t0, c0 = time.perf_counter(), time.process_time()
    for eid, li in lanes:
        rn.lane_path([eid], li)
    t_all, c_all = time.perf_counter() - t0, time.process_time() - c0
    # one long route corner to corner
    a, b = edges[0], edges[-1]
    route, _ = rn.net.getShortestPath(a, b)
    rn2 = load_network(net, line_store=None)
    t0, c0 = time.perf_counter(), time.process_time()
    lp = rn2.lane_path([e.getID() for e in route], 0)
    t_route, c_route = time.perf_counter() - t0, time.process_time() - c0
    return dict(lanes=len(lanes), load=t_load, all=t_all, all_cpu=c_all, route=t_route, route_cpu=c_route,
                route_edges=len(route), route_len=lp.length)


def print_lane_paths(lp: dict) -> None:
    print(f"lane paths: {lp['lanes']} lanes (grid from netgenerate), every lane's path built in {lp['all']:.2f} s "
          f"wall, {lp['all_cpu']:.2f} s CPU ({lp['all_cpu'] / lp['lanes'] * 1e6:.0f} us/lane CPU; reading the "
          f"network with sumolib {lp['load']:.2f} s); one route of {lp['route_edges']} edges "
          f"({lp['route_len']:.0f} m): {lp['route'] * 1e3:.0f} ms wall, {lp['route_cpu'] * 1e3:.0f} ms CPU")


# ----------------------------------------------------------------- memory
def memory_check(net, tmp, n, steps, dt=0.1):
    routes = write_routes(tmp, n)
    tracemalloc.start()
    with open_backend("libsumo", sumo_args(net, routes, dt)) as sim:
        loop = make_loop(sim, net, "constant", True, sink=lambda row: None)
        for _ in range(3):
            loop.step()
        marks = []
        for k in range(steps):
            loop.step()
            if k in (steps // 5, steps - 1):
                gc.collect()
                marks.append(tracemalloc.get_traced_memory()[0])
        peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    growth = (marks[1] - marks[0]) / max(steps - 1 - steps // 5, 1)
    return dict(egos=n, steps=steps, at_20pct=marks[0], at_end=marks[1], growth_per_step=growth,
                peak_traced=peak, maxrss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)

# ------------------------------------------------- the use: one ego, real maps (issue #13)
NETS = FsPath(__import__("os").environ.get("SUMO_PF_NETS", ROOT.parent / "shared" / "nets"))
REPLAY = ROOT / "tools" / "bench_replay.py"


def bench_cache() -> FsPath:
    """A cache directory for the bench's runs (``SUMO_PF_CACHE_DIR``, inherited by the
    children): the user's gain designs copied in (as a user's runs find them), no
    reference lines: each run that the tables call cold computes its lane paths."""
    import os
    import shutil

    from sumo_pf.core.stability import DesignStore

    cache = FsPath(tempfile.mkdtemp(prefix="sumo_pf_bench_cache_"))
    user = DesignStore.default()
    if user is not None and user.directory.is_dir():
        shutil.copytree(user.directory, cache / "gain-designs")
    os.environ["SUMO_PF_CACHE_DIR"] = str(cache)
    return cache


def cold_lines() -> None:
    """Empty the bench cache's reference-line store (the next run computes its lines)."""
    import os
    import shutil

    shutil.rmtree(FsPath(os.environ["SUMO_PF_CACHE_DIR"]) / "reference-lines", ignore_errors=True)


def child(cmd: list[str]) -> dict:
    """Run a child process; its wall and CPU (user + sys) time [s] and its JSON line."""
    import json
    import os

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # as an installed package runs: its modules' bytecode cached (pip writes it at install;
    # this machine's PYTHONDONTWRITEBYTECODE would make every child compile sumo_pf anew)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.setdefault("PYTHONPYCACHEPREFIX", str(FsPath(tempfile.gettempdir()) / "sumo_pf_bench_pycache"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.time()
    env["BENCH_T0"] = repr(t0)
    p = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.time() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"bench child failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr[-2000:]}")
    out: dict = {"wall": wall, "cpu": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)}
    for line in p.stdout.splitlines()[::-1]:
        if line.startswith("{"):
            out.update(json.loads(line))
            break
    return out


CITIES = {  # real city maps of ../shared/nets: network, the trips a route is taken from
    "tavf_hamburg": ("network.net.xml.gz", "PKW_automatic.rou.xml.gz"),
    "port_cologne": ("osm.net.xml.gz", "osm.passenger.trips.xml"),
}


def city_routes(tmp: FsPath, city: str, k: int = 1, lo: float = 1800.0, hi: float = 2200.0):
    """k routes of lo..hi m from the city's own demand (consecutive qualifying trips), as
    (network file, [(trip id, edges, length)])."""
    import sumolib

    netf, tripf = CITIES[city]
    net = sumolib.net.readNet(str(NETS / city / netf), withInternal=False)
    found, seen = [], set()
    import gzip
    import re

    text = (gzip.open(NETS / city / tripf, "rt") if tripf.endswith(".gz") else open(NETS / city / tripf)).read()
    for m in re.finditer(r"<trip\b[^>]*>", text):
        a = dict(re.findall(r'(\w+)="([^"]*)"', m.group(0)))
        if not (net.hasEdge(a.get("from", "")) and net.hasEdge(a.get("to", ""))) or (a["from"], a["to"]) in seen:
            continue
        seen.add((a["from"], a["to"]))
        r, _ = net.getShortestPath(net.getEdge(a["from"]), net.getEdge(a["to"]), vClass="passenger")
        length = sum(e.getLength() for e in r) if r else 0.0
        if r and lo <= length <= hi:
            found.append((a["id"], [e.getID() for e in r], length))
            if len(found) == k:
                return NETS / city / netf, found
    raise SystemExit(f"only {len(found)} trips of {lo:g}-{hi:g} m in {city}")


def write_ego_routes(path: FsPath, routes, ids=None) -> FsPath:
    lines = ["<routes>"]
    for i, (_, edges, _) in enumerate(routes):
        vid = ids[i] if ids else f"r{i}"
        lines.append(f'<vehicle id="{vid}" depart="0"><route edges="{" ".join(edges)}"/></vehicle>')
    path.write_text("\n".join(lines) + "\n</routes>\n")
    return path


def one_ego(tmp: FsPath, name: str, run_args: list[str], repeats: int) -> dict:
    """``sumo-pf run`` (recorded) against its replay floor, medians of ``repeats`` pairs."""
    res: dict[str, list[dict]] = {"plugin": [], "floor": []}
    rec = tmp / f"rec_{name.replace('/', '_').replace(' ', '_')}.json"
    # a short run first: the ego's gain design stored, as a user's runs find it (not timed)
    with contextlib.suppress(SystemExit):  # (an ego departing later: its design is made in the first run)
        child([sys.executable, "-m", "sumo_pf.app.cli", "run", *run_args, "--end", "25"])
    for _ in range(repeats):
        cold_lines()
        res["plugin"].append(child([sys.executable, str(REPLAY), "record", str(rec), "--", "run", *run_args]))
        res["floor"].append(child([sys.executable, str(REPLAY), "replay", str(rec)]))
    # again with the reference lines the last run stored (a user's next run of the route)
    res["warm"] = [child([sys.executable, str(REPLAY), "record", str(rec), "--", "run", *run_args])]
    med = {k: {f: statistics.median(r[f] for r in v) for f in ("wall", "cpu", "first_step", "first_step_cpu",
                                                                    "loop", "loop_cpu")}
           for k, v in res.items()}
    med["steps"] = res["plugin"][0]["loop_steps"]
    return med


def print_one_ego(name: str, m: dict) -> None:
    p, f, n = m["plugin"], m["floor"], max(m["steps"], 1)
    print(f"{name:34} {n:6d} | process {p['wall']:6.2f} / {f['wall']:5.2f} s wall ({p['wall'] / f['wall']:5.1f}x), "
          f"{p['cpu']:6.2f} / {f['cpu']:5.2f} s CPU ({p['cpu'] / f['cpu']:5.1f}x) | first step "
          f"{p['first_step']:5.2f} / {f['first_step']:5.2f} s ({p['first_step'] / f['first_step']:4.1f}x) | loop "
          f"{p['loop_cpu'] / n * 1e6:6.0f} / {f['loop_cpu'] / n * 1e6:4.0f} us/step CPU "
          f"({p['loop_cpu'] / f['loop_cpu']:5.1f}x), wall {p['loop'] / f['loop']:5.1f}x", flush=True)
    w = m["warm"]
    print(f"{'':34} {'':6} | its lines stored (the next run): process {w['cpu']:6.2f} s CPU "
          f"({w['cpu'] / f['cpu']:5.1f}x), first step {w['first_step']:5.2f} s", flush=True)


def many_egos(tmp: FsPath, end: float, dt: float, every: int = 10) -> dict:
    """tavf_hamburg with its demand (cars, trucks, buses), every ``every``-th car an ego (a
    ``sumo_pf.controller`` param on the trip): ``sumo-pf run`` against ``sumo`` alone on
    the same files to ``end`` [s]."""
    import gzip
    import re

    city = NETS / "tavf_hamburg"
    text = gzip.open(city / "PKW_automatic.rou.xml.gz", "rt").read()
    count = [0]

    def mark(m):
        count[0] += 1
        if (count[0] - 1) % every:
            return m.group(0)
        return m.group(0)[:-2].rstrip() + '><param key="sumo_pf.controller" value="offset"/></trip>'
    (tmp / "PKW_egos.rou.xml").write_text(re.sub(r"<trip\b[^>]*/>", mark, text))
    routes = [city / "bus_route.rou.xml", city / "vType.xml", tmp / "PKW_egos.rou.xml",
              city / "LKW_automatic.rou.xml"]
    sumo_opts = ["--additional-files", str(city / "busStops.add.xml"), "--seed", "121294", "--no-warnings", "true"]
    alone = child([sumo_bin("sumo"), "-n", str(city / "network.net.xml.gz"), "-r", ",".join(map(str, routes)),
                   "--step-length", repr(dt), "--end", repr(end), "--no-step-log", "true",
                   "--duration-log.disable", "true", *sumo_opts])
    rec = tmp / "rec_many.json"
    cold_lines()
    run = child([sys.executable, str(REPLAY), "record", str(rec), "--", "run",
                 "--net", str(city / "network.net.xml.gz"), *[a for r in routes for a in ("--routes", str(r))],
                 "--step-length", repr(dt), "--end", repr(end), "--", *sumo_opts])
    egos = sum(1 for s in __import__("json").load(open(rec))["steps"] for ev in s if ev[0] == "p")
    # the same run again, its reference lines read from the store the first one filled (a
    # batch study's next run of the scenario)
    warm = child([sys.executable, str(REPLAY), "record", str(tmp / "rec_many_warm.json"), "--", "run",
                  "--net", str(city / "network.net.xml.gz"), *[a for r in routes for a in ("--routes", str(r))],
                  "--step-length", repr(dt), "--end", repr(end), "--", *sumo_opts])
    return dict(alone=alone, run=run, warm=warm, egos=egos, steps=run["steps"], cars=count[0])


def evaluate_throughput(tmp: FsPath, k: int, dt: float = 0.05) -> dict:
    """``sumo-pf evaluate`` on k real city routes (tavf_hamburg, 1.0-2.5 km, the ego alone):
    runs per minute, against ``sumo`` running each route alone."""
    net, routes = city_routes(tmp, "tavf_hamburg", k, 1000.0, 2500.0)
    rf = write_ego_routes(tmp / f"eval{k}.rou.xml", routes)
    cold_lines()
    ev = child([sys.executable, "-m", "sumo_pf.app.cli", "evaluate", str(net), "--route-file", str(rf),
                "--step-length", repr(dt), "--work-dir", str(tmp / "eval_work"), "--out", str(tmp / "eval.csv")])
    alone = {"wall": 0.0, "cpu": 0.0}
    for i, r in enumerate(routes):
        one = write_ego_routes(tmp / f"eval_alone{i}.rou.xml", [r])
        c = child([sumo_bin("sumo"), "-n", str(net), "-r", str(one), "--step-length", repr(dt), "--no-step-log",
                   "true", "--duration-log.disable", "true", "--no-warnings", "true"])
        alone["wall"] += c["wall"]
        alone["cpu"] += c["cpu"]
    return dict(k=k, evaluate=ev, alone=alone, km=sum(r[2] for r in routes) / 1000.0)


def start_times(repeats: int) -> dict:
    """Mean wall time [s] of ``sumo-pf --help`` / ``--version`` and ``python -c "import libsumo"``."""
    cmds = {"--help": [sys.executable, "-m", "sumo_pf.app.cli", "--help"],
            "--version": [sys.executable, "-m", "sumo_pf.app.cli", "--version"],
            "import libsumo": [sys.executable, "-c", "import libsumo"]}
    out: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(repeats):
        for k, c in cmds.items():
            out[k].append(child(c)["wall"])
    return {k: statistics.mean(v) for k, v in out.items()}


class Targets:
    """The issue-13 (and issue-5) targets: each ratio printed with PASS/MISS."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, float, float]] = []

    def add(self, what: str, ratio: float, limit: float) -> None:
        self.rows.append((what, ratio, limit))

    def print(self) -> None:
        print("\n# targets (benchmark figures, this run)")
        for what, r, lim in self.rows:
            print(f"{'PASS' if r <= lim else 'MISS'}  {r:7.2f}x  (target <= {lim:g}x)  {what}")


USE_PARTS = ("bundled", "cities", "paths", "replans", "many", "evaluate", "start")


def use_tables(tmp: FsPath, quick: bool, repeats: int, targets: Targets, parts=USE_PARTS) -> None:
    if not NETS.is_dir():
        print(f"\n# the use (issue 13): skipped, no {NETS} (set SUMO_PF_NETS)")
        return
    print(f"\n# the use: ONE ego, `sumo-pf run` (libsumo, SUMO's driver for the speed) against its replay "
          f"floor: a process importing only libsumo that starts SUMO with the same command and makes the same "
          f"subscription read, setSpeed/setPreviousSpeed and moveToXY calls each step with the poses the run "
          f"sent ({REPLAY.name}); medians of {repeats}. plugin / floor; loop = steps after the first pose; "
          f"CPU = user + sys (the machine is shared: CPU ratios are the steadier ones)")
    print(f"{'case':34} {'steps':>6} |")
    child([sys.executable, "-m", "compileall", "-q", str(ROOT / "sumo_pf")])  # the bytecode, as installed
    cases = ([("bundled urban (dt 0.05)", ["urban"]), ("bundled rural (dt 0.05)", ["rural"])]
             if "bundled" in parts else [])
    cities = [] if "cities" not in parts else ["tavf_hamburg"] if quick else ["tavf_hamburg", "port_cologne"]
    for city in cities:
        net, routes = city_routes(tmp, city)
        rf = write_ego_routes(tmp / f"{city}_ego.rou.xml", routes, ids=["ego"])
        cases.append((f"{city} {routes[0][2] / 1000:.2f} km (dt 0.02)",
                      ["--net", str(net), "--routes", str(rf), "--ego", "ego", "--step-length", "0.02"]))
        t0, c0 = time.perf_counter(), time.process_time()
        rn = load_network(net, line_store=None)
        t1, c1 = time.perf_counter(), time.process_time()
        lp = rn.lane_path(routes[0][1], 0)
        t2, c2 = time.perf_counter(), time.process_time()
        print(f"{city}: reading the network {t1 - t0:.2f} s ({c1 - c0:.2f} s CPU); the route's lane path "
              f"({len(routes[0][1])} edges, {lp.length:.0f} m) {t2 - t1:.2f} s ({c2 - c1:.2f} s CPU)")
    for name, args in cases:
        m = one_ego(tmp, name, args, repeats)
        print_one_ego(name, m)
        p, f = m["plugin"], m["floor"]
        print(f"start to first step: {p['first_step_cpu']:.2f} s CPU (floor {f['first_step_cpu']:.2f} s)")
        if name.startswith("tavf_hamburg"):
            targets.add(f"one ego, {name}: `sumo-pf run` process CPU / replay-floor process",
                        m["plugin"]["cpu"] / m["floor"]["cpu"], 2.0)
            targets.add(f"one ego, {name}: loop CPU / floor loop",
                        m["plugin"]["loop_cpu"] / m["floor"]["loop_cpu"], 5.0)
    if "paths" in parts:
        paths_table(tmp, ["tavf_hamburg"] if quick else ["tavf_hamburg", "port_cologne"])
    if "replans" in parts:
        replans_table(tmp, ["tavf_hamburg"] if quick else ["tavf_hamburg", "port_cologne"])
    if "many" in parts:
        many_table(tmp, 60.0 if quick else 300.0, targets)
    if "evaluate" in parts:
        evaluate_table(tmp, 2 if quick else 5)
    if "start" in parts:
        start_table(3 if quick else 10, targets)


def city_path_cost(tmp: FsPath, city: str, k: int = 15) -> dict:
    """CPU [s] of ``lane_path`` on k routes of 0.5-4 km of the city's own demand, the
    network read and warmed first, with the speed band (the default) and without it
    (``a_lat_max=None``: what ``--follow-jogs`` builds)."""
    net, routes = city_routes(tmp, city, k=k, lo=500.0, hi=4000.0)
    out = {"km": sum(r[2] for r in routes) / 1e3, "routes": len(routes)}
    for name, kw in (("band", {}), ("lanes", {"a_lat_max": None})):
        rn = load_network(net, line_store=None, **kw)
        rn.lane_path(routes[0][1], 0)  # the modules the build loads
        rn = load_network(net, line_store=None, **kw)
        c0 = time.process_time()
        for _, edges, _ in routes:
            rn.lane_path(edges, 0)
        out[name] = time.process_time() - c0
    return out


def replan_cost(tmp: FsPath, city: str, k: int = 15) -> dict:
    """CPU [s] per lane-change re-plan on k routes of 0.5-4 km of the city's own demand (no
    line store): a change on the multi-lane edge nearest each route's middle, the path built
    from that edge on (what the lane changer builds) and, for comparison, for the whole route."""
    import warnings

    net, routes = city_routes(tmp, city, k=k, lo=500.0, hi=4000.0)
    rn = load_network(net, line_store=None)
    rn.lane_path(routes[0][1], 0)  # the modules the build loads
    whole = part = 0.0
    done, where = 0, 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the maps' own sharp lanes: not what this row times
        for _, edges, _ in routes:
            base = rn.lane_path(edges, 0)
            cands = [p for p in base.pieces if not p.internal and len(rn.edge(p.edge_id).getLanes()) > 1
                     and rn.edge(p.edge_id).getLength() > 80.0]
            if not cands:
                continue
            p = min(cands, key=lambda q: abs(q.s_start - 0.5 * base.length))
            n_lanes = len(rn.edge(p.edge_id).getLanes())
            change = (p.lane_index + 1 if p.lane_index + 1 < n_lanes else p.lane_index - 1, 10.0,
                      min(70.0, rn.edge(p.edge_id).getLength() - 5.0))
            c0 = time.process_time()
            rn.lane_path(edges, 0, {p.route_index: [change]})
            c1 = time.process_time()
            rn.lane_path(edges[p.route_index:], p.lane_index, {0: [change]})
            whole, part = whole + c1 - c0, part + time.process_time() - c1
            done, where = done + 1, where + p.s_start / base.length
    return {"routes": done, "whole": whole / max(done, 1), "part": part / max(done, 1), "at": where / max(done, 1)}


def replans_table(tmp: FsPath, cities: list[str]) -> None:
    print("\n# lane-change re-plans on city routes (the demand's trips, 0.5-4 km; a change on the multi-lane "
          "edge nearest the route's middle; no line store): CPU per re-plan, the route from the edge of the "
          "change on (what is built) / the whole route")
    for city in cities:
        r = replan_cost(tmp, city)
        print(f"{city}: {r['routes']} routes, the change at {r['at']:.2f} of the route on average: "
              f"{r['part'] * 1e3:.1f} / {r['whole'] * 1e3:.1f} ms ({r['whole'] / max(r['part'], 1e-9):.2f}x)",
              flush=True)


def paths_table(tmp: FsPath, cities: list[str]) -> None:
    print("\n# lane paths of city routes (the demand's own trips, 0.5-4 km): CPU per km with the speed band "
          "(default) / with the lanes' centre lines (--follow-jogs)")
    import warnings

    for city in cities:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the maps' own sharp lanes: not what this row times
            c = city_path_cost(tmp, city)
        print(f"{city}: {c['routes']} routes, {c['km']:.1f} km: {c['band'] / c['km']:.3f} / "
              f"{c['lanes'] / c['km']:.3f} s/km ({c['band'] / c['lanes']:.1f}x)", flush=True)


def many_table(tmp: FsPath, end: float, targets: Targets) -> None:
    me = many_egos(tmp, end, 0.1)
    a, r = me["alone"], me["run"]
    print(f"\n# many egos in real traffic: tavf_hamburg with its demand (cars every 0.18 s, trucks, buses), "
          f"every 10th car an ego ({me['egos']} egos over the run), dt 0.1 s, to t = {end:g} s ({me['steps']} steps)")
    print(f"sumo alone {a['wall']:.2f} s wall, {a['cpu']:.2f} s CPU; sumo-pf run {r['wall']:.2f} s wall, "
          f"{r['cpu']:.2f} s CPU ({r['wall'] / a['wall']:.2f}x wall, {r['cpu'] / a['cpu']:.2f}x CPU); of it "
          f"{r['first_step_cpu']:.2f} s CPU to the first step and {r['loop_cpu']:.2f} s CPU from the first ego "
          "pose on (ego admissions with their lane paths included)")
    w = me["warm"]
    print(f"again, the reference lines read from the store the first run filled: {w['wall']:.2f} s wall, "
          f"{w['cpu']:.2f} s CPU ({w['wall'] / a['wall']:.2f}x wall, {w['cpu'] / a['cpu']:.2f}x CPU)")
    targets.add(f"many egos (tavf_hamburg, every 10th car, {end:g} s): sumo-pf run CPU / sumo alone",
                r["cpu"] / a["cpu"], 1.5)
    targets.add(f"many egos (tavf_hamburg, every 10th car, {end:g} s), lines stored: sumo-pf run CPU / sumo alone",
                w["cpu"] / a["cpu"], 1.5)


def evaluate_table(tmp: FsPath, k: int) -> None:
    ev = evaluate_throughput(tmp, k)
    e, s = ev["evaluate"], ev["alone"]
    print(f"\n# evaluate throughput: {k} tavf_hamburg routes ({ev['km']:.1f} km), one offset run each, dt 0.05 s, "
          "the ego alone")
    print(f"sumo-pf evaluate {60 * k / e['wall']:.1f} runs/min ({e['wall']:.1f} s wall, {e['cpu']:.1f} s CPU); "
          f"sumo alone on the same routes {60 * k / s['wall']:.1f} runs/min ({s['wall']:.1f} s wall, "
          f"{s['cpu']:.1f} s CPU): {e['wall'] / s['wall']:.1f}x wall, {e['cpu'] / s['cpu']:.1f}x CPU")


def start_table(repeats: int, targets: Targets) -> None:
    st = start_times(repeats)
    print(f"\n# start: sumo-pf --help {st['--help']:.2f} s, --version {st['--version']:.2f} s, "
          f"python -c 'import libsumo' {st['import libsumo']:.2f} s (mean wall)")
    targets.add("sumo-pf --help / import libsumo", st["--help"] / st["import libsumo"], 1.3)
    targets.add("sumo-pf --version / import libsumo", st["--version"] / st["import libsumo"], 1.3)


def selected_rows(rows: list[str], quick: bool, repeats: int) -> int:
    """The tables ``--rows`` names, alone: ``lanes`` (lane-path build times) and the use
    tables' parts (``one-ego`` is ``cities``); then the targets they measure."""
    tmp = FsPath(tempfile.mkdtemp(prefix="sumo_pf_bench_"))
    targets = Targets()
    if "lanes" in rows:
        lp = lane_path_times(tmp, quick)
        print_lane_paths(lp)
        targets.add(f"lane paths of {lp['lanes']} lanes: build time over 5 s (issue 5)", lp["all"] / 5.0, 1.0)
    parts = tuple(p for p in USE_PARTS if p in rows or (p == "cities" and "one-ego" in rows))
    if parts:
        use_tables(tmp, quick, repeats, targets, parts)
    targets.print()
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short version: 1 repeat, fewer steps")
    ap.add_argument("--repeats", type=int, default=None, help="fresh SUMO runs per configuration (default 3)")
    ap.add_argument("--steps", type=int, default=None, help="timed steps per run (default 200; quick 60)")
    ap.add_argument("--egos", type=int, nargs="*", default=None, help="default 1 10 100 1000 (quick: 1 1000)")
    ap.add_argument("--dt", type=float, nargs="*", default=None, help="default 0.1 0.01 (quick: 0.1)")
    ap.add_argument("--backends", nargs="*", default=None, help="default libsumo traci (quick: libsumo)")
    ap.add_argument("--no-use", action="store_true", help="skip the one-ego / real-map / evaluate / start tables")
    ap.add_argument("--traci-max", type=int, default=100, help="largest ego count on TraCI (default 100)")
    ap.add_argument("--before-max", type=int, default=100, help="largest ego count for the per-ego loop")
    ap.add_argument("--no-sumo-mode", action="store_true", help="skip the longitudinal 'sumo' rows")
    ap.add_argument("--no-lanes", action="store_true", help="skip the lane-path timing")
    ap.add_argument("--no-ring", action="store_true", help="skip the curvy-ring write-back table")
    ap.add_argument("--background", type=int, default=1000,
                    help="SUMO-driven cars of the in-traffic table (default 1000; 0 skips it)")
    ap.add_argument("--rows", nargs="+", choices=("lanes", "one-ego") + USE_PARTS, default=None,
                    help="only these tables, then the targets they measure (no straight road): lanes (lane-path "
                         "build times), bundled (one ego on the bundled maps), cities or one-ego (one ego on the "
                         "real maps against the replay floor, start to first step), paths (lane paths of city "
                         "routes, with and without the speed band), many (many egos in real "
                         "traffic), evaluate, start (--help/--version); with --quick the short versions")
    a = ap.parse_args(argv)
    bench_cache()
    if a.rows:
        return selected_rows(a.rows, a.quick, a.repeats or (1 if a.quick else 3))
    if a.quick:  # a couple of minutes: the use tables, and the straight road at 1 and 1000 egos
        a.egos = a.egos or [1, 1000]
        a.dt = a.dt or [0.1]
        a.backends = a.backends or ["libsumo"]
        a.no_sumo_mode = a.no_ring = a.no_lanes = True
        a.before_max = min(a.before_max, 1)
        a.background = 0
    a.egos, a.dt, a.backends = a.egos or [1, 10, 100, 1000], a.dt or [0.1, 0.01], a.backends or ["libsumo", "traci"]
    R = a.repeats or (1 if a.quick else 3)
    steps = a.steps or (60 if a.quick else 200)
    tmp = FsPath(tempfile.mkdtemp(prefix="sumo_pf_bench_"))
    targets = Targets()
    if not a.no_use:
        use_tables(tmp, a.quick, R, targets)
        print()
    net = build_straight(tmp)
    print(f"# sumo_pf bench: straight {LANES}-lane road {ROAD:g} m, egos {SPACING:g} m apart per lane at "
          f"{SPEED:g} m/s; {steps} timed steps, median of {R} runs; tmp {tmp}")
    print(f"# TraCI only up to {a.traci_max} egos (socket calls: 1000 egos take too long); "
          f"per-ego 'before' loop only up to {a.before_max} egos")
    hdr = (f"{'backend':8} {'dt':>5} {'egos':>5} {'mode':16} {'us/ego/step':>12} {'x floor':>8} {'steps/s':>9} "
           f"{'RTF':>9}")
    print(hdr)
    print("-" * len(hdr))
    for kind in a.backends:
        for dt in a.dt:
            for n in a.egos:
                if kind == "traci" and n > a.traci_max:
                    continue
                routes = write_routes(tmp, n)
                modes = [("floor", None), ("plugin", ("constant", True))]
                if not a.no_sumo_mode:
                    modes.append(("plugin sumo-long", ("sumo", True)))  # SUMO's own driver (issue 11)
                    modes.append(("plugin follow", ("follow", True)))  # the earlier subset
                if n <= a.before_max:
                    modes.append(("before (per-ego)", ("constant", False)))
                res = {}
                for _ in range(R):  # interleave the modes so drifts hit all alike
                    for name, cfg in modes:
                        if cfg is None:
                            w = time_floor(kind, net, routes, dt, n, steps)
                        else:
                            w = time_plugin(kind, net, routes, dt, n, steps, *cfg)
                        res.setdefault(name, []).append(w)
                floor = statistics.median(res["floor"])
                if kind == "libsumo" and n == 1000:
                    targets.add(f"1000 egos, straight road, libsumo dt {dt:g}: plugin loop / floor loop (issue 5)",
                                statistics.median(res["plugin"]) / floor, 1.3)
                for name, _ in modes:
                    w = statistics.median(res[name])
                    sps = steps / w
                    print(f"{kind:8} {dt:5g} {n:5d} {name:16} {w / steps / n * 1e6:12.2f} {w / floor:8.2f} "
                          f"{sps:9.1f} {sps * dt:9.2f}", flush=True)
    if a.background:
        print(f"\n# in traffic: the egos among {a.background} SUMO-driven cars on the same road "
              f"(libsumo, dt 0.1 s; the floor steps the same traffic)")
        for n in (1, 10):
            routes = write_routes(tmp, n, a.background)
            res = {}
            for _ in range(R):
                res.setdefault("floor", []).append(time_floor("libsumo", net, routes, 0.1, n, steps))
                res.setdefault("plugin", []).append(time_plugin("libsumo", net, routes, 0.1, n, steps))
            fl, pl = statistics.median(res["floor"]), statistics.median(res["plugin"])
            print(f"{n:5d} egos: floor {fl / steps * 1e6:9.1f} us/step, plugin {pl / steps * 1e6:9.1f} us/step "
                  f"({pl / fl:.2f} x floor; plugin adds {(pl - fl) / steps / n * 1e6:.0f} us per ego and step)",
                  flush=True)
    if not a.no_ring:
        ring_table(tmp, 100, steps, R)
    vec, one = core_cost()
    targets.add("controller + projection + integration, 1000 egos: us/ego/step over 2 us (issue 5)", vec / 2.0, 1.0)
    print(f"\ncontroller + projection + integration, vectorised over 1000 egos: {vec:.2f} us/ego/step "
          f"(one Path.project on a 1-element array: {one:.0f} us)")
    if not a.no_lanes:
        lp = lane_path_times(tmp, a.quick)
        print_lane_paths(lp)
        targets.add(f"lane paths of {lp['lanes']} lanes: build time over 5 s (issue 5)", lp["all"] / 5.0, 1.0)
    mem = memory_check(net, tmp, 100, 500 if a.quick else 3000)
    print(f"memory ({mem['egos']} egos, {mem['steps']} steps, libsumo, rows streamed to a null sink): "
          f"traced {mem['at_20pct'] / 1e6:.2f} MB at 20% -> {mem['at_end'] / 1e6:.2f} MB at the end "
          f"({mem['growth_per_step']:+.1f} B/step), traced peak {mem['peak_traced'] / 1e6:.2f} MB, "
          f"process max RSS {mem['maxrss_mb']:.0f} MB")
    targets.print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
