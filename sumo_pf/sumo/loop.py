"""The step loop: SUMO's lateral model replaced by a path-following controller for egos.

Each step, for every ego: read its state (subscription), choose its speed, project
the sensor point A on its lane path, steer, advance the kinematic bicycle over the
step with gamma held (exact arc), and write the pose back with ``moveToXY``. All
other traffic stays SUMO's. The integrated state is the truth; SUMO's reading of
the written pose is logged beside it (``lane_id``, ``lane_lat``).

Write-back recipe (measured, see :class:`~sumo_pf.sumo.backend.SumoBackend`):
speed mode 0 and lane-change mode 0 once; each step ``setSpeed(v)`` so followers
see the true speed, then ``moveToXY`` with the lane hint of the path: keepRoute 2
(local match within 5 m, exact x/y) where that equals the route match, keepRoute 3
(route match: keeps the route index monotone on loops, but scans the whole route)
elsewhere (``LoopOptions.write_back``, tools/writeback_study.py); at the route end
the ego is removed as *arrived*.

Vectorised (default, issue #5): the active egos live in arrays (``_Batch``, rebuilt
when an ego comes or goes); their lane paths are concatenated in one
:class:`~sumo_pf.core.pathset.PathSet`, so each step runs ONE warm-started projection
for all egos, one controller call per (controller, vehicle) group, one
``step_exact`` and one batched ``setSpeed`` + ``moveToXY`` loop. Calls that are per
ego anyway (getLeader, getNextTLS, getFollowSpeed in longitudinal "sumo" mode) stay
per ego, in the same order. ``StepLoop(..., vectorised=False)`` keeps the per-ego
reference loop; both give the same trajectories (tests/test_loop_vectorised.py).
"""

from __future__ import annotations

import logging
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping

import numpy as np

from ..core.controllers import Controller, Observation, make_controller
from ..core.model import step_exact, wrap_angle
from ..core.params import Gains, Limits, ParameterError, Vehicle
from ..core.pathset import PathSet
from .backend import KEEP_ROUTE, MAY_LEAVE_NETWORK, SumoBackend, SumoConnectionLost, SumoError
from .driver import SumoDriver, combine_speed
from .handback import hand_back
from .conventions import bumper_to_point, compass_deg_to_math_rad, math_rad_to_compass_deg, point_to_bumper
from ..core.path import PathError
from .errors import EgoError, RouteError
from .network import LanePath, RoadNetwork

__all__ = ["EgoConfig", "EgoSelector", "LoopOptions", "EgoSummary", "RunResult", "StepLoop",
           "PARAM_PREFIX", "WRITE_BACK_MODES", "LONGITUDINAL_MODES", "FREE_MATCH_MAX_E", "speed_envelope"]

PARAM_PREFIX = "sumo_pf."
_log = logging.getLogger(__name__)
_PARAM_KEYS = ("controller", "l", "d", "front_overhang", "gamma_max", "a_lat_max", "k1", "k2")


@dataclass(frozen=True)
class EgoConfig:
    """Everything one ego is driven with."""

    vehicle: Vehicle = Vehicle()
    controller: str = "offset"
    gains: Gains = Gains()
    limits: Limits = Limits()


@dataclass(frozen=True)
class EgoSelector:
    """Which vehicles are egos: by id, by vType, or by a ``sumo_pf.controller`` param on
    the vehicle or its vType in the route file.

    Parameters come from ``<param key="sumo_pf.KEY" value=.../>`` on the vType, then the
    vehicle (more specific wins), then ``overrides`` (the command line wins, so sweeps
    can override a route file). KEY: controller, l, d, front_overhang [m],
    gamma_max [deg], a_lat_max [m/s^2], k1, k2.
    """

    ids: frozenset[str] = frozenset()
    types: frozenset[str] = frozenset()
    use_params: bool = True
    base: EgoConfig = EgoConfig()
    overrides: Mapping[str, float | str] = field(default_factory=dict)

    def is_ego(self, sim: SumoBackend, veh_id: str, type_id: str) -> bool:
        if veh_id in self.ids or type_id in self.types:
            return True
        if not self.use_params:
            return False
        key = PARAM_PREFIX + "controller"
        return bool(sim.get_param(veh_id, key) or sim.get_type_param(type_id, key))

    def config(self, sim: SumoBackend, veh_id: str, type_id: str, length: float) -> EgoConfig:
        vals: dict[str, str | float] = {}
        for getter, oid in ((sim.get_type_param, type_id), (sim.get_param, veh_id)):
            for k in _PARAM_KEYS:
                v = getter(oid, PARAM_PREFIX + k)
                if v:
                    vals[k] = v
        vals.update(self.overrides)
        b = self.base
        try:
            def num(k, default):
                return float(vals[k]) if k in vals else default
            gmax = math.radians(float(vals["gamma_max"])) if "gamma_max" in vals else b.vehicle.gamma_max
            l = num("l", b.vehicle.l)
            oh = num("front_overhang", b.vehicle.front_overhang)
            vehicle = Vehicle(l=l, d=num("d", b.vehicle.d), gamma_max=gmax, front_overhang=oh,
                              length=max(length, 1e-3))
            cfg = EgoConfig(vehicle=vehicle, controller=str(vals.get("controller", b.controller)),
                            gains=Gains(num("k1", b.gains.k1), num("k2", b.gains.k2)),
                            limits=Limits(num("a_lat_max", b.limits.a_lat_max)))
            make_controller(cfg.controller, cfg.gains, cfg.limits)
        except (ValueError, ParameterError) as exc:
            raise EgoError(f"ego {veh_id!r} (vType {type_id!r}): bad sumo_pf parameter: {exc}") from None
        return cfg


