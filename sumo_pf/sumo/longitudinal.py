"""Longitudinal policy: each active ego's speed over the next step.

A policy is any object with the calls of :class:`LongitudinalPolicy`: ``admit(sim,
veh_id)`` once per ego (its initial speed and what its speed cap needs; it also hands the
vehicle to the loop), each step ``speeds(sim, egos, dt, arriving, remove) -> v`` [m/s]
for the active egos (arrays in the loop's ego order) and ``send(...)`` (the write-back of
speed and pose), and ``forget(veh_id)`` when an ego's run ends. Built in:
:class:`SumoDriverSpeed` ("sumo": the speed SUMO's own driver model chooses, so right of
way, lights, stops and car following are SUMO's; :mod:`sumo_pf.sumo.driver`),
:class:`SumoCarFollowing` ("follow": the earlier hand-written subset, leader and red
lights) and :class:`ConstantSpeed` ("constant": the paper's V).

The curve cap (:class:`SpeedCaps`) applies to every policy: v <= the braking envelope of
sqrt(a_lat_max/|kappa|) (and the lane limits in SUMO mode) along the ego's path.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol, Sequence

import numpy as np
import numpy.typing as npt

from ..core.params import ParameterError
from ..core.speed import speed_envelope
from .backend import SPEED_MODE_ALL_CHECKS_OFF, SumoBackend, SumoConnectionLost, SumoError
from .driver import SumoDriver

if TYPE_CHECKING:
    from ..core.pathset import PathSet
    from .network import LanePath

__all__ = ["LongitudinalPolicy", "SpeedsFloats", "SpeedInputs", "Admitted", "SumoDriverSpeed", "SumoCarFollowing",
           "ConstantSpeed", "SpeedCaps", "make_longitudinal", "LONGITUDINAL_MODES"]

FloatArray = npt.NDArray[np.float64]

LONGITUDINAL_MODES = ("sumo", "follow", "constant")


@dataclass(frozen=True)
class Admitted:
    """What a policy reads at admission: initial speed v0 [m/s], the vehicle's speed factor
    (lane limits times it cap the speed; None: no lane limits), max speed [m/s]."""

    v0: float
    speed_factor: float | None
    max_speed: float


@dataclass(frozen=True)
class SpeedInputs:
    """The active egos as the policy sees them (loop order): ids, last speed v [m/s],
    comfortable accel / decel [m/s^2], max speed [m/s]; SUMO's reading of each front
    bumper now: lane id and position along it [m] (empty when not read)."""

    ids: Sequence[str]
    v: FloatArray
    accel: FloatArray
    decel: FloatArray
    max_speed: FloatArray
    lane_ids: Sequence[str] = ()
    lane_pos: Sequence[float] | FloatArray = ()


class LongitudinalPolicy(Protocol):
    #: True: an ego arrives before its path's end by the distance its SUMO copy moves in the
    #: next step and leads it (a policy whose speed SUMO computes: a move past the route's
    #: end reads as an emergency braking there)
    arrive_early: bool
    #: True: the curve/lane envelope brakes at most at the vType's decel (the policy's
    #: own braking is SUMO's and may be harder in a real emergency)
    gentle_cap: bool

    def admit(self, sim: SumoBackend, veh_id: str) -> Admitted:
        """Read what the policy needs of a new ego and take it over (speed / lane-change modes)."""
        ...

    def forget(self, veh_id: str) -> None:
        """The ego's run ended."""
        ...

    def send(self, sim: SumoBackend, ids: Sequence[str], v: npt.ArrayLike, edges: Sequence[str], lanes: Sequence[int],
             xb: npt.ArrayLike, yb: npt.ArrayLike, angle_deg: npt.ArrayLike, keep_route: npt.ArrayLike,
             threshold: npt.ArrayLike, lanes_now: Sequence[str]) -> None:
        """Write speed and pose back (the arguments of :meth:`SumoBackend.set_speed_move_xy`;
        ``lanes_now``: SUMO's lane of each ego now)."""
        ...

    def copy_lead(self, ids: Sequence[str], v_next: "FloatArray | list[float]",
                  floats: bool = False) -> "FloatArray | list[float] | None":
        """Distance [m] ahead of each ego's next pose at which SUMO's copy of it is written
        (None: at the pose itself); v_next: the egos' speeds of the next step [m/s];
        ``floats``: v_next is a list of Python floats and so is the result (the loop's
        few-ego step)."""
        ...

    def holds_speed(self, veh_id: str) -> bool:
        """True when the curve cap must not slow this ego below its current speed in this
        step (asked only where the cap would; policies with ``gentle_cap``): SUMO's driver has
        committed it to pass a yellow light (:meth:`SumoDriver.holds_speed`)."""
        ...

    def speeds(self, sim: SumoBackend, egos: SpeedInputs, dt: float, arriving: npt.NDArray[np.bool_],
               remove: Callable[[int], None]) -> FloatArray:
        """Speed [m/s] over the next step of each ego (before the speed cap).

        ``arriving`` egos reached their path's end: call ``remove(i)`` for each of them
        (it takes the ego out of SUMO); a policy that asks SUMO ego by ego does so in ego
        order, so that the egos behind see the traffic they would see one by one."""
        ...


