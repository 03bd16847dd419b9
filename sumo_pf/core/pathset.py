"""Several paths in one table: vectorised warm-started projection for many vehicles.

:class:`PathSet` concatenates the sample tables of a few :class:`~sumo_pf.core.path.Path`
objects so that ONE set of numpy calls projects the points of many vehicles, each
on its own path (``pid`` = index of the path in the set). The arithmetic is the
paths' own (the same interpolation and chord-search helpers), so results equal
``Path.project(x, y, s_guess, window)`` per point up to the last Newton iterations
(< 1e-12 m).

Fast path: the chord search first runs over a small index window around the
warm start (``small`` [m], e.g. the distance driven in a step plus a margin)
instead of the whole ``window``. Its result is kept only when it provably is the
whole window's best chord point: it must not lie on the small window's edge, and
no point of the path outside the small window (but inside ``window``) can be as
close. The latter uses Schur's comparison theorem: on an arc of length a <= pi/k
with |kappa| <= k the chord is >= (2/k) sin(a k / 2); with k the largest |kappa|
within 2 windows of the point, every path point at arc distance >= a from the
foot point D is farther than 2 |e| + margin from D, hence farther from A than D.
Otherwise (tight hairpins within reach, large |e|) that vehicle falls back to the
full-window search. Pure numpy + scipy.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from scipy.ndimage import maximum_filter1d

from .path import Path, _chord, _foot_step, _hermite

__all__ = ["PathSet", "SCALAR_MAX"]

#: Up to this many points, :meth:`PathSet.project` works point by point on Python
#: floats (measured: ~45 us per point against ~300 us for one vectorised call of up
#: to ~30 points: the loop wins up to ~6).
SCALAR_MAX = 6


class PathSet:
    """Concatenated sample tables of ``paths``; ``pid`` arrays select a path per query."""

    def __init__(self, paths: Sequence[Path], window: float = 30.0) -> None:
        self.paths: tuple[Path, ...] = tuple(paths)
        if not self.paths:
            raise ValueError("PathSet needs at least one path")
        self.window = float(window)
        counts = np.array([len(p) for p in self.paths], dtype=np.intp)
        self.count = counts
        self.start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
        self.length = np.array([p.length for p in self.paths])
        self.s = np.concatenate([p.s for p in self.paths])
        self.x = np.concatenate([p.x for p in self.paths])
        self.y = np.concatenate([p.y for p in self.paths])
        self.psi = np.concatenate([p.psi for p in self.paths])
        self.kappa = np.concatenate([p.kappa for p in self.paths])
        self.dkappa = np.concatenate([p.dkappa for p in self.paths])
        # segment lengths aligned with the sample index (the last sample of a path is
        # never a segment start; pad with 1)
        self.h = np.concatenate([np.append(np.diff(p.s), 1.0) for p in self.paths])
        # search keys: s shifted per path by a power of two > every length, strictly increasing
        self._B = 2.0 ** math.ceil(math.log2(float(self.length.max()) + 4.0))
        self._key = self.s + np.repeat(np.arange(len(self.paths)) * self._B, counts)
        # guard tables: largest |kappa| within 2 windows (+1 m) of each sample, largest h per path
        reach = 2.0 * self.window + 1.0
        kw = []
        hmax = []
        for p in self.paths:
            hp = np.diff(p.s)
            hmax.append(float(hp.max()))
            size = min(2 * int(math.ceil(reach / max(float(hp.min()), 1e-9))) + 1, 2 * len(p) + 1)
            kw.append(maximum_filter1d(np.abs(p.kappa), size=size, mode="nearest"))
        self.kwin = np.concatenate(kw)
        self.hmax = np.array(hmax)

    def __len__(self) -> int:
        return len(self.paths)

    # ----------------------------------------------------------------- lookup
    def segment(self, pid: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Global index of the sample segment holding local arc length s on path pid:
        exactly ``Path._segment`` (largest i with s_i <= s, clipped to [0, n-2]) plus
        the path's start."""
        g = np.searchsorted(self._key, s + pid * self._B, side="right") - 1
        lo = self.start[pid]
        hi = lo + self.count[pid] - 2
        g = np.minimum(np.maximum(g, lo), hi)
        # rounding of the shifted keys can count one sample too many (never too few)
        out: np.ndarray = g - ((self.s[g] > s) & (g > lo))
        return out

    def walk(self, pid: np.ndarray, s: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Same as :meth:`segment`, started from a nearby segment g (a few steps of a
        local walk; falls back to the binary search when s is far away)."""
        lo = self.start[pid]
        hi = lo + self.count[pid] - 2
        g = np.minimum(np.maximum(g, lo), hi)
        S = self.s
        for _ in range(3):
            step = ((g < hi) & (S[np.minimum(g + 1, hi + 1)] <= s)).astype(np.intp) - ((g > lo) & (S[g] > s))
            if not step.any():
                return g
            g = g + step
        return self.segment(pid, s)

    def eval_seg(self, s: np.ndarray, g: np.ndarray) -> tuple[Any, Any, Any, Any, Any]:
        """(x, y, psi, kappa, dkappa) at local arc length s on global segment g."""
        out: tuple[Any, Any, Any, Any, Any] = _hermite(self.s, self.x, self.y, self.psi, self.kappa, self.dkappa,
                                                       self.h, s, g)
        return out

    def evaluate(self, pid: np.ndarray, s: np.ndarray) -> tuple[Any, ...]:
        """Path state at s (clipped to [0, length]) on path pid; returns (s, x, y, psi, kappa, dkappa)."""
        s = np.clip(s, 0.0, self.length[pid])
        return (s, *self.eval_seg(s, self.segment(pid, s)))

    # ------------------------------------------------------------- projection
    def _newton(self, pid: Any, ax: Any, ay: Any, s: Any, lo_s: Any, hi_s: Any, iters: int = 6,
                g: Any = None) -> Any:
        g = self.segment(pid, s) if g is None else g
        for _ in range(iters):
            g = self.walk(pid, s, g)
            x, y, psi, k, _ = self.eval_seg(s, g)
            s_new = _foot_step(ax, ay, s, x, y, psi, k, lo_s, hi_s)
            done = np.all(np.abs(s_new - s) < 1e-12)
            s = s_new
            if done:
                break
        return s

    def _search(self, pid: Any, ax: Any, ay: Any, clo: Any, chi: Any, lo_s: Any, hi_s: Any) -> Any:
        """Chord search over [clo, chi], Newton clipped to [lo_s, hi_s]."""
        n = ax.size
        lo, hi = self.segment(pid, clo), self.segment(pid, chi)
        cnt = hi - lo + 1
        m = int(cnt.max())
        ar = np.arange(m)
        s0 = np.empty(n)
        k0 = np.empty(n, dtype=np.intp)
        chunk = max(1, 1_000_000 // m)
        for a in range(0, n, chunk):
            b = min(n, a + chunk)
            seg = lo[a:b, None] + ar[None, :]
            seg = np.where(ar[None, :] < cnt[a:b, None], seg, -1)
            s0[a:b], _, k0[a:b] = _chord(self.s, self.x, self.y, self.h, ax[a:b], ay[a:b], seg, clo[a:b], chi[a:b])
        return self._newton(pid, ax, ay, s0, lo_s, hi_s, g=k0)

    def _seg1(self, p: int, s: float, g: int) -> int:
        """Scalar :meth:`segment` of path p at s, walked from the nearby segment g."""
        lo = int(self.start[p])
        hi = lo + int(self.count[p]) - 2
        g = min(max(g, lo), hi)
        S = self.s
        for _ in range(8):
            if g < hi and S[g + 1] <= s:
                g += 1
            elif g > lo and S[g] > s:
                g -= 1
            else:
                return g
        return int(self.segment(np.array([p]), np.array([s]))[0])

    def _project_one(self, p: int, ax: float, ay: float, s_guess: float, small: float,
                     hint: int) -> tuple[Any, ...] | None:
        """:meth:`project` of one point with Python floats (numpy's per-call overhead
        dominates for a handful of vehicles); None where the vectorised code must decide
        (the small-window guard fails, or the warm start may be lost)."""
        L = float(self.length[p])
        win = self.window
        sg = min(max(s_guess, 0.0), L)
        lo_s, hi_s = max(sg - win, 0.0), min(sg + win, L)
        lo_f, hi_f = max(sg - small, lo_s), min(sg + small, hi_s)
        klo = self._seg1(p, lo_f, hint)
        khi = self._seg1(p, hi_f, klo)
        # local copies of the table rows around the window, as Python floats
        a = max(klo - 2, int(self.start[p]))
        b = min(khi + 4, int(self.start[p] + self.count[p]))
        S, X, Y = self.s[a:b].tolist(), self.x[a:b].tolist(), self.y[a:b].tolist()
        H = self.h[a:b].tolist()
        best, s0, k0 = math.inf, 0.0, klo
        for k in range(klo - a, khi - a + 1):  # chord search, as _chord (first minimum wins)
            x0, y0 = X[k], Y[k]
            dx, dy = X[k + 1] - x0, Y[k + 1] - y0
            L2 = dx * dx + dy * dy
            t = ((ax - x0) * dx + (ay - y0) * dy) / L2 if L2 > 0.0 else 0.0
            h = H[k]
            tlo = min(max((lo_f - S[k]) / h, 0.0), 1.0)
            thi = min(max((hi_f - S[k]) / h, 0.0), 1.0)
            t = min(max(t, tlo), thi)
            px, py = x0 + t * dx - ax, y0 + t * dy - ay
            d2 = px * px + py * py
            if d2 < best:
                best, s0, k0 = d2, S[k] + t * h, k + a
        PSI, K, DK = self.psi[a:b].tolist(), self.kappa[a:b].tolist(), self.dkappa[a:b].tolist()
        cos, sin = math.cos, math.sin
        s, g = s0, k0
        for _ in range(6):  # Newton, as _newton / _foot_step
            g = self._seg1(p, s, g)
            if not a <= g < b - 1:
                return None
            x, y, psi, k, _ = _hermite(S, X, Y, PSI, K, DK, H, s, g - a, cos, sin)
            c, sn = cos(psi), sin(psi)
            rx, ry = ax - x, ay - y
            s_new = min(max(s + (rx * c + ry * sn) / max(1.0 - k * (-rx * sn + ry * c), 0.2), lo_s), hi_s)
            done = abs(s_new - s) < 1e-12
            s = s_new
            if done:
                break
        g = self._seg1(p, s, hint)
        if not a <= g < b - 1:
            return None
        px, py, psi, k, dk = _hermite(S, X, Y, PSI, K, DK, H, s, g - a, cos, sin)
        # the guards of project(): same tests, any doubt goes to the vectorised code
        tol = 1e-9 * max(L, 1.0)
        cut_lo, cut_hi = lo_f > lo_s, hi_f < hi_s
        if (cut_lo and s <= lo_f + tol) or (cut_hi and s >= hi_f - tol):
            return None
        if cut_lo or cut_hi:
            a_out = min(s - lo_f if cut_lo else math.inf, hi_f - s if cut_hi else math.inf)
            kl = float(self.kwin[g])
            d = math.hypot(ax - px, ay - py)
            ka = min(a_out, 2.0 * win) * kl
            chord = 2.0 / max(kl, 1e-300) * math.sin(0.5 * ka) if kl > 0.0 else a_out
            hm = float(self.hmax[p])
            if not (kl * 2.0 * win <= math.pi and chord > 2.0 * d + 0.25 * hm * hm * kl + 1e-6):
                return None
        if (s <= lo_s + tol and lo_s > 0.0) or (s >= hi_s - tol and hi_s < L):
            return None
        e = -(ax - px) * sin(psi) + (ay - py) * cos(psi)
        return s, e, px, py, psi, k, dk, g

    def _project_small(self, pid: Any, ax: Any, ay: Any, s_guess: Any, small: Any, hint: Any,
                       lost_ratio: float, lost_margin: float) -> tuple[Any, ...] | None:
        """:meth:`project` point by point (:meth:`_project_one`); the points it leaves
        undecided go through the vectorised code together."""
        n = pid.size
        sgs = [float(s_guess)] * n if np.ndim(s_guess) == 0 else np.asarray(s_guess, dtype=float).tolist()
        sms = [float(small)] * n if np.ndim(small) == 0 else np.asarray(small, dtype=float).tolist()
        rows = [self._project_one(p, x, y, sg, sm, h) for p, x, y, sg, sm, h in
                zip(pid.tolist(), ax.tolist(), ay.tolist(), sgs, sms, np.asarray(hint).tolist())]
        undecided = [i for i, r in enumerate(rows) if r is None]
        if len(undecided) == n:
            return None
        out = [np.array([r[j] if r is not None else 0.0 for r in rows]) for j in range(7)]
        g = np.array([r[7] if r is not None else 0 for r in rows], dtype=np.intp)
        if undecided:
            iu = np.array(undecided, dtype=np.intp)
            res = self.project(pid[iu], ax[iu], ay[iu], np.asarray(sgs)[iu], small=np.asarray(sms)[iu], hint=None,
                               lost_ratio=lost_ratio, lost_margin=lost_margin)
            for arr, val in zip(out + [g], res):
                arr[iu] = val
        return (*out, g)

    def project(self, pid: np.ndarray, ax: np.ndarray, ay: np.ndarray, s_guess: np.ndarray,
                small: float | np.ndarray | None = None, *, hint: np.ndarray | None = None, lost_ratio: float = 2.0,
                lost_margin: float = 1.0) -> tuple[Any, ...]:
        """Warm-started projection of points (ax, ay) on paths pid, like
        ``Path.project(x, y, s_guess, window=self.window)`` per point.

        small: half width [m] of the fast-path window (None: always the full window);
        hint: global segment indices near the result (e.g. the last step's g).
        Returns (s, e, x, y, psi, kappa, dkappa, g) with g the global segment index.
        """
        pid = np.asarray(pid, dtype=np.intp)
        ax = np.asarray(ax, dtype=float)
        ay = np.asarray(ay, dtype=float)
        if small is not None and hint is not None and pid.size <= SCALAR_MAX:
            out = self._project_small(pid, ax, ay, s_guess, small, hint, lost_ratio, lost_margin)
            if out is not None:
                return out
        L = self.length[pid]
        win = self.window
        sg = np.clip(np.asarray(s_guess, dtype=float), 0.0, L)
        lo_s = np.maximum(sg - win, 0.0)
        hi_s = np.minimum(sg + win, L)
        if small is None:
            s = self._search(pid, ax, ay, lo_s, hi_s, lo_s, hi_s)
            g = self.segment(pid, s)
            px, py, psi, k, dk = self.eval_seg(s, g)
        else:
            lo_f = np.maximum(sg - small, lo_s)
            hi_f = np.minimum(sg + small, hi_s)
            s = self._search(pid, ax, ay, lo_f, hi_f, lo_s, hi_s)
            g = self.walk(pid, s, self.segment(pid, sg) if hint is None else hint)
            px, py, psi, k, dk = self.eval_seg(s, g)
            # guard: is the small window's optimum the full window's?
            tol = 1e-9 * np.maximum(L, 1.0)
            cut_lo = lo_f > lo_s
            cut_hi = hi_f < hi_s
            on_edge = (cut_lo & (s <= lo_f + tol)) | (cut_hi & (s >= hi_f - tol))
            a = np.minimum(np.where(cut_lo, s - lo_f, np.inf), np.where(cut_hi, hi_f - s, np.inf))
            kl = self.kwin[g]
            d = np.hypot(ax - px, ay - py)
            ka = np.minimum(a, 2.0 * win) * kl
            with np.errstate(invalid="ignore", divide="ignore"):
                chord = np.where(kl > 0.0, 2.0 / np.maximum(kl, 1e-300) * np.sin(0.5 * ka), a)
            hm = self.hmax[pid]
            margin = 0.25 * hm * hm * kl + 1e-6
            safe = (kl * 2.0 * win <= math.pi) & (chord > 2.0 * d + margin)
            bad = on_edge | ~(safe | ~(cut_lo | cut_hi))
            if np.any(bad):
                ib = np.flatnonzero(bad)
                sb = self._search(pid[ib], ax[ib], ay[ib], lo_s[ib], hi_s[ib], lo_s[ib], hi_s[ib])
                gb = self.segment(pid[ib], sb)
                s[ib], g[ib] = sb, gb
                r = self.eval_seg(sb, gb)
                for arr, val in zip((px, py, psi, k, dk), r):
                    arr[ib] = val
        # lost warm start (like Path.project): window optimum on the window edge inside the path
        d2 = (ax - px) ** 2 + (ay - py) ** 2
        tol = 1e-9 * np.maximum(L, 1.0)
        edge = ((s <= lo_s + tol) & (lo_s > 0.0)) | ((s >= hi_s - tol) & (hi_s < L))
        if np.any(edge):
            ie = np.flatnonzero(edge)
            changed = []
            for p in np.unique(pid[ie]):
                sel = ie[pid[ie] == p]
                sg_, d2g = self.paths[p]._global(ax[sel], ay[sel])
                lost = np.sqrt(d2[sel]) > lost_ratio * np.sqrt(d2g) + lost_margin
                s[sel[lost]] = sg_[lost]
                changed.append(sel[lost])
            ic = np.concatenate(changed)
            if ic.size:
                gc = self.segment(pid[ic], s[ic])
                g[ic] = gc
                r = self.eval_seg(s[ic], gc)
                for arr, val in zip((px, py, psi, k, dk), r):
                    arr[ic] = val
        e = -(ax - px) * np.sin(psi) + (ay - py) * np.cos(psi)
        return s, e, px, py, psi, k, dk, g
