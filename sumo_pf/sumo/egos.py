"""The ego registry: which vehicles are egos, their parameters, admission and removal.

:class:`EgoSelector` chooses egos (by id, vType, or ``sumo_pf.*`` params in the route
file) and resolves each one's :class:`EgoConfig`; :class:`EgoRegistry` admits a
departed ego (its lane-true path, its start on it, its speed cap, SUMO's control handed
over), keeps the active ones and lays them out as arrays (:class:`EgoArrays`) for the
vectorised step, and removes them.
"""

from __future__ import annotations

import logging
import math
from bisect import bisect_right
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Hashable, Iterator, Mapping, Sequence, cast

import numpy as np
import numpy.typing as npt

from ..core.controllers import Controller, controller_name, make_controller
from ..core.model import wrap_angle
from ..core.params import Actuator, Gains, GainSchedule, Limits, ParameterError, Sensor, Vehicle
from ..core.path import PathError
from ..core.pathset import PathSet
from ..core.pipeline import ControllerGroup
from ..core.stability import DesignedGains, DesignStore, GainDesigner, describe_gains
from ..core.stages import EgoStageState, StageConfig
from .backend import SumoBackend, SumoConnectionLost, SumoError
from .conventions import bumper_to_point, compass_deg_to_math_rad
from .errors import EgoError, RouteError
from .longitudinal import LongitudinalPolicy, SpeedCaps, SpeedInputs
from .network import LanePath, RoadNetwork, _segments_distance
from .stats import empty_stats

__all__ = ["EgoConfig", "EgoSelector", "Ego", "EgoRegistry", "EgoArrays", "NotDriven", "PARAM_PREFIX",
           "PARAM_KEYS", "STAGE_KEYS", "GAIN_MODES", "stages_from_values"]

_log = logging.getLogger(__name__)

PARAM_PREFIX = "sumo_pf."
#: Route-file parameters ``sumo_pf.KEY`` (see :class:`EgoSelector`).
STAGE_KEYS = ("steer_delay", "steer_tau", "steer_rate_max", "sensor_delay", "sensor_rate", "sensor_bandwidth",
              "sensor_mode", "noise_e", "noise_heading", "noise_kappa", "seed", "plant")
"""Route-file / override keys of the real-ego stages, in command-line units: steer_delay,
steer_tau [s], steer_rate_max [deg/s], sensor_delay [s], sensor_rate, sensor_bandwidth [Hz],
sensor_mode (lane|pose), noise_e [m], noise_heading [deg], noise_kappa [1/m], seed, plant
(kinematic|dynamic)."""
PARAM_KEYS = ("controller", "l", "d", "front_overhang", "gamma_max", "a_lat_max", "k1", "k2", "gains") + STAGE_KEYS
GAIN_MODES = ("designed", "scheduled", "paper")
"""Values of the ``gains`` key (``sumo_pf.gains``, ``--gains``, a study key): designed for the
ego (:class:`~sumo_pf.core.stability.DesignedGains`), scheduled on its speed, or the
paper's Table I. Explicit k1 / k2 always win (the other one from Table I when only one is
given)."""

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class EgoConfig:
    """Everything one ego is driven with; ``controller``: a name (built-in or registered by
    an entry point) or any :class:`~sumo_pf.core.controllers.Controller` object; ``gains``:
    fixed, a speed schedule, or a :class:`~sumo_pf.core.stability.DesignedGains` request
    (designed for the ego when it is admitted)."""

    vehicle: Vehicle = Vehicle()
    controller: "str | Controller" = "offset"
    gains: "Gains | GainSchedule | DesignedGains" = Gains()
    limits: Limits = Limits()
    stages: StageConfig = StageConfig()


