"""Lane-true reference lines: a polyline (a route's lane centres) turned into a smooth
curve that stays on it wherever a vehicle can drive it, and leaves it by the least
the curvature limit needs where it cannot.

Three parts, all on points resampled at a uniform step h along the polyline:

1. **On the lanes** (everywhere): a Whittaker smoother (discrete cubic smoothing
   spline, one banded Cholesky) with a small local bandwidth that only removes the
   shape's centimetre rounding. Where the fit is farther than ``tolerance`` from the
   polyline while its curvature is within the limit, the bandwidth is narrowed there
   and the fit repeated.
2. **Departures** (only around spots where that fit is sharper than ``kappa_limit``,
   e.g. a junction's internal lane tighter than the car can turn, or still farther
   than ``tolerance`` from the lane, e.g. a corner between two lane polylines that no
   curve within the limit follows that closely): in a window around the spot, the
   position-deviation smoother of Apollo's reference-line module
   (``fem_pos_deviation_smoother``, its SQP variant) with a sparse objective, a
   linear program solved with HiGHS (scipy.optimize.linprog):

       minimise   sum_i W max(|d_i| - tol, 0) + eps |d_i| + mu |D3 p_i|
       subject to |n_i . D2 p_i| <= l_i^2 kappa_limit   (curvature)
                  |n_i . D3 p_i| <= h^3 kappa_limit / ramp  (continuous curvature)
                  |d_i| <= max_departure                 (bounded deviation)
                  p = the on-lane fit at the window's first and last three points,

   with d_i the signed distance of p_i from the drawn lane (its vertices, not the
   samples), D2/D3 second/third differences, n_i the normals and l_i the spacing of
   the previous solution G (p_i = G_i + l n_i: one unknown per point). Each point
   pays only for its own deviation beyond the tolerance band (an exact L1 penalty):
   the departure stays where the geometry needs it instead of being spread over the
   window as a least-squares objective does; the lane's own vertices between two
   points (a kink's apex) pay theirs too, on the chord plus its bulge. As in Apollo's
   SQP the curvature constraint is linearised about the previous solution, respaced uniformly by arc
   length after each step; the steps converge linearly (each moves ~ 1/3 of the one
   before; stop after a step of < 1.6 cm). All windows of a
   step are one block-diagonal LP. A window whose departure reaches its own border
   is widened. Nothing outside the windows changes.
3. **U-turns** tighter than the car (a heading reversal between straight antiparallel
   lanes less than 2 / kappa_limit apart): no local departure exists; the keyhole turn
   of :mod:`sumo_pf.core.turnaround` replaces that stretch of the line.

Pure numpy + scipy.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
import numpy as np
import numpy.typing as npt

from ._lapack import highs_ds, natural_spline_derivatives, solveh_banded_upper

__all__ = ["Departure", "ReferenceLine", "ReferenceError", "SpeedBand", "lane_radius", "reference_line"]


class ReferenceError(ValueError):
    """The polyline cannot be turned into a reference line (message names the fix)."""


@dataclass(frozen=True)
class Departure:
    """Where the reference line leaves the polyline by more than the tolerance.

    s_start, s_end, s_max: arc lengths on the reference line [m]; max_deviation [m]:
    largest distance from the polyline there; needed_radius [m]: the tightest radius
    of the polyline's own geometry there (1 / its largest |curvature|)."""

    s_start: float
    s_end: float
    s_max: float
    max_deviation: float
    needed_radius: float


@dataclass(frozen=True)
class ReferenceLine:
    """Sample table (s, x, y, psi, kappa, dkappa) of the reference line and its departures."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    dkappa: np.ndarray
    departures: tuple[Departure, ...] = ()


# ----------------------------------------------------------------- resampling
def _resample(P: np.ndarray, ds: float, kl: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Uniform points along the polyline P (box-filtered: the mean of the polyline over
    each cell, so dense noisy vertices are averaged), ends pinned; the step h [m]; the
    vertex spacing at each point; and the nearest point to each vertex."""
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    U = float(u[-1])
    m = max(int(math.ceil(U / min(ds, 0.5, 0.1 / kl, max(U / 40.0, 0.05)))) + 1, 5)
    uu = np.linspace(0.0, U, m)
    seg_u = np.diff(u)
    cum = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (P[1:] + P[:-1]) * seg_u[:, None], axis=0)])
    edges = np.clip(np.concatenate([[0.0], 0.5 * (uu[1:] + uu[:-1]), [U]]), 0.0, U)
    k = np.clip(np.searchsorted(u, edges, side="right") - 1, 0, seg_u.size - 1)
    t = (edges - u[k])[:, None]
    F = cum[k] + t * P[k] + 0.5 * t * t * (P[k + 1] - P[k]) / seg_u[k, None]
    X = np.diff(F, axis=0) / np.diff(edges)[:, None]
    # Sparse vertices are followed along their chords, not along a curve through them:
    # the chords are the lane SUMO drives on (its lateral offset, and lane_dev, measure
    # from them); a vertex whose turn needs more than kappa_limit becomes a departure.
    X[0], X[-1] = P[0], P[-1]
    # vertex spacing at each point (sets the smoothing bandwidth of sparse shapes)
    iseg = np.clip(np.searchsorted(u, uu, side="right") - 1, 0, seg_u.size - 1)
    iv = np.clip(np.round(u / (uu[1] - uu[0])).astype(int), 0, m - 1)
    return X, float(uu[1] - uu[0]), seg_u[iseg], iv


def _curvature(Z: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d1, d2, kappa) of points Z on a uniform parameter step h (central differences,
    2nd-order one-sided at the ends)."""
    d1 = np.empty_like(Z)
    d1[1:-1] = (Z[2:] - Z[:-2]) / (2.0 * h)
    d1[0] = (-3.0 * Z[0] + 4.0 * Z[1] - Z[2]) / (2.0 * h)
    d1[-1] = (3.0 * Z[-1] - 4.0 * Z[-2] + Z[-3]) / (2.0 * h)
    d2 = np.empty_like(Z)
    d2[1:-1] = (Z[2:] - 2.0 * Z[1:-1] + Z[:-2]) / (h * h)
    d2[0] = (2.0 * Z[0] - 5.0 * Z[1] + 4.0 * Z[2] - Z[3]) / (h * h)
    d2[-1] = (2.0 * Z[-1] - 5.0 * Z[-2] + 4.0 * Z[-3] - Z[-4]) / (h * h)
    sp2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        kap = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / sp2**1.5
    kap = np.where(np.isfinite(kap) & (sp2 > 1e-8), kap, np.inf)
    return d1, d2, kap


def _max_filter(x: np.ndarray, size: int) -> np.ndarray:
    """Running maximum of the 1-D array x over ``size`` (odd) points centred on each,
    the border values repeated beyond the ends: what ``scipy.ndimage.maximum_filter1d(x,
    size, mode="nearest")`` gives, in numpy (van Herk / Gil-Werman: block prefix and suffix
    maxima, O(n) for any window; exact: a maximum rounds nothing)."""
    x = np.asarray(x, dtype=float)
    r = (int(size) - 1) // 2
    if r <= 0 or x.size == 0:
        return x.copy()
    w = 2 * r + 1
    n = x.size
    padded = np.concatenate([np.full(r, x[0]), x, np.full(r, x[-1])])
    nb = -(-padded.size // w)
    blocks = np.concatenate([padded, np.full(nb * w - padded.size, -np.inf)]).reshape(nb, w)
    g = np.maximum.accumulate(blocks, axis=1).ravel()  # max from each block's start to i
    h = np.maximum.accumulate(blocks[:, ::-1], axis=1)[:, ::-1].ravel()  # max from i to its block's end
    i = np.arange(n)
    return np.maximum(h[i], g[i + w - 1])


def _dtd_bands(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bands of D^T D for the (m-2) x m second-difference matrix D."""
    i = np.arange(m)
    main = (i <= m - 3) * 1.0 + ((i >= 1) & (i <= m - 2)) * 4.0 + (i >= 2) * 1.0
    j = np.arange(m - 1)
    off1 = -2.0 * (j <= m - 3) - 2.0 * ((j >= 1) & (j <= m - 2))
    off2 = np.ones(max(m - 2, 0))
    return main, off1, off2