@dataclass(frozen=True)
class LoopOptions:
    """Loop behaviour.

    longitudinal: "sumo" (the speed SUMO's own driver model chooses for the ego: right of
    way, lights, stops, car following; :mod:`sumo_pf.sumo.driver`), "follow" (the
    earlier hand-written subset: leader + next traffic light, for comparisons) or
    "constant" (``speed`` [m/s], the paper); curve_cap: keep
    v <= sqrt(a_lat_max/|kappa|) with a braking preview; initial_e / initial_theta:
    move each ego to this lateral deviation [m] / yaw error [rad] at departure;
    end: stop at this simulation time [s] (None: when SUMO has nothing left);
    write_back: how the pose reaches SUMO (all by ``moveToXY`` with the lane hint):
    "route" matches it against the whole route every step (keepRoute 3: always
    right, but SUMO's cost grows with route length x lane shape points), "auto"
    (default) uses the local match (keepRoute 2, 5 m search radius) wherever that
    gives the same answer (an edge the route visits once, the ego within
    ``FREE_MATCH_MAX_E`` of its path, not within a step of the route's end) and
    "route" elsewhere. progress: a bar on a terminal, else (a log) an INFO record every
    ``progress_interval`` [s] of simulated time.
    """

    longitudinal: str = "sumo"
    speed: float | None = None
    curve_cap: bool = True
    initial_e: float | None = None
    initial_theta: float = 0.0
    end: float | None = None
    write_back: str = "auto"
    leader_range: float = 150.0
    progress: bool = False
    progress_interval: float = 10.0

    def __post_init__(self) -> None:
        if self.write_back not in WRITE_BACK_MODES:
            raise ParameterError(f"write_back must be one of {', '.join(WRITE_BACK_MODES)}, got {self.write_back!r}")
        if self.longitudinal not in LONGITUDINAL_MODES:
            raise ParameterError(f"longitudinal must be one of {', '.join(LONGITUDINAL_MODES)}, "
                                 f"got {self.longitudinal!r}")
        if self.longitudinal == "constant" and (self.speed is None or self.speed <= 0):
            raise ParameterError("constant longitudinal mode needs speed > 0 m/s (the paper assumes V > 0)")
        if not self.progress_interval > 0:
            raise ParameterError(f"progress_interval must be > 0 s, got {self.progress_interval!r}")


#: Longitudinal modes of :class:`LoopOptions`.
LONGITUDINAL_MODES = ("sumo", "follow", "constant")
#: Write-back modes of :class:`LoopOptions`.
WRITE_BACK_MODES = ("auto", "route")
#: "auto" write-back: largest |e| [m] for the local match (beyond, the route match).
FREE_MATCH_MAX_E = 2.0
_ROUTE_KR, _ROUTE_MT = KEEP_ROUTE | MAY_LEAVE_NETWORK, 100.0  # keepRoute 3: matched on the route
_FREE_KR, _FREE_MT = MAY_LEAVE_NETWORK, 5.0  # keepRoute 2: nearest lane within 5 m, hint preferred


def speed_envelope(path, a_lat_max: float | None, decel: float, limits=None,
                   v_max: float = 70.0) -> np.ndarray:
    """Speed cap [m/s] at the path samples, reachable by braking at ``decel`` [m/s^2]:
    v(s)^2 = min over s' >= s of cap(s')^2 + 2 decel (s' - s), where cap is the curve
    speed sqrt(a_lat_max/|kappa|) (None: no curve cap) and the lane limits [m/s]."""
    s = path.s
    cap2 = np.full(len(s), v_max**2)
    if a_lat_max is not None:
        cap2 = np.minimum(cap2, a_lat_max / np.maximum(np.abs(path.kappa), 1e-9))
    if limits is not None:
        cap2 = np.minimum(cap2, np.asarray(limits) ** 2)
    q = cap2 + 2.0 * decel * s
    env2 = np.minimum.accumulate(q[::-1])[::-1] - 2.0 * decel * s
    return np.sqrt(np.maximum(env2, 0.0))


@dataclass
class _Ego:
    veh_id: str
    cfg: EgoConfig
    controller: Controller
    lane_path: LanePath
    envelope: np.ndarray
    x: float
    y: float
    psi: float
    s: float
    v: float
    accel: float
    decel: float
    depart_time: float
    distance: float = 0.0
    last_gamma: float = 0.0
    max_speed: float = math.inf
    stats: dict = field(default_factory=lambda: {"n": 0, "sum_e2": 0.0, "max_e": 0.0, "max_dtheta": 0.0,
                                                 "max_alat": 0.0, "max_gamma_rate": 0.0, "max_decel": 0.0})


_STAT_KEYS = ("n", "sum_e2", "max_e", "max_dtheta", "max_alat", "max_gamma_rate", "max_decel")


