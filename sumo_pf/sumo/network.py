"""Lane paths from SUMO networks: the lanes an ego drives along its route, through the
internal junction lanes, as one continuous :class:`~sumo_pf.core.path.Path`.

Lane choice and lane changes (documented behaviour):

* The ego keeps its lane index along the route while that lane connects to the
  next route edge. When it does not, the path targets the connecting lane nearest
  (by index) to the current one and changes lane *on the edge before the junction*:
  the lateral position is blended from the old to the new lane centre with a C2
  quintic smoothstep over ``lane_change_length`` metres (default 60 m, shortened on
  short edges), ending ``lane_change_margin`` metres before the edge end.
* Through a junction the path follows the connection's ``via`` internal lanes (and
  any chained internal lanes) to the next edge's lane.
* The polyline is smoothed by ``Path.from_polyline``: kinks where lanes meet and
  internal lanes sharper than the vehicle can drive are rounded to at most
  ``kappa_limit``; the path then leaves the drawn lane by what that rounding needs.

All geometry comes from the lane shapes themselves (their own arc length, not the
``length`` attribute, which can differ).
"""

from __future__ import annotations

import gzip
import math
import os
from bisect import bisect_right
from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence, cast

import numpy as np

from ..core.params import Limits, Vehicle, kappa_limit_for, positive_number
from ..core.linestore import ReferenceLineStore
from ..core.path import Path
from ..core.reference import SpeedBand, lane_radius
from .errors import NetworkError, RouteError

__all__ = ["LanePiece", "LanePath", "SharpLane", "RoadNetwork", "load_network", "kappa_limit_for",
           "lane_shapes"]


@dataclass(frozen=True)
class LanePiece:
    """One lane of a lane path: SUMO ids and where it starts on the path [m]."""

    lane_id: str
    edge_id: str
    lane_index: int
    internal: bool
    s_start: float
    route_index: int  # index of the route edge this piece belongs to (internal: the edge before)
    speed: float = math.inf  # lane speed limit [m/s]


@dataclass(frozen=True)
class SharpLane:
    """A lane of the route sharper than the vehicle can turn, and how the path copes.

    needed_radius [m]: the lane's own tightest radius; vehicle_radius [m]: the vehicle's
    minimum (point A at gamma_max); max_deviation [m]: the path's largest distance from
    the lane centre there; s [m]: where on the path; drivable_in_lane: the departure
    stays within the lane (|deviation| + half the vehicle width <= half the lane width)."""

    lane_id: str
    edge_id: str
    needed_radius: float
    vehicle_radius: float
    max_deviation: float
    s: float
    drivable_in_lane: bool
    s_start: float = math.nan  # [m] the lane's span on the path
    s_end: float = math.nan
    #: "radius": the lane is tighter than the vehicle turns; "kink": a corner where lane
    #: polylines meet (or a sparse vertex) that a path within kappa_limit cannot follow
    #: within 2 cm of the centre line, though the lane's radius is not below the vehicle's
    kind: str = "radius"

    def describe(self) -> str:
        if self.kind == "kink":
            return (f"edge {self.edge_id} (lane {self.lane_id}) has a corner the path cannot follow within "
                    f"2 cm at its curvature limit: the path leaves the lane centre by up to "
                    f"{self.max_deviation:.2f} m there (path s={self.s:.0f} m)")
        return (f"edge {self.edge_id} (lane {self.lane_id}) needs a radius of {self.needed_radius:.1f} m, "
                f"below the vehicle's minimum {self.vehicle_radius:.1f} m: the path leaves the lane centre "
                f"by up to {self.max_deviation:.2f} m there (path s={self.s:.0f} m)")


