"""Issue 11: the yellow-light decision of SUMO's driver, kept for an ego (sumo/driver.py).

SUMO's driver stops at a yellow light when it can before the line at its vType's decel
(``MSVehicle::processLinkApproaches``: distance > brakeGap(speed, decel)) and goes on
otherwise. For a moveToXY-driven copy that test flips with the copy's position and speed
jitter (the copy lead's changes), and a driver that started to stop goes on in mid-stop and
meets red at the line (Hamburg: emergency stops at 10 m/s^2, the copy into the junction).
:meth:`SumoDriver.light_speed` takes SUMO's test once, at the first yellow, and keeps it:
"stop" bounds the ego's speed by SUMO's own stop speed for the line, "go" holds the curve
cap (:meth:`SumoDriver.holds_speed`). Here with SUMO in the loop on the yellow_turn scenario
(a light before a sharp right turn), the light switched by TraCI where the test needs it.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.driver import SumoDriver, brake_gap
from sumo_pf.sumo.safety import read_safety, safety_args
from sumo_pf.sumo.scenario import ScenarioFiles

ROOT = Path(__file__).resolve().parents[1] / "networks" / "scenarios"
DT = 0.1
TLS, YELLOW, RED = "C", 1, 2  # yellow_turn's light; phases 'yyrr' / 'rrGG' for the south arm


def _sim():
    files = ScenarioFiles.from_files(ROOT / "yellow_turn" / "net.net.xml", [ROOT / "yellow_turn" / "routes.rou.xml"])
    return open_backend("libsumo", list(files.sumo_args) + ["--step-length", str(DT), "--no-step-log", "true"])


def _until(sim, vid, ok):
    """Step until ego ``vid``'s next light is at a distance [m] for which ok(dist, speed)."""
    for _ in range(600):
        sim.step()
        tls = sim.get_next_tls(vid) if vid in sim.vehicle_ids() else []
        if tls and ok(tls[0][2], sim.get_speed(vid)):
            return tls[0][2]
    raise AssertionError("the ego never reached the wanted distance to the light")


def _read(driver, sim, vid, v):
    return driver.light_speed(vid, v, sim.get_lane_id(vid), sim.get_lane_position(vid))


def test_brake_gap_is_sumos():
    """SUMO's Euler brake gap: the steps v, v - b dt, ... while the reduction fits."""
    assert brake_gap(0.0, 4.5, 0.1) == 0.0
    assert brake_gap(0.45, 4.5, 0.1) == pytest.approx(0.0)  # one step to 0: no distance left over
    assert brake_gap(0.9, 4.5, 0.1) == pytest.approx(0.1 * (2 * 0.9 - 0.45 * 3))
    v = 20.0  # close to v^2/(2b) - v dt/2 for many steps
    assert brake_gap(v, 4.5, 0.1) == pytest.approx(v * v / 9.0 - v * 0.05, abs=0.05)


def test_stop_decision_is_kept():
    """Yellow 60 m ahead at 20.9 m/s (brake gap 47 m): SUMO's test says stop; the decision is
    kept when a later reading of the speed would flip the test to go: the bound is SUMO's
    stop speed for the line."""
    import libsumo

    with _sim() as sim:
        vid = "ego0"
        _until(sim, vid, lambda d, v: 55.0 < d < 65.0 and d > brake_gap(v, 4.5, DT) + 5.0)
        driver = SumoDriver(sim)
        driver.prepare(vid)
        libsumo.trafficlight.setPhase(TLS, YELLOW)
        sim.step()
        v = sim.get_speed(vid)
        _read(driver, sim, vid, v)
        assert not driver.holds_speed(vid)
        for _ in range(5):
            sim.step()
        dist = sim.get_next_tls(vid)[0][2]
        v_flip = 25.0  # brake gap above the distance left: SUMO's test alone would now say go
        assert brake_gap(v_flip, 4.5, DT) > dist
        got = _read(driver, sim, vid, v_flip)
        assert math.isfinite(got)
        assert got == pytest.approx(sim.get_stop_speed(vid, v_flip, dist - driver.STOP_MARGIN), abs=1e-9)
        assert not driver.holds_speed(vid)