class _Batch:
    """The active egos as arrays (vectorised mode), in the order of ``StepLoop.egos``.

    Rebuilt whenever an ego comes or goes; per step only arrays are touched. Lane
    paths shared by egos are stored once (a :class:`PathSet`), so are envelopes.
    """

    def __init__(self, egos: list[_Ego], pathset: PathSet, lane_paths: list[LanePath],
                 path_index: dict[int, int]) -> None:
        self.egos = egos
        self.ids = [e.veh_id for e in egos]
        self.ids_arr = np.asarray(self.ids)
        self.ps = pathset
        self.pid = np.array([path_index[id(e.lane_path)] for e in egos], dtype=np.intp)
        f = lambda get: np.array([get(e) for e in egos], dtype=float)  # noqa: E731
        self.l = f(lambda e: e.cfg.vehicle.l)
        self.d = f(lambda e: e.cfg.vehicle.d)
        self.rtb = f(lambda e: e.cfg.vehicle.rear_to_bumper)
        self.b_ahead = self.rtb - self.d
        self.accel = f(lambda e: e.accel)
        self.decel = f(lambda e: e.decel)
        self.max_speed = f(lambda e: e.max_speed)
        self.x = f(lambda e: e.x)
        self.y = f(lambda e: e.y)
        self.psi = f(lambda e: e.psi)
        self.s = f(lambda e: e.s)
        self.v = f(lambda e: e.v)
        self.distance = f(lambda e: e.distance)
        self.last_gamma = f(lambda e: e.last_gamma)
        self.stats = {k: f(lambda e, k=k: e.stats[k]) for k in _STAT_KEYS}
        self.e_abs = np.zeros(len(egos))  # last |e|: sizes the fast projection window
        self.g = pathset.segment(self.pid, np.clip(self.s, 0.0, pathset.length[self.pid]))
        # envelopes: one table per distinct array, indexed like the path samples
        env_arrays: dict[int, int] = {}
        chunks = []
        off = 0
        env_start = []
        for e in egos:
            k = id(e.envelope)
            if k not in env_arrays:
                env_arrays[k] = off
                chunks.append(e.envelope)
                off += len(e.envelope)
            env_start.append(env_arrays[k])
        self.env = np.concatenate(chunks)
        self.env_shift = np.array(env_start, dtype=np.intp) - pathset.start[self.pid]
        # lane pieces of every path, concatenated (for the moveToXY lane hint)
        pieces = []
        pstart = []
        starts = []
        for lp in lane_paths:
            pstart.append(len(pieces))
            pieces.extend(lp.pieces)
            starts.append(lp._starts)
        self.pieces = pieces
        self.piece_edge = [p.edge_id for p in pieces]
        self.piece_lane = [int(p.lane_index) for p in pieces]
        self.piece_unique = np.concatenate([lp.single_visit for lp in lane_paths])
        self.piece_starts = np.concatenate(starts)
        npieces = np.array([len(lp.pieces) for lp in lane_paths], dtype=np.intp)
        B = pathset._B
        self._pkey = self.piece_starts + np.repeat(np.arange(len(npieces)) * B, npieces)
        self.p_lo = np.array(pstart, dtype=np.intp)[self.pid]
        self.p_hi = self.p_lo + npieces[self.pid] - 1
        # controller groups: (controller, vehicle) (and path for controllers that look at it)
        groups: dict[tuple, list[int]] = {}
        for i, e in enumerate(egos):
            key = (e.controller, e.cfg.vehicle, id(e.lane_path) if e.controller.uses_path else None)
            groups.setdefault(key, []).append(i)
        self.groups = []
        for (ctrl, veh, _), idx in groups.items():
            sel = slice(None) if len(idx) == len(egos) else np.array(idx, dtype=np.intp)
            path = egos[idx[0]].lane_path.path if ctrl.uses_path else None
            self.groups.append((ctrl, veh, path, sel))

    def piece_index(self, s: np.ndarray) -> np.ndarray:
        """Exactly ``LanePath.piece_index`` of each ego's lane path, as global piece indices."""
        B = self.ps._B
        j = np.searchsorted(self._pkey, s + (self.pid * B), side="right") - 1
        j = np.minimum(np.maximum(j, self.p_lo), self.p_hi)
        return j - ((self.piece_starts[j] > s) & (j > self.p_lo))

    def write_back(self) -> None:
        """Copy the arrays into the _Ego objects (before the batch is dropped)."""
        st = self.stats
        for i, e in enumerate(self.egos):
            e.x, e.y, e.psi = float(self.x[i]), float(self.y[i]), float(self.psi[i])
            e.s, e.v = float(self.s[i]), float(self.v[i])
            e.distance, e.last_gamma = float(self.distance[i]), float(self.last_gamma[i])
            for k in _STAT_KEYS:
                e.stats[k] = int(st[k][i]) if k == "n" else float(st[k][i])


@dataclass(frozen=True)
class EgoSummary:
    """Per-ego results: RMS and max |e| [m], max |theta - theta0| [rad], max lateral
    acceleration of R [m/s^2], max steering rate [rad/s], distance [m], completed."""

    veh_id: str
    controller: str
    rms_e: float
    max_abs_e: float
    max_abs_dtheta: float
    max_a_lat: float
    max_gamma_rate: float
    distance: float
    completed: bool
    end_reason: str
    depart_time: float
    end_time: float
    max_decel: float = 0.0  # hook (issue 11): largest braking of the ego's true speed [m/s^2]