def stages_from_values(vals: Mapping[str, object], base: StageConfig = StageConfig()) -> StageConfig:
    """The StageConfig of :data:`STAGE_KEYS` values (command-line units: deg/s, deg) over ``base``."""
    def num(k: str, default: float) -> float:
        return float(vals[k]) if k in vals else default  # type: ignore[arg-type]

    def opt(k: str, default: float | None) -> float | None:
        if k not in vals:
            return default
        v = vals[k]
        return None if v is None or str(v).strip().lower() in ("", "none") else float(v)  # type: ignore[arg-type]

    a, sn = base.actuator, base.sensor
    rate = a.steer_rate_max
    if "steer_rate_max" in vals:
        r = opt("steer_rate_max", None)
        rate = math.inf if r is None or math.isinf(r) else math.radians(r)
    act = Actuator(steer_delay=num("steer_delay", a.steer_delay), steer_tau=num("steer_tau", a.steer_tau),
                   steer_rate_max=rate)
    heading = math.radians(num("noise_heading", 0.0)) if "noise_heading" in vals else sn.noise_heading
    sens = Sensor(mode=str(vals.get("sensor_mode", sn.mode)), delay=num("sensor_delay", sn.delay),
                  rate=opt("sensor_rate", sn.rate), bandwidth=opt("sensor_bandwidth", sn.bandwidth),
                  noise_e=num("noise_e", sn.noise_e), noise_heading=heading,
                  noise_kappa=num("noise_kappa", sn.noise_kappa), bias_e=sn.bias_e,
                  bias_heading=sn.bias_heading, drift_e=sn.drift_e, drift_heading=sn.drift_heading,
                  drift_time=sn.drift_time, dropout_rate=sn.dropout_rate, dropout_length=sn.dropout_length,
                  seed=num("seed", sn.seed))  # type: ignore[arg-type]
    return StageConfig(act, sens, str(vals.get("plant", base.plant)))


def _design_traits(controller: "str | Controller", limits: Limits) -> tuple[bool, bool]:
    """(has gains, predicts) of a controller, read from the controller itself so that an
    installed or user-made law is treated like a built-in one: a law has the gains k1, k2
    when it carries a ``gains`` attribute (pure pursuit and Stanley do not: nothing to
    design), and predicts the state over the actuator's dead time (a Smith predictor on
    the kinematic model, so its gains are designed for the loop without that dead time)
    when its ``predicted`` attribute is true."""
    ctrl = make_controller(controller, Gains(), limits)
    return hasattr(ctrl, "gains"), bool(getattr(ctrl, "predicted", False))


def _gains_of(vals: Mapping[str, object], base: "Gains | GainSchedule | DesignedGains"
              ) -> "Gains | GainSchedule | DesignedGains":
    """The gains of an ego's values: explicit k1/k2 (the other from Table I, or from fixed
    base gains), else the ``gains`` mode (designed | scheduled | paper), else ``base``."""
    if "k1" in vals or "k2" in vals:
        fixed = base if isinstance(base, Gains) else Gains()
        return Gains(float(vals.get("k1", fixed.k1)), float(vals.get("k2", fixed.k2)))  # type: ignore[arg-type]
    mode = vals.get("gains")
    if mode is None:
        return base
    m = str(mode).strip().lower()
    if m not in GAIN_MODES:
        raise ParameterError(f"gains must be one of {', '.join(GAIN_MODES)}, got {mode!r}")
    return Gains() if m == "paper" else DesignedGains(scheduled=(m == "scheduled"))


@dataclass(frozen=True)
class EgoSelector:
    """Which vehicles are egos: by id, by vType, or by a ``sumo_pf.controller`` param on
    the vehicle or its vType in the route file.

    Parameters come from ``<param key="sumo_pf.KEY" value=.../>`` on the vType, then the
    vehicle (more specific wins), then ``overrides`` (the command line wins, so sweeps
    can override a route file). KEY: controller, l, d, front_overhang [m],
    gamma_max [deg], a_lat_max [m/s^2], k1, k2, and the stages' :data:`STAGE_KEYS`
    (steer_delay [s], steer_rate_max [deg/s], noise_heading [deg], plant, ...).
    """

    ids: frozenset[str] = frozenset()
    types: frozenset[str] = frozenset()
    use_params: bool = True
    base: EgoConfig = EgoConfig()
    overrides: Mapping[str, "float | str | Controller"] = field(default_factory=dict)

    def is_ego(self, sim: SumoBackend, veh_id: str, type_id: str) -> bool:
        if veh_id in self.ids or type_id in self.types:
            return True
        if not self.use_params:
            return False
        key = PARAM_PREFIX + "controller"
        return bool(sim.get_param(veh_id, key) or sim.get_type_param(type_id, key))

    @property
    def staged(self) -> bool:
        """True when the base config or the overrides turn a sensor/actuator/plant model on
        (the log then gets :data:`sumo_pf.log.STAGE_COLUMNS`)."""
        if not self.base.stages.ideal:
            return True
        given = {k: v for k, v in self.overrides.items() if k in STAGE_KEYS}
        return bool(given) and not stages_from_values(given, self.base.stages).ideal

    def config(self, sim: SumoBackend, veh_id: str, type_id: str, length: float) -> EgoConfig:
        """The ego's configuration (raises EgoError naming the ego and the bad parameter)."""
        vals: dict[str, object] = {}
        for getter, oid in ((sim.get_type_param, type_id), (sim.get_param, veh_id)):
            for k in PARAM_KEYS:
                v = getter(oid, PARAM_PREFIX + k)
                if v:
                    vals[k] = v
        vals.update(self.overrides)
        b = self.base
        try:
            def num(k: str, default: float) -> float:
                return float(vals[k]) if k in vals else default  # type: ignore[arg-type]

            gmax = math.radians(num("gamma_max", 0.0)) if "gamma_max" in vals else b.vehicle.gamma_max
            vehicle = Vehicle(l=num("l", b.vehicle.l), d=num("d", b.vehicle.d), gamma_max=gmax,
                              front_overhang=num("front_overhang", b.vehicle.front_overhang),
                              length=max(length, 1e-3))
            ctrl = vals.get("controller", b.controller)
            cfg = EgoConfig(vehicle=vehicle, controller=ctrl if not isinstance(ctrl, str) else str(ctrl),  # type: ignore[arg-type]
                            gains=_gains_of(vals, b.gains),
                            limits=Limits(num("a_lat_max", b.limits.a_lat_max)),
                            stages=stages_from_values({k: v for k, v in vals.items() if k in STAGE_KEYS},
                                                      b.stages))
            # a name check (the gains of a DesignedGains request are designed at admission)
            make_controller(cfg.controller, cfg.gains if not isinstance(cfg.gains, DesignedGains) else Gains(),
                            cfg.limits)
        except (ValueError, TypeError, ParameterError) as exc:
            raise EgoError(f"ego {veh_id!r} (vType {type_id!r}): bad sumo_pf parameter: {exc}") from None
        return cfg


