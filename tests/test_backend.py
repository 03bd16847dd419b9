"""Tests of the SUMO seam (real SUMO: libsumo and socket TraCI) and of the conventions."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sumo_pf.sumo import conventions as cv
from sumo_pf.sumo.backend import (
    KEEP_ROUTE,
    MAY_LEAVE_NETWORK,
    SumoBackend,
    SumoConnectionLost,
    SumoError,
    open_backend,
    sumo_binary,
)

# Kia-like geometry: wheelbase 2.57, front overhang 0.9 -> bumper 3.47 m ahead of R; sensor d = 2.0.
REAR_TO_BUMPER = 2.57 + 0.9
SENSOR_D = 2.0

NODES = """<nodes>
  <node id="A" x="0" y="0"/><node id="B" x="300" y="0"/><node id="C" x="400" y="80" type="priority"/>
  <node id="D" x="550" y="120"/><node id="E" x="550" y="40"/>
</nodes>"""
EDGES = """<edges>
  <edge id="AB" from="A" to="B" numLanes="2" speed="30"/>
  <edge id="BC" from="B" to="C" numLanes="2" speed="30" shape="300,0 350,8 385,35 400,80"/>
  <edge id="CD" from="C" to="D" numLanes="1" speed="30"/>
  <edge id="CE" from="C" to="E" numLanes="1" speed="30"/>
</edges>"""
ROUTES = """<routes>
  <vType id="car" length="4.2" minGap="2.5" maxSpeed="50" accel="2.6" decel="4.5" sigma="0"/>
  <route id="main" edges="AB BC CD"/>
  <vehicle id="ego" type="car" route="main" depart="0" departPos="50" departLane="1" departSpeed="10"/>
