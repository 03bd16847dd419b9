"""Geometry tests for sumo_pf.core.path (closed forms, projection, polyline smoothing)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sumo_pf.core.path import Path, PathError, Projection

KL = 0.19  # kappa_limit used for polylines [1/m] (Kia Soul kappa_bar ~ 0.205)


def _dist_to_polyline(px: np.ndarray, py: np.ndarray, P: np.ndarray) -> np.ndarray:
    a, b = P[:-1], P[1:]
    d = b - a
    L2 = np.maximum((d * d).sum(1), 1e-300)
    t = np.clip(((px[:, None] - a[:, 0]) * d[:, 0] + (py[:, None] - a[:, 1]) * d[:, 1]) / L2, 0, 1)
    return np.hypot(px[:, None] - a[:, 0] - t * d[:, 0], py[:, None] - a[:, 1] - t * d[:, 1]).min(1)


def _assert_consistent(p: Path, tol_psi: float = 1e-3, tol_ends: float | None = None) -> None:
    """Stored/evaluated psi is the direction of d(x, y)/ds and s is arc length.

    tol_ends: looser psi tolerance within 3 m of the ends (None: tol_psi everywhere).
    """
    s = np.linspace(0.0, p.length, max(50, int(p.length / 0.05)))
    q = p.evaluate(s)
    dx, dy = np.diff(q.x), np.diff(q.y)
    sm = 0.5 * (s[1:] + s[:-1])
    psi_fd = np.arctan2(dy, dx)
    psi_m = p.evaluate(sm).psi
    err = np.abs(np.angle(np.exp(1j * (psi_fd - psi_m))))
    if tol_ends is None:
        assert np.max(err) < tol_psi
    else:
        inner = (sm > 3.0) & (sm < p.length - 3.0)
        assert np.max(err, initial=0.0) < tol_ends
        assert np.max(err[inner], initial=0.0) < tol_psi
    # chord of a 5 cm step equals the arc step (speed 1)
    assert np.allclose(np.hypot(dx, dy), np.diff(s), rtol=2e-3, atol=1e-6)


# --------------------------------------------------------------- closed forms
def test_straight_closed_form() -> None:
    p = Path.straight(100.0, x0=3.0, y0=-2.0, psi0=0.7)
    s = np.linspace(0, 100, 777)
    q = p.evaluate(s)
    np.testing.assert_allclose(q.x, 3 + s * math.cos(0.7), atol=1e-9)
    np.testing.assert_allclose(q.y, -2 + s * math.sin(0.7), atol=1e-9)
    np.testing.assert_allclose(q.psi, 0.7, atol=1e-12)
    assert np.all(q.kappa == 0) and np.all(q.dkappa == 0)
    assert p.length == pytest.approx(100.0)
    q = p.evaluate([-5.0, 150.0])  # clipped
    np.testing.assert_allclose(q.s, [0, 100])


@pytest.mark.parametrize("left", [True, False])
def test_circle_closed_form(left: bool) -> None:
    R, psi0, x0, y0 = 30.0, 0.3, 5.0, 7.0
    p = Path.circle(R, 2.5 * 2 * math.pi * R, x0, y0, psi0, left=left)
    sg = 1 if left else -1
    cx, cy = x0 - sg * R * math.sin(psi0), y0 + sg * R * math.cos(psi0)
    s = np.random.default_rng(1).uniform(0, p.length, 3000)
    q = p.evaluate(s)
    psi = psi0 + sg * s / R
    np.testing.assert_allclose(q.psi, psi, atol=1e-9)
    np.testing.assert_allclose(q.x, cx + sg * R * np.sin(psi), atol=1e-6)
    np.testing.assert_allclose(q.y, cy - sg * R * np.cos(psi), atol=1e-6)
    np.testing.assert_allclose(q.kappa, sg / R, atol=1e-12)
    _assert_consistent(p)


def test_from_curvature_equals_circle() -> None:
    a = Path.from_curvature(lambda s: np.full_like(s, 1 / 200.0), 2000.0, 1.0, 2.0, -0.4)
    b = Path.circle(200.0, 2000.0, 1.0, 2.0, -0.4)
    s = np.linspace(0, 2000, 4001) + 0.123
    qa, qb = a.evaluate(s), b.evaluate(s)
    assert np.max(np.hypot(qa.x - qb.x, qa.y - qb.y)) < 1e-3 * 1e-1  # < 0.1 mm over 2 km
    np.testing.assert_allclose(qa.psi, qb.psi, atol=1e-9)
    np.testing.assert_allclose(qa.kappa, 1 / 200.0, atol=1e-15)


def test_varying_curvature_paper() -> None:
    kmax, sT, N = 0.004 * math.pi, 250.0, 4
    p = Path.varying_curvature(kmax, sT, N, straight_after=500.0, psi0=0.2)
    assert p.length == pytest.approx(N * sT + 500.0)
    s = np.linspace(0, N * sT - 1e-6, 5001)
    q = p.evaluate(s)
    # kappa is linear between 0.5 m samples: error h^2 kappa''/8 ~ 1.2e-7
    np.testing.assert_allclose(q.kappa, kmax / 2 * (1 - np.cos(2 * math.pi * s / sT)), atol=3e-7)
    np.testing.assert_allclose(q.dkappa, kmax / 2 * 2 * math.pi / sT * np.sin(2 * math.pi * s / sT), atol=1e-8)
    # closed-form heading psi(s) = psi0 + kmax/2 (s - sT/(2 pi) sin(2 pi s/sT))
    psi_cf = 0.2 + kmax / 2 * (s - sT / (2 * math.pi) * np.sin(2 * math.pi * s / sT))
    np.testing.assert_allclose(q.psi, psi_cf, atol=1e-9)
    end = p.evaluate(p.length)
    assert float(end.psi) == pytest.approx(0.2 + kmax / 2 * N * sT, abs=1e-9)
    assert float(end.kappa) == 0.0
    tail = p.evaluate(np.linspace(N * sT + 0.5, p.length, 100))
    np.testing.assert_allclose(tail.kappa, 0.0, atol=1e-12)
    _assert_consistent(p)


def test_bad_input_messages() -> None:
    with pytest.raises(PathError, match="length"):
        Path.straight(-1.0)
    with pytest.raises(PathError, match="radius"):
        Path.circle(0.0, 10.0)
    with pytest.raises(PathError, match="2 distinct"):
        Path.from_polyline([[1.0, 1.0], [1.0, 1.0]], KL)
    with pytest.raises(PathError, match="NaN"):
        Path.from_polyline([[0.0, 0.0], [np.nan, 1.0], [3.0, 0.0]], KL)
    with pytest.raises(PathError, match="shape"):
        Path.from_polyline([1.0, 2.0, 3.0], KL)
    with pytest.raises(PathError, match="kappa_limit"):
        Path.from_polyline([[0, 0], [1, 0]], 0.0)


# ----------------------------------------------------------------- projection
def test_project_straight_closed_form() -> None:
    psi0 = 0.5
    p = Path.straight(200.0, 10.0, 20.0, psi0)
    rng = np.random.default_rng(2)
    s_true = rng.uniform(0, 200, 500)
    e_true = rng.uniform(-20, 20, 500)
    ax = 10 + s_true * math.cos(psi0) - e_true * math.sin(psi0)
    ay = 20 + s_true * math.sin(psi0) + e_true * math.cos(psi0)
    for guess in (None, s_true + rng.uniform(-10, 10, 500)):
        pr = p.project(ax, ay, s_guess=guess)
        assert isinstance(pr, Projection)
        np.testing.assert_allclose(pr.s, s_true, atol=1e-6)
        np.testing.assert_allclose(pr.e, e_true, atol=1e-6)
        assert np.all(p.s[pr.index] <= pr.s + 1e-9) and np.all(pr.s <= p.s[pr.index + 1] + 1e-9)


def test_project_ends_clamp() -> None:
    p = Path.straight(50.0)
    pr = p.project([-3.0, 55.0], [2.0, -1.0])
    np.testing.assert_allclose(pr.s, [0.0, 50.0])
    np.testing.assert_allclose(pr.e, [2.0, -1.0])


@pytest.mark.parametrize("left", [True, False])
def test_project_circle_closed_form(left: bool) -> None:
    R = 50.0
    p = Path.circle(R, 1.5 * math.pi * R, left=left)  # 3/4 lap: unique foot points
    sg = 1 if left else -1
    rng = np.random.default_rng(3)
    s_true = rng.uniform(1, p.length - 1, 400)
    e_true = rng.uniform(-20, 20, 400)  # inside (e*kappa > 0) and outside
    q = p.evaluate(s_true)
    ax = q.x - e_true * np.sin(q.psi)
    ay = q.y + e_true * np.cos(q.psi)
    for guess in (None, s_true + 5.0):
        pr = p.project(ax, ay, s_guess=guess)
        np.testing.assert_allclose(pr.s, s_true, atol=1e-6)
        np.testing.assert_allclose(pr.e, e_true, atol=1e-6)
    # sign convention: the circle centre is on the left of a left-turning circle
    c = p.project(0.0, sg * R, s_guess=10.0)
    assert float(c.e) == pytest.approx(sg * R, abs=1e-6)  # every foot point is R away, centre on the left


def test_two_lap_circle_follows_the_right_lap() -> None:
    R = 20.0
    lap = 2 * math.pi * R
    p = Path.circle(R, 2 * lap)
    s_walk = np.arange(0.0, 2 * lap, 0.7)
    q = p.evaluate(s_walk)
    e = 0.8 * np.sin(s_walk / 7.0)
    ax, ay = q.x - e * np.sin(q.psi), q.y + e * np.cos(q.psi)
    s_prev = 0.0
    got = []
    for i in range(s_walk.size):
        pr = p.project(ax[i], ay[i], s_guess=s_prev)
        s_prev = float(pr.s)
        got.append(s_prev)
    np.testing.assert_allclose(got, s_walk, atol=1e-6)
    # a warm start on lap 2 keeps lap 2 even though lap 1 is exactly as close
    pr = p.project(ax[10], ay[10], s_guess=s_walk[10] + lap + 3.0)
    assert float(pr.s) == pytest.approx(s_walk[10] + lap, abs=1e-6)


def _hairpin(gap: float = 8.0, leg: float = 100.0) -> Path:
    r = gap / 2
    def k(s: np.ndarray) -> np.ndarray:
        return np.where((s >= leg) & (s < leg + math.pi * r), 1.0 / r, 0.0)
    return Path.from_curvature(k, 2 * leg + math.pi * r, ds=0.25)


def test_hairpin_walk_is_monotone_and_stays_on_branch() -> None:
    p = _hairpin()
    s_walk = np.arange(0.0, p.length, 0.5)
    q = p.evaluate(s_walk)
    e = 3.5 * np.sin(s_walk / 11.0)  # up to 3.5 m off, gap is 8 m
    ax, ay = q.x - e * np.sin(q.psi), q.y + e * np.cos(q.psi)
    s_prev, got = 0.0, []
    for i in range(s_walk.size):
        pr = p.project(ax[i], ay[i], s_guess=s_prev, window=10.0)
        s_prev = float(pr.s)
        got.append(s_prev)
    got = np.array(got)
    assert np.all(np.diff(got) > 0)
    assert np.max(np.abs(got - s_walk)) < 0.05  # the discontinuous-kappa joints blur a little
    # A point 1 m from the return leg (7 m from the outgoing leg), warm start on the
    # outgoing leg: stays on the outgoing branch (window result is interior).
    pr = p.project(30.0, 7.0, s_guess=31.0, window=10.0)
    assert float(pr.s) == pytest.approx(30.0, abs=1e-6)
    assert float(pr.e) == pytest.approx(7.0, abs=1e-6)
    # Without a warm start the global search finds the return leg.
    pr = p.project(30.0, 7.0)
    assert float(pr.s) == pytest.approx(p.length - 30.0, abs=1e-3)


def test_lost_warm_start_falls_back_globally() -> None:
    p = Path.straight(500.0)
    pr = p.project(np.array([300.0, 20.0]), np.array([1.0, -2.0]), s_guess=np.array([0.0, 25.0]))
    np.testing.assert_allclose(pr.s, [300.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(pr.e, [1.0, -2.0], atol=1e-9)


def test_project_shapes_and_paper_path_accuracy() -> None:
    p = Path.varying_curvature()
    rng = np.random.default_rng(4)
    s_true = rng.uniform(0, p.length, (20, 30))
    e_true = rng.uniform(-20, 20, (20, 30))
    q = p.evaluate(s_true)
    ax, ay = q.x - e_true * np.sin(q.psi), q.y + e_true * np.cos(q.psi)
    pr = p.project(ax, ay, s_guess=s_true - 2.0)
    assert pr.s.shape == (20, 30)
    np.testing.assert_allclose(pr.s, s_true, atol=1e-6)
    np.testing.assert_allclose(pr.e, e_true, atol=1e-6)


# -------------------------------------------------------------- from_polyline
def _noisy(xy: np.ndarray) -> np.ndarray:
    return np.round(xy, 2)


def test_polyline_noisy_straight_has_no_spikes() -> None:
    u = np.arange(0.0, 100.0, 0.03)
    c, s_ = math.cos(0.3), math.sin(0.3)
    xy = _noisy(np.c_[1000.3 + u * c, 2000.7 + u * s_])
    p = Path.from_polyline(xy, KL)
    assert np.max(np.abs(p.evaluate(np.linspace(0, p.length, 2000)).kappa)) < 1e-3
    assert p.length == pytest.approx(u[-1], abs=0.05)
    # a wiggly-noise straight (not caught by the exact-line fast path)
    rng = np.random.default_rng(5)
    xy2 = _noisy(np.c_[u, 0.004 * np.sin(u) + rng.uniform(-0.005, 0.005, u.size)])
    p2 = Path.from_polyline(xy2, KL)
    assert np.max(np.abs(p2.kappa)) < 1e-3
    _assert_consistent(p2)


def test_polyline_noisy_arc_curvature_accurate() -> None:
    R = 200.0
    th = np.arange(0.0, 150.0 / R, 0.03 / R)
    xy = _noisy(np.c_[500 + R * np.sin(th), 300 + R * (1 - np.cos(th))])
    p = Path.from_polyline(xy, KL)
    s = np.linspace(3.0, p.length - 3.0, 3000)
    assert np.max(np.abs(p.evaluate(s).kappa - 1 / R)) < 1e-3
    assert p.length == pytest.approx(150.0, abs=0.1)
    _assert_consistent(p)


def test_polyline_fine_arc_length_matches_geometry() -> None:
    R = 40.0
    th = np.linspace(0.0, 2.0, 400)
    xy = np.c_[R * np.sin(th), R * (1 - np.cos(th))]
    p = Path.from_polyline(xy, KL)
    assert p.length == pytest.approx(R * 2.0, rel=1e-4)
    # the smoother relaxes kappa towards 0 at the very ends (~10 m): documented limitation
    mid = p.evaluate(np.linspace(12, p.length - 12, 500)).kappa
    assert np.max(np.abs(mid - 1 / R)) < 1e-3
    assert np.max(_dist_to_polyline(p.x, p.y, xy)) < 0.03  # end relaxation


@pytest.mark.parametrize("deg", [20.0, 45.0, 90.0, 120.0])
def test_polyline_kink_is_rounded_within_limit(deg: float) -> None:
    a = math.radians(deg)
    xy = np.array([[0.0, 0.0], [60.0, 0.0], [60 + 60 * math.cos(a), 60 * math.sin(a)]])
    p = Path.from_polyline(xy, KL)
    q = p.evaluate(np.linspace(0, p.length, 20001))
    assert np.max(np.abs(q.kappa)) <= KL
    # deviation: at most ~ a radius-1/KL fillet's (exact corner rounding) plus 0.6 m,
    dev = _dist_to_polyline(q.x, q.y, xy)
    fillet = (1 / KL) * (1 / math.cos(a / 2) - 1)
    assert dev.max() < 1.25 * fillet + 0.6
    # ... and local: far from the kink the path is on the polyline.
    tangent = (1 / KL) * math.tan(a / 2)
    far = np.abs(q.s - 60.0) > 3 * tangent + 12.0
    assert dev[far].max() < 0.06
    # starts and ends at the polyline's ends
    assert math.hypot(q.x[0], q.y[0]) < 0.05
    assert math.hypot(q.x[-1] - xy[-1, 0], q.y[-1] - xy[-1, 1]) < 0.05
    _assert_consistent(p)


def test_polyline_two_vertices_is_exact_straight() -> None:
    p = Path.from_polyline([[1.0, 1.0], [4.0, 5.0]], KL)
    assert p.length == pytest.approx(5.0)
    assert np.all(p.kappa == 0)
    pr = p.project(4.0, 1.0)
    assert float(pr.e) == pytest.approx(-2.4, abs=1e-9)  # -(3)(0.8) + 0(0.6)


def test_polyline_sparse_arc_smooth_curvature() -> None:
    R = 50.0
    th = np.arange(0.0, 100.0 / R + 1e-9, 10.0 / R)  # vertices every 10 m
    xy = np.c_[R * np.sin(th), R * (1 - np.cos(th))]
    p = Path.from_polyline(xy, KL)
    k = p.evaluate(np.linspace(15, p.length - 15, 500)).kappa
    assert np.all(np.abs(k * R - 1) < 0.25)


def test_polyline_duplicates_and_spike_handled() -> None:
    xy = np.array([[0, 0], [0, 0], [10, 0], [10, 0], [10.0000001, 0], [20, 0], [25, 8], [20, 0.01], [30, 0]])
    p = Path.from_polyline(xy, KL)
    assert np.all(np.isfinite(p.x)) and np.max(np.abs(p.kappa)) <= KL
    assert np.max(np.abs(p.y)) < 0.05  # the spike to (25, 8) is dropped


# ------------------------------------------------------------------ hypothesis
coords = st.floats(-30.0, 30.0, allow_nan=False, allow_infinity=False)


@st.composite
def polylines(draw):
    n = draw(st.integers(2, 12))
    pts = [(draw(coords), draw(coords)) for _ in range(n)]
    # sprinkle duplicates and out-and-back spikes
    if draw(st.booleans()) and n > 2:
        i = draw(st.integers(0, n - 1))
        pts.insert(i, pts[i])
    if draw(st.booleans()) and n > 2:
        i = draw(st.integers(1, len(pts) - 1))
        pts.insert(i, pts[i - 1])
    arr = np.round(np.array(pts), draw(st.sampled_from([2, 6])))
    return arr


def test_out_and_back_polyline_collapses_and_says_so() -> None:
    with pytest.raises(PathError, match="2 distinct"):
        Path.from_polyline([[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]], 0.2)
    p = Path.from_polyline([[0.0, 0.0], [10.0, 0.0], [10.0, 0.001], [20.0, 0.0]], 0.2)  # a near-duplicate vertex dropped, not a collapse
    assert p.length == pytest.approx(20.0, abs=0.01)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(polylines(), st.sampled_from([0.05, 0.19, 0.5]))
def test_random_polylines_give_valid_paths(xy: np.ndarray, kl: float) -> None:
    d = np.hypot(*np.diff(xy, axis=0).T)
    try:
        p = Path.from_polyline(xy, kl)
    except PathError as exc:
        # only legit when nothing is left after dropping duplicates / out-and-back spikes
        assert "2 distinct" in str(exc)
        # cleaning keeps both end points, so it can only collapse when they (nearly) coincide
        assert np.all(d <= 0.005) or math.hypot(*(xy[-1] - xy[0])) <= 0.005
        return
    for a in (p.s, p.x, p.y, p.psi, p.kappa, p.dkappa):
        assert np.all(np.isfinite(a))
    assert np.all(np.diff(p.s) > 0) and p.s[0] == 0.0
    q = p.evaluate(np.linspace(0, p.length, 3001))
    assert np.max(np.abs(q.kappa)) <= kl
    # extreme shapes (a sharp kink ~1 m from an end) loosen psi near the ends only
    _assert_consistent(p, tol_psi=2e-3, tol_ends=1e-2)
    # the projection of the path's own samples returns them
    pr = p.project(p.x, p.y, s_guess=p.s, window=1.0)
    assert np.max(np.abs(pr.e)) < 1e-6


def test_near_hairpin_near_an_end_keeps_heading_consistent() -> None:
    # a near-hairpin 3 m from the start (turns of ~108 and 90 deg within 1 m): the smoothed
    # points are unevenly spaced there; the stored heading must still be the direction of
    # the positions (it was 2.95e-3 rad off when taken from differences on the points' own
    # parameter instead of their arc length)
    xy = np.array([[3.0, 0.0], [0.0, 1.0]] + [[0.0, 0.0]] * 5 + [[-12.0, 0.0]])
    p = Path.from_polyline(xy, 0.19)
    _assert_consistent(p, tol_psi=1e-3)
    assert np.max(np.abs(p.evaluate(np.linspace(0.0, p.length, 2001)).kappa)) <= 0.19


# ------------------------------------------------ fast paths equal the general code
def _same_path(p: Path, q: Path) -> None:
    for a, b in ((p.s, q.s), (p.x, q.x), (p.y, q.y), (p.psi, q.psi), (p.kappa, q.kappa), (p.dkappa, q.dkappa)):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_two_vertex_shortcut_equals_collinear_general_fast_path() -> None:
    # 2 vertices skip the on-chord test; with an exact midpoint added, the same line comes
    # out of the general straight test (and _clean_polyline's loop)
    rng = np.random.default_rng(7)
    for _ in range(200):
        a = rng.uniform(-1e4, 1e4, 2)
        b = a + rng.uniform(-300, 300, 2)
        if math.hypot(*(b - a)) < 0.01:
            continue
        p2 = Path.from_polyline(np.array([a, b]), KL)
        p3 = Path.from_polyline(np.array([a, 0.5 * (a + b), b]), KL)
        assert len(p2) == 2
        _same_path(p2, p3)
    with pytest.raises(PathError, match="2 distinct"):
        Path.from_polyline([[1.0, 2.0], [1.001, 2.0]], KL)  # the shortcut does not apply


def test_segment_and_grid_shortcuts_equal_numpy() -> None:
    from sumo_pf.core.path import _grid

    p = Path.from_polyline(np.c_[np.linspace(0, 80, 9), 0.01 * np.linspace(0, 80, 9) ** 2], KL)
    s = np.concatenate([np.linspace(-5, p.length + 5, 997), p.s])
    np.testing.assert_array_equal(p._segment(s), np.clip(np.searchsorted(p.s, s, side="right") - 1, 0, len(p) - 2))
    for L in (1e-3, 0.5, 7.25, 123.4):
        np.testing.assert_array_equal(_grid(L, max(L, 0.5)), np.linspace(0.0, L, 2))


# ------------------------------------------------------- incremental tracking (#13)
def _dense_min(p: Path, ax: float, ay: float, lo: float, hi: float) -> float:
    """Distance from A to the path on [lo, hi], by brute force on a 1 mm grid."""
    q = p.evaluate(np.linspace(lo, hi, int((hi - lo) / 1e-3) + 2))
    return float(np.min(np.hypot(q.x - ax, q.y - ay)))


def _u_turn(r: float, leg: float) -> Path:
    """Straight leg, a U-turn of radius r [m], the leg back: two branches 2 r apart."""
    a, b = leg, leg + math.pi * r
    return Path.from_curvature(lambda s: np.where((s >= a) & (s < b), 1.0 / r, 0.0), 2 * leg + math.pi * r, ds=0.25)


def _track(p: Path, ax: float, ay: float, start: float, window: float):
    from sumo_pf.core.projection import track

    ps = p._pathset()
    pid = np.zeros(1, dtype=np.intp)
    st = np.array([start])
    lo, hi = np.array([max(start - window, 0.0)]), np.array([min(start + window, p.length)])
    return track(ps, pid, np.array([ax]), np.array([ay]), st, ps.segment(pid, st), lo, hi, window)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.0, 0.2), st.floats(0.02, 0.4), st.floats(0.0, 6.3), st.floats(0.0, 1.0),
       st.floats(-3.0, 3.0), st.floats(-1.5, 1.5))
def test_tracked_foot_point_is_the_global_one_on_curvy_paths(amp, w, phase, u, e, err) -> None:
    """Where tracking certifies its foot point, it is the global search's (window = whole
    path) to 1e-9 and no point of the path is closer (brute force)."""
    p = Path.from_curvature(lambda s: amp * np.sin(w * s + phase), 60.0, ds=0.5)
    s0 = u * p.length
    q = p.evaluate(np.array([s0]))
    ax, ay = float(q.x[0] - e * math.sin(q.psi[0])), float(q.y[0] + e * math.cos(q.psi[0]))
    s, *_, ok = _track(p, ax, ay, float(np.clip(s0 + err, 0.0, p.length)), 64.0)
    glob = p.project(ax, ay)
    if ok[0]:
        assert abs(s[0] - glob.s) < 1e-9
        d = math.hypot(ax - float(p.evaluate(s).x[0]), ay - float(p.evaluate(s).y[0]))
        assert d <= _dense_min(p, ax, ay, 0.0, p.length) + 1e-9
    tracked = p.project(ax, ay, s_guess=float(np.clip(s0 + err, 0.0, p.length)), window=64.0)
    assert abs(tracked.s - glob.s) < 1e-9 and abs(tracked.e - glob.e) < 1e-9


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(2.0, 12.0), st.floats(0.0, 1.0), st.floats(-0.99, 0.99), st.floats(-1.0, 1.0))
def test_tracked_foot_point_near_hairpins_is_the_global_one(r, u, frac, err) -> None:
    """A near a hairpin (branches 2 r apart), anywhere between the branches: a certified
    tracked foot point is the global one; past the midline (the other branch closer) the
    tracker must hand over, and the answer is the other branch's."""
    p = _u_turn(r, 20.0)
    s0 = u * 20.0  # on the first leg, beside the second
    q = p.evaluate(np.array([s0]))
    e = frac * 2.0 * r  # left of the first leg, towards the second (a left U-turn)
    ax, ay = float(q.x[0] - e * math.sin(q.psi[0])), float(q.y[0] + e * math.cos(q.psi[0]))
    start = float(np.clip(s0 + err, 0.0, p.length))
    s, *_, ok = _track(p, ax, ay, start, 64.0)
    glob = p.project(ax, ay)

    def dist(sv: float) -> float:
        q = p.evaluate(np.array([sv]))
        return math.hypot(ax - float(q.x[0]), ay - float(q.y[0]))

    def same_foot(sa: float) -> bool:
        # at frac = 0.5 A is as far from both branches: either foot point is the global one
        return abs(sa - glob.s) < 1e-9 or abs(dist(sa) - dist(glob.s)) < 1e-9

    if ok[0]:
        assert same_foot(float(s[0]))
        assert s[0] < 21.0  # certified only on its own branch
    if frac > 0.55:  # the second branch is closer: the tracker from the first cannot keep it
        assert not ok[0] and glob.s > p.length - 21.0
    # a window that holds the whole path (at r > 7.6 m it is longer than 64 m, and a foot
    # point outside the window is, by project()'s contract, only replaced when far worse)
    tracked = p.project(ax, ay, s_guess=start, window=p.length + 1.0)
    assert same_foot(tracked.s)


