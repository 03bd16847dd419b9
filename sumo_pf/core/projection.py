"""The one warm-started foot-point projection of Path, PathSet and the step loop.

A query is a point A, the path it belongs to (``pid`` in a :class:`~sumo_pf.core.pathset.PathSet`,
whose sample tables are concatenated) and a warm start ``s_guess`` [m]: the answer is the
closest point D of the path within the search *window* [s_guess - window, s_guess + window]
(the window keeps D on its branch of a self-approaching path), with the global search when
the window loses it (:func:`warm_project`).

Incremental tracking (the fast path). Between two steps of a loop the foot point moves by a
known amount, so Newton's method on (A - P(s)) . t(s) = 0 from the predicted arc length
(``start``) converges in two or three steps on the local segment. Its zero s* is kept only
when it is *certified* to be the window's optimum; every other query goes to the window
search (chord search over the whole window, then Newton), so the result never depends on
the prediction. With d = |A - D|, the certificate of one level rho (:data:`LEVELS`) is:

* near part, arc distance < a = rho + delta from s*: the largest |kappa| there, k, satisfies
  k (d + a) < 0.8. Then d/ds of (A - P) . t is -(1 - kappa e') with |e'| <= d + a, negative
  throughout (0.8 leaves room for the interpolants' inconsistency), so s* is the only zero
  and the closest point there;
* far part, arc distance in [a, :data:`REACH`]: a precomputed clearance c (the least distance
  between curve points delta = :data:`DELTA` apart in s and at arc distance in [rho, REACH],
  minus what lies between such points and the sagitta of the chords the window search uses)
  satisfies c > 2 d: every far point is farther than d from A;
* D is not on a window edge inside the path (there the window may have lost D) and
  2 window + delta <= REACH.

A teleport, a moveTo from outside or a jump onto a nearby branch breaks one of these (a
distance jump fails the clearance, a far jump ends on a window edge), so those go to the
window search and, if the window lost D, to the global search. Plain-float tracking
(:func:`track_one`) serves a handful of egos, the numpy version (:func:`track`) many; the two
do the same arithmetic (tested equal). Pure numpy + scipy.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import TYPE_CHECKING, Any, Callable

import numpy as np


if TYPE_CHECKING:
    from .pathset import PathSet

__all__ = ["LEVELS", "DELTA", "REACH", "CLEAR_MAX", "SCALAR_MAX", "certificate", "near_pairs", "track", "track_one",
           "window_search", "warm_project", "warm_project_one"]

#: near-region radii rho [m] of the certificate (one must pass): a small one for tight
#: turns (near convexity), a larger one for offsets on wide curves (far clearance)
LEVELS = (1.5, 4.0)
#: spacing [m] (in s) of the curve points the clearance is computed on
DELTA = 0.5
#: far points are counted up to this arc distance [m]: certifies windows up to (REACH - DELTA) / 2
REACH = 130.0
#: clearances are computed up to this distance [m]; |A - D| < CLEAR_MAX / 2 can be certified
CLEAR_MAX = 8.0
#: bound on |dP/ds| of the interpolated curve, for chord <= SPEED_BOUND * arc
SPEED_BOUND = 1.2
#: largest k (d + a) the near part accepts
NEAR_LIMIT = 0.8
#: Newton steps of the tracker; a query not converged after them goes to the window search
TRACK_ITERS = 5
#: Up to this many points, tracking runs point by point on Python floats (numpy's
#: per-call overhead dominates for a handful of vehicles): the default of direct callers
#: (``floats=None``); the step loop decides for all its parts at once and passes ``floats``
#: (:data:`sumo_pf.sumo.loop.SMALL_MAX`)
SCALAR_MAX = 6
_CONVERGED = 1e-10  # |Newton step| [m] accepted as converged (the next step is ~1e-20 m)


def _quintic(h: Any, t: Any, x0: Any, x1: Any, y0: Any, y1: Any, p0: Any, p1: Any, k0: Any, k1: Any,
             c0: Any, s0: Any, c1: Any, s1: Any) -> tuple[Any, Any, Any]:
    """The quintic Hermite of one segment (length h, t in [0, 1]): value, h*tangent and
    h^2*kappa*normal matched at both ends, so C2; psi from the cubic Hermite of the heading.
    Elementwise arithmetic: numpy arrays and Python floats alike (c, s: cos/sin of p)."""
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    t5 = t4 * t
    H0 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5
    H1 = t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5
    H2 = 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5)
    H3 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5
    H4 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5
    H5 = 0.5 * (t3 - 2.0 * t4 + t5)
    hh = h * h
    x = (H0 * x0 + H3 * x1 + h * (H1 * c0 + H4 * c1)
         - hh * (H2 * k0 * s0 + H5 * k1 * s1))
    y = (H0 * y0 + H3 * y1 + h * (H1 * s0 + H4 * s1)
         + hh * (H2 * k0 * c0 + H5 * k1 * c1))
    psi = ((2 * t3 - 3 * t2 + 1) * p0 + (-2 * t3 + 3 * t2) * p1
           + h * ((t3 - 2 * t2 + t) * k0 + (t3 - t2) * k1))
    return x, y, psi


def _hermite(S: Any, X: Any, Y: Any, PSI: Any, K: Any, DK: Any, H: Any, s: Any, i: Any,
             cos: Callable[[Any], Any] = np.cos, sin: Callable[[Any], Any] = np.sin) -> tuple[Any, Any, Any, Any, Any]:
    """Interpolate the sample table (S, X, Y, PSI, K, DK; H = segment lengths) on
    segment i at (already clipped) s. Shared by Path and PathSet (same arithmetic);
    with ``cos=math.cos, sin=math.sin`` it also runs on Python floats and lists."""
    h = H[i]
    t = (s - S[i]) / h
    p0, p1 = PSI[i], PSI[i + 1]
    k0, k1 = K[i], K[i + 1]
    x, y, psi = _quintic(h, t, X[i], X[i + 1], Y[i], Y[i + 1], p0, p1, k0, k1, cos(p0), sin(p0), cos(p1), sin(p1))
    kappa = k0 + t * (k1 - k0)
    dk = DK[i] + t * (DK[i + 1] - DK[i])
    return x, y, psi, kappa, dk


def _foot_step(ax: Any, ay: Any, s: Any, x: Any, y: Any, psi: Any, k: Any, lo_s: Any, hi_s: Any) -> Any:
    """One Newton step on (A - P(s)) . t(s) = 0 from the path point (x, y, psi, k) at s,
    clipped to [lo_s, hi_s]. Shared by Path and PathSet."""
    c, sn = np.cos(psi), np.sin(psi)
    rx, ry = ax - x, ay - y
    f = rx * c + ry * sn
    e = -rx * sn + ry * c
    # d/ds of f is -(1 - kappa e); keep the step sane inside the centre of curvature.
    den = np.maximum(1.0 - k * e, 0.2)
    return np.clip(s + f / den, lo_s, hi_s)


def _chord(S: Any, X: Any, Y: Any, H: Any, ax: Any, ay: Any, seg: Any, lo_s: Any,
           hi_s: Any) -> tuple[Any, Any, Any]:
    """Best chord point over candidate segments seg (n, m; -1 = none) of a sample
    table; returns (s_init, dist2, segment) with the chord parameter restricted to [lo_s, hi_s]."""
    valid = seg >= 0
    sg = np.where(valid, seg, 0)
    x0, y0 = X[sg], Y[sg]
    dx, dy = X[sg + 1] - x0, Y[sg + 1] - y0
    L2 = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = ((ax[:, None] - x0) * dx + (ay[:, None] - y0) * dy) / L2
    t = np.where(L2 > 0.0, t, 0.0)
    h = H[sg]
    tlo = np.clip((lo_s[:, None] - S[sg]) / h, 0.0, 1.0)
    thi = np.clip((hi_s[:, None] - S[sg]) / h, 0.0, 1.0)
    t = np.clip(t, tlo, thi)
    px, py = x0 + t * dx - ax[:, None], y0 + t * dy - ay[:, None]
    d2 = np.where(valid, px * px + py * py, np.inf)
    j = np.argmin(d2, axis=1)
    r = np.arange(seg.shape[0])
    k = sg[r, j]
    return S[k] + t[r, j] * h[r, j], d2[r, j], k


#: largest number of point pairs near_pairs tests before it takes the k-d tree instead
_SWEEP_MAX = 20_000_000
_BLOCK = 16  # consecutive points per bounding box in near_pairs


def near_pairs(sd: np.ndarray, xd: np.ndarray, yd: np.ndarray, r: float, gap_min: float,
               gap_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i < j, of the points (xd, yd) [m] at arc lengths sd [m]
    (increasing) no farther than r [m] apart, among those gap_min <= sd[j] - sd[i] <= gap_max:
    the pairs of ``cKDTree.query_pairs(r)`` in that band (its test: (xi - xj)^2 + (yi - yj)^2
    <= r^2), in another order. Bounding boxes of runs of consecutive points prune the pairs
    (a box distance never exceeds its points' one in floating point either), which spares
    the run the k-d tree's module (0.3 s to import: scipy.sparse); the tree where too many
    pairs remain (a path folded onto itself many times)."""
    n, B = sd.size, _BLOCK
    starts = np.arange(0, n, B)
    last = np.minimum(starts + B, n) - 1
    nb = starts.size
    x0, x1 = np.minimum.reduceat(xd, starts), np.maximum.reduceat(xd, starts)
    y0, y1 = np.minimum.reduceat(yd, starts), np.maximum.reduceat(yd, starts)
    s0, s1 = sd[starts], sd[last]
    r2 = r * r
    ca: list[np.ndarray] = []
    for d in range(nb):  # box pairs (a, a + d) whose arc ranges and boxes can hold a pair
        a = np.arange(nb - d)
        b = a + d
        reach = s0[b] - s1[a] <= gap_max
        if not reach.any():  # (s0[a + d] - s1[a] only grows with d)
            break
        gx = np.maximum(np.maximum(x0[b] - x1[a], x0[a] - x1[b]), 0.0)
        gy = np.maximum(np.maximum(y0[b] - y1[a], y0[a] - y1[b]), 0.0)
        ok = reach & (s1[b] - s0[a] >= gap_min) & (gx * gx + gy * gy <= r2)
        ca.append(np.column_stack([a[ok], b[ok]]))
    cand = np.concatenate(ca) if ca else np.zeros((0, 2), dtype=np.intp)
    if cand.shape[0] * B * B > _SWEEP_MAX:
        from ._lapack import kd_tree

        pairs = kd_tree(np.column_stack([xd, yd])).query_pairs(r, output_type="ndarray")
        i, j = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
        gap = sd[j] - sd[i]
        keep = (gap >= gap_min) & (gap <= gap_max)
        return i[keep], j[keep]
    off = np.arange(B)
    i = (starts[cand[:, 0]][:, None, None] + off[None, :, None]) + 0 * off[None, None, :]
    j = (starts[cand[:, 1]][:, None, None] + off[None, None, :]) + 0 * off[None, :, None]
    i, j = i.ravel(), j.ravel()
    valid = (i < j) & (j < n)
    i, j = i[valid], j[valid]
    dx = xd[i] - xd[j]
    dy = yd[i] - yd[j]
    gap = sd[j] - sd[i]
    keep = (dx * dx + dy * dy <= r2) & (gap >= gap_min) & (gap <= gap_max)
    return i[keep], j[keep]


