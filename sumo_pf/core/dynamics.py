"""Plants: how the vehicle moves for a steering angle held over a step.

``KinematicPlant``: the paper's model (eq. ``EOM_xy``), advanced with the exact arc of
:func:`~sumo_pf.core.model.step_exact`.

``SingleTrackPlant``: the linear single-track (bicycle) model with tyre side slip at
constant speed u over the step, states v_y (lateral velocity of the centre of
gravity G, body frame) and yaw rate r:

    m (dv_y/dt + u r) = F_f + F_r,       I_z dr/dt = a F_f - b F_r,
    F_f = C_f (tan(gamma) - (v_y + a r)/u),   F_r = C_r (-(v_y - b r)/u),

a = G behind the front axle, b = l - a. The front slip angle uses tan(gamma) (the
linearisation of delta - atan((v_y + a r)/u) about the no-slip motion, in the
velocity ratio), so that with no slip (v_y = b r, r = u tan(gamma)/l) both forces
vanish: the model's steady state tends to the kinematic one as u -> 0, and below
``v_kinematic`` the kinematic model is used. Steady state (closed form):
r = u tan(gamma) / (l + K u^2) with the understeer gradient K = (m/l)(b/C_f - a/C_r).

Over a step with gamma held, (v_y, r, psi) follow the exact zero-order-hold solution
(matrix exponential of the augmented linear system); the position of G is the
integral of the body velocity turned by psi, by Simpson's rule on 8 sub-intervals
of that exact solution (error O(dt^5 r^4) per step). The pose reported is the
sensor point A, d - b ahead of G.

Gymnasium-like: ``reset(n, x, y, psi) -> state``,
``step(state, gamma, t, dt, speed) -> (state, state)`` (the state is the pose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .model import move_along_axis, step_exact, wrap_angle
from .params import ParameterError, SingleTrack, Vehicle

__all__ = ["PlantState", "KinematicPlant", "SingleTrackPlant", "PLANT_NAMES", "make_plant",
           "single_track_matrices", "steady_state_cornering"]

PLANT_NAMES: tuple[str, ...] = ("kinematic", "dynamic")


@dataclass(frozen=True)
class PlantState:
    """Pose of sensor point A (x, y [m], psi [rad]) and the lateral states of the
    centre of gravity (v_y [m/s], r [rad/s]), arrays of shape (n,)."""

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    vy: np.ndarray
    r: np.ndarray
    flow_key: np.ndarray | None = None
    flow: np.ndarray | None = None
    """Single-track only: (u, h) per ego [m/s, s] and the matching exp(M h), shape
    (n, 4, 4), kept so that a constant speed does not recompute the exponential."""

    def take(self, idx: npt.NDArray[np.intp] | npt.NDArray[np.bool_]) -> "PlantState":
        """The state of the egos ``idx`` (an index array or boolean mask): egos that left."""
        return PlantState(self.x[idx], self.y[idx], self.psi[idx], self.vy[idx], self.r[idx],
                          None if self.flow_key is None else self.flow_key[idx],
                          None if self.flow is None else self.flow[idx])

    @staticmethod
    def concat(states: "list[PlantState]") -> "PlantState":
        """One state for the egos of ``states`` in order (egos that came, or a new set)."""
        if not states:
            raise ParameterError("PlantState.concat needs at least one state")

        def cat(name: str) -> np.ndarray:
            return np.concatenate([getattr(s, name) for s in states])

        if all(s.flow is None for s in states):
            keys = flows = None
        else:
            keys = np.concatenate([s.flow_key if s.flow_key is not None else np.full((s.x.shape[0], 2), np.nan)
                                   for s in states])
            flows = np.concatenate([s.flow if s.flow is not None else np.zeros((s.x.shape[0], 4, 4))
                                    for s in states])
        return PlantState(cat("x"), cat("y"), cat("psi"), cat("vy"), cat("r"), keys, flows)


def _kinematic_lateral(vehicle: Vehicle, b: float, gamma: npt.NDArray[np.float64],
                       speed: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    r = speed * np.tan(gamma) / vehicle.l
    return b * r, r


@dataclass(frozen=True)
class KinematicPlant:
    """The paper's kinematic bicycle (no side slip)."""

    vehicle: Vehicle
    name: str = "kinematic"

    def reset(self, n: int, x: npt.ArrayLike, y: npt.ArrayLike, psi: npt.ArrayLike) -> PlantState:
        z = np.zeros(n)
        return PlantState(np.broadcast_to(np.asarray(x, float), (n,)).copy(),
                          np.broadcast_to(np.asarray(y, float), (n,)).copy(),
                          np.broadcast_to(np.asarray(psi, float), (n,)).copy(), z, z.copy())

    def step(self, state: PlantState, gamma: npt.ArrayLike, t: float, dt: float, speed: npt.ArrayLike
             ) -> tuple[PlantState, PlantState]:
        v = np.broadcast_to(np.asarray(speed, float), state.x.shape)
        x, y, psi = step_exact(state.x, state.y, state.psi, gamma, v * dt,
                               self.vehicle.l, self.vehicle.d)
        r = v * np.tan(gamma) / self.vehicle.l
        new = PlantState(x, y, psi, np.zeros_like(r), r)
        return new, new