def _on_lane_fit(X: np.ndarray, h: float, vertex_gap: np.ndarray, kl: float, noise: float,
                 tolerance: float, P: np.ndarray, iv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whittaker fit of X that removes the rounding noise and stays within ``tolerance``
    of the drawn line X and of every vertex P (nearest sample iv) wherever its curvature
    stays below the limit (bandwidth halved locally there)."""
    m = X.shape[0]
    U = h * (m - 1)
    b_noise = max(1.0, 100.0 * noise)  # [m]: averages SUMO's 1 cm rounding over >= 4 points
    b_loc = np.clip(0.35 * vertex_gap, b_noise, max(4.0, b_noise))
    b_loc = np.minimum(b_loc, max(U / 4.0, h))
    b_ref = float(min(b_noise, max(U / 4.0, h)))
    lam = (b_ref / h) ** 4
    w = (b_ref / b_loc) ** 4
    w_max = (b_ref / max(h, 0.25)) ** 4  # bandwidth >= 1 sample
    w[0] *= 10.0
    w[-1] *= 10.0
    main, off1, off2 = _dtd_bands(m)
    ab = np.zeros((3, m))
    ab[0, 2:] = lam * off2
    ab[1, 1:] = lam * off1
    target = 0.97 * kl
    segs_x = _segments(X)  # (X is the same in every pass)
    near_p = np.clip(iv, 0, m - 2)
    for _ in range(6):
        ab[2, :] = w + lam * main
        Z = solveh_banded_upper(ab, w[:, None] * X)
        _, _, kap = _curvature(Z, h)
        # distance from the lane: at the vertices, and at every point from the drawn
        # line between them (the chords, or the curve through sparse vertices)
        dev = _distance_beyond(X, Z, 2, tolerance, segs=segs_x)
        dev[iv] = np.maximum(dev[iv], _distance_beyond(Z, P, 3, tolerance, near_p))
        tight = (dev > tolerance) & (np.abs(kap) < 0.8 * target) & (w < w_max)
        if not np.any(tight):
            break
        b_now = h * (lam / w) ** 0.25
        rad = max(int(math.ceil(2.0 * float(np.max(b_now[tight])) / h)), 1)
        grow = _max_filter(np.where(tight, 16.0, 1.0), min(2 * rad + 1, 2 * m + 1))
        w = np.minimum(w * grow, np.maximum(w_max, w))
    return Z, dev


# ----------------------------------------------------------------- departures (QP)
def _guide(R: np.ndarray, Zb: np.ndarray, h: float, kl: float) -> np.ndarray | None:
    """A first guess for the window: R smoothed (fixed ends = Zb's first/last three
    points) until its radius is >= 1 / (1.5 kappa_limit), so the normals the QP moves
    the points along do not cross within the departure."""
    n = R.shape[0]
    main, off1, off2 = _dtd_bands(n)
    w = np.ones(n)
    w[[0, 1, 2, -3, -2, -1]] = 1e8
    target = R.copy()
    target[:3], target[-3:] = Zb[:3], Zb[-3:]
    for b in (1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0):
        lam = (b / h) ** 4
        ab = np.zeros((3, n))
        ab[0, 2:] = lam * off2
        ab[1, 1:] = lam * off1
        ab[2, :] = w + lam * main
        G = solveh_banded_upper(ab, w[:, None] * target)
        _, _, k = _curvature(G, h)
        if np.all(np.abs(k[3:-3]) <= 1.5 * kl):
            return G
    return None


_D3C = (-1.0, 3.0, -3.0, 1.0)


def _d3(v: np.ndarray) -> np.ndarray:
    """Third differences D3 v (rows -1, 3, -3, 1)."""
    return np.diff(v, 3, axis=0)


class _WindowLP:
    """The position-deviation program of one window, as a linear program (HiGHS, via
    scipy.optimize.linprog) in the points' signed deviations d from the lane.

    Per SQP step the points move along their normals by l (p = G + l n); d = off + l is
    their signed deviation from the lane and k3 the normal part of their third
    differences (the curvature's rate):

        minimise   sum_i (W max(|d_i| - tol, 0) + eps |d_i|) + sum_j mu v_j
        subject to |n_j . D2 p_j| <= c2_j        (curvature bound)
                   v_j >= |k3_j|, v_j <= h^3 sigma (curvature rate: continuous curvature)
                   |d_i| <= bound, l = 0 at the fixed points.

    Each free point's deviation is one variable split by sign and by the band, d = p1 +
    p2 - q1 - q2 with 0 <= p1, q1 <= tol (cost eps) and 0 <= p2, q2 <= bound - tol (cost
    W + eps): the convex piecewise-linear penalty is then a linear cost on bounded
    columns, with no rows of its own (the simplex fills p1 before p2). Every term is
    linear (sparse L1 objectives): a departure is not spread over the window, each point
    pays only its own excess, and the solve is exact (simplex)."""

    def __init__(self, n: int, weight: float, eps: float, mu: float) -> None:
        self.n = n
        self.weight, self.eps, self.mu = weight, eps, mu
        i, k = np.arange(n - 2), np.arange(n - 3)
        self.c_rows, self.c_cols = np.repeat(i, 3), np.column_stack([i, i + 1, i + 2]).ravel()
        self.k_rows, self.k_cols = np.repeat(k, 4), np.column_stack([k, k + 1, k + 2, k + 3]).ravel()

    def program(self, nrm: np.ndarray, c2: np.ndarray, b2: np.ndarray, off: np.ndarray, b3: np.ndarray,
                tol: float, free: np.ndarray, bound: float, v_max: np.ndarray,
                verts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
                bound_vertices: bool = False,
                ease: tuple[np.ndarray, np.ndarray, float, float] | None = None
                ) -> tuple[np.ndarray, _Coo, np.ndarray, np.ndarray]:
        """(cost, A_ub, b_ub, bounds) of the LP in x = (p1, p2, q1, q2, v, t_v) for the
        normals nrm (n, 2). c2, b2: the curvature bounds and the normal second
        differences of the points now (n - 2,); off: their signed deviation (n,); b3:
        their normal third differences (n - 3,); free: the points that move (n,); bound:
        on |d|; v_max: bound on |k3| (n - 3,); verts: the lane vertices between points a
        and a + 1 (``_vertex_rows``), whose deviation is const + ca l_a + cb l_(a+1);
        bound_vertices: their deviation is bounded by ``bound`` too (else only paid for).
        ease (a, r3, t_max, t_cost): one more column t in [0, t_max] [1/m] at cost t_cost per
        1/m that raises each curvature bound by a_j t (a_j = its row's 1 / (0.97 kv)) and
        each curvature rate bound by r3 t (rows v_j - r3 t <= v_max_j; v unbounded above
        then): the least uniform excess over the base bounds, the gentlest curve there is.
        A_ub as its (row, column, value) entries (``_Coo``)."""
        n, m3 = self.n, self.n - 3
        a0 = np.einsum("ij,ij->i", nrm[1:-1], nrm[:-2])
        a2 = np.einsum("ij,ij->i", nrm[1:-1], nrm[2:])
        # third differences at j (rows -1, 3, -3, 1 over points j .. j + 3), normal of j + 1
        c = nrm[1:-2]
        d3 = np.column_stack([np.einsum("ij,ij->i", c, nrm[s:s + m3]) * _D3C[s] for s in range(4)])
        cv = (np.column_stack([a0, np.full(n - 2, -2.0), a2]) / c2[:, None]).ravel()
        kv = d3.ravel()
        k = 0 if verts is None else int(verts[0].size)
        # rows: curvature <= (n - 2), curvature >= (n - 2), k3 - v <= (m3), -k3 - v <= (m3),
        # vertex deviation - t_v <= (k), -deviation - t_v <= (k); the entries in the moves l
        nc = n - 2
        r_l = [self.c_rows, nc + self.c_rows, 2 * nc + self.k_rows, 2 * nc + m3 + self.k_rows]
        c_l = [self.c_cols, self.c_cols, self.k_cols, self.k_cols]
        v_l = [cv, -cv, kv, -kv]
        rhs = [(c2 - b2) / c2, (c2 + b2) / c2, -b3, b3]
        if verts is not None and k:
            a, ca, cb, const = verts
            r = np.arange(k)
            r0 = 2 * nc + 2 * m3
            rr, cc, vv = np.concatenate([r, r]), np.concatenate([a, a + 1]), np.concatenate([ca, cb])
            r_l += [r0 + rr, r0 + k + rr]
            c_l += [cc, cc]
            v_l += [vv, -vv]
            rhs += [tol - const, tol + const]
        rows, cols, vals = np.concatenate(r_l), np.concatenate(c_l), np.concatenate(v_l)
        n_rows = 2 * nc + 2 * m3 + 2 * k
        # l = d - off at the free points (0 at the fixed ones), d = p1 + p2 - q1 - q2
        fi = np.cumsum(free) - 1
        nf = int(fi[-1]) + 1
        on = free[cols]
        rows, cols, vals = rows[on], fi[cols[on]], vals[on]
        b_ub = np.concatenate(rhs) + np.bincount(rows, weights=vals * off[free][cols], minlength=n_rows)
        # the other columns: v (-1 in the k3 rows), t_v (-1 in the vertex rows)
        jv = np.arange(m3)
        jt = np.arange(k)
        all_rows = np.concatenate([rows, rows, rows, rows, 2 * nc + jv, 2 * nc + m3 + jv,
                                   2 * nc + 2 * m3 + jt, 2 * nc + 2 * m3 + k + jt])
        all_cols = np.concatenate([cols, nf + cols, 2 * nf + cols, 3 * nf + cols, 4 * nf + jv, 4 * nf + jv,
                                   4 * nf + m3 + jt, 4 * nf + m3 + jt])
        all_vals = np.concatenate([vals, vals, -vals, -vals, -np.ones(2 * m3), -np.ones(2 * k)])
        n_cols = 4 * nf + m3 + k
        if ease is not None:
            a_t, r3, t_max, t_cost = ease
            r_c = np.arange(nc)
            r_v = 2 * nc + 2 * m3 + 2 * k + jv
            all_rows = np.concatenate([all_rows, r_c, nc + r_c, r_v, r_v])
            all_cols = np.concatenate([all_cols, np.full(2 * nc, n_cols), 4 * nf + jv, np.full(m3, n_cols)])
            all_vals = np.concatenate([all_vals, -a_t, -a_t, np.ones(m3), -r3])
            b_ub = np.concatenate([b_ub, v_max])
            n_cols += 1
            n_rows += m3
        A_ub = _Coo(all_rows, all_cols, all_vals, n_rows, n_cols)
        band = np.full(nf, tol)
        beyond = np.full(nf, max(bound - tol, 0.0))
        cost = np.concatenate([np.full(nf, self.eps), np.full(nf, self.weight + self.eps),
                               np.full(nf, self.eps), np.full(nf, self.weight + self.eps),
                               np.full(m3, self.mu), np.full(k, self.weight)])
        upper = np.concatenate([band, beyond, band, beyond, v_max if ease is None else np.full(m3, np.inf),
                                np.full(k, max(bound - tol, 0.0) if bound_vertices else np.inf)])
        if ease is not None:
            cost = np.append(cost, ease[3])
            upper = np.append(upper, ease[2])
        bounds = np.column_stack([np.zeros(upper.size), upper])
        return cost, A_ub, b_ub, bounds

    @staticmethod
    def moves(x: np.ndarray, off: np.ndarray, free: np.ndarray) -> np.ndarray:
        """The points' moves l (n,) from the solution x of ``program``."""
        nf = int(np.count_nonzero(free))
        d = x[:nf] + x[nf:2 * nf] - x[2 * nf:3 * nf] - x[3 * nf:4 * nf]
        out = np.zeros(off.shape)
        out[free] = d - off[free]
        return out


@dataclass(frozen=True)
class _Coo:
    """A sparse matrix as its entries (row, column, value), no two at one place."""

    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    n_rows: int
    n_cols: int

    @staticmethod
    def block_diag(blocks: list[_Coo]) -> _Coo:
        r0 = np.cumsum([0] + [b.n_rows for b in blocks])
        c0 = np.cumsum([0] + [b.n_cols for b in blocks])
        return _Coo(np.concatenate([b.rows + r0[i] for i, b in enumerate(blocks)]),
                    np.concatenate([b.cols + c0[i] for i, b in enumerate(blocks)]),
                    np.concatenate([b.vals for b in blocks]), int(r0[-1]), int(c0[-1]))

    def csc(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]:
        """(indptr, indices, data, shape): compressed columns, rows ascending in each (what
        scipy.sparse's conversion gives; explicit zeros kept, as it keeps them)."""
        order = np.lexsort((self.rows, self.cols))
        indptr = np.zeros(self.n_cols + 1, dtype=np.int32)
        np.cumsum(np.bincount(self.cols, minlength=self.n_cols), out=indptr[1:])
        return (indptr, self.rows[order].astype(np.int32), self.vals[order].astype(float),
                (self.n_rows, self.n_cols))


def _solve_programs(progs: list[tuple[np.ndarray, _Coo, np.ndarray, np.ndarray]],
                    sizes: list[int]) -> list[np.ndarray | None]:
    """Solve the windows' LPs as one (block diagonal: one HiGHS call per SQP step for
    all windows); the solution x of each, None for a window without a solution."""
    def one(group: list[int]) -> np.ndarray | None:
        c = np.concatenate([progs[i][0] for i in group])
        A = _Coo.block_diag([progs[i][1] for i in group])
        b = np.concatenate([progs[i][2] for i in group])
        bnd = np.vstack([progs[i][3] for i in group])
        return _linprog(c, A.csc(), b, bnd)

    # windows in groups of about _GROUP points: fewer calls than one per window, and
    # smaller LPs than one for all (the simplex's work grows faster than its size)
    groups: list[list[int]] = [[]]
    count = 0
    for i, n in enumerate(sizes):
        if groups[-1] and count + n > _GROUP:
            groups.append([])
            count = 0
        groups[-1].append(i)
        count += n
    xs: list[np.ndarray | None] = [None] * len(progs)
    for g in groups:
        x = one(g)
        if x is None:  # tell the window(s) without a solution from the others
            for i in g:
                xs[i] = one([i])
            continue
        cuts = np.cumsum([0] + [progs[i][0].size for i in g])
        for k, i in enumerate(g):
            xs[i] = x[cuts[k]:cuts[k + 1]]
    return xs


_GROUP = 300  # [points] per LP


def _linprog(c: np.ndarray, A: tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]], b: np.ndarray,
             bounds: np.ndarray) -> np.ndarray | None:
    """x minimising c x subject to A x <= b, bounds[:, 0] <= x <= bounds[:, 1], A as
    compressed columns (indptr, indices, data, shape): ``linprog(method="highs-ds",
    options=dict(HIGHS_DS_OPTIONS))``'s solution, None where its status is not 0 (core/_lapack)."""
    return highs_ds(c, A, b, bounds)


def _uniform(G: np.ndarray) -> np.ndarray:
    """G with its points between the three fixed ones at each end respaced uniformly
    by arc length (so the second differences measure curvature at one spacing)."""
    inner = G[2:-2]
    c = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(inner, axis=0).T))])
    u = np.linspace(0.0, c[-1], len(inner))
    out = G.copy()
    # the points move by a small part of a step: linear interpolation cuts the curve by
    # (shift * h * kappa / 2), sub-millimetre, and the next QP corrects it
    out[2:-2] = np.column_stack([np.interp(u, c, inner[:, 0]), np.interp(u, c, inner[:, 1])])
    return out