def certificate(s: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray, kappa: np.ndarray,
                dkappa: np.ndarray) -> np.ndarray:
    """Per-segment tables of one path's certificate: shape (2 len(LEVELS), n) with rows
    (clearance [m], near |kappa| bound [1/m]) per level; column i is segment i (the last
    column, no segment, never certifies)."""
    n = s.size
    h = np.diff(s)
    sub = np.maximum(np.ceil(h / DELTA).astype(np.intp), 1)
    seg = np.repeat(np.arange(n - 1), sub)
    first = np.cumsum(sub) - sub  # dense index of each segment's first point
    frac = (np.arange(seg.size) - np.repeat(first, sub)) / np.repeat(sub, sub)
    sd = np.append(s[seg] + frac * h[seg], s[-1])
    segd = np.append(seg, n - 2)
    xd, yd, *_ = _hermite(s, x, y, psi, kappa, dkappa, h, sd, segd)
    kabs = np.abs(kappa)
    sag = 0.25 * float(np.max(h * h * np.maximum(kabs[:-1], kabs[1:])))  # chord vs curve (window search)
    i, j = near_pairs(sd, xd, yd, CLEAR_MAX, min(LEVELS), REACH)
    gap = np.abs(sd[i] - sd[j])
    dist = np.hypot(xd[i] - xd[j], yd[i] - yd[j])
    out = np.zeros((2 * len(LEVELS), n))
    ends = np.append(first[1:], sd.size - 1)  # dense index of each segment's last point
    for lv, rho in enumerate(LEVELS):
        c = np.full(sd.size, CLEAR_MAX)
        far = (gap >= rho) & (gap <= REACH)
        np.minimum.at(c, i[far], dist[far])
        np.minimum.at(c, j[far], dist[far])
        cseg = np.minimum(np.minimum.reduceat(c, first), c[ends])
        out[2 * lv, :-1] = cseg - SPEED_BOUND * DELTA - 2.0 * sag
        a = rho + DELTA
        lo = np.maximum(np.searchsorted(s, s[:-1] - a, side="right") - 1, 0)
        hi = np.minimum(np.searchsorted(s, s[1:] + a, side="left"), n - 1)
        km = kabs[lo].copy()
        for k in range(1, int(np.max(hi - lo)) + 1):
            km = np.maximum(km, kabs[np.minimum(lo + k, hi)])
        out[2 * lv + 1, :-1] = km
    return out


