"""Behaviours that had no test (issue 15 item 2): the laws against their formulas, the curve-speed
cap, the log's chunking, lane-change geometry, and in SUMO: red lights, parameter precedence,
collision and teleport end reasons."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from sumo_pf.core.controllers import Observation, PurePursuitController, StanleyController
from sumo_pf.core.params import Vehicle
from sumo_pf.core.path import Path
from sumo_pf.log import LogWriter

VEH = Vehicle()


def _obs_on_straight(x, y, psi, v, path):
    pr = path.project(np.array([x]), np.array([y]), s_guess=np.array([x]))
    return Observation(x=np.array([x]), y=np.array([y]), psi=np.array([psi]), v=np.array([v]), s=pr.s,
                       e=pr.e, theta=np.array([psi]) - pr.psi, kappa=pr.kappa, path=path)


# ------------------------------------------------------------------ the geometric laws
@pytest.mark.parametrize("y, psi, v", [(1.0, 0.1, 10.0), (-2.5, -0.05, 20.0), (0.4, 0.2, 2.0)])
def test_pure_pursuit_is_the_arc_through_the_goal(y, psi, v):
    """On the x axis: R = A - d (cos psi, sin psi); the goal G = (x_R + sqrt(L_d^2 - y_R^2), 0) is
    L_d = clip(0.8 s * v, 4, 40) m from R; gamma = atan(2 l sin(alpha) / L_d), alpha = angle(G - R) - psi."""
    path = Path.straight(300.0, x0=-50.0)
    ctrl = PurePursuitController()
    st = ctrl.steer(_obs_on_straight(20.0, y, psi, v, path), VEH)
    ld = min(max(0.8 * v, 4.0), 40.0)
    xr, yr = 20.0 - VEH.d * math.cos(psi), y - VEH.d * math.sin(psi)
    gx = xr + math.sqrt(ld**2 - yr**2)
    alpha = math.atan2(-yr, gx - xr) - psi
    expect = math.atan(2 * VEH.l * math.sin(alpha) / ld)
    assert float(st.gamma[0]) == pytest.approx(expect, abs=1e-9)
    assert float(st.gamma_ff[0]) == 0.0 and float(st.gamma_fb[0]) == pytest.approx(expect, abs=1e-9)


@pytest.mark.parametrize("y, psi, v", [(1.0, 0.1, 10.0), (-0.5, -0.05, 20.0), (0.3, 0.02, 1.0)])
def test_stanley_cancels_the_front_axle_heading_and_steers_back(y, psi, v):
    """On the x axis: F = A + (l - d)(cos psi, sin psi), e_F = y_F (left positive), theta_F = psi;
    gamma = -theta_F - atan(k e_F / (k_soft + v)) with k = 1 1/s, k_soft = 1 m/s."""
    path = Path.straight(300.0, x0=-50.0)
    st = StanleyController().steer(_obs_on_straight(20.0, y, psi, v, path), VEH)
    yf = y + (VEH.l - VEH.d) * math.sin(psi)
    expect = -psi - math.atan(1.0 * yf / (1.0 + v))
    assert abs(expect) < VEH.gamma_max  # not clipped
    assert float(st.gamma[0]) == pytest.approx(expect, abs=1e-9)


# ------------------------------------------------------------------ curve speed cap
def test_speed_envelope_is_the_curve_cap_with_its_braking_preview():
    """200 m straight, then a 50 m circle: on the circle v = sqrt(a_lat/|kappa|); before it
    v^2 = cap^2 + 2 b (s_c - s) (braking at b reaches the cap at the curve), at most v_max."""
    from sumo_pf.sumo.loop import speed_envelope

    R, s_c, a_lat, b = 50.0, 200.0, 4.0, 3.0
    path = Path.from_curvature(lambda s: np.where(np.asarray(s) < s_c, 0.0, 1.0 / R), 320.0)
    env = speed_envelope(path, a_lat, b)
    s = path.s
    cap = math.sqrt(a_lat * R)
    on = s >= s_c + 1.0
    np.testing.assert_allclose(env[on], cap, rtol=1e-9)
    before = s <= s_c - 1.0
    np.testing.assert_allclose(env[before], np.minimum(np.sqrt(cap**2 + 2 * b * (s_c - s[before])), 70.0),
                               rtol=1e-6)
    assert np.all(np.diff(env[before]) <= 1e-12)  # slowing down towards the curve
    # no cap: only v_max; lane limits cap too, with the same preview
    np.testing.assert_allclose(speed_envelope(path, None, b), 70.0)
    lim = np.where(s < 100.0, 30.0, 10.0)
    env_l = speed_envelope(path, None, b, lim)
    np.testing.assert_allclose(env_l[s >= 100.0], 10.0)
    pre = s < 99.0
    np.testing.assert_allclose(env_l[pre], np.minimum(30.0, np.sqrt(100.0 + 2 * b * (100.0 - s[pre]))), rtol=1e-6)


# ------------------------------------------------------------------ the log
def _row(i, n=1):
    return {"t": float(i), "veh_id": np.array([f"v{k}" for k in range(n)]), **{
        c: np.full(n, float(i)) for c in ("x", "y", "psi", "s", "e", "theta", "theta0", "kappa", "gamma",
                                          "gamma_ff", "gamma_fb", "v")}}


def test_parquet_log_is_written_in_row_groups_of_chunk_rows(tmp_path):
    f = tmp_path / "log.parquet"
    with LogWriter(f, metadata={"k": "v"}, chunk_rows=10) as w:
        for i in range(25):
            w.append(_row(i))
        assert w.rows_written == 20  # two chunks out while the run goes on
    meta = pq.ParquetFile(f).metadata
    assert [meta.row_group(i).num_rows for i in range(meta.num_row_groups)] == [10, 10, 5]
    df = pd.read_parquet(f)
    assert df.t.tolist() == [float(i) for i in range(25)] and w.rows_written == 25
    assert pq.read_schema(f).metadata[b"k"] == b"v"


def test_csv_log_is_readable_during_the_run(tmp_path):
    f = tmp_path / "log.csv"
    w = LogWriter(f, chunk_rows=6)
    assert list(pd.read_csv(f).columns)[:3] == ["t", "veh_id", "x"] and len(pd.read_csv(f)) == 0
    for i in range(7):
        w.append(_row(i, n=2))  # 2 rows per step: a chunk after 3 steps (6 rows)
    assert len(pd.read_csv(f)) == 12  # 2 chunks on disk, the 7th step still buffered
    w.close()
    df = pd.read_csv(f)
    assert len(df) == 14 and df.veh_id.tolist()[:2] == ["v0", "v1"]


# ------------------------------------------------------------------ lane-change blend
def test_lane_change_is_a_quintic_blend_ending_before_the_edge_end():
    """Two parallel lanes 3.2 m apart on a 200 m edge: the blended path leaves lane a at
    s = L - margin - length and is on lane b at L - margin, following 10u^3 - 15u^4 + 6u^5."""
    from sumo_pf.sumo.network import load_network
    from sumo_pf.sumo.scenario import bundled_networks_dir

    net = load_network(bundled_networks_dir() / "paper" / "straight.net.xml")
    assert (net.lane_change_length, net.lane_change_margin) == (60.0, 5.0)  # the documented defaults
    a = np.array([[0.0, 0.0], [200.0, 0.0]])
    b = np.array([[0.0, 3.2], [200.0, 3.2]])
    pts, [(mid, s_mid)], [(p_start, s_start, p_end, s_end)] = net._blend([a, b], [None])
    u = np.clip((pts[:, 0] - 135.0) / 60.0, 0.0, 1.0)
    np.testing.assert_allclose(pts[:, 1], 3.2 * u**3 * (10 - 15 * u + 6 * u**2), atol=1e-9)
    assert s_mid == pytest.approx(165.0) and mid == pytest.approx([165.0, 1.6])
    assert (s_start, s_end) == pytest.approx((135.0, 195.0))  # the blend's own ends, on a and on b
    assert p_start == pytest.approx([135.0, 0.0]) and p_end == pytest.approx([195.0, 3.2])
    # C2: the blend's lateral slope and curvature are zero where it starts and ends
    y = pts[:, 1]
    assert np.all(y[pts[:, 0] <= 135.0] == 0.0) and np.allclose(y[pts[:, 0] >= 195.0], 3.2)


# ------------------------------------------------------------------ SUMO in the loop
STRAIGHT_TYPES = """<vType id="ego_car" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" speedDev="0"/>
<vType id="slow" vClass="passenger" length="4.5" minGap="2" maxSpeed="5" speedDev="0"/>"""


def _straight_run(tmp_path, body, *extra, end="40"):
    from sumo_pf.app.cli import main
    from sumo_pf.sumo.scenario import bundled_networks_dir

    routes = tmp_path / "r.rou.xml"
    routes.write_text(f"<routes>\n{STRAIGHT_TYPES}\n{body}\n</routes>\n")
    out = tmp_path / "log.csv"
    code = main(["run", "--net", str(bundled_networks_dir() / "paper" / "straight.net.xml"), "--routes", str(routes),
                 "--step-length", "0.1", "--end", end, "--out", str(out), *extra])
    return code, pd.read_csv(out)


@pytest.mark.sumo
def test_parameters_vtype_then_vehicle_then_command_line(tmp_path, capsys):
    """d from the vType, overridden per vehicle, both overridden by --d. Seen in the log: on the
    start (e0 = 0, theta = 0) ... the desired yaw error is only non-zero on curves, so d is read off
    the sensor point's position relative to SUMO's front bumper: A is l + overhang - d behind it."""
    body = """<vType id="gps" vClass="passenger" length="4.2" minGap="2" maxSpeed="30" speedDev="0">
  <param key="sumo_pf.controller" value="offset"/><param key="sumo_pf.d" value="1.0"/></vType>
