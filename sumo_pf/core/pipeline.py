"""The lateral ego step as pure array functions: observe -> sensor -> controller -> actuator -> plant.

Every function works on arrays over vehicles; nothing here knows SUMO. The SUMO loop
(:mod:`sumo_pf.sumo.loop`) and users with their own loops call the same functions:

* :func:`observe` -- the controller's :class:`~sumo_pf.core.controllers.Observation` of
  sensor points A on one :class:`~sumo_pf.core.path.Path` (for your own loop);
* :func:`project` -- the warm-started foot points D of many egos, each on its own path of
  a :class:`~sumo_pf.core.pathset.PathSet` (one projection per step for all egos);
* :func:`observation` -- the Observation from a foot point;
* :func:`steer` -- one vectorised controller call per :class:`ControllerGroup`;
* :func:`advance` -- the kinematic bicycle over one step with gamma held (exact arc);
* :class:`LateralPipeline` -- the chain with its two plug-in places: a *sensor* stage
  (true Observation -> measured Observation) and an *actuator* stage (commanded gamma ->
  applied gamma [rad]). A stage is any object with ``reset(n) -> state`` and
  ``step(state, input, t, dt) -> (output, state)`` (:class:`Stage`); None = ideal.

Signs are the paper's: e > 0 when A is left of the path, theta = psi - psi_D in [-pi, pi).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, Sequence

import numpy as np
import numpy.typing as npt

from .controllers import Controller, Observation, Steering
from .model import step_exact, wrap_angle
from .params import Vehicle

if TYPE_CHECKING:
    from .path import Path
    from .pathset import PathSet
    from .stages import Locate, StageSet

__all__ = ["Stage", "Foot", "ControllerGroup", "PipelineState", "StepOutput", "LateralPipeline",
           "observe", "project", "observation", "steer", "advance", "V_OBS_MIN"]

FloatArray = npt.NDArray[np.float64]

#: Smallest speed [m/s] a controller is shown (its saturation divides by v^2).
V_OBS_MIN = 0.1


class Stage(Protocol):
    """A sensor or actuator model: state per vehicle, one vectorised call per step."""

    def reset(self, n: int) -> Any:
        """State for ``n`` vehicles (e.g. arrays of delay lines, filter states)."""
        ...

    def step(self, state: Any, value: Any, t: float, dt: float) -> tuple[Any, Any]:
        """(output, new state) for the input ``value`` at time t [s] over the step dt [s]."""
        ...


@dataclass(frozen=True)
class Foot:
    """Foot points D of sensor points A (arrays): s [m], e [m] (> 0: A left of the path),
    psi_path [rad] and kappa [1/m] at D, g: global segment index in the PathSet, x, y: D [m]."""

    s: FloatArray
    e: FloatArray
    psi_path: FloatArray
    kappa: FloatArray
    g: npt.NDArray[np.intp]
    x: FloatArray
    y: FloatArray


@dataclass(frozen=True)
class ControllerGroup:
    """Egos steered by one controller call: same controller and vehicle (and path, for a
    controller that looks ahead on it); ``sel`` picks them from the step's arrays."""

    controller: Controller
    vehicle: Vehicle
    path: "Path | None"
    sel: slice | npt.NDArray[np.intp]


def observe(path: "Path", x: npt.ArrayLike, y: npt.ArrayLike, psi: npt.ArrayLike, v: npt.ArrayLike,
            s_guess: npt.ArrayLike | None = None) -> Observation:
    """The Observation a controller needs, for sensor points A = (x, y) [m] with heading
    psi [rad] and rear-axle speed v [m/s] on ``path`` (arrays or scalars, broadcast).

    s_guess [m]: last foot point(s), for a warm-started projection (None: global search).
    Use it in your own loop: ``controller.steer(observe(path, x, y, psi, v, s), vehicle)``.
    """
    xa, ya, pa, va = (np.atleast_1d(np.asarray(a, dtype=float)) for a in np.broadcast_arrays(x, y, psi, v))
    proj = path.project(xa, ya, s_guess=None if s_guess is None else np.atleast_1d(np.asarray(s_guess, float)))
    theta = wrap_angle(pa - proj.psi)
    return Observation(x=xa, y=ya, psi=pa, v=np.maximum(va, V_OBS_MIN), s=proj.s, e=proj.e, theta=theta,
                       kappa=proj.kappa, path=path)


def project(ps: "PathSet", pid: npt.NDArray[np.intp], x: FloatArray, y: FloatArray, s_guess: FloatArray,
            advance: FloatArray | float, hint: npt.NDArray[np.intp] | None, floats: bool | None = None) -> Foot:
    """One warm-started projection of every ego's A on its own path ``pid`` of ``ps``:
    the closest point within ``ps.window`` of s_guess (the last foot points), tracked
    incrementally from s_guess + advance (:mod:`sumo_pf.core.projection`).

    advance [m]: how far the foot point is expected to have moved since s_guess (e.g. the
    distance driven in the last step; any value gives the same foot points, a good one
    fewer Newton steps); hint: last step's segment indices; floats: the tracker on Python
    floats or numpy (the step loop's choice; None: by the number of egos)."""
    start = np.asarray(s_guess, dtype=float) + advance
    s, e, px, py, ppsi, kap, _dk, g = ps.project(pid, x, y, s_guess, hint=hint, start=start, floats=floats)
    return Foot(s, e, ppsi, kap, g, px, py)