def _certified(cert: np.ndarray, g: Any, d: Any, window: float) -> Any:
    """True where the tracked foot point on segment g at distance d is certified (arrays)."""
    ok = np.zeros(np.shape(d), dtype=bool)
    if 2.0 * window + DELTA > REACH:
        return ok
    for lv, rho in enumerate(LEVELS):
        ok |= (cert[2 * lv, g] > 2.0 * d + 1e-9) & (cert[2 * lv + 1, g] * (d + rho + DELTA) < NEAR_LIMIT)
    return ok


def track(ps: "PathSet", pid: np.ndarray, ax: np.ndarray, ay: np.ndarray, start: np.ndarray, g: np.ndarray,
          lo_s: np.ndarray, hi_s: np.ndarray, window: float) -> tuple[Any, ...]:
    """Newton from ``start`` (segment hint g) clipped to [lo_s, hi_s], then the certificate.

    Returns (s, g, x, y, psi, kappa, dkappa, ok): where ok is False the window search decides."""
    L = ps.length[pid]
    s = np.minimum(np.maximum(start, lo_s), hi_s)
    g = ps.walk(pid, s, g)
    step = np.full(s.shape, np.inf)
    for _ in range(TRACK_ITERS):
        x, y, psi, k, _ = ps.eval_seg(s, g)
        s_new = _foot_step(ax, ay, s, x, y, psi, k, lo_s, hi_s)
        step = np.abs(s_new - s)
        s = s_new
        g = ps.walk(pid, s, g)
        if np.all(step < _CONVERGED):
            break
    px, py, ppsi, pk, pdk = ps.eval_seg(s, g)
    d = np.hypot(ax - px, ay - py)
    tol = 1e-9 * np.maximum(L, 1.0)
    edge = ((s <= lo_s + tol) & (lo_s > 0.0)) | ((s >= hi_s - tol) & (hi_s < L))
    ok = (step < _CONVERGED) & ~edge & _certified(ps.cert, g, d, window)
    return s, g, px, py, ppsi, pk, pdk, ok