#: A policy's optional float form of :meth:`LongitudinalPolicy.speeds`, for the loop's few-ego
#: step (found with ``getattr(policy, "speeds_floats", None)``): ids, last speeds v [m/s], SUMO's
#: lane and position [m] of each copy (empty: not read), arriving flags, remove; a list [m/s].
SpeedsFloats = Callable[["SumoBackend", Sequence[str], list[float], Sequence[str],
                         "Sequence[float] | FloatArray", list[bool], Callable[[int], None]], list[float]]


class _ExactSpeed:
    """Policies whose speed is sumo_pf's own: speed mode 0, ``setSpeed`` + ``moveToXY``."""

    arrive_early = False
    gentle_cap = False

    def take_over(self, sim: SumoBackend, veh_id: str) -> None:
        sim.prepare_ego(veh_id, speed_mode=SPEED_MODE_ALL_CHECKS_OFF)

    def copy_lead(self, ids: Sequence[str], v_next: "FloatArray | list[float]",
                  floats: bool = False) -> "FloatArray | list[float] | None":
        return None

    def holds_speed(self, veh_id: str) -> bool:
        return False

    def forget(self, veh_id: str) -> None:
        pass

    def send(self, sim: SumoBackend, ids: Sequence[str], v: npt.ArrayLike, edges: Sequence[str], lanes: Sequence[int],
             xb: npt.ArrayLike, yb: npt.ArrayLike, angle_deg: npt.ArrayLike, keep_route: npt.ArrayLike,
             threshold: npt.ArrayLike, lanes_now: Sequence[str]) -> None:
        sim.set_speed_move_xy(ids, v, edges, lanes, xb, yb, angle_deg, keep_route, threshold)


class SumoDriverSpeed:
    """Mode "sumo": each ego's speed is the one SUMO's own driver model chooses for it
    (:class:`~sumo_pf.sumo.driver.SumoDriver`: speed mode 31, ``setPreviousSpeed`` +
    ``moveToXY`` of a copy one step ahead, ``getSpeedWithoutTraCI``), so right of way,
    traffic lights, stops, zipper merges and car following are SUMO's."""

    arrive_early = True
    gentle_cap = True

    def __init__(self, sim: SumoBackend) -> None:
        self.driver = SumoDriver(sim)

    def admit(self, sim: SumoBackend, veh_id: str) -> Admitted:
        adm = Admitted(sim.get_speed(veh_id), sim.get_speed_factor(veh_id), sim.get_max_speed(veh_id))
        self.driver.prepare(veh_id)
        return adm

    def forget(self, veh_id: str) -> None:
        self.driver.forget(veh_id)

    def speeds(self, sim: SumoBackend, egos: SpeedInputs, dt: float, arriving: npt.NDArray[np.bool_],
               remove: Callable[[int], None]) -> FloatArray:
        return np.array(self.speeds_floats(sim, egos.ids, egos.v.tolist(), egos.lane_ids, egos.lane_pos,
                                           arriving.tolist(), remove), dtype=float)

    def speeds_floats(self, sim: SumoBackend, ids: Sequence[str], v: list[float], lane_ids: Sequence[str],
                      lane_pos: Sequence[float] | FloatArray, arriving: list[bool],
                      remove: Callable[[int], None]) -> list[float]:
        """:meth:`speeds` on Python values (the loop's few-ego step): ids, last speeds v [m/s],
        SUMO's lane and position [m] of each copy (empty: not read), arriving flags; a list."""
        pos = list(lane_pos) if len(lane_pos) else [math.nan] * len(ids)
        speed = self.driver.speed
        out: list[float] = []
        for i, vid in enumerate(ids):
            if arriving[i]:
                remove(i)
                out.append(0.0)
            else:
                out.append(float(speed(vid, v[i], lane_ids[i] if lane_ids else "", float(pos[i]))))
        return out

    def copy_lead(self, ids: Sequence[str], v_next: "FloatArray | list[float]",
                  floats: bool = False) -> "FloatArray | list[float] | None":
        return self.driver.lead(ids, v_next, floats)

    def holds_speed(self, veh_id: str) -> bool:
        return self.driver.holds_speed(veh_id)

    def send(self, sim: SumoBackend, ids: Sequence[str], v: npt.ArrayLike, edges: Sequence[str], lanes: Sequence[int],
             xb: npt.ArrayLike, yb: npt.ArrayLike, angle_deg: npt.ArrayLike, keep_route: npt.ArrayLike,
             threshold: npt.ArrayLike, lanes_now: Sequence[str]) -> None:
        self.driver.write_back(ids, v, edges, lanes, xb, yb, angle_deg, keep_route, threshold, lanes_now)


