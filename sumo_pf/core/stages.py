"""The real-ego stages (sensor, steering actuator, plant) for a changing set of egos.

A SUMO run admits and ends egos at any step, and each ego may have its own stage
parameters (``sumo_pf.steer_delay`` ... on its vType). :class:`StageSet` runs the
stages of the egos active now: egos with the same (:class:`StageConfig`, vehicle) share
one vectorised actuator and plant call; each ego's sensor has its own state and its own
noise stream (numpy ``default_rng([seed, crc32(veh_id)])``), so an ego's measurements do
not depend on which other egos are on the road. :meth:`StageSet.split` hands back every
ego's state (``take``) when the set changes, :class:`StageSet` joins them again
(``concat``): a stage's state survives other egos coming and going.

Order of a step (as :func:`~sumo_pf.core.simulate.simulate_sampled`): truth -> sensor
(:meth:`StageSet.sense`) -> controller -> actuator (:meth:`StageSet.actuate`: the mean
wheel angle over the step) -> plant (:meth:`StageSet.move`). Pure numpy; nothing here
knows SUMO.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from .actuation import ActuatorState, SteeringActuator
from .controllers import Observation
from .dynamics import PLANT_NAMES, PlantState, SingleTrackPlant, make_plant
from .model import step_exact, wrap_angle
from .params import Actuator, ParameterError, Sensor, Vehicle
from .sensing import SensorModel, SensorState

__all__ = ["StageConfig", "EgoStageState", "StageSet", "sensor_seed"]

#: ``locate(sel, x, y, s_guess) -> (s, e, psi_path, kappa)``: the projection of points of
#: the egos ``sel`` (indices into the step's arrays) on their own paths.
Locate = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                  tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class StageConfig:
    """One ego's stages: actuator, sensor (params dataclasses, SI units, radians) and
    plant ("kinematic", the paper's, or "dynamic": the linear single-track model)."""

    actuator: Actuator = Actuator()
    sensor: Sensor = Sensor()
    plant: str = "kinematic"

    def __post_init__(self) -> None:
        if self.plant not in PLANT_NAMES:
            raise ParameterError(f"unknown plant {self.plant!r}: choose one of {', '.join(PLANT_NAMES)}")

    @property
    def ideal(self) -> bool:
        """Ideal sensor and actuator, kinematic plant: the paper's ego."""
        return self.actuator.ideal and self.sensor.ideal and self.plant == "kinematic"


def sensor_seed(seed: int, veh_id: str) -> list[int]:
    """The entropy of an ego's noise stream: the configured seed and a stable hash of its id."""
    return [int(seed), zlib.crc32(veh_id.encode("utf-8"))]


@dataclass(frozen=True)
class EgoStageState:
    """One ego's stage states (n = 1 each): actuator, sensor (None: ideal), plant
    (None: kinematic) and the warm start s [m] of its measured pose's projection."""

    actuator: ActuatorState
    sensor: SensorState | None
    plant: PlantState | None
    s_meas: float


@dataclass
class _Group:
    """Egos sharing (StageConfig, Vehicle): index array into the step's arrays."""

    sel: np.ndarray
    config: StageConfig
    actuator: SteeringActuator
    astate: ActuatorState
    plant: SingleTrackPlant | None
    pstate: PlantState | None


class StageSet:
    """The stages of the active egos, in the order of the step's arrays.

    configs / vehicles / ids: per ego; states: each ego's stored :class:`EgoStageState`
    (None: a new ego, reset here with its state at x, y, psi). Egos whose config is
    ideal are passed through untouched."""

    def __init__(self, configs: Sequence[StageConfig], vehicles: Sequence[Vehicle], ids: Sequence[str],
                 states: Sequence[EgoStageState | None], x: np.ndarray, y: np.ndarray, psi: np.ndarray,
                 s: np.ndarray) -> None:
        n = len(configs)
        self.n = n
        self.ids = list(ids)
        self.configs = list(configs)
        self.staged = np.array([not c.ideal for c in configs], dtype=bool)
        full: list[EgoStageState | None] = []
        for i in range(n):
            st = states[i]
            if st is None and self.staged[i]:
                st = self._fresh(configs[i], vehicles[i], ids[i], x[i], y[i], psi[i], s[i])
            full.append(st)
        self._states = full
        keyed: dict[tuple[StageConfig, Vehicle], list[int]] = {}
        for i in np.flatnonzero(self.staged).tolist():
            keyed.setdefault((configs[i], vehicles[i]), []).append(i)
        self.groups: list[_Group] = []
        for (cfg, veh), idx in keyed.items():
            sts: list[EgoStageState] = []
            for i in idx:
                st_i = full[i]
                assert st_i is not None  # every staged ego has a state (reset above if new)
                sts.append(st_i)
            plant: SingleTrackPlant | None = None
            pstate: PlantState | None = None
            if cfg.plant != "kinematic":
                made = make_plant(cfg.plant, veh)
                assert isinstance(made, SingleTrackPlant)  # the only non-kinematic plant
                plant = made
                pstates: list[PlantState] = []
                for st_i in sts:
                    assert st_i.plant is not None  # reset with a plant state when its plant is dynamic
                    pstates.append(st_i.plant)
                pstate = PlantState.concat(pstates)
            self.groups.append(_Group(np.array(idx, dtype=np.intp), cfg, SteeringActuator(cfg.actuator, veh),
                                      ActuatorState.concat([st_i.actuator for st_i in sts]),
                                      plant, pstate))
        self.sensors = {i: SensorModel(configs[i].sensor) for i in np.flatnonzero(self.staged).tolist()
                        if not configs[i].sensor.ideal}
        self.dead = np.array([c.actuator.steer_delay for c in configs], dtype=float)

    @staticmethod
    def _fresh(cfg: StageConfig, veh: Vehicle, veh_id: str, x: float, y: float, psi: float,
               s: float) -> EgoStageState:
        act = SteeringActuator(cfg.actuator, veh).reset(1)
        sens = None
        if not cfg.sensor.ideal:
            sens = SensorModel(cfg.sensor).reset(1)
            sens = replace(sens, rng=np.random.default_rng(sensor_seed(cfg.sensor.seed, veh_id)))
        plant = make_plant(cfg.plant, veh).reset(1, x, y, psi) if cfg.plant != "kinematic" else None
        return EgoStageState(act, sens, plant, float(s))

    @property
    def any(self) -> bool:
        return bool(self.staged.any())

    def split(self) -> list[EgoStageState | None]:
        """Every ego's state (``take`` of its group's), in the arrays' order."""
        out = list(self._states)
        for g in self.groups:
            for k, i in enumerate(g.sel.tolist()):
                old = out[i]
                assert old is not None
                out[i] = EgoStageState(g.astate.take(np.array([k])), old.sensor,
                                       None if g.pstate is None else g.pstate.take(np.array([k])), old.s_meas)
        return out

    # -- the step ---------------------------------------------------------------------
    def sense(self, obs: Observation, t: float, dt: float, locate: Locate) -> Observation:
        """What the controller is shown: the measured Observation (true values for egos
        with an ideal sensor); for egos whose actuator has a dead time its ``ahead``
        holds the state predicted over it (:meth:`_predict`), which the
        ``offset-predicted`` law steers on (other laws ignore it). None when no ego has a dead time.

        Not done, by measurement: previewing the feedforward's curvature a further
        v * steer_tau for the lag (openpilot's lag-adjusted curvature uses the whole
        actuator delay). On top of the prediction it made the delayed loop worse: p95
        |e| 0.38 m against 0.10 m with the prediction alone on a roundabout run, and
        max |e| 0.100 m against 0.045 m on a kinematic circle entry (0.1 s + 0.1 s):
        the feedforward then leads the sensor-offset law's own theta0 transient.
        """
        seen = self._measure(obs, t, dt, locate)
        if not np.any(self.dead > 0.0):
            return seen
        return replace(seen, ahead=self._predict(obs, seen, self._known(obs, seen), t, dt, locate))

    def _known(self, obs: Observation, seen: Observation) -> Observation:
        """The ego's pose as the controller knows it and its true projection: the
        measured pose (pose sensor) or the true one (lane sensor, whose look-ahead and
        prediction start where the ego is)."""
        pose = np.array([c.sensor.mode == "pose" for c in self.configs], dtype=bool)
        if not pose.any():
            return obs
        pick = {k: np.where(pose, getattr(seen, k), getattr(obs, k))
                for k in ("x", "y", "psi", "v", "s", "e", "theta", "kappa")}
        return Observation(pick["x"], pick["y"], pick["psi"], pick["v"], pick["s"], pick["e"],
                           pick["theta"], pick["kappa"], obs.path)

    def _predict(self, obs: Observation, seen: Observation, known: Observation, t: float, dt: float,
                 locate: Locate) -> Observation:
        """Smith-predictor-like: the state when a command given now reaches the wheels.

        For egos whose actuator has a dead time T, the known pose is moved over [t, t + T]
        by the kinematic model (exact arcs) with the wheel angles the actuator will apply
        then: those follow from the commands already given (a copy of the actuator
        stepped over T; they do not depend on commands given from now on). The predicted
        pose is projected on the path; the controller sees its e, theta, kappa (a lane
        sensor's measurement error, seen - true, is kept). With the kinematic plant and
        no sensor error the delayed loop then steers, at every time, as the undelayed
        loop does. Returns the predicted Observation shown to the controller."""
        groups = [g for g in self.groups if g.config.actuator.steer_delay > 0.0]
        if not groups:
            return seen
        out = {k: np.array(getattr(seen, k), dtype=float, copy=True)
               for k in ("x", "y", "psi", "s", "e", "theta", "kappa")}
        for g in groups:
            sel = g.sel
            veh = g.actuator.vehicle
            T = g.config.actuator.steer_delay
            x, y, psi = known.x[sel], known.y[sel], known.psi[sel]
            v = obs.v[sel]
            ast, tk, left = g.astate, t, T
            dummy = np.zeros(sel.size)  # acts after t + T: does not change the prediction
            while left > 1e-12 * max(T, 1.0):
                h = min(dt, left)
                gam, ast = g.actuator.step(ast, dummy, tk, h)
                x, y, psi = (np.asarray(a, float) for a in step_exact(x, y, psi, gam, v * h, veh.l, veh.d))
                tk, left = tk + h, left - h
            ps, pe, ppsi, pk = locate(sel, x, y, known.s[sel] + v * T)
            th = wrap_angle(psi - ppsi)
            err_e = seen.e[sel] - known.e[sel]  # the sensor's error (0: pose sensor, ideal lane)
            err_th = wrap_angle(seen.theta[sel] - known.theta[sel])
            out["x"][sel], out["y"][sel], out["psi"][sel], out["s"][sel] = x, y, psi, ps
            out["e"][sel], out["theta"][sel], out["kappa"][sel] = pe + err_e, wrap_angle(th + err_th), pk
        return Observation(out["x"], out["y"], out["psi"], seen.v, out["s"], out["e"], out["theta"],
                           out["kappa"], seen.path)

    def _measure(self, obs: Observation, t: float, dt: float, locate: Locate) -> Observation:
        """The measured Observation (true values for egos with an ideal sensor)."""
        if not self.sensors:
            return obs
        x, y, psi = obs.x.copy(), obs.y.copy(), obs.psi.copy()
        s, e, th, kap = obs.s.copy(), obs.e.copy(), obs.theta.copy(), obs.kappa.copy()
        pose: list[int] = []
        for i, model in self.sensors.items():
            st = self._states[i]
            assert st is not None and st.sensor is not None
            if model.params.mode == "lane":
                m, sst = model.step(st.sensor, np.array([[obs.e[i], obs.theta[i], obs.kappa[i]]]), t, dt)
                e[i], th[i], kap[i] = m[0]
            else:
                m, sst = model.step(st.sensor, np.array([[obs.x[i], obs.y[i], obs.psi[i]]]), t, dt)
                x[i], y[i], psi[i] = m[0]
                pose.append(i)
            self._states[i] = replace(st, sensor=sst)
        if pose:
            sel = np.array(pose, dtype=np.intp)
            guess = np.array([self._states[i].s_meas for i in pose])  # type: ignore[union-attr]
            ps, pe, ppsi, pk = locate(sel, x[sel], y[sel], guess)
            s[sel], e[sel], th[sel], kap[sel] = ps, pe, wrap_angle(psi[sel] - ppsi), pk
            for k, i in enumerate(pose):
                st_p = self._states[i]
                assert st_p is not None
                self._states[i] = replace(st_p, s_meas=float(ps[k]))
        return Observation(x, y, psi, obs.v, s, e, th, kap, obs.path)

    def actuate(self, command: np.ndarray, t: float, dt: float) -> np.ndarray:
        """The mean road-wheel angle over the step [rad] for the commands [rad]."""
        if not self.groups:
            return command
        gamma = np.array(command, dtype=float, copy=True)
        for g in self.groups:
            gamma[g.sel], g.astate = g.actuator.step(g.astate, command[g.sel], t, dt)
        return gamma

    def move(self, x: np.ndarray, y: np.ndarray, psi: np.ndarray, gamma: np.ndarray, v: np.ndarray,
             distance: np.ndarray, t: float, dt: float, l: np.ndarray, d: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A after the step (speed v [m/s], rear axle travelling ``distance`` [m]): the
        kinematic exact arc, or the group's dynamic plant."""
        x1, y1, psi1 = (np.asarray(a, float) for a in step_exact(x, y, psi, gamma, distance, l, d))
        for g in self.groups:
            if g.plant is None:
                continue
            sel = g.sel
            assert g.pstate is not None
            cur = replace(g.pstate, x=x[sel].copy(), y=y[sel].copy(), psi=psi[sel].copy())
            new, _ = g.plant.step(cur, gamma[sel], t, dt, v[sel])
            g.pstate = new
            x1[sel], y1[sel], psi1[sel] = new.x, new.y, new.psi
        return x1, y1, psi1


def describe(cfg: StageConfig) -> dict[str, object]:
    """The stage parameters as JSON values (inf as None), for log metadata."""
    import dataclasses

    def js(obj: object) -> dict[str, object]:
        return {k: (None if isinstance(v, float) and math.isinf(v) else v)
                for k, v in dataclasses.asdict(obj).items()}  # type: ignore[call-overload]

    return {"actuator": js(cfg.actuator), "sensor": js(cfg.sensor), "plant": cfg.plant,
            "sensor_noise_stream": "numpy default_rng([seed, crc32(veh_id)]) per ego"}