def track_one(ps: "PathSet", p: int, ax: float, ay: float, start: float, g: int, lo_s: float, hi_s: float,
              window: float) -> tuple[Any, ...] | None:
    """:func:`track` of one point on Python floats (path p's tables as lists,
    :meth:`PathSet.local`); None where it is not certified."""
    return _track_local(ps.local(p), ax, ay, start, g, lo_s, hi_s, window)


def _track_local(loc: tuple[Any, ...], ax: float, ay: float, start: float, g: int, lo_s: float, hi_s: float,
                 window: float) -> tuple[Any, ...] | None:
    """:func:`track_one` on the path's :meth:`PathSet.local` tables ``loc``. The curve is
    evaluated by :func:`_quintic` on floats (the samples' cos/sin of psi precomputed: the same
    bits as :func:`_hermite`), once per Newton step and once at the answer; kappa' only at the
    answer (the loop's few-ego step calls this every step)."""
    S, X, Y, PSI, K, DK, H, C, first, L, COS, SIN = loc
    hi_i = len(S) - 2
    # min/max of two floats written out (the same result: CPython's min(a, b) is b if b < a
    # else a, max likewise with >), without the builtins' argument parsing per call
    s = lo_s if lo_s > start else start
    s = hi_s if hi_s < s else s
    i = _seg_local(S, s, g - first, hi_i)
    cos, sin = math.cos, math.sin
    step = math.inf
    iters = 0
    while True:  # evaluate at (s, i); then a Newton step, or the answer
        h = H[i]
        t = (s - S[i]) / h
        k0, k1 = K[i], K[i + 1]
        x, y, psi = _quintic(h, t, X[i], X[i + 1], Y[i], Y[i + 1], PSI[i], PSI[i + 1], k0, k1,
                             COS[i], SIN[i], COS[i + 1], SIN[i + 1])
        k = k0 + t * (k1 - k0)
        if step < _CONVERGED:  # the answer's point (step 0: s, and so i, unchanged)
            break
        if iters == TRACK_ITERS:
            return None
        iters += 1
        c, sn = cos(psi), sin(psi)
        rx, ry = ax - x, ay - y
        den = 1.0 - k * (-rx * sn + ry * c)
        s_new = s + (rx * c + ry * sn) / (0.2 if 0.2 > den else den)
        s_new = lo_s if lo_s > s_new else s_new
        s_new = hi_s if hi_s < s_new else s_new
        step = abs(s_new - s)
        s = s_new
        if step == 0.0:  # the point just evaluated (i is s's segment)
            break
        if not (S[i] <= s and (i == hi_i or s < S[i + 1])):  # else i is _seg_local's answer already
            i = _seg_local(S, s, i, hi_i)
    dk = DK[i] + t * (DK[i + 1] - DK[i])
    tol = 1e-9 * (1.0 if 1.0 > L else L)
    if (s <= lo_s + tol and lo_s > 0.0) or (s >= hi_s - tol and hi_s < L):
        return None
    if not _certified_local(C, i, math.hypot(ax - x, ay - y), window):
        return None
    return s, i + first, x, y, psi, k, dk