<vehicle id="a" type="gps" depart="0" departLane="3" departPos="20" departSpeed="10"><route edges="path"/>
  <param key="sumo_pf.d" value="1.5"/></vehicle>
<vehicle id="b" type="gps" depart="0" departLane="1" departPos="20" departSpeed="10"><route edges="path"/></vehicle>"""
    ds = {}
    for extra in ((), ("--d", "0.5")):
        code, df = _straight_run(tmp_path, body, *extra, end="5")
        assert code == 0
        first = df.groupby("veh_id").first()
        # the ego departs with its front bumper at departPos 20 m: A = 20 - (l + overhang - d)
        ds[extra] = {v: float(first.loc[v, "x"] - 20.0 + VEH.l + VEH.front_overhang) for v in ("a", "b")}
    assert ds[()] == pytest.approx({"a": 1.5, "b": 1.0}, abs=0.02)
    assert ds[("--d", "0.5")] == pytest.approx({"a": 0.5, "b": 0.5}, abs=0.02)


@pytest.mark.sumo
def test_ego_stuck_behind_a_stopped_car_is_handed_back_and_teleported(tmp_path, capsys):
    # SUMO's car following stops the ego behind a car parked in its lane; after --time-to-teleport
    # 5 s of waiting its run ends as stuck (sumo.watchdog) and SUMO teleports the vehicle in that
    # step, as it does its own car there (measured: 'waited too long (blocked)' at 17.30 s both)
    body = """<vehicle id="blocker" type="slow" depart="0" departLane="0" departPos="100" departSpeed="0">
  <route edges="path"/><stop lane="path_0" endPos="105" duration="1000"/></vehicle>
