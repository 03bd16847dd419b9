"""Kinematic closed loop without SUMO: continuous time and sampled data.

``simulate_continuous`` integrates the path-frame equations (eq. ``EOM_gen_point``)
with the controller inside the right-hand side (an accurate reference);
``simulate_sampled`` is what a SUMO loop does: project A on the path, steer, hold
gamma over the step ``dt`` and advance with the exact arc of
:func:`~sumo_pf.core.model.step_exact`. Both return a :class:`SimulationResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from .controllers import Controller, Observation, Steering
from .model import step_exact, wrap_angle
from .params import Vehicle
from .path import Path, Projection

__all__ = ["InitialState", "SimulationResult", "simulate_continuous", "simulate_sampled", "summarize"]

_LOG_FIELDS = ("x", "y", "psi", "s", "e", "theta", "theta0", "kappa", "gamma", "gamma_ff", "gamma_fb", "v")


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

    def to_pandas(self) -> Any:
        import pandas as pd

        n_t, n_v = len(self.t), len(self.veh_ids)
        cols = {"t": np.repeat(self.t, n_v), "veh_id": np.tile(np.array(self.veh_ids), n_t)}
        cols.update({k: self.data[k].reshape(-1) for k in _LOG_FIELDS})
        return pd.DataFrame(cols)

    def rows(self) -> Iterator[dict[str, Any]]:
        """Per-step mappings for a streaming :class:`~sumo_pf.log.LogWriter`."""
        ids = np.array(self.veh_ids)
        for i, t in enumerate(self.t):
            yield {"t": t, "veh_id": ids, **{k: self.data[k][i] for k in _LOG_FIELDS}}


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
) -> SimulationResult:
    """Sampled-data loop: steering computed at t_k and held over [t_k, t_k + dt)."""
    if dt <= 0:
        raise ValueError(f"step length dt must be > 0 s, got {dt}")
    inits = [initial] if isinstance(initial, InitialState) else list(initial)
    ids = tuple(veh_ids) if veh_ids else tuple(f"veh{i}" for i in range(len(inits)))
    poses = np.array([st.pose(path) for st in inits], dtype=float)
    x, y, psi = poses[:, 0].copy(), poses[:, 1].copy(), poses[:, 2].copy()
    n_steps = int(round(duration / dt)) + 1
    v = np.full(len(inits), float(speed))
    out = {k: np.empty((n_steps, len(inits))) for k in _LOG_FIELDS}
    s_guess = np.array([st.s0 for st in inits], dtype=float)
    for i in range(n_steps):
        obs, proj = _observe(path, x, y, psi, v, s_guess)
        st = controller.steer(obs, vehicle)
        for k, val in (("x", x), ("y", y), ("psi", psi), ("s", proj.s), ("e", proj.e),
                       ("theta", obs.theta), ("theta0", st.theta0), ("kappa", proj.kappa),
                       ("gamma", st.gamma), ("gamma_ff", st.gamma_ff),
                       ("gamma_fb", st.gamma_fb), ("v", v)):
            out[k][i] = val
        s_guess = proj.s
        x, y, psi = step_exact(x, y, psi, st.gamma, v * dt, vehicle.l, vehicle.d)
    return SimulationResult(np.arange(n_steps) * dt, ids, out,
                            meta={"mode": "sampled", "dt": dt, "controller": controller.name})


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
) -> SimulationResult:
    """Continuous-time closed loop, eq. ``EOM_gen_point`` with gamma = gamma_des.

    State (s_D, e_D, theta_D); the pose is rebuilt by eq. ``xy_transf`` for the
    controllers that look at the plane (pure pursuit, Stanley).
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

    t_eval = np.arange(0.0, duration + 0.5 * output_dt, output_dt)
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), [initial.s0, initial.e0, initial.theta0],
                    method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol,
                    max_step=0.05)
    if not sol.success:
        raise RuntimeError(f"continuous simulation failed: {sol.message}")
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