def _seg_local(S: list[float], s: float, i: int, hi: int) -> int:
    """Largest i in [0, hi] with S[i] <= s (``Path._segment``), walked from a nearby i."""
    i = 0 if 0 > i else i
    i = hi if hi < i else i
    for _ in range(8):
        if i < hi and S[i + 1] <= s:
            i += 1
        elif i > 0 and S[i] > s:
            i -= 1
        else:
            return i
    return min(max(bisect_right(S, s) - 1, 0), hi)


def _certified_local(C: list[list[float]], i: int, d: float, window: float) -> bool:
    """:func:`_certified` of one point, on a path's certificate rows as lists."""
    if 2.0 * window + DELTA > REACH:
        return False
    for lv, rho in enumerate(LEVELS):
        if C[2 * lv][i] > 2.0 * d + 1e-9 and C[2 * lv + 1][i] * (d + rho + DELTA) < NEAR_LIMIT:
            return True
    return False


def window_search(ps: "PathSet", pid: np.ndarray, ax: np.ndarray, ay: np.ndarray, lo_s: np.ndarray,
                  hi_s: np.ndarray, iters: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """The closest point within [lo_s, hi_s]: best chord point over the window's segments,
    then Newton on the curve. Returns (s, g)."""
    n = ax.size
    lo, hi = ps.segment(pid, lo_s), ps.segment(pid, hi_s)
    cnt = hi - lo + 1
    m = int(cnt.max()) if n else 1
    ar = np.arange(m)
    s = np.empty(n)
    g = np.empty(n, dtype=np.intp)
    chunk = max(1, 1_000_000 // m)
    for a in range(0, n, chunk):
        b = min(n, a + chunk)
        seg = lo[a:b, None] + ar[None, :]
        seg = np.where(ar[None, :] < cnt[a:b, None], seg, -1)
        s[a:b], _, g[a:b] = _chord(ps.s, ps.x, ps.y, ps.h, ax[a:b], ay[a:b], seg, lo_s[a:b], hi_s[a:b])
    for _ in range(iters):
        g = ps.walk(pid, s, g)
        x, y, psi, k, _ = ps.eval_seg(s, g)
        s_new = _foot_step(ax, ay, s, x, y, psi, k, lo_s, hi_s)
        done = np.all(np.abs(s_new - s) < 1e-12)
        s = s_new
        if done:
            break
    return s, ps.segment(pid, s)


GlobalSearch = Callable[[int, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def warm_project(ps: "PathSet", pid: np.ndarray, ax: np.ndarray, ay: np.ndarray, s_guess: Any, window: float,
                 global_search: GlobalSearch, *, start: Any = None, hint: Any = None, fast: bool = True,
                 lost_ratio: float = 2.0, lost_margin: float = 1.0, floats: bool | None = None) -> tuple[Any, ...]:
    """Closest point of A = (ax, ay) on path pid within [s_guess - window, s_guess + window]
    (s_guess clipped to the path); returns (s, e, x, y, psi, kappa, dkappa, g).

    fast: try incremental tracking first, Newton from ``start`` [m] (None: s_guess) with
    segment hint ``hint`` (None: looked up). The warm start counts as *lost*, and
    ``global_search(p, ax, ay) -> (s, d2)`` replaces it, when the window optimum lies on a
    window edge inside the path and its distance d_w exceeds lost_ratio d_global + lost_margin.
    floats: track point by point on Python floats (:func:`track_one`) or all at once with numpy
    (:func:`track`), the same arithmetic; None: floats up to :data:`SCALAR_MAX` points."""
    n = pid.size
    L = ps.length[pid]
    sg = np.minimum(np.maximum(np.asarray(s_guess, dtype=float), 0.0), L)
    if sg.shape != (n,):
        sg = np.broadcast_to(sg, (n,)).copy()
    lo_s = np.maximum(sg - window, 0.0)
    hi_s = np.minimum(sg + window, L)
    st = sg if start is None else np.broadcast_to(np.asarray(start, dtype=float), (n,))
    if fast and n and (n <= SCALAR_MAX if floats is None else floats):
        gh = ps.segment(pid, st) if hint is None else np.asarray(hint)
        rows = [track_one(ps, p, x, y, s0, g0, lo, hi, window) for p, x, y, s0, g0, lo, hi in
                zip(pid.tolist(), ax.tolist(), ay.tolist(), st.tolist(), gh.tolist(), lo_s.tolist(), hi_s.tolist())]
        if all(r is not None for r in rows):
            s_, g_, px_, py_, psi_, k_, dk_ = zip(*rows)  # type: ignore[misc]
            s, px, py, psi, k = np.array(s_), np.array(px_), np.array(py_), np.array(psi_), np.array(k_)
            e = -(ax - px) * np.sin(psi) + (ay - py) * np.cos(psi)
            return s, e, px, py, psi, k, np.array(dk_), np.array(g_, dtype=np.intp)
        todo = np.array([r is None for r in rows])
        s = np.array([0.0 if r is None else r[0] for r in rows])
        g = np.array([0 if r is None else r[1] for r in rows], dtype=np.intp)
    elif fast and n:
        gh = ps.segment(pid, st) if hint is None else np.asarray(hint, dtype=np.intp)
        s, g, *_, ok = track(ps, pid, ax, ay, st, gh, lo_s, hi_s, window)
        todo = ~ok
    else:
        s, g = np.empty(n), np.empty(n, dtype=np.intp)
        todo = np.ones(n, dtype=bool)
    if np.any(todo):
        it = np.flatnonzero(todo)
        s[it], g[it] = window_search(ps, pid[it], ax[it], ay[it], lo_s[it], hi_s[it])
        # lost warm start: the window optimum on the window edge inside the path
        Lt = L[it]
        tol = 1e-9 * np.maximum(Lt, 1.0)
        st_, lo_t, hi_t = s[it], lo_s[it], hi_s[it]
        edge = ((st_ <= lo_t + tol) & (lo_t > 0.0)) | ((st_ >= hi_t - tol) & (hi_t < Lt))
        if np.any(edge):
            ie = it[edge]
            x_, y_, *_ = ps.eval_seg(s[ie], g[ie])
            dw = np.hypot(ax[ie] - x_, ay[ie] - y_)
            for p in np.unique(pid[ie]):
                sel = pid[ie] == p
                sg_, d2g = global_search(int(p), ax[ie][sel], ay[ie][sel])
                lost = dw[sel] > lost_ratio * np.sqrt(d2g) + lost_margin
                il = ie[sel][lost]
                s[il] = sg_[lost]
                g[il] = ps.segment(pid[il], s[il])
    px, py, psi, k, dk = ps.eval_seg(s, g)
    e = -(ax - px) * np.sin(psi) + (ay - py) * np.cos(psi)
    return s, e, px, py, psi, k, dk, g


def warm_project_one(ps: "PathSet", p: int, ax: float, ay: float, s_guess: float, window: float,
                     global_search: GlobalSearch, start: float, hint: int) -> tuple[Any, ...]:
    """:func:`warm_project` of one point on Python floats (the loop's small-ego step):
    (s, e, x, y, psi, kappa, g). The tracker's certified answer in floats; where it is
    not certified, :func:`warm_project` on one-element arrays (the window search, then
    the global one), so the answer is the same as the array call's."""
    loc = ps.local(p)
    L = loc[9]  # the path's length, as ps.length[p]
    sg = 0.0 if 0.0 > s_guess else s_guess  # min(max(s_guess, 0.0), L), as in _track_local
    sg = L if L < sg else sg
    lo, hi = sg - window, sg + window
    r = _track_local(loc, ax, ay, start, hint, 0.0 if 0.0 > lo else lo, L if L < hi else hi, window)
    if r is None:
        out = warm_project(ps, np.array([p], dtype=np.intp), np.array([ax]), np.array([ay]), np.array([s_guess]),
                           window, global_search, fast=False)  # the tracker gave up: the window search
        s_, e_, x_, y_, psi_, k_ = (float(a[0]) for a in out[:6])
        return s_, e_, x_, y_, psi_, k_, int(out[7][0])
    s, g, px, py, psi, k, _ = r
    return s, -(ax - px) * math.sin(psi) + (ay - py) * math.cos(psi), px, py, psi, k, g