<vehicle id="ego" type="ego_car" depart="0" departLane="0" departPos="0" departSpeed="10"><route edges="path"/></vehicle>"""
    code, df = _straight_run(tmp_path, body, "--ego", "ego", "--lane-change", "none", "--", "--time-to-teleport", "5",
                             end="60")  # (with SUMO's lane changes it would pass the blocker on lane 1)
    text = capsys.readouterr()
    assert code == 0
    row = [ln for ln in text.out.splitlines() if ln.split()[:1] == ["ego"] and "controller" not in ln][0]
    assert row.endswith("no (stuck)"), row
    assert "ego ego stuck: " in text.err and "on lane 'path_0'" in text.err
    assert "Teleporting vehicle 'ego'; waited too long (blocked), lane='path_0', time=17.30" in text.out
    stand = df[df.v < 0.1]
    # handed back a step after the last row (no pose written for that step), 5 s - 0.2 s after its
    # first standing row: it stands from the step before that row, its copy a step before it
    assert len(stand) and stand.t.min() == pytest.approx(df.t.max() + 0.1 - 5.0 + 0.2, abs=1e-6)
    # it stood behind the blocker: front bumper at most its rear (105 - 4.5 m) minus the 2 m gap
    assert (stand.x + VEH.l + VEH.front_overhang - VEH.d).max() <= 105.0 - 4.5 + 0.1


def _tls_net(tmp_path):
    """A 400 m single-lane road with a traffic light at x = 200 m: red for 40 s, then green."""
    import sumo

    from sumo_pf.sumo.backend import sumo_binary

    (tmp_path / "n.nod.xml").write_text("""<nodes><node id="A" x="0" y="0"/>
<node id="J" x="200" y="0" type="traffic_light"/><node id="B" x="400" y="0"/></nodes>""")
    (tmp_path / "n.edg.xml").write_text("""<edges><edge id="a" from="A" to="J" numLanes="1" speed="13.9"/>
