"""Reference path parameterised by arc length, and closest-point projection.

Conventions follow the paper's Problem Statement: s [m] is the arc length from
the path start (s0 = 0), psi [rad] the tangent heading (math angle, CCW from +x),
kappa [1/m] the signed curvature (> 0 turning left), dkappa [1/m^2] = dkappa/ds.
The closest point D of a point A gives the lateral deviation of eq. ``lat_err``,
e = -(xA - xD) sin psiD + (yA - yD) cos psiD, positive when A is LEFT of the path.

Storage is a sorted sample table (s, x, y, psi, kappa, dkappa). Between samples:
positions use quintic Hermite interpolation on (position, tangent, curvature
normal) so x(s), y(s) are C2; psi uses cubic Hermite with slopes kappa; kappa
and dkappa are linear, so a bound |kappa| <= k holding at the samples holds
everywhere. Pure numpy + scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from .params import finite_number, positive_number
from ._lapack import kd_tree, solveh_banded_upper
from .projection import _chord, _foot_step, _hermite, certificate, warm_project
from .reference import ReferenceError, SpeedBand, _arc_table, _dtd_bands, _max_filter, reference_line

if TYPE_CHECKING:  # scipy submodules are imported where they are used (a fast start)
    from scipy.spatial import cKDTree

    from .linestore import ReferenceLineStore

__all__ = ["Path", "PathPoint", "Projection", "PathError", "TRACK_MAX_POINTS"]

#: ``Path.project`` with a warm start tracks incrementally (certified per point) up to
#: this many query points; a larger batch (a path being built) goes straight to the
#: window search and does not build the certificate tables
TRACK_MAX_POINTS = 64

ArrayLike = float | Sequence[float] | np.ndarray
KappaFn = Callable[[np.ndarray], np.ndarray]


class PathError(ValueError):
    """Invalid path input; the message names the culprit and the fix."""


@dataclass(frozen=True)
class PathPoint:
    """Path state at arc lengths s [m]: x, y [m], psi [rad], kappa [1/m], dkappa [1/m^2]."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray


@dataclass(frozen=True)
class Projection:
    """Closest point D on the path for each query point A (arrays, one entry per A).

    s: arc length of D [m]; e: lateral deviation, eq. ``lat_err`` [m] (> 0: A is
    left of the path); x, y, psi, kappa, dkappa: the path at D; index: sample
    segment holding D (s[index] <= s_D <= s[index + 1]).
    """

    s: np.ndarray
    e: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray
    index: np.ndarray


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def _pos_int(name: str, v: float) -> float:
    return positive_number(name, v, error=PathError)


def _finite(name: str, v: float) -> float:
    return finite_number(name, v, error=PathError)


def _grid(length: float, ds: float) -> np.ndarray:
    n = max(int(math.ceil(length / ds - 1e-9)), 1)
    if n == 1:  # what linspace gives for 2 points, without its per-call overhead
        return np.array([0.0, length])
    return np.linspace(0.0, length, n + 1)


