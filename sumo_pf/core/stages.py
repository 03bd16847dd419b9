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

__all__ = ["StageConfig", "EgoStageState", "StageSet", "sensor_seed", "preview_time"]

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
        self.preview = np.array([preview_time(c) for c in configs], dtype=float)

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
        with an ideal sensor); for egos with actuator dead time or lag its ``ahead``
        holds the state predicted over the dead time (:meth:`_predict`) with
        ``kappa_ff`` previewed over the lag (:meth:`_preview`), which the offset
        controller steers on (other laws ignore it). None when no ego has a delay."""
        seen = self._measure(obs, t, dt, locate)
        if not np.any(self.dead > 0.0) and not np.any(self.preview > 0.0):
            return seen
        shown, known = self._predict(obs, seen, self._known(obs, seen), t, dt, locate)
        return replace(seen, ahead=self._preview(shown, known, locate))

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
                 locate: Locate) -> tuple[Observation, Observation]:
        """Smith-predictor-like: the state when a command given now reaches the wheels.

        For egos whose actuator has a dead time T, the known pose is moved over [t, t + T]
        by the kinematic model (exact arcs) with the wheel angles the actuator will apply
        then: those follow from the commands already given (a copy of the actuator
        stepped over T; they do not depend on commands given from now on). The predicted
        pose is projected on the path; the controller sees its e, theta, kappa (a lane
        sensor's measurement error, seen - true, is kept). With the kinematic plant and
        no sensor error the delayed loop then steers, at every time, as the undelayed
        loop does. Returns (the Observation shown, the predicted known Observation)."""
        groups = [g for g in self.groups if g.config.actuator.steer_delay > 0.0]
        if not groups:
            return seen, known
        out = {k: np.array(getattr(seen, k), dtype=float, copy=True)
               for k in ("x", "y", "psi", "s", "e", "theta", "kappa")}
        kn = {k: np.array(getattr(known, k), dtype=float, copy=True)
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
            kn["x"][sel], kn["y"][sel], kn["psi"][sel] = x, y, psi
            kn["s"][sel], kn["e"][sel], kn["theta"][sel], kn["kappa"][sel] = ps, pe, th, pk
            out["x"][sel], out["y"][sel], out["psi"][sel], out["s"][sel] = x, y, psi, ps
            out["e"][sel], out["theta"][sel], out["kappa"][sel] = pe + err_e, wrap_angle(th + err_th), pk
        shown = Observation(out["x"], out["y"], out["psi"], seen.v, out["s"], out["e"], out["theta"],
                            out["kappa"], seen.path, seen.kappa_ff)
        return shown, Observation(kn["x"], kn["y"], kn["psi"], known.v, kn["s"], kn["e"], kn["theta"],
                                  kn["kappa"], known.path)

    def _preview(self, seen: Observation, known: Observation, locate: Locate) -> Observation:
        """``seen`` with kappa_ff: the path curvature v * preview_time ahead of the
        (predicted) known foot point D: it follows the osculating circle at D by that
        arc [m] and is projected on the ego's path (exact on circles and straights)."""
        sel = np.flatnonzero(self.preview > 0.0)
        if sel.size == 0:
            return seen
        arc = known.v[sel] * self.preview[sel]
        psi_d = known.psi[sel] - known.theta[sel]
        e = known.e[sel]
        xd = known.x[sel] + e * np.sin(psi_d)
        yd = known.y[sel] - e * np.cos(psi_d)
        a = known.kappa[sel] * arc  # the turn over the arc; the chord written without cancellation
        along = arc * np.sinc(a / np.pi)
        across = arc * 0.5 * a * np.sinc(a / (2.0 * np.pi)) ** 2
        px = xd + along * np.cos(psi_d) - across * np.sin(psi_d)
        py = yd + along * np.sin(psi_d) + across * np.cos(psi_d)
        _s, _e, _psi, kap = locate(sel, px, py, known.s[sel] + arc)
        kappa_ff = np.array(seen.kappa, dtype=float, copy=True)
        kappa_ff[sel] = kap
        return replace(seen, kappa_ff=kappa_ff)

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


def preview_time(cfg: StageConfig) -> float:
    """How far [s] the feedforward's curvature is previewed beyond the predicted state.

    The state is predicted over the actuator's dead time (:meth:`StageSet.sense`); what
    is left is the lag (a first-order lag tau delays a slow signal by tau: the
    low-frequency phase of 1/(tau s + 1) is that of exp(-tau s)), as openpilot's
    ``get_lag_adjusted_curvature`` previews the desired curvature over the actuator
    delay, plus the sensor's latency when the known position comes from the (late)
    pose sensor. With the dead time the feedforward is thus evaluated at s + v (T + tau).
    0 for an ideal actuator (and a pose sensor without latency): the paper's law."""
    t = cfg.actuator.steer_tau
    if cfg.sensor.mode == "pose":
        t += cfg.sensor.delay
    return float(t)


def describe(cfg: StageConfig) -> dict[str, object]:
    """The stage parameters as JSON values (inf as None), for log metadata."""
    import dataclasses

    def js(obj: object) -> dict[str, object]:
        return {k: (None if isinstance(v, float) and math.isinf(v) else v)
                for k, v in dataclasses.asdict(obj).items()}  # type: ignore[call-overload]

    return {"actuator": js(cfg.actuator), "sensor": js(cfg.sensor), "plant": cfg.plant,
            "sensor_noise_stream": "numpy default_rng([seed, crc32(veh_id)]) per ego"}