@dataclass(frozen=True)
class ConstantSpeed(_ExactSpeed):
    """The paper's longitudinal model: every ego at ``speed`` [m/s] (> 0)."""

    speed: float

    def __post_init__(self) -> None:
        if not (self.speed is not None and self.speed > 0):
            raise ParameterError("constant longitudinal mode needs speed > 0 m/s (the paper assumes V > 0)")

    def admit(self, sim: SumoBackend, veh_id: str) -> Admitted:
        self.take_over(sim, veh_id)
        return Admitted(float(self.speed), None, math.inf)

    def speeds(self, sim: SumoBackend, egos: SpeedInputs, dt: float, arriving: npt.NDArray[np.bool_],
               remove: Callable[[int], None]) -> FloatArray:
        for i in np.flatnonzero(arriving):
            remove(int(i))
        return np.full(len(egos.ids), float(self.speed))


@dataclass(frozen=True)
class SumoCarFollowing(_ExactSpeed):
    """Mode "follow" (the earlier hand-written subset of SUMO's driver, kept for
    comparisons): SUMO's car-following speed through the vType's own model: free acceleration up to
    max speed, ``getFollowSpeed`` behind a leader within ``leader_range`` [m], and
    ``getStopSpeed`` before a red/yellow light that can still be stopped for
    comfortably; never braking harder than twice the comfortable decel."""

    leader_range: float = 150.0

    def admit(self, sim: SumoBackend, veh_id: str) -> Admitted:
        # SUMO mode anticipates lane speed limits (turns inside junctions are slower) as
        # SUMO's drivers do.
        adm = Admitted(sim.get_speed(veh_id), sim.get_speed_factor(veh_id), sim.get_max_speed(veh_id))
        self.take_over(sim, veh_id)
        return adm

    def speeds(self, sim: SumoBackend, egos: SpeedInputs, dt: float, arriving: npt.NDArray[np.bool_],
               remove: Callable[[int], None]) -> FloatArray:
        out = np.empty(len(egos.ids))
        v0, acc, dec, vmax = egos.v.tolist(), egos.accel.tolist(), egos.decel.tolist(), egos.max_speed.tolist()
        arr = arriving.tolist()
        for i, vid in enumerate(egos.ids):
            if arr[i]:
                remove(i)
                out[i] = 0.0
            else:
                out[i] = self.speed(sim, vid, v0[i], acc[i], dec[i], vmax[i], dt)
        return out

    def speed(self, sim: SumoBackend, veh_id: str, v0: float, accel: float, decel: float, max_speed: float,
              dt: float) -> float:
        """One ego's car-following speed [m/s] for the next step."""
        v = min(v0 + accel * dt, max_speed)
        lead = sim.get_leader(veh_id, self.leader_range)
        if lead is not None:
            lid, gap = lead
            try:
                v = min(v, sim.get_follow_speed(veh_id, v0, gap, sim.get_speed(lid), sim.get_decel(lid), lid))
            except SumoConnectionLost:
                raise  # SUMO is gone: not a leader that left
            except SumoError:
                pass  # the leader left during this step
        for _tls, _idx, dist, state in sim.get_next_tls(veh_id, first=True):
            # Like SUMO's drivers: stop for red/yellow only where a comfortable stop
            # is still possible; past that point (or inside the junction) go on.
            can_stop = v0**2 / (2.0 * decel) <= dist - 0.5
            if state in "rRyY" and dist < self.leader_range and can_stop:
                v = min(v, sim.get_stop_speed(veh_id, v0, max(dist - 1.0, 0.0)))
        return max(v, v0 - 2.0 * decel * dt, 0.0)


