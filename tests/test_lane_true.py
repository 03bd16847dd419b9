"""Lane-true measures (lane_dev, path_dev) on a real lane path: the per-piece segment cache
and the loop's one-call form give exactly what the plain polyline distance gives."""

from __future__ import annotations

import numpy as np

from sumo_pf.sumo.egos import EgoArrays
from sumo_pf.sumo.network import _signed_distance, load_network
from sumo_pf.sumo.scenario import bundled_config


def _urban_path():
    net = load_network(bundled_config("urban").parent / "urban.net.xml")
    return net.lane_path(["w0_c00", "c00_c10", "c10_c20", "c20_e0"], 0)


def _plain(lp, x, y, s):
    """lane_offset as it was: the polyline distance to the piece at s, point by point."""
    pj = lp.piece_index(s)
    return np.array([_signed_distance(lp.shapes[int(j)], np.array([xx]), np.array([yy]))[0]
                     for j, xx, yy in zip(pj, x, y)])


def test_lane_offset_equals_the_polyline_distance_exactly():
    lp = _urban_path()
    rng = np.random.default_rng(3)
    s = np.sort(rng.uniform(0.0, lp.length, 400))
    p = lp.path.evaluate(s)
    off = rng.uniform(-2.5, 2.5, s.size)  # points left and right of the path
    x, y = p.x - off * np.sin(p.psi), p.y + off * np.cos(p.psi)
    np.testing.assert_array_equal(lp.lane_offset(x, y, s), _plain(lp, x, y, s))
    np.testing.assert_array_equal(lp.lane_offset(x, y, s), lp.lane_offset(x, y, s))  # cached = first call
    # one point at a time (the one-ego step) and a scalar input
    for k in (0, 123, 399):
        assert lp.lane_offset(x[k:k + 1], y[k:k + 1], s[k:k + 1])[0] == _plain(lp, x, y, s)[k]
    assert float(lp.lane_offset(x[5], y[5], s[5])) == _plain(lp, x, y, s)[5]
    # the sign: a point left of the lane centre is > 0 (the path runs on the centre here)
    straight = (np.abs(p.kappa) < 1e-6) & (np.abs(lp.path_offset(s)) < 1e-3)
    assert np.all(np.sign(lp.lane_offset(x, y, s)[straight & (np.abs(off) > 0.1)])
                  == np.sign(off[straight & (np.abs(off) > 0.1)]))


def test_loop_form_equals_lane_offset_and_path_offset():
    lp = _urban_path()
    s = np.array([10.0, 200.0, lp.length - 1.0])
    p = lp.path.evaluate(s)
    x, y = p.x + 0.3, p.y - 0.2
    for k in range(3):
        ld, pd = EgoArrays._lane_true_one(lp, x[k:k + 1], y[k:k + 1], s[k:k + 1])
        assert ld[0] == lp.lane_offset(x[k:k + 1], y[k:k + 1], s[k:k + 1])[0]
        assert pd is not None and pd[0] == lp.path_offset(s[k:k + 1])[0]
        ld2, none = EgoArrays._lane_true_one(lp, x[k:k + 1], y[k:k + 1], s[k:k + 1], path=False)
        assert none is None and ld2[0] == ld[0]
    ld, pd = EgoArrays._lane_true_one(lp, x, y, s)
    np.testing.assert_array_equal(ld, lp.lane_offset(x, y, s))
    np.testing.assert_array_equal(pd, lp.path_offset(s))


def test_all_pieces_at_once_equal_each_piece_alone_exactly():
    """_segments_distance (many egos on many lanes in one pass) gives _segment_distance of
    each point from its own piece, bit for bit: pieces of 2 to the most segments, points
    near and far, left and right, beyond the ends, and on a vertex (a tie of two segments)."""
    from sumo_pf.sumo.network import _segment_distance, _segments_distance

    net = load_network(bundled_config("urban").parent / "urban.net.xml")
    lps = [net.lane_path(r, 0) for r in (["w0_c00", "c00_c10", "c10_c20", "c20_e0"],
                                         ["w1_c01", "c01_c11", "c11_c12", "c12_c22", "c22_e2"])]
    segs = [lp._segments(j) for lp in lps for j in range(len(lp.pieces))]
    counts = sorted({len(sg[2]) for sg in segs})
    assert counts[-1] >= 2 * counts[0]  # short and long tables padded together
    rng = np.random.default_rng(7)
    row = rng.integers(0, len(segs), 600)
    A = np.array([segs[r][0][rng.integers(0, len(segs[r][2]))] for r in row])
    x = A[:, 0] + rng.normal(0.0, 3.0, row.size) * (rng.random(row.size) < 0.9)  # 10 %: on a vertex
    y = A[:, 1] + rng.normal(0.0, 3.0, row.size) * (rng.random(row.size) < 0.9)
    x[:20] += 500.0  # far from every lane
    got = _segments_distance(segs, x, y, row)
    want = np.array([_segment_distance(segs[r], x[i:i + 1], y[i:i + 1])[0] for i, r in enumerate(row)])
    np.testing.assert_array_equal(got, want)
    assert np.any(want > 0) and np.any(want < 0)
