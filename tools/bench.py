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
  the rows (so the log columns are built), longitudinal "constant" (and "sumo": SUMO's own driver, and "follow": the earlier
  leader + light subset);
* before: the per-ego reference loop (``StepLoop(vectorised=False)``, the code
  before issue #5), up to ``--before-max`` egos.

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
        t0 = time.perf_counter()
        for k in range(steps):
            res = read()
            for v, x, y in poses[k]:
                _ = res[v][tc.VAR_POSITION]
                set_speed(v, SPEED)
                move(v, "road", lanes[v], x, y, 90.0, 2, 5.0)  # what write-back "auto" sends here
            step()
        wall = time.perf_counter() - t0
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
        t0 = time.perf_counter()
        for _ in range(steps):
            loop.step()
        wall = time.perf_counter() - t0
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
        t0 = time.perf_counter()
        for k in range(steps):
            res = read()
            for v, edge, lane, x, y, ang in poses[k]:
                _ = res[v][tc.VAR_POSITION]
                set_speed(v, SPEED)
                move(v, edge, lane, x, y, ang, keep_route, threshold)
            step()
        return time.perf_counter() - t0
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
        t0 = time.perf_counter()
        for _ in range(steps):
            loop.step()
        return time.perf_counter() - t0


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
    e_abs = np.zeros(n)
    t0 = time.perf_counter()
    for _ in range(reps):
        small = 2.0 * e_abs + v * dt + 1.0
        s, e, _, _, ppsi, kap, _, g = ps.project(pid, x, y, s, small=small, hint=g)
        theta = wrap_angle(psi - ppsi)
        st = ctrl.steer(Observation(x, y, psi, v, s, e, theta, kap, None), veh)
        x, y, psi = step_exact(x, y, psi, st.gamma, v * dt, veh.l, veh.d)
        e_abs = np.abs(e)
    vec = (time.perf_counter() - t0) / reps / n * 1e6
    # the old way: one Path.project per ego on a 1-element array
    t0 = time.perf_counter()
    m = 50
    for i in range(m):
        path.project(np.array([x[i]]), np.array([y[i]]), s_guess=np.array([s[i]]))
    one = (time.perf_counter() - t0) / m * 1e6
    return vec, one


# -------------------------------------------------------------- lane paths
def lane_path_times(tmp: FsPath, quick: bool):
    grid = 35 if quick else 50
    net = tmp / "grid.net.xml"
    subprocess.run([sumo_bin("netgenerate"), "--grid", "--grid.number", str(grid), "--grid.length", "100",
                    "--default.lanenumber", "2", "-o", str(net), "--no-turnarounds", "true"],
                   check=True, capture_output=True)
    t0 = time.perf_counter()
    rn = load_network(net)
    t_load = time.perf_counter() - t0
    edges = [e for e in rn.net.getEdges(withInternal=False)]
    lanes = [(e.getID(), ln.getIndex()) for e in edges for ln in e.getLanes()]
    t0 = time.perf_counter()
    for eid, li in lanes:
        rn.lane_path([eid], li)
    t_all = time.perf_counter() - t0
    # one long route corner to corner
    a, b = edges[0], edges[-1]
    route, _ = rn.net.getShortestPath(a, b)
    rn2 = load_network(net)
    t0 = time.perf_counter()
    lp = rn2.lane_path([e.getID() for e in route], 0)
    t_route = time.perf_counter() - t0
    return dict(lanes=len(lanes), load=t_load, all=t_all, route=t_route, route_edges=len(route),
                route_len=lp.length)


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short version: 1 repeat, fewer steps")
    ap.add_argument("--repeats", type=int, default=None, help="fresh SUMO runs per configuration (default 3)")
    ap.add_argument("--steps", type=int, default=None, help="timed steps per run (default 200; quick 60)")
    ap.add_argument("--egos", type=int, nargs="*", default=[1, 10, 100, 1000])
    ap.add_argument("--dt", type=float, nargs="*", default=[0.1, 0.01])
    ap.add_argument("--backends", nargs="*", default=["libsumo", "traci"])
    ap.add_argument("--traci-max", type=int, default=100, help="largest ego count on TraCI (default 100)")
    ap.add_argument("--before-max", type=int, default=100, help="largest ego count for the per-ego loop")
    ap.add_argument("--no-sumo-mode", action="store_true", help="skip the longitudinal 'sumo' rows")
    ap.add_argument("--no-lanes", action="store_true", help="skip the lane-path timing")
    ap.add_argument("--no-ring", action="store_true", help="skip the curvy-ring write-back table")
    ap.add_argument("--background", type=int, default=1000,
                    help="SUMO-driven cars of the in-traffic table (default 1000; 0 skips it)")
    a = ap.parse_args(argv)
    R = a.repeats or (1 if a.quick else 3)
    steps = a.steps or (60 if a.quick else 200)
    tmp = FsPath(tempfile.mkdtemp(prefix="sumo_pf_bench_"))
    net = build_straight(tmp)
    print(f"# sumo_pf bench: straight {LANES}-lane road {ROAD:g} m, egos {SPACING:g} m apart per lane at "
          f"{SPEED:g} m/s; {steps} timed steps, median of {R} runs; tmp {tmp}")
    print(f"# TraCI only up to {a.traci_max} egos (socket calls: 1000 egos take too long); "
          f"per-ego 'before' loop only up to {a.before_max} egos")
    hdr = f"{'backend':8} {'dt':>5} {'egos':>5} {'mode':16} {'us/ego/step':>12} {'x floor':>8} {'steps/s':>9} {'RTF':>9}"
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
    print(f"\ncontroller + projection + integration, vectorised over 1000 egos: {vec:.2f} us/ego/step "
          f"(one Path.project on a 1-element array: {one:.0f} us)")
    if not a.no_lanes:
        lp = lane_path_times(tmp, a.quick)
        print(f"lane paths: {lp['lanes']} lanes (grid from netgenerate), every lane's path built in {lp['all']:.2f} s "
              f"({lp['all'] / lp['lanes'] * 1e6:.0f} us/lane; reading the network with sumolib {lp['load']:.2f} s); "
              f"one route of {lp['route_edges']} edges ({lp['route_len']:.0f} m): {lp['route'] * 1e3:.1f} ms")
    mem = memory_check(net, tmp, 100, 500 if a.quick else 3000)
    print(f"memory ({mem['egos']} egos, {mem['steps']} steps, libsumo, rows streamed to a null sink): "
          f"traced {mem['at_20pct'] / 1e6:.2f} MB at 20% -> {mem['at_end'] / 1e6:.2f} MB at the end "
          f"({mem['growth_per_step']:+.1f} B/step), traced peak {mem['peak_traced'] / 1e6:.2f} MB, "
          f"process max RSS {mem['maxrss_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