@pytest.mark.parametrize("r", [2.0, 8.0, 12.0])
def test_tracked_foot_point_midway_between_hairpin_branches_is_a_global_one(r) -> None:
    """The tie the property above can draw (derandomized it does not): A exactly midway,
    r from both branches; the tracked answer must be one of the two minimisers."""
    test_tracked_foot_point_near_hairpins_is_the_global_one.hypothesis.inner_test(r, 0.0, 0.5, 0.0)
    test_tracked_foot_point_near_hairpins_is_the_global_one.hypothesis.inner_test(r, 0.4, 0.5, 0.3)


def test_tracking_certifies_small_offsets_on_tight_curves() -> None:
    """The fast path is taken: on a varying-curvature road down to R = 8 m, offsets up to
    0.4 m from a prediction 0.3 m off are certified (and equal the window search)."""
    from sumo_pf.core.projection import window_search

    p = Path.from_curvature(lambda s: 0.125 * np.sin(0.1 * s), 400.0, ds=0.5)
    rng = np.random.default_rng(1)
    s0 = rng.uniform(5.0, 395.0, 500)
    q = p.evaluate(s0)
    e = rng.uniform(-0.4, 0.4, 500)
    ax, ay = q.x - e * np.sin(q.psi), q.y + e * np.cos(q.psi)
    ps = p._pathset()
    pid = np.zeros(500, dtype=np.intp)
    from sumo_pf.core.projection import track

    st = s0 + rng.uniform(-0.3, 0.3, 500)
    lo, hi = np.maximum(s0 - 30.0, 0.0), np.minimum(s0 + 30.0, p.length)
    s, *_, ok = track(ps, pid, ax, ay, st, ps.segment(pid, st), lo, hi, 30.0)
    assert ok.all()
    sw, _ = window_search(ps, pid, ax, ay, lo, hi)
    assert np.max(np.abs(s - sw)) < 1e-9 and np.max(np.abs(s - s0)) < 0.1