@dataclass(frozen=True)
class LanePath:
    """A route's reference path with the SUMO lanes it runs along.

    shapes: each piece's lane centre line (n, 2) [m] as SUMO draws it; widths: lane
    widths [m]; lane_lengths: each piece's length along its lane [m] (lane-change
    pieces: their share of the edge); blends: (s_start, s_end) [m] of the lane-change
    blends on the path; sharp: lanes sharper than the vehicle can turn (kind "radius")
    and corners the path cannot follow within 2 cm at kappa_limit (kind "kink")."""

    path: Path
    pieces: tuple[LanePiece, ...]
    route: tuple[str, ...]
    max_deviation: float = 0.0  # [m] largest distance of a lane-shape vertex from the path
    deviation_s: float = 0.0  # [m] where on the path that is
    _starts: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.zeros(0))
    #: per piece: does the route visit its edge (internal lanes: the edge before) only once?
    single_visit: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.zeros(0, bool))
    shapes: tuple = field(repr=False, compare=False, default=())
    widths: np.ndarray | None = field(repr=False, compare=False, default=None)  # [m] per piece
    lane_lengths: np.ndarray | None = field(repr=False, compare=False, default=None)  # [m] per piece
    blends: tuple = field(repr=False, compare=False, default=())
    sharp: tuple = field(repr=False, compare=False, default=())
    _segment_cache: dict | None = field(init=False, repr=False, compare=False, default=None)
    _segment_lists: dict | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_starts", np.array([p.s_start for p in self.pieces]))
        counts: dict[str, int] = {}
        for e in self.route:
            counts[e] = counts.get(e, 0) + 1
        object.__setattr__(self, "single_visit", np.array(
            [counts[self.route[p.route_index]] == 1 for p in self.pieces], dtype=bool))

    def piece_index(self, s) -> np.ndarray:
        """Index into ``pieces`` of the lane at path arc length s [m] (vectorised)."""
        return np.clip(np.searchsorted(self._starts, np.asarray(s), side="right") - 1,
                       0, len(self.pieces) - 1)

    def speed_limits(self) -> np.ndarray:
        """Lane speed limit [m/s] at every path sample."""
        limits = np.array([p.speed for p in self.pieces])
        return limits[self.piece_index(self.path.s)]

    def piece_at(self, s: float) -> LanePiece:
        return self.pieces[int(self.piece_index(s))]

    # -- lane-true measures (against the network's lane centre lines, not the path) ----
    def lane_offset(self, x, y, s) -> np.ndarray:
        """Signed distance [m] (> 0: left) of points (x, y) [m] from the centre line of
        the lane the route means at path arc length s [m] (the piece at s); vectorised.
        Each lane's polyline is continued 3 m straight past its ends, so a point just
        beyond a lane's end is measured across the lane, not to its end vertex."""
        x, y, s = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(s, float))
        if not self.shapes:
            return np.full(x.shape, np.nan)
        pj = self.piece_index(s)
        return self.piece_offset(x.ravel(), y.ravel(), pj.ravel()).reshape(x.shape)

    def piece_offset(self, x: np.ndarray, y: np.ndarray, pj: np.ndarray) -> np.ndarray:
        """Signed distance [m] (> 0: left) of points (x, y) [m] (1-D float arrays) from
        the centre line of piece ``pj`` (per point; see :meth:`lane_offset`). The lane
        polylines' segments are prepared once per piece."""
        if not self.shapes:
            return np.full(x.shape, np.nan)
        j0 = int(pj[0]) if len(pj) else 0
        if len(pj) == 1 or bool(np.all(pj == j0)):  # one piece (one ego, or egos on one lane)
            return _segment_distance(self._segments(j0), x, y)
        out = np.full(x.shape, np.nan)
        for j in np.unique(pj):
            sel = pj == j
            out[sel] = _segment_distance(self._segments(int(j)), x[sel], y[sel])
        return out

    def _segments(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Piece j's extended centre line as segments (start points, vectors, squared lengths)."""
        cache = self._segment_cache
        if cache is None:
            cache = {}
            object.__setattr__(self, "_segment_cache", cache)
        seg = cache.get(j)
        if seg is None:
            seg = cache[j] = _polyline_segments(self.shapes[j])
        return seg

    def lane_offset_one(self, x: float, y: float, s: float) -> float:
        """:meth:`lane_offset` of one point on Python floats (the same arithmetic, the
        segments of :meth:`_segments` as lists; the loop's small-ego step)."""
        if not self.shapes:
            return math.nan
        lists = self._segment_lists
        if lists is None:
            lists = {"starts": self._starts.tolist()}
            object.__setattr__(self, "_segment_lists", lists)
        j = bisect_right(lists["starts"], s) - 1  # min(max(j, 0), pieces - 1) written out
        j = 0 if 0 > j else j
        last = len(self.pieces) - 1
        j = last if last < j else j
        seg = lists.get(j)
        if seg is None:
            A, AB, L2 = self._segments(j)
            seg = lists[j] = list(zip(A[:, 0].tolist(), A[:, 1].tolist(), AB[:, 0].tolist(), AB[:, 1].tolist(),
                                      L2.tolist()))
        best, cross = math.inf, 0.0
        for ax, ay, bx, by, l2 in seg:  # the nearest segment (the first of equals), as np.argmin
            rx, ry = x - ax, y - ay
            t = (rx * bx + ry * by) / l2  # min(max(t, 0.0), 1.0) written out (the same result)
            t = 0.0 if 0.0 > t else t
            t = 1.0 if 1.0 < t else t
            dx, dy = rx - t * bx, ry - t * by
            d2 = dx * dx + dy * dy
            if d2 < best:
                best, cross = d2, bx * ry - by * rx
        return math.copysign(math.sqrt(best), cross) if cross != 0.0 else 0.0 * cross

    def path_offset(self, s=None) -> np.ndarray:
        """The path's own signed distance [m] from the lane centre line at arc lengths s
        [m] (default: the path's samples)."""
        s = self.path.s if s is None else np.asarray(s, float)
        p = self.path.evaluate(s)
        return self.lane_offset(p.x, p.y, s)

    def lane_width(self, s) -> np.ndarray:
        """Width [m] of the lane the route means at path arc length s [m]."""
        w = self.widths if self.widths is not None else np.full(len(self.pieces), 3.2)
        return np.asarray(w)[self.piece_index(s)]

    def in_sharp_lane(self, s, margin: float = 0.0) -> np.ndarray:
        """True where path arc length s [m] lies on a lane sharper than the vehicle can
        turn (``sharp``), widened by ``margin`` [m] each side."""
        s = np.asarray(s, float)
        out = np.zeros(s.shape, bool)
        for sh in self.sharp:
            out |= (s >= sh.s_start - margin) & (s <= sh.s_end + margin)
        return out

    def in_lane_change(self, s) -> np.ndarray:
        """True where path arc length s [m] lies in a lane-change blend."""
        s = np.asarray(s, float)
        out = np.zeros(s.shape, bool)
        for a, b in self.blends:
            out |= (s >= a) & (s <= b)
        return out

    @property
    def lane_length(self) -> float:
        """Total length [m] of the route's lanes (what the path stands for)."""
        return float(np.sum(self.lane_lengths)) if self.lane_lengths is not None else self.length

    def route_coverage(self, s_first: float, s_last: float, vehicle: Vehicle,
                       before: tuple[float, float] = (0.0, 0.0)) -> float:
        """Route lane length driven / route lane length, for an ego whose point A went
        from path arc length s_first to s_last [m]: the body covers from its rear bumper
        at the start to its front bumper at the end. ``before``: (lane length driven, lane
        length) [m] of the route on the ego's paths before this one (a lane change's path
        starts on the edge of the change)."""
        ahead = vehicle.rear_to_bumper - vehicle.d  # A to front bumper [m]
        lo = max(s_first + ahead - vehicle.length, 0.0)
        hi = min(s_last + ahead, self.length)
        total = self.lane_length + before[1]
        return (self.lane_length_covered(lo, hi) + before[0]) / total if total > 0 else math.nan

    def body_outside(self, x, y, psi, s, vehicle: Vehicle, width: float = 1.8) -> np.ndarray:
        """Per pose (A at x, y [m], heading psi [rad], path arc length s [m]): is any
        corner of the vehicle body (``width`` [m] wide, bumpers from ``vehicle``)
        outside its lane (|offset from the lane centre| > half the lane width)? Each
        corner is measured against the lane the route means at its own arc length."""
        x, y, psi, s = (np.asarray(a, float) for a in (x, y, psi, s))
        c, sn = np.cos(psi), np.sin(psi)
        ahead = vehicle.rear_to_bumper - vehicle.d
        out = np.zeros(x.shape, bool)
        for along in (ahead, ahead - vehicle.length):
            for side in (0.5 * width, -0.5 * width):
                cx = x + along * c - side * sn
                cy = y + along * sn + side * c
                sc = np.clip(s + along, 0.0, self.length)
                off = self.lane_offset(cx, cy, sc)
                out |= np.abs(off) > 0.5 * self.lane_width(sc)
        return out

    def lane_length_covered(self, s_from: float, s_to: float) -> float:
        """Lane length [m] of the pieces' parts between path arc lengths s_from and s_to
        [m] (each piece counts its lane length in proportion to its path span)."""
        if self.lane_lengths is None:
            return max(min(s_to, self.length) - max(s_from, 0.0), 0.0)
        starts = self._starts
        ends = np.append(starts[1:], self.length)
        span = ends - starts
        part = np.clip(np.minimum(ends, s_to) - np.maximum(starts, s_from), 0.0, None)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(span > 1e-9, part / span, 0.0)
        return float(np.sum(frac * self.lane_lengths))

    @property
    def length(self) -> float:
        return self.path.length


def _polyline_segments(shape: np.ndarray, extend: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments of a polyline continued ``extend`` m straight beyond both ends: start
    points A (m, 2), vectors AB (m, 2), squared lengths (m,) (at least 1e-18)."""
    P = np.asarray(shape, float)
    if len(P) >= 2:
        t0 = P[1] - P[0]
        t1 = P[-1] - P[-2]
        t0 = t0 / max(np.hypot(*t0), 1e-12)
        t1 = t1 / max(np.hypot(*t1), 1e-12)
        P = np.vstack([P[0] - extend * t0, P, P[-1] + extend * t1])
    A, AB = P[:-1], np.diff(P, axis=0)
    return A, AB, np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-18)


def _segment_distance(seg: tuple[np.ndarray, np.ndarray, np.ndarray], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Signed distance [m] (> 0: left of the travel direction) of points from segments
    (:func:`_polyline_segments`): the nearest segment's."""
    A, AB, L2 = seg
    return _nearest_signed(x[:, None] - A[None, :, 0], y[:, None] - A[None, :, 1], AB[None, :, 0], AB[None, :, 1],
                           L2[None, :])


def _segments_distance(segs: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]], x: np.ndarray, y: np.ndarray,
                       row: np.ndarray) -> np.ndarray:
    """:func:`_segment_distance` of each point (x[i], y[i]) from ``segs[row[i]]``, bit for bit,
    in one pass for all points (many egos on many lanes): the segment tables padded to the
    longest by repeating their last segment, which never wins the nearest-segment search
    (its distance equals the real one's, and the first minimum is taken)."""
    cnt = np.array([len(sg[2]) for sg in segs], dtype=np.intp)
    off = np.concatenate(([0], np.cumsum(cnt)[:-1]))
    A = np.concatenate([sg[0] for sg in segs])
    AB = np.concatenate([sg[1] for sg in segs])
    L2 = np.concatenate([sg[2] for sg in segs])
    col = np.arange(int(cnt.max()))
    idx = (off[:, None] + np.minimum(col[None, :], cnt[:, None] - 1))[row]  # (points, longest)
    return _nearest_signed(x[:, None] - A[idx, 0], y[:, None] - A[idx, 1], AB[idx, 0], AB[idx, 1], L2[idx])