</routes>"""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """SUMO args of a tiny net (straight 2-lane AB, curved BC, diverge at C) with one vehicle 'ego'."""
    d = tmp_path_factory.mktemp("net")
    (d / "n.nod.xml").write_text(NODES)
    (d / "n.edg.xml").write_text(EDGES)
    (d / "r.rou.xml").write_text(ROUTES)
    netconvert = Path(sumo_binary()).with_name("netconvert")
    subprocess.run(
        [str(netconvert), "-n", str(d / "n.nod.xml"), "-e", str(d / "n.edg.xml"), "-o", str(d / "n.net.xml"),
         "--no-turnarounds", "--no-warnings", "--offset.disable-normalization"],
        check=True, capture_output=True,
    )
    return ["-n", str(d / "n.net.xml"), "-r", str(d / "r.rou.xml"), "--step-length", "0.1",
            "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true"]


# ------------------------------------------------------------------ conventions (no SUMO)
def test_compass_math_round_trip() -> None:
    psi = np.linspace(-math.pi, math.pi, 721, endpoint=False)
    deg = cv.math_rad_to_compass_deg(psi)
    assert np.all((deg >= 0.0) & (deg < 360.0))
    back = cv.compass_deg_to_math_rad(deg)
    assert np.all((back >= -math.pi) & (back < math.pi))
    np.testing.assert_allclose(cv.wrap_pi(back - psi), 0.0, atol=1e-12)
    # fixed points: east = 90 deg compass = 0 rad; north = 0 deg = pi/2; west = 270 deg = -pi
    np.testing.assert_allclose(cv.compass_deg_to_math_rad([90.0, 0.0, 180.0, 270.0, 450.0, -90.0]),
                               [0.0, math.pi / 2, -math.pi / 2, -math.pi, 0.0, -math.pi], atol=1e-12)
    np.testing.assert_allclose(cv.math_rad_to_compass_deg([0.0, math.pi / 2, -math.pi / 2, 3 * math.pi]),
                               [90.0, 0.0, 180.0, 270.0], atol=1e-12)
    assert float(cv.math_rad_to_compass_deg(math.pi / 2 + 1e-17)) < 360.0


def test_bumper_point_round_trip() -> None:
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-1e3, 1e3, (2, 50))
    psi = rng.uniform(-math.pi, math.pi, 50)
    xb, yb = cv.point_to_bumper(x, y, psi, REAR_TO_BUMPER, SENSOR_D)
    np.testing.assert_allclose(np.hypot(xb - x, yb - y), REAR_TO_BUMPER - SENSOR_D)
    x2, y2 = cv.bumper_to_point(xb, yb, psi, REAR_TO_BUMPER, SENSOR_D)
    np.testing.assert_allclose(x2, x, atol=1e-9)
    np.testing.assert_allclose(y2, y, atol=1e-9)
    # rear axle from bumper, heading east
    xr, yr = cv.bumper_to_point(10.0, 5.0, 0.0, REAR_TO_BUMPER, 0.0)
    assert float(xr) == pytest.approx(10.0 - REAR_TO_BUMPER) and float(yr) == pytest.approx(5.0)


# ------------------------------------------------------------------ SUMO in the loop
def _lane_pose(sim: SumoBackend, lane_id: str, s: float) -> tuple[float, float, float]:
    """Point and math heading at distance s along a lane's centre line."""
    pts = sim.lane_shape(lane_id)
    seg = np.diff(pts, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    t = (s - cum[i]) / (cum[i + 1] - cum[i])
    p = pts[i] + t * seg[i]
    return float(p[0]), float(p[1]), float(math.atan2(seg[i, 1], seg[i, 0]))


def _drive(sim: SumoBackend, offset: float = 0.4) -> list[tuple[float, float, float]]:
    """Write sensor-point poses 0.4 m left of the lane centre of AB_1 / BC_1; return what SUMO reports."""
    sim.step()
    assert "ego" in sim.vehicle_ids()
    sim.prepare_ego("ego")
    out = []
    targets = [("AB", 1, 60.0 + 1.0 * k) for k in range(10)] + [("BC", 1, 20.0 + 1.0 * k) for k in range(40)]
    for edge, lane, s in targets:
        xa, ya, psi = _lane_pose(sim, f"{edge}_{lane}", s)
        psi += 0.05  # a heading that differs from the lane's
        xa -= offset * math.sin(psi)
        ya += offset * math.cos(psi)
        xb, yb = cv.point_to_bumper(xa, ya, psi, REAR_TO_BUMPER, SENSOR_D)
        ang = cv.math_rad_to_compass_deg(psi)
        sim.set_speed("ego", 10.0)
        # numpy scalars on purpose: the backend must cast them for libsumo
        sim.move_to_xy("ego", edge, np.int64(lane), xb, np.float32(yb), ang, KEEP_ROUTE | MAY_LEAVE_NETWORK)
        sim.step()
        st = sim.ego_states(["ego"])
        xa2, ya2 = cv.bumper_to_point(st.x, st.y, cv.compass_deg_to_math_rad(st.angle_deg),
                                      REAR_TO_BUMPER, SENSOR_D)
        err = math.hypot(float(xa2[0]) - xa, float(ya2[0]) - ya)
        dang = abs((float(st.angle_deg[0]) - float(ang) + 180.0) % 360.0 - 180.0)
        assert err < 0.01, f"sensor point off by {err:.4f} m at {edge} s={s}"
        assert dang < 0.01, f"angle off by {dang:.4f} deg at {edge} s={s}"
        assert st.speed[0] == pytest.approx(10.0)
        out.append((float(st.x[0]), float(st.y[0]), float(st.angle_deg[0])))
    return out


@pytest.mark.sumo
def test_move_to_xy_pose_read_back_libsumo(scenario: list[str]) -> None:
    with open_backend("libsumo", scenario) as sim:
        assert sim.step_length == pytest.approx(0.1)
        sim.step()
        sim.subscribe_ego("ego")
        before = sim.get_position("ego")
        sim.move_to_xy("ego", "AB", 1, before[0] + 1.0, before[1], 90.0)
        assert sim.get_position("ego") == pytest.approx(before)  # takes effect only at the next step
        sim.step()
        assert sim.get_position("ego") == pytest.approx((before[0] + 1.0, before[1]), abs=1e-6)


@pytest.mark.sumo
def test_libsumo_and_traci_agree(scenario: list[str]) -> None:
    with open_backend("libsumo", scenario) as sim:
        a = _drive(sim)
        assert sim.get_route("ego") == ["AB", "BC", "CD"]
        assert sim.get_route_index("ego") == 1
        assert sim.vtype_length(sim.get_type("ego")) == pytest.approx(4.2)
    with open_backend("traci", scenario, label="test_traci") as sim:
        b = _drive(sim)
    np.testing.assert_allclose(np.array(a), np.array(b), atol=1e-9)


@pytest.mark.sumo
def test_close_twice_and_use_after_close(scenario: list[str]) -> None:
    sim = open_backend("libsumo", scenario)
    sim.step()
    sim.close()
    sim.close()
    assert sim.closed
    with pytest.raises(SumoConnectionLost, match="closed"):
        sim.step()
    tsim = open_backend("traci", scenario, label="test_close")
    tsim.close()
    tsim.close()
    # context manager closes on exceptions, and a new libsumo simulation can start afterwards
    with pytest.raises(ZeroDivisionError):
        with open_backend("libsumo", scenario) as sim2:
            sim2.step()
            sim2.move_to_xy("ego", "", -1, 60.0, -1.6, 90.0)  # pending move at close (libsumo pitfall)
            1 / 0
    assert sim2.closed
    with open_backend("libsumo", scenario) as sim3:
        sim3.step()
        assert sim3.vehicle_ids() == ["ego"]  # the pending move did not poison this simulation


@pytest.mark.sumo
def test_second_libsumo_refused(scenario: list[str]) -> None:
    with open_backend("libsumo", scenario) as sim:
        sim.step()
        t = sim.time
        with pytest.raises(SumoError, match="already running"):
            open_backend("libsumo", scenario)
        sim.step()  # the first one is untouched
        assert sim.time == pytest.approx(t + 0.1)


@pytest.mark.sumo
@pytest.mark.parametrize("kind", ["libsumo", "traci"])
def test_unknown_vehicle_names_id(scenario: list[str], kind: str) -> None:
    with open_backend(kind, scenario, label=f"unknown_{kind}") as sim:  # type: ignore[arg-type]
        sim.step()
        with pytest.raises(SumoError, match="no_such_car"):
            sim.get_speed("no_such_car")
        with pytest.raises(SumoError, match="no_such_car"):
            sim.move_to_xy("no_such_car", "", -1, 0.0, 0.0, 90.0)
        with pytest.raises(SumoError, match="no_such_car"):
            sim.ego_states(["no_such_car"])
        with pytest.raises(SumoError, match="bad_type"):
            sim.vtype_length("bad_type")
        sim.step()  # still usable


@pytest.mark.sumo
@pytest.mark.parametrize("kind", ["libsumo", "traci"])
def test_remove_arrived_is_reported(scenario: list[str], kind: str) -> None:
    with open_backend(kind, scenario, label=f"remove_{kind}") as sim:  # type: ignore[arg-type]
        sim.step()
        sim.remove("ego", "arrived")
        sim.step()
        assert sim.arrived_ids() == ["ego"]
        assert sim.vehicle_ids() == []
        sim.step()
        assert sim.arrived_ids() == []


@pytest.mark.sumo
def test_traci_sumo_killed_raises_connection_lost(scenario: list[str]) -> None:
    sim = open_backend("traci", scenario, label="killed")
    try:
        sim.step()
        proc = sim._conn._process  # the SUMO child process traci started
        proc.kill()
        proc.wait()
        with pytest.raises(SumoConnectionLost):
            for _ in range(3):
                sim.step()
        # every later call names the cause (not just "closed"), whichever call it is
        with pytest.raises(SumoConnectionLost, match="SUMO connection lost during"):
            sim.get_next_tls("ego")
    finally:
        sim.close()
    assert sim.closed
    with open_backend("traci", scenario, label="killed") as again:  # the label was released
        again.step()