class Path:
    """Reference path: sample table plus C2 interpolation between samples.

    Build with the classmethods (``straight``, ``circle``, ``from_curvature``,
    ``varying_curvature``, ``from_polyline``) or directly from samples: s [m]
    strictly increasing (shifted so s[0] = 0), x, y [m], psi [rad] (unwrapped
    internally), kappa [1/m], dkappa [1/m^2] (None: numerical d kappa / ds).
    """

    __slots__ = ("_s", "_x", "_y", "_psi", "_kappa", "_dkappa", "_h", "_tree", "_tree_seg", "_set", "_cert")

    def __init__(
        self,
        s: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        psi: np.ndarray,
        kappa: np.ndarray,
        dkappa: np.ndarray | None = None,
    ) -> None:
        arrs = {}
        for name, a in (("s", s), ("x", x), ("y", y), ("psi", psi), ("kappa", kappa)):
            a = np.asarray(a, dtype=float)
            if a.ndim != 1:
                raise PathError(f"path samples {name} must be 1-d, got shape {a.shape}")
            arrs[name] = a
        n = arrs["s"].size
        if n < 2:
            raise PathError("a Path needs at least 2 samples: pass s, x, y, psi, kappa of length >= 2")
        if dkappa is None:
            dkappa = np.gradient(arrs["kappa"], arrs["s"]) if n > 2 else np.full(n, np.diff(arrs["kappa"])[0] / max(np.diff(arrs["s"])[0], 1e-300))
        arrs["dkappa"] = np.asarray(dkappa, dtype=float)
        for name, a in arrs.items():
            if a.shape != (n,):
                raise PathError(f"path samples {name} has shape {a.shape}, expected ({n},) like s")
            if not np.all(np.isfinite(a)):
                raise PathError(f"path samples {name} contain NaN/inf: fix the generator of the path")
        sv = arrs["s"] - arrs["s"][0]
        h = np.diff(sv)
        if np.any(h <= 0.0):
            raise PathError("path arc lengths s must be strictly increasing: drop duplicate samples")
        self._s = _readonly(sv)
        self._x = _readonly(arrs["x"])
        self._y = _readonly(arrs["y"])
        self._psi = _readonly(np.unwrap(arrs["psi"]))
        self._kappa = _readonly(arrs["kappa"])
        self._dkappa = _readonly(arrs["dkappa"])
        self._h = _readonly(h)
        self._tree: cKDTree | None = None
        self._tree_seg: np.ndarray | None = None
        self._set: Any = None
        self._cert: np.ndarray | None = None

    @classmethod
    def _raw(cls, s: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray, kappa: np.ndarray,
             dkappa: np.ndarray) -> "Path":
        """Trusted constructor for the builders below: no validation, psi continuous."""
        self = cls.__new__(cls)
        self._s, self._x, self._y = _readonly(s), _readonly(x), _readonly(y)
        self._psi, self._kappa, self._dkappa = _readonly(psi), _readonly(kappa), _readonly(dkappa)
        self._h = _readonly(np.diff(self._s))
        self._tree = None
        self._tree_seg = None
        self._set = None
        self._cert = None
        return self

    # ------------------------------------------------------------------ samples
    def _trim(self, a: np.ndarray, b: np.ndarray, sa: float, sb: float) -> "Path | None":
        """The part between the closest points to a (near arc length sa) and b (near
        sb), with exact end samples; None if that span is degenerate."""
        # Both foot points at once; Newton from the known arc lengths suffices (the
        # ends sit on the fitted curve within centimetres).
        ax, ay = np.array([a[0], b[0]]), np.array([a[1], b[1]])
        guess = np.array([sa, sb])
        s0, s1 = self._newton(ax, ay, guess, np.maximum(guess - 3.0, 0.0),
                              np.minimum(guess + 3.0, self.length))
        if not s1 - s0 > 1e-3:
            return None
        inner = self._s[(self._s > s0 + 1e-6) & (self._s < s1 - 1e-6)]
        ss = np.concatenate([[s0], inner, [s1]])
        p = self.evaluate(ss)
        return Path._raw(ss - s0, p.x, p.y, np.unwrap(p.psi), p.kappa, p.dkappa)

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self._s[-1])

    @property
    def s(self) -> np.ndarray:
        return self._s

    @property
    def x(self) -> np.ndarray:
        return self._x

    @property
    def y(self) -> np.ndarray:
        return self._y

    @property
    def psi(self) -> np.ndarray:
        return self._psi

    @property
    def kappa(self) -> np.ndarray:
        return self._kappa

    @property
    def dkappa(self) -> np.ndarray:
        return self._dkappa

    def __len__(self) -> int:
        return int(self._s.size)

    def __repr__(self) -> str:
        return f"Path(length={self.length:.3f} m, samples={self._s.size})"

    # --------------------------------------------------------------- evaluation
    def _segment(self, s: np.ndarray) -> np.ndarray:
        i = np.searchsorted(self._s, s, side="right") - 1
        # = np.clip(i, 0, n - 2); maximum/minimum skip np.clip's per-call Python overhead
        return np.minimum(np.maximum(i, 0), self._s.size - 2)

    def _eval_seg(self, s: np.ndarray, i: np.ndarray) -> tuple[np.ndarray, ...]:
        """Interpolate on segment i at (already clipped) s."""
        return _hermite(self._s, self._x, self._y, self._psi, self._kappa, self._dkappa, self._h, s, i)

    def evaluate(self, s: ArrayLike) -> PathPoint:
        """Path state at arc lengths s [m] (any shape; clipped to [0, length])."""
        sa = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        flat = sa.ravel()
        i = self._segment(flat)
        x, y, psi, k, dk = self._eval_seg(flat, i)
        shp = sa.shape
        return PathPoint(sa, x.reshape(shp), y.reshape(shp), psi.reshape(shp),
                         k.reshape(shp), dk.reshape(shp))

    # --------------------------------------------------------------- projection
    def _chord_search(self, ax: np.ndarray, ay: np.ndarray, seg: np.ndarray, lo_s: np.ndarray,
                      hi_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Best chord point over candidate segments seg (n, m; -1 = none).

        Returns (s_init, dist2); the chord parameter is restricted to [lo_s, hi_s].
        """
        return _chord(self._s, self._x, self._y, self._h, ax, ay, seg, lo_s, hi_s)[:2]

    def _newton(self, ax: np.ndarray, ay: np.ndarray, s: np.ndarray, lo_s: np.ndarray, hi_s: np.ndarray,
                iters: int = 6) -> np.ndarray:
        """Refine foot points: solve (A - P(s)) . t(s) = 0 on the smooth curve."""
        for _ in range(iters):
            x, y, psi, k, _ = self._eval_seg(s, self._segment(s))
            s_new = _foot_step(ax, ay, s, x, y, psi, k, lo_s, hi_s)
            done = np.all(np.abs(s_new - s) < 1e-12)
            s = s_new
            if done:
                break
        return s

    def _build_tree(self) -> None:
        # Sub-sample long segments so the nearest tree point is always on (or next to)
        # the nearest segment: points no farther than 1 m apart along the path.
        sub = np.maximum(np.ceil(self._h / 1.0).astype(int), 1)
        seg = np.repeat(np.arange(self._h.size), sub)
        start = np.cumsum(sub) - sub
        frac = (np.arange(seg.size) - np.repeat(start, sub)) / np.repeat(sub, sub)
        sq = self._s[seg] + frac * self._h[seg]
        pts = self.evaluate(np.append(sq, self.length))
        self._tree = kd_tree(np.column_stack([pts.x, pts.y]))
        self._tree_seg = np.append(seg, self._h.size - 1)

    def _global(self, ax: np.ndarray, ay: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._tree is None:
            self._build_tree()
        assert self._tree is not None and self._tree_seg is not None
        k = min(4, self._tree.n)
        _, idx = self._tree.query(np.column_stack([ax, ay]), k=k)
        idx = idx.reshape(ax.size, k)
        seg = self._tree_seg[idx]
        nseg = self._h.size
        cand = np.concatenate([seg, np.clip(seg - 1, 0, nseg - 1), np.clip(seg + 1, 0, nseg - 1)], axis=1)
        lo = np.zeros(ax.size)
        hi = np.full(ax.size, self.length)
        s0, _ = self._chord_search(ax, ay, cand, lo, hi)
        s = self._newton(ax, ay, s0, lo, hi)
        d2 = self._dist2(ax, ay, s)
        return s, d2

    def _dist2(self, ax: np.ndarray, ay: np.ndarray, s: np.ndarray) -> np.ndarray:
        x, y, *_ = self._eval_seg(s, self._segment(s))
        d2: np.ndarray = (ax - x) ** 2 + (ay - y) ** 2
        return d2

    def project(
        self,
        x: ArrayLike,
        y: ArrayLike,
        s_guess: ArrayLike | None = None,
        window: float = 30.0,
        *,
        lost_ratio: float = 2.0,
        lost_margin: float = 1.0,
    ) -> Projection:
        """Closest point D on the path for points A = (x, y) [m] (broadcast arrays).

        With ``s_guess`` [m] (scalar or per point) only [s_guess - window,
        s_guess + window] is searched, so the foot point cannot jump to another
        branch of a self-approaching path (hairpins, loops, overlapping laps).
        The warm start counts as *lost*, and a global search replaces it, when
        the window optimum lies on a window edge inside the path (the true foot
        point is outside the window) AND its distance d_w exceeds
        ``lost_ratio`` * d_global + ``lost_margin`` [m]. With s_guess=None the
        search is global (k-d tree over the samples, built once per Path).
        At the path ends s is clamped to 0 / length; e is then still eq. ``lat_err``.
        """
        ax, ay = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = ax.shape
        ax, ay = ax.ravel().copy(), ay.ravel().copy()
        if not (np.all(np.isfinite(ax)) and np.all(np.isfinite(ay))):
            raise PathError("project(): query points contain NaN/inf: pass finite x, y")
        n = ax.size
        if s_guess is None:
            s, _ = self._global(ax, ay) if n else (np.zeros(0), np.zeros(0))
            i = self._segment(s)
            px, py, psi, k, dk = self._eval_seg(s, i)
            e = -(ax - px) * np.sin(psi) + (ay - py) * np.cos(psi)
        else:
            win = _pos_int("window", window)
            sg = np.broadcast_to(np.asarray(s_guess, dtype=float), shape).ravel()
            if not np.all(np.isfinite(sg)):
                raise PathError("project(): s_guess contains NaN/inf: pass finite values or None")
            s, e, px, py, psi, k, dk, i = warm_project(
                self._pathset(), np.zeros(n, dtype=np.intp), ax, ay, sg, win, lambda _p, x, y: self._global(x, y),
                fast=n <= TRACK_MAX_POINTS, lost_ratio=lost_ratio, lost_margin=lost_margin)
        def r(a: np.ndarray) -> np.ndarray:
            return a.reshape(shape)

        return Projection(r(s), r(e), r(px), r(py), r(psi), r(k), r(dk), r(np.asarray(i, dtype=np.intp)))

    def _pathset(self) -> Any:
        """This path as a one-path :class:`~sumo_pf.core.pathset.PathSet` (what the
        projection works on), built once."""
        if self._set is None:
            from .pathset import PathSet

            self._set = PathSet([self])
        return self._set

    def _certificate(self) -> np.ndarray:
        """The tracking certificate tables (:func:`sumo_pf.core.projection.certificate`), built once."""
        if self._cert is None:
            self._cert = certificate(self._s, self._x, self._y, self._psi, self._kappa, self._dkappa)
        return self._cert

    # ------------------------------------------------------------- constructors
    @classmethod
    def straight(cls, length: float, x0: float = 0.0, y0: float = 0.0, psi0: float = 0.0,
                 ds: float = 0.5) -> "Path":
        """Straight line of ``length`` [m] from (x0, y0) [m] with heading psi0 [rad]."""
        length = _pos_int("length", length)
        ds = _pos_int("ds", ds)
        x0, y0, psi0 = _finite("x0", x0), _finite("y0", y0), _finite("psi0", psi0)
        s = _grid(length, ds)
        z = np.zeros_like(s)
        return cls._raw(s, x0 + s * math.cos(psi0), y0 + s * math.sin(psi0), z + psi0, z, z)

    @classmethod
    def circle(cls, radius: float, length: float, x0: float = 0.0, y0: float = 0.0,
               psi0: float = 0.0, left: bool = True, ds: float = 0.5) -> "Path":
        """Circular arc of ``radius`` [m] and ``length`` [m] (may exceed one lap).

        Starts at (x0, y0) with heading psi0 [rad]; ``left`` turns CCW (kappa = +1/radius).
        """
        R = _pos_int("radius", radius)
        length = _pos_int("length", length)
        ds = _pos_int("ds", ds)
        x0, y0, psi0 = _finite("x0", x0), _finite("y0", y0), _finite("psi0", psi0)
        s = _grid(length, ds)
        sg = 1.0 if left else -1.0
        psi = psi0 + sg * s / R
        x = x0 + sg * R * (np.sin(psi) - math.sin(psi0))
        y = y0 - sg * R * (np.cos(psi) - math.cos(psi0))
        k = np.full_like(s, sg / R)
        return cls._raw(s, x, y, psi, k, np.zeros_like(s))

    @classmethod
    def from_curvature(cls, kappa_fn: KappaFn, length: float, x0: float = 0.0, y0: float = 0.0,
                       psi0: float = 0.0, ds: float = 0.5,
                       dkappa_fn: KappaFn | None = None) -> "Path":
        """Integrate psi' = kappa(s), x' = cos psi, y' = sin psi (DOP853, rtol 1e-12).

        kappa_fn: vectorised kappa(s) [1/m]; dkappa_fn: its derivative [1/m^2]
        (None: central difference of kappa_fn with a 1 mm step).
        """
        length = _pos_int("length", length)
        ds = _pos_int("ds", ds)
        x0, y0, psi0 = _finite("x0", x0), _finite("y0", y0), _finite("psi0", psi0)
        s = _grid(length, ds)
        k = np.asarray(kappa_fn(s), dtype=float)
        if k.shape != s.shape:
            k = np.broadcast_to(k, s.shape).astype(float)
        if not np.all(np.isfinite(k)):
            raise PathError("kappa_fn returned NaN/inf on [0, length]: fix kappa_fn")

        def rhs(t: float, q: np.ndarray) -> np.ndarray:
            kk = float(np.asarray(kappa_fn(np.array([t])), dtype=float).ravel()[0])
            return np.array([kk, math.cos(q[0]), math.sin(q[0])])

        from scipy.integrate import solve_ivp

        sol = solve_ivp(rhs, (0.0, length), [psi0, x0, y0], method="DOP853", t_eval=s,
                        rtol=1e-12, atol=1e-12, max_step=max(10 * ds, 1.0))
        if not sol.success:
            raise PathError(f"from_curvature: integration failed ({sol.message}): check kappa_fn")
        psi, x, y = sol.y
        if dkappa_fn is not None:
            dk = np.broadcast_to(np.asarray(dkappa_fn(s), dtype=float), s.shape).astype(float)
        else:
            eps = 1e-3
            dk = (np.asarray(kappa_fn(s + eps), dtype=float) - np.asarray(kappa_fn(s - eps), dtype=float)) / (2 * eps)
            dk = np.broadcast_to(dk, s.shape).astype(float)
        return cls(s, x, y, psi, k, dk)

    @classmethod
    def varying_curvature(cls, kappa_max: float = 0.004 * math.pi, s_T: float = 250.0, N: int = 4,
                          straight_after: float = 500.0, x0: float = 0.0, y0: float = 0.0,
                          psi0: float = 0.0, ds: float = 0.5) -> "Path":
        """Paper eq. ``curv_s_func``: kappa = kappa_max/2 (1 - cos(2 pi s / s_T)) [1/m]
        for s < N s_T [m], then ``straight_after`` [m] of straight line."""
        kmax = _finite("kappa_max", kappa_max)
        s_T = _pos_int("s_T", s_T)
        if int(N) != N or N < 1:
            raise PathError(f"N must be an integer >= 1 (periods), got {N!r}")
        straight_after = _finite("straight_after", straight_after)
        if straight_after < 0.0:
            raise PathError(f"straight_after must be >= 0 m, got {straight_after:g}")
        s_end = N * s_T
        w = 2.0 * math.pi / s_T

        def kf(s: np.ndarray) -> np.ndarray:
            s = np.asarray(s, dtype=float)
            return np.where(s < s_end, 0.5 * kmax * (1.0 - np.cos(w * s)), 0.0)

        def dkf(s: np.ndarray) -> np.ndarray:
            s = np.asarray(s, dtype=float)
            return np.where(s < s_end, 0.5 * kmax * w * np.sin(w * s), 0.0)

        return cls.from_curvature(kf, s_end + straight_after, x0, y0, psi0, ds, dkappa_fn=dkf)

    @classmethod
    def from_lanes(cls, xy: ArrayLike, kappa_limit: float, *, noise: float = 0.01,
                   ds: float = 0.5, speed_band: SpeedBand | None = None,
                   store: "ReferenceLineStore | None" = None) -> "Path":
        """Lane-true C2 path through a polyline (a route's lane centres), |kappa| <= kappa_limit.

        Where the polyline is drivable the path passes within 2 cm of its vertices;
        sharper spots are left locally by the least kappa_limit needs (a position-
        deviation QP solved with OSQP) and the path comes back: see
        :mod:`sumo_pf.core.reference`. Same arguments as :meth:`from_polyline`;
        speed_band (along xy's chord length): spots sharper than the lane's speed allows
        are taken at that speed where a path within the lane can (lane jogs, small kinks);
        store: a :class:`~sumo_pf.core.linestore.ReferenceLineStore` that keeps the reference
        lines across runs (the same path, bit for bit; None: computed each time).
        """
        return cls.from_polyline(xy, kappa_limit, noise=noise, ds=ds, _lane_true=True, _band=speed_band,
                                 _store=store)

    @classmethod
    def from_polyline(cls, xy: ArrayLike, kappa_limit: float, *, noise: float = 0.01,
                      ds: float = 0.5, max_iter: int = 60, _lane_true: bool = False,
                      _band: SpeedBand | None = None, _store: "ReferenceLineStore | None" = None) -> "Path":
        """Smooth C2 path through a polyline (e.g. a SUMO lane shape), |kappa| <= kappa_limit.

        xy: (n, 2) vertices [m]; kappa_limit [1/m]: hard bound on |kappa| everywhere;
        noise [m]: coordinate noise/rounding of the vertices (SUMO: 0.01);
        ds [m]: sample spacing of the result. Sharp kinks are rounded locally, only as
        much as kappa_limit needs. See ``_polyline_samples`` for the algorithm.
        """
        kl = _pos_int("kappa_limit", kappa_limit)
        noise = _pos_int("noise", noise)
        ds = _pos_int("ds", ds)
        P = np.asarray(xy, dtype=float)
        if P.ndim != 2 or P.shape[1] != 2:
            raise PathError(f"from_polyline: xy must have shape (n, 2), got {P.shape}")
        if not np.all(np.isfinite(P)):
            raise PathError("from_polyline: xy contains NaN/inf: drop or repair those vertices")
        P = _clean_polyline(P, max(0.5 * noise, 1e-6))
        if P.shape[0] < 2:
            raise PathError(
                "from_polyline: fewer than 2 distinct vertices: pass at least two points "
                f"more than {max(0.5 * noise, 1e-6):g} m apart"
            )
        a, b = P[0], P[-1]
        d = b - a
        L = float(math.hypot(*d))
        if P.shape[0] == 2:
            # Two distinct vertices (most SUMO lanes): the test below always passes
            # (along = [0, L], off = [0, ~1e-16 L]), so skip its array work.
            return cls.straight(L, a[0], a[1], math.atan2(d[1] / L, d[0] / L), ds=max(ds, L))
        # Fast path: everything within the noise of the end-to-end chord, in order.
        if L > 0.0:
            tx, ty = d / L
            along = (P[:, 0] - a[0]) * tx + (P[:, 1] - a[1]) * ty
            off = -(P[:, 0] - a[0]) * ty + (P[:, 1] - a[1]) * tx
            if np.all(np.abs(off) <= noise) and np.all(np.diff(along) > 0.0):
                return cls.straight(L, a[0], a[1], math.atan2(ty, tx), ds=max(ds, L))
        # Smoothing pulls curvature to zero at the ends of whatever it fits, so fit the
        # polyline continued by its own end arcs and keep only the original span: a lane
        # that starts or ends inside a curve keeps that curve's curvature.
        ext_a = _end_extension(P[::-1], kl, noise)
        ext_b = _end_extension(P, kl, noise)
        if ext_a is not None or ext_b is not None:
            parts = ([ext_a[::-1]] if ext_a is not None else []) + [P] + ([ext_b] if ext_b is not None else [])
            if _lane_true:
                lead = (float(np.sum(np.hypot(*np.diff(np.vstack([ext_a[::-1], P[:1]]), axis=0).T)))
                        if ext_a is not None else 0.0)
                out = _lane_samples(np.concatenate(parts), kl, noise, ds, max_iter,
                                    _band.shifted(lead) if _band is not None else None, _store)
            else:
                out = _polyline_samples(np.concatenate(parts), kl, noise, ds, max_iter)
            if out is not None:
                full = cls._raw(*out)
                la = _EXTEND if ext_a is not None else 0.0
                lb = _EXTEND if ext_b is not None else 0.0
                trimmed = full._trim(P[0], P[-1], la, full.length - lb)
                if trimmed is not None:
                    return trimmed
        out = (_lane_samples(P, kl, noise, ds, max_iter, _band, _store) if _lane_true
               else _polyline_samples(P, kl, noise, ds, max_iter))
        if out is None:
            # Unreachable in practice (the smoothing tends to a straight fit); keep the
            # hard curvature guarantee anyway with the end-to-end chord.
            if L <= 0.0:
                raise PathError("from_polyline: closed degenerate polyline cannot be smoothed: "
                                "pass distinct start and end vertices")
            return cls.straight(L, a[0], a[1], math.atan2(d[1], d[0]), ds=max(ds, L))
        return cls._raw(*out)


_EXTEND = 12.0  # [m] continuation fitted beyond each end of a polyline, then trimmed
_END_FIT = 12.0  # [m] of polyline whose circle fit gives the end curvature


def _end_extension(P: np.ndarray, kappa_limit: float, noise: float) -> np.ndarray | None:
    """Points continuing the polyline P beyond its last vertex along the circle (or
    line) fitted to its last ``_END_FIT`` metres; None when P is too short."""
    seg = np.hypot(*np.diff(P, axis=0).T)
    total = float(seg.sum())
    if total < 2.0 * _END_FIT:
        return None
    back = np.concatenate([[0.0], np.cumsum(seg[::-1])])[::-1]  # arc length to the end
    Q = P[back <= _END_FIT]
    end = P[-1]
    tail = P[-1] - P[-2]
    t = tail / max(float(np.hypot(*tail)), 1e-12)
    kappa = 0.0
    if len(Q) >= 4:  # three points always fit a circle: no evidence of one
        A = np.column_stack([Q[:, 0] - end[0], Q[:, 1] - end[1], np.ones(len(Q))])
        rhs = -((Q[:, 0] - end[0]) ** 2 + (Q[:, 1] - end[1]) ** 2)
        sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
        cx, cy = -0.5 * sol[0], -0.5 * sol[1]
        r2 = cx * cx + cy * cy - sol[2]
        if r2 > 0:
            r = math.sqrt(r2)
            resid = np.abs(np.hypot(Q[:, 0] - end[0] - cx, Q[:, 1] - end[1] - cy) - r)
            if r < 1e5 and resid.max() < 3.0 * noise + 1e-3:
                # tangent at the end: perpendicular to the radius, along the travel
                nx, ny = -cx / r, -cy / r  # unit vector centre -> end
                tt = np.array([-ny, nx])
                if tt @ t < 0:
                    tt = -tt
                # A fit that disagrees with the last segment's direction is no arc:
                # then continue straight along that segment.
                if tt @ t >= math.cos(math.radians(20.0)):
                    side = np.sign(tt[0] * cy - tt[1] * cx)  # centre on the left: turning left
                    kappa = float(np.clip(side / r, -kappa_limit, kappa_limit))
                    t = tt
    u = np.arange(0.5, _EXTEND + 1e-9, 0.5)
    psi0 = math.atan2(t[1], t[0])
    if abs(kappa) < 1e-9:
        return np.column_stack([end[0] + u * t[0], end[1] + u * t[1]])
    return np.column_stack([end[0] + (np.sin(psi0 + kappa * u) - math.sin(psi0)) / kappa,
                            end[1] - (np.cos(psi0 + kappa * u) - math.cos(psi0)) / kappa])


def _clean_polyline(P: np.ndarray, min_sep: float) -> np.ndarray:
    """Drop near-duplicate vertices and out-and-back spikes (turn > 150 deg)."""
    if P.shape[0] == 2 and np.hypot(P[1, 0] - P[0, 0], P[1, 1] - P[0, 1]) > min_sep:
        return P.copy()  # what the loop below returns for two distinct vertices, sooner
    P_end = P[-1].copy()
    for _ in range(P.shape[0] + 1):
        d = np.hypot(*np.diff(P, axis=0).T)
        keep = np.concatenate([[True], d > min_sep])
        P = np.asarray(P[keep])  # boolean indexing is typed Any in numpy's stubs
        if not keep[-1]:
            P[-1] = P_end  # the true end point, not the first of a cluster near it
        if P.shape[0] < 2 or (P.shape[0] == 2 and math.hypot(*(P[1] - P[0])) <= min_sep):
            return P[:1]
        if P.shape[0] < 3:
            return P
        v = np.diff(P, axis=0)
        v /= np.hypot(*v.T)[:, None]
        cos_turn = np.einsum("ij,ij->i", v[:-1], v[1:])
        spike = cos_turn < math.cos(math.radians(150.0))
        if not np.any(spike):
            return P
        # Remove one vertex per run of spikes so neighbours get re-evaluated.
        first = np.flatnonzero(spike)[0] + 1
        P = np.delete(P, first, axis=0)
    return P


def _lane_samples(P: np.ndarray, kl: float, noise: float, ds: float,
                  _max_iter: int = 0, band: SpeedBand | None = None,
                  store: "ReferenceLineStore | None" = None) -> tuple[np.ndarray, ...] | None:
    """Sample table (s, x, y, psi, kappa, dkappa) of the lane-true reference line of P
    (:func:`sumo_pf.core.reference.reference_line`, through ``store`` where given), or
    None when it has none."""
    try:
        line = reference_line if store is None else store.reference_line
        r = line(P, kl, noise=noise, ds=ds, speed_band=band)
    except ReferenceError:
        return None
    return r.s, r.x, r.y, r.psi, r.kappa, r.dkappa


def _diff1(Z: np.ndarray, h: float) -> np.ndarray:
    """First derivative on a uniform grid: central, 2nd-order one-sided at the ends."""
    d = np.empty_like(Z)
    d[1:-1] = (Z[2:] - Z[:-2]) / (2.0 * h)
    d[0] = (-3.0 * Z[0] + 4.0 * Z[1] - Z[2]) / (2.0 * h)
    d[-1] = (3.0 * Z[-1] - 4.0 * Z[-2] + Z[-3]) / (2.0 * h)
    return d


def _diff2(Z: np.ndarray, h: float) -> np.ndarray:
    """Second derivative on a uniform grid (2nd-order one-sided at the ends; m >= 4)."""
    d = np.empty_like(Z)
    d[1:-1] = (Z[2:] - 2.0 * Z[1:-1] + Z[:-2]) / (h * h)
    d[0] = (2.0 * Z[0] - 5.0 * Z[1] + 4.0 * Z[2] - Z[3]) / (h * h)
    d[-1] = (2.0 * Z[-1] - 5.0 * Z[-2] + 4.0 * Z[-3] - Z[-4]) / (h * h)
    return d


def _polyline_samples(P: np.ndarray, kl: float, noise: float, ds: float,
                      max_iter: int) -> tuple[np.ndarray, ...] | None:
    """Sample table (s, x, y, psi, kappa, dkappa) of a smoothed polyline, or None.

    1. Resample the cleaned polyline at a uniform chord step h <= ds.
    2. Whittaker smoother (discrete cubic smoothing spline): minimise
       sum w (z - p)^2 + lam sum (second difference of z)^2 with one banded
       Cholesky (scipy solveh_banded) for x and y together. The local bandwidth
       b = h (lam / w)^(1/4) is set per point: >= b_noise (kills cm rounding
       noise) and ~0.35 x the local vertex spacing, capped at 4 m (so sparse
       vertices on an arc give a smooth curvature, long straights stay straight).
    3. Curvature from central differences. Where |kappa| > 0.97 kappa_limit, divide
       the weights around the spot by (ratio * 1.3)^4 (bandwidth x ratio * 1.3) and
       refit; after a few rounds also raise lam globally; stop when the bound holds.
    4. Arc length from the chords of the smoothed points (+ chord-to-arc term); heading
       and curvature from the C2 spline through them at those arc lengths.
    """
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    U = float(u[-1])
    # short shapes get a finer grid so the Hermite interpolation stays consistent
    # (and sharp limits too: the per-sample turn stays <= ~0.1 rad)
    m = max(int(math.ceil(U / min(ds, 0.5, 0.1 / kl, max(U / 40.0, 0.05)))) + 1, 5)
    uu = np.linspace(0.0, U, m)
    h = uu[1] - uu[0]
    # Box-filtered resampling: the mean of the piecewise-linear polyline over each
    # cell [u - h/2, u + h/2] (exact, via its running integral) so dense noisy
    # vertices are averaged rather than decimated.
    seg_u = np.diff(u)
    cum = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (P[1:] + P[:-1]) * seg_u[:, None], axis=0)])
    edges = np.clip(np.concatenate([[0.0], 0.5 * (uu[1:] + uu[:-1]), [U]]), 0.0, U)
    k = np.clip(np.searchsorted(u, edges, side="right") - 1, 0, seg_u.size - 1)
    t = (edges - u[k])[:, None]
    F = cum[k] + t * P[k] + 0.5 * t * t * (P[k + 1] - P[k]) / seg_u[k, None]
    width = np.diff(edges)
    X = np.diff(F, axis=0) / width[:, None]
    # the ends are pinned to the vertices themselves (lanes must connect)
    X[0], X[-1] = P[0], P[-1]
    seg_len = np.diff(u)
    iseg = np.clip(np.searchsorted(u, uu, side="right") - 1, 0, seg_len.size - 1)
    b_noise = max(1.5, 150.0 * noise)  # [m]; 1.5 m at 1 cm noise
    b_loc = np.clip(0.35 * seg_len[iseg], b_noise, max(4.0, b_noise))
    b_loc = np.minimum(b_loc, max(U / 4.0, h))
    b_ref = float(min(b_noise, max(U / 4.0, h)))
    lam = (b_ref / h) ** 4
    w = (b_ref / b_loc) ** 4
    w[0] *= 10.0
    w[-1] *= 10.0
    main, off1, off2 = _dtd_bands(m)
    ab = np.zeros((3, m))
    target = 0.97 * kl
    w_floor = 1e-9
    for it in range(max_iter):
        ab[0, 2:] = lam * off2
        ab[1, 1:] = lam * off1
        ab[2, :] = w + lam * main
        try:
            Z = solveh_banded_upper(ab, w[:, None] * X)
        except np.linalg.LinAlgError:
            return None
        d1 = _diff1(Z, h)
        d2 = _diff2(Z, h)
        sp2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            kap = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / sp2 ** 1.5
        ok = np.isfinite(kap) & (sp2 > 1e-8)
        ak = np.where(ok, np.abs(kap), np.inf)
        bad = ak > target
        if not np.any(bad):
            break
        ratio = np.minimum(np.where(np.isfinite(ak), ak / target, 10.0), 10.0)
        fac = np.where(bad, (1.3 * ratio) ** 4, 1.0)
        b_now = h * (lam / np.maximum(w, w_floor)) ** 0.25
        rad = int(math.ceil(2.0 * float(np.max(b_now[bad] * 1.3 * ratio[bad])) / h))
        fac = _max_filter(fac, min(2 * rad + 1, 2 * m + 1))
        w = np.maximum(w / fac, w_floor)
        if it >= 8 or np.all(w <= w_floor * 1.0001):
            lam *= 4.0
        if lam > 1e14:
            return None
    else:
        return None
    # heading and curvature of the spline through the points at their arc lengths (the
    # smoothed points are unevenly spaced near a sharp corner: differences on their own
    # parameter tilt the heading by ~ kappa x the spacing change, off the positions)
    table = _arc_table(Z, np.where(ok, kap, 0.0), kl)
    if table is None:
        return None
    s, psi, kap, dk = table
    return s, Z[:, 0], Z[:, 1], psi, kap, dk