@dataclass
class Ego:
    """One admitted ego: its configuration, controller, lane path and speed envelope, its
    vehicle data from SUMO, and its state (sensor point A [m], heading [rad], foot point
    s [m], speed v [m/s], distance [m], last gamma [rad], statistics accumulators)."""

    veh_id: str
    cfg: EgoConfig
    controller: Controller
    lane_path: LanePath
    envelope: FloatArray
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
    stats: dict[str, float] = field(default_factory=empty_stats)
    speed_mode: int = 31  #: SUMO's speed mode before admission (restored when handed back)
    lane_change_mode: int = 1621  #: SUMO's lane-change mode before admission
    s0: float = 0.0  #: where A started on the path [m] (route coverage)
    #: (lane length driven [m], lane length [m]) of the route on the paths before this one
    #: (a lane change's path covers the route from its edge on: route coverage)
    cov_before: tuple[float, float] = (0.0, 0.0)
    #: arc length [m] of the route behind this path's start (a lane change's path starts on the
    #: edge of the change): the log's ``s`` is ``s + s_offset``, continuous along the route
    s_offset: float = 0.0
    stage_state: EgoStageState | None = None  #: its sensor/actuator/plant states between set changes
    gains_label: str = ""  #: which gains drive it (designed / scheduled / fixed, and their values)
    speed_factor: float | None = None  #: its vType's speed factor (lane speed limits), None: no limits
    #: steps it has stood still in a row, as SUMO counts a vehicle's waiting time (the stuck-ego
    #: watchdog of :class:`~sumo_pf.sumo.loop.StepLoop`); -1: at a planned stop (SUMO counts none there)
    wait: float = 0.0
    _env_list: tuple[Any, list[float]] | None = field(default=None, repr=False, compare=False)

    def envelope_list(self) -> list[float]:
        """:attr:`envelope` as Python floats (the float step's), converted once per envelope."""
        c = self._env_list
        if c is None or c[0] is not self.envelope:
            c = self._env_list = (self.envelope, self.envelope.tolist())
        return c[1]

    @property
    def controller_label(self) -> str:
        return controller_name(self.controller)


class NotDriven(Exception):
    """An ego that cannot be driven (its route has no drivable lane path): left to SUMO."""

    def __init__(self, veh_id: str, controller: str, reason: str) -> None:
        super().__init__(reason)
        self.veh_id, self.controller, self.reason = veh_id, controller, reason


def _group_key(ctrl: Controller) -> Hashable:
    try:
        hash(ctrl)
        return cast(Hashable, ctrl)
    except TypeError:  # a user's mutable controller: one group per object
        return ("id", id(ctrl))


#: The per-step state of :class:`EgoArrays` (A's pose, foot point, speed, distance, last
#: steering, segment hint, steps stood still): numpy arrays, or Python lists in the float step
_STATE = ("x", "y", "psi", "s", "v", "distance", "last_gamma", "g", "wait")


