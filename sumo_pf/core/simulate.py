"""Kinematic closed loop without SUMO: continuous time and sampled data.

``simulate_continuous`` integrates the path-frame equations (eq. ``EOM_gen_point``)
with the controller inside the right-hand side (an accurate reference);
``simulate_sampled`` is what a SUMO loop does: project A on the path, steer, hold
gamma over the step ``dt`` and advance with the exact arc of
:func:`~sumo_pf.core.model.step_exact`. Both return a :class:`SimulationResult`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

import numpy as np
import numpy.typing as npt

from .actuation import SteeringActuator
from .controllers import Controller, Observation, Steering
from .dynamics import KinematicPlant, SingleTrackPlant
from .model import wrap_angle
from .params import Actuator, Sensor, Vehicle
from .path import Path, Projection
from .sensing import SensorModel

__all__ = ["InitialState", "SimulationResult", "LoopDiverged", "divergence_limit",
           "simulate_continuous", "simulate_sampled", "summarize", "STAGE_FIELDS"]

_LOG_FIELDS = ("x", "y", "psi", "s", "e", "theta", "theta0", "kappa", "gamma", "gamma_ff", "gamma_fb", "v")
STAGE_FIELDS: tuple[str, ...] = ("gamma_cmd", "e_meas", "theta_meas", "kappa_meas")
"""Logged when a sensor, actuator or plant model is on: the controller's command
gamma_cmd [rad] (gamma is then the mean road-wheel angle over the step) and what the
sensor delivered, e_meas [m], theta_meas [rad], kappa_meas [1/m] (true values stay in
e, theta, kappa)."""


class LoopDiverged(RuntimeError):
    """The closed loop left the path: |e| beyond the limit, or A past the centre of
    curvature (path frame singular). t [s], e [m], veh_id, limit [m]."""

    def __init__(self, t: float, e: float, veh_id: str, limit: float, why: str) -> None:
        self.t, self.e, self.veh_id, self.limit = float(t), float(e), veh_id, float(limit)
        super().__init__(f"the loop diverged at t={t:.2f} s: {veh_id} has |e|={abs(e):.3g} m "
                         f"({why})")


def divergence_limit(e0s: npt.ArrayLike) -> float:
    """|e| [m] beyond which a run is stopped as diverged: 5x the largest initial
    deviation, at least 20 m."""
    return max(20.0, 5.0 * float(np.max(np.abs(np.asarray(e0s, dtype=float)))))


@dataclass(frozen=True)
class InitialState:
    """Start of sensor point A relative to the path: at arc length s0 [m], lateral
    deviation e0 [m] (>0 left), yaw angle error theta0 [rad]."""

    s0: float = 0.0
    e0: float = -10.0
    theta0: float = 0.0

    def pose(self, path: Path) -> tuple[float, float, float]:
        """(x_A, y_A, psi) from eq. ``xy_transf``."""
        p = path.evaluate(np.array([self.s0]))
        x = float(p.x[0] - self.e0 * np.sin(p.psi[0]))
        y = float(p.y[0] + self.e0 * np.cos(p.psi[0]))
        return x, y, float(wrap_angle(p.psi[0] + self.theta0))


@dataclass
class SimulationResult:
    """Time histories, arrays of shape (n_steps, n_vehicles); ``to_pandas()`` gives the
    tidy per-step log (columns of :data:`sumo_pf.log.CORE_COLUMNS`)."""

    t: np.ndarray
    veh_ids: tuple[str, ...]
    data: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.t if name == "t" else self.data[name]

    @property
    def fields(self) -> tuple[str, ...]:
        """Logged fields: the core ones, plus :data:`STAGE_FIELDS` when stages were on."""
        return _LOG_FIELDS + tuple(k for k in STAGE_FIELDS if k in self.data)

    def to_pandas(self) -> Any:
        import pandas as pd

        n_t, n_v = len(self.t), len(self.veh_ids)
        cols = {"t": np.repeat(self.t, n_v), "veh_id": np.tile(np.array(self.veh_ids), n_t)}
        cols.update({k: self.data[k].reshape(-1) for k in self.fields})
        return pd.DataFrame(cols)

    def rows(self) -> Iterator[dict[str, Any]]:
        """Per-step mappings for a streaming :class:`~sumo_pf.log.LogWriter`."""
        ids = np.array(self.veh_ids)
        for i, t in enumerate(self.t):
            yield {"t": t, "veh_id": ids, **{k: self.data[k][i] for k in self.fields}}


def _observe(path: Path, x: Any, y: Any, psi: Any, v: Any, s_guess: Any) -> tuple[Observation, Projection]:
    proj = path.project(x, y, s_guess=s_guess)
    theta = wrap_angle(psi - proj.psi)
    obs = Observation(x=x, y=y, psi=psi, v=v, s=proj.s, e=proj.e, theta=theta,
                      kappa=proj.kappa, path=path)
    return obs, proj


def simulate_sampled(
    path: Path,
    controller: Controller,
    vehicle: Vehicle,
    speed: float,
    initial: Sequence[InitialState] | InitialState,
    duration: float,
    dt: float,
    veh_ids: Sequence[str] | None = None,
    *,
    actuator: Actuator = Actuator(),
    sensor: Sensor = Sensor(),
    plant: KinematicPlant | SingleTrackPlant | None = None,
    e_limit: float | None = None,
) -> SimulationResult:
    """Sampled-data loop: steering computed at t_k and held over [t_k, t_k + dt).

    Each step is the pipeline a SUMO step runs: project A on the path (the truth) ->
    sensor (:class:`~sumo_pf.core.sensing.SensorModel`; pose mode: the measured pose is
    projected) -> controller -> actuator (:class:`~sumo_pf.core.actuation.SteeringActuator`:
    the mean wheel angle over the step) -> plant (``plant``: a
    :mod:`~sumo_pf.core.dynamics` plant, default the kinematic one with its exact arc).
    With the defaults (ideal sensor and actuator, kinematic plant) this is the loop of
    the paper's eq. ``steer_angle_track`` held over the step. A run whose |e| exceeds
    ``e_limit`` [m] (default :func:`divergence_limit`) or whose A passes a centre of
    curvature stops with :class:`LoopDiverged`.
    """
    if dt <= 0:
        raise ValueError(f"step length dt must be > 0 s, got {dt}")
    if controller.name == "offset-predicted" and actuator.steer_delay > 0.0:
        # its prediction over the dead time is a stage of the SUMO loop (core/stages.py)
        warnings.warn("offset-predicted predicts over the steering dead time only in the SUMO loop; "
                      "this kinematic loop steers it as 'offset' (use --backend sumo)", stacklevel=2)
    inits = [initial] if isinstance(initial, InitialState) else list(initial)
    n = len(inits)
    ids = tuple(veh_ids) if veh_ids else tuple(f"veh{i}" for i in range(n))
    limit = divergence_limit([st.e0 for st in inits]) if e_limit is None else float(e_limit)
    poses = np.array([st.pose(path) for st in inits], dtype=float)
    plant = KinematicPlant(vehicle) if plant is None else plant
    act = SteeringActuator(actuator, vehicle)
    sens = SensorModel(sensor)
    staged = not (act.ideal and sens.ideal and isinstance(plant, KinematicPlant))
    pstate = plant.reset(n, poses[:, 0], poses[:, 1], poses[:, 2])
    astate = act.reset(n)
    sstate = sens.reset(n)
    n_steps = int(round(duration / dt)) + 1
    v = np.full(n, float(speed))
    fields = _LOG_FIELDS + (STAGE_FIELDS if staged else ())
    out = {k: np.full((n_steps, n), np.nan) for k in fields}
    s_guess = np.array([st.s0 for st in inits], dtype=float)
    s_meas_guess = s_guess.copy()
    t_out = np.arange(n_steps) * dt
    for i in range(n_steps):
        t = float(t_out[i])
        x, y, psi = pstate.x, pstate.y, pstate.psi
        obs, proj = _observe(path, x, y, psi, v, s_guess)
        if not sens.ideal:
            if sensor.mode == "lane":
                meas, sstate = sens.step(sstate, np.stack([proj.e, obs.theta, proj.kappa], 1), t, dt)
                obs_c = Observation(x=x, y=y, psi=psi, v=v, s=proj.s, e=meas[:, 0],
                                    theta=meas[:, 1], kappa=meas[:, 2], path=path)
            else:
                meas, sstate = sens.step(sstate, np.stack([x, y, psi], 1), t, dt)
                obs_c, pm = _observe(path, meas[:, 0], meas[:, 1], meas[:, 2], v, s_meas_guess)
                s_meas_guess = pm.s
        else:
            obs_c = obs
        st = controller.steer(obs_c, vehicle)
        gamma, astate = act.step(astate, st.gamma, t, dt)
        rec = {"x": x, "y": y, "psi": psi, "s": proj.s, "e": proj.e, "theta": obs.theta,
               "theta0": st.theta0, "kappa": proj.kappa, "gamma": gamma,
               "gamma_ff": st.gamma_ff, "gamma_fb": st.gamma_fb, "v": v}
        if staged:
            rec.update(gamma_cmd=st.gamma, e_meas=obs_c.e, theta_meas=obs_c.theta,
                       kappa_meas=obs_c.kappa)
        for k, val in rec.items():
            out[k][i] = val
        bad = ~(np.abs(proj.e) <= limit) | (proj.e * proj.kappa >= 0.5)
        if bad.any():
            j = int(np.nonzero(bad)[0][0])
            why = (f"beyond the {limit:g} m divergence limit" if not abs(proj.e[j] * proj.kappa[j]) >= 0.5
                   else "A near the centre of curvature")
            raise LoopDiverged(t, proj.e[j], ids[j], limit, why)
        s_guess = proj.s
        if i + 1 < n_steps:
            _, pstate = plant.step(pstate, gamma, t, dt, v)
    meta = {"mode": "sampled", "dt": dt, "controller": controller.name,
            "plant": getattr(plant, "name", type(plant).__name__)}
    return SimulationResult(t_out, ids, out, meta=meta)


@dataclass(frozen=True)
class _TerminalEvent:
    """A ``solve_ivp`` event that stops the integration (solve_ivp reads ``terminal``)."""

    fn: Callable[[float, npt.NDArray[np.float64]], float]
    terminal: bool = True

    def __call__(self, t: float, z: npt.NDArray[np.float64]) -> float:
        return self.fn(t, z)


def simulate_continuous(
    path: Path,
    controller: Controller,
    vehicle: Vehicle,
    speed: float,
    initial: InitialState,
    duration: float,
    output_dt: float = 0.01,
    rtol: float = 1e-9,
    atol: float = 1e-9,
    veh_id: str = "veh0",
    e_limit: float | None = None,
) -> SimulationResult:
    """Continuous-time closed loop, eq. ``EOM_gen_point`` with gamma = gamma_des.

    State (s_D, e_D, theta_D); the pose is rebuilt by eq. ``xy_transf`` for the
    controllers that look at the plane (pure pursuit, Stanley). A run that leaves the
    path (|e| > ``e_limit``, default :func:`divergence_limit`, or e kappa >= 1/2, where
    the path frame turns singular) stops with :class:`LoopDiverged`.
    """
    l, d, V = vehicle.l, vehicle.d, float(speed)

    def steering(s: Any, e: Any, th: Any) -> tuple[Steering, Any, Observation]:
        p = path.evaluate(np.atleast_1d(s))
        x = p.x - e * np.sin(p.psi)
        y = p.y + e * np.cos(p.psi)
        obs = Observation(x=x, y=y, psi=wrap_angle(p.psi + th), v=np.full_like(x, V),
                          s=np.atleast_1d(s), e=np.atleast_1d(e),
                          theta=wrap_angle(np.atleast_1d(th)), kappa=p.kappa, path=path)
        return controller.steer(obs, vehicle), p, obs

    def rhs(t: float, z: Any) -> list[Any]:
        s, e, th = z
        st, p, _ = steering(s, e, th)
        tg = np.tan(st.gamma[0])
        k = p.kappa[0]
        along = np.cos(th) - d / l * tg * np.sin(th)
        return [V / (1 - e * k) * along, V * (np.sin(th) + d / l * tg * np.cos(th)),
                V / l * tg - V * k / (1 - e * k) * along]

    limit = divergence_limit([initial.e0]) if e_limit is None else float(e_limit)

    def off_path(t: float, z: npt.NDArray[np.float64]) -> float:  # |e| reaches the divergence limit
        return float(limit - abs(z[1]))

    # e kappa reaches 1/2: the path frame turns singular
    def near_centre(t: float, z: npt.NDArray[np.float64]) -> float:
        return float(0.5 - z[1] * path.evaluate(np.atleast_1d(z[0])).kappa[0])

    t_eval = np.arange(0.0, duration + 0.5 * output_dt, output_dt)
    from scipy.integrate import solve_ivp

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [initial.s0, initial.e0, initial.theta0],
                    method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol,
                    max_step=0.05, events=(_TerminalEvent(off_path), _TerminalEvent(near_centre)))
    if not sol.success:
        raise RuntimeError(f"continuous simulation failed: {sol.message}")
    for ev, why in zip(sol.t_events, (f"beyond the {limit:g} m divergence limit",
                                      "A near the centre of curvature")):
        if len(ev):
            k = 0 if why.startswith("beyond") else 1
            raise LoopDiverged(ev[0], sol.y_events[k][0][1], veh_id, limit, why)
    s, e, th = sol.y
    st, p, obs = steering(s, e, th)
    out = {"x": obs.x, "y": obs.y, "psi": obs.psi, "s": s, "e": e, "theta": obs.theta,
           "theta0": st.theta0, "kappa": p.kappa, "gamma": st.gamma, "gamma_ff": st.gamma_ff,
           "gamma_fb": st.gamma_fb, "v": np.full_like(s, V)}
    return SimulationResult(sol.t, (veh_id,), {k: np.asarray(v)[:, None] for k, v in out.items()},
                            meta={"mode": "continuous", "controller": controller.name})


def summarize(result: SimulationResult, late_start: float = 20.0, tol: float = 0.05) -> list[dict[str, Any]]:
    """Per vehicle: settling time (|e| <= tol [m] from then on) [s], max |e| for
    t >= late_start [s], final |e| [m], max |gamma| [rad]."""
    rows = []
    t = result.t
    for j, vid in enumerate(result.veh_ids):
        ae = np.abs(result.data["e"][:, j])
        outside = np.nonzero(ae > tol)[0]
        if len(outside) == 0:
            settle = 0.0
        elif outside[-1] + 1 < len(t):
            settle = float(t[outside[-1] + 1])
        else:
            settle = float("nan")
        late = t >= late_start
        rows.append({
            "veh_id": vid,
            "settling_time": settle,
            "late_max_abs_e": float(ae[late].max()) if late.any() else float("nan"),
            "final_abs_e": float(ae[-1]),
            "max_abs_gamma": float(np.abs(result.data["gamma"][:, j]).max()),
        })
    return rows