def observation(x: FloatArray, y: FloatArray, psi: FloatArray, v: FloatArray, foot: Foot,
                path: "Path | None" = None) -> Observation:
    """The true Observation of A = (x, y, psi) at speed v [m/s] with foot point ``foot``."""
    return Observation(x, y, psi, np.maximum(v, V_OBS_MIN), foot.s, foot.e, wrap_angle(psi - foot.psi_path),
                       foot.kappa, path)


def _take(obs: Observation, sel: slice | npt.NDArray[np.intp], path: "Path | None") -> Observation:
    return Observation(obs.x[sel], obs.y[sel], obs.psi[sel], obs.v[sel], obs.s[sel], obs.e[sel],
                       obs.theta[sel], obs.kappa[sel], path,
                       None if obs.ahead is None else _take(obs.ahead, sel, path))


def steer(groups: Sequence[ControllerGroup], obs: Observation) -> Steering:
    """The controllers' Steering for every ego: one ``steer`` call per group."""
    if len(groups) == 1 and isinstance(groups[0].sel, slice):
        g0 = groups[0]
        return g0.controller.steer(_take(obs, g0.sel, g0.path) if g0.path is not obs.path else obs, g0.vehicle)
    n = len(obs.x)
    gamma, gff, gfb, th0 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for grp in groups:
        st = grp.controller.steer(_take(obs, grp.sel, grp.path), grp.vehicle)
        gamma[grp.sel], gff[grp.sel], gfb[grp.sel], th0[grp.sel] = st.gamma, st.gamma_ff, st.gamma_fb, st.theta0
    return Steering(gamma, gff, gfb, th0)


def advance(x: FloatArray, y: FloatArray, psi: FloatArray, gamma: FloatArray, distance: FloatArray,
            l: FloatArray | float, d: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The plant: A after the rear axle travelled ``distance`` [m] with gamma [rad] held."""
    x1, y1, psi1 = step_exact(x, y, psi, gamma, distance, l, d)  # type: ignore[arg-type]
    return np.asarray(x1, float), np.asarray(y1, float), np.asarray(psi1, float)


@dataclass
class PipelineState:
    """The stages' states for the current set of egos (reset when it changes)."""

    sensor: Any = None
    actuator: Any = None


@dataclass(frozen=True)
class StepOutput:
    """One lateral step: the true observation, the controller's Steering (commanded), the
    applied gamma [rad] and A after the step (x1, y1, psi1); seen: what the controller
    was shown (the measured Observation; ``obs`` when the sensors are ideal)."""

    obs: Observation
    steering: Steering
    gamma: FloatArray
    x1: FloatArray
    y1: FloatArray
    psi1: FloatArray
    seen: Observation | None = None


@dataclass(frozen=True)
class LateralPipeline:
    """observe -> sensor -> controller -> actuator -> plant for arrays of egos.

    sensor: Stage mapping the true Observation to the measured one (None: ideal);
    actuator: Stage mapping commanded gamma [rad] to applied gamma (None: ideal)."""

    sensor: Stage | None = field(default=None)
    actuator: Stage | None = field(default=None)

    def reset(self, n: int) -> PipelineState:
        return PipelineState(None if self.sensor is None else self.sensor.reset(n),
                             None if self.actuator is None else self.actuator.reset(n))

    def step(self, state: PipelineState, groups: Sequence[ControllerGroup], x: FloatArray, y: FloatArray,
             psi: FloatArray, v: FloatArray, foot: Foot, distance: FloatArray, l: FloatArray, d: FloatArray,
             t: float, dt: float, stages: "StageSet | None" = None, locate: "Locate | None" = None
             ) -> StepOutput:
        """One step at time t [s]: v [m/s] is the speed over the step, distance [m] what
        the rear axle travels in it; l, d [m] per ego. Updates ``state`` in place.

        stages: the egos' sensor/actuator/plant models (:class:`~sumo_pf.core.stages.StageSet`,
        per-ego parameters and states), run before this pipeline's own sensor and after its
        own actuator; locate: the projection a pose sensor's measurement needs."""
        obs = observation(x, y, psi, v, foot)
        seen = obs
        if stages is not None:
            if locate is None:
                raise ValueError("LateralPipeline.step: stages need locate (pose sensors are projected)")
            seen = stages.sense(obs, t, dt, locate)
        if self.sensor is not None:
            seen, state.sensor = self.sensor.step(state.sensor, seen, t, dt)
        st = steer(groups, seen)
        gamma = st.gamma
        if self.actuator is not None:
            gamma, state.actuator = self.actuator.step(state.actuator, st.gamma, t, dt)
        if stages is not None:
            gamma = stages.actuate(gamma, t, dt)
            x1, y1, psi1 = stages.move(x, y, psi, gamma, v, distance, t, dt, l, d)
        else:
            x1, y1, psi1 = advance(x, y, psi, gamma, distance, l, d)
        return StepOutput(obs, st, gamma, x1, y1, psi1, seen)
