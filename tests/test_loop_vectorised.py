"""The step loop (one vectorised step) reproduces the per-ego reference loop (issues #5, #14)."""

import numpy as np
import pytest

from sumo_pf.core.path import Path
from sumo_pf.core.pathset import PathSet
from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop

from reference_loop import ReferenceLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.scenario import bundled_config, bundled_networks_dir, ScenarioFiles

EGO_TYPE = """<vType id="ego_car" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0"/>
<vType id="ego_b" vClass="passenger" length="4.6" minGap="2" maxSpeed="25" speedFactor="1" speedDev="0">
    <param key="sumo_pf.d" value="-0.5"/><param key="sumo_pf.k2" value="0.3"/>
</vType>
<vType id="ego_pp" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" speedFactor="1" speedDev="0">
    <param key="sumo_pf.controller" value="pure-pursuit"/>
</vType>"""


def test_pathset_projection_equals_path_project():
    rng = np.random.default_rng(3)
    paths = [Path.circle(200.0, 3000.0), Path.varying_curvature(), Path.straight(500.0), Path.circle(8.0, 200.0)]
    ps = PathSet(paths)
    n = 3000
    pid = rng.integers(0, len(paths), n)
    L = ps.length[pid]
    s = rng.uniform(0.0, 1.0, n) * L
    _, x, y, psi, _, _ = ps.evaluate(pid, s)
    e = rng.normal(0.0, 2.0, n)
    ax = x - e * np.sin(psi) + rng.normal(0.0, 0.3, n)
    ay = y + e * np.cos(psi)
    sg = np.clip(s + rng.normal(0.0, 1.5, n), 0.0, L)
    for small in (None, 2.0):
        out = ps.project(pid, ax, ay, sg, small=small)
        for i in range(n):
            ref = paths[pid[i]].project(ax[i:i + 1], ay[i:i + 1], s_guess=sg[i:i + 1])
            assert abs(ref.s[0] - out[0][i]) < 1e-9 and abs(ref.e[0] - out[1][i]) < 1e-9
            assert abs(ref.psi[0] - out[4][i]) < 1e-12 and ref.kappa[0] == pytest.approx(out[5][i], abs=1e-12)


def test_scalar_tracking_equals_vectorised_and_window_search():
    """A few points (<= SCALAR_MAX) are tracked on Python floats, many with numpy: both give
    the window search's foot points, also where they hand points back (hairpins, lost
    warm starts, large offsets), and both certify the same points."""
    from sumo_pf.core.projection import SCALAR_MAX, track, track_one

    rng = np.random.default_rng(5)
    paths = [Path.circle(200.0, 3000.0), Path.varying_curvature(), Path.straight(500.0), Path.circle(8.0, 200.0),
             Path.from_polyline([[0, 0], [40, 0], [40, 6], [0, 6], [0, 12], [40, 12]], 0.2)]
    ps = PathSet(paths)
    n = 4000
    pid = rng.integers(0, len(paths), n)
    L = ps.length[pid]
    s = rng.uniform(0.0, 1.0, n) * L
    _, x, y, psi, _, _ = ps.evaluate(pid, s)
    e = rng.normal(0.0, 1.5, n)
    ax = x - e * np.sin(psi) + rng.normal(0.0, 0.3, n)
    ay = y + e * np.cos(psi)
    sg = np.clip(s + rng.normal(0.0, 1.0, n), 0.0, L)
    start = np.clip(s + rng.normal(0.0, 0.3, n), 0.0, L)  # the prediction: near, not exact
    hint = ps.segment(pid, sg)
    ref = ps.project(pid, ax, ay, sg)  # no fast path: the window search
    for a in range(0, n, SCALAR_MAX):
        sl = slice(a, a + int(rng.integers(1, SCALAR_MAX + 1)))
        fast = ps.project(pid[sl], ax[sl], ay[sl], sg[sl], hint=hint[sl], start=start[sl])
        for f, r in zip(fast[:7], ref[:7]):
            assert np.max(np.abs(f - r[sl])) < 1e-9
        assert np.array_equal(fast[7], ref[7][sl])
    lo, hi = np.maximum(sg - ps.window, 0.0), np.minimum(sg + ps.window, L)
    vec = track(ps, pid, ax, ay, start, hint, lo, hi, ps.window)
    ok = vec[-1]
    one = [track_one(ps, int(p), float(u), float(v), float(s0), int(h), float(a_), float(b_), ps.window)
           for p, u, v, s0, h, a_, b_ in zip(pid, ax, ay, start, hint, lo, hi)]
    assert [r is not None for r in one] == ok.tolist()  # the same points certified
    si = np.flatnonzero(ok)
    assert np.max(np.abs(np.array([one[i][0] for i in si]) - vec[0][si])) < 1e-12
    assert np.max(np.abs(vec[0][si] - ref[0][si])) < 1e-9
    assert 0.5 * n < ok.sum() < n  # both ways are exercised: tracked mostly, some handed back