def make_longitudinal(mode: str, speed: float | None = None, leader_range: float = 150.0,
                      sim: SumoBackend | None = None) -> LongitudinalPolicy:
    """The built-in policy by name: "sumo" (needs ``sim``), "follow" or "constant" (with
    ``speed`` [m/s])."""
    if mode == "sumo":
        if sim is None:
            raise ParameterError("longitudinal mode 'sumo' reads SUMO's driver: it needs the simulation")
        return SumoDriverSpeed(sim)
    if mode == "follow":
        return SumoCarFollowing(leader_range)
    if mode == "constant":
        return ConstantSpeed(speed)  # type: ignore[arg-type]
    raise ParameterError(f"longitudinal must be one of {', '.join(LONGITUDINAL_MODES)}, got {mode!r}")


class SpeedCaps:
    """The speed envelope of each (lane path, a_lat_max, decel, speed factor), computed once
    and shared by the egos of one vType on one route; :meth:`cap` applies it per step.

    An entry lives as long as its lane path (a weak reference): a lane path built for one
    ego (a lane-change abort's) is dropped with it, and a later lane path that CPython puts
    at the same address (the same ``id``) never gets the dead one's envelope (it did: a
    300 s city run ended on an envelope of another path's length)."""

    def __init__(self) -> None:
        self._cache: dict[tuple[int, float | None, float, float | None],
                          tuple[weakref.ref[LanePath], FloatArray]] = {}

    def envelope(self, lane_path: "LanePath", a_lat_max: float | None, decel: float,
                 speed_factor: float | None) -> FloatArray:
        """Speed cap [m/s] at the path samples (read-only array)."""
        key = (id(lane_path), a_lat_max, decel, speed_factor)
        hit = self._cache.get(key)
        if hit is not None and hit[0]() is lane_path:
            return hit[1]
        limits = lane_path.speed_limits() * speed_factor if speed_factor is not None else None
        env = speed_envelope(lane_path.path, a_lat_max, decel, limits)
        env.setflags(write=False)
        cache = self._cache

        def drop(ref: "weakref.ref[LanePath]") -> None:
            if cache.get(key, (None,))[0] is ref:  # (not a newer path's entry under the same id)
                del cache[key]

        cache[key] = (weakref.ref(lane_path, drop), env)
        return env

    @staticmethod
    def admission_ramp(env: FloatArray, s_samples: FloatArray, s: float, v: float, a_em: float) -> FloatArray:
        """The envelope of an ego admitted at v [m/s] above it at s [m]: braking from v at
        ``a_em`` [m/s^2] (the vType's emergencyDecel) until it meets the envelope, never a
        jump of the speed (read-only array)."""
        ramp = np.sqrt(np.maximum(v * v - 2.0 * a_em * (s_samples - s), 0.0))
        out = np.maximum(env, ramp)
        out.setflags(write=False)
        return out

    @staticmethod
    def cap(v: FloatArray, env: FloatArray, env_shift: npt.NDArray[np.intp], ps: "PathSet", s: FloatArray,
            g: npt.NDArray[np.intp]) -> FloatArray:
        """min(v, envelope at s): exactly ``np.interp(s, path.s, envelope)`` on segment g of
        the PathSet; ``env``: the envelopes concatenated, ``env_shift``: per ego, its
        envelope's offset minus its path's start in the PathSet."""
        ei = g + env_shift
        v_env = (env[ei + 1] - env[ei]) / ps.h[g] * (s - ps.s[g]) + env[ei]
        out: FloatArray = np.minimum(v, v_env)
        return out