def _frame(G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (n, 2) of the points G and their spacing at each interior point (n - 2,)."""
    d = np.empty_like(G)
    d[1:-1] = G[2:] - G[:-2]
    d[0], d[-1] = G[1] - G[0], G[-1] - G[-2]
    d /= np.maximum(np.hypot(*d.T), 1e-12)[:, None]
    chord = np.hypot(*np.diff(G, axis=0).T)
    return np.column_stack([-d[:, 1], d[:, 0]]), 0.5 * (chord[1:] + chord[:-1])


def _signed_offset(Z: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Signed distance [m] (> 0: left of P's direction) of each point Z from the
    polyline P (its nearest segment; every segment searched: P is a window's part)."""
    A, AB = P[:-1], np.diff(P, axis=0)
    L2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-18)
    r = Z[:, None, :] - A[None, :, :]
    t = np.clip(np.einsum("ijk,jk->ij", r, AB) / L2[None, :], 0.0, 1.0)
    dv = r - t[:, :, None] * AB[None, :, :]
    d2 = np.einsum("ijk,ijk->ij", dv, dv)
    k = np.argmin(d2, axis=1)
    rows = np.arange(Z.shape[0])
    cross = AB[k, 0] * r[rows, k, 1] - AB[k, 1] * r[rows, k, 0]
    out: np.ndarray = np.where(cross >= 0.0, 1.0, -1.0) * np.sqrt(d2[rows, k])
    return out


