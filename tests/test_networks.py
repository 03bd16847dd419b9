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
    net = _net(net_file)
    assert len(net.getEdges()) > 0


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