def single_track_matrices(params: SingleTrack, vehicle: Vehicle,
                          u: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(A, B) of d/dt (v_y, r) = A (v_y, r) + B tan(gamma) at speed u > 0 [m/s]."""
    m, iz = params.mass, params.yaw_inertia
    a = params.cog_to_front
    b = vehicle.l - a
    cf, cr = params.cornering_front, params.cornering_rear
    A = np.array([[-(cf + cr) / (m * u), -(a * cf - b * cr) / (m * u) - u],
                  [-(a * cf - b * cr) / (iz * u), -(a * a * cf + b * b * cr) / (iz * u)]])
    B = np.array([cf / m, a * cf / iz])
    return A, B


def steady_state_cornering(params: SingleTrack, vehicle: Vehicle, u: float,
                           gamma: float) -> tuple[float, float]:
    """(r, beta) at steady state from the matrices: r [rad/s], side slip of G
    beta = v_y / u [rad]."""
    A, B = single_track_matrices(params, vehicle, u)
    vy, r = np.linalg.solve(A, -B * math.tan(gamma))
    return float(r), float(vy / u)


@dataclass(frozen=True)
class SingleTrackPlant:
    """Linear single-track plant (module docstring) for n egos sharing ``params``."""

    vehicle: Vehicle
    params: SingleTrack = SingleTrack()
    name: str = "dynamic"
    substeps: int = 8

    def __post_init__(self) -> None:
        self.params.checked(self.vehicle)

    @property
    def b(self) -> float:
        return self.vehicle.l - self.params.cog_to_front

    def reset(self, n: int, x: npt.ArrayLike, y: npt.ArrayLike, psi: npt.ArrayLike) -> PlantState:
        return KinematicPlant(self.vehicle).reset(n, x, y, psi)

    def _flow(self, u: float, h: float) -> npt.NDArray[np.float64]:
        """exp(M h) for the augmented state (v_y, r, psi, tan gamma)."""
        A, B = single_track_matrices(self.params, self.vehicle, u)
        M = np.zeros((4, 4))
        M[:2, :2] = A
        M[:2, 3] = B
        M[2, 1] = 1.0
        from scipy.linalg import expm

        E: npt.NDArray[np.float64] = expm(M * h)
        return E

    def step(self, state: PlantState, gamma: npt.ArrayLike, t: float, dt: float, speed: npt.ArrayLike
             ) -> tuple[PlantState, PlantState]:
        if not dt > 0:
            raise ParameterError(f"plant step dt must be > 0 s, got {dt!r}")
        n = state.x.shape[0]
        v = np.broadcast_to(np.asarray(speed, float), (n,))
        g = np.broadcast_to(np.asarray(gamma, float), (n,))
        vehicle, b = self.vehicle, self.b
        ax_g = vehicle.d - b  # A ahead of G [m]
        x, y, psi = state.x.copy(), state.y.copy(), state.psi.copy()
        vy, r = state.vy.copy(), state.r.copy()
        slow = v < self.params.v_kinematic
        if slow.any():
            xs, ys, ps = step_exact(x[slow], y[slow], psi[slow], g[slow], v[slow] * dt,
                                    vehicle.l, vehicle.d)
            x[slow], y[slow], psi[slow] = xs, ys, ps
            vy[slow], r[slow] = _kinematic_lateral(vehicle, b, g[slow], v[slow])
        k = self.substeps
        h = dt / k
        keys = np.stack([v, np.full(n, h)], axis=1)
        flows = state.flow.copy() if state.flow is not None else np.zeros((n, 4, 4))
        have = state.flow_key if state.flow_key is not None else np.full((n, 2), np.nan)
        for i in np.nonzero(~slow)[0]:
            u = float(v[i])
            if not np.array_equal(have[i], keys[i]):
                flows[i] = self._flow(u, h)
            E = flows[i]
            z = np.array([vy[i], r[i], 0.0, math.tan(g[i])])
            zs = [z]
            for _ in range(k):
                z = E @ z
                zs.append(z)
            traj = np.array(zs)
            ph = psi[i] + traj[:, 2]
            vx_w = u * np.cos(ph) - traj[:, 0] * np.sin(ph)
            vy_w = u * np.sin(ph) + traj[:, 0] * np.cos(ph)
            wts = np.ones(k + 1)
            wts[1:-1:2], wts[2:-1:2] = 4.0, 2.0
            gx, gy = move_along_axis(x[i], y[i], psi[i], -ax_g)
            gx = gx + h / 3.0 * float(wts @ vx_w)
            gy = gy + h / 3.0 * float(wts @ vy_w)
            psi1 = psi[i] + traj[-1, 2]
            x[i], y[i] = move_along_axis(gx, gy, psi1, ax_g)
            psi[i] = psi1
            vy[i], r[i] = traj[-1, 0], traj[-1, 1]
        new = PlantState(x, y, wrap_angle(psi), vy, r, flow_key=keys, flow=flows)
        return new, new


def make_plant(name: str, vehicle: Vehicle,
               params: SingleTrack = SingleTrack()) -> KinematicPlant | SingleTrackPlant:
    """Plant by its CLI name (``PLANT_NAMES``)."""
    if name == "kinematic":
        return KinematicPlant(vehicle)
    if name == "dynamic":
        return SingleTrackPlant(vehicle, params)
    raise ParameterError(f"unknown plant {name!r}: choose one of {', '.join(PLANT_NAMES)}")