# weights of the window program, per point
_W = 1.0  # [1/m] deviation beyond the tolerance band (the exact L1 penalty)
_EPS = 1e-2  # [1/m] deviation inside the band (pulls to the centre line)
_MU = 2e-3  # [m^2] |normal third difference| / h^2: the curvature's total variation
_RAMP = 1.5  # [m]: the curvature changes by kappa_limit over no less than this


def _vertex_rows(G: np.ndarray, nrm: np.ndarray, b2: np.ndarray,
                 lane: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The lane's vertices that fall between two free points a, a + 1 of G (n, 2): the
    deviation of the path from each, along the path's normal there, as const + ca l_a +
    cb l_(a+1) in the points' moves l. Between the points the path is the chord plus
    its bulge kappa ell^2 tau (1 - tau) / 2 (to the outside of the bend; kappa ell^2 = the
    normal second difference b2). A kink's apex lies between samples: measured at the
    samples alone it could be cut by ~ h sin(phi / 2) / 2 more than the band allows."""
    n = G.shape[0]
    A, AB = G[:-1], np.diff(G, axis=0)
    L2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-18)
    r = lane[:, None, :] - A[None, :, :]
    tau = np.clip(np.einsum("ijk,jk->ij", r, AB) / L2[None, :], 0.0, 1.0)
    d2 = np.einsum("ijk,ijk->ij", r - tau[:, :, None] * AB[None], r - tau[:, :, None] * AB[None])
    a = np.argmin(d2, axis=1)
    ta = tau[np.arange(lane.shape[0]), a]
    keep = (a >= 2) & (a <= n - 4) & (ta > 0.0) & (ta < 1.0)
    a, ta, V = a[keep], ta[keep], lane[keep]
    nv = (1.0 - ta)[:, None] * nrm[a] + ta[:, None] * nrm[a + 1]
    nv /= np.maximum(np.hypot(*nv.T), 1e-12)[:, None]
    q = (1.0 - ta)[:, None] * G[a] + ta[:, None] * G[a + 1]
    bulge = -0.5 * ta * (1.0 - ta) * 0.5 * (b2[a - 1] + b2[a])  # b2[j] is at point j + 1
    const = np.einsum("ij,ij->i", nv, q - V) + bulge
    ca = (1.0 - ta) * np.einsum("ij,ij->i", nv, nrm[a])
    cb = ta * np.einsum("ij,ij->i", nv, nrm[a + 1])
    return a, ca, cb, const


def _solve_windows(wins: list[tuple[np.ndarray, np.ndarray, np.ndarray]], h: float, kl: float, bound: float,
                   tolerance: float, kbs: list[np.ndarray] | None = None,
                   bounds: list[float] | None = None, start: list[np.ndarray] | None = None,
                   steps: int = 8) -> list[np.ndarray | None]:
    """Position-deviation programs on windows (R, Zb, lane): the window points R (n, 2)
    (the polyline samples), the first and last three points fixed to the on-lane fit
    Zb's, the drawn lane ``lane`` (its vertices there). Sequential, as Apollo's
    fem_pos_deviation SQP: each step moves the points of the previous solution G along
    its normals by l (p = G + l n), with the curvature bound on the normal part of
    D2 p at G's spacing (linearised about G) and the deviation from the lane beyond
    ``tolerance`` paid per point (L1, see _WindowLP); all windows in one LP per step.
    kbs: per window, a curvature bound [1/m] per point (default kl everywhere); bounds:
    per window, the bound on |d| [m], of the points and the lane's vertices (default
    ``bound``, on the points only); start: per window, the first guess (default: Zb, or a
    smoothed R where Zb is too sharp); steps: at most this many SQP steps. None: no
    solution for that window."""
    Gs: list[np.ndarray | None] = []
    for R, Zb, _ in wins:
        _, _, kz = _curvature(Zb, h)
        Gs.append(Zb.copy() if np.all(np.abs(kz[3:-3]) <= 1.5 * kl) else _guide(R, Zb, h, kl))
    if start is not None:
        Gs = [g.copy() for g in start]
    lps = {i: _WindowLP(len(w[0]), _W, _EPS, _MU / h**2) for i, w in enumerate(wins)}
    active = [i for i, G in enumerate(Gs) if G is not None]
    for _ in range(steps):
        if not active:
            break
        progs, frames = [], []
        for i in active:
            G = Gs[i]
            assert G is not None
            n = G.shape[0]
            nrm, ell = _frame(G)
            c2 = 0.97 * ell**2 * (kl if kbs is None else kbs[i][1:-1])
            ease = None
            if kbs is not None:  # the least excess over the band's bounds (up to kl)
                kb = kbs[i]
                # points already at kl (no band there: a turn) keep kl, t raises the others'
                banded = kb < kl
                ease = (np.where(banded[1:-1], 1.0 / (0.97 * kb[1:-1]), 0.0),
                        np.where(banded[1:-2], h**3 / _RAMP, 0.0),
                        max(kl - float(kb[banded].max(initial=0.0)), 0.0), _T_COST)
            b2 = np.einsum("ij,ij->i", nrm[1:-1], G[2:] - 2.0 * G[1:-1] + G[:-2])
            b3 = np.einsum("ij,ij->i", nrm[1:-2], _d3(G))
            off = _signed_offset(G, wins[i][2])  # along G's normal: the lane's, to first order
            free = np.ones(n, bool)
            free[[0, 1, 2, -3, -2, -1]] = False
            # the curvature's rate |kappa'| <= kl / _RAMP (rows reaching a fixed end may keep
            # the on-lane fit's own)
            # (a band's curvature too: its spline would ring at a step of the bound)
            v_max = np.full(n - 3, h**3 * kl / _RAMP) if kbs is None else h**3 * kbs[i][1:-2] / _RAMP
            ends = [0, 1, 2, -3, -2, -1]
            v_max[ends] = np.maximum(v_max[ends], 1.01 * np.abs(b3[ends]))
            progs.append(lps[i].program(nrm, c2, b2, off, b3, tolerance, free,
                                        bound if bounds is None else bounds[i], v_max,
                                        _vertex_rows(G, nrm, b2, wins[i][2]), bound_vertices=bounds is not None,
                                        ease=ease))
            frames.append((nrm, off, free))
        sols = _solve_programs(progs, [lps[i].n for i in active])
        still = []
        for i, (nrm, off, free), x in zip(active, frames, sols):
            G = Gs[i]
            if x is None or G is None:
                Gs[i] = None
                continue
            l = _WindowLP.moves(x, off, free)
            Gs[i] = _uniform(G + l[:, None] * nrm)
            if float(np.max(np.abs(l))) >= 1.6e-2:  # the next step would move ~ 1/3 of this
                still.append(i)
        active = still
    return Gs


def _lane_normal(Z: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Left unit normal (n, 2) of the polyline P's segment nearest each point Z."""
    A, AB = P[:-1], np.diff(P, axis=0)
    L2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-18)
    r = Z[:, None, :] - A[None, :, :]
    t = np.clip(np.einsum("ijk,jk->ij", r, AB) / L2[None, :], 0.0, 1.0)
    dv = r - t[:, :, None] * AB[None, :, :]
    k = np.argmin(np.einsum("ijk,ijk->ij", dv, dv), axis=1)
    u = AB[k] / np.sqrt(L2[k])[:, None]
    return np.column_stack([-u[:, 1], u[:, 0]])