def _state(name: str) -> property:
    """An :class:`EgoArrays` state column: an array, made from the float step's list on first
    read after it wrote one (``np.array`` of ``tolist`` is the identity on float64 and intp)."""
    def get(self: "EgoArrays") -> Any:
        a = self._arr[name]
        if a is None:
            a = self._arr[name] = np.array(self._lst[name], dtype=np.intp if name == "g" else float)
        return a

    def put(self: "EgoArrays", value: Any) -> None:
        self._arr[name] = value
        self._lst[name] = None
        self._lt = None

    return property(get, put)


class EgoArrays:
    """The active egos as arrays, in registry order; rebuilt whenever an ego comes or goes.

    Lane paths shared by egos are stored once (a :class:`PathSet`), so are envelopes; the
    lane pieces of every path are concatenated (for the moveToXY lane hint); egos are
    grouped by (controller, vehicle) (and path, for controllers that look at it).
    The state columns (:data:`_STATE`) are arrays for the vectorised step; the float step
    reads and writes them as lists (:meth:`lists`, :meth:`set_lists`), made into arrays only
    when something reads them as such.
    """

    x = _state("x")
    y = _state("y")
    psi = _state("psi")
    s = _state("s")
    v = _state("v")
    distance = _state("distance")
    last_gamma = _state("last_gamma")
    g = _state("g")
    wait = _state("wait")
    _arr: dict[str, Any]  # the state columns as arrays (None: not made yet)
    _lst: dict[str, Any]  # the same as lists (None: not made yet)
    _lt: tuple[list[Any], ...] | None  # all of _lst, when every column is a list

    def lists(self) -> tuple[list[Any], ...]:
        """The state columns (:data:`_STATE` order) as Python lists (the float step's form)."""
        if self._lt is None:
            lst, arr = self._lst, self._arr
            for k in _STATE:
                if lst[k] is None:
                    lst[k] = arr[k].tolist()
            self._lt = tuple(lst[k] for k in _STATE)
        return self._lt

    def set_lists(self, *cols: list[Any]) -> None:
        """The float step's new state: every column (:data:`_STATE` order) as a Python list."""
        self._lt = cols
        self._lst = dict(zip(_STATE, cols))
        self._arr = dict.fromkeys(_STATE)

    def __init__(self, egos: list[Ego], pathset: PathSet, lane_paths: list[LanePath],
                 path_index: dict[int, int], floats: bool = False) -> None:
        self._arr = dict.fromkeys(_STATE)
        self._lst = dict.fromkeys(_STATE)
        self._lt = None
        self.egos = egos
        #: the step's parts run ego by ego on Python floats (few egos: the loop's choice,
        #: :data:`sumo_pf.sumo.loop.SMALL_MAX`), else on numpy arrays
        self.floats = floats
        self.ids = [e.veh_id for e in egos]
        self.ids_arr = np.asarray(self.ids)
        self.ps = pathset
        self.pid = np.array([path_index[id(e.lane_path)] for e in egos], dtype=np.intp)

        def f(get: Callable[[Ego], float]) -> FloatArray:
            return np.array([get(e) for e in egos], dtype=float)

        self.l = f(lambda e: e.cfg.vehicle.l)
        self.d = f(lambda e: e.cfg.vehicle.d)
        self.rtb = f(lambda e: e.cfg.vehicle.rear_to_bumper)
        self.b_ahead = self.rtb - self.d
        self.s_offset = f(lambda e: e.s_offset)  # the log's s: along the route (Ego.s_offset)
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
        self.wait = f(lambda e: e.wait)
        self.g = pathset.segment(self.pid, np.clip(self.s, 0.0, pathset.length[self.pid]))
        self._env: tuple[FloatArray, npt.NDArray[np.intp]] | None = None
        # lane pieces of every path, concatenated (for the moveToXY lane hint)
        pieces: list[Any] = []
        pstart = []
        starts = []
        for lp in lane_paths:
            pstart.append(len(pieces))
            pieces.extend(lp.pieces)
            starts.append(lp._starts)
        self._lane_paths = lane_paths
        self._pstart = np.array(pstart, dtype=np.intp)  # each lane path's first global piece
        self.piece_edge = [p.edge_id for p in pieces]
        self.piece_lane = [int(p.lane_index) for p in pieces]
        self.piece_unique = np.concatenate([lp.single_visit for lp in lane_paths])
        self.piece_starts = np.concatenate(starts)
        npieces = np.array([len(lp.pieces) for lp in lane_paths], dtype=np.intp)
        B = pathset._B
        self._pkey = self.piece_starts + np.repeat(np.arange(len(npieces)) * B, npieces)
        self.p_lo = np.array(pstart, dtype=np.intp)[self.pid]
        self.p_hi = self.p_lo + npieces[self.pid] - 1
        self._plists: tuple[list[Any], ...] | None = None  # the piece tables as lists (piece_index, few egos)
        groups: dict[tuple[Hashable, Vehicle, int | None], list[int]] = {}
        for i, e in enumerate(egos):
            key = (_group_key(e.controller), e.cfg.vehicle, id(e.lane_path) if e.controller.uses_path else None)
            groups.setdefault(key, []).append(i)
        self._lane_groups: list[tuple[LanePath, slice | npt.NDArray[np.intp]]] | None = None  # for lane_true
        self.groups: list[ControllerGroup] = []
        for idx in groups.values():
            sel: slice | npt.NDArray[np.intp] = (slice(None) if len(idx) == len(egos)
                                                 else np.array(idx, dtype=np.intp))
            e0 = egos[idx[0]]
            self.groups.append(ControllerGroup(e0.controller, e0.cfg.vehicle,
                                               e0.lane_path.path if e0.controller.uses_path else None, sel))

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def env(self) -> FloatArray:
        """The speed envelopes [m/s], one table per distinct array, concatenated (made on first
        use: the float step reads each ego's own)."""
        return self._envelopes()[0]

    @property
    def env_shift(self) -> npt.NDArray[np.intp]:
        """Per ego: its envelope's offset in :attr:`env` minus its path's start in the PathSet
        (envelope index = global sample index + env_shift)."""
        return self._envelopes()[1]

    def _envelopes(self) -> tuple[FloatArray, npt.NDArray[np.intp]]:
        if self._env is None:
            env_arrays: dict[int, int] = {}
            chunks = []
            off = 0
            env_start = []
            for e in self.egos:
                k = id(e.envelope)
                if k not in env_arrays:
                    env_arrays[k] = off
                    chunks.append(e.envelope)
                    off += len(e.envelope)
                env_start.append(env_arrays[k])
            self._env = (np.concatenate(chunks), np.array(env_start, dtype=np.intp) - self.ps.start[self.pid])
        return self._env

    def lane_true(self, s: FloatArray, path: bool = True) -> tuple[FloatArray, FloatArray | None]:
        """(lane_dev, path_dev) [m] of every ego: A's signed distance from the centre line of
        the lane its route means, and the path's own at D, measured on the network's lanes
        (``LanePath.lane_offset`` / ``path_offset``, the same arithmetic), one call per lane path.
        ``path`` False: path_dev (a log column only) is not computed (None)."""
        n = len(self.ids)
        if self._lane_groups is None:
            self._lane_groups = []
            for k in np.unique(self.pid):
                sel = np.flatnonzero(self.pid == k)
                self._lane_groups.append((self.egos[int(sel[0])].lane_path,
                                          slice(None) if len(sel) == n else sel))
        if len(self._lane_groups) == 1:
            lp, _ = self._lane_groups[0]
            return self._lane_true_one(lp, self.x, self.y, s, path)
        # egos on several lane paths: every ego's piece at once (one pass, not one per piece)
        g = self.piece_index(s)
        x, y, row_of = self.x, self.y, g
        if path:
            _, px, py, _, _, _ = self.ps.evaluate(self.pid, s)  # exactly each lane path's evaluate
            x, y, row_of = np.concatenate((x, px)), np.concatenate((y, py)), np.concatenate((g, g))
        pieces, row = np.unique(row_of, return_inverse=True)
        owner = np.searchsorted(self._pstart, pieces, side="right") - 1
        segs, none = [], []
        for r, (gp, k) in enumerate(zip(pieces.tolist(), owner.tolist())):
            lp = self._lane_paths[k]
            if lp.shapes:
                segs.append(lp._segments(gp - int(self._pstart[k])))
            else:  # (a path without lane shapes: no lane to measure from)
                segs.append((np.zeros((1, 2)), np.zeros((1, 2)), np.ones(1)))
                none.append(r)
        both = _segments_distance(segs, x, y, row.ravel())
        if none:
            both[np.isin(row.ravel(), none)] = np.nan
        return both[:n], (both[n:] if path else None)

    @staticmethod
    def _lane_true_one(lp: LanePath, x: FloatArray, y: FloatArray, s: FloatArray,
                       path: bool = True) -> tuple[FloatArray, FloatArray | None]:
        """lane_dev and path_dev of egos on one lane path: both at the piece of s, in one call."""
        m = len(s)
        if not lp.shapes:
            return np.full(m, np.nan), (np.full(m, np.nan) if path else None)
        pj = lp.piece_index(s)
        if not path:
            return lp.piece_offset(x, y, pj), None
        p = lp.path.evaluate(s)
        both = lp.piece_offset(np.concatenate((x, p.x)), np.concatenate((y, p.y)), np.concatenate((pj, pj)))
        return both[:m], both[m:]

    def speed_inputs(self, lane_ids: Sequence[str] = (), lane_pos: Sequence[float] | FloatArray = ()) -> SpeedInputs:
        return SpeedInputs(self.ids, self.v, self.accel, self.decel, self.max_speed, lane_ids, lane_pos)

    def piece_index(self, s: FloatArray) -> npt.NDArray[np.intp]:
        """Exactly ``LanePath.piece_index`` of each ego's lane path, as global piece indices."""
        B = self.ps._B
        if self.floats:  # a few egos: the same search on Python floats (bisect_right is
            # searchsorted side="right"; numpy's per-call cost dominates there)
            if self._plists is None:
                self._plists = (self._pkey.tolist(), self.piece_starts.tolist(), self.p_lo.tolist(),
                                self.p_hi.tolist(), self.pid.tolist())
            return np.array(self.piece_index_list(s.tolist()), dtype=np.intp)
        j = np.searchsorted(self._pkey, s + (self.pid * B), side="right") - 1
        j = np.minimum(np.maximum(j, self.p_lo), self.p_hi)
        out: npt.NDArray[np.intp] = j - ((self.piece_starts[j] > s) & (j > self.p_lo))
        return out

    def piece_index_list(self, s: list[float]) -> list[int]:
        """:meth:`piece_index` on Python floats, as a list (the few-ego step's form)."""
        B = self.ps._B
        if self._plists is None:
            self._plists = (self._pkey.tolist(), self.piece_starts.tolist(), self.p_lo.tolist(),
                            self.p_hi.tolist(), self.pid.tolist())
        pkey, pst, plo, phi, pid = self._plists
        out_l = []
        for si, p, lo, hi in zip(s, pid, plo, phi):
            j0 = bisect_right(pkey, si + p * B) - 1  # min(max(j0, lo), hi) written out
            j0 = lo if lo > j0 else j0
            j0 = hi if hi < j0 else j0
            out_l.append(j0 - 1 if pst[j0] > si and j0 > lo else j0)
        return out_l

    def store(self, stats: list[dict[str, float]]) -> None:
        """Copy the arrays into the Ego records (before the arrays are dropped)."""
        for i, e in enumerate(self.egos):
            e.x, e.y, e.psi = float(self.x[i]), float(self.y[i]), float(self.psi[i])
            e.s, e.v = float(self.s[i]), float(self.v[i])
            e.distance, e.last_gamma = float(self.distance[i]), float(self.last_gamma[i])
            e.wait = float(self.wait[i])
            e.stats = stats[i]


