"""Checks of the bundled networks under networks/ (built by tools/build_networks.py).

The paper paths are recomputed here independently of the build script (closed-form
heading, Simpson quadrature for the positions, closed-form circle).
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

sumolib = pytest.importorskip("sumolib")

ROOT = Path(__file__).resolve().parents[1]
NETWORKS = ROOT / "networks"
PAPER = NETWORKS / "paper"
TOL = 5e-3  # m
TARGET = 3  # target lane index of the paper nets
MAPS = ["urban", "highway", "roundabout", "rural"]
PAPER_NETS = {  # name -> (edges of the target path in driving order, closed ring?)
    "straight": (["path"], False),
    "circle": (["q0", "q1", "q2", "q3"], True),
    "varying": (["curve1", "curve2", "straight"], False),
}


def _all_configs():
    return sorted(NETWORKS.rglob("*.sumocfg"))


_NET_CACHE: dict = {}


def _net(path: Path):
    key = str(path)
    if key not in _NET_CACHE:
        _NET_CACHE[key] = sumolib.net.readNet(key, withInternal=True)
    return _NET_CACHE[key]


# ----------------------------------------------------------------- geometry helpers
def _densify(poly: np.ndarray, h: float) -> np.ndarray:
    pts = [poly[:1]]
    for a, b in zip(poly[:-1], poly[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / h)))
        pts.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    return np.vstack(pts)


def _dist_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Exact distance of each point to the polyline ``poly`` (which must be dense, so that
    the closest segment is adjacent to one of the 3 closest vertices)."""
    from scipy.spatial import cKDTree

    _, idx = cKDTree(poly).query(points, k=3)
    best = np.full(len(points), np.inf)
    for col in range(idx.shape[1]):
        for shift in (-1, 0):
            i = np.clip(idx[:, col] + shift, 0, len(poly) - 2)
            a, ab = poly[i], poly[i + 1] - poly[i]
            t = np.clip(((points - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0.0, 1.0)
            best = np.minimum(best, np.linalg.norm(a + t[:, None] * ab - points, axis=1))
    return best


def _varying_reference(h=0.01):
    """Paper path 'varying': kappa = kmax/2 (1 - cos(2 pi s/sT)), 4 periods, then 500 m straight."""
    from scipy.integrate import cumulative_simpson

    kmax, s_t = 0.004 * math.pi, 250.0
    s = np.arange(0.0, 1500.0 + h / 2, h)
    sc = np.minimum(s, 1000.0)
    psi = kmax / 2 * (sc - s_t / (2 * math.pi) * np.sin(2 * math.pi * sc / s_t))
    x = cumulative_simpson(np.cos(psi), x=s, initial=0.0)
    y = cumulative_simpson(np.sin(psi), x=s, initial=0.0)
    return s, np.column_stack([x, y])


def _straight_reference(h=0.01):
    s = np.arange(0.0, 2000.0 + h / 2, h)
    return s, np.column_stack([s, np.zeros_like(s)])


def _target_lanes(net, name):
    edges, _ = PAPER_NETS[name]
    return [net.getEdge(e).getLane(TARGET) for e in edges]


# ----------------------------------------------------------------------- all nets
@pytest.mark.parametrize("cfg", _all_configs(), ids=lambda p: p.stem)
def test_sumocfg_references_existing_files(cfg):
    root = ET.parse(cfg).getroot()
    net = root.find("input/net-file").get("value")
    routes = root.find("input/route-files").get("value").split(",")
    for f in [net, *routes]:
        assert (cfg.parent / f.strip()).is_file(), f"{cfg.name}: missing {f}"
    step = float(root.find("time/step-length").get("value"))
    assert step == pytest.approx(0.05)


def test_expected_networks_exist():
    names = {p.stem for p in _all_configs()}
    assert names >= set(PAPER_NETS) | set(MAPS)
    total = sum(p.stat().st_size for p in NETWORKS.rglob("*") if p.is_file())
    assert total < 10e6
    for p in NETWORKS.rglob("*.net.xml"):
        assert p.stat().st_size < 1e6, p


@pytest.mark.parametrize("net_file", sorted(NETWORKS.rglob("*.net.xml")), ids=lambda p: p.stem)
def test_net_loads(net_file):
    """SUMO itself loads the network, validated against its schema, without an error or a warning;
    sumolib reads the same edges as the file holds."""
    import sumo  # the eclipse-sumo wheel

    env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
    p = subprocess.run([str(Path(sumo.SUMO_HOME) / "bin" / "sumo"), "-n", str(net_file), "--end", "1",
                        "--no-step-log", "true", "--xml-validation.net", "always"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "Error" not in p.stderr and "Warning" not in p.stderr, p.stderr
    net = _net(net_file)
    edges = {e.get("id") for e in ET.parse(net_file).getroot().iter("edge")}
    assert {e.getID() for e in net.getEdges()} == edges and edges


# -------------------------------------------------------------------- paper nets
@pytest.mark.parametrize("name", list(PAPER_NETS))
def test_paper_target_lane_is_paper_path(name):
    net = _net(PAPER / f"{name}.net.xml")
    lanes = _target_lanes(net, name)
    first = np.array(lanes[0].getShape()[0])
    assert np.linalg.norm(first) < TOL, "target lane must start at (0,0)"
    if name == "circle":
        # whole ring incl. the internal lanes of the joins; closed-form circle, centre (0,200), R=200
        c, r = np.array([0.0, 200.0]), 200.0
        pts = []
        for i, lane in enumerate(lanes):
            pts += lane.getShape()
            nxt = lanes[(i + 1) % 4]
            conn = [k for k in lane.getOutgoing() if k.getToLane() is nxt]
            assert conn, f"{lane.getID()} not connected to {nxt.getID()}"
            if conn[0].getViaLaneID():
                via = net.getLane(conn[0].getViaLaneID())
                assert via.getLength() <= 0.15, "join between quarter circles must be tiny"
                pts += via.getShape()
        pts = np.array(pts + pts[:1])
        a, b = pts[:-1] - c, pts[1:] - c
        ab = b - a
        t = np.clip(-(a * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0, 1)
        nearest = np.linalg.norm(a + t[:, None] * ab, axis=1)  # closest point of segment to centre
        dev = max(np.abs(np.linalg.norm(a, axis=1) - r).max(), np.abs(nearest - r).max())
        # consecutive points: no jumps (continuity at the joins)
        assert np.linalg.norm(ab, axis=1).max() < 1.0
        # the ring closes and goes round once, counter-clockwise
        ang = np.unwrap(np.arctan2(a[:, 1], a[:, 0]))
        assert ang[-1] - ang[0] == pytest.approx(2 * math.pi, abs=1e-3)
    else:
        s_ref, ref = _straight_reference() if name == "straight" else _varying_reference()
        dev, s0 = 0.0, 0.0
        for lane in lanes:
            shape = np.array(lane.getShape())
            length = np.linalg.norm(np.diff(shape, axis=0), axis=1).sum()
            # compare with the matching arc-length window (the varying path overlaps itself)
            win = (s_ref > s0 - 1.0) & (s_ref < s0 + length + 1.0)
            inner = (s_ref > s0 + 0.01) & (s_ref < s0 + length - 0.01)
            dense = _densify(shape, 0.25)
            dev = max(dev, _dist_to_polyline(dense, ref[win]).max(), _dist_to_polyline(ref[inner], dense).max())
            s0 += length
        assert s0 == pytest.approx(s_ref[-1], abs=0.02), "target lanes must cover the whole path"
        assert np.linalg.norm(np.array(lanes[-1].getShape()[-1]) - ref[-1]) < TOL
    print(f"{name}: max deviation {dev * 1000:.3f} mm")
    assert dev < TOL


@pytest.mark.parametrize("name", list(PAPER_NETS))
def test_paper_room_to_the_right(name):
    net = _net(PAPER / f"{name}.net.xml")
    for target in _target_lanes(net, name):
        edge = target.getEdge()
        assert target.getIndex() == edge.getLaneNumber() - 1 == TARGET  # leftmost lane
        right = sum(edge.getLane(i).getWidth() for i in range(TARGET)) + target.getWidth() / 2
        assert right >= 10.0
        # geometrically: target lane centre to the right border of lane 0
        p_t = np.array(target.getShape()[1])
        p_0 = np.array(edge.getLane(0).getShape()[1])
        assert np.linalg.norm(p_t - p_0) + edge.getLane(0).getWidth() / 2 >= 10.0


@pytest.mark.parametrize("name", list(PAPER_NETS))
def test_paper_routes(name):
    root = ET.parse(PAPER / f"{name}.rou.xml").getroot()
    vehicles = root.findall("vehicle")
    assert [v.get("id") for v in vehicles] == ["ego"]
    assert not root.findall("flow") and not root.findall("trip")
    ego = vehicles[0]
    assert ego.get("departLane") == str(TARGET) and float(ego.get("departPos")) == 0.0
    assert float(ego.get("departSpeed")) == 20.0 and float(ego.get("depart")) == 0.0
    edges = ego.find("route").get("edges").split()
    net = _net(PAPER / f"{name}.net.xml")
    _assert_connected(net, edges)
    if name == "circle":
        length = sum(net.getEdge(e).getLane(TARGET).getLength() for e in edges)
        assert length >= 2 * 2 * math.pi * 200  # at least two laps


# --------------------------------------------------------------------------- maps
def _assert_connected(net, edges):
    for a, b in zip(edges[:-1], edges[1:]):
        assert net.hasEdge(a) and net.hasEdge(b), (a, b)
        assert net.getEdge(a).getConnections(net.getEdge(b)), f"no connection {a} -> {b}"


def _ego_vtype_ok(root):
    vt = [t for t in root.findall("vType") if t.get("id") == "ego_car"]
    assert len(vt) == 1
    vt = vt[0]
    assert float(vt.get("length")) == 4.2 and float(vt.get("minGap")) == 2 and float(vt.get("maxSpeed")) == 30
    params = {p.get("key"): p.get("value") for p in vt.findall("param")}
    assert params.get("sumo_pf.controller") == "offset"


@pytest.mark.parametrize("name", MAPS)
def test_map_ego_route(name):
    root = ET.parse(NETWORKS / name / f"{name}.rou.xml").getroot()
    _ego_vtype_ok(root)
    egos = [v for v in root.findall("vehicle") if v.get("id") == "ego"]
    assert len(egos) == 1 and egos[0].get("type") == "ego_car"
    assert 5 <= float(egos[0].get("depart")) <= 20
    net = _net(NETWORKS / name / f"{name}.net.xml")
    _assert_connected(net, egos[0].find("route").get("edges").split())
    flows = root.findall("flow")
    assert flows, "background traffic expected"
    for fl in flows:
        _assert_connected(net, fl.find("route").get("edges").split())


def test_paper_vtype():
    for name in PAPER_NETS:
        _ego_vtype_ok(ET.parse(PAPER / f"{name}.rou.xml").getroot())


# ----------------------------------------------------------------- SUMO in the loop
def _sumo_binary():
    try:
        import sumo

        exe = Path(sumo.SUMO_HOME) / "bin" / "sumo"
        if exe.exists():
            return str(exe), sumo.SUMO_HOME
    except ImportError:
        pass
    exe = shutil.which("sumo")
    return (exe, os.environ.get("SUMO_HOME", "")) if exe else (None, None)


@pytest.mark.sumo
@pytest.mark.parametrize("cfg", _all_configs(), ids=lambda p: p.stem)
def test_sumo_runs_and_ego_arrives(cfg, tmp_path):
    exe, home = _sumo_binary()
    if exe is None:
        pytest.skip("sumo binary not available (pip install eclipse-sumo)")
    trip = tmp_path / "trip.xml"
    proc = subprocess.run([exe, "-c", cfg.name, "--no-step-log", "--tripinfo-output", str(trip)],
                          cwd=cfg.parent, capture_output=True, text=True, env=dict(os.environ, SUMO_HOME=home),
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "Error" not in proc.stderr
    assert "eleport" not in proc.stderr
    ids = [t.get("id") for t in ET.parse(trip).getroot().iter("tripinfo")]
    assert "ego" in ids, "ego must depart and arrive"


# ------------------------------------- lane-path shortcuts against the general code
def _piece_by_piece_starts(path, xy, guess, window=60.0):
    """Reference piece starts: each start projected alone around its own guess."""
    s = [0.0]
    for (x, y), g in zip(xy[1:], guess[1:]):
        pr = path.project(np.array([x]), np.array([y]), s_guess=np.array([g]), window=window)
        s.append(max(float(pr.s[0]), s[-1]))
    return np.array(s)


def _lane_path_jobs(name):
    """(route, first lane) of a bundled network: its routes (lanes 0-2), every single
    lane of every edge (internal too) and seeded shortest paths."""
    import random

    net = _net(next((NETWORKS / name).glob("*.net.xml")) if name in MAPS else PAPER / f"{name}.net.xml")
    jobs = [((e.getID(),), ln.getIndex()) for e in net.getEdges(withInternal=True) for ln in e.getLanes()]
    rou = NETWORKS / name / f"{name}.rou.xml" if name in MAPS else PAPER / f"{name}.rou.xml"
    for r in ET.parse(rou).getroot().iter("route"):
        jobs += [(tuple(r.get("edges").split()), li) for li in range(3)]
    rng = random.Random(3)
    edges = net.getEdges(withInternal=False)
    for _ in range(15):
        route, _ = net.getShortestPath(rng.choice(edges), rng.choice(edges))
        if route:
            jobs += [(tuple(e.getID() for e in route), li) for li in range(route[0].getLaneNumber())]
    return jobs


@pytest.mark.parametrize("name", ["urban", "roundabout"])
def test_lane_paths_read_from_the_line_store_are_the_built_ones(name, tmp_path):
    """A network whose reference lines come from the store (a second run: every line a
    hit) builds the lane paths a network without a store builds, bit for bit, and gives
    the same warnings (urban's turnaround lanes)."""
    import warnings

    from sumo_pf.core.linestore import ReferenceLineStore
    from sumo_pf.sumo import network as N
    from sumo_pf.sumo.errors import RouteError

    file = NETWORKS / name / f"{name}.net.xml"
    jobs = _lane_path_jobs(name)

    def build(store):
        net = N.load_network(file, line_store=store)
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            paths = []
            for route, lane in jobs:
                try:
                    paths.append(net.lane_path(list(route), lane))
                except RouteError:  # (shortest paths the vclass cannot drive)
                    pass
        return paths, sorted(str(w.message) for w in said)

    plain, told = build(None)
    assert bool(told) == (name == "urban")  # (its turnaround lanes warn)
    store = ReferenceLineStore(tmp_path)
    for _ in range(2):
        paths, said = build(store)
        assert said == told and len(paths) == len(plain)
        for a, b in zip(paths, plain):
            for f in ("s", "x", "y", "psi", "kappa", "dkappa"):
                np.testing.assert_array_equal(getattr(a.path, f), getattr(b.path, f))
            assert a.pieces == b.pieces and a.blends == b.blends and a.sharp == b.sharp
            assert (a.max_deviation, a.deviation_s) == (b.max_deviation, b.deviation_s)
    assert store.misses == store.hits >= 10  # the second network read every line


# the jobs include urban's turnaround lanes, tighter than the vehicle turns: their warning is
# the lane path's (tested in test_reference.py), not what this test compares
@pytest.mark.filterwarnings("ignore:reference line. near:UserWarning")
@pytest.mark.parametrize("name", MAPS + ["varying", "circle"])
def test_lane_path_shortcuts_equal_general_code(name, monkeypatch):
    """Closed-form straight deviation and the vectorised piece starts give what the
    general projection (and the original piece-by-piece loop) gives, to 1e-9 m."""
    from sumo_pf.core.path import PathError
    from sumo_pf.sumo import network as N
    from sumo_pf.sumo.errors import RouteError

    file = NETWORKS / name / f"{name}.net.xml" if name in MAPS else PAPER / f"{name}.net.xml"
    fast_net, slow_net = N.load_network(file), N.load_network(file)
    jobs = _lane_path_jobs(name)
    fast = {}
    for job in jobs:
        try:
            fast[job] = fast_net.lane_path(list(job[0]), job[1])
        except (RouteError, PathError) as exc:  # e.g. a sub-centimetre internal lane
            fast[job] = str(exc)
    monkeypatch.setattr(N, "_line_of", lambda path: None)
    monkeypatch.setattr(N, "_piece_starts", _piece_by_piece_starts)
    n_multi = n_straight = 0
    for job in jobs:
        try:
            slow = slow_net.lane_path(list(job[0]), job[1])
        except (RouteError, PathError) as exc:
            assert fast[job] == str(exc)
            continue
        f = fast[job]
        np.testing.assert_array_equal(f.path.s, slow.path.s)  # same smoothing input
        assert [p.lane_id for p in f.pieces] == [p.lane_id for p in slow.pieces]
        np.testing.assert_allclose([p.s_start for p in f.pieces], [p.s_start for p in slow.pieces],
                                   rtol=0, atol=1e-9)
        assert f.max_deviation == pytest.approx(slow.max_deviation, abs=1e-9)
        if slow.max_deviation > 1e-6:  # below that the arg max is a tie among round-off values
            assert f.deviation_s == pytest.approx(slow.deviation_s, abs=1e-6)
        n_multi += len(f.pieces) > 2
        n_straight += len(f.path) == 2
    assert n_multi > 0 and (n_straight > 0 or name in ("circle", "varying"))


def _noisy_line(rng, n, noise):
    a = rng.uniform(-500, 500, 2)
    psi = rng.uniform(-math.pi, math.pi)
    t = np.array([math.cos(psi), math.sin(psi)])
    along = np.sort(rng.uniform(0, rng.uniform(5, 400), n))
    along[0] = 0.0
    off = rng.uniform(-noise, noise, n)
    off[0] = off[-1] = 0.0
    pts = a + along[:, None] * t + off[:, None] * np.array([-t[1], t[0]])
    dup = rng.integers(0, n)  # a near-duplicate vertex, which _clean_polyline drops
    return np.insert(pts, dup + 1, pts[dup] + 1e-4, axis=0)


def test_straight_deviation_closed_form_equals_projection():
    """Nearly collinear multi-vertex lanes (within the 1 cm noise: one straight Path
    segment) and exactly collinear ones: the closed form equals Path.project."""
    from sumo_pf.core.path import Path
    from sumo_pf.sumo import network as N

    rng = np.random.default_rng(11)
    hits = 0
    for k in range(300):
        pts = _noisy_line(rng, int(rng.integers(3, 40)), 0.01 if k % 3 else 0.0)
        path = Path.from_polyline(pts, 0.19)
        chord = N._polyline_arclength(pts)
        guess = chord * (path.length / chord[-1])
        pr = path.project(pts[:, 0], pts[:, 1], s_guess=guess, window=30.0)
        i = int(np.argmax(np.abs(pr.e)))
        line = N._line_of(path)
        if line is None:
            continue  # not within the noise of its chord: from_polyline smoothed it
        got = N._line_deviation(line, pts, guess, 30.0)
        assert got is not None
        hits += 1
        assert got[0] == pytest.approx(abs(pr.e[i]), abs=1e-9)
        if got[0] > 1e-6:
            assert got[1] == pytest.approx(pr.s[i], abs=1e-6)
        np.testing.assert_allclose(N._deviation(path, pts), got, rtol=0, atol=1e-12)
    assert hits > 250
    # a guess far off the line's foot points: the windowed search would sit on a window
    # edge, so the closed form declines and project's lost-warm-start logic decides
    path = Path.from_polyline([[0.0, 0.0], [100.0, 0.0]], 0.19)
    assert N._line_deviation(N._line_of(path), np.array([[0.0, 0.0], [100.0, 0.0]]),
                             np.array([60.0, 40.0]), 30.0) is None
    # a curved path is never taken for a line
    assert N._line_of(Path.circle(50.0, 30.0)) is None


def test_piece_starts_on_a_route_that_comes_back_onto_itself():
    """The paper's varying road closes on itself: its final straight starts where the
    first curve starts. Each lane piece must start where its lane does along the
    route (curve1 0, curve2 and straight after the lanes before them), not on the
    other pass (a warm start from the previous piece found s = 0 for all three)."""
    from sumo_pf.sumo import network as N

    rn = N.load_network(PAPER / "varying.net.xml")
    route, lane = PAPER_NETS["varying"][0], TARGET
    lp = rn.lane_path(route, lane)
    lengths = [N._polyline_arclength(np.asarray(rn.lane(p.lane_id).getShape(), float))[-1] for p in lp.pieces]
    starts = np.array([p.s_start for p in lp.pieces])
    np.testing.assert_allclose(starts, np.concatenate([[0.0], np.cumsum(lengths)[:-1]]), atol=0.5)
    for p in lp.pieces:  # the path at s_start is the lane's first vertex
        x0, y0 = rn.lane(p.lane_id).getShape()[0]
        pt = lp.path.evaluate(p.s_start)
        assert math.hypot(float(pt.x) - x0, float(pt.y) - y0) < 0.05
    assert [lp.piece_at(s).lane_id for s in (10.0, 600.0, 1200.0)] == [p.lane_id for p in lp.pieces]


def test_its_own_lane_shortcut_only_where_the_offset_is_zero():
    """_kinks skips the 0.1 m offset scan when the path is its single straight lane: there
    every path point lies on the lane's segment (offset 0 to rounding, far below the 2 cm
    kink tolerance). A lane not exactly the path (1 mm off, or a bend) is scanned."""
    from sumo_pf.core.path import Path as P
    from sumo_pf.sumo import network as N

    rng = np.random.default_rng(5)
    for _ in range(50):
        a = rng.uniform(-500, 500, 2)
        b = a + rng.uniform(5.0, 300.0) * np.array([math.cos(t := rng.uniform(-4, 4)), math.sin(t)])
        shape = np.array([a, b])
        path = P.from_lanes(shape, 0.19)
        lp = N.LanePath(path, (N.LanePiece("e_0", "e", 0, False, 0.0, 0),), ("e",), shapes=(shape,))
        assert N._is_its_lane(lp)
        s = np.arange(0.0, lp.length, 0.1)
        assert np.max(np.abs(lp.path_offset(s))) < 1e-9
        moved = (shape + np.array([[0.0, 0.0], [0.0, 1e-3]]),)
        assert not N._is_its_lane(N.LanePath(path, lp.pieces, lp.route, shapes=moved))
    bent = np.array([[0.0, 0.0], [50.0, 0.0], [100.0, 5.0]])
    lp = N.LanePath(P.from_lanes(bent, 0.19), (N.LanePiece("e_0", "e", 0, False, 0.0, 0),), ("e",), shapes=(bent,))
    assert not N._is_its_lane(lp)