def _run(sumo_args, net, selector, opts, reference, steps):
    rows = []
    with open_backend("libsumo", sumo_args) as sim:
        cls = ReferenceLoop if reference else StepLoop
        loop = cls(sim, load_network(net), selector, opts, sink=rows.append)
        for _ in range(steps):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
        res = loop.run()
    return rows, res


def _compare(a, b):
    ra, resa = a
    rb, resb = b
    assert len(ra) == len(rb) and ra
    for x, y in zip(ra, rb):
        assert list(x["veh_id"]) == list(y["veh_id"])
        assert list(x["lane_id"]) == list(y["lane_id"])
        for k in ("x", "y", "s", "e"):
            assert np.max(np.abs(np.asarray(x[k], float) - np.asarray(y[k], float))) < 1e-9, k
        for k in ("psi", "theta"):  # headings by angular distance: pi - 1e-16 and -pi + 1e-16 are 1e-15 apart
            d = np.asarray(x[k], float) - np.asarray(y[k], float)
            assert np.max(np.abs((d + np.pi) % (2 * np.pi) - np.pi)) < 1e-9, k
        for k in ("gamma", "v", "t", "kappa", "theta0", "gamma_ff", "gamma_fb", "lane_lat", "lane_dev", "path_dev"):
            assert np.max(np.abs(np.asarray(x[k], float) - np.asarray(y[k], float))) < 1e-9, k
    sa = sorted(resa.egos, key=lambda e: e.veh_id)
    sb = sorted(resb.egos, key=lambda e: e.veh_id)
    assert [e.veh_id for e in sa] == [e.veh_id for e in sb]
    for p, q in zip(sa, sb):
        assert p.end_reason == q.end_reason and p.completed == q.completed
        for f in ("rms_e", "max_abs_e", "max_abs_dtheta", "max_a_lat", "max_gamma_rate", "distance", "end_time"):
            assert getattr(p, f) == pytest.approx(getattr(q, f), abs=1e-9), f


@pytest.mark.parametrize("longitudinal", ["constant", "follow"])
def test_vectorised_loop_equals_per_ego_reference(tmp_path, longitudinal):
    net = bundled_networks_dir() / "paper" / "varying.net.xml"
    veh = []
    types = ["ego_car", "ego_b", "ego_pp", "ego_car", "ego_b", "ego_car"]
    for i, t in enumerate(types):
        veh.append(f'<vehicle id="ego{i}" type="{t}" depart="{0.5 * i}" departLane="{i % 4}" departPos="{5 * (i // 4)}" '
                   f'departSpeed="15"><route edges="curve1 curve2 straight"/></vehicle>')
    routes = tmp_path / "r.rou.xml"
    routes.write_text(f"<routes>\n{EGO_TYPE}\n" + "\n".join(veh) + "\n</routes>\n")
    args = ["-n", str(net), "-r", str(routes), "--step-length", "0.1", "--no-step-log", "true",
            "--no-warnings", "true", "--end", "40"]
    sel = EgoSelector(types=frozenset({"ego_car", "ego_b", "ego_pp"}))
    opts = (LoopOptions(longitudinal="constant", speed=15.0, initial_e=-1.0, end=40.0) if longitudinal == "constant"
            else LoopOptions(longitudinal="follow", end=40.0))
    a = _run(args, net, sel, opts, True, 400)
    b = _run(args, net, sel, opts, False, 400)
    _compare(a, b)


def test_vectorised_loop_equals_reference_urban_with_arrivals():
    files = ScenarioFiles.from_config(bundled_config("urban"))
    args = list(files.sumo_args) + ["--step-length", "0.1", "--no-step-log", "true", "--no-warnings", "true"]
    sel = EgoSelector(ids=frozenset({"ego"}), types=frozenset({"car"}), use_params=True)
    # (the reference has no lane changes: the route plan's change on c11_c12, which SUMO's model
    # starts early at 51.3 s, is made as planned, tests/test_lane_changes.py covers it)
    opts = LoopOptions(longitudinal="follow", end=120.0, lane_change_cooperate=False)
    a = _run(args, files.net_file, sel, opts, True, 1200)
    b = _run(args, files.net_file, sel, opts, False, 1200)
    _compare(a, b)
    assert any(e.end_reason == "arrived" for e in a[1].egos)
