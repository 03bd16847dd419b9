"""Lane changes from SUMO's lane-change model: when the model wants an ego on another lane,
the ego's path is re-planned onto it.

What comes from SUMO: the decision. Each step, for every ego on a multi-lane edge,
:meth:`~sumo_pf.sumo.backend.SumoBackend.lane_change_state` reads what the vType's
lane-change model (LC2013 by default, with its ``lcStrategic``, ``lcSpeedGain``,
``lcCooperative``, ``lcKeepRight`` ...) wants for SUMO's copy of the ego, left and right;
a wish (strategic, cooperative, speed gain or keep right) that is not blocked is a change.

What sumo_pf does (:class:`LaneChanger`): the geometry. The path is rebuilt
(:meth:`~sumo_pf.sumo.network.RoadNetwork.lane_path` with the change forced on the
current edge): a C2 quintic blend from the ego's position onto the target lane, as long
as network.py's blends (``lane_change_length``, ending ``lane_change_margin`` before the
edge's end), then the rest of the route on lanes (strategic choice for the whole route).
A change is not made inside a junction, inside a blend, when the blend would be shorter
than ``min_length`` [m] or ``min_time`` [s] at the ego's speed, onto a lane with no
connection to the next route edge, nor back within ``hold_time`` [s] of the last one.

During the blend the change is re-checked (``abort``): while SUMO's copy is still on the
origin lane (the path's lane hint switches to the target lane where the blend crosses the
lane boundary, half-way), the model's state for the target side is read every step; when
it turns blocked (a car arrives alongside, a follower closes in: SUMO's own LC2013 would
not start into that gap) the change is aborted: the path is re-planned from the ego's
current pose back onto the origin lane (:func:`abort_path`: the blend's lateral offset,
its slope and curvature at the ego's position continued by a quintic back to the lane
centre, C2, peaking at most ``abort_peak`` of the lane-centre distance off the origin lane,
so the copy never crosses into the blocked lane). Past the half-way point the change is
committed, as SUMO's own lane changes are.

The route plan's own changes (the lanes the route needs, both modes; ``cooperate``) are led
by SUMO's strategic model, as SUMO's own cars change: SUMO's copy keeps strategic changes in its
lane-change mode (:data:`~sumo_pf.sumo.backend.LANE_CHANGE_MODE_STRATEGIC`; with mode 0 LC2013
cancels the wish before it acts on it), so LC2013 adapts the copy's speed for the change (the
ego's speed is SUMO's choice: it falls behind a car beside it) and asks the target lane's
follower to let it in; the geometry is one blend per lane, each started when SUMO's state for
that side says the adjacent lane is free (:meth:`LaneChanger._route_change`): early, where SUMO's
own car would change, or at the planned blend; blocked there, the blend is re-planned
``postpone_time`` later on the edge while a full blend still fits, else it goes on (the lane's
end: the last chance). Measured on a split where the needed lane is occupied alongside
(tests/test_lane_changes.py): SUMO's own driver and the ego 0 emergency brakings, the ego's blind
blend made the car beside brake at 9 m/s^2.

What is kept: :attr:`LaneChanger.made`, a bounded record (the last ``record_max``
changes and aborts: time, ego, edge, from / to lane, reasons) and :attr:`LaneChanger.counts`;
the current path of an ego is its own (``Ego.lane_path``), not kept here.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..core.params import ParameterError
from ..core.path import Path
from .backend import LANE_CHANGE_BITS, LaneChangeBits, SumoBackend
from .network import LanePath, RoadNetwork, _polyline_arclength, _polyline_segments

if TYPE_CHECKING:
    from .egos import EgoArrays

__all__ = ["LANE_CHANGE_MODES", "LaneChangeOptions", "LaneChangeWish", "LaneChangeRecord", "Replan", "LaneChanger",
           "wish_of", "abort_path"]

_log = logging.getLogger(__name__)

LANE_CHANGE_MODES = ("sumo", "none")


@dataclass(frozen=True)
class LaneChangeOptions:
    """mode: "sumo" (changes as SUMO's lane-change model decides) or "none" (the route's
    lanes only); hold_time [s]: no change back within this time of a change; min_length
    [m] / min_time [s]: the shortest blend (in distance / in time at the ego's speed);
    abort: re-check a change during its blend and abort it when the target side turns
    blocked; abort_peak: the largest lateral offset of an abort's return, as a share of the
    lane-centre distance (below 1/2: the copy stays on the origin lane); record_max: how
    many changes :attr:`LaneChanger.made` keeps (the oldest are dropped); cooperate (both
    modes): the route plan's own changes led by SUMO's strategic model, one blend per lane,
    each started when SUMO's state says the adjacent lane is free, else ``postpone_time`` [s]
    (at the ego's speed, at least 1 m) later on the edge while a blend fits (module doc)."""

    mode: str = "none"
    cooperate: bool = True
    postpone_time: float = 1.0
    hold_time: float = 5.0
    min_length: float = 20.0
    min_time: float = 2.0
    abort: bool = True
    abort_peak: float = 0.45
    record_max: int = 10000

    def __post_init__(self) -> None:
        if self.mode not in LANE_CHANGE_MODES:
            raise ParameterError(f"lane_change must be one of {', '.join(LANE_CHANGE_MODES)}, got {self.mode!r}")
        for name in ("hold_time", "min_length", "min_time", "postpone_time"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"lane-change {name} must be a finite number >= 0, got {v!r}")
        if not 0.0 < self.abort_peak < 0.5:
            raise ParameterError(f"lane-change abort_peak must be in (0, 0.5) of the lane-centre distance, "
                                 f"got {self.abort_peak!r}")
        if not (isinstance(self.record_max, int) and self.record_max >= 1):
            raise ParameterError(f"lane-change record_max must be an integer >= 1, got {self.record_max!r}")


@dataclass(frozen=True)
class LaneChangeWish:
    """A change SUMO's model wants: direction (+1 left, -1 right) and its reasons."""

    direction: int
    reasons: tuple[str, ...]


_REASONS = ("strategic", "cooperative", "speed_gain", "keep_right")


def wish_of(state: int, direction: int, bits: LaneChangeBits = LANE_CHANGE_BITS) -> LaneChangeWish | None:
    """The wish in a lane-change state bitset for ``direction`` (+1 left, -1 right): the
    direction bit with a reason, not blocked; None otherwise."""
    if not state & (bits.left if direction > 0 else bits.right) or state & bits.blocked:
        return None
    reasons = tuple(r for r in _REASONS if state & getattr(bits, r))
    if not reasons:
        return None
    return LaneChangeWish(1 if direction > 0 else -1, reasons + (("urgent",) if state & bits.urgent else ()))


@dataclass(frozen=True)
class Replan:
    """An ego's new path: the lane path, A's arc length on it [m] (re-admitted by projection);
    kind "change" (onto ``target_lane``), "abort" (back onto the origin lane,
    ``target_lane``), "route" (the route plan's change, from now one blend per lane to
    ``target_lane``) or "postpone" (the same, later: the adjacent lane is not free)."""

    veh_id: str
    lane_path: LanePath
    s: float
    wish: LaneChangeWish
    edge_id: str
    target_lane: int
    kind: str = "change"
    #: where on the old path [m of arc length] the new one starts (a change's path covers the
    #: route from the edge it is made on; an abort's the old path's own route: 0)
    s_cut: float = 0.0


@dataclass(frozen=True)
class LaneChangeRecord:
    """One change made or aborted: time [s], ego, edge, lane index from / to, the model's
    reasons, kind ("change", "abort": ``to_lane`` is then the origin lane again, "route" or
    "postpone": the route plan's change to ``to_lane``, started now / moved later)."""

    time: float
    veh_id: str
    edge_id: str
    from_lane: int
    to_lane: int
    reasons: tuple[str, ...]
    kind: str = "change"


@dataclass(frozen=True)
class _Blending:
    """A change in its blend: what an abort needs (the path before it and its blend)."""

    lane_path: LanePath  # the path with the change
    direction: int
    edge_id: str
    origin_lane: str  # SUMO lane id
    origin_index: int
    target_index: int
    a: float  # the blend on lane_path [m of arc length]
    e: float
    forced_before: dict  # the forced changes without this one
    width: float  # lane-centre distance [m], signed (+ left)
    reasons: tuple[str, ...]


class LaneChanger:
    """Reads SUMO's lane-change wishes for the egos and re-plans their paths (module doc)."""

    def __init__(self, network: RoadNetwork, options: LaneChangeOptions = LaneChangeOptions()) -> None:
        self.network = network
        self.options = options
        self._last: dict[str, tuple[float, int]] = {}  # veh_id -> (time [s], direction) of its last change
        self._forced: dict[str, dict[int, list[tuple[int, float, float]]]] = {}
        self.queries = 0  #: lane-change states read (for the cost figure)
        #: the last ``options.record_max`` changes and aborts, oldest first
        self.made: deque[LaneChangeRecord] = deque(maxlen=options.record_max)
        #: all changes and aborts of the run (and "route" / "postpone": the route plan's, when made)
        self.counts = {"change": 0, "abort": 0}
        self._blending: dict[str, _Blending] = {}
        self._started: dict[str, tuple[LanePath, float]] = {}  # veh_id -> (path, blend start [m]) started
        self._route_forced: dict[str, set[int]] = {}  # veh_id -> route indices its route plan's change re-planned
        self._n_lanes: dict[str, int] = {}
        self._gate: tuple["EgoArrays", np.ndarray, list[bool]] | None = None

    def forget(self, veh_id: str) -> None:
        self._route_forced.pop(veh_id, None)
        self._started.pop(veh_id, None)
        self._last.pop(veh_id, None)
        self._forced.pop(veh_id, None)
        self._blending.pop(veh_id, None)

    def _record(self, t: float, plan: Replan, from_lane: int) -> None:
        self.made.append(LaneChangeRecord(t, plan.veh_id, plan.edge_id, from_lane, plan.target_lane,
                                          plan.wish.reasons, plan.kind))
        self.counts[plan.kind] = self.counts.get(plan.kind, 0) + 1

    def plans(self, sim: SumoBackend, b: "EgoArrays", t: float) -> list[Replan]:
        """The re-plans of this step for the egos of ``b`` (state at time t [s]). Only egos on
        a lane piece of a multi-lane edge (not a junction) are asked about (vectorised gate)."""
        out: list[Replan] = []
        dt = float(sim.step_length)
        if b.floats:  # a few egos: the gate on Python floats (numpy's per-call cost dominates)
            lt = b.lists()
            X, Y, V = lt[0], lt[1], lt[4]
            s_all = [si + vi * dt for si, vi in zip(lt[3], V)]  # about where A is now
            pj = b.piece_index_list(s_all)
            gate = self._gate[2] if self._gate is not None and self._gate[0] is b else self._changeable_list(b)
            cand = [i for i, j in enumerate(pj) if gate[j]]
        else:
            X, Y, V = b.x, b.y, b.v
            s_arr = b.s + b.v * dt
            pj_arr = b.piece_index(s_arr)
            cand = np.flatnonzero(self._changeable(b)[pj_arr]).tolist()
            s_all, pj = s_arr.tolist(), pj_arr.tolist()
        done: set[str] = set()
        if self._blending:
            at = {vid: i for i, vid in enumerate(b.ids)}
            for vid in list(self._blending):
                i = at.get(vid)
                if i is None:
                    continue
                ab = self._recheck(sim, vid, b.egos[i].lane_path, s_all[i], float(X[i]), float(Y[i]),
                                   float(V[i]), float(b.b_ahead[i]), dt, t)
                if ab is not None:
                    out.append(ab)
                    done.add(vid)
        for i in cand:
            ego = b.egos[i]
            if ego.veh_id in done:
                continue
            lp, s = ego.lane_path, s_all[i]
            if self.options.cooperate and lp.blends and ego.veh_id not in self._blending:
                route = self._route_change(sim, ego.veh_id, lp, s, float(X[i]), float(Y[i]), float(V[i]),
                                           float(b.b_ahead[i]), dt, t)
                if route is not None:
                    out.append(route)
                    continue
            if self.options.mode == "none":
                continue
            if s >= lp.length or any(a - self.options.min_length <= s <= e for a, e in lp.blends):
                continue  # inside a blend, or one begins just ahead
            j = pj[i]
            wish = self._wish(sim, ego.veh_id, b.piece_lane[j], self._lanes(b.piece_edge[j]), t)
            if wish is None:
                continue
            piece = lp.piece_at(s)
            plan = self._replan(sim, ego.veh_id, lp, piece, s, float(X[i]), float(Y[i]), float(V[i]), wish)
            if plan is not None:
                self._last[ego.veh_id] = (t, wish.direction)
                self._record(t, plan, piece.lane_index)
                out.append(plan)
        return out

    def _route_change(self, sim: SumoBackend, veh_id: str, lp: LanePath, s: float, x: float, y: float,
                      v: float, ahead: float, dt: float, t: float) -> Replan | None:
        """The route plan's lane change on the ego's edge, led by SUMO's model (module doc):
        None while it goes on as planned, else the re-plan that starts it now, one blend per
        lane (SUMO's state for that side: a wish, not blocked, before the planned blend; or a
        planned blend over several lanes at once) or ``postpone_time`` later (blocked where the
        next blend begins). A at arc length s [m], pose x, y [m], speed v [m/s]; SUMO's copy
        ``ahead`` [m] ahead of A; step dt [s]; time t [s]."""
        reach = s + ahead + 2.0 * v * dt  # the copy's position at the end of this step, about
        nxt = next(((a, e) for a, e in lp.blends if a > s), None)
        if nxt is None:
            return None
        a, e = nxt
        started = self._started.get(veh_id)
        if started is not None and started[0] is lp and abs(started[1] - a) < 1e-6:
            return None  # the blend this changer started when SUMO said the lane was free
        inside = any(a0 <= s <= e0 for a0, e0 in lp.blends)
        if inside and a > reach:
            return None  # in a blend; the next (if any) is not reached in this step
        piece = lp.piece_at(s)
        if piece.internal:
            return None
        origin, after = lp.piece_at(max(a - 1e-6, 0.0)), lp.piece_at(min(e + 1e-6, lp.length))
        ri = piece.route_index
        if (origin.internal or after.internal or origin.route_index != ri or after.route_index != ri
                or after.lane_index == origin.lane_index):
            return None  # not a change on this edge
        if ri in self._forced.get(veh_id, {}) and self._forced_by_model(veh_id, ri):
            return None  # the model's own change ("sumo" mode): it has its re-check
        if sim.get_lane_id(veh_id) != origin.lane_id:
            return None  # SUMO's copy is not (yet) on the blend's origin lane: its state is for another
        d = 1 if after.lane_index > origin.lane_index else -1
        self.queries += 1
        state = sim.lane_change_state(veh_id, d)
        bits = LANE_CHANGE_BITS
        blocked = bool(state & bits.blocked)
        wish = bool(state & (bits.left if d > 0 else bits.right))
        single = abs(after.lane_index - origin.lane_index) == 1
        if a > reach:  # the blend is ahead: start it now when SUMO's own car would change now
            if not wish or blocked or a - reach < max(v * self.options.postpone_time, 1.0):
                return None
            kind, later = "route", 0.0
        elif not blocked:
            if single:
                return None  # the blend begins, the adjacent lane free: it goes on as planned
            kind, later = "route", 0.0  # a blend over several lanes: one per lane from now
        else:
            kind, later = "postpone", max(v * self.options.postpone_time, 1.0)
        net = self.network
        first = _first_piece(lp, ri)
        shape = np.asarray(net.lane(first.lane_id).getShape(), dtype=float)
        pos = _along(shape, x, y)
        la = float(_polyline_arclength(shape)[-1])
        kept = [w for w in self._forced.get(veh_id, {}).get(ri, []) if w[1] <= pos]  # started blends stay
        start = max(pos + v * dt + later, kept[-1][2] if kept else 0.0)
        end = net.blend_window(la)[1]
        target = [p for p in lp.pieces if p.route_index == ri and not p.internal][-1].lane_index
        lane = kept[-1][0] if kept else first.lane_index
        n = abs(target - lane)
        if n == 0:
            return None
        step = min(net.lane_change_length, (end - start) / n)
        if step < max(self.options.min_length, self.options.min_time * v):
            return None  # no room left to wait or split: the change goes on as planned
        sgn = 1 if target > lane else -1
        chain = kept + [(lane + sgn * k, start + (k - 1) * step, start + k * step) for k in range(1, n + 1)]
        # the route from this edge on, as a model's change re-plans it (see _replan)
        forced = _shifted(self._forced.get(veh_id, {}), ri)
        forced[0] = chain
        try:
            new, s_new, s_cut = self._from_edge(lp, first, forced, x, y, s)
        except Exception as exc:  # a re-plan that cannot be built leaves the change as planned
            _log.warning("ego %s: the route's lane change on %s not re-planned: %s", veh_id, piece.edge_id, exc)
            return None
        self._rebase(veh_id, ri, forced, route_plan=True)
        if kind == "route":  # its first blend is not gated again (SUMO's state flickers: it made
            # the change and the copy's moveToXY took it back, the follower reacted)
            a_new = min((b0 for b0, b1 in new.blends if b1 > s_new), default=None)
            if a_new is not None:
                self._started[veh_id] = (new, float(a_new))
        reasons = ("route", "free" if kind == "route" else "blocked")
        plan = Replan(veh_id, new, s_new, LaneChangeWish(d, reasons), piece.edge_id, target, kind, s_cut=s_cut)
        self._record(t, plan, origin.lane_index)
        return plan

    def _forced_by_model(self, veh_id: str, ri: int) -> bool:
        """True when the forced changes on route edge ri are the lane-change model's, not the
        route plan's re-planned by :meth:`_route_change`."""
        return ri not in self._route_forced.get(veh_id, set())

    def _recheck(self, sim: SumoBackend, veh_id: str, lp: LanePath, s: float, x: float, y: float, v: float,
                 ahead: float, dt: float, t: float) -> Replan | None:
        """A change in its blend, re-checked: None while it goes on (or once committed), the
        abort's re-plan when the model's state for the target side turns blocked."""
        ch = self._blending[veh_id]
        mid = 0.5 * (ch.a + ch.e)
        # the copy (written ``ahead`` + a step ahead of A) crosses into the target lane at mid
        if lp is not ch.lane_path or s + ahead + 2.0 * v * dt >= mid or s >= ch.e:
            self._blending.pop(veh_id)  # done, committed, or the path was changed otherwise
            return None
        if sim.get_lane_id(veh_id) != ch.origin_lane:
            self._blending.pop(veh_id)
            return None
        self.queries += 1
        if not sim.lane_change_state(veh_id, ch.direction) & LANE_CHANGE_BITS.blocked:
            return None
        s_ab = s + v * dt  # the return starts where A will be when the new path is used
        try:
            base = self.network.lane_path(lp.route, lp.pieces[0].lane_index, ch.forced_before)
            new = abort_path(base, ch.a, ch.e, s_ab, ch.width, self.options.abort_peak,
                             max(self.options.min_length, self.options.min_time * v))
        except Exception as exc:  # an abort that cannot be built leaves the change going on
            _log.warning("ego %s: lane-change abort not planned: %s", veh_id, exc)
            new = None
        if new is None:  # no return within the peak bound: too late, the change goes on
            self._blending.pop(veh_id)
            return None
        self._blending.pop(veh_id)
        if ch.forced_before:
            self._forced[veh_id] = {k: list(vv) for k, vv in ch.forced_before.items()}
        else:
            self._forced.pop(veh_id, None)
        self._last[veh_id] = (t, -ch.direction)  # no new try to that side within the hold time
        proj = new.path.project(np.array([x]), np.array([y]), s_guess=np.array([s]), window=30.0)
        plan = Replan(veh_id, new, float(proj.s[0]), LaneChangeWish(-ch.direction, ("abort",) + ch.reasons), ch.edge_id,
                      ch.origin_index, "abort")
        self._record(t, plan, ch.target_index)
        return plan

    def _lanes(self, edge_id: str) -> int:
        """Number of lanes of an edge (cached)."""
        n = self._n_lanes.get(edge_id)
        if n is None:
            n = self._n_lanes[edge_id] = len(self.network.edge(edge_id).getLanes())
        return n

    def _changeable(self, b: "EgoArrays") -> np.ndarray:
        """Per lane piece of ``b`` (its global piece order): a normal lane of a multi-lane edge?"""
        if self._gate is None or self._gate[0] is not b:
            gate = [not e.startswith(":") and self._lanes(e) > 1 for e in b.piece_edge]
            self._gate = (b, np.array(gate, bool), gate)
        return self._gate[1]

    def _changeable_list(self, b: "EgoArrays") -> list[bool]:
        """:meth:`_changeable` as a list (the few-ego gate)."""
        self._changeable(b)
        assert self._gate is not None
        return self._gate[2]

    def _wish(self, sim: SumoBackend, veh_id: str, lane_index: int, n_lanes: int, t: float) -> LaneChangeWish | None:
        last = self._last.get(veh_id)
        for d in (1, -1):
            if not 0 <= lane_index + d < n_lanes:
                continue
            if last is not None and last[1] == -d and t - last[0] < self.options.hold_time:
                continue  # no change back within the hold time
            self.queries += 1
            w = wish_of(sim.lane_change_state(veh_id, d), d)
            if w is not None:
                return w
        return None

    def _replan(self, sim: SumoBackend, veh_id: str, lp: LanePath, piece, s: float, x: float, y: float,
                v: float, wish: LaneChangeWish) -> Replan | None:
        net = self.network
        if sim.get_lane_id(veh_id) != piece.lane_id:
            return None  # SUMO's copy is not (yet) on the lane the path means: its wish is for another lane
        edge = net.edge(piece.edge_id)
        lanes = edge.getLanes()
        target = lanes[piece.lane_index + wish.direction]
        if not target.allows(net.vclass):
            return None
        ri = piece.route_index
        if ri + 1 < len(lp.route):
            nxt = net.edge(lp.route[ri + 1])
            if not [c for c in target.getOutgoing() if c.getTo() == nxt]:
                return None  # the route cannot go on from there
        # where A is along the edge's first lane of this pass (the blends' coordinate)
        first = _first_piece(lp, ri)
        if ri not in self._forced.get(veh_id, {}) and first.lane_index != piece.lane_index:
            return None  # changed on this edge by the route's own plan: one more edge, then
        shape = np.asarray(net.lane(first.lane_id).getShape(), dtype=float)
        pos = _along(shape, x, y)
        la = float(_polyline_arclength(shape)[-1])
        start = pos + v * float(sim.step_length)
        a, e = net.blend_window(la, start)
        if e - a < max(self.options.min_length, self.options.min_time * v):
            return None  # no room left on this edge for the change
        # The new path covers the route from this edge on (its first lane there): the route
        # behind the ego is not planned again (the path's cost grows with its length: a
        # change's re-plan of the whole route cost as much as the ego's admission). Route
        # indices and the forced changes are relative to the path's own route, as at admission.
        before = _shifted(self._forced.get(veh_id, {}), ri)
        forced = {k: list(vv) for k, vv in before.items()}
        forced.setdefault(0, []).append((target.getIndex(), a, e))
        try:
            new, s_new, s_cut = self._from_edge(lp, first, forced, x, y, s)
        except Exception as exc:  # a re-plan that cannot be built leaves the ego on its path
            _log.warning("ego %s: lane change to %s not planned: %s", veh_id, target.getID(), exc)
            return None
        if self.options.abort and new.blends:
            ba, be = min(new.blends, key=lambda w: abs(w[0] - (s_new + v * float(sim.step_length))))
            width = 0.5 * (float(lanes[piece.lane_index].getWidth()) + float(target.getWidth()))
            self._blending[veh_id] = _Blending(new, wish.direction, piece.edge_id, piece.lane_id, piece.lane_index,
                                               target.getIndex(), float(ba), float(be), before,
                                               wish.direction * width, wish.reasons)
        self._rebase(veh_id, ri, forced)
        return Replan(veh_id, new, s_new, wish, piece.edge_id, target.getIndex(), s_cut=s_cut)

    def _from_edge(self, lp: LanePath, first, forced: dict, x: float, y: float,
                   s: float) -> tuple[LanePath, float, float]:
        """The path of ``lp``'s route from the edge of piece ``first`` (its first lane there) on,
        with the ``forced`` changes (route indices of that route), A at (x, y) projected on it
        from arc length s [m] on lp: (path, A's arc length on it [m], where it starts on lp [m])."""
        new = self.network.lane_path(lp.route[first.route_index:], first.lane_index, forced)
        s_cut = float(first.s_start)
        proj = new.path.project(np.array([x]), np.array([y]), s_guess=np.array([s - s_cut]), window=30.0)
        return new, float(proj.s[0]), s_cut

    def _rebase(self, veh_id: str, ri: int, forced: dict, route_plan: bool = False) -> None:
        """An ego's new path covers its old route from route index ri on: its forced changes
        (``forced``, already of the new route) and the route plan's re-planned edges shifted
        to it; ``route_plan``: the new path's first edge is one of those."""
        self._forced[veh_id] = forced
        edges = {k - ri for k in self._route_forced.get(veh_id, set()) if k >= ri} | ({0} if route_plan else set())
        if edges or veh_id in self._route_forced:
            self._route_forced[veh_id] = edges


def _first_piece(lp: LanePath, ri: int):
    """The first normal-lane piece of route edge ri on lp (where its blends are measured from)."""
    return next(p for p in lp.pieces if p.route_index == ri and not p.internal)


def _shifted(forced: dict, start: int) -> dict:
    """The forced changes {route index: [...]} of a path, for the path of its route from
    route index ``start`` on (those of earlier edges dropped: behind the ego)."""
    return {k - start: list(v) for k, v in forced.items() if k >= start}


def _along(shape: np.ndarray, x: float, y: float) -> float:
    """Arc length [m] along polyline ``shape`` of the foot point of (x, y)."""
    A, AB, L2 = _polyline_segments(shape, extend=0.0)
    r = np.array([x, y]) - A
    t = np.clip(np.einsum("ij,ij->i", r, AB) / L2, 0.0, 1.0)
    d = r - t[:, None] * AB
    k = int(np.argmin(np.einsum("ij,ij->i", d, d)))
    seg = np.sqrt(L2)
    return float(np.sum(seg[:k]) + t[k] * seg[k])


def _smoothstep(u: float) -> tuple[float, float, float]:
    """The quintic smoothstep 10u^3 - 15u^4 + 6u^5 on [0, 1] (0 before, 1 after) and its
    first two derivatives in u."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def _return_quintic(q0: float, q1: float, q2: float, length: float, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """The quintic from value q0, slope q1 [1/m], second derivative q2 [1/m^2] at t = 0 to
    (0, 0, 0) at t = ``length`` [m]: its value, first and second derivatives at t (clipped to
    [0, length])."""
    L = length
    T = np.clip(t / L, 0.0, 1.0)
    h = (1 - 10 * T**3 + 15 * T**4 - 6 * T**5, (T - 6 * T**3 + 8 * T**4 - 3 * T**5) * L,
         (0.5 * T**2 - 1.5 * T**3 + 1.5 * T**4 - 0.5 * T**5) * L * L)
    d1 = ((-30 * T**2 + 60 * T**3 - 30 * T**4) / L, 1 - 18 * T**2 + 32 * T**3 - 15 * T**4,
          (T - 4.5 * T**2 + 6 * T**3 - 2.5 * T**4) * L)
    d2 = ((-60 * T + 180 * T**2 - 120 * T**3) / L**2, (-36 * T + 96 * T**2 - 60 * T**3) / L,
          1 - 9 * T + 18 * T**2 - 10 * T**3)
    return tuple(q0 * a + q1 * b + q2 * c for a, b, c in (h, d1, d2))


#: candidate lengths [m] of an abort's return, as shares of the change's blend length
_RETURN_SHARES = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3)


def abort_path(base: LanePath, a: float, e: float, s_abort: float, width: float, peak: float = 0.45,
               min_length: float = 10.0) -> LanePath | None:
    """The path of an aborted lane change: ``base`` (the path without the change, on the
    origin lane), offset sideways by the change's blend up to ``s_abort`` [m] (the quintic
    smoothstep over its window a..e [m of arc length], times ``width``: the signed distance
    [m] of the target lane's centre, + left), then by the quintic that carries on from the
    blend's offset, slope and curvature at s_abort and comes back to 0 (the origin lane's
    centre) with zero slope and curvature: C2 everywhere, the ego on it where it is. The
    return is the longest of ``_RETURN_SHARES`` of the blend's length (at least
    ``min_length``) whose peak offset stays within ``peak`` x |width| (the blend's slope
    carries the ego on a little before it turns back); None when none does (too late to
    abort). The offset curve is exact: heading psi + atan(q' / (1 - kappa q)), curvature
    from its derivative, arc length integrated; pieces and blends moved to it."""
    L = e - a
    if L <= 1e-6 or not a <= s_abort < e:
        return None
    u = (s_abort - a) / L
    f0, f1, f2 = _smoothstep(u)
    q0, q1, q2 = width * f0, width * f1 / L, width * f2 / L**2
    bound = peak * abs(width)
    if abs(q0) >= bound:
        return None
    t = np.linspace(0.0, 1.0, 201)
    for share in _RETURN_SHARES:
        length = max(share * L, min_length)
        q = _return_quintic(q0, q1, q2, length, t * length)[0]
        if np.max(np.abs(q)) <= bound:
            break
    else:
        return None
    P = base.path
    s_b = P.s
    # the samples: the base path's, plus the window's at 0.5 m (the offset's own shape)
    extra = np.arange(a, s_abort + length, 0.5)
    sb = np.unique(np.concatenate([s_b, extra[(extra > 0.0) & (extra < P.length)], [s_abort]]))
    pt = P.evaluate(sb)
    q, dq, ddq = (np.zeros_like(sb) for _ in range(3))
    blend = (sb >= a) & (sb < s_abort)
    for j in np.flatnonzero(blend).tolist():
        w0, w1, w2 = _smoothstep((sb[j] - a) / L)
        q[j], dq[j], ddq[j] = width * w0, width * w1 / L, width * w2 / L**2
    ret = sb >= s_abort
    rq, rdq, rddq = _return_quintic(q0, q1, q2, length, sb[ret] - s_abort)
    q[ret], dq[ret], ddq[ret] = rq, rdq, rddq
    k, dk = pt.kappa, pt.dkappa
    c = 1.0 - k * q
    nx, ny = -np.sin(pt.psi), np.cos(pt.psi)
    x, y = pt.x + q * nx, pt.y + q * ny
    sigma = np.hypot(c, dq)  # |d(offset curve)/ds|
    psi = pt.psi + np.arctan2(dq, c)
    dpsi = k + (ddq * c + dq * (dk * q + k * dq)) / (c * c + dq * dq)
    kappa = dpsi / sigma
    s_new = np.r_[0.0, np.cumsum(0.5 * (sigma[1:] + sigma[:-1]) * np.diff(sb))]
    path = Path(s_new, x, y, psi, kappa)

    def moved(v: float) -> float:
        return float(np.interp(v, sb, s_new))

    pieces = tuple(replace(p, s_start=moved(p.s_start)) for p in base.pieces)
    blends = tuple(sorted([(moved(b0), moved(b1)) for b0, b1 in base.blends] + [(moved(a), moved(s_abort + length))]))
    return replace(base, path=path, pieces=pieces, blends=blends)