def _segments(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The polyline X's segments: start points A, vectors AB and squared lengths L2 (at
    least 1e-18), as ``_distance`` reads them."""
    AB = np.diff(X, axis=0)
    return X[:-1], AB, np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-18)


def _distance(X: np.ndarray, Z: np.ndarray, k: int, near: np.ndarray | None = None,
              segs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Distance [m] of each point Z[i] from the polyline through X, searched over its
    segments near[i] - k .. near[i] + k (default near[i] = i: Z[i] was built from X[i]);
    segs: ``_segments(X)`` if already known."""
    m = X.shape[0]
    A, AB, L2 = _segments(X) if segs is None else segs
    i = np.arange(Z.shape[0]) if near is None else near
    best = np.full(Z.shape[0], np.inf)
    for j in range(-k, k + 1):
        g = np.clip(i + j, 0, m - 2)
        r = Z - A[g]
        t = np.clip(np.einsum("ij,ij->i", r, AB[g]) / L2[g], 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(r - t[:, None] * AB[g]).T))
    return best


def _distance_beyond(X: np.ndarray, Z: np.ndarray, k: int, threshold: float,
                     near: np.ndarray | None = None,
                     segs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """``_distance(X, Z, k, near)`` where it exceeds ``threshold`` [m] (exactly: the same
    arithmetic), and elsewhere a value between it and ``threshold``: the distance from
    the one segment near[i] (one of the 2k + 1 whose minimum ``_distance`` takes), refined
    over all of them only where that exceeds the threshold. For callers that compare with
    the threshold and read the values above it: the fit keeps within centimetres of its
    own segment nearly everywhere, so most points need one segment instead of 2k + 1.
    segs: ``_segments(X)`` if already known (X's segments are built once for both passes)."""
    near = np.arange(Z.shape[0]) if near is None else near
    segs = _segments(X) if segs is None else segs
    out = _distance(X, Z, 0, near, segs)
    far = np.flatnonzero(out > threshold)
    if far.size:
        out[far] = _distance(X, Z[far], k, near[far], segs)
    return out


def _windows(bad: np.ndarray, margin: np.ndarray | int, m: int) -> list[list[int]]:
    """Index windows [a, b] covering runs of ``bad`` with ``margin`` points (per point or
    one for all) each side, merged."""
    idx = np.flatnonzero(bad)
    mg = np.broadcast_to(np.asarray(margin, dtype=np.intp), bad.shape)
    lo = np.maximum(idx - mg[idx], 0)
    hi = np.minimum(idx + mg[idx], m - 1)
    order = np.argsort(lo, kind="stable")
    out: list[list[int]] = []
    for a, b in zip(lo[order].tolist(), hi[order].tolist()):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _depart(X: np.ndarray, Z: np.ndarray, dev: np.ndarray, h: float, kl: float, bound: float,
            tolerance: float, P: np.ndarray, iv: np.ndarray) -> tuple[np.ndarray, list[_Keyhole]]:
    """Replace the fit Z by the program's solution around every spot sharper than the
    limit or farther than ``tolerance`` from the lane (``dev``: the fit's distance from
    it; P the polyline, iv the sample nearest each of its vertices). U-turns between
    antiparallel lanes closer than twice the vehicle's radius are not solved here: they
    are returned as keyhole turns (``_uturn``) to splice in."""
    m = X.shape[0]
    _, _, kap = _curvature(Z, h)
    bad = (np.abs(kap) > 0.97 * kl) | (dev > tolerance)
    bad[:3] = bad[-3:] = False
    if not np.any(bad):
        return Z, []
    Z = Z.copy()
    # window margins [m] (widened below where the departure reaches the border): around
    # a spot sharper than the limit, its turn at the limit and its way back; around a
    # kink within the limit that the fit could not follow closely enough, its rounding
    sharp = np.abs(kap) > 0.97 * kl
    margin = np.where(sharp, int(math.ceil(max(1.5 / kl, 6.0) / h)), int(math.ceil(max(0.6 / kl, 3.0) / h)))
    spans = [(a, b) for a, b in _windows(bad, margin, m) if b - a >= 8]
    holes: list[_Keyhole] = []
    for a0, b0 in spans:
        k_win = np.abs(kap[a0:b0 + 1])
        if np.any(k_win[np.isfinite(k_win)] > 0.97 * kl):
            i = a0 + int(np.argmax(np.where(np.isfinite(k_win), k_win, np.inf)))
            hole = _uturn(X, i, h, kl, tolerance)
            if hole is not None and not any(hole.a <= k.b and k.a <= hole.b for k in holes):
                holes.append(hole)
    # windows a keyhole turn replaces are not solved
    spans = [(a, b) for a, b in spans if not any(a <= k.b and k.a <= b for k in holes)]
    extra = int(math.ceil(4.0 / h))
    for grow in range(4):
        wins = []
        for a0, b0 in spans:
            # the lane's own vertices around the window (the drawn line, not the samples)
            vk = np.flatnonzero((iv >= a0 - extra) & (iv <= b0 + extra))
            lane = P[max(int(vk[0]) - 1, 0):min(int(vk[-1]) + 2, P.shape[0])] if vk.size else X[a0:b0 + 1]
            wins.append((X[a0:b0 + 1], Z[a0:b0 + 1], lane if lane.shape[0] >= 2 else X[a0:b0 + 1]))
        regrow = []
        for (a0, b0), (R, _, lane), sol in zip(spans, wins, _solve_windows(wins, h, kl, bound, tolerance)):
            if sol is None:
                warnings.warn(f"reference line: near ({R[len(R) // 2, 0]:.1f}, {R[len(R) // 2, 1]:.1f}) no path "
                              f"within {bound:.1f} m of the lane keeps |kappa| <= {kl:.3g} 1/m (a U-turn "
                              "tighter than the vehicle turns?): the path keeps the lane's curvature there",
                              stacklevel=3)
                continue
            d_sol = np.abs(_signed_offset(sol, lane))
            edge = max(int(0.15 * (b0 - a0)), 3)
            # (the solution may sit on the band's edge: a departure is what exceeds it)
            at_border = max(d_sol[3:edge].max(initial=0.0), d_sol[-edge:-3].max(initial=0.0)) > tolerance + 2e-3
            if at_border and grow < 3 and (a0 > 0 or b0 < m - 1):
                span = b0 - a0
                regrow.append((max(a0 - span // 2, 0), min(b0 + span // 2, m - 1)))
                continue
            Z[a0:b0 + 1] = sol
        if not regrow:
            break
        regrow = [(a, b) for a, b in regrow if not any(a <= k.b and k.a <= b for k in holes)]
        spans = []
        for a0, b0 in sorted(regrow):  # grown windows that now overlap are solved as one
            if spans and a0 <= spans[-1][1]:
                spans[-1] = (spans[-1][0], max(spans[-1][1], b0))
            else:
                spans.append((a0, b0))
    return Z, holes



# ----------------------------------------------------------------- speed band
@dataclass(frozen=True)
class SpeedBand:
    """Where the lane's speed asks for a gentler curve than the vehicle's limit: from
    each ``start`` [m] of chord length along the polyline (ascending, the first <= 0),
    the curvature a_lat_max / v_lane^2 [1/m] a car at the lane's speed takes within its
    lateral acceleration limit, and ``margin`` [m]: how far the path may leave the lane's
    centre and stay in the lane (half the lane width less half the body width)."""

    start: np.ndarray
    kappa: np.ndarray
    margin: np.ndarray

    def __post_init__(self) -> None:
        for name in ("start", "kappa", "margin"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float).ravel())
        n = self.start.size
        if n == 0 or self.kappa.size != n or self.margin.size != n:
            raise ReferenceError("SpeedBand: start, kappa and margin need one value each per stretch (>= 1)")
        if not (np.all(np.isfinite(self.start)) and np.all(np.diff(self.start) >= 0.0)):
            raise ReferenceError("SpeedBand: start must be finite and ascending [m]")
        if not (np.all(self.kappa > 0.0) and np.all(self.margin >= 0.0)):
            raise ReferenceError("SpeedBand: kappa must be > 0 1/m and margin >= 0 m")

    def shifted(self, by: float) -> "SpeedBand":
        """The band of the polyline with ``by`` [m] of chord put before its start."""
        return SpeedBand(self.start + by, self.kappa, self.margin)

    def at(self, chord: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kappa, margin) at the chord lengths ``chord`` [m] (the first stretch's before it)."""
        k = np.clip(np.searchsorted(self.start, chord, side="right") - 1, 0, self.start.size - 1)
        return self.kappa[k], self.margin[k]


def _ease(X: np.ndarray, Z: np.ndarray, h: float, kl: float, tolerance: float, P: np.ndarray,
          iv: np.ndarray, band: SpeedBand, holes: list[_Keyhole]) -> np.ndarray:
    """Z with the spots sharper than the lane's speed allows (|kappa| > band.kappa: a lane
    jog or a small kink between two lane polylines, which SUMO's cars drive at the lane's
    speed) re-solved for the gentlest curve within the band's margin of the lane (the
    least uniform excess over band.kappa, then the least deviation: ``_WindowLP`` with
    ``ease``): the spot taken as fast as the lane allows, or as near to it as staying in
    the lane permits. Where that gains little (a real curve sharper than its speed:
    cutting it would leave the lane) Z stays as it is and the speed cap slows the car
    there, as the curve needs."""
    m = X.shape[0]
    kv, margin = band.at(h * np.arange(m))
    kv = np.minimum(kv, kl)
    _, _, kap = _curvature(Z, h)
    kap = np.where(np.isfinite(kap), kap, 0.0)
    over = (np.abs(kap) > 1.02 * kv) & (kv < 0.97 * kl)
    over[:3] = over[-3:] = False
    if not np.any(over):
        return Z
    idx = np.flatnonzero(over)
    sign = np.sign(kap[idx])
    cuts = np.flatnonzero((np.diff(idx) > 1) | (np.diff(sign) != 0)) + 1
    spans: list[list[int]] = []
    for run in np.split(idx, cuts):
        a, b = int(run[0]), int(run[-1])
        phi = h * float(np.sum(np.abs(kap[a:b + 1])))  # [rad] the lobe's heading change
        r = 1.0 / float(np.min(kv[a:b + 1]))
        if phi >= 0.9 * math.pi:
            continue
        # an arc at the gentlest radius tried, turning phi, leaves the lane's corner by
        # this: a real curve sharper than its speed needs metres, a jog decimetres
        if r / _EASE * (1.0 / math.cos(0.5 * phi) - 1.0) > 2.0 * float(np.min(margin[a:b + 1])):
            continue
        ext = int(math.ceil((1.5 * r * math.tan(0.5 * phi) + 3.0) / h))
        spans.append([max(a - ext, 0), min(b + ext, m - 1)])
    spans.sort()
    merged: list[list[int]] = []
    for a, b in spans:
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    extra = int(math.ceil(4.0 / h))
    reach = int(math.ceil(20.0 / h))
    grow_by = int(math.ceil(10.0 / h))
    todo: list[tuple[int, int, int]] = []  # (a, b, widenings)
    for a, b in merged:
        # the fixed ends must be within the band's curvature: walk out to where they are
        a0, b0 = a, b
        while a > 0 and a0 - a < reach and np.any(np.abs(kap[a:a + 3]) > 0.9 * kv[a:a + 3]):
            a -= 1
        while b < m - 1 and b - b0 < reach and np.any(np.abs(kap[b - 2:b + 1]) > 0.9 * kv[b - 2:b + 1]):
            b += 1
        if b - a >= 12 and not any(a <= k.b and k.a <= b for k in holes):
            todo.append((a, b, 0))
    Z = Z.copy()
    while todo:
        # solved on every other sample (the band's curves are >= 1 / kl / 4.2 in radius:
        # 2h resolves them; the LP is then a quarter of the work), then refined to h
        todo = [(a, b + 1, g) if (b - a) % 2 and b < m - 1 else (a - (b - a) % 2, b, g) for a, b, g in todo]
        wins, kbs, bnds = [], [], []
        for a, b, _ in todo:
            vk = np.flatnonzero((iv >= a - extra) & (iv <= b + extra))
            lane = P[max(int(vk[0]) - 1, 0):min(int(vk[-1]) + 2, P.shape[0])] if vk.size else X[a:b + 1]
            wins.append((X[a:b + 1:2], Z[a:b + 1:2], lane if lane.shape[0] >= 2 else X[a:b + 1]))
            kbs.append(kv[a:b + 1:2])
            bnds.append(max(float(np.min(margin[a:b + 1])), tolerance))
        # two SQP steps: the step at h after them leaves the path within 1 mm of four
        # steps' (15 Hamburg city routes, 24 km) for 13 % less of the band's time
        coarse = _solve_windows(wins, 2.0 * h, kl, 0.0, tolerance, kbs, bnds, steps=2)
        # one step at h from the coarse solution refined (it moves centimetres)
        live = [(i, g) for i, g in enumerate(coarse) if g is not None]
        fine: list[np.ndarray | None] = [None] * len(todo)
        if live:
            span = [slice(todo[i][0], todo[i][1] + 1) for i, _ in live]
            for (i, _), g in zip(live, _solve_windows([(X[w], Z[w], wins[i][2]) for (i, _), w in zip(live, span)],
                                                      h, kl, 0.0, tolerance, [kv[w] for w in span],
                                                      [bnds[i] for i, _ in live],
                                                      start=[_refine(g, Z[w]) for (_, g), w in zip(live, span)],
                                                      steps=1)):
                fine[i] = g
        nxt = []
        for (a, b, grow), (_, _, lane), bnd, sol in zip(todo, wins, bnds, fine):
            if sol is None:
                continue  # the lane-true fit itself leaves the lane there (a departure): keep it
            d_sol = np.abs(_signed_offset(sol, lane))
            _, _, ks = _curvature(sol, h)
            k_new = float(np.max(np.abs(ks[3:-3])))
            if float(np.max(d_sol)) > bnd + 2e-3 or k_new > 1.05 * kl:
                continue
            if k_new * _EASE_GAIN > float(np.max(np.abs(kap[a + 3:b - 2]))):
                continue  # not worth leaving the lane's centre for
            edge = max(int(0.15 * (b - a)), 3)
            if max(d_sol[3:edge].max(initial=0.0), d_sol[-edge:-3].max(initial=0.0)) > tolerance + 2e-3:
                # the easing reaches the window's border: widen it once by 10 m a side, where a
                # gentler curve may fit; after that the solution stands (within the lane and
                # the bounds it is a path, only not the gentlest of a wider window)
                lo, hi = max(a - grow_by, 0), min(b + grow_by, m - 1)
                if grow < 1 and not any(lo <= k.b and k.a <= hi for k in holes):
                    nxt.append((lo, hi, grow + 1))
                    continue
            Z[a:b + 1] = sol
        todo = nxt
    return Z


def _refine(G: np.ndarray, Zw: np.ndarray) -> np.ndarray:
    """The points G (k, 2) on every other sample of the window Zw (2k - 1, 2) with the
    samples between them (four-point cubic midpoints: exact for cubics), the ends' five
    (fixed, and the one between them) Zw's own."""
    out = np.empty_like(Zw)
    out[::2] = G
    out[3:-3:2] = (9.0 * (G[1:-2] + G[2:-1]) - G[:-3] - G[3:]) / 16.0
    out[:5], out[-5:] = Zw[:5], Zw[-5:]
    return out


_EASE = 4.2  # [-] the sharpest eased spot x a_lat_max / v_lane^2 worth a window (speed / 2.0)
_EASE_GAIN = 1.26  # [-] an eased spot is kept where its curvature drops by this (speed x 1.12)
_T_COST = 1e6  # [per 1/m] the curvature's excess over the band, against W per metre of deviation


# ----------------------------------------------------------------- U-turns (keyhole)
@dataclass(frozen=True)
class _Keyhole:
    """A keyhole turn replacing the samples a + 1 .. b - 1: its points (k, 2) [m] in the
    world, the lanes' gap w [m] (signed: > 0 a left U-turn) and its excursion beyond the
    lanes [m]."""

    a: int
    b: int
    points: np.ndarray
    gap: float
    excursion: float


def _uturn(X: np.ndarray, i: int, h: float, kl: float, tolerance: float) -> _Keyhole | None:
    """The keyhole turn at the sharp spot X[i] when the lane there reverses its heading
    between two straight antiparallel runs less than 2 / kappa_limit apart (from the
    geometry of the samples X alone); None when it is not such a U-turn (or the runs are
    too short to hold the turn)."""
    from .turnaround import keyhole_turn

    m = X.shape[0]
    R = 1.0 / kl
    look = int(math.ceil((2.0 * R + 4.0 * _RAMP + 6.0) / h))  # beyond the turn's start
    fit = max(int(math.ceil(4.0 / h)), 2)
    if i - look < 0 or i + look > m - 1:
        return None
    W = X[i - look:i + look + 1]
    u = W[fit] - W[0]
    v = W[-1] - W[-1 - fit]
    nu, nv = float(np.hypot(*u)), float(np.hypot(*v))
    if nu < 1e-9 or nv < 1e-9 or float(u @ v) / (nu * nv) > -math.cos(math.radians(3.0)):
        return None  # not a heading reversal
    u = u / nu
    nrm = np.array([-u[1], u[0]])
    off = (W - W[0]) @ nrm
    along = (W - W[0]) @ u
    gap = float(off[-1])
    if not 1e-3 < abs(gap) < 2.0 * R:
        return None
    # the straight runs: the incoming one from the window's start, the outgoing one to its end
    j_in = int(np.argmax(np.abs(off) > tolerance))
    j_out = W.shape[0] - 1 - int(np.argmax(np.abs(off[::-1] - gap) > tolerance))
    if j_in < fit or W.shape[0] - 1 - j_out < fit:
        return None  # not a clean antiparallel pair of straight lanes
    y0 = float(np.mean(off[:j_in]))
    gap = float(np.mean(off[j_out + 1:])) - y0
    turn = keyhole_turn(abs(gap), kl, _RAMP, h)
    if turn is None:
        return None
    # the middle arc's centre where the straight lanes end (between their two ends)
    xc = 0.5 * (along[j_in - 1] + along[j_out + 1])
    x0 = xc - turn.centre_x
    if not (along[1] < x0 <= along[j_in - 1] and along[-2] < x0 <= along[j_out + 1]):
        return None
    keep_in = np.flatnonzero(along[:j_in] < x0 - 0.3 * h)
    keep_out = np.flatnonzero(along[j_out + 1:] < x0 - 0.3 * h)
    if not keep_in.size or not keep_out.size:
        return None
    sgn = 1.0 if gap > 0.0 else -1.0
    pts = W[0] + np.outer(x0 + turn.x, u) + np.outer(y0 + sgn * turn.y, nrm)
    a = i - look + int(keep_in[-1])
    b = i - look + j_out + 1 + int(keep_out[0])
    return _Keyhole(a, b, pts, gap, turn.excursion)


def _splice(Z: np.ndarray, holes: list[_Keyhole]) -> tuple[np.ndarray, np.ndarray]:
    """Z with each keyhole's points in place of its samples; and per point the sample it
    comes from (-1: a keyhole point)."""
    parts, src, at = [], [], 0
    for k in sorted(holes, key=lambda k: k.a):
        parts += [Z[at:k.a + 1], k.points]
        src += [np.arange(at, k.a + 1), np.full(len(k.points), -1)]
        at = k.b
    parts.append(Z[at:])
    src.append(np.arange(at, Z.shape[0]))
    return np.concatenate(parts), np.concatenate(src)


# ----------------------------------------------------------------- the reference line
def reference_line(P: np.ndarray, kappa_limit: float, *, noise: float = 0.01, ds: float = 0.5,
                   tolerance: float = 0.015, max_departure: float | None = None,
                   speed_band: SpeedBand | None = None) -> ReferenceLine:
    """Reference line of the polyline P (n, 2) [m] with |kappa| <= kappa_limit [1/m].

    noise [m]: rounding of the vertices; ds [m]: sample step; tolerance [m]: distance
    kept from the polyline where it is drivable (1.5 cm: within 2 cm after the path's
    interpolation between samples); max_departure [m]: hard bound on the deviation in a
    departure (default 4 / kappa_limit); speed_band: where set, spots sharper than the
    lane's speed allows are eased within the lane where they can be (``_ease``).
    """
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 2:
        raise ReferenceError(f"reference_line: P must have shape (n >= 2, 2), got {P.shape}")
    kl = float(kappa_limit)
    if not kl > 0.0:
        raise ReferenceError(f"reference_line: kappa_limit must be > 0 1/m, got {kappa_limit!r}")
    bound = float(max_departure) if max_departure is not None else 4.0 / kl
    X, h, gap, iv = _resample(P, ds, kl)
    Z, dev = _on_lane_fit(X, h, gap, kl, noise, tolerance, P, iv)
    Z, holes = _depart(X, Z, dev, h, kl, bound, tolerance, P, iv)
    if speed_band is not None:
        Z = _ease(X, Z, h, kl, tolerance, P, iv, speed_band, holes)
    _, _, kap = _curvature(Z, h)
    src = np.arange(Z.shape[0])
    if holes:
        Z, src = _splice(Z, holes)
        kap = kap[np.maximum(src, 0)]  # (only the two ends are used: never a keyhole point)
    table = _arc_table(Z, np.where(np.isfinite(kap), kap, 0.0), kl)
    if table is None:
        raise ReferenceError("reference_line: the polyline folds onto itself: drop its repeated vertices")
    s, psi, kap, dk = table
    return ReferenceLine(s, Z[:, 0], Z[:, 1], psi, kap, dk, _departures(X, Z, s, h, kl, noise, tolerance,
                                                                        src, holes))


def _arc_table(Z: np.ndarray, kap: np.ndarray,
               kl: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(s, psi, kappa, dkappa) of the points Z (m, 2) by arc length, kap their curvature
    from differences (kept at the two ends); None when two points coincide.

    Heading and curvature are those of the C2 spline through the points at their arc
    lengths, so they agree with the positions between samples (the Path's Hermite
    interpolation) also where the points are unevenly spaced; differences on the
    points' own parameter would tilt the heading there by ~ kappa x the spacing change."""
    chord = np.hypot(*np.diff(Z, axis=0).T)
    kmid = 0.5 * (kap[1:] + kap[:-1])
    ds_arc = chord * (1.0 + (chord * kmid) ** 2 / 24.0)
    if np.any(ds_arc <= 0.0):
        return None
    s = np.concatenate([[0.0], np.cumsum(ds_arc)])
    v, a = natural_spline_derivatives(s, Z)  # CubicSpline(s, Z, bc_type="natural")'s, bit for bit
    psi = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    with np.errstate(divide="ignore", invalid="ignore"):
        ks = (v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / np.hypot(*v.T) ** 3
    # the ends: the spline's natural condition is not the geometry's, keep the differences'
    ks[[0, -1]] = kap[[0, -1]]
    k = np.clip(np.where(np.isfinite(ks), ks, kap), -kl, kl)
    dk = np.gradient(k, s, edge_order=2) if s.size > 2 else np.zeros_like(s)
    return s, psi, k, dk


def _departures(X: np.ndarray, Z: np.ndarray, s: np.ndarray, h: float, kl: float, noise: float,
                tolerance: float, src: np.ndarray, holes: list[_Keyhole]) -> tuple[Departure, ...]:
    """The departures of the points Z (src: the sample of X each comes from, -1 for a
    keyhole turn's points) from the polyline's samples X."""
    on = src >= 0
    dev = np.zeros(Z.shape[0])
    dev[on] = _distance_beyond(X, Z[on], int(math.ceil(4.0 / h)), tolerance + noise, near=src[on])
    out = []
    for k in holes:  # each keyhole turn: measured against the lanes around it
        j = np.flatnonzero(src == k.a)[0] + 1
        pts = slice(j, j + len(k.points))
        lane = X[max(k.a - int(math.ceil(4.0 / h)), 0):k.b + int(math.ceil(4.0 / h)) + 1]
        d = np.abs(_signed_offset(Z[pts], lane))
        i = j + int(np.argmax(d))
        out.append(Departure(float(s[j - 1]), float(s[j + len(k.points)]), float(s[i]), float(d.max()),
                             0.5 * abs(k.gap)))
    off = dev > tolerance + noise
    if not np.any(off):
        return tuple(out)
    # the polyline's own curvature (noise-level smoothing only) gives the needed radius
    _, _, kx = _curvature(_box(X, max(int(round(1.0 / h)), 1)), h)
    kx = kx[np.maximum(src, 0)]
    idx = np.flatnonzero(off)
    cuts = np.flatnonzero(np.diff(idx) > max(int(2.0 / h), 1))
    for grp in np.split(idx, cuts + 1):
        a, b = int(grp[0]), int(grp[-1])
        j = a + int(np.argmax(dev[a:b + 1]))
        lo, hi = max(a - int(5.0 / h), 0), min(b + int(5.0 / h), len(s) - 1)
        kk = np.abs(kx[lo:hi + 1])
        kk = kk[np.isfinite(kk)]
        kmax = float(kk.max()) if kk.size else 0.0
        out.append(Departure(float(s[a]), float(s[b]), float(s[j]), float(dev[j]),
                             1.0 / kmax if kmax > 0 else math.inf))
    return tuple(sorted(out, key=lambda d: d.s_start))


def _box(X: np.ndarray, k: int) -> np.ndarray:
    """Moving average over 2k+1 points (ends kept)."""
    if X.shape[0] < 2 * k + 3:
        return X
    c = np.cumsum(np.vstack([np.zeros((1, 2)), X]), axis=0)
    Y = X.copy()
    Y[k:-k] = (c[2 * k + 1:] - c[:-2 * k - 1]) / (2 * k + 1)
    return Y


def lane_radius(shape: npt.ArrayLike, step: float = 0.25, window: float = 1.5) -> float:
    """The tightest radius [m] of a lane's drawn centre line: the smallest circumradius
    of points ``window`` m before and after each point along it (exact on an arc; a kink
    of angle phi gets ~ window / phi); inf for a straight or short shape."""
    P = np.asarray(shape, dtype=float)
    if P.ndim != 2 or P.shape[0] < 3:
        return math.inf
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    if u[-1] < 2.0 * window + 2.0 * step:
        return math.inf
    uu = np.arange(0.0, u[-1] + 1e-9, step)
    X = np.column_stack([np.interp(uu, u, P[:, 0]), np.interp(uu, u, P[:, 1])])
    k = max(int(round(window / step)), 1)
    A, B, C = X[:-2 * k], X[k:-k], X[2 * k:]
    ab, bc, ca = np.hypot(*(B - A).T), np.hypot(*(C - B).T), np.hypot(*(A - C).T)
    cross = np.abs((B - A)[:, 0] * (C - A)[:, 1] - (B - A)[:, 1] * (C - A)[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = ab * bc * ca / (2.0 * cross)
    r = r[np.isfinite(r)]
    return float(r.min()) if r.size else math.inf