def test_jumps_fall_back_to_the_window_and_global_search() -> None:
    """A teleport along the road beyond the window, a moveTo from far outside and a jump
    onto the other branch of a hairpin are not certified; the answers are the searches'."""
    road = Path.from_curvature(lambda s: 0.02 * np.sin(0.01 * s), 600.0)
    q = road.evaluate(np.array([400.0]))
    ax, ay = float(q.x[0]), float(q.y[0]) + 0.2
    *_, ok = _track(road, ax, ay, 100.0, 30.0)  # teleported 300 m ahead of the last foot point
    assert not ok[0]
    pr = road.project(ax, ay, s_guess=100.0)
    assert abs(pr.s - road.project(ax, ay).s) < 1e-9 and abs(pr.s - 400.0) < 1.0  # lost: the global search
    far = (float(q.x[0]) + 60.0, float(q.y[0]) - 80.0)  # moveTo from outside, 100 m off
    *_, ok = _track(road, far[0], far[1], 400.0, 30.0)
    assert not ok[0]
    pin = _u_turn(5.0, 20.0)
    b = pin.evaluate(np.array([pin.length - 10.0]))  # on the second branch, beside s = 10 on the first
    *_, ok = _track(pin, float(b.x[0]), float(b.y[0]), 10.0, 30.0)
    assert not ok[0]
    assert abs(pin.project(float(b.x[0]), float(b.y[0]), s_guess=10.0, window=64.0).s - (pin.length - 10.0)) < 1e-6


