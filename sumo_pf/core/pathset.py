"""Several paths in one table: the warm-started projection for many vehicles at once.

:class:`PathSet` concatenates the sample tables of a few :class:`~sumo_pf.core.path.Path`
objects so that ONE set of numpy calls projects the points of many vehicles, each
on its own path (``pid`` = index of the path in the set). The projection is
:func:`sumo_pf.core.projection.warm_project` (also behind ``Path.project``): incremental
tracking certified per point, the window search where it is not, the path's global
search where the window lost the foot point. Pure numpy + scipy.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .path import Path
from .projection import SCALAR_MAX, _hermite, warm_project

__all__ = ["PathSet", "SCALAR_MAX"]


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
        self._cert: np.ndarray | None = None
        self._local: dict[int, tuple[Any, ...]] = {}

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
                out: np.ndarray = g  # numpy's stubs type the mixed-dtype arithmetic above as Any
                return out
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
    @property
    def cert(self) -> np.ndarray:
        """The paths' tracking certificates (:func:`sumo_pf.core.projection.certificate`),
        concatenated like the samples; each path's is built once, on first use."""
        if self._cert is None:
            self._cert = np.concatenate([p._certificate() for p in self.paths], axis=1)
        return self._cert

    def local(self, p: int) -> tuple[Any, ...]:
        """Path p's sample table and certificate rows as Python lists (local indices), its
        first global index, length and the samples' cos/sin of psi: (S, X, Y, PSI, K, DK, H,
        cert rows, first, length, COS, SIN);
        made on first use (the plain-float tracker's tables)."""
        t = self._local.get(p)
        if t is None and len(self.paths) > 1:  # the path's own tables (its one-path set's, made once
            # per path: a set made again when egos come and go does not convert them again)
            own = self.paths[p]._pathset().local(0)
            t = self._local[p] = (*own[:8], int(self.start[p]), *own[9:])
        if t is None:
            a = int(self.start[p])
            b = a + int(self.count[p])
            rows = self.rows(a, b)
            t = self._local[p] = (*rows, [r.tolist() for r in self.cert[:, a:b]], a, float(self.length[p]),
                                  [math.cos(v) for v in rows[3]], [math.sin(v) for v in rows[3]])
        return t

    def rows(self, a: int, b: int) -> tuple[list[float], ...]:
        """Samples a..b-1 as Python floats, in :func:`~sumo_pf.core.path._hermite`'s order."""
        return (self.s[a:b].tolist(), self.x[a:b].tolist(), self.y[a:b].tolist(), self.psi[a:b].tolist(),
                self.kappa[a:b].tolist(), self.dkappa[a:b].tolist(), self.h[a:b].tolist())

    def _global(self, p: int, ax: np.ndarray, ay: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.paths[p]._global(ax, ay)

    def project(self, pid: np.ndarray, ax: np.ndarray, ay: np.ndarray, s_guess: np.ndarray,
                small: float | np.ndarray | None = None, *, hint: np.ndarray | None = None,
                start: np.ndarray | None = None, lost_ratio: float = 2.0,
                lost_margin: float = 1.0, floats: bool | None = None) -> tuple[Any, ...]:
        """Warm-started projection of points (ax, ay) on paths pid, like
        ``Path.project(x, y, s_guess, window=self.window)`` per point
        (:func:`~sumo_pf.core.projection.warm_project`).

        The fast path (incremental tracking, certified per point) runs when ``small`` or
        ``start`` is given: start [m] is the predicted foot point (e.g. the last one plus
        the distance driven since; None: s_guess), hint the global segment indices near it
        (e.g. the last step's g). small: kept for callers of the earlier small-window fast
        path; any value turns the fast path on (None and no start: the window search only).
        floats: the tracker on Python floats or numpy (None: by the number of points).
        Returns (s, e, x, y, psi, kappa, dkappa, g) with g the global segment index.
        """
        pid = np.asarray(pid, dtype=np.intp)
        ax = np.asarray(ax, dtype=float)
        ay = np.asarray(ay, dtype=float)
        return warm_project(self, pid, ax, ay, s_guess, self.window, self._global, start=start, hint=hint,
                            fast=small is not None or start is not None, lost_ratio=lost_ratio,
                            lost_margin=lost_margin, floats=floats)