def test_go_decision_holds_the_cap_until_the_line():
    """Yellow where SUMO's driver (braking for the turn) can no longer stop at decel: it goes on;
    no stop bound, the cap is held
    (holds_speed) until the copy has passed the line, then released."""
    import libsumo

    with _sim() as sim:
        vid = "ego0"
        _until(sim, vid, lambda d, v: d < brake_gap(v, 4.5, DT) - 4.0)
        driver = SumoDriver(sim)
        driver.prepare(vid)
        libsumo.trafficlight.setPhase(TLS, YELLOW)
        sim.step()
        assert math.isinf(_read(driver, sim, vid, sim.get_speed(vid)))
        assert driver.holds_speed(vid)
        for _ in range(100):
            if sim.get_lane_id(vid).startswith(":"):
                break
            sim.step()
            _read(driver, sim, vid, sim.get_speed(vid))
            if not sim.get_lane_id(vid).startswith(":"):
                assert driver.holds_speed(vid)
        _read(driver, sim, vid, sim.get_speed(vid))
        assert not driver.holds_speed(vid)


def test_light_read_where_sumo_lists_none():
    """A copy whose SUMO route was cut short on this edge (a free moveToXY match does that):
    getNextTLS lists no light, SUMO's driver sees the red only at the line. The light is read
    from the lane's links on the route as admitted: SUMO's stop speed for the line."""
    import libsumo

    with _sim() as sim:
        vid = "ego0"
        _until(sim, vid, lambda d, v: 90.0 < d < 100.0)
        driver = SumoDriver(sim)
        driver.prepare(vid)
        libsumo.trafficlight.setPhase(TLS, RED)
        sim.set_route(vid, [sim.get_lane_id(vid).rsplit("_", 1)[0]])
        for _ in range(200):
            sim.step()
            lane, pos = sim.get_lane_id(vid), sim.get_lane_position(vid)
            dist = sim.lane_length(lane) - pos
            if dist < brake_gap(sim.get_speed(vid), 4.5, DT) + 2.0:
                break
        assert sim.get_next_tls(vid) == []
        v = sim.get_speed(vid)
        got = driver.light_speed(vid, v, lane, pos)
        assert math.isfinite(got)
        assert got == pytest.approx(sim.get_stop_speed(vid, v, dist - driver.STOP_MARGIN), abs=1e-9)


def test_yellow_turn_with_egos_is_lawful():
    """The yellow_turn scenario (40 egos, one every 6.3 s, meeting the light at every phase of
    its cycle, speed factor 1.25, the curve cap braking them for the 5.6 m turn behind the
    line): no ego enters the junction on red, none is stopped by SUMO at the line (emergency
    stop), no more emergency brakings than SUMO's own drivers of the same cars, no teleport,
    no collision."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_traffic_rules import red_crossings

    from sumo_pf.sumo.loop import EgoSelector, LoopOptions
    from sumo_pf.sumo.run import RunRequest, run_sumo

    files = ScenarioFiles.from_files(ROOT / "yellow_turn" / "net.net.xml", [ROOT / "yellow_turn" / "routes.rou.xml"])
    egos = sorted(f"ego{i}" for i in range(40))
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        ref_log = tmp / "ref.log"
        args = list(files.sumo_args) + ["--step-length", str(DT), "--no-step-log", "true"] + safety_args(ref_log)
        with open_backend("libsumo", args) as sim:
            while sim.min_expected_number() > 0 and sim.time < 400:
                sim.step()
        ref = read_safety(ref_log)
        log = tmp / "ego.log"
        req = RunRequest(files, EgoSelector(ids=frozenset(egos)), LoopOptions(longitudinal="sumo"), step_length=DT,
                         extra_args=tuple(safety_args(log)), stop_when_egos_done=False)
        res, df = run_sumo(req, keep_rows=True, warn=lambda m: None)
        s = read_safety(log)
    assert all(e.completed for e in res.egos), [(e.veh_id, e.end_reason) for e in res.egos if not e.completed]
    assert red_crossings(df, ROOT / "yellow_turn" / "net.net.xml") == 0
    assert sum(s.of(e).emergency_stops for e in egos) == 0
    assert s.emergency_brakings(set(egos)) <= ref.emergency_brakings(set(egos))
    assert sum(s.of(e).teleports for e in egos) == 0
    assert not s.collisions