@dataclass
class RunResult:
    """What a run produced: per-ego summaries, steps, wall time [s], the log rows written."""

    egos: list[EgoSummary]
    steps: int
    wall_time: float
    sim_time: float
    rows_written: int = 0
    warnings: list[str] = field(default_factory=list)
    safety: object = None  # hook (issue 11): a sumo_pf.sumo.safety.SafetyReport when measured

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame([e.__dict__ for e in self.egos])


class StepLoop:
    """Drives egos in a running SUMO simulation; ``run()`` steps until the end.

    ``sink`` receives one mapping of column -> array per step (all egos), e.g. a
    :class:`~sumo_pf.log.LogWriter`'s ``append``.
    """

    def __init__(self, sim: SumoBackend, network: RoadNetwork, selector: EgoSelector,
                 options: LoopOptions = LoopOptions(),
                 sink: Callable[[Mapping[str, object]], None] | None = None,
                 warn: Callable[[str], None] | None = None, vectorised: bool = True) -> None:
        self.sim = sim
        self.vectorised = bool(vectorised)
        self.network = network
        self.selector = selector
        self.options = options
        self.sink = sink
        self._warn_fn = warn or (lambda m: print(f"sumo-pf: warning: {m}", file=sys.stderr))
        self.dt = sim.step_length
        self.egos: dict[str, _Ego] = {}
        self.done: list[EgoSummary] = []
        self.warnings: list[str] = []
        self.steps = 0
        self._seen: set[str] = set()
        self._t_last = 0.0  # last control time [s], for summaries after SUMO is gone
        self._env_cache: dict[tuple, np.ndarray] = {}
        self._vec: _Batch | None = None  # arrays of the active egos (vectorised mode)
        self._ps: PathSet | None = None
        self._ps_index: dict[int, int] = {}
        self._ps_lps: list[LanePath] = []
        # hook (issue 11): speed of SUMO's own driver in longitudinal mode "sumo"
        self._driver = SumoDriver(sim) if options.longitudinal == "sumo" else None

    def warn(self, msg: str) -> None:
        self.warnings.append(msg)
        self._warn_fn(msg)

    # -- egos coming and going ---------------------------------------------------
    def _admit(self, veh_id: str) -> None:
        sim = self.sim
        type_id = sim.get_type(veh_id)
        if not self.selector.is_ego(sim, veh_id, type_id):
            return
        cfg = self.selector.config(sim, veh_id, type_id, sim.get_length(veh_id))
        veh = cfg.vehicle
        route = sim.get_route(veh_id)
        ridx = max(sim.get_route_index(veh_id), 0)
        lane_index = sim.get_lane_index(veh_id)
        try:
            lp = self.network.lane_path(route[ridx:], lane_index)
        except (RouteError, PathError) as exc:
            # One undrivable route must not end the run for every other ego.
            self.warn(f"ego {veh_id} is left to SUMO (not steered): {exc}")
            self.done.append(EgoSummary(veh_id, cfg.controller, math.nan, math.nan, math.nan, math.nan,
                                        math.nan, 0.0, False, f"not driven: {exc}", sim.time, sim.time))
            return
        xb, yb = sim.get_position(veh_id)
        psi = float(compass_deg_to_math_rad(sim.get_angle(veh_id)))
        x, y = bumper_to_point(xb, yb, psi, veh.rear_to_bumper, veh.d)
        x, y = float(x), float(y)
        # SUMO's lane position of the bumper tells where on the first lane A is, so a
        # late or mid-edge departure is found without a global search.
        s_hint = max(sim.get_lane_position(veh_id) - (veh.rear_to_bumper - veh.d), 0.0)
        proj = lp.path.project(np.array([x]), np.array([y]), s_guess=np.array([s_hint]), window=30.0)
        s = float(proj.s[0])
        if self.options.initial_e is not None:
            p = lp.path.evaluate(np.array([s]))
            e0 = self.options.initial_e
            x = float(p.x[0] - e0 * math.sin(p.psi[0]))
            y = float(p.y[0] + e0 * math.cos(p.psi[0]))
            psi = float(wrap_angle(p.psi[0] + self.options.initial_theta))
        v = self.options.speed if self.options.longitudinal == "constant" else sim.get_speed(veh_id)
        # SUMO mode anticipates lane speed limits (turns inside junctions are slower)
        # as SUMO's drivers do; constant mode is the paper's: only the curve cap.
        sf = sim.get_speed_factor(veh_id) if self.options.longitudinal != "constant" else None
        a_lat = cfg.limits.a_lat_max if self.options.curve_cap else None
        decel = sim.get_decel(veh_id)
        env_key = (id(lp), a_lat, decel, sf)
        env = self._env_cache.get(env_key)
        if env is None:  # egos of one vType on one route share the envelope
            lane_limits = lp.speed_limits() * sf if sf is not None else None
            env = speed_envelope(lp.path, a_lat, decel, lane_limits)
            env.setflags(write=False)
            self._env_cache[env_key] = env
        if lp.max_deviation > 0.3:
            piece = lp.piece_at(lp.deviation_s)
            self.warn(f"ego {veh_id}: near lane {piece.lane_id} (path s={lp.deviation_s:.0f} m) the lane geometry "
                      f"has kinks or curvature beyond what the vehicle can drive (|kappa| <= "
                      f"{self.network.kappa_limit:.3g} 1/m at 90% of gamma_max; kappa_bar={veh.kappa_bar:.3g} 1/m): "
                      f"the path rounds it and leaves the lane centre by up to {lp.max_deviation:.2f} m there")
        if self._driver is not None:  # hook (issue 11): keep SUMO's speed checks (speed mode 31)
            self._driver.prepare(veh_id)
        else:
            sim.prepare_ego(veh_id)
        ego = _Ego(veh_id, cfg, make_controller(cfg.controller, cfg.gains, cfg.limits), lp, env,
                   x, y, psi, s, float(v), sim.get_accel(veh_id), decel, sim.time)
        if self.options.longitudinal != "constant":
            ego.max_speed = sim.get_max_speed(veh_id)
        self.egos[veh_id] = ego
        self._sync_out()
        _log.info("t=%.2f s: ego %s steered (controller %s, d=%.3g m)", sim.time, veh_id, cfg.controller, veh.d)

    def _finish(self, ego: _Ego, reason: str, completed: bool) -> None:
        self._sync_out()
        if not completed and not self.sim.closed:  # hook (issue 11): SUMO gets the vehicle back
            hand_back(self.sim, ego.veh_id)
        if self._driver is not None:
            self._driver.forget(ego.veh_id)
        st = ego.stats
        n = max(st["n"], 1)
        self.done.append(EgoSummary(
            ego.veh_id, ego.cfg.controller, math.sqrt(st["sum_e2"] / n), st["max_e"], st["max_dtheta"],
            st["max_alat"], st["max_gamma_rate"], ego.distance, completed, reason, ego.depart_time,
            self._t_last if self.sim.closed else self.sim.time, st["max_decel"]))
        self.egos.pop(ego.veh_id, None)
        _log.info("t=%.2f s: ego %s done (%s)", self.done[-1].end_time, ego.veh_id, reason)

    # -- longitudinal ------------------------------------------------------------
    def _speed(self, ego: _Ego, lane_id: str = "", lane_pos: float = 0.0) -> float:
        o = self.options
        v_env = float(np.interp(ego.s, ego.lane_path.path.s, ego.envelope))
        if o.longitudinal == "constant":
            return min(float(o.speed), v_env)
        if self._driver is not None:  # hook (issue 11): SUMO's driver, envelope on top
            w = self._driver.speed(ego.veh_id, ego.v, lane_id, lane_pos)
            return combine_speed(w, v_env, ego.v, ego.decel, self.dt)
        v = self._sumo_speed(ego.veh_id, ego.v, ego.accel, ego.decel, ego.max_speed)
        return min(v, v_env)

    def _sumo_speed(self, veh_id: str, v0: float, accel: float, decel: float, max_speed: float) -> float:
        """Longitudinal mode "follow": a hand-written subset of SUMO's driver (the leader
        through ``getFollowSpeed``, the next traffic light through ``getStopSpeed``), the
        speed for the next step before the curve/lane envelope."""
        sim, o, dt = self.sim, self.options, self.dt
        v = min(v0 + accel * dt, max_speed)
        lead = sim.get_leader(veh_id, o.leader_range)
        if lead is not None:
            lid, gap = lead
            try:
                v = min(v, sim.get_follow_speed(veh_id, v0, gap, sim.get_speed(lid),
                                                sim.get_decel(lid), lid))
            except SumoConnectionLost:
                raise  # SUMO is gone: not a leader that left
            except SumoError:
                pass  # the leader left during this step
        for _tls, _idx, dist, state in sim.get_next_tls(veh_id)[:1]:
            # Like SUMO's drivers: stop for red/yellow only where a comfortable stop
            # is still possible; past that point (or inside the junction) go on.
            can_stop = v0**2 / (2.0 * decel) <= dist - 0.5
            if state in "rRyY" and dist < o.leader_range and can_stop:
                v = min(v, sim.get_stop_speed(veh_id, v0, max(dist - 1.0, 0.0)))
        return max(v, v0 - 2.0 * decel * dt, 0.0)

    # -- the step ----------------------------------------------------------------
    def step(self) -> None:
        """One control step for every ego, then one SUMO step."""
        sim = self.sim
        for vid in sim.departed_ids():
            if vid not in self._seen:
                self._seen.add(vid)
                self._admit(vid)
        arrived = set(sim.arrived_ids())
        teleported = set(sim.starting_teleport_ids())
        colliding = set(sim.colliding_ids())
        # An ego no longer in the network has left it, whatever removed it (teleport,
        # collision, another TraCI client, SUMO itself); getIDList is live, unlike the
        # subscription results, which are those of the last step.
        present = set(sim.vehicle_ids()) if self.egos else set()
        for vid in list(self.egos):
            if vid in teleported or vid in colliding or vid not in present:
                reason = ("teleported" if vid in teleported else "collision" if vid in colliding
                          else "arrived" if vid in arrived else "removed by SUMO")
                if reason != "arrived":
                    self.warn(f"ego {vid} {reason} at t={sim.time:.2f} s; its run ends, the others go on")
                self._finish(self.egos[vid], reason, reason == "arrived")
        if self.egos:
            if self.vectorised:
                self._control_batch()
            else:
                self._control()
        sim.step()
        self.steps += 1

    def _control(self) -> None:
        sim, dt, t = self.sim, self.dt, self.sim.time
        self._t_last = t
        egos = list(self.egos.values())
        states = sim.ego_states([e.veh_id for e in egos])
        rows: dict[str, list] = {k: [] for k in ("t", "veh_id", "x", "y", "psi", "s", "e", "theta", "theta0",
                                                  "kappa", "gamma", "gamma_ff", "gamma_fb", "v",
                                                  "lane_id", "lane_lat")}
        for i, ego in enumerate(egos):
            path = ego.lane_path.path
            veh = ego.cfg.vehicle
            proj = path.project(np.array([ego.x]), np.array([ego.y]), s_guess=np.array([ego.s]))
            ego.s = float(proj.s[0])
            b_ahead = veh.rear_to_bumper - veh.d
            # with SUMO's driver (hook, issue 11) the ego arrives before a move past the route's end:
            # SUMO clamps such a move to the lane's end and reads it as an emergency braking
            ahead = b_ahead + (ego.v * dt if self._driver is not None else 0.0)
            if ego.s + ahead >= path.length - 0.05 or ego.s >= path.length - 1e-6:
                sim.remove(ego.veh_id, "arrived")
                self._finish(ego, "arrived", True)
                continue
            v_next = self._speed(ego, states.lane_id[i], float(states.lane_pos[i]))
            theta = float(wrap_angle(ego.psi - proj.psi[0]))
            obs = Observation(x=np.array([ego.x]), y=np.array([ego.y]), psi=np.array([ego.psi]),
                              v=np.array([max(v_next, 0.1)]), s=proj.s, e=proj.e, theta=np.array([theta]),
                              kappa=proj.kappa, path=path)
            st = ego.controller.steer(obs, veh)
            gamma = float(st.gamma[0])
            e = float(proj.e[0])
            # statistics and log at time t (state before the step)
            sts = ego.stats
            sts["n"] += 1
            sts["sum_e2"] += e * e
            sts["max_e"] = max(sts["max_e"], abs(e))
            sts["max_dtheta"] = max(sts["max_dtheta"], abs(float(wrap_angle(theta - st.theta0[0]))))
            sts["max_alat"] = max(sts["max_alat"], abs(ego.v**2 * math.tan(ego.last_gamma) / veh.l))
            if sts["n"] > 1:
                sts["max_gamma_rate"] = max(sts["max_gamma_rate"], abs(gamma - ego.last_gamma) / dt)
                sts["max_decel"] = max(sts["max_decel"], (ego.v - v_next) / dt)
            for k, val in (("t", t), ("veh_id", ego.veh_id), ("x", ego.x), ("y", ego.y), ("psi", ego.psi),
                           ("s", ego.s), ("e", e), ("theta", theta), ("theta0", float(st.theta0[0])),
                           ("kappa", float(proj.kappa[0])), ("gamma", gamma),
                           ("gamma_ff", float(st.gamma_ff[0])), ("gamma_fb", float(st.gamma_fb[0])),
                           ("v", ego.v), ("lane_id", states.lane_id[i]),
                           ("lane_lat", float(states.lateral_offset[i]))):
                rows[k].append(val)
            # advance over the step with gamma held
            x1, y1, psi1 = step_exact(ego.x, ego.y, ego.psi, gamma, v_next * dt, veh.l, veh.d)
            ego.distance += v_next * dt
            ego.x, ego.y, ego.psi, ego.v, ego.last_gamma = float(x1), float(y1), float(psi1), v_next, gamma
            xb, yb = point_to_bumper(ego.x, ego.y, ego.psi, veh.rear_to_bumper, veh.d)
            j = int(ego.lane_path.piece_index(ego.s + b_ahead))
            piece = ego.lane_path.pieces[j]
            kr, mt = self._match(bool(ego.lane_path.single_visit[j]), abs(e),
                                 path.length - (ego.s + b_ahead), v_next * dt)
            if self._driver is not None:  # hook (issue 11): the driver's write-back (no setSpeed cap)
                self._driver.write_back([ego.veh_id], [v_next], [piece.edge_id], [piece.lane_index], [float(xb)],
                                        [float(yb)], [float(math_rad_to_compass_deg(ego.psi))], kr, mt,
                                        [states.lane_id[i]])
                continue
            sim.set_speed(ego.veh_id, v_next)
            sim.move_to_xy(ego.veh_id, piece.edge_id, piece.lane_index, float(xb), float(yb),
                           float(math_rad_to_compass_deg(ego.psi)), kr, mt)
        if self.sink is not None and rows["t"]:
            self.sink({k: np.asarray(v) for k, v in rows.items()})

    def _match(self, unique, abs_e, to_end, step):
        """(keepRoute, matchThreshold [m]) of the write-back, per ego (arrays) or for one.

        unique: the piece's edge is visited once (``LanePath.single_visit``): there SUMO's
        local match (keepRoute 2) sets the route match's route index; on a second visit
        it picks the first one (measured: looped routes).
        to_end: path left ahead of the front bumper [m]; step: distance of this step [m].
        Within a step (+5 m) of the route's end SUMO's local match no longer counts the
        last edge as on the route and replaces the route (measured: "emergency stop at
        the end of lane"), so the route match places the ego there."""
        if self.options.write_back == "route":
            free = np.zeros(np.shape(abs_e), dtype=bool)
        else:
            free = (np.asarray(unique) & (np.asarray(abs_e) < FREE_MATCH_MAX_E)
                    & (np.asarray(to_end) > 2.0 * np.asarray(step) + 5.0))
        kr = np.where(free, _FREE_KR, _ROUTE_KR)
        mt = np.where(free, _FREE_MT, _ROUTE_MT)
        if kr.ndim == 0:
            return int(kr), float(mt)
        return kr, mt

    # -- the vectorised step ----------------------------------------------------
    def _sync_out(self) -> None:
        """Write the batch arrays back into the _Ego objects and drop the batch."""
        if self._vec is not None:
            self._vec.write_back()
            self._vec = None

    def _batch(self) -> _Batch:
        if self._vec is None:
            egos = list(self.egos.values())
            lps: dict[int, LanePath] = {}
            for e in egos:
                lps.setdefault(id(e.lane_path), e.lane_path)
            ps = self._ps
            if (ps is None or any(k not in self._ps_index for k in lps)
                    or len(self._ps_index) > 2 * len(lps) + 8):
                ps = PathSet([lp.path for lp in lps.values()])
                self._ps = ps
                self._ps_lps = list(lps.values())
                self._ps_index = {k: i for i, k in enumerate(lps)}
            self._vec = _Batch(egos, ps, self._ps_lps, self._ps_index)
        return self._vec

    def _control_batch(self) -> None:
        """:meth:`_control` for all egos at once: one projection, one controller call per
        (controller, vehicle) group, one step_exact, one batched write-back."""
        sim, dt, t, o = self.sim, self.dt, self.sim.time, self.options
        self._t_last = t
        b = self._batch()
        n = len(b.ids)
        states = sim.ego_states(b.ids)
        ps = b.ps
        small = 2.0 * b.e_abs + np.abs(b.v) * dt + 1.0
        s, e, _px, _py, ppsi, kap, _dk, g = ps.project(b.pid, b.x, b.y, b.s, small=small, hint=b.g)
        L = ps.length[b.pid]
        arr = (s + b.b_ahead >= L - 0.05) | (s >= L - 1e-6)
        if self._driver is not None:  # hook (issue 11): arrive before a move past the route's end
            arr |= s + b.b_ahead + b.v * dt >= L - 0.05
        any_arr = bool(arr.any())
        arrived: list[_Ego] = []
        if o.longitudinal == "constant":
            v_pre = np.full(n, float(o.speed))
            for i in np.flatnonzero(arr):
                sim.remove(b.ids[i], "arrived")
                arrived.append(b.egos[i])
        else:
            v_pre = np.empty(n)
            v0, acc, dec, vmax = b.v.tolist(), b.accel.tolist(), b.decel.tolist(), b.max_speed.tolist()
            arr_l = arr.tolist()
            for i, vid in enumerate(b.ids):
                if arr_l[i]:
                    sim.remove(vid, "arrived")
                    arrived.append(b.egos[i])
                    v_pre[i] = 0.0
                elif self._driver is not None:  # hook (issue 11): SUMO's own driver
                    v_pre[i] = self._driver.speed(vid, v0[i], states.lane_id[i], float(states.lane_pos[i]))
                else:
                    v_pre[i] = self._sumo_speed(vid, v0[i], acc[i], dec[i], vmax[i])
        # speed envelope, exactly np.interp(s, path.s, envelope) on the segment g
        ei = g + b.env_shift
        env = b.env
        v_env = (env[ei + 1] - env[ei]) / ps.h[g] * (s - ps.s[g]) + env[ei]
        if self._driver is not None:  # hook (issue 11): envelope brakes at most at decel (combine_speed)
            v_next = np.minimum(v_pre, np.maximum(v_env, b.v - b.decel * dt))
        else:
            v_next = np.minimum(v_pre, v_env)
        theta = wrap_angle(b.psi - ppsi)
        v_obs = np.maximum(v_next, 0.1)
        if len(b.groups) == 1 and isinstance(b.groups[0][3], slice):
            ctrl, veh, path, _ = b.groups[0]
            st = ctrl.steer(Observation(b.x, b.y, b.psi, v_obs, s, e, theta, kap, path), veh)
            gamma, gff, gfb, th0 = st.gamma, st.gamma_ff, st.gamma_fb, st.theta0
        else:
            gamma, gff, gfb, th0 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
            for ctrl, veh, path, sel in b.groups:
                st = ctrl.steer(Observation(b.x[sel], b.y[sel], b.psi[sel], v_obs[sel], s[sel], e[sel],
                                            theta[sel], kap[sel], path), veh)
                gamma[sel], gff[sel], gfb[sel], th0[sel] = st.gamma, st.gamma_ff, st.gamma_fb, st.theta0
        keep = ~arr if any_arr else None
        # statistics at time t (state before the step)
        sts = b.stats
        ae = np.abs(e)
        n1 = sts["n"] + 1
        new = {
            "n": n1,
            "sum_e2": sts["sum_e2"] + e * e,
            "max_e": np.maximum(sts["max_e"], ae),
            "max_dtheta": np.maximum(sts["max_dtheta"], np.abs(wrap_angle(theta - th0))),
            "max_alat": np.maximum(sts["max_alat"], np.abs(b.v**2 * np.tan(b.last_gamma) / b.l)),
            "max_gamma_rate": np.where(n1 > 1, np.maximum(sts["max_gamma_rate"],
                                                          np.abs(gamma - b.last_gamma) / dt),
                                       sts["max_gamma_rate"]),
            "max_decel": np.where(n1 > 1, np.maximum(sts["max_decel"], (b.v - v_next) / dt), sts["max_decel"]),
        }
        if self.sink is not None and (keep is None or keep.any()):
            lane_id = np.asarray(states.lane_id)
            cols = (("t", np.full(n, t)), ("veh_id", b.ids_arr), ("x", b.x), ("y", b.y), ("psi", b.psi),
                    ("s", s), ("e", e), ("theta", theta), ("theta0", th0), ("kappa", kap), ("gamma", gamma),
                    ("gamma_ff", gff), ("gamma_fb", gfb), ("v", b.v), ("lane_id", lane_id),
                    ("lane_lat", states.lateral_offset))
            if keep is None:
                self.sink(dict(cols))
            else:
                self.sink({k: v[keep] for k, v in cols})
        # advance over the step with gamma held
        dist = v_next * dt
        x1, y1, psi1 = step_exact(b.x, b.y, b.psi, gamma, dist, b.l, b.d)
        xb, yb = point_to_bumper(x1, y1, psi1, b.rtb, b.d)
        ang = math_rad_to_compass_deg(psi1)
        pj = b.piece_index(s + b.b_ahead)
        kr, mt = self._match(b.piece_unique[pj], ae, L - (s + b.b_ahead), dist)
        # hook (issue 11): with SUMO's driver, its own write-back (setPreviousSpeed, lane switches exact)
        write = (sim.set_speed_move_xy if self._driver is None else
                 lambda *a, lanes_now: self._driver.write_back(*a, lanes_now))
        extra = {} if self._driver is None else {"lanes_now": states.lane_id}
        if keep is None:
            write(b.ids, v_next, [b.piece_edge[j] for j in pj.tolist()],
                  [b.piece_lane[j] for j in pj.tolist()], xb, yb, ang, kr, mt, **extra)
            b.x, b.y, b.psi, b.v, b.last_gamma = x1, y1, psi1, v_next, gamma
            b.distance = b.distance + dist
            b.stats = new
        else:
            ik = np.flatnonzero(keep)
            pjk = pj[ik].tolist()
            if extra:
                extra = {"lanes_now": [states.lane_id[i] for i in ik]}
            write([b.ids[i] for i in ik], v_next[ik], [b.piece_edge[j] for j in pjk],
                  [b.piece_lane[j] for j in pjk], xb[ik], yb[ik], ang[ik], kr[ik], mt[ik], **extra)
            b.x, b.y, b.psi = np.where(keep, x1, b.x), np.where(keep, y1, b.y), np.where(keep, psi1, b.psi)
            b.v, b.last_gamma = np.where(keep, v_next, b.v), np.where(keep, gamma, b.last_gamma)
            b.distance = np.where(keep, b.distance + dist, b.distance)
            b.stats = {k: np.where(keep, new[k], sts[k]) for k in _STAT_KEYS}
        b.s, b.g, b.e_abs = s, g, ae
        for ego in arrived:
            self._finish(ego, "arrived", True)

    # -- the run -----------------------------------------------------------------
    def run(self, stop_when_egos_done: bool = False) -> RunResult:
        """Step until ``options.end`` or until SUMO expects no more vehicles; with
        ``stop_when_egos_done`` also once every ego that came has finished and every
        id the selector names has departed (background traffic need not drain)."""
        t0 = time.perf_counter()
        o = self.options
        bar = None
        next_report = math.inf
        if o.progress and sys.stderr.isatty():
            try:
                from tqdm import tqdm

                total = round((o.end - self.sim.time) / self.dt) if o.end is not None else None
                bar = tqdm(total=total, unit="step", file=sys.stderr, leave=False, mininterval=0.5, delay=3.0)
            except ImportError:  # pragma: no cover
                bar = None
        elif o.progress:  # a log, not a terminal: one line per progress_interval of simulated time
            next_report = self.sim.time + o.progress_interval
        try:
            while True:
                if o.end is not None and self.sim.time >= o.end - 1e-9:
                    break
                if self.sim.min_expected_number() <= 0 and not self.egos:
                    break
                if (stop_when_egos_done and self.done and not self.egos
                        and not self.unseen(self.selector.ids)):
                    break
                self.step()
                if bar is not None:
                    bar.update(1)
                elif self.sim.time >= next_report - 1e-9:
                    next_report += o.progress_interval
                    _log.info("t=%.1f s: %d ego(s) steered, %d done", self.sim.time, len(self.egos), len(self.done))
        finally:
            if bar is not None:
                bar.close()
            for ego in list(self.egos.values()):
                self._finish(ego, "simulation ended", False)
        return RunResult(self.done, self.steps, time.perf_counter() - t0, self.sim.time,
                         warnings=list(self.warnings))

    def unseen(self, ids: Iterable[str]) -> list[str]:
        """Which of ``ids`` never departed (for a clear error after the run)."""
        return [i for i in ids if i not in self._seen]