def _nearest_signed(rx: np.ndarray, ry: np.ndarray, ABx: np.ndarray, ABy: np.ndarray, L2: np.ndarray) -> np.ndarray:
    """The signed distance of each point (row) from its nearest candidate segment (column):
    rx, ry (points, k) the point less each segment's start, ABx, ABy, L2 the segments'
    vectors and squared lengths (broadcast to that shape)."""
    t = np.clip((rx * ABx + ry * ABy) / L2, 0.0, 1.0)
    dx, dy = rx - t * ABx, ry - t * ABy
    d2 = dx * dx + dy * dy
    k = np.argmin(d2, axis=1)
    r = np.arange(rx.shape[0])
    cross = (ABx * ry - ABy * rx)[r, k]
    out: np.ndarray = np.sign(cross) * np.sqrt(d2[r, k])
    return out


def _signed_distance(shape: np.ndarray, x: np.ndarray, y: np.ndarray, extend: float = 3.0) -> np.ndarray:
    """Signed distance [m] (> 0: left of the travel direction) of points from a polyline
    continued ``extend`` m straight beyond both ends."""
    return _segment_distance(_polyline_segments(shape, extend), x, y)


def _smoothstep5(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _polyline_arclength(pts: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])


def _resample(pts: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points at fractions u of the polyline's own length."""
    s = _polyline_arclength(pts)
    if s[-1] <= 0:
        return np.repeat(pts[:1], len(u), axis=0)
    su = u * s[-1]
    return np.column_stack([np.interp(su, s, pts[:, 0]), np.interp(su, s, pts[:, 1])])


class RoadNetwork:
    """A SUMO network read with sumolib (internal lanes included), building lane paths.

    Lane paths are cached per (route, first lane) so many egos on one route share one;
    ``line_store`` keeps their reference lines across runs (the same paths, bit for bit).
    """

    def __init__(self, net, file: str, vehicle: Vehicle = Vehicle(),
                 lane_change_length: float = 60.0, lane_change_margin: float = 5.0,
                 kappa_limit: float | None = None, vclass: str = "passenger",
                 vehicle_width: float = 1.8, a_lat_max: float | None = Limits().a_lat_max,
                 line_store: ReferenceLineStore | None = None) -> None:
        self.net = net
        self.file = file
        self.vehicle = vehicle
        self.lane_change_length = lane_change_length
        self.lane_change_margin = lane_change_margin
        self.vclass = vclass  # SUMO vehicle class whose lanes the paths may use
        self.vehicle_width = float(vehicle_width)  # [m] body width (lane departures, sharp lanes)
        # [m/s^2]: the paths take a spot sharper than its lane's speed allows (a lane jog) at
        # that speed where they can within the lane (None: the lanes' geometry only)
        self.a_lat_max = None if a_lat_max is None else positive_number("a_lat_max", a_lat_max, "m/s^2")
        self.kappa_limit = kappa_limit if kappa_limit is not None else kappa_limit_for(vehicle)
        self._cache: dict[tuple, LanePath] = {}
        #: keeps the routes' reference lines across runs (None: each run computes them)
        self.line_store = line_store
        self.has_internal = any(e.getFunction() == "internal" for e in net.getEdges(withInternal=True))
        # Junctions joining edges need internal lanes for their geometry; a lone road does not.
        self.has_junction_links = any(e.getOutgoing() for e in net.getEdges(withInternal=False))

    # -- lookups with clear errors -------------------------------------------------
    def edge(self, edge_id: str):
        try:
            return self.net.getEdge(edge_id)
        except KeyError:
            raise RouteError(f"edge {edge_id!r} is not in network {self.file}") from None

    def lane(self, lane_id: str):
        try:
            return self.net.getLane(lane_id)
        except KeyError:
            raise RouteError(f"lane {lane_id!r} is not in network {self.file}") from None

    # -- lane chains --------------------------------------------------------------
    def _connections(self, lane, to_edge) -> list:
        return [c for c in lane.getOutgoing() if c.getTo() == to_edge]

    def _via_chain(self, conn) -> list:
        """Internal lanes of a connection; a via lane may itself continue via another
        internal lane (junctions with internal stopping points)."""
        chain: list = []
        via, target = conn.getViaLaneID(), conn.getToLane()
        while via and len(chain) < 16:
            try:
                lane = self.net.getLane(via)
            except KeyError:
                break
            chain.append(lane)
            nxt = [c for c in lane.getOutgoing() if c.getToLane() == target]
            via = nxt[0].getViaLaneID() if nxt else None
        return chain

    def _usable_connections(self, lane, to_edge) -> list:
        """Connections of ``lane`` onto ``to_edge`` the ego may use (its vclass on both lanes);
        all of them only where no lane of the edge has a usable one (a route the vclass cannot
        drive: driven as the net draws it). A lane whose only connection leads onto a lane the
        vclass may not use has none, as in SUMO's best lanes, which end there: its driver stops
        the copy at the lane's end (Hamburg ``566711302_0``, onto the bus lane ``566711298#0_0``)."""
        conns = self._connections(lane, to_edge)
        usable = [c for c in conns if self._allowed(c)]
        if usable or not conns:
            return usable
        if any(self._allowed(c) for ln in lane.getEdge().getLanes() for c in self._connections(ln, to_edge)):
            return []
        return conns

    def _allowed(self, conn) -> bool:
        return bool(conn.getFromLane().allows(self.vclass) and conn.getToLane().allows(self.vclass))

    def reach(self, route: Sequence[str]) -> list[dict[int, float]]:
        """Per route edge, per lane index: how far [m] the ego can drive along the route from
        the start of that lane without a lane change (SUMO's best-lanes ``length``, for the
        whole route): the lane's length plus the best reach its connections lead to; ``inf``
        for a lane whose chain reaches the route's end."""
        edges = [self.edge(e) for e in route]
        out: list[dict[int, float]] = [{} for _ in edges]
        for i in range(len(edges) - 1, -1, -1):
            for ln in edges[i].getLanes():
                own = float(ln.getLength())
                if i + 1 == len(edges):
                    out[i][ln.getIndex()] = math.inf
                    continue
                nxt = [out[i + 1].get(c.getToLane().getIndex(), 0.0)
                       for c in self._usable_connections(ln, edges[i + 1])]
                out[i][ln.getIndex()] = own + (max(nxt) if nxt else 0.0)
        return out

    def _best_connection(self, lane, to_edge, reach_next: dict[int, float]):
        """The connection of ``lane`` onto ``to_edge`` whose target lane reaches furthest (ties:
        the target index nearest the lane's own); None without one."""
        conns = [c for c in self._usable_connections(lane, to_edge) if c.getFromLane() == lane]
        if not conns:
            return None
        return max(conns, key=lambda c: (reach_next.get(c.getToLane().getIndex(), 0.0),
                                         -abs(c.getToLane().getIndex() - lane.getIndex())))

    def _change_edge(self, edges: list, i: int, cur, reach: list[dict[int, float]]) -> int:
        """Where a lane change the lane ``cur`` of route edge i needs is made: the last edge
        of its lane chain (i ..) long enough for a full blend (``lane_change_length`` +
        ``lane_change_margin``), else the chain's longest edge (the earliest of equals)."""
        chain = [(i, float(cur.getLength()))]
        lane = cur
        while chain[-1][0] + 1 < len(edges):
            k = chain[-1][0]
            conn = self._best_connection(lane, edges[k + 1], reach[k + 1])
            if conn is None:
                break
            lane = conn.getToLane()
            chain.append((k + 1, float(lane.getLength())))
        full = self.lane_change_length + self.lane_change_margin
        fits = [k for k, length in chain if length >= full]
        if fits:
            return fits[-1]
        return max(chain, key=lambda c: (c[1], -c[0]))[0]

    def lane_sequence(self, route: Sequence[str], first_lane: int,
                      forced: Mapping[int, Sequence[tuple[int, float, float]]] | None = None) -> list[tuple]:
        """[(lane, route_index, internal, change_to_lane_or_None, changes)] along the route;
        changes: ((lane, blend window (start, end) [m] or None), ...) of the edge's lane
        changes in order, the last to change_to_lane.

        Strategic lane choice for the whole route (:meth:`reach`): the ego keeps its lane
        while that lane takes it to the route's end; when it does not, it changes to the
        lane of the edge that reaches furthest (nearest index among equals), on the edge
        :meth:`_change_edge` picks: the last one of its lane chain that holds a full blend.
        ``forced``: {route index: [(target lane index, blend start, blend end [m along the
        edge's first lane]), ...]}: changes the lane-change model asked for
        (:mod:`~sumo_pf.sumo.lanechange`), made on that edge instead of the strategic one."""
        edges = [self.edge(e) for e in route]
        if not edges:
            raise RouteError("empty route: give at least one edge")
        lanes0 = edges[0].getLanes()
        if not 0 <= first_lane < len(lanes0):
            raise RouteError(f"lane index {first_lane} does not exist on edge {route[0]!r} "
                             f"({len(lanes0)} lanes)")
        reach = self.reach(route)
        forced = forced or {}
        seq: list[tuple] = []
        cur = lanes0[first_lane]
        for i, edge in enumerate(edges):
            change, steps = None, cast(tuple, ())
            if forced.get(i):
                lanes, at = edge.getLanes(), cur
                chain = []
                for idx, a, b in forced[i]:
                    if 0 <= idx < len(lanes) and idx != at.getIndex():
                        at = lanes[idx]
                        chain.append((at, (float(a), float(b))))
                if chain:
                    change, steps = chain[-1][0], tuple(chain)
            elif reach[i].get(cur.getIndex(), 0.0) < math.inf and self._change_edge(edges, i, cur, reach) == i:
                allowed = [ln for ln in edge.getLanes() if ln.allows(self.vclass)] or edge.getLanes()
                best = max(reach[i][ln.getIndex()] for ln in allowed)
                good = [ln for ln in allowed if reach[i][ln.getIndex()] >= best - 1e-6]  # inf - x: inf
                tgt = min(good, key=lambda ln: abs(ln.getIndex() - cur.getIndex()))
                if tgt != cur and reach[i][tgt.getIndex()] > reach[i][cur.getIndex()] + 1e-6:
                    change, steps = tgt, ((tgt, None),)
            if i + 1 == len(edges):
                seq.append((cur, i, False, change, steps))
                break
            nxt_edge = edges[i + 1]
            conns = [c for ln in edge.getLanes() for c in self._usable_connections(ln, nxt_edge)]
            if not conns:
                hint = ("it needs a U-turn or a missing connection" if nxt_edge.getToNode() == edge.getFromNode()
                        else "the edges are not connected")
                raise RouteError(f"route edge {edge.getID()!r} has no connection to the next route edge "
                                 f"{nxt_edge.getID()!r} in {self.file} ({hint}): fix the route, "
                                 "e.g. with duarouter --repair")
            leave = change if change is not None else cur
            conn = self._best_connection(leave, nxt_edge, reach[i + 1])
            if conn is None:  # the lane left on has no connection: the nearest lane that has one
                conn = min(conns, key=lambda c: abs(c.getFromLane().getIndex() - leave.getIndex()))
                change = conn.getFromLane()
                change, steps = (None, ()) if change == cur else (change, ((change, None),))
            seq.append((cur, i, False, change, steps))
            for vl in self._via_chain(conn):
                seq.append((vl, i, True, None, None))
            cur = conn.getToLane()
        return seq

    def lane_path(self, route: Sequence[str], first_lane: int = 0,
                  forced: Mapping[int, Sequence[tuple[int, float, float]]] | None = None) -> LanePath:
        """The route's reference path starting on lane index ``first_lane`` of its first edge;
        ``forced``: lane changes asked for on the way (see :meth:`lane_sequence`)."""
        key = (tuple(route), int(first_lane), tuple(sorted((k, tuple(v)) for k, v in (forced or {}).items())))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        seq = self.lane_sequence(route, first_lane, forced)
        chunks: list[np.ndarray] = []
        meta: list[tuple] = []
        chords: list[np.ndarray] = []  # each chunk's cumulative chord length [m]
        splits: list[tuple] = []  # lane changes: (meta index of the target lane, point, chord offset)
        shapes: list[np.ndarray] = []  # per piece: its lane's own centre line
        lengths: list[float] = []  # per piece: its length along the lane [m]
        blend_ends: list[tuple] = []  # (chunk, start xy, start offset, end xy, end offset)
        for lane, ri, internal, change, steps in seq:
            pts = np.asarray(lane.getShape(), dtype=float)
            mids: list = []
            if change is not None:
                chain = [lane] + [c for c, _ in steps]
                own = [np.asarray(ln.getShape(), dtype=float) for ln in chain]
                pts, mids, ends = self._blend(own, [w for _, w in steps])
                lane = change  # the edge is left on the target lane
            if len(pts) < 2:
                continue
            chord = _polyline_arclength(pts)
            if chord[-1] < 1e-6:
                continue
            if mids:
                # the path is in each source lane until it crosses the lane boundary (blend
                # weight 1/2): that is the lane SUMO must be told (moveToXY lane hint)
                done = 0.0
                for k, (mid, end) in enumerate(zip(mids, ends)):
                    if k:
                        splits.append((len(meta), mids[k - 1][0], mids[k - 1][1]))
                    meta.append((chain[k], ri, internal, len(chunks)))
                    blend_ends.append((len(chunks),) + end)
                    shapes.append(own[k])
                    lengths.append(max(mid[1] - done, 0.0))
                    done = mid[1]
                splits.append((len(meta), mids[-1][0], mids[-1][1]))
                shapes.append(own[-1])
                lengths.append(max(float(_polyline_arclength(own[-1])[-1]) - done, 0.0))
            else:
                shapes.append(pts)
                lengths.append(float(chord[-1]))
            meta.append((lane, ri, internal, len(chunks)))
            chunks.append(pts)
            chords.append(chord)
        if not chunks:
            raise RouteError(f"route {list(route)} has no drivable lane geometry in {self.file}")
        if len(chunks) > 1:
            pts = np.concatenate(chunks)
            chord = _polyline_arclength(pts)  # of the joined polyline (joins included)
        else:
            pts, chord = chunks[0], chords[0]
        first = np.cumsum([0] + [len(c) for c in chunks[:-1]])  # each chunk's first vertex in pts
        path = Path.from_lanes(pts, self.kappa_limit, speed_band=self._speed_band(meta, chord[first]),
                               store=self.line_store)
        ci = np.array([m[3] for m in meta], dtype=np.intp)
        start_xy, start_chord = pts[first[ci]].copy(), chord[first[ci]].copy()
        for j, xy, off in splits:
            start_xy[j], start_chord[j] = xy, start_chord[j] + off
        starts = _piece_starts(path, start_xy, start_chord * (path.length / max(chord[-1], 1e-9)))
        pieces = [LanePiece(lane.getID(), lane.getEdge().getID(), lane.getIndex(),
                            internal, float(s0), ri, float(lane.getSpeed()))
                  for (lane, ri, internal, _), s0 in zip(meta, starts)]
        dev, dev_s = _deviation(path, pts, chord)
        scale = path.length / max(chord[-1], 1e-9)
        blends = []
        if blend_ends:
            bxy = np.array([[b[1], b[3]] for b in blend_ends]).reshape(-1, 2)
            boff = np.array([[chord[first[b[0]]] + b[2], chord[first[b[0]]] + b[4]] for b in blend_ends]).ravel()
            bs = path.project(bxy[:, 0], bxy[:, 1], s_guess=boff * scale, window=60.0).s
            blends = [(float(bs[2 * i]), float(bs[2 * i + 1])) for i in range(len(blend_ends))]
        widths = np.array([float(m[0].getWidth()) for m in meta])
        lp = LanePath(path, tuple(pieces), tuple(route), dev, dev_s, shapes=tuple(shapes), widths=widths,
                      lane_lengths=np.array(lengths), blends=tuple(blends))
        object.__setattr__(lp, "sharp", self._sharp_lanes(lp))  # (kinks are found away from these)
        object.__setattr__(lp, "sharp", self._kinks(lp))
        self._cache[key] = lp
        return lp

    def _speed_band(self, meta: list[tuple], chunk_start: np.ndarray) -> SpeedBand | None:
        """Per chunk of the joined polyline (from its chord ``chunk_start`` [m]): the
        curvature a_lat_max / v^2 its lanes' speed limit v allows and the deviation that
        keeps the body in the narrowest of them; None without ``a_lat_max``."""
        if self.a_lat_max is None:
            return None
        speed = np.full(chunk_start.size, 1e-3)
        width = np.full(chunk_start.size, np.inf)
        turns = np.zeros(chunk_start.size, bool)
        for lane, _, _, c in meta:
            speed[c] = max(speed[c], float(lane.getSpeed()))
            width[c] = min(width[c], float(lane.getWidth()))
            turns[c] |= _turn(np.asarray(lane.getShape(), dtype=float)) > JOG_TURN
        # a lane that turns (a junction's turn, a roundabout, a curved road) keeps its own
        # path: cutting it moves the ego across SUMO's lanes there; jogs are lanes that go
        # straight on with a sideways step, and the lanes before and after them
        speed[turns] = 1e-3
        # 10 cm inside the lane's edge: the band is kept from the joined centre lines, and
        # near a joint the lane's own line (which the lane checks measure from) is farther
        margin = np.maximum(0.5 * (width - self.vehicle_width) - 0.1, 0.0)
        return SpeedBand(chunk_start, self.a_lat_max / speed**2, margin)

    def _sharp_lanes(self, lp: LanePath) -> tuple[SharpLane, ...]:
        """The route's lanes sharper than the vehicle's minimum radius, with the path's
        deviation there and whether the departure stays within the lane. Consecutive
        internal lanes (one connection split at an internal stop) count as one turn."""
        r_veh = 1.0 / self.vehicle.kappa_bar
        out: list[SharpLane] = []
        ends = np.append(lp._starts[1:], lp.length)
        groups: list[list[int]] = []
        for j, piece in enumerate(lp.pieces):
            if groups and piece.internal and lp.pieces[groups[-1][-1]].internal:
                groups[-1].append(j)
            else:
                groups.append([j])
        for g in groups:
            s0, s1 = lp.pieces[g[0]].s_start, ends[g[-1]]
            if any(a <= s0 <= b or a <= s1 <= b for a, b in lp.blends):
                continue  # a lane-change piece: the blend is drawn, not the lane
            joined = np.concatenate([lp.shapes[j] if k == 0 else lp.shapes[j][1:] for k, j in enumerate(g)])
            r = lane_radius(joined)
            if not r < r_veh:
                continue
            lo, hi = max(s0 - 1.0, 0.0), min(s1 + 1.0, lp.length)
            s = np.linspace(lo, hi, max(int((hi - lo) / 0.25), 2) + 1)
            p = lp.path.evaluate(s)
            # measured against these lanes only, over their own span (+-1 m)
            off = np.min([np.abs(_signed_distance(lp.shapes[j], p.x, p.y)) for j in g], axis=0)
            i = int(np.argmax(off))
            dev = float(off[i])
            # the path itself must be drivable there (a U-turn the smoother cannot open up
            # keeps the lane's curvature): heading change of its positions per metre
            psi = np.unwrap(np.arctan2(np.diff(p.y), np.diff(p.x)))
            ds = float(s[1] - s[0])
            k_path = float(np.max(np.abs(np.diff(psi)) / ds)) if psi.size > 1 else 0.0
            width = float(min(lp.widths[j] for j in g)) if lp.widths is not None else 3.2
            ok = dev + 0.5 * self.vehicle_width <= 0.5 * width and k_path <= 1.1 * self.kappa_limit
            first = lp.pieces[g[0]]
            edge = first.edge_id if not first.internal else self._route_edge(lp, first)
            out.append(SharpLane(first.lane_id, edge, r, r_veh, dev, float(s[i]), bool(ok), float(s0), float(s1)))
        return tuple(out)

    def _kinks(self, lp: LanePath, tolerance: float = 0.02, step: float = 0.1) -> tuple[SharpLane, ...]:
        """``lp.sharp`` and the corners the path cannot follow at kappa_limit: where it
        leaves the lane centre by more than ``tolerance`` [m] outside the lane-change
        blends and the sharp lanes (``kind="kink"``; ``drivable_in_lane`` when the body
        stays in the lane). A sharp lane's departure that runs on into the lanes next to
        it widens that sharp lane's span instead."""
        s = np.arange(0.0, lp.length, step)
        sharp = list(lp.sharp)
        if s.size < 2 or _is_its_lane(lp):
            return tuple(sharp)
        # the offset only where a kink can be (away from the sharp lanes and the blends),
        # piece by piece over the sorted grid: each point's value is path_offset's
        off = np.zeros(s.shape)
        look = np.flatnonzero(~lp.in_sharp_lane(s, 1.0) & ~lp.in_lane_change(s))
        if look.size:
            sl = s[look]
            p = lp.path.evaluate(sl)
            pieces, row = np.unique(lp.piece_index(sl), return_inverse=True)
            off[look] = np.abs(_segments_distance([lp._segments(j) for j in pieces.tolist()], p.x, p.y, row.ravel()))
        away = off > tolerance
        idx = np.flatnonzero(away)
        if not idx.size:
            return tuple(sharp)
        r_veh = 1.0 / self.vehicle.kappa_bar
        near = 1.0 + 2.0 * step  # [m] a run this close to a sharp lane's span is its departure
        out = []
        for g in np.split(idx, np.flatnonzero(np.diff(idx) > int(2.0 / step)) + 1):
            a, b = float(s[g[0]]), float(s[g[-1]])
            i = int(g[np.argmax(off[g])])
            k = next((k for k, sh in enumerate(sharp) if a <= sh.s_end + near and b >= sh.s_start - near), None)
            if k is not None:
                sh = sharp[k]
                sharp[k] = replace(sh, s_start=min(sh.s_start, a), s_end=max(sh.s_end, b))
                continue
            piece = lp.piece_at(float(s[i]))
            j = int(lp.piece_index(float(s[i])))
            edge = piece.edge_id if not piece.internal else self._route_edge(lp, piece)
            width = float(lp.widths[j]) if lp.widths is not None else 3.2
            ok = float(off[i]) + 0.5 * self.vehicle_width <= 0.5 * width
            out.append(SharpLane(piece.lane_id, edge, lane_radius(lp.shapes[j]), r_veh, float(off[i]), float(s[i]),
                                 bool(ok), a, b, kind="kink"))
        return tuple(sharp) + tuple(out)

    @staticmethod
    def _route_edge(lp: LanePath, piece: LanePiece) -> str:
        """'A -> B' for an internal lane between route edges A and B."""
        ri = piece.route_index
        nxt = lp.route[ri + 1] if ri + 1 < len(lp.route) else "?"
        return f"{lp.route[ri]} -> {nxt}"

    def blend_window(self, lane_length: float, start: float | None = None) -> tuple[float, float]:
        """(start, end) [m along the lane] of a lane-change blend on a lane ``lane_length``
        [m] long: ``lane_change_length`` long, ending ``lane_change_margin`` before the
        lane's end (at most 60 % along a short lane); from ``start`` [m] on (a change the
        lane-change model asked for): as long as fits before that end, at most
        ``lane_change_length``."""
        end = max(lane_length - self.lane_change_margin, 0.6 * lane_length)
        if start is None:
            return max(end - self.lane_change_length, 0.0), end
        return start, min(start + self.lane_change_length, end)

    def _blend(self, lanes: Sequence[np.ndarray], windows: Sequence[tuple[float, float] | None]
               ) -> tuple[np.ndarray, list[tuple[np.ndarray, float]], list[tuple]]:
        """Lane changes on one edge from lane shape ``lanes[0]`` to the parallel ``lanes[1]``,
        then on to ``lanes[2]`` ...: change k over ``windows[k]`` (start, end) [m along
        lanes[0]] (None: :meth:`blend_window`), each a C2 quintic smoothstep. Also per change
        its midpoint (where it crosses into the next lane) with its distance along lanes[0]
        [m], and (start point, its distance, end point, its distance)."""
        a = lanes[0]
        la = _polyline_arclength(a)[-1]
        n = max(int(la / 1.0) + 2, 8)
        u = np.linspace(0.0, 1.0, n)
        win = [w if w is not None else self.blend_window(la) for w in windows]
        if any(w is not None for w in windows):  # the blends' own ends are samples (C2 exactly there)
            u = np.unique(np.concatenate([u, np.clip(np.ravel(win) / max(la, 1e-9), 0.0, 1.0)]))
        P = [_resample(ln, u) for ln in lanes]
        pts = P[0].copy()
        mids: list[tuple[np.ndarray, float]] = []
        ends: list[tuple] = []
        for k, (start, end) in enumerate(win):
            w = _smoothstep5((u * la - start) / max(end - start, 1e-6))
            pts = pts + w[:, None] * (P[k + 1] - P[k])
            um = np.array([0.5 * (start + end) / max(la, 1e-9)])
            mids.append((0.5 * (_resample(lanes[k], um)[0] + _resample(lanes[k + 1], um)[0]), float(um[0] * la)))
            us, ue = np.array([start / max(la, 1e-9)]), np.array([end / max(la, 1e-9)])
            ends.append((_resample(lanes[k], us)[0], float(start), _resample(lanes[k + 1], ue)[0], float(end)))
        return pts, mids, ends


def _piece_starts(path: Path, xy: np.ndarray, guess: np.ndarray, window: float = 60.0) -> np.ndarray:
    """Arc lengths s0 [m] of the pieces' first vertices xy (n, 2); the first is 0.

    Each start is projected with a ``window`` around its own chord estimate ``guess``
    (its arc length along the lane polylines, scaled to the path's length): that
    tells the passes of a route that comes back onto itself apart, which a warm start
    from the previous piece (the way before) did not once a lane is longer than the
    window. Kept non-decreasing along the route."""
    if len(xy) == 1:  # a single lane: nothing to project (most calls when every lane is built)
        return np.zeros(1)
    s = np.zeros(len(xy))
    s[1:] = path.project(xy[1:, 0], xy[1:, 1], s_guess=np.asarray(guess[1:], dtype=float), window=window).s
    return np.maximum.accumulate(s)


def _deviation(path: Path, pts: np.ndarray, chord: np.ndarray | None = None) -> tuple[float, float]:
    """Largest distance [m] of the polyline vertices from the path, and its arc length.

    Vertices are projected in order with warm starts from their chord arc length, so
    a route passing the same place twice is measured against the right pass.
    chord: the polyline's cumulative chord length [m], if already known."""
    if chord is None:
        chord = _polyline_arclength(pts)
    guess = chord * (path.length / max(chord[-1], 1e-9))
    line = _line_of(path)
    if line is not None:
        fast = _line_deviation(line, pts, guess, 30.0)
        if fast is not None:
            return fast
    pr = path.project(pts[:, 0], pts[:, 1], s_guess=guess, window=30.0)
    i = int(np.argmax(np.abs(pr.e)))
    return float(abs(pr.e[i])), float(pr.s[i])


def _line_of(path: Path) -> tuple[float, float, float, float, float] | None:
    """(x0, y0, cos psi, sin psi, length) [m] when the path is exactly one straight
    segment (what ``Path.from_polyline`` returns for a straight lane), else None.

    Its quintic Hermite interpolation is then the line itself (zero curvature, equal
    headings, end points one length apart along the heading)."""
    if len(path) != 2:
        return None
    k, dk, psi = path.kappa, path.dkappa, path.psi
    if k[0] != 0.0 or k[1] != 0.0 or dk[0] != 0.0 or dk[1] != 0.0 or psi[0] != psi[1]:
        return None
    x0, y0, L = float(path.x[0]), float(path.y[0]), path.length
    c, sn = math.cos(float(psi[0])), math.sin(float(psi[0]))
    if abs(path.x[1] - x0 - L * c) > 1e-12 * max(L, 1.0) or abs(path.y[1] - y0 - L * sn) > 1e-12 * max(L, 1.0):
        return None
    return x0, y0, c, sn, L


def _is_its_lane(lp: LanePath) -> bool:
    """Is the path exactly its one lane: a single straight 2-vertex lane and the straight
    path between its two vertices (most lanes of a grid; every ``lane_path([edge])`` of a
    straight edge)? Then every path point lies on the lane's segment: its offset is 0 to
    rounding (1e-9 m), so no kink can exceed a centimetre tolerance."""
    if len(lp.pieces) != 1 or len(lp.shapes) != 1 or len(lp.shapes[0]) != 2:
        return False
    line = _line_of(lp.path)
    if line is None:
        return False
    x0, y0, c, sn, L = line
    P = lp.shapes[0]
    tol = 1e-9 * max(L, 1.0)
    return (abs(P[0, 0] - x0) <= tol and abs(P[0, 1] - y0) <= tol
            and abs(P[1, 0] - (x0 + L * c)) <= tol and abs(P[1, 1] - (y0 + L * sn)) <= tol)


def _line_deviation(line: tuple[float, float, float, float, float], pts: np.ndarray,
                    guess: np.ndarray, window: float) -> tuple[float, float] | None:
    """``_deviation`` against a straight path in closed form: the same windowed
    projection as ``Path.project`` (foot point = the clipped along-track coordinate,
    e = the cross-track coordinate, which on a line does not depend on s). None when
    a foot point sits on a window edge: then project's lost-warm-start logic decides."""
    x0, y0, c, sn, L = line
    rx, ry = pts[:, 0] - x0, pts[:, 1] - y0
    sg = np.clip(guess, 0.0, L)
    lo, hi = np.maximum(sg - window, 0.0), np.minimum(sg + window, L)
    s = np.clip(rx * c + ry * sn, lo, hi)
    tol = 1e-9 * max(L, 1.0)
    if np.any(((s <= lo + tol) & (lo > 0.0)) | ((s >= hi - tol) & (hi < L))):
        return None
    e = np.abs(ry * c - rx * sn)
    i = int(np.argmax(e))
    return float(e[i]), float(s[i])


JOG_TURN = math.radians(30.0)
"""[rad] a lane whose shape turns by more than this end to end is a turn, not a jog: the
speed band leaves it to its lane-true path (``RoadNetwork._speed_band``)."""


def _turn(shape: np.ndarray) -> float:
    """|heading change| [rad] between the first and the last segment of a polyline (0 for
    fewer than 3 vertices)."""
    if shape.shape[0] < 3:
        return 0.0
    a, b = shape[1] - shape[0], shape[-1] - shape[-2]
    return abs(math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]))


