"""Longitudinal mode "sumo": each ego's speed is the one SUMO's own driver model chooses.

Everything SUMO's driver obeys then applies to the ego, because SUMO computes it: right of
way at priority, right-before-left, all-way-stop and zipper junctions, roundabouts, traffic
lights (yellow included), pedestrian crossings, stops in the route, the vType's car-following
model, speed factor and lane speed limits.

How SUMO computes that speed for a vehicle placed by ``moveToXY`` (SUMO 1.28, measured with
probes on a priority crossing, /work/notes/p11 and tests/test_traffic_rules.py):

* ``vehicle.getSpeedWithoutTraCI`` is the speed SUMO's driver chose in the last step (the
  car-following / junction / light logic of ``MSVehicle::planMove`` and ``executeMove``).
  A ``setSpeed(v)`` command caps that choice at ``v`` (the TraCI speed enters the plan as the
  vehicle's wish), so with the old recipe (``setSpeed`` + ``moveToXY`` every step) the driver
  can brake but never accelerate: an ego that stopped once stays at 0 for ever (the probe's
  "waited too long (jam)" teleport) and one that slowed to 6.8 m/s crossed the junction at
  6.8 m/s and kept it on the free road behind.
* ``moveToXY`` alone does not cap it; ``setPreviousSpeed(v)`` sets the speed SUMO takes as
  current (followers see it, the driver starts from it) without any cap. So the recipe here:
  speed mode 31 (SUMO's default: safe speed, accel/decel bounds, right of way, red lights;
  with speed mode 0 the driver ignores right of way: the probe's ego crossed at 17.7 m/s),
  each step ``setPreviousSpeed(v)`` + ``moveToXY``; the next step's speed is what SUMO's
  driver chose from that state.
* When SUMO decides: a pose written with ``moveToXY`` at control time t_k is applied at the
  end of the next SUMO step (``postProcessRemoteControl``), after that step's ``planMove``.
  So the driver of step k+1 plans from the pose written at t_(k-1). Written as the ego's own
  pose, that is where the ego was at t_k, with the speed of t_(k+1) (setPreviousSpeed): the
  decision, applied from t_(k+1), came from a pose one step (v*dt) behind the ego. Probe on
  the priority crossing (0.1 s): SUMO's choice then swings between braking and accelerating
  on the approach to a closed minor link, and the stop-line guard that kept the ego behind
  the line braked it at emergencyDecel (9 m/s^2) for single steps; SUMO's own driver brakes
  at 4.50 m/s^2 throughout.
* Hence SUMO's copy is written one step ahead of the ego (:meth:`SumoDriver.lead`): at t_k
  the pose written is the ego's pose of t_(k+1) moved on by ``lead`` [m] along its heading,
  the distance it will cover in the step after (predicted with its last acceleration). The
  driver of step k+1 then plans from (about) the ego's pose of t_(k+1) with its speed of
  t_(k+1): the decision read at t_(k+1) is the one SUMO's own driver would make there.
  Measured (tests/test_traffic_rules.py): the egos brake at most at the vType's decel, their
  trips match SUMO's own drivers' to 0.1 s, no stop-line guard is needed.
  The lead's changes are bounded: the speed SUMO implies from two successive poses (what
  it checks for emergency braking) never falls faster than the vType's decel unless the ego
  itself does (a jump of the ego's braking, e.g. the curve cap's, would otherwise read as a
  harder one), never goes backwards and never exceeds the vType's max speed. After a braking
  onset the copy thus stays up to a*dt^2 ahead while the braking lasts; SUMO's choice is then
  slightly more cautious, which the speed rule (:meth:`SumoDriver.speed`) absorbs.
  The price: other vehicles see the ego where it will be one step later (v*dt ahead,
  1.4 m at 14 m/s and 0.1 s; followers keep their time gap, 1 s by default, to that point).
* SUMO measures positions along a lane in the lane's ``length``, which netconvert may set
  apart from its shape's length (the bundled roundabout's ring lanes: 22.0 m long, shape
  24.7 m). SUMO's own cars then cover length/shape of the geometric distance per speed unit;
  a moveToXY copy driven at the ego's geometric speed v moves length/shape * v in SUMO's units,
  which SUMO read as a braking from v at 9 m/s^2 in every other step (49 warnings on one
  roundabout route). So speeds cross the interface in SUMO's units: the ego's speed written is
  v * length/shape of the copy's lane, SUMO's choice w read is w * shape/length of the lane it
  chose on (:meth:`SumoDriver.lane_scale`): the lane the copy was on when SUMO's step began,
  not the one it was moved to at the step's end (read as the latter, the roundabout's exit
  from a 0.89 ring lane onto a 1.0 internal lane was a braking of 16 m/s^2 in one step).
* SUMO derives the speed of a moveToXY-driven vehicle from the distance along its lanes to
  the new pose (``implicitSpeedRemote``: the route distance from the copy's lane and
  position to the new pose's; with speed mode 31 not below emergencyDecel's floor) and
  warns "performs emergency braking" when that is a braking at emergencyDecel. Three ways
  that distance was not the distance driven (the Hamburg test field, 300 s, 167 egos: 58 of
  74 such warnings by egos with a true braking within decel), each now written so SUMO
  reads the ego's speed (:meth:`SumoDriver.write_back`):
  the path's piece boundary lies a little after SUMO's lane boundary, so SUMO had already
  put the copy on the next lane while the hint still named the lane before: hinted back,
  SUMO read no advance (33 of them); the copy on a lane the path does not take (a foe
  internal lane of a large junction, which SUMO's local match picked, keepRoute 3 as well,
  and kept while the pose crossed it at an angle: up to 9 in a row); a pose onto a
  parallel lane of the same edge (a lane-change blend, or one internal lane to the one
  beside it), written before with speed mode 0 and ``setSpeed`` (no floor: SUMO read up to
  184 m/s^2), now with the speed SUMO will read from the new lane's position. The last two
  by the stall rule below.
* SUMO maps a moveToXY pose onto its lane by the nearest point of the lane's polyline, its
  vertices included (lane position = offset of that point, times length / shape length).
  Off the centre line, on the outer side of a vertex, that point stays at the vertex while
  the pose sweeps round it, so the lane position stalls. A path through a sharp internal
  lane that it cannot follow (the bundled urban map's ``:c12_8_0``, radius 5.5 m, the path
  up to 0.8 m outside it) moves the copy 0.24 m per step while SUMO's lane position moves
  half of that, and SUMO read 8 emergency brakings at 9 m/s^2 while the ego drove at a
  steady 4.7 m/s (the Hamburg test field: 124 of 145 such warnings were on ordinary lanes,
  e.g. off-centre in a lane-change blend). So the write-back predicts SUMO's lane position of
  the new pose (:func:`lane_position`, SUMO's mapping) and, where the advance from the
  copy's position now would read as a braking harder than the lead itself may show, writes the speed
  SUMO will read (that advance / dt) with ``setPreviousSpeed`` for that step: SUMO sees no
  braking, its followers the copy's speed along the lane, and the driver's choice of that
  step (planned from the stalled speed) is read moved up by the speed held back, capped at
  its previous choice (a braking it asks for, e.g. at a light, still comes through).
"""

