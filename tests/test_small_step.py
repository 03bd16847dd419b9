"""The small-ego step on Python floats equals the vectorised step (issue #13): the same
trajectories, log rows and summaries within 1e-9, with SUMO's driver (copy lead, gentle
cap), a constant speed, arrivals, with and without a log."""

import numpy as np
import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import SMALL_MAX, EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.scenario import ScenarioFiles, bundled_config, bundled_networks_dir

from test_loop_vectorised import _compare

SUMMARY = ("rms_e", "max_abs_e", "max_abs_dtheta", "max_a_lat", "max_gamma_rate", "distance", "end_time",
           "rms_lane_dev", "max_abs_lane_dev", "max_decel", "route_coverage")


def _run(sumo_args, net, selector, opts, small_max, log, steps):
    rows, poses = [], []
    with open_backend("libsumo", sumo_args) as sim:
        loop = StepLoop(sim, load_network(net), selector, opts, sink=rows.append if log else None)
        loop.small_max = small_max
        used = []
        for _ in range(steps):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            used.append(loop._plan is not None)
            st = sim.ego_states(list(loop.egos))  # SUMO's reading of the poses written
            poses.append({vid: ((st.x[i], st.y[i], st.speed[i]), st.angle_deg[i], st.lane_id[i])
                          for i, vid in enumerate(st.ids)})
        res = loop.run()
    return rows, res, poses, used


def _same(a, b, log):
    if log:
        _compare(a[:2], b[:2])
    sa = sorted(a[1].egos, key=lambda e: e.veh_id)
    sb = sorted(b[1].egos, key=lambda e: e.veh_id)
    assert [e.veh_id for e in sa] == [e.veh_id for e in sb] and sa
    for p, q in zip(sa, sb):
        assert p.end_reason == q.end_reason and p.completed == q.completed
        for f in SUMMARY:
            assert getattr(p, f) == pytest.approx(getattr(q, f), abs=1e-9, nan_ok=True), f
    assert len(a[2]) == len(b[2])
    for pa, pb in zip(a[2], b[2]):  # what SUMO made of the written poses
        assert pa.keys() == pb.keys()
        for vid in pa:
            assert np.max(np.abs(np.subtract(pa[vid][0], pb[vid][0]))) < 1e-9
            assert abs((pa[vid][1] - pb[vid][1] + 180.0) % 360.0 - 180.0) < 1e-9
            assert pa[vid][2] == pb[vid][2]


@pytest.mark.parametrize("log", [False, True])
def test_float_step_equals_vectorised_urban_sumo_driver(log):
    files = ScenarioFiles.from_config(bundled_config("urban"))
    args = list(files.sumo_args) + ["--step-length", "0.05", "--no-step-log", "true", "--no-warnings", "true"]
    sel = EgoSelector(ids=frozenset({"ego"}))
    opts = LoopOptions(end=60.0)
    a = _run(args, files.net_file, sel, opts, SMALL_MAX, log, 1200)
    b = _run(args, files.net_file, sel, opts, 0, log, 1200)
    assert any(a[3]) and not any(b[3])  # the float step served a, the vectorised one b
    _same(a, b, log)


@pytest.mark.parametrize("n, longitudinal", [(3, "constant"), (8, "sumo")])
def test_float_step_equals_vectorised_several_egos_arrivals(tmp_path, n, longitudinal):
    """Several egos with arrivals: the float step (every part on floats, the loop's one
    threshold) against the vectorised step (every part on arrays)."""
    net = bundled_networks_dir() / "paper" / "varying.net.xml"
    veh = [f'<vehicle id="ego{i}" depart="{0.5 * i}" departLane="{i % 4}" departSpeed="15">'
           '<route edges="curve1 curve2"/></vehicle>' for i in range(n)]
    routes = tmp_path / "r.rou.xml"
    routes.write_text("<routes>\n" + "\n".join(veh) + "\n</routes>\n")
    args = ["-n", str(net), "-r", str(routes), "--step-length", "0.1", "--no-step-log", "true",
            "--no-warnings", "true", "--end", "90"]
    sel = EgoSelector(ids=frozenset(f"ego{i}" for i in range(n)))
    opts = (LoopOptions(longitudinal="constant", speed=15.0, initial_e=-1.0, end=90.0) if longitudinal == "constant"
            else LoopOptions(initial_e=-0.5, end=90.0))
    a = _run(args, net, sel, opts, SMALL_MAX, True, 900)
    b = _run(args, net, sel, opts, 0, True, 900)
    assert any(a[3]) and not any(b[3])
    assert all(e.end_reason == "arrived" for e in a[1].egos)
    _same(a, b, True)


def test_rebuild_mid_run_keeps_the_state():
    """StepLoop.rebuild (the place a path swap re-enters the step) stores and remakes the
    step's state: a run rebuilt every 40 steps drives as one never rebuilt."""
    files = ScenarioFiles.from_config(bundled_config("urban"))
    args = list(files.sumo_args) + ["--step-length", "0.05", "--no-step-log", "true", "--no-warnings", "true"]
    sel = EgoSelector(ids=frozenset({"ego"}))
    out = []
    for every in (0, 40):
        with open_backend("libsumo", args) as sim:
            loop = StepLoop(sim, load_network(files.net_file), sel, LoopOptions(end=40.0))
            k = 0
            while not loop.finished():
                loop.step()
                k += 1
                if every and k % every == 0:
                    loop.rebuild()
            out.append(loop.run())
    (a,), (b,) = out[0].egos, out[1].egos
    for f in SUMMARY:
        assert getattr(a, f) == pytest.approx(getattr(b, f), abs=1e-12, nan_ok=True), f
    assert a.distance > 100.0