def load_network(file: str | os.PathLike, vehicle: Vehicle = Vehicle(), **kw) -> RoadNetwork:
    """Read a .net.xml or .net.xml.gz with internal lanes; clear errors for bad files.
    ``kw``: :class:`RoadNetwork`'s options; its ``line_store`` defaults to the user cache
    (:meth:`ReferenceLineStore.default`: ``SUMO_PF_CACHE_DIR=off`` for none)."""
    import sumolib

    file = os.fspath(file)
    if not os.path.exists(file):
        raise NetworkError(f"network file {file} does not exist")
    if not os.access(file, os.R_OK):
        raise NetworkError(f"network file {file} is not readable (check permissions)")
    try:
        if file.endswith(".gz"):
            with gzip.open(file) as fh:
                fh.read(1)
        net = sumolib.net.readNet(file, withInternal=True)
    except Exception as exc:  # sumolib raises xml parser errors of several kinds
        raise NetworkError(f"cannot read network {file}: {exc.__class__.__name__}: {exc} "
                           "(is it a SUMO .net.xml written by netconvert?)") from None
    if not net.getEdges(withInternal=False):
        raise NetworkError(f"network {file} has no edges")
    if "line_store" not in kw:
        kw["line_store"] = ReferenceLineStore.default()
    rn = RoadNetwork(net, file, vehicle, **kw)
    return rn


def lane_shapes(file: str | os.PathLike, bbox: tuple[float, float, float, float] | None = None) -> list[np.ndarray]:
    """Centre lines of the network's lanes (internal lanes left out), each an (n, 2) array
    of SUMO x, y [m], in the file's edge order; with ``bbox`` (x0, x1, y0, y1) [m] only the
    lanes whose bounding box meets it. For figures: plotting code needs no sumolib."""
    import sumolib

    file = os.fspath(file)
    if not os.path.exists(file):
        raise NetworkError(f"network file {file} does not exist")
    try:
        net = sumolib.net.readNet(file, withInternal=False)
    except Exception as exc:  # sumolib raises xml parser errors of several kinds
        raise NetworkError(f"cannot read network {file}: {exc.__class__.__name__}: {exc}") from None
    out = []
    for edge in net.getEdges():
        for lane in edge.getLanes():
            xy = np.asarray(lane.getShape(), dtype=float)
            if bbox is not None:
                x0, x1, y0, y1 = bbox
                if xy[:, 0].max() < x0 or xy[:, 0].min() > x1 or xy[:, 1].max() < y0 or xy[:, 1].min() > y1:
                    continue
            out.append(xy)
    return out