from __future__ import annotations

import logging
import math
from typing import Sequence, cast

import numpy as np
import numpy.typing as npt

from .backend import KEEP_ROUTE, MAY_LEAVE_NETWORK, SPEED_MODE_DEFAULT, SumoBackend, SumoConnectionLost, SumoError

_log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

__all__ = ["SumoDriver", "copy_lead", "lane_position", "brake_gap"]


def brake_gap(speed: float, decel: float, dt: float) -> float:
    """SUMO's braking distance [m] from ``speed`` [m/s] at ``decel`` [m/s^2] in steps of
    ``dt`` [s] (``MSCFModel::brakeGap``, Euler update, no headway): the distance of the
    steps at speed, speed - decel dt, ... until the speed reduction exceeds what is left.
    Its driver stops for a yellow light only beyond this distance."""
    red = decel * dt
    if red <= 0.0:
        return math.inf
    steps = int(speed / red)
    return dt * (steps * speed - red * steps * (steps + 1) / 2.0)


def _polyline_table(shape: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """A polyline's vertices, segment vectors, segment lengths and cumulative offsets [m]:
    the one set-up of :func:`_nearest` and :func:`segments` (so both give the same bits)."""
    p = np.asarray(shape, dtype=float)
    d = np.diff(p, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    return p, d, seg, np.r_[0.0, np.cumsum(seg)]


def _nearest(shape: npt.ArrayLike, x: float, y: float) -> tuple[float, float, float, float]:
    """(offset of the nearest polyline point [m], its squared distance [m^2], shape length
    [m], the offset without clipping to the first / last segment's ends [m])."""
    p, d, seg, cum = _polyline_table(shape)
    a = p[:-1]
    if cum[-1] <= 1e-9:
        return 0.0, float((p[0, 0] - x) ** 2 + (p[0, 1] - y) ** 2), 0.0, 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        raw = ((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / (seg * seg)
    u = np.where(seg > 1e-12, np.clip(raw, 0.0, 1.0), 0.0)
    dist2 = (a[:, 0] + u * d[:, 0] - x) ** 2 + (a[:, 1] + u * d[:, 1] - y) ** 2
    k = int(np.argmin(dist2))
    uk = float(u[k])
    if seg[k] > 1e-12 and ((k == len(seg) - 1 and raw[k] > 1.0) or (k == 0 and raw[k] < 0.0)):
        uk = float(raw[k])
    return float(cum[k] + u[k] * seg[k]), float(dist2[k]), float(cum[-1]), float(cum[k] + uk * seg[k])


Segments = tuple[list[float], list[float], list[float], list[float], list[float], list[float]]


def segments(shape: npt.ArrayLike) -> Segments:
    """A polyline's segment table as Python floats for :func:`nearest_on_segments`: start
    points (x, y), directions (dx, dy), lengths and cumulative offsets [m]; lengths and
    offsets computed as :func:`_nearest` computes them (:func:`_polyline_table`)."""
    p, d, seg, cum = _polyline_table(shape)
    return (p[:-1, 0].tolist(), p[:-1, 1].tolist(), d[:, 0].tolist(), d[:, 1].tolist(), seg.tolist(),
            cum.tolist())


def _scalar(value: object) -> bool:
    """True for one number (a Python or numpy scalar, a 0-d array), False for a sequence:
    ``np.ndim(value) == 0`` without its conversion's cost (a few microseconds a call)."""
    if isinstance(value, (int, float, np.generic)):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0


def nearest_on_segments(tab: Segments, x: float, y: float) -> tuple[float, float, float, float]:
    """:func:`_nearest` on a :func:`segments` table, on Python floats: the same arithmetic
    in the same order, so the same bits (a lane has a few vertices: a per-step call costs
    a few microseconds against numpy's tens)."""
    ax, ay, dx, dy, seg, cum = tab
    total = cum[-1]
    if total <= 1e-9:
        return 0.0, (ax[0] - x) ** 2 + (ay[0] - y) ** 2, 0.0, 0.0  # as _nearest: C pow on both
    best, k, uk, rk = math.inf, 0, 0.0, math.nan
    for j in range(len(seg)):
        sj = seg[j]
        if sj > 1e-12:
            raw = ((x - ax[j]) * dx[j] + (y - ay[j]) * dy[j]) / (sj * sj)
            u = 0.0 if raw < 0.0 else 1.0 if raw > 1.0 else raw
        else:
            raw, u = math.nan, 0.0
        ex, ey = ax[j] + u * dx[j] - x, ay[j] + u * dy[j] - y
        d2 = ex * ex + ey * ey
        if d2 < best:
            best, k, uk, rk = d2, j, u, raw
    last = len(seg) - 1
    ext = uk
    if seg[k] > 1e-12 and ((k == last and rk > 1.0) or (k == 0 and rk < 0.0)):
        ext = rk
    return cum[k] + uk * seg[k], best, total, cum[k] + ext * seg[k]


def lane_position(shape: npt.ArrayLike, length: float, x: float, y: float, extend: bool = False) -> float:
    """SUMO's lane position [m] of the point (x, y) on a lane of centre line ``shape``
    ((n, 2) [m]) and ``length`` [m]: the offset along the polyline of its nearest point,
    vertices included (``PositionVector::nearest_offset_to_point2D`` with perpendicular
    false), times length / shape length. ``extend``: beyond the lane's ends, the position
    along its first / last segment produced (below 0, above ``length``): about where SUMO
    puts the point on the lane before / after it."""
    off, _, total, ext = _nearest(shape, x, y)
    return (ext if extend else off) * length / total if total > 1e-9 else 0.0


def copy_lead(v_next: npt.ArrayLike, v_now: npt.ArrayLike, lead_prev: npt.ArrayLike, dt: float,
              decel: npt.ArrayLike, emergency_decel: npt.ArrayLike, max_speed: npt.ArrayLike) -> FloatArray:
    """How far ahead [m] of the ego's next pose SUMO's copy is written: the distance of the
    step after, (2 v_next - v_now) dt (constant acceleration), bounded by what SUMO reads
    from the copy's move over the step, v_next + (lead - lead_prev)/dt: not below
    v_next - (decel + emergency_decel)/2 dt [m/s^2] (or the ego's own braking when that is
    harder), not below 0 and not above ``max_speed``. The bound lies below SUMO's
    emergency-braking warning (at emergency_decel) yet above decel, so that after a braking
    onset (the prediction drops by (a_before + decel) dt^2 in one step) the lead meets its
    prediction again within a step or two: a lead held above it for the whole braking
    (a bound at decel) leaves SUMO's copy a fixed few mm ahead of the ego, and SUMO's stop
    then asks for ever harder braking as the gap to the stop line shrinks (the bundled urban
    run: 8.1 m/s^2 in the last step of a stop at a red light).
    v_next / v_now: the ego's speed over the next / the last step [m/s]; lead_prev: the
    lead written in the last step [m]."""
    vn, v0, lp = (np.asarray(a, dtype=float) for a in (v_next, v_now, lead_prev))
    a = (vn - v0) / dt
    brake = np.minimum(a, -0.5 * (np.asarray(decel, dtype=float) + np.asarray(emergency_decel, dtype=float)))
    lo = np.maximum(lp + brake * dt * dt, lp - vn * dt)
    hi = lp + np.maximum(np.asarray(max_speed, dtype=float) - vn, 0.0) * dt
    out: FloatArray = np.maximum(np.minimum(np.maximum(np.maximum(2.0 * vn - v0, 0.0) * dt, lo), hi), 0.0)
    return out


def _copy_lead_one(vn: float, v0: float, lp: float, dt: float, decel: float, emergency_decel: float,
                   max_speed: float) -> float:
    """:func:`copy_lead` of one ego on Python floats (the same arithmetic)."""
    a = (vn - v0) / dt
    brake = _fmin(a, -0.5 * (decel + emergency_decel))
    lo = _fmax(lp + brake * dt * dt, lp - vn * dt)
    hi = lp + _fmax(max_speed - vn, 0.0) * dt
    return _fmax(_fmin(_fmax(_fmax(2.0 * vn - v0, 0.0) * dt, lo), hi), 0.0)


def _fmax(a: float, b: float) -> float:
    return a if a >= b else (b if b >= a else math.nan)


def _fmin(a: float, b: float) -> float:
    return a if a <= b else (b if b <= a else math.nan)


class SumoDriver:
    """Per-step speed of SUMO's own driver for moveToXY-driven egos (speed policy "sumo").

    Use: ``prepare(id)`` once when the ego is taken over, ``speed(id, v_now)`` each step,
    ``lead(ids, v_next)`` for the distance SUMO's copy is written ahead of each ego, then
    :meth:`write_back` (``setPreviousSpeed`` + ``moveToXY``), and ``forget(id)`` when the
    ego is done.
    """

    #: speed mode the egos keep (SUMO's default: all of its driver's checks on)
    speed_mode = SPEED_MODE_DEFAULT
    #: the write-back sets the speed with setPreviousSpeed (not setSpeed, which caps SUMO's driver)
    previous_speed = True
    #: [m/s^2] a copy's move reads as a stalled lane position when SUMO would read a braking this
    #: much above what the lead itself may show (the lane-position rounding of a pose on the lane's
    #: centre line is far below it: 1 m/s^2 is 2.5 mm at 0.05 s)
    STALL_MARGIN = 1.0
    #: distance [m] within which a lane after another starts at its end for the two to meet
    #: (netconvert joins a lane and its internal lane at one point: 0 to rounding)
    MEET_GAP = 0.5
    #: [m] the ego's stop for a light ends this far before the line: SUMO counts a copy that
    #: stands within POSITION_EPS (0.1 m) of the lane's end at red as an emergency stop there
    #: (Hamburg: 8 such warnings at 0.00-0.02 m, braking 0.1-1.7 m/s^2)
    STOP_MARGIN = 0.2

    def __init__(self, sim: SumoBackend) -> None:
        self.sim = sim
        self.dt = sim.step_length
        self._limits: dict[str, tuple[float, float, float]] = {}  # decel, emergencyDecel, max speed
        self._v_now: dict[str, float] = {}
        self._lead: dict[str, float] = {}  # lead written in the last step [m]
        self._lead_used: dict[str, float] = {}  # the one before: where the copy stood for SUMO's last choice
        self._last_w: dict[str, float] = {}
        #: ego -> (the lane whose units the last speed written is in, that speed [its units])
        self._wrote: dict[str, tuple[str, float]] = {}
        self._held: dict[str, float] = {}  # egos whose copy's speed was written as SUMO's stalled
        # reading -> how far below the ego's speed [SUMO's units]
        self._scale: dict[str, float] = {}  # lane id -> length / shape length
        self._shapes: dict[str, tuple[npt.NDArray[np.float64], float]] = {}  # lane id -> shape, length
        self._now: dict[str, tuple[str, float]] = {}  # SUMO's lane and lane position of each copy now
        self._next: dict[str, list[str]] = {}  # lane id -> the lanes after it
        self._gained: dict[str, float] = {}  # distance [m] the ego gained on SUMO's choices, steps in a row
        self._decided: dict[str, tuple[tuple[str, int], bool]] = {}  # ego -> (tls, link index), go over yellow
        self._routes: dict[str, list[str]] = {}  # ego -> its route's edges (as at admission)
        self._route_at: dict[str, int] = {}  # ego -> index in it of the copy's edge, last found
        self._widths: dict[str, float] = {}  # lane id -> width [m]
        self._segs: dict[str, Segments] = {}  # lane id -> its centre line's segment table
        # (lane id, x, y) -> _nearest's result, for one write-back (its checks ask again for the same pose)
        self._near: dict[tuple[str, float, float], tuple[float, float, float, float]] = {}
        self._meet: dict[str, bool] = {}  # lane id -> a lane after it starts where it ends
        self._no_lane: set[str] = set()  # lane ids that do not exist (edges' outer neighbours)
        self._factor: dict[str, float] = {}  # ego -> its speed factor
        self._lane_vmax: dict[str, float] = {}  # lane id -> speed limit [m/s]
        self._succ_vmax: dict[str, tuple[bool, float]] = {}  # lane id -> any lane after it, their lowest limit
        self._edge_now: dict[str, str] = {}  # ego -> the normal edge its copy was last seen on
        #: ego -> (lane hinted, x, y [m]) of its last write by SUMO's local match
        self._posed: dict[str, tuple[str, float, float]] = {}
        #: internal lanes on which SUMO's local match was seen to put a copy on another lane (:meth:`_strayed`)
        self.astray: set[str] = set()

    def prepare(self, veh_id: str) -> None:
        """Take the ego over with SUMO's speed checks kept (speed mode 31)."""
        self.sim.prepare_ego(veh_id, speed_mode=self.speed_mode)
        self._routes[veh_id] = self.sim.get_route(veh_id)
        self._limits[veh_id] = (self.sim.get_decel(veh_id), self.sim.get_emergency_decel(veh_id),
                                self.sim.get_max_speed(veh_id))
        self._factor[veh_id] = self.sim.get_speed_factor(veh_id)

    def forget(self, veh_id: str) -> None:
        self._limits.pop(veh_id, None)
        for d in (self._v_now, self._lead, self._lead_used, self._last_w, self._now, self._gained, self._decided,
                  self._routes, self._route_at, self._factor, self._edge_now, self._wrote, self._posed):
            d.pop(veh_id, None)
        self._held.pop(veh_id, None)

    def lane_scale(self, lane_id: str) -> float:
        """SUMO's lane length over the length of its shape (1 where they agree or unknown)."""
        f = self._scale.get(lane_id)
        if f is None:
            f = 1.0
            if lane_id:
                shape = self.sim.lane_shape(lane_id)
                geo = float(np.hypot(*np.diff(shape, axis=0).T).sum()) if len(shape) > 1 else 0.0
                if geo > 1e-6:
                    f = self.sim.lane_length(lane_id) / geo
            self._scale[lane_id] = f
        return f

    def scale_over(self, lane_id: str, pos: float, dist: float) -> float:
        """SUMO's length per metre of shape over the ``dist`` [m, SUMO's] ahead of SUMO's
        position ``pos`` [m] on ``lane_id``: the lane's own :meth:`lane_scale` while that
        distance stays on it, and beyond its end the lanes after it counted at 1. Used for the
        way to a light's line and for a held (stalled) step's speed, where the copy stood on
        a lane it leaves: a lane shorter than the way does not stand for it. Hamburg's
        ``:582609102_0_0`` (a geometry node's 0.27 m on 0.19 m of shape, scale 1.41) put SUMO's
        stop speed for a red light 20 m on in its units, and the ego crossing it braked from
        13.9 to 9.6 m/s in one 0.1 s step (at 0.02 s: 193 m/s^2)."""
        s0 = self.lane_scale(lane_id)
        if s0 == 1.0 or not lane_id or not (math.isfinite(pos) and dist > 0.0):
            return s0
        rest = max(self._lane(lane_id)[1] - pos, 0.0)
        if dist <= rest:
            return s0
        return dist / (rest / s0 + (dist - rest))

    def _successors(self, lane_id: str) -> list[str]:
        got = self._next.get(lane_id)
        if got is None:
            got = self._next[lane_id] = self.sim.lane_successors(lane_id)
        return got

    def _lane(self, lane_id: str) -> tuple[npt.NDArray[np.float64], float]:
        got = self._shapes.get(lane_id)
        if got is None:
            got = (self.sim.lane_shape(lane_id), self.sim.lane_length(lane_id))
            self._shapes[lane_id] = got
        return got

    def _nearest(self, lane_id: str, x: float, y: float) -> tuple[float, float, float, float]:
        """:func:`_nearest` on the lane's centre line, from its cached segment table (and
        remembered for the write-back under way: its checks ask for the same poses)."""
        key = (lane_id, x, y)
        got = self._near.get(key)
        if got is None:
            tab = self._segs.get(lane_id)
            if tab is None:
                tab = self._segs[lane_id] = segments(self._lane(lane_id)[0])
            got = self._near[key] = nearest_on_segments(tab, x, y)
        return got

    def _width(self, lane_id: str) -> float:
        w = self._widths.get(lane_id)
        if w is None:
            w = self._widths[lane_id] = self.sim.lane_width(lane_id)
        return w

    def _beside(self, lane_id: str, x: float, y: float, d2: float) -> str | None:
        """The lane of the same edge next to ``lane_id`` that is nearer to (x, y) than
        ``d2`` [m^2] (the point's squared distance from lane_id), or None."""
        edge, _, idx = lane_id.rpartition("_")
        best, out = d2, None
        for k in (int(idx) - 1, int(idx) + 1):
            other = f"{edge}_{k}"
            if k < 0 or other in self._no_lane:
                continue
            try:
                dk = self._nearest(other, x, y)[1]
            except Exception:  # no such lane (SUMO's error): remembered
                self._no_lane.add(other)
                continue
            if dk < best:
                best, out = dk, other
        return out

    def speed(self, veh_id: str, v_now: float, lane_id: str = "", lane_pos: float = math.nan) -> float:
        """Speed [m/s] for the next step: SUMO's driver's choice for its copy, which stood
        where the ego is now (the copy leads by a step); v_now: the ego's speed over the
        last step [m/s]; lane_id / lane_pos: the copy's lane and SUMO's position on it [m]
        (SUMO's choice is in its units)."""
        sim = self.sim
        self._v_now[veh_id] = v_now
        # SUMO's driver chose w on the lane its copy was on when the step began (read in the
        # last call); the copy may have moved on to a lane of another length/shape ratio since
        before = self._now.get(veh_id)
        planned_on, pos0 = (before[0], before[1]) if before is not None and before[0] else (lane_id, lane_pos)
        self._now[veh_id] = (lane_id, lane_pos)
        if veh_id in self._held:
            # SUMO's driver planned from the stalled speed, ``deficit`` [its units] below the
            # ego's: its choice moved up by that much (as from the true speed), never above its
            # last choice, and never above what it chose (a stop it asks for comes through)
            deficit = self._held.pop(veh_id)
            w_last = self._last_w.get(veh_id, v_now)
            w = sim.get_speed_without_traci(veh_id)
            if math.isfinite(w) and w >= 0.0:
                w = min((w + deficit) / self.scale_over(planned_on, pos0, (w + deficit) * self.dt), w_last)
        else:
            w = sim.get_speed_without_traci(veh_id)
            if math.isfinite(w) and w >= 0.0:
                scale = self.lane_scale(planned_on)
                wrote = self._wrote.get(veh_id)
                if wrote is not None and wrote[0] != planned_on and self.lane_scale(wrote[0]) != scale:
                    # The speed SUMO's driver planned from was written in the units of the lane
                    # the pose was hinted on (the next one), while the copy still stood on this
                    # one: its change of that speed is the choice (w / scale read the lanes'
                    # ratio as a speed step: Hamburg's :122352_0_0, 9.87 m on 11.17, entered
                    # at 10.64 m/s, gave 9.40, the ego's true speed braked at 62 m/s^2)
                    w = max(v_now + (w - wrote[1]) / scale, 0.0)
                else:
                    w /= scale
        if not math.isfinite(w) or w < 0.0:  # not on the road (INVALID_DOUBLE_VALUE)
            return max(v_now, 0.0)
        self._last_w[veh_id] = w
        w = min(w, self.light_speed(veh_id, v_now, lane_id, lane_pos))
        # The copy SUMO decided for stood ``err`` [m] ahead of the ego (the lead's prediction
        # error after a braking onset: the copy went on at the predicted, not the chosen speed).
        # A braking beyond decel that this error explains is lifted toward decel, but the
        # distance the ego so gains on SUMO's choices is bounded by err over the whole braking
        # (the steps in a row that SUMO asks beyond decel), and used up smoothly: lifted without
        # that bound each step, the ego ran ahead of SUMO's plan, which then asked for ever harder
        # braking (8.1 m/s^2 at the end of a stop), and after a cut-in it held a real 7.5 m/s^2
        # emergency at 4.5 for 4 steps; with the bound refilled whenever a step did not fit, the
        # ego braked at 9 and 4.5 m/s^2 in alternate steps (Hamburg, ego PKW2240 at 507 s), and
        # the car behind, reading its leader's acceleration jump, braked at 9 m/s^2 too.
        err = self._lead_used.get(veh_id, 0.0) - v_now * self.dt
        gained = self._gained.pop(veh_id, 0.0)
        decel = (self._limits.get(veh_id) or (self.sim.get_decel(veh_id), 0.0, 0.0))[0]
        v_comfort = max(v_now - decel * self.dt, 0.0)
        if err > 0.0 and w < v_comfort:
            if v_comfort - err / self.dt <= w:
                lift = min(v_comfort - w, max(err - gained, 0.0) / self.dt)
                w += lift
                gained += lift * self.dt
            self._gained[veh_id] = gained
        return w

    def holds_speed(self, veh_id: str) -> bool:
        """True while the ego goes on over the yellow light ahead (:meth:`light_speed`'s
        decision "go"): SUMO's yellow rule assumes that a driver who cannot stop clears the
        line before red, and a slowdown SUMO cannot know of (the curve cap's braking preview
        for the turn behind the line) breaks that: the copy then reaches the line on red and
        SUMO stops it there (an emergency stop). So the caller does not let the cap slow the
        ego further before the line while this holds."""
        got = self._decided.get(veh_id)
        return got is not None and got[1]

    def light_speed(self, veh_id: str, v_now: float, lane_id: str, lane_pos: float = math.nan) -> float:
        """Speed bound [m/s] from the traffic light ahead of SUMO's copy (inf: none).

        SUMO's driver decides at a yellow light once per approach by its own test
        (``MSVehicle::processLinkApproaches``): it stops when it can before the line at its
        vType's decel (distance > :func:`brake_gap` of its speed, or speed < decel dt), else
        it goes on. Its own cars keep that decision, because their stop follows the stopping
        envelope on which the test stays true. SUMO's copy of an ego is placed by moveToXY a
        step ahead (:func:`copy_lead`), and its speed and position as SUMO reads them jitter by
        the lead's changes (tenths of m/s): on the envelope that flips SUMO's test, and the
        driver that started to stop "goes on" in mid-stop, too late to clear the line before
        red (Hamburg: braking at decel for a yellow at 14.9 m, switching to go 9.6 m before the
        line, red 3.6 m before it, emergency stop at 10 m/s^2, the copy into the junction on
        red). So the decision is taken once, with SUMO's test on the copy's distance and the
        ego's true speed, when the link first shows yellow (red: stop), and kept for that
        link until the copy has passed it or it is green: "stop" bounds the speed by SUMO's
        car-following stop speed for the copy's distance to the line less ``STOP_MARGIN``
        (``getStopSpeed``, the vType's own model; the ego is behind its copy), "go"
        bounds nothing here (:meth:`holds_speed`: the curve cap is held)."""
        tls = self.sim.get_next_tls(veh_id, first=True)
        if not tls:
            tls = self._light_at_lane_end(veh_id, v_now, lane_id, lane_pos)
        if not tls:
            self._decided.pop(veh_id, None)
            return math.inf
        tls_id, index, dist, state = tls[0]
        key = (tls_id, index)
        got = self._decided.get(veh_id)
        if got is not None and got[0] != key:
            got = None
        if state not in "yYrRu":  # green (or off): no decision to keep
            self._decided.pop(veh_id, None)
            return math.inf
        scale = self.scale_over(lane_id, lane_pos, dist)
        v = max(v_now, 0.0) * scale  # SUMO's units on the way to the line
        decel = (self._limits.get(veh_id) or (self.sim.get_decel(veh_id), 0.0, 0.0))[0]
        if got is None:
            go = state in "yY" and not (dist > brake_gap(v, decel, self.dt) or v < decel * self.dt)
            got = self._decided[veh_id] = (key, go)
        if got[1] or dist <= 0.0:
            return math.inf
        v_hi = v + 5.0 * self.dt  # the stop speed can only bind within a step's reach of the envelope
        if dist > brake_gap(v_hi, decel, self.dt) + v_hi * self.dt + 1.0:
            return math.inf
        return self.sim.get_stop_speed(veh_id, v, max(dist - self.STOP_MARGIN, 0.0)) / scale

    def _light_at_lane_end(self, veh_id: str, v_now: float, lane_id: str,
                           lane_pos: float) -> list[tuple[str, int, float, str]]:
        """The light at the end of the copy's lane on its route, as ``getNextTLS`` gives it
        ([(lane id, -1, distance [m], state)], or []), read from the lane's links. SUMO's
        ``getNextTLS`` follows the vehicle's best lanes, which for a copy moved by moveToXY
        onto a short lane (an 8 m lane behind a junction, Hamburg) can be stale: it listed
        no light while the copy drove at 7 m/s on a light red for 4.7 s, 0.7 m before it,
        and SUMO's driver, planning on the same lanes, saw it only at the line (an
        emergency stop, the copy into the junction). Read near the lane's end only."""
        if not lane_id or lane_id.startswith(":") or not math.isfinite(lane_pos):
            return []
        length = self._lane(lane_id)[1]
        dist = length - lane_pos
        v_hi = max(v_now, 0.0) * self.lane_scale(lane_id) + 5.0 * self.dt
        decel = (self._limits.get(veh_id) or (self.sim.get_decel(veh_id), 0.0, 0.0))[0]
        if dist > brake_gap(v_hi, decel, self.dt) + v_hi * self.dt + 1.0:
            return []
        route = self._routes.get(veh_id)  # as at admission: a free moveToXY match may cut SUMO's
        if route is None:                  # copy of it short (a route ending on this lane's edge)
            route = self._routes[veh_id] = self.sim.get_route(veh_id)
        k = self._route_index(veh_id, route, lane_id.rsplit("_", 1)[0])
        if not 0 <= k < len(route) - 1:
            return []
        self._route_at[veh_id] = k
        nxt = route[k + 1]
        for to_lane, state in self.sim.lane_link_states(lane_id):
            if to_lane.rsplit("_", 1)[0] == nxt and state in "yYrRuGg":
                return [(lane_id, -1, dist, state)]
        return []

    def lead(self, veh_ids: Sequence[str], v_next: "npt.ArrayLike | list[float]",
             floats: bool = False) -> "FloatArray | list[float]":
        """Distance [m] ahead of each ego's next pose at which its SUMO copy is written
        (:func:`copy_lead`; v_next: the speeds of the next step [m/s]); remembered for the next
        step. ``floats``: v_next is a list of Python floats and so is the result (the loop's
        few-ego step: the same arithmetic, :func:`_copy_lead_one`)."""
        if floats:
            out_l = []
            limits, last, used, v_now, dt = self._limits, self._lead, self._lead_used, self._v_now, self.dt
            for vid, v in zip(veh_ids, cast("list[float]", v_next)):
                d_, e_, vm = limits.get(vid) or (
                    self.sim.get_decel(vid), self.sim.get_emergency_decel(vid), self.sim.get_max_speed(vid))
                lp_ = last.get(vid, 0.0)
                lead = _copy_lead_one(v, v_now.get(vid, v), lp_, dt, d_, e_, vm)
                used[vid] = lp_
                last[vid] = lead
                out_l.append(lead)
            return out_l
        n = len(veh_ids)
        v0, lp, dec, edec, vmax = (np.empty(n) for _ in range(5))
        vn = np.asarray(v_next, dtype=float)
        for i, vid in enumerate(veh_ids):
            v0[i] = self._v_now.get(vid, float(vn[i]))
            lp[i] = self._lead.get(vid, 0.0)
            dec[i], edec[i], vmax[i] = self._limits.get(vid) or (
                self.sim.get_decel(vid), self.sim.get_emergency_decel(vid), self.sim.get_max_speed(vid))
        out = copy_lead(vn, v0, lp, self.dt, dec, edec, vmax)
        for vid, lead in zip(veh_ids, out.tolist()):
            # the lead written now places the copy at the end of the next SUMO step; the
            # driver plans from there in the step after, whose choice speed() reads
            self._lead_used[vid] = self._lead.get(vid, 0.0)
            self._lead[vid] = lead
        return out

    def write_back(self, veh_ids: Sequence[str], speeds, edge_ids: Sequence[str], lane_indices: Sequence[int],
                   x, y, angle_deg, keep_route, match_threshold, lane_ids_now: Sequence[str]) -> None:
        """The write-back of this policy: ``setPreviousSpeed`` + ``moveToXY`` (the arguments of
        :meth:`SumoBackend.set_speed_move_xy`; ``lane_ids_now``: SUMO's lane of each copy now),
        with the lane hint and the speed written made to agree with what SUMO will read:

        * a copy that SUMO already placed on the lane after the hinted one (SUMO's lane
          boundary lies a little before the path's piece boundary) is hinted on the lane it is
          on: hinted back, SUMO moved it back to the end of the lane behind, read that as no
          advance and warned of an emergency braking at emergencyDecel;
        * a move whose lane position SUMO will read as a braking harder than the lead itself
          may show (:meth:`_stalls`: a stall off the centre line, a pose onto a parallel lane
          of the same edge, a copy that SUMO's match put on a lane the path does not take
          there, e.g. a crossing internal lane of a large junction, where it stays while the
          pose crosses it at an angle) is written with the speed SUMO will read from it
          (module notes);
        * a pose past the ends of the lanes it should map onto goes by the route match
          (:meth:`_off_lane_ends`), and a copy that enters a normal edge gets its route back
          where SUMO's local match replaced it (:meth:`_restore_routes`).
        """
        n = len(veh_ids)
        self._near.clear()
        edges, lanes = list(edge_ids), list(lane_indices)
        hints = []  # the lane ids of the hints
        for i in range(n):
            now, hint = lane_ids_now[i], f"{edges[i]}_{lanes[i]}"
            if now and now != hint and now in self._successors(hint):  # the copy is on the lane after the hinted one
                edge, _, idx = now.rpartition("_")
                edges[i], lanes[i] = edge, int(idx)
                hint = now
            hints.append(hint)
        posed = self._posed
        if posed:
            for vid, now in zip(veh_ids, lane_ids_now):
                last = posed.get(vid)
                if last is not None and now != last[0] and last[0] not in self.astray and self._strayed(*last, now):
                    self.astray.add(last[0])
                    _log.info("SUMO's local match put %s on %s from a pose on %s: the route match there from now on",
                              vid, now, last[0])
        keep_route, match_threshold = self._off_lane_ends(hints, x, y, keep_route, match_threshold, lane_ids_now)
        krs = [keep_route] * n if _scalar(keep_route) else keep_route
        for i, (vid, h, kr) in enumerate(zip(veh_ids, hints, krs)):
            # SUMO's local match on an internal lane (only there is a stray read, at the next write)
            if h[:1] == ":" and int(kr) == MAY_LEAVE_NETWORK:
                posed[vid] = (h, float(x[i]), float(y[i]))
            elif posed:
                posed.pop(vid, None)
        self._restore_routes(veh_ids, lane_ids_now)
        scale = [self.lane_scale(h) for h in hints]
        if type(speeds) is list:  # Python floats (the loop's small-ego step): the same products
            speeds = [float(v) * f for v, f in zip(speeds, scale)]
        else:
            speeds = np.asarray(speeds, dtype=float) * np.array(scale)  # SUMO's units on the lane written to
        stalls = self._stalls(veh_ids, speeds, edges, hints, x, y, lane_ids_now)
        for i, adv in stalls.items():
            stalled = max(adv, 0.0) / self.dt  # the speed SUMO will read from the copy's move
            self._held[veh_ids[i]] = float(speeds[i]) - stalled
            speeds[i] = stalled
        for i, vid in enumerate(veh_ids):
            # A lane longer for SUMO than its shape (the lanes of an internal edge share one
            # length) gives a speed in SUMO's units above the copy's maximum there, from which
            # SUMO's driver "brakes" to it in a step: written at that maximum, the rest held
            # (Hamburg's :gneJ153_0_4, 8.65 m on a shape of 8.03: 14.96 -> 13.89 m/s read as 10.7 m/s^2).
            # A stalled move's speed too: SUMO's implied speed of a moved copy never exceeds its
            # lane's maximum (Hamburg's 51215083#1, 44.86 m on 20.85: 15.04 -> 13.89 read as 11.5 m/s^2)
            f = self._factor.get(vid)
            if f is None:
                continue
            # a pose past the hinted lane's end: the limit of the lane SUMO puts the copy on, where
            # its implied speed is capped (Hamburg PKW400 onto :cluster_13_3_0, 6.06 m/s, written at
            # 43145235#3_0's 13.89: 7.46 -> 6.06 m/s read as 14.0 m/s^2)
            vmax = self._vmax_landed(vid, hints[i], float(x[i]), float(y[i]), self._vmax(hints[i]))
            cap = min(vmax * f, self._limits[vid][2])  # prepare() sets both, forget() pops both
            if float(speeds[i]) > cap:
                self._held[vid] = (self._held.get(vid, 0.0) if i in stalls else 0.0) + float(speeds[i]) - cap
                speeds[i] = cap
        self._wrote.update(zip(veh_ids, zip(hints, speeds if type(speeds) is list else (float(v) for v in speeds))))
        self.sim.set_speed_move_xy(veh_ids, speeds, edges, lanes, x, y, angle_deg, keep_route, match_threshold,
                                   previous=True)

    def _leads_on(self, veh_id: str, lane_id: str, succ: str) -> bool:
        """True when the lane ``succ`` after ``lane_id`` leads onto the edge after lane_id's
        on the ego's route (through the internal lanes it chains to)."""
        route = self._routes.get(veh_id) or []
        k = self._route_index(veh_id, route, lane_id.rpartition("_")[0])
        if not 0 <= k < len(route) - 1:
            return False
        lane, seen = succ, 0
        while lane.startswith(":") and seen < 4:
            nxt = self._successors(lane)
            if not nxt:
                return False
            lane, seen = nxt[0], seen + 1
        return lane.rpartition("_")[0] == route[k + 1]

    def _route_index(self, veh_id: str, route: list[str], edge: str) -> int:
        """Index of ``edge`` in the ego's admission ``route``: searched from the index last
        found on (a route may pass an edge twice), else from its start; -1 when not on it."""
        k = self._route_at.get(veh_id, 0)
        if k < len(route) and route[k] == edge:
            return k
        if edge in route[k:]:
            return route.index(edge, k)
        return route.index(edge) if edge in route else -1

    def _vmax(self, lane_id: str) -> float:
        """The lane's speed limit [m/s] (cached)."""
        vmax = self._lane_vmax.get(lane_id)
        if vmax is None:
            vmax = self._lane_vmax[lane_id] = self.sim.lane_max_speed(lane_id)
        return vmax

    def _restore_routes(self, veh_ids: Sequence[str], lane_ids_now: Sequence[str]) -> None:
        """Give a copy that entered a normal edge its route again where SUMO's local match
        replaced it. Where the match puts the copy on a lane of another route (a lane merging
        into the path's, Hamburg's ``:308_1_0`` beside ``:308_5_1``) it sets the copy's route
        to that lane's two edges; back on the path the copy keeps a route that ends one edge on
        (later cut to the one edge it is on), and SUMO's driver slows it to a stop at that
        route's end, edge after edge (Hamburg PKW950 and PKW160: emergency brakings at the ends
        of their cut routes). Read once per edge entered (one ``getRoute``)."""
        for vid, lane in zip(veh_ids, lane_ids_now):
            edge = lane.rpartition("_")[0] if lane and not lane.startswith(":") else ""
            if not edge or self._edge_now.get(vid) == edge:
                continue
            self._edge_now[vid] = edge
            route = self._routes.get(vid) or []
            k = self._route_index(vid, route, edge)
            if k < 0:
                continue
            self._route_at[vid] = k
            if self.sim.get_route(vid)[-(len(route) - k):] != route[k:]:
                try:
                    self.sim.set_route(vid, route[k:])
                except SumoConnectionLost:
                    raise
                except SumoError:  # SUMO refused it (the copy not where it has the edge): left as it is
                    pass

    def _landing(self, veh_id: str, lane_id: str, x: float, y: float, hops: int = 3) -> tuple[str, float] | None:
        """(lane, position [m]) where SUMO puts a copy written at (x, y) past ``lane_id``'s end:
        the nearest lane after it that the pose reaches on the route, else the nearest one
        (measured: SUMO took the route's turn 0.32 m off over the straight-on lane 0.07 m off);
        None when no lane follows. A pose past that lane's end too lands on a lane after it
        (up to ``hops`` lanes on), its position then counted from the end of ``lane_id``: the
        SUMO lengths of the lanes passed plus the position on the lane landed on. Hamburg's
        :3286217027_0_0 (0.26 m) and 596230215#1_0 (0.35 m) lie within one step: a pose past
        both, counted on the second at its end, read as a stall (SUMO's reading written, 5.4 m/s
        at 13.7), where SUMO put the copy 0.55 m into :cluster3_1_0."""
        nxt = []
        for succ in self._successors(lane_id):
            o2, e2, t2, x2 = self._nearest(succ, x, y)
            off_route = not (-1e-9 <= x2 <= t2 + 1e-9 and self._leads_on(veh_id, lane_id, succ))
            nxt.append((off_route, e2, succ, o2 * self._lane(succ)[1] / t2 if t2 > 1e-9 else 0.0, x2 > t2 + 1e-9))
        if not nxt:
            return None
        _, _, lane, pos, past = min(nxt)
        if past and hops > 1:
            on = self._landing(veh_id, lane, x, y, hops - 1)
            if on is not None:
                return on[0], self._lane(lane)[1] + on[1]
        return lane, pos

    def _vmax_landed(self, veh_id: str, lane_id: str, x: float, y: float, vmax: float) -> float:
        """The speed limit [m/s] where a pose (x, y) hinted on ``lane_id`` (limit ``vmax``)
        lands: past the lane's end, the limit of the lane after it SUMO puts the copy on
        (:meth:`_landing`), when lower."""
        got = self._succ_vmax.get(lane_id)  # (any lane after it, the lowest limit among them)
        if got is None:
            succ = self._successors(lane_id)
            got = self._succ_vmax[lane_id] = (bool(succ), min(self._vmax(s) for s in succ) if succ else math.inf)
        if not got[0] or got[1] >= vmax:
            return vmax
        _, _, total, ext = self._nearest(lane_id, x, y)
        if ext <= total + 1e-9:
            return vmax
        landing = self._landing(veh_id, lane_id, x, y)
        return vmax if landing is None else min(vmax, self._vmax(landing[0]))

    def _reaches(self, lane_id: str, x: float, y: float) -> bool:
        """True when SUMO's local match can map (x, y) onto ``lane_id``: its nearest point on
        the lane's centre line is not past either end (see :meth:`_off_lane_ends`)."""
        _, _, total, ext = self._nearest(lane_id, x, y)
        return -1e-9 <= ext <= total + 1e-9

    def _meets(self, lane_id: str) -> bool:
        """True when a lane after ``lane_id`` starts within ``MEET_GAP`` [m] of its end (an internal
        lane, or the next edge's lane on a network without internal lanes that touches it):
        only there is a pose past both ends a corner of two centre lines. Across a junction
        without internal lanes the pose is in the gap between them, which the local match
        maps as it should, and the route match would hold the copy at the lane's end."""
        got = self._meet.get(lane_id)
        if got is None:
            end = self._lane(lane_id)[0][-1]
            got = any(math.hypot(*(self._lane(nxt)[0][0] - end)) <= self.MEET_GAP
                      for nxt in self._successors(lane_id))
            self._meet[lane_id] = got
        return got

    def _off_lane_ends(self, hints: Sequence[str], x, y, keep_route, match_threshold,
                       lane_ids_now: Sequence[str]):
        """keepRoute / matchThreshold per ego, the local match (keepRoute 2) switched to the
        route match (keepRoute 3) for a pose that SUMO's local match cannot map onto the lanes
        it should: neither onto the hinted lane, a lane after it nor the copy's lane, because
        it lies past their ends (SUMO's ``Helper::moveToXYMap`` ranks a lane whose nearest
        point is past its end, not where the pose is perpendicular to it, as far away). That
        happens where a lane meets the next at a corner of their centre lines, on the corner's
        outer side. SUMO then took another lane within 5 m that runs past the pose (a
        straight-on internal lane beside a turn), replaced the copy's route by that lane's two
        edges and, the pose beyond that lane's width, put the copy off the road: an emergency
        stop "because there is no connection to the next edge", the ego stopped with it
        (Hamburg's 39088967#0_2 onto :94_6_0, PKW410; 74543943#0_2 onto the U-turn
        :cluster_3_6_0, PKW950, whose route of 20 edges was cut to 2). The route match maps by
        the plain nearest point on the route's lanes and keeps the route."""
        n = len(hints)
        kr = [int(keep_route)] * n if _scalar(keep_route) else [int(v) for v in keep_route]
        local = MAY_LEAVE_NETWORK
        if local not in kr:
            return keep_route, match_threshold
        mt = [float(match_threshold)] * n if _scalar(match_threshold) else [float(v) for v in match_threshold]
        changed = False
        for i in range(n):
            if kr[i] != local:
                continue
            px, py, hint = float(x[i]), float(y[i]), hints[i]
            if hint in self.astray:
                kr[i], mt[i] = KEEP_ROUTE | MAY_LEAVE_NETWORK, 100.0
                changed = True
                continue
            if self._reaches(hint, px, py) or not self._meets(hint):
                continue
            now = lane_ids_now[i]
            if now and now != hint and self._reaches(now, px, py):
                continue
            if any(self._reaches(nxt, px, py) for nxt in self._successors(hint)):
                continue
            kr[i], mt[i] = KEEP_ROUTE | MAY_LEAVE_NETWORK, 100.0
            changed = True
        return (kr, mt) if changed else (keep_route, match_threshold)

    def _strayed(self, hint: str, x: float, y: float, now: str) -> bool:
        """True when SUMO's local match put a copy written at (x, y) [m] with the hint ``hint``,
        an internal lane, on the lane ``now`` of another edge that does not follow it, though the
        pose lay on the hinted lane (within half its width of the centre line, not past its
        ends). SUMO 1.28 does so at some merges whatever the hint, the angle or the threshold:
        Hamburg's ``:308_5_1``, 1.6 m past its last vertex on its centre line, went to
        ``:308_1_0`` (another approach merging into the same lane, limit 9.25 m/s: read as an
        emergency braking of up to 38 m/s^2, 7 times in the 900 s run), while the route match
        keeps the hinted lane there (docs/history.md, sessions 9 and 15)."""
        if not now or not hint.startswith(":") or now.rpartition("_")[0] == hint.rpartition("_")[0]:
            return False
        nxt = self._successors(hint)
        if now in nxt or any(now in self._successors(n) for n in nxt):
            return False  # the copy moved on along the path in the step
        _, d2, total, ext = self._nearest(hint, x, y)
        return -1e-9 <= ext <= total + 1e-9 and d2 <= (0.5 * self._width(hint)) ** 2

    def _stalls(self, veh_ids: Sequence[str], speeds: FloatArray, edge_ids: Sequence[str],
                lane_ids: Sequence[str], x, y, lane_ids_now: Sequence[str]) -> dict[int, float]:
        """Egos whose copy, written at (x, y), SUMO would read as braking harder than the
        lead itself may show (:func:`copy_lead`'s bound, or the ego's own braking), by more
        than ``STALL_MARGIN``: its lane position (:func:`lane_position`) advances too little
        from where the copy is now (see the module notes); index -> that advance [m, SUMO's
        units]. On the same lane, onto the lane after it, or onto a parallel lane of the same
        edge (SUMO reads the new lane's position minus the old one; a position behind the old
        one it reads as the straight distance between the poses instead: no braking); a pose
        more than half a lane width off the hinted lane is mapped by SUMO onto the lane beside
        it when that is nearer (a blend's crossing a step before the hint's switch). ``lane_ids``:
        the hinted lanes (of ``edge_ids``)."""
        out: dict[int, float] = {}
        for i, vid in enumerate(veh_ids):
            lane = lane_ids[i]
            lane0, pos0 = self._now.get(vid, ("", math.nan))
            if lane0 != lane_ids_now[i] or not lane0 or not math.isfinite(pos0):
                continue
            parallel = lane != lane0 and lane0.rpartition("_")[0] == edge_ids[i]
            if lane != lane0 and not parallel and lane not in self._successors(lane0):
                lane = lane0  # off the path's lanes: SUMO keeps the copy on its lane (measured)
            px, py = float(x[i]), float(y[i])
            length = self._lane(lane)[1]
            off, d2, total, ext = self._nearest(lane, px, py)
            if d2 > (0.5 * self._width(lane)) ** 2:  # off the hinted lane: SUMO maps onto the lane beside it
                side = self._beside(lane, px, py, d2)
                if side is not None:
                    lane, length = side, self._lane(side)[1]
                    off, d2, total, ext = self._nearest(lane, px, py)
                    parallel = lane != lane0 and lane0.rpartition("_")[0] == lane.rpartition("_")[0]
            if parallel:  # onto a parallel lane of the same edge: its position against the old one
                adv = (off * length / total if total > 1e-9 else 0.0) - pos0
                if adv < 0.0:
                    continue
            elif ext > total + 1e-9:  # beyond the lane's end: SUMO puts the copy on a lane after it
                landing = self._landing(vid, lane, px, py)
                if landing is None:
                    continue
                nlane, npos = landing
                adv = (length - pos0 if lane == lane0 else math.nan) + npos
                if lane != lane0:  # the copy is two lanes on: leave it to SUMO
                    continue
            else:
                pos = off * length / total if total > 1e-9 else 0.0
                adv = pos - pos0 if lane == lane0 else self._lane(lane0)[1] - pos0 + pos
            decel, edec, _ = self._limits.get(vid) or (self.sim.get_decel(vid), self.sim.get_emergency_decel(vid), 0.0)
            # the braking SUMO will read, against what the lead alone may show (copy_lead's
            # bound, or the ego's own harder braking: a real one must come through)
            read = (float(speeds[i]) - adv / self.dt) / self.dt
            # (both in SUMO's units: speeds[i] is the ego's speed times the hinted lane's
            # length / shape, v_now the ego's own; compared unscaled, a lane shorter for SUMO
            # than its shape read as the ego braking by v (1 - f) / dt and hid the stall:
            # Hamburg's :122352_0_0, 9.87 m on 11.17, 6.8 m/s^2 at 5.8 m/s, 9.0 read by SUMO)
            v_now = self._v_now.get(vid)
            v_w = float(speeds[i])
            own = ((v_now * self.lane_scale(lane_ids[i]) if v_now is not None else v_w) - v_w) / self.dt
            if read > max(decel, 0.5 * (decel + edec), own) + self.STALL_MARGIN:
                out[i] = adv
        return out