def test_path_project_tracked_and_batched_agree() -> None:
    """Path.project tracks up to TRACK_MAX_POINTS query points and searches larger batches:
    the same foot points either way (and the same as a PathSet holding the path)."""
    from sumo_pf.core.path import TRACK_MAX_POINTS
    from sumo_pf.core.pathset import PathSet

    p = Path.varying_curvature()
    rng = np.random.default_rng(2)
    n = 3 * TRACK_MAX_POINTS
    s0 = rng.uniform(0.0, p.length, n)
    q = p.evaluate(s0)
    e = rng.normal(0.0, 1.0, n)
    ax, ay = q.x - e * np.sin(q.psi), q.y + e * np.cos(q.psi)
    sg = np.clip(s0 + rng.normal(0.0, 2.0, n), 0.0, p.length)
    batch = p.project(ax, ay, s_guess=sg)
    ps = PathSet([p])
    for a in range(0, n, TRACK_MAX_POINTS):
        sl = slice(a, a + TRACK_MAX_POINTS)
        tr = p.project(ax[sl], ay[sl], s_guess=sg[sl])
        assert np.max(np.abs(tr.s - batch.s[sl])) < 1e-9 and np.max(np.abs(tr.e - batch.e[sl])) < 1e-9
        out = ps.project(np.zeros(TRACK_MAX_POINTS, dtype=np.intp), ax[sl], ay[sl], sg[sl], start=sg[sl])
        assert np.max(np.abs(out[0] - tr.s)) < 1e-9 and np.array_equal(out[7], tr.index)
