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
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..core.params import ParameterError
from .backend import LANE_CHANGE_BITS, LaneChangeBits, SumoBackend
from .network import LanePath, RoadNetwork, _polyline_arclength, _polyline_segments

if TYPE_CHECKING:
    from .egos import EgoArrays

__all__ = ["LANE_CHANGE_MODES", "LaneChangeOptions", "LaneChangeWish", "Replan", "LaneChanger", "wish_of"]

_log = logging.getLogger(__name__)

LANE_CHANGE_MODES = ("sumo", "none")


@dataclass(frozen=True)
class LaneChangeOptions:
    """mode: "sumo" (changes as SUMO's lane-change model decides) or "none" (the route's
    lanes only); hold_time [s]: no change back within this time of a change; min_length
    [m] / min_time [s]: the shortest blend (in distance / in time at the ego's speed)."""

    mode: str = "none"
    hold_time: float = 5.0
    min_length: float = 20.0
    min_time: float = 2.0

    def __post_init__(self) -> None:
        if self.mode not in LANE_CHANGE_MODES:
            raise ParameterError(f"lane_change must be one of {', '.join(LANE_CHANGE_MODES)}, got {self.mode!r}")
        for name in ("hold_time", "min_length", "min_time"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"lane-change {name} must be a finite number >= 0, got {v!r}")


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
    """An ego's new path: the lane path, A's arc length on it [m] (re-admitted by projection)."""

    veh_id: str
    lane_path: LanePath
    s: float
    wish: LaneChangeWish
    edge_id: str
    target_lane: int


class LaneChanger:
    """Reads SUMO's lane-change wishes for the egos and re-plans their paths (module doc)."""

    def __init__(self, network: RoadNetwork, options: LaneChangeOptions = LaneChangeOptions()) -> None:
        self.network = network
        self.options = options
        self._last: dict[str, tuple[float, int]] = {}  # veh_id -> (time [s], direction) of its last change
        self._forced: dict[str, dict[int, list[tuple[int, float, float]]]] = {}
        self.queries = 0  #: lane-change states read (for the cost figure)
        self.made: list[tuple[float, Replan]] = []  #: (time [s], re-plan) of every change made
        self._n_lanes: dict[str, int] = {}
        self._gate: tuple["EgoArrays", np.ndarray] | None = None

    def forget(self, veh_id: str) -> None:
        self._last.pop(veh_id, None)
        self._forced.pop(veh_id, None)

    def plans(self, sim: SumoBackend, b: "EgoArrays", t: float) -> list[Replan]:
        """The re-plans of this step for the egos of ``b`` (state at time t [s]). Only egos on
        a lane piece of a multi-lane edge (not a junction) are asked about (vectorised gate)."""
        out: list[Replan] = []
        dt = float(sim.step_length)
        s_all = b.s + b.v * dt  # about where A is now
        pj = b.piece_index(s_all)
        for i in np.flatnonzero(self._changeable(b)[pj]).tolist():
            ego = b.egos[i]
            lp, s = ego.lane_path, float(s_all[i])
            if s >= lp.length or any(a - self.options.min_length <= s <= e for a, e in lp.blends):
                continue  # inside a blend, or one begins just ahead
            j = int(pj[i])
            wish = self._wish(sim, ego.veh_id, b.piece_lane[j], self._lanes(b.piece_edge[j]), t)
            if wish is None:
                continue
            piece = lp.piece_at(s)
            plan = self._replan(sim, ego.veh_id, lp, piece, s, float(b.x[i]), float(b.y[i]), float(b.v[i]), wish)
            if plan is not None:
                self._last[ego.veh_id] = (t, wish.direction)
                self.made.append((t, plan))
                out.append(plan)
        return out

    def _lanes(self, edge_id: str) -> int:
        """Number of lanes of an edge (cached)."""
        n = self._n_lanes.get(edge_id)
        if n is None:
            n = self._n_lanes[edge_id] = len(self.network.edge(edge_id).getLanes())
        return n

    def _changeable(self, b: "EgoArrays") -> np.ndarray:
        """Per lane piece of ``b`` (its global piece order): a normal lane of a multi-lane edge?"""
        if self._gate is None or self._gate[0] is not b:
            self._gate = (b, np.array([not e.startswith(":") and self._lanes(e) > 1 for e in b.piece_edge], bool))
        return self._gate[1]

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
        first = lp.pieces[int(np.flatnonzero([p.route_index == ri and not p.internal for p in lp.pieces])[0])]
        if ri not in self._forced.get(veh_id, {}) and first.lane_index != piece.lane_index:
            return None  # changed on this edge by the route's own plan: one more edge, then
        shape = np.asarray(net.lane(first.lane_id).getShape(), dtype=float)
        pos = _along(shape, x, y)
        la = float(_polyline_arclength(shape)[-1])
        start = pos + v * float(sim.step_length)
        a, e = net.blend_window(la, start)
        if e - a < max(self.options.min_length, self.options.min_time * v):
            return None  # no room left on this edge for the change
        forced = {k: list(vv) for k, vv in self._forced.get(veh_id, {}).items()}
        forced.setdefault(ri, []).append((target.getIndex(), a, e))
        try:
            new = net.lane_path(lp.route, lp.pieces[0].lane_index, forced)
        except Exception as exc:  # a re-plan that cannot be built leaves the ego on its path
            _log.warning("ego %s: lane change to %s not planned: %s", veh_id, target.getID(), exc)
            return None
        proj = new.path.project(np.array([x]), np.array([y]), s_guess=np.array([s]), window=30.0)
        self._forced[veh_id] = forced
        return Replan(veh_id, new, float(proj.s[0]), wish, piece.edge_id, target.getIndex())


def _along(shape: np.ndarray, x: float, y: float) -> float:
    """Arc length [m] along polyline ``shape`` of the foot point of (x, y)."""
    A, AB, L2 = _polyline_segments(shape, extend=0.0)
    r = np.array([x, y]) - A
    t = np.clip(np.einsum("ij,ij->i", r, AB) / L2, 0.0, 1.0)
    d = r - t[:, None] * AB
    k = int(np.argmin(np.einsum("ij,ij->i", d, d)))
    seg = np.sqrt(L2)
    return float(np.sum(seg[:k]) + t[k] * seg[k])
