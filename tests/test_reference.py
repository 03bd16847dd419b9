"""Lane-true reference lines (sumo_pf.core.reference): on the lane where it is drivable,
the least departure the curvature limit needs where it is not."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from sumo_pf.core.params import Vehicle
from sumo_pf.core.path import Path
from sumo_pf.core.reference import reference_line

VEH = Vehicle()
R_VEH = 1.0 / VEH.kappa_bar  # the vehicle's minimum radius (point A) [m]
# the path's curvature limit: 90 % of gamma_max (sumo_pf.sumo.network.kappa_limit_for)
_t = math.tan(0.9 * VEH.gamma_max)
KL = _t / math.sqrt(VEH.l**2 + VEH.d**2 * _t**2)


def _bend(r: float, turn: float, lead: float = 60.0, step: float = 0.5) -> np.ndarray:
    """Straight, a left arc of radius r [m] turning ``turn`` [rad], straight; vertices every ``step`` m
    (as netconvert writes a curved edge's shape)."""
    pts = [(x, 0.0) for x in np.arange(-lead, 0.0, step)]
    pts += [(r * math.sin(a), r * (1 - math.cos(a))) for a in np.arange(0.0, turn, step / r)]
    cx, cy = r * math.sin(turn), r * (1 - math.cos(turn))
    pts += [(cx + u * math.cos(turn), cy + u * math.sin(turn)) for u in np.arange(0.0, lead + 1e-9, step)]
    return np.array(pts)


def _vertex_distance(p: Path, P: np.ndarray) -> np.ndarray:
    """Distance [m] of each vertex from the path (windowed projection along the route)."""
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    guess = chord * p.length / chord[-1]
    return np.abs(p.project(P[:, 0], P[:, 1], s_guess=guess, window=20.0).e)


def _true_kappa(p: Path) -> np.ndarray:
    """Curvature of the path's positions themselves (finite differences at 5 cm)."""
    q = p.evaluate(np.arange(0.0, p.length, 0.05))
    psi = np.unwrap(np.arctan2(np.diff(q.y), np.diff(q.x)))
    return np.diff(psi) / 0.05


def test_hairpin_of_1p5_min_radius_is_followed_on_its_centre_line() -> None:
    P = _bend(1.5 * R_VEH, math.pi)
    p = Path.from_lanes(P, KL)
    assert _vertex_distance(p, P).max() <= 0.02
    assert np.max(np.abs(p.kappa)) <= KL
    assert p.length == pytest.approx(120.0 + 1.5 * R_VEH * math.pi, rel=2e-3)  # nothing dropped


@pytest.mark.parametrize("turn_deg", [90.0, 120.0])
def test_sharp_bend_is_left_by_at_most_the_inner_tangent_arc(turn_deg: float) -> None:
    r, turn = 0.8 * R_VEH, math.radians(turn_deg)
    P = _bend(r, turn)
    p = Path.from_lanes(P, KL)
    dev = _vertex_distance(p, P)
    # the arc of the path's least radius 1/KL tangent to both straights leaves the drawn
    # arc (same tangents, radius r) by (1/KL - r)(1/cos(turn/2) - 1) at the apex; the
    # least-deviation path may do better (it can also swing wide), never worse.
    inner = (1.0 / KL - r) * (1.0 / math.cos(turn / 2) - 1.0)
    assert dev.max() <= inner + 0.02
    assert dev.max() > 0.05  # a radius below the limit cannot be driven on the line
    # the curvature bound holds on the positions themselves, not only on the stored kappa
    assert np.max(np.abs(_true_kappa(p))) <= KL * 1.05
    # local: more than 25 m from the bend the path is on the lane
    far = np.hypot(P[:, 0] - r * math.sin(turn / 2), P[:, 1] - r * (1 - math.cos(turn / 2))) > 25.0
    assert dev[far].max() <= 0.02


def _chord_distance(Z: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Distance [m] of each point Z from the polyline P (its nearest segment)."""
    A, AB = P[:-1], np.diff(P, axis=0)
    r = Z[:, None, :] - A[None]
    t = np.clip(np.einsum("ijk,jk->ij", r, AB) / np.einsum("jk,jk->j", AB, AB), 0.0, 1.0)
    return np.min(np.hypot(*(r - t[..., None] * AB[None]).transpose(2, 0, 1)), axis=1)


def _kink(phi: float, leg: float = 30.0) -> np.ndarray:
    """Two straight legs meeting at a corner of turn phi [rad] at the origin, vertices every
    metre (a sparse OSM shape: the lane is the chords)."""
    a = [(-leg + i, 0.0) for i in range(int(leg))] + [(0.0, 0.0)]
    b = [(u * math.cos(phi), u * math.sin(phi)) for u in np.arange(1.0, leg + 1e-9, 1.0)]
    return np.array(a + b)


@pytest.mark.parametrize("turn_deg", [6.0, 10.0, 14.0, 20.0, 30.0])
def test_kink_is_left_by_no_more_than_its_rounding_needs(turn_deg: float) -> None:
    # A corner of turn phi cannot be followed by a path of radius >= R = 1 / kappa_limit:
    # the least largest distance from the chords is R tan^2(phi / 4) (the arc tangent to
    # the legs shifted out by that same distance), the inner tangent arc leaves the corner
    # by R (1 / cos(phi / 2) - 1). Kinks whose least deviation fits the 1.5 cm band are
    # followed within 2 cm; sharper ones depart, between the two closed forms, locally.
    phi, R = math.radians(turn_deg), 1.0 / KL
    P = _kink(phi)
    p = Path.from_lanes(P, KL)
    q = p.evaluate(np.arange(0.0, p.length, 0.02))
    dev = _chord_distance(np.column_stack([q.x, q.y]), P)
    least, inner = R * math.tan(phi / 4) ** 2, R * (1 / math.cos(phi / 2) - 1)
    if least <= 0.015:
        assert dev.max() <= 0.02
    else:
        assert least - 1e-3 <= dev.max() <= inner + 2e-3
    assert np.max(np.abs(q.kappa)) <= KL
    far = np.hypot(q.x, q.y) > 8.0  # local: the legs are followed
    assert dev[far].max() <= 0.016


def test_departures_are_reported_with_the_needed_radius() -> None:
    r = 0.8 * R_VEH
    ref = reference_line(_bend(r, math.radians(120.0)), KL)
    assert len(ref.departures) == 1
    d = ref.departures[0]
    assert d.needed_radius == pytest.approx(r, rel=0.1)
    assert 0.05 < d.max_deviation <= (1 / KL - r) + 0.02
    straight = reference_line(_bend(3.0 * R_VEH, math.radians(90.0)), KL)
    assert straight.departures == ()


# ------------------------------------------------------------------ on SUMO nets built by tools/road_nets.py
def _road_nets():
    import importlib.util
    from pathlib import Path as _P

    spec = importlib.util.spec_from_file_location("road_nets", _P(__file__).parents[1] / "tools" / "road_nets.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_netconvert_hairpin_1p5_is_followed_on_its_lanes(tmp_path):
    from sumo_pf.sumo.network import load_network

    net = load_network(_road_nets().bend_net(tmp_path, 1.5 * R_VEH, 180.0))
    lp = net.lane_path(["in", "bend", "out"], 0)
    assert np.max(np.abs(lp.path_offset())) <= 0.02  # on the lane centre everywhere
    assert lp.sharp == ()
    assert lp.length == pytest.approx(lp.lane_length, rel=1e-3)  # nothing dropped or cut


def test_netconvert_switchback_0p8_departs_locally_and_is_flagged(tmp_path):
    from sumo_pf.sumo.network import load_network

    r, turn = 0.8 * R_VEH, math.radians(120.0)
    net = load_network(_road_nets().bend_net(tmp_path, r, 120.0))
    lp = net.lane_path(["in", "bend", "out"], 0)
    off = np.abs(lp.path_offset())
    inner = (1.0 / KL - r) * (1.0 / math.cos(turn / 2) - 1.0)
    assert 0.05 < off.max() <= inner + 0.02
    bend = lp.pieces[[p.edge_id for p in lp.pieces].index("bend")]
    far = (lp.path.s < bend.s_start - 25.0) | (lp.path.s > bend.s_start + r * turn + 25.0)
    assert off[far].max() <= 0.02
    (sh,) = lp.sharp
    assert sh.needed_radius == pytest.approx(r, rel=0.05) and sh.max_deviation == pytest.approx(off.max(), abs=0.02)


# ------------------------------------------------------------------ U-turn tighter than the car: keyhole turn
def _uturn_lanes(tmp_path, gap: float = 4.6) -> np.ndarray:
    """The lane centres of route east -> west on tools/road_nets.py's U-turn (lanes ``gap``
    m apart at y = 0 and y = gap, turning back at x = 100 m on two internal lanes)."""
    from sumo_pf.sumo.network import load_network

    net = load_network(_road_nets().uturn_net(tmp_path, gap=gap))
    seq = net.lane_sequence(["east", "west"], 0)
    return np.concatenate([np.asarray(lane.getShape(), float)[(1 if k else 0):] for k, (lane, *_) in enumerate(seq)])


def _positions(p: Path, step: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """s, x, y and the curvature of the positions themselves (heading differences) of a path."""
    q = p.evaluate(np.arange(0.0, p.length, step))
    psi = np.unwrap(np.arctan2(np.diff(q.y), np.diff(q.x)))
    return q.s, q.x, q.y, np.diff(psi) / step


def test_uturn_tighter_than_the_car_is_a_keyhole_turn_of_its_radius(tmp_path) -> None:
    from sumo_pf.core.reference import _RAMP
    from sumo_pf.core.turnaround import keyhole_excursion

    gap = 4.6
    P = _uturn_lanes(tmp_path, gap)
    y0, y1 = P[0, 1], P[-1, 1]
    assert y1 - y0 == pytest.approx(gap, abs=0.01) and 2.0 / KL > gap  # tighter than the car
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the turn is built: no "no path" warning
        r = reference_line(P, KL)
        path = Path.from_lanes(P, KL)  # as sumo_pf.sumo.network builds a route's path
    s, x, y, k = _positions(path)
    # the curvature of the positions stays within the limit: the cubic spline through
    # samples h ~ 0.5 m apart rounds each corner of the curvature profile (its rate jumps
    # by KL / _RAMP there) by less than a quarter of a step's change, (KL / _RAMP) h / 4
    h = float(np.median(np.diff(r.s)))
    assert np.max(np.abs(k)) <= KL + (KL / _RAMP) * h / 4.0
    assert np.max(np.abs(path.kappa)) <= KL
    # C2: the curvature changes at the construction's rate KL / _RAMP, never jumps (a jump
    # between arcs of +-KL would be 2 KL in one 5 cm step)
    assert np.max(np.abs(np.diff(k))) <= 2.0 * (KL / _RAMP) * 0.05
    # it reaches beyond each lane by the closed form 2R(1 - cos alpha), R = 1/KL, exactly:
    # the clothoids add nothing (the farthest point lies on the middle arc, whose centre
    # is on the mid-line; see sumo_pf.core.turnaround), up to the path's interpolation
    closed = keyhole_excursion(gap, 1.0 / KL)
    assert closed == pytest.approx(1.0 / KL - gap / 2.0, rel=1e-12)
    assert y0 - y.min() == pytest.approx(closed, abs=0.01)
    assert y.max() - y1 == pytest.approx(closed, abs=0.01)
    # from the drawn lanes: that, and more where the internal lanes' chords cut inside the
    # lanes' half circle (its middle arc runs at R from their centre, the chords no
    # farther than r_in from it)
    dev = _chord_distance(np.column_stack([x, y]), P)
    centre = np.array([[100.0, 0.5 * (y0 + y1)]])  # where the straight lanes end, on the mid-line
    r_in = float(_chord_distance(centre, P)[0])
    assert closed - 0.01 <= dev.max() <= 1.0 / KL - r_in + 0.01
    # it is the vehicle's turn, not the lane's: a full-radius loop (x beyond the lanes' tip)
    assert x.max() > P[:, 0].max() + 0.5
    # back on the lane centres before and after the turn: on the straight lanes away from it
    away = x < P[:, 0].max() - 2.0 / KL - 4.0 * _RAMP
    assert np.all(np.minimum(np.abs(y[away] - y0), np.abs(y[away] - y1)) <= 0.02)
    assert np.hypot(x[-1] - P[-1, 0], y[-1] - P[-1, 1]) <= 0.02
    # reported: one departure there, of the closed form's size
    (dep,) = r.departures
    assert dep.max_deviation == pytest.approx(dev.max(), abs=0.02) and dep.needed_radius == pytest.approx(gap / 2, abs=0.01)


def test_right_hand_uturn_gives_the_mirrored_keyhole_turn(tmp_path) -> None:
    P = _uturn_lanes(tmp_path)
    left = reference_line(P, KL)
    right = reference_line(P * np.array([1.0, -1.0]), KL)
    np.testing.assert_allclose(right.x, left.x, atol=1e-9)
    np.testing.assert_allclose(right.y, -left.y, atol=1e-9)
    np.testing.assert_allclose(right.kappa, -left.kappa, atol=1e-9)
    assert np.min(right.kappa) < -0.99 * KL and np.max(right.kappa) > 0.99 * KL  # both ways: a keyhole


@pytest.mark.parametrize("phi_deg", [9.0, 10.0, 11.0])
def test_kink_apex_between_samples_stays_within_2cm(phi_deg: float) -> None:
    """A corner of 9-11 deg can be followed within 2 cm at the curvature limit (R tan^2(phi/4)
    is 1.0-1.1 cm); the apex is a lane vertex that falls anywhere between two samples of
    the path, where the samples alone would not see how far the path cuts it."""
    a = math.radians(phi_deg)
    for shift in np.linspace(0.0, 0.5, 6):  # the apex at every place between two samples
        L0 = 40.0 + shift
        P = np.array([[0.0, 0.0], [L0, 0.0], [L0 + 40.0 * math.cos(a), -40.0 * math.sin(a)]])
        p = Path.from_lanes(P, KL)
        q = p.evaluate(np.arange(0.0, p.length, 0.02))
        assert np.hypot(q.x - L0, q.y).min() <= 0.02
        assert np.max(np.abs(_true_kappa(p))) <= KL * 1.05


def test_uturn_onto_a_lane_not_antiparallel_keeps_the_warning() -> None:
    """The keyhole turn needs a clean antiparallel pair of straight lanes: with the way back
    5 deg off, the former behaviour stays (one warning that the window has no solution)."""
    turn = np.array([[0.0, 0.0], [100.0, 0.0], [101.72, 1.15], [102.3, 2.3], [101.72, 3.45], [100.0, 4.6]])
    a = math.radians(5.0)
    P = np.vstack([turn, turn[-1] + 100.0 * np.array([-math.cos(a), math.sin(a)])])
    with pytest.warns(UserWarning, match="no path within"):
        r = reference_line(P, KL)
    assert all(d.max_deviation < 1.0 for d in r.departures)  # no loop of the vehicle's radius
    # and the antiparallel one is the keyhole turn, without the warning
    Q = np.vstack([turn, [[0.0, 4.6]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (dep,) = reference_line(Q, KL).departures
    assert dep.max_deviation > 1.0 / KL - 2.3 - 0.01


def test_max_filter_equals_scipy_maximum_filter1d():
    """The numpy running maximum equals scipy.ndimage.maximum_filter1d (mode "nearest") on
    random inputs: window 1 to beyond twice the length, lengths 1 to 300, ties (the
    reference fit's 1/16 masks), and the window's edge at the borders."""
    from scipy.ndimage import maximum_filter1d

    from sumo_pf.core.reference import _max_filter

    rng = np.random.default_rng(3)
    for k in range(2000):
        n = int(rng.integers(1, 300))
        x = rng.normal(size=n) if k % 2 else np.where(rng.random(n) < 0.05, 16.0, 1.0)
        size = int(rng.integers(0, 2 * n + 3)) * 2 + 1 if k % 3 else 2 * int(rng.integers(0, 4)) + 1
        got = _max_filter(x, size)
        np.testing.assert_array_equal(got, maximum_filter1d(x, size=size, mode="nearest"))
    # the borders: a peak at either end reaches exactly r points in
    x = np.zeros(20)
    x[0], x[-1] = 1.0, 2.0
    np.testing.assert_array_equal(_max_filter(x, 7), [1.0] * 4 + [0.0] * 12 + [2.0] * 4)


def test_window_lp_solution_is_linprogs(monkeypatch):
    """The window programs' HiGHS call (_linprog: scipy's HiGHS binding without linprog's
    per-column marginals loop) returns linprog's highs-ds solution bit for bit, and None
    exactly where linprog's status is not 0 (a window without a solution)."""
    from scipy.optimize import linprog
    from scipy.sparse import csc_array

    import sumo_pf.core.reference as R
    from sumo_pf.core._lapack import HIGHS_DS_OPTIONS

    calls = []
    direct = R._linprog

    def both(c, A, b, bnd):
        got = direct(c, A, b, bnd)
        indptr, indices, data, shape = A
        A_ub = csc_array((data, indices, indptr), shape=shape)
        # the compressed columns are scipy's own (sorted, no duplicates)
        canon = A_ub.copy()
        canon.sum_duplicates()
        canon.sort_indices()
        np.testing.assert_array_equal(canon.indices, indices)
        res = linprog(c, A_ub=A_ub, b_ub=b, bounds=bnd, method="highs-ds", options=dict(HIGHS_DS_OPTIONS))
        want = np.asarray(res.x) if res.status == 0 and res.x is not None else None
        calls.append(got is None)
        assert (got is None) == (want is None)
        if got is not None:
            np.testing.assert_array_equal(got, want)
        return got

    monkeypatch.setattr(R, "_linprog", both)
    for r in (0.5 * R_VEH, 0.8 * R_VEH):  # junction turns tighter than the car
        reference_line(_bend(r, math.pi / 2, lead=30.0), KL)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # a turn tighter than the car with the departure bounded to 5 cm: no solution
        reference_line(_bend(0.5 * R_VEH, math.pi / 2, lead=30.0), KL, max_departure=0.05)
    assert any(calls) and not all(calls)


def test_distance_beyond_is_exact_above_its_threshold():
    """_distance_beyond equals _distance bit for bit wherever that exceeds the threshold,
    and elsewhere lies between the exact distance and the threshold (so comparisons with
    the threshold and the values above it are _distance's)."""
    from sumo_pf.core.reference import _distance, _distance_beyond

    rng = np.random.default_rng(8)
    for _ in range(200):
        m = int(rng.integers(3, 200))
        X = np.cumsum(rng.normal(size=(m, 2)) * [1.0, 0.3] + [0.5, 0.0], axis=0)
        near = np.clip(np.arange(m) + rng.integers(-1, 2, m), 0, m - 2) if rng.random() < 0.5 else None
        Z = X + rng.normal(scale=rng.choice([0.005, 0.05, 0.5]), size=X.shape)
        k, thr = int(rng.integers(0, 6)), float(rng.choice([0.0, 0.015, 0.1]))
        exact = _distance(X, Z, k, near)
        got = _distance_beyond(X, Z, k, thr, near)
        above = exact > thr
        np.testing.assert_array_equal(got[above], exact[above])
        assert np.all(got[~above] >= exact[~above]) and np.all(got[~above] <= thr)


def test_scipy_routines_loaded_alone_are_scipys_bit_for_bit():
    """The reference line's scipy routines from their compiled modules alone (core/_lapack:
    no scipy package import) give the public functions' results bit for bit: the natural
    cubic spline's derivatives at its knots (CubicSpline), the banded Cholesky solve
    (solveh_banded), the k-d tree (cKDTree)."""
    from scipy.interpolate import CubicSpline
    from scipy.linalg import solveh_banded
    from scipy.spatial import cKDTree

    from sumo_pf.core._lapack import kd_tree, natural_spline_derivatives, solveh_banded_upper

    rng = np.random.default_rng(7)
    cases = [(np.cumsum(rng.uniform(0.01, 1.0, n)), rng.normal(size=(n, 2)) * scale)
             for n in (3, 4, 7, 60, 2500) for scale in (1e-3, 1.0, 300.0)]
    p = Path.from_lanes(_bend(0.5 * R_VEH, math.pi / 2, lead=30.0), KL)  # a reference line's own points
    cases.append((p.s, np.column_stack([p.x, p.y])))
    for x, y in cases:
        cs = CubicSpline(x, y, axis=0, bc_type="natural")
        d1, d2 = natural_spline_derivatives(x, y)
        np.testing.assert_array_equal(d1, cs(x, 1))
        np.testing.assert_array_equal(d2, cs(x, 2))
        assert np.array_equal(np.signbit(d1), np.signbit(cs(x, 1)))
    for m in (5, 80, 3000):
        ab = np.zeros((3, m))
        ab[0, 2:], ab[1, 1:], ab[2] = rng.normal(size=m - 2), rng.normal(size=m - 1), 6.0 + rng.random(m)
        b = rng.normal(size=(m, 2))
        np.testing.assert_array_equal(solveh_banded_upper(ab, b), solveh_banded(ab, b, lower=False,
                                                                                 check_finite=False))
    with pytest.raises(np.linalg.LinAlgError):
        solveh_banded_upper(np.array([[0.0, 0.0, 5.0], [0.0, 5.0, 5.0], [1.0, 1.0, 1.0]]), np.ones((3, 2)))
    pts = rng.normal(size=(400, 2)) * 20.0
    tree = kd_tree(pts)
    assert isinstance(tree, cKDTree)
    np.testing.assert_array_equal(tree.query_pairs(3.0, output_type="ndarray"),
                                  cKDTree(pts).query_pairs(3.0, output_type="ndarray"))


def test_lane_true_path_build_imports_no_scipy_package():
    """Building a lane-true path with a departure (window LPs), its certificate and a global
    projection imports none of scipy's linalg / interpolate / optimize / spatial packages
    (about 1 s of CPU at a run's start): only their compiled modules (core/_lapack); the
    build and its certificate not even the k-d tree's (0.3 s: it imports scipy.sparse),
    which only a global projection loads."""
    import subprocess
    import sys

    code = ("import math, sys\n"
            "import numpy as np\n"
            "from sumo_pf.core.path import Path\n"
            "t = np.linspace(0.0, math.pi / 2, 40)\n"
            "xy = np.vstack([np.column_stack([np.linspace(-30, 0, 31), np.zeros(31)]),\n"
            "                np.column_stack([2.0 * np.sin(t), 2.0 - 2.0 * np.cos(t)])[1:],\n"
            "                np.column_stack([np.full(30, 2.0), 2.0 + np.arange(1, 31)])])\n"
            "p = Path.from_lanes(xy, 0.2)\n"
            "p._certificate()\n"
            "print('scipy.spatial._ckdtree' in sys.modules, 'scipy.sparse' in sys.modules)\n"
            "p.project(np.array([1.0]), np.array([5.0]))\n"
            "print(sorted(m for m in ('scipy.linalg', 'scipy.interpolate', 'scipy.optimize', 'scipy.spatial')\n"
            "             if m in sys.modules), float(np.max(np.abs(p.kappa))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[:3] == ["False", "False", "[]"], out
    assert float(out[3]) <= 0.2 + 1e-9  # (the bend is sharper than the limit: a departure was solved)


@pytest.mark.parametrize("layout", ["missing", "changed"])
def test_public_scipy_fallback_gives_the_fast_paths_line(monkeypatch, layout):
    """Where scipy's compiled modules are not the layout core/_lapack expects (another scipy
    version: a module not found, or one whose routines take other arguments), the public
    functions (solveh_banded, CubicSpline, linprog highs-ds, cKDTree) are called instead,
    and the lane-true path, its certificate and a global projection equal the fast path's
    bit for bit (a junction turn tighter than the car: the window LPs are solved)."""
    import scipy.interpolate
    import scipy.linalg
    import scipy.optimize
    import scipy.spatial

    import sumo_pf.core._lapack as L

    P = _bend(0.5 * R_VEH, math.pi / 2, lead=30.0)

    def build() -> tuple[np.ndarray, ...]:
        p = Path.from_lanes(P, KL)
        pr = p.project(np.array([3.0, -20.0]), np.array([4.0, 0.5]))
        return (p.s, p.x, p.y, p.psi, p.kappa, p.dkappa, np.asarray(p._certificate()), pr.s, pr.e)

    fast = build()
    public = {"linalg": scipy.linalg, "interpolate": scipy.interpolate, "optimize": scipy.optimize,
              "spatial": scipy.spatial}
    names = {"linalg": "solveh_banded", "interpolate": "CubicSpline", "optimize": "linprog", "spatial": "cKDTree"}
    called: dict[str, int] = dict.fromkeys(names, 0)
    for key, mod in public.items():
        orig = getattr(mod, names[key])

        def counted(*a, _orig=orig, _key=key, **k):
            called[_key] += 1
            return _orig(*a, **k)

        monkeypatch.setattr(mod, names[key], counted)

    class Changed:  # a module whose routines exist but take other arguments
        kHighsInf = math.inf

        def __getattr__(self, name):
            def routine(*a, **k):
                raise TypeError(f"{name}() got an unexpected keyword argument")
            return routine

    monkeypatch.setattr(L, "extension", lambda name: None if layout == "missing" else Changed())
    slow = build()
    assert all(n > 0 for n in called.values()), called  # every routine took the public call
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a, b)
    assert float(np.max(np.abs(fast[4]))) <= KL + 1e-9  # (a departure was solved: the LPs ran)


def test_certificate_near_pairs_are_the_kd_trees(monkeypatch):
    """The certificate's near pairs (projection.near_pairs: a sweep over index offsets, no
    k-d tree module at a run's start) are cKDTree.query_pairs' pairs in the arc band it
    reads, boundary included (points exactly CLEAR_MAX apart on a straight line); the
    tree branch (a band too wide to sweep) gives the same pairs, and the certificate of a
    lane-true path is the one computed from the tree's pairs bit for bit."""
    from scipy.spatial import cKDTree

    import sumo_pf.core.projection as PR

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 200.0, 0.5)
    loops = 60.0 * np.linspace(0.0, 4.0 * math.pi, 900)
    cases = [(t, t.copy(), np.zeros_like(t)),  # exact distances of 8 m between points 16 apart
             (np.cumsum(rng.uniform(0.05, 0.5, 900)), 6.0 * np.cos(loops / 60.0) + rng.normal(0, 0.01, 900),
              6.0 * np.sin(loops / 60.0))]  # a tight loop passing itself: pairs far apart in s
    for sd, xd, yd in cases:
        want = {tuple(p) for p in cKDTree(np.column_stack([xd, yd])).query_pairs(PR.CLEAR_MAX)
                if PR.LEVELS[0] <= sd[p[1]] - sd[p[0]] <= PR.REACH}
        i, j = PR.near_pairs(sd, xd, yd, PR.CLEAR_MAX, PR.LEVELS[0], PR.REACH)
        got = set(zip(i.tolist(), j.tolist()))
        assert len(got) == i.size and got == want and want
        if sd[1] - sd[0] == 0.5:
            assert (0, 16) in got  # 8 m exactly: inclusive like the tree's
    p = Path.from_lanes(_bend(0.5 * R_VEH, math.pi, lead=30.0), KL)  # a U-turn: both sides near
    sweep = PR.certificate(p.s, p.x, p.y, p.psi, p.kappa, p.dkappa)
    monkeypatch.setattr(PR, "_SWEEP_MAX", 0)  # the tree branch
    tree = PR.certificate(p.s, p.x, p.y, p.psi, p.kappa, p.dkappa)
    np.testing.assert_array_equal(sweep, tree)