<edge id="b" from="J" to="B" numLanes="1" speed="13.9"/></edges>""")
    netconvert = str(__import__("pathlib").Path(sumo.SUMO_HOME) / "bin" / "netconvert")
    net = tmp_path / "n.net.xml"
    subprocess.run([netconvert, "-n", str(tmp_path / "n.nod.xml"), "-e", str(tmp_path / "n.edg.xml"),
                    "-o", str(net), "--no-turnarounds", "true"], check=True, capture_output=True)
    assert sumo_binary()  # the tests run with the eclipse-sumo wheel
    (tmp_path / "tls.add.xml").write_text("""<additional><tlLogic id="J" type="static" programID="red40" offset="0">
<phase duration="40" state="r"/><phase duration="100" state="G"/></tlLogic></additional>""")
    (tmp_path / "r.rou.xml").write_text("""<routes><vType id="ego_car" vClass="passenger" length="4.2" minGap="2"
 maxSpeed="30" speedDev="0" decel="4.5"><param key="sumo_pf.controller" value="offset"/></vType>
<vehicle id="ego" type="ego_car" depart="0" departPos="0" departSpeed="10"><route edges="a b"/></vehicle></routes>""")
    return net


@pytest.mark.sumo
def test_ego_stops_at_a_red_light_and_goes_on_green(tmp_path, capsys):
    from sumo_pf.app.cli import main

    net = _tls_net(tmp_path)
    out = tmp_path / "log.csv"
    assert main(["run", "--net", str(net), "--routes", str(tmp_path / "r.rou.xml"), "--step-length", "0.1",
                 "--out", str(out), "--", "-a", str(tmp_path / "tls.add.xml")]) == 0
    row = [ln for ln in capsys.readouterr().out.splitlines() if ln.split()[:1] == ["ego"] and "controller" not in ln][0]
    assert row.endswith("yes")  # reached the end of b
    df = pd.read_csv(out)
    red = df[(df.t > 30) & (df.t < 39.5)]
    # standing during red, the front bumper (l + overhang - d ahead of A) before the stop line
    assert red.v.max() < 0.05
    bumper = red.x + VEH.l + VEH.front_overhang - VEH.d
    import sumolib

    stop_line = float(sumolib.net.readNet(str(net)).getLane("a_0").getShape()[-1][0])  # lane end at J
    assert bumper.max() <= stop_line + 1e-6 and bumper.max() > stop_line - 10.0  # queued at the line
    assert df[df.t > 45].v.max() > 5.0 and (df.lane_id == "b_0").any()  # goes on when green


@pytest.mark.sumo
def test_curve_cap_holds_sqrt_alat_over_kappa_on_the_ring(tmp_path, capsys):
    """Paper ring (R = 200 m), a_lat_max = 1 m/s^2: the ego slows from 20 m/s to sqrt(a_lat R) = 14.14 m/s;
    without the cap it keeps SUMO's 20 m/s."""
    from sumo_pf.app.cli import main

    late = {}
    for name, extra in (("cap", []), ("nocap", ["--no-curve-cap"])):
        out = tmp_path / f"{name}.csv"
        assert main(["run", "paper/circle", "--a-lat-max", "1", "--end", "40", "--step-length", "0.1",
                     "--out", str(out), *extra]) == 0
        df = pd.read_csv(out)
        late[name] = df[df.t > 20]
    c = late["cap"]
    # the path lies on the lane polyline (chords of the R = 200 m ring), so its curvature
    # ripples around 1/200 1/m; the cap holds at every step against the path's own curvature
    # and comes from it: at most the local cap, at least the cap of the sharpest point
    # (the logged v is the speed over the step that led to t, chosen from the curvature at the
    # previous step's foot point; the envelope interpolates its path samples: 1e-4 relative)
    cap = np.sqrt(1.0 / np.abs(c.kappa.to_numpy()))
    v = c.v.to_numpy()
    np.testing.assert_array_less(v[1:], cap[:-1] * (1 + 1e-4))
    assert v.min() >= cap.min() * (1 - 1e-4)
    assert abs(c.v.mean() - math.sqrt(1.0 * 200.0)) < 0.01 * math.sqrt(200.0)  # R = 200 m on average
    # without the cap SUMO's own driver keeps the lane's 20 m/s, dawdling as Krauss does
    # (sigma 0.5 of the default vType: at most sigma * accel * dt = 0.5 * 2.6 * 0.1 m/s below)
    free = late["nocap"].v
    assert free.max() <= 20.0 + 1e-9 and free.min() >= 20.0 - 0.5 * 2.6 * 0.1 - 1e-9
