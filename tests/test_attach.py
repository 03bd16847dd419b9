"""sumo_pf.attach on the user's own simulation (issue #14): a plain TraCI / libsumo script
drives the ego exactly as `sumo-pf run` does; custom controllers; detach hands back."""

import subprocess
import sys
from pathlib import Path as FsPath

import numpy as np
import pandas as pd
import pytest

import sumo_pf
from sumo_pf.sumo.run import RunRequest, run_sumo
from sumo_pf.core.controllers import OffsetController, Steering as SteeringCommand
from sumo_pf.core.params import Vehicle
from sumo_pf.sumo.egos import EgoConfig, EgoSelector
from sumo_pf.sumo.loop import LoopOptions
from sumo_pf.sumo.scenario import ScenarioFiles, bundled_config

pytestmark = pytest.mark.sumo

ROOT = FsPath(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "attach_traci.py"
ANGLES = ("psi", "theta")


def _same(a: pd.DataFrame, b: pd.DataFrame) -> float:
    """Largest difference over the float columns (angles modulo 2 pi); same rows, ids, lanes."""
    assert list(a.columns) == list(b.columns) == list(sumo_pf.SUMO_COLUMNS)
    assert len(a) == len(b) > 100
    assert (a.veh_id.to_numpy() == b.veh_id.to_numpy()).all()
    assert (a.lane_id.to_numpy() == b.lane_id.to_numpy()).all()
    worst = 0.0
    for c in a.columns:
        if a[c].dtype.kind == "f":
            d = a[c].to_numpy() - b[c].to_numpy()
            if c in ANGLES:
                d = (d + np.pi) % (2 * np.pi) - np.pi
            worst = max(worst, float(np.abs(d).max()))
    return worst


def _run_log(cfg, end=None, d=1.5, kind="libsumo"):
    files = ScenarioFiles.from_config(cfg)
    sel = EgoSelector(ids=frozenset({"ego"}), base=EgoConfig(controller="offset"),
                      overrides={"d": d, "controller": "offset"})
    req = RunRequest(files, sel, LoopOptions(end=end), backend=kind, label=f"run_{kind}",
                     stop_when_egos_done=end is None)
    res, frame = run_sumo(req, keep_rows=True)
    return res, frame


@pytest.mark.parametrize("kind", ["traci", "libsumo"])
def test_a_plain_traci_script_drives_the_ego_like_sumo_pf_run(tmp_path, kind):
    """The README snippet as a script (examples/attach_traci.py), the bundled urban map
    (traffic lights, turns, background traffic), 60 s: the same log as `run` to 1e-9."""
    out = tmp_path / "log.parquet"
    cmd = [sys.executable, str(EXAMPLE), "--end", "60", "--out", str(out)] + (["--libsumo"] if kind == "libsumo" else [])
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "ego: rms|e|" in done.stdout
    script = pd.read_parquet(out)
    _, frame = _run_log(bundled_config("urban"), end=60.0, kind=kind)
    assert _same(script, frame) < 1e-9
    assert script.t.max() > 55.0 and script.lane_id.str.startswith(":").any()


class HoldLane:
    """A user's own controller (not a sumo_pf class): the paper's law with the feedback
    halved, counting its calls; satisfies the Controller protocol by plain attributes."""

    name = "hold-lane"
    uses_path = False

    def __init__(self):
        self.calls = 0
        self.inner = OffsetController()

    def steer(self, obs, vehicle):
        self.calls += 1
        st = self.inner.steer(obs, vehicle)
        gamma = np.clip(st.gamma_ff + 0.5 * st.gamma_fb, -vehicle.gamma_max, vehicle.gamma_max)
        return SteeringCommand(gamma, st.gamma_ff, 0.5 * st.gamma_fb, st.theta0)


def test_custom_controller_object_drives_an_ego_and_detach_hands_it_back():
    import libsumo

    cfg = bundled_config("paper/circle")
    libsumo.start(["sumo", "-c", str(cfg), "--no-step-log", "true"])
    try:
        ctrl = HoldLane()
        steering = sumo_pf.attach(libsumo, egos=["ego"], controller=ctrl, d=1.0, initial_e=-2.0,
                                  longitudinal="constant", speed=20.0)
        for _ in range(400):  # 20 s
            libsumo.simulationStep()
        log = steering.to_pandas()
        assert ctrl.calls == len(log) > 300
        assert set(log.veh_id) == {"ego"}
        # it steers the ego onto the path from e0 = -2 m (right of it): |e| falls, e stays <= 0 early
        e = log.e.to_numpy()
        assert e[0] == pytest.approx(-2.0, abs=1e-6) and abs(e[-1]) < 0.1
        # the log is the controller's: gamma_fb is half the paper law's feedback
        assert np.allclose(log.gamma, np.clip(log.gamma_ff + log.gamma_fb, -Vehicle().gamma_max, Vehicle().gamma_max))
        res = steering.detach()
        (s,) = res.egos
        assert s.controller == "hold-lane" and s.end_reason == "detached" and not s.completed
        assert libsumo.vehicle.getSpeedMode("ego") == 31 and libsumo.vehicle.getLaneChangeMode("ego") == 1621
        n = ctrl.calls
        for _ in range(20):  # handed back: SUMO drives, the controller is not called any more
            libsumo.simulationStep()
        assert ctrl.calls == n and "ego" in libsumo.vehicle.getIDList()
        assert libsumo.vehicle.getSpeed("ego") > 0
    finally:
        libsumo.close()


def test_attach_to_a_labelled_connection_without_listener_fallback(tmp_path):
    """A labelled traci.Connection, listen=False: control() after each step gives the
    same log as the listener (with the sumo-gui overlay drawn over TraCI; the roundabout, 30 s)."""
    import traci

    cfg = bundled_config("roundabout")
    logs = []
    for listen in (True, False):
        label = f"user_{listen}"
        traci.start(["sumo", "-c", str(cfg), "--no-step-log", "true", "--end", "30"], label=label)
        conn = traci.getConnection(label)
        try:
            # the listener run also draws the overlay: it must not change the trajectory
            steering = sumo_pf.attach(conn, egos=["ego"], listen=listen, overlay=listen)
            while conn.simulation.getTime() < 29.0 - 1e-9:
                conn.simulationStep()
                if not listen:
                    steering.control()
                elif steering.egos:
                    assert "sumo_pf.path.ego" in conn.polygon.getIDList()
            logs.append(steering.to_pandas())
            steering.detach()
        finally:
            conn.close()
    assert _same(*logs) == 0.0


def test_attach_needs_a_running_simulation():
    import traci

    from sumo_pf.sumo.backend import SumoConnectionLost, SumoError

    with pytest.raises(SumoConnectionLost, match="traci.start"):
        sumo_pf.attach(traci, egos=["ego"])
    with pytest.raises(SumoError, match="pass the traci module"):
        sumo_pf.attach(object(), egos=["ego"])


def test_overlay_draws_the_path_and_moves_a_and_d():
    """overlay=True: the ego's reference path as a polyline on the path, A and D as POIs
    that move every step: A at the logged sensor point, D on the path at the logged s."""
    import libsumo

    cfg = bundled_config("paper/circle")
    libsumo.start(["sumo", "-c", str(cfg), "--no-step-log", "true"])
    try:
        steering = sumo_pf.attach(libsumo, egos=["ego"], overlay=True, initial_e=-1.0,
                                  longitudinal="constant", speed=20.0)
        sim = steering.sim
        assert not steering.egos  # it departs with the first step
        libsumo.simulationStep()
        assert "sumo_pf.path.ego" in sim.polygon_ids()
        assert {"sumo_pf.A.ego", "sumo_pf.D.ego"} <= set(sim.poi_ids())
        lp = steering.egos["ego"].lane_path
        shape = sim.polygon_shape("sumo_pf.path.ego")
        assert 10 < len(shape) <= 250
        # every vertex lies on the path (the circle of radius 200 m of the paper)
        proj = lp.path.project(shape[:, 0], shape[:, 1])
        assert np.abs(proj.e).max() < 1e-3
        seen_a = []
        for _ in range(30):
            libsumo.simulationStep()
            seen_a.append(sim.poi_position("sumo_pf.A.ego"))
        log = steering.to_pandas()
        last = log.iloc[-1]
        assert sim.poi_position("sumo_pf.A.ego") == pytest.approx((last.x, last.y), abs=1e-6)
        d = lp.path.evaluate(np.array([last.s]))
        assert sim.poi_position("sumo_pf.D.ego") == pytest.approx((d.x[0], d.y[0]), abs=1e-3)
        step = np.hypot(*np.diff(np.array(seen_a), axis=0).T)
        assert np.allclose(step, 20.0 * 0.05, rtol=0.05)  # A moves with the ego, every step
        steering.detach()
        assert "sumo_pf.path.ego" not in sim.polygon_ids() and "sumo_pf.A.ego" not in sim.poi_ids()
        libsumo.simulationStep()  # let the last moveToXY apply before closing libsumo (see detach)
    finally:
        libsumo.close()


def _example(name, *args, env=None, timeout=600):
    return subprocess.run([sys.executable, str(ROOT / "examples" / name), *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.mark.parametrize("backend", [[], ["--libsumo"]])
def test_example_custom_controller_brings_the_ego_onto_its_path(backend):
    done = _example("custom_controller.py", "--seconds", "30", *backend)
    assert done.returncode == 0, done.stderr
    import re

    m = re.search(r"e: (\S+) m at t=\S+ s -> (\S+) m at t=", done.stdout)
    e0, e1 = float(m.group(1)), float(m.group(2))
    assert e0 == pytest.approx(-2.0, abs=1e-3) and abs(e1) < 0.05 and "proportional" in done.stdout


@pytest.mark.skipif(__import__("shutil").which("Xvfb") is None, reason="needs Xvfb (apt-get install xvfb)")
def test_example_gui_overlay_under_xvfb():
    import os
    import time

    num = 150 + os.getpid() % 50
    xvfb = subprocess.Popen(["Xvfb", f":{num}", "-screen", "0", "1280x1024x24"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not os.path.exists(f"/tmp/.X11-unix/X{num}"):  # the display is up when its socket exists
            assert xvfb.poll() is None and time.monotonic() - t0 < 60.0, "Xvfb did not start"
            time.sleep(0.05)
        done = _example("gui_overlay.py", "--seconds", "40", env={**os.environ, "DISPLAY": f":{num}"})
        assert done.returncode == 0, done.stderr
        assert "overlay: up to 2 POIs" in done.stdout  # A and D of the one ego, drawn while it drove
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


_TWO_LIBSUMO_RUNS = """
import sys, warnings
warnings.simplefilter("ignore")
import libsumo
import sumo_pf
from sumo_pf.sumo.scenario import bundled_config

args = ["sumo", "-c", str(bundled_config("paper/circle")), "--no-step-log", "true", "--no-warnings", "true"]
libsumo.start(args)
steering = sumo_pf.attach(libsumo, egos=["ego"])
for _ in range(40):
    libsumo.simulationStep()
steering.detach(flush=sys.argv[1] == "flush")
libsumo.close()  # no step of the script's own after detach
libsumo.start(args)
for _ in range(40):
    libsumo.simulationStep()
print("ego" in libsumo.vehicle.getIDList())
libsumo.close()
"""


@pytest.mark.parametrize("flush", [True, False])
def test_detach_flush_lets_libsumo_close_at_once(flush):
    """Two libsumo simulations in one process (a subprocess of its own): with
    ``detach(flush=True)`` and ``close()`` right after, the next simulation's ego (same id)
    is inserted. Without the flush libsumo keeps a pointer to the closed simulation's ego
    (see Steering.detach): the next simulation then crashes (segmentation fault, most runs
    on SUMO 1.28) or never inserts its ego, which is what the flush is for."""
    cmd = [sys.executable, "-c", _TWO_LIBSUMO_RUNS, "flush" if flush else "plain"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    last = (out.stdout.strip().splitlines() or [""])[-1]
    if flush:
        assert out.returncode == 0 and last == "True", out.stderr[-2000:]
    else:
        assert out.returncode != 0 or last == "False"