class EgoRegistry:
    """The egos of a run: admission (selection, parameters, lane path, start), the active
    ones in admission order, removal, and the arrays view of the active ones."""

    def __init__(self, sim: SumoBackend, network: RoadNetwork, selector: EgoSelector,
                 longitudinal: LongitudinalPolicy, caps: SpeedCaps, curve_cap: bool = True,
                 initial_e: float | None = None, initial_theta: float = 0.0,
                 warn: Callable[[str], None] | None = None) -> None:
        self.sim = sim
        self.network = network
        self.selector = selector
        self.longitudinal = longitudinal
        self.caps = caps
        self.curve_cap = curve_cap
        self.initial_e = initial_e
        self.initial_theta = initial_theta
        self._warn = warn or (lambda m: _log.warning("%s", m))
        self.active: dict[str, Ego] = {}
        self.seen: set[str] = set()
        self._arrays: EgoArrays | None = None
        self._ps: PathSet | None = None
        self._ps_index: dict[int, int] = {}
        self._ps_lps: list[LanePath] = []
        #: up to this many egos the arrays view says ``floats`` (the step loop sets it: one threshold
        #: for every part of the step)
        self.float_max = 0
        #: designs each distinct ego's gains once per run, kept on disk across runs (the user cache)
        self.designer = GainDesigner(store=DesignStore.default())

    def __contains__(self, veh_id: object) -> bool:
        return veh_id in self.active

    def __iter__(self) -> Iterator[str]:
        return iter(self.active)

    def __len__(self) -> int:
        return len(self.active)

    def unseen(self, ids: "list[str] | frozenset[str]") -> list[str]:
        """Which of ``ids`` never departed."""
        return [i for i in ids if i not in self.seen]

    # -- admission ---------------------------------------------------------------
    def admit(self, veh_id: str, before: Callable[[], None] | None = None) -> Ego | None:
        """Admit a departed vehicle if it is an ego (None if not; raises :class:`NotDriven`
        when its route cannot be driven, :class:`EgoError` on bad parameters). ``before``:
        called once the vehicle is known to be an ego, before anything else is done for it
        (the loop stores its arrays' state there: a vehicle SUMO keeps changes nothing)."""
        self.seen.add(veh_id)
        sim = self.sim
        type_id = sim.get_type(veh_id)
        if not self.selector.is_ego(sim, veh_id, type_id):
            return None
        if before is not None:
            before()
        cfg = self.selector.config(sim, veh_id, type_id, sim.get_length(veh_id))
        veh = cfg.vehicle
        route = sim.get_route(veh_id)
        ridx = max(sim.get_route_index(veh_id), 0)
        lane_index = sim.get_lane_index(veh_id)
        try:
            lp = self.network.lane_path(route[ridx:], lane_index)
        except (RouteError, PathError) as exc:
            # One undrivable route must not end the run for every other ego.
            raise NotDriven(veh_id, controller_name(cfg.controller), str(exc)) from None
        xb, yb = sim.get_position(veh_id)
        psi = float(compass_deg_to_math_rad(sim.get_angle(veh_id)))
        xa, ya = bumper_to_point(xb, yb, psi, veh.rear_to_bumper, veh.d)
        x, y = float(xa), float(ya)
        # SUMO's lane position of the bumper tells where on the first lane A is, so a
        # late or mid-edge departure is found without a global search.
        s_hint = max(sim.get_lane_position(veh_id) - (veh.rear_to_bumper - veh.d), 0.0)
        proj = lp.path.project(np.array([x]), np.array([y]), s_guess=np.array([s_hint]), window=30.0)
        s = float(proj.s[0])
        if self.initial_e is not None:
            p = lp.path.evaluate(np.array([s]))
            e0 = self.initial_e
            x = float(p.x[0] - e0 * math.sin(p.psi[0]))
            y = float(p.y[0] + e0 * math.cos(p.psi[0]))
            psi = float(wrap_angle(p.psi[0] + self.initial_theta))
        modes = sim.get_speed_mode(veh_id), sim.get_lane_change_mode(veh_id)  # restored at hand-back
        adm = self.longitudinal.admit(sim, veh_id)  # takes the vehicle over
        decel = sim.get_decel(veh_id)
        env = self.caps.envelope(lp, cfg.limits.a_lat_max if self.curve_cap else None, decel, adm.speed_factor)
        v_cap = float(np.interp(s, lp.path.s, env))
        if adm.speed_factor is not None and adm.v0 > v_cap + 0.1:
            # admitted (by SUMO) faster than the curve ahead allows: brake at no more than
            # the vType's emergencyDecel from here, never a jump of the speed
            a_em = sim.get_emergency_decel(veh_id)
            env = self.caps.admission_ramp(env, lp.path.s, s, float(adm.v0), a_em)
            self._warn(f"ego {veh_id}: admitted at {adm.v0:.1f} m/s where the curve ahead allows {v_cap:.1f} m/s: "
                       f"slowed at up to its emergencyDecel {a_em:g} m/s^2")
        bad = [sh for sh in lp.sharp if not sh.drivable_in_lane]
        if bad:  # geometry the vehicle cannot drive within its lane: one warning, the worst
            worst = max(bad, key=lambda sh: sh.max_deviation)
            more = f" ({len(bad) - 1} more such lane(s) on the route)" if len(bad) > 1 else ""
            self._warn(f"ego {veh_id}: path deviation: {worst.describe()}{more}")
        cfg, gains_label = self._resolve_gains(cfg, env, adm.max_speed, adm.v0)
        assert not isinstance(cfg.gains, DesignedGains)  # resolved just above
        ego = Ego(veh_id, cfg, make_controller(cfg.controller, cfg.gains, cfg.limits), lp, env,
                  x, y, psi, s, float(adm.v0), sim.get_accel(veh_id), decel, sim.time, max_speed=adm.max_speed,
                  speed_mode=modes[0], lane_change_mode=modes[1], s0=s, gains_label=gains_label,
                  speed_factor=adm.speed_factor)
        self.active[veh_id] = ego
        self._arrays = None  # the set changed (the caller stored the arrays' state before)
        return ego

    def _resolve_gains(self, cfg: EgoConfig, env: FloatArray, max_speed: float, v0: float) -> tuple[EgoConfig, str]:
        """The ego's config with a :class:`DesignedGains` request resolved: designed for its
        vehicle, its actuator and sensor, the run's step and its top speed (the highest of
        its route's speed envelope, capped by its vType's maxSpeed); and the gains' label."""
        req = cfg.gains
        if not isinstance(req, DesignedGains):
            return cfg, describe_gains(req, "fixed")
        has_gains, predicts = _design_traits(cfg.controller, cfg.limits)
        if not has_gains:  # its law has no k1, k2: nothing to design
            return replace(cfg, gains=Gains()), f"none ({controller_name(cfg.controller)} has no k1, k2)"
        finite = [v for v in (float(np.max(env)) if len(env) else math.inf, max_speed) if math.isfinite(v)]
        v_top = max(min(finite) if finite else 30.0, float(v0), 1.0)
        actuator = cfg.stages.actuator
        if predicts:  # its prediction removes the dead time from the loop
            actuator = replace(actuator, steer_delay=0.0)
        gains, designs = self.designer.resolve(req, cfg.vehicle, actuator, cfg.stages.sensor,
                                               float(self.sim.step_length), v_top)
        sp = designs[0].speeds
        origin = req.label if req.scheduled else f"designed for {sp[0]:.4g}-{sp[-1]:.4g} m/s:"
        return replace(cfg, gains=gains), describe_gains(gains, origin)

    def hand_back(self, ego: Ego) -> bool:
        """Give an ego whose run ended early (teleport, collision, end of control) back to
        SUMO: the speed and lane-change modes it had, ``setSpeed(-1)``, no subscription;
        False when SUMO no longer knows the vehicle. Never raises for a vehicle that left."""
        try:
            self.sim.release_ego(ego.veh_id, ego.speed_mode, ego.lane_change_mode)
        except SumoConnectionLost:
            raise
        except SumoError as exc:  # gone: nothing to hand back
            _log.debug("hand-back of %s skipped: %s", ego.veh_id, exc)
            return False
        _log.info("t=%.2f s: %s handed back to SUMO (speed mode %d, lane-change mode %d)",
                  self.sim.time, ego.veh_id, ego.speed_mode, ego.lane_change_mode)
        return True

    def replan(self, veh_id: str, lane_path: LanePath, s: float, s_cut: float = 0.0) -> Ego:
        """Give an ego a new lane path (a lane change), A at arc length s [m] on it, the new
        path starting at arc length ``s_cut`` [m] of the old one: the path's speed envelope
        is rebuilt; the arrays view is dropped (the caller stored its state before), so the
        next step's projection starts from s on the new path."""
        ego = self.active[veh_id]
        if s_cut > 0.0:  # the old path's part behind the cut counts for the route coverage
            old, veh = ego.lane_path, ego.cfg.vehicle
            lo = max(ego.s0 + veh.rear_to_bumper - veh.d - veh.length, 0.0)
            done, total = ego.cov_before
            ego.cov_before = (done + old.lane_length_covered(lo, s_cut), total + old.lane_length_covered(0.0, s_cut))
            ego.s0 = 0.0  # the body has covered the new path from its start on
            ego.s_offset += float(s_cut)
        ego.lane_path, ego.s = lane_path, float(s)
        ego.envelope = self.caps.envelope(lane_path, ego.cfg.limits.a_lat_max if self.curve_cap else None,
                                          ego.decel, ego.speed_factor)
        self._arrays = None
        return ego

    def remove(self, veh_id: str) -> Ego | None:
        """Take an ego out of the active set (its record, state stored, or None)."""
        return self.active.pop(veh_id, None)

    # -- the arrays view -----------------------------------------------------------
    def arrays(self) -> EgoArrays:
        """The active egos as arrays (built on first use after a change)."""
        if self._arrays is None:
            egos = list(self.active.values())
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
            self._arrays = EgoArrays(egos, ps, self._ps_lps, self._ps_index, len(egos) <= self.float_max)
        return self._arrays

    @property
    def has_arrays(self) -> bool:
        return self._arrays is not None

    def drop_arrays(self) -> EgoArrays | None:
        """Forget the arrays view (the caller stores its state first); returns it."""
        a, self._arrays = self._arrays, None
        return a
