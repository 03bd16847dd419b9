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
* The decision comes one step late: SUMO decides from the pose at t_k, the ego applies it from
  t_(k+1), a position error of v*dt that accumulates while braking to about v0*dt (1.8 m from
  17.7 m/s at 0.1 s). That is harmless on an open road but carried the ego over a stop line
  into the junction (where SUMO's driver, now on the internal lane, drives on). Hence the
  stop-line guard: near the end of its lane, when SUMO's driver is braking for the next link
  (red, or yellow / closed for the ego), the ego's speed is also capped by the vType's own
  stopping speed (``getStopSpeed``) for the gap to the lane end, so it stops at the line as
  SUMO's drivers do.
* SUMO derives the speed of a moveToXY-driven vehicle from the distance along its lanes to
  the new pose. Where the pose moves to a parallel lane of the same edge (a lane change, or
  from one internal lane of a junction to the one beside it) that distance is wrong (shorter:
  lanes differ in length and shape), SUMO reads the step as a braking at emergencyDecel,
  warns "performs emergency braking" and its followers see the wrong speed (the Hamburg test
  field, 110 egos over 200 s: 100 such warnings, none a real braking). Such a step is written
  with the exact recipe instead (speed mode 0 + ``setSpeed``); SUMO's driver choice of that
  step is not used (the previous one is kept for one step), the next step restores speed mode
  31 and ``setSpeed(-1)``.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .backend import SPEED_MODE_ALL_CHECKS_OFF, SPEED_MODE_DEFAULT, SumoBackend

__all__ = ["SumoDriver", "STOP_MARGIN", "combine_speed"]

#: Distance [m] before the end of its lane at which the stop-line guard makes the ego stop.
STOP_MARGIN = 0.2


def combine_speed(w: float, v_env: float, v_now: float, decel: float, dt: float) -> float:
    """The ego's speed [m/s] for the next step from SUMO's driver speed ``w`` and the path's
    curve/lane envelope ``v_env``: the envelope brakes at most at the vType's ``decel``
    [m/s^2] (its preview makes that enough), SUMO's own choice ``w`` is taken as it is (it
    uses ``emergencyDecel`` only in a real emergency)."""
    return min(w, max(v_env, v_now - decel * dt))


class SumoDriver:
    """Per-step speed of SUMO's own driver for moveToXY-driven egos (speed policy "sumo").

    Use: ``prepare(id)`` once when the ego is taken over, ``speed(id, v_now, lane_id,
    lane_pos)`` each step before the write-back, which must set the speed with
    ``setPreviousSpeed`` (``SumoBackend.set_speed_move_xy(..., previous=True)``), and
    ``forget(id)`` when the ego is done.
    """

    #: speed mode the egos keep (SUMO's default: all of its driver's checks on)
    speed_mode = SPEED_MODE_DEFAULT
    #: the write-back sets the speed with setPreviousSpeed (not setSpeed, which caps SUMO's driver)
    previous_speed = True

    def __init__(self, sim: SumoBackend) -> None:
        self.sim = sim
        self.dt = sim.step_length
        self._decel: dict[str, tuple[float, float]] = {}
        self._lane_length: dict[str, float] = {}
        self._last_w: dict[str, float] = {}
        self._switched: set[str] = set()  # egos written with the exact recipe in the last step

    def prepare(self, veh_id: str) -> None:
        """Take the ego over with SUMO's speed checks kept (speed mode 31)."""
        self.sim.prepare_ego(veh_id, speed_mode=self.speed_mode)
        self._decel[veh_id] = (self.sim.get_decel(veh_id), self.sim.get_emergency_decel(veh_id))

    def forget(self, veh_id: str) -> None:
        self._decel.pop(veh_id, None)
        self._last_w.pop(veh_id, None)
        self._switched.discard(veh_id)

    def _length(self, lane_id: str) -> float:
        n = self._lane_length.get(lane_id)
        if n is None:
            n = self._lane_length[lane_id] = self.sim.lane_length(lane_id)
        return n

    def speed(self, veh_id: str, v_now: float, lane_id: str, lane_pos: float) -> float:
        """Speed [m/s] for the next step: SUMO's driver's choice, stop-line guarded.

        v_now: the ego's speed over the last step [m/s]; lane_id / lane_pos: SUMO's reading of
        its front bumper (lane, distance along it [m]) at the current time."""
        sim, dt = self.sim, self.dt
        if veh_id in self._switched:  # last step was a lane switch, written exactly: restore
            self._switched.discard(veh_id)
            sim.set_speed_mode(veh_id, self.speed_mode)
            sim.set_speed(veh_id, -1.0)
            w = self._last_w.get(veh_id, v_now)
        else:
            w = sim.get_speed_without_traci(veh_id)
        if not math.isfinite(w) or w < 0.0:  # not on the road (INVALID_DOUBLE_VALUE)
            return max(v_now, 0.0)
        self._last_w[veh_id] = w
        if not lane_id:
            return w
        decel, edecel = self._decel.get(veh_id) or (sim.get_decel(veh_id), sim.get_emergency_decel(veh_id))
        gap = self._length(lane_id) - lane_pos
        reach = v_now * dt + v_now * v_now / (2.0 * decel) + 2.0 * STOP_MARGIN + 1.0
        if gap > reach or w >= v_now - 1e-9 and v_now > 0.1:
            return w  # far from the line, or SUMO's driver is not braking: nothing to guard
        links = sim.get_next_links(veh_id)
        if not links:
            return w
        link = links[0]
        braking = w < v_now - 1e-9
        if link.state in "rR" or (braking and (link.state in "yY" or not link.is_open)):
            stop = sim.get_stop_speed(veh_id, v_now, max(gap - STOP_MARGIN, 0.0))
            w = min(w, max(stop, v_now - edecel * dt, 0.0))
        return w

    def write_back(self, veh_ids: Sequence[str], speeds, edge_ids: Sequence[str], lane_indices: Sequence[int],
                   x, y, angle_deg, keep_route, match_threshold, lane_ids_now: Sequence[str]) -> None:
        """The write-back of this policy: ``setPreviousSpeed`` + ``moveToXY`` (the arguments of
        :meth:`SumoBackend.set_speed_move_xy`), except for egos whose new pose lies on a
        parallel lane of the edge they are on (``lane_ids_now``: SUMO's lane of each now):
        speed mode 0 + ``setSpeed`` + ``moveToXY`` for those (see the module notes)."""
        sim = self.sim
        n = len(veh_ids)
        switch = [i for i in range(n)
                  if lane_ids_now[i] and lane_ids_now[i] != f"{edge_ids[i]}_{lane_indices[i]}"
                  and lane_ids_now[i].rsplit("_", 1)[0] == edge_ids[i]]
        if not switch:
            sim.set_speed_move_xy(veh_ids, speeds, edge_ids, lane_indices, x, y, angle_deg, keep_route,
                                  match_threshold, previous=True)
            return
        kr = np.broadcast_to(np.asarray(keep_route), (n,))
        mt = np.broadcast_to(np.asarray(match_threshold), (n,))
        sw = set(switch)
        normal = [i for i in range(n) if i not in sw]
        v, xx, yy, aa = (np.asarray(a, dtype=float) for a in (speeds, x, y, angle_deg))
        for idx, previous in ((normal, True), (switch, False)):
            if not idx:
                continue
            ids = [veh_ids[i] for i in idx]
            if not previous:
                for vid in ids:
                    sim.set_speed_mode(vid, SPEED_MODE_ALL_CHECKS_OFF)
                self._switched.update(ids)
            sim.set_speed_move_xy(ids, v[idx], [edge_ids[i] for i in idx], [lane_indices[i] for i in idx],
                                  xx[idx], yy[idx], aa[idx], kr[idx], mt[idx], previous=previous)
