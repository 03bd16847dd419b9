"""The small-ego step's Python-float parts equal their numpy forms (issue #13): the exact
arc, the angle wrap, the offset law (fixed and scheduled gains), the statistics, the
lane offset, the copy lead and the pose SUMO is sent. Same arithmetic, so equal to
round-off (1e-12 here; the loop tests compare whole runs to 1e-9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.controllers import Observation, OffsetController
from sumo_pf.core.model import step_exact, step_exact_one, wrap_angle, wrap_angle_one
from sumo_pf.core.params import Gains, GainSchedule, Vehicle
from sumo_pf.sumo.conventions import math_rad_to_compass_deg, point_to_bumper
from sumo_pf.sumo.driver import _copy_lead_one, copy_lead
from sumo_pf.sumo.stats import TrackStats, empty_stats
from sumo_pf.sumo.writeback import WriteBack

RNG = np.random.default_rng(13)
N = 2000


def test_wrap_and_exact_arc():
    a = np.concatenate([RNG.uniform(-20, 20, N), [-math.pi - 4e-16, -math.pi, math.pi, 0.0, 3 * math.pi]])
    assert [wrap_angle_one(float(v)) for v in a] == wrap_angle(a).tolist()
    x, y, psi = RNG.uniform(-100, 100, N), RNG.uniform(-100, 100, N), RNG.uniform(-4, 4, N)
    gamma = np.where(RNG.random(N) < 0.2, 0.0, RNG.uniform(-0.5, 0.5, N))  # straight steps too
    dist = RNG.uniform(0.0, 3.0, N)
    for l, d in ((2.7, 1.5), (2.7, -0.5), (3.0, 0.0)):
        ref = np.array(step_exact(x, y, psi, gamma, dist, l, d))
        one = np.array([step_exact_one(*map(float, v), l, d) for v in zip(x, y, psi, gamma, dist)]).T
        assert np.max(np.abs(one - ref)) < 1e-12


@pytest.mark.parametrize("gains", [Gains(), GainSchedule((5.0, 10.0, 20.0), (-1.2, -1.5, -1.8), (0.3, 0.2, 0.1))])
def test_offset_law(gains):
    veh = Vehicle()
    ctrl = OffsetController(gains)
    e, th, k = RNG.normal(0, 1.5, N), RNG.normal(0, 0.4, N), RNG.normal(0, 0.05, N)
    k[:5] = [0.0, 1.0, -1.0, veh.kappa_bar, -veh.kappa_bar]  # beyond and at the clip
    v = np.maximum(RNG.uniform(-1, 30, N), 0.1)
    v[5:8] = (5.0, 10.0, 30.0)  # on and above the schedule's grid
    st = ctrl.steer(Observation(np.zeros(N), np.zeros(N), np.zeros(N), v, np.zeros(N), e, th, k, None), veh)
    one = np.array([ctrl.steer_one(*map(float, a), veh) for a in zip(e, th, k, v)]).T
    for got, ref in zip(one, (st.gamma, st.gamma_ff, st.gamma_fb, st.theta0)):
        assert np.max(np.abs(got - ref)) < 1e-12


def test_statistics():
    n, steps, dt = 3, 50, 0.05
    a, b = TrackStats([empty_stats() for _ in range(n)]), TrackStats([empty_stats() for _ in range(n)])
    l = np.full(n, 2.7)
    last = np.zeros(n)
    for k in range(steps):
        e, th, th0, v, g, v1 = (RNG.normal(0, 1, n) for _ in range(6))
        ld = RNG.normal(0, 0.3, n) if k % 7 else np.array([np.nan, 0.1, -0.2])  # a NaN counts as numpy does
        keep = RNG.random(n) < 0.8
        a.update(e, th, th0, v, last, g, l, dt, keep, ld, v1)
        for i in np.flatnonzero(keep):
            b.update_one(int(i), *(float(c[i]) for c in (e, th, th0, v, last, g, l)), dt, float(ld[i]), float(v1[i]))
        last = np.where(keep, g, last)
    for p, q in zip(a.per_ego(), b.per_ego()):
        assert p.keys() == q.keys()
        for key in p:
            assert p[key] == pytest.approx(q[key], rel=1e-12, abs=1e-12, nan_ok=True), key


def test_lane_offset_one():
    from test_lane_true import _urban_path

    lp = _urban_path()
    s = np.sort(RNG.uniform(0.0, lp.length, 400))
    p = lp.path.evaluate(s)
    off = RNG.uniform(-2.5, 2.5, s.size)
    x, y = p.x - off * np.sin(p.psi), p.y + off * np.cos(p.psi)
    ref = lp.lane_offset(x, y, s)
    one = np.array([lp.lane_offset_one(float(a), float(b_), float(c)) for a, b_, c in zip(x, y, s)])
    assert np.max(np.abs(one - ref)) < 1e-12


def test_copy_lead_and_pose():
    dt = 0.05
    vn, v0, lp = RNG.uniform(0, 20, N), RNG.uniform(0, 20, N), RNG.uniform(0, 2, N)
    dec, edec, vmax = RNG.uniform(2, 6, N), np.full(N, 9.0), RNG.uniform(10, 40, N)
    ref = copy_lead(vn, v0, lp, dt, dec, edec, vmax)
    one = [_copy_lead_one(*map(float, a), dt, float(d), float(ed), float(m))
           for a, d, ed, m in zip(zip(vn, v0, lp), dec, edec, vmax)]
    assert np.max(np.abs(np.array(one) - ref)) < 1e-12
    x, y, psi = RNG.uniform(-1e3, 1e3, N), RNG.uniform(-1e3, 1e3, N), RNG.uniform(-4, 4, N)
    rtb, d = 3.6, 1.5
    xb, yb = point_to_bumper(x, y, psi, rtb, d)
    ang = math_rad_to_compass_deg(psi)
    one = np.array([WriteBack.sumo_pose_one(float(a), float(b_), float(c), rtb, d) for a, b_, c in zip(x, y, psi)])
    assert np.max(np.abs(one[:, 0] - xb)) < 1e-9 and np.max(np.abs(one[:, 1] - yb)) < 1e-9
    assert np.max(np.abs(one[:, 2] - ang)) < 1e-12
    wb = WriteBack()
    for u, ae, te, st in [(True, 1.0, 100.0, 1.0), (False, 1.0, 100.0, 1.0), (True, 3.0, 100.0, 1.0),
                          (True, 1.0, 6.0, 1.0)]:
        kr, mt = wb.match(np.array([u]), np.array([ae]), np.array([te]), np.array([st]))
        assert wb.match_one(u, ae, te, st) == (int(kr[0]), float(mt[0]))


def test_nearest_point_on_a_lane_polyline():
    """The write-back's per-step lane mapping on a cached float segment table gives the
    numpy form's bits: random polylines (with repeated vertices, i.e. zero-length segments,
    and a zero-length lane), points on, beside and beyond both ends."""
    from sumo_pf.sumo.driver import _nearest, nearest_on_segments, segments

    rng = np.random.default_rng(11)
    for n in range(300):
        m = int(rng.integers(2, 12))
        p = np.cumsum(rng.normal(0.0, 5.0, (m, 2)), axis=0)
        if n % 7 == 0:
            p[m // 2] = p[m // 2 - 1]  # a repeated vertex
        if n == 5:
            p[:] = p[0]  # a lane of length 0
        tab = segments(p)
        lo, hi = p.min(axis=0) - 10.0, p.max(axis=0) + 10.0
        for x, y in rng.uniform(lo, hi, (20, 2)):
            assert nearest_on_segments(tab, float(x), float(y)) == _nearest(p, float(x), float(y))
        for x, y in p:  # on the vertices: ties between the segments that meet there
            assert nearest_on_segments(tab, float(x), float(y)) == _nearest(p, float(x), float(y))
