"""Steering actuator: dead time, first-order lag, rate limit, angle limit.

The controller's command is a zero-order-hold signal: the command given at t_k holds
until the next command. The actuator delays that signal by ``steer_delay`` (looked up
in the timed command history, so any delay is exact, not rounded to steps), passes it
through the rate-limited first-order lag

    dgamma/dt = clip((u(t - steer_delay) - gamma) / steer_tau, -rate_max, rate_max)

(``steer_tau = 0``: gamma follows u at the rate limit, or at once), and the road wheel
angle stays within +-gamma_max because the command is clipped to it. Over a step the
delayed input is piecewise constant, and on each piece the solution is closed form
(a ramp at the rate limit, then an exponential), so the state at the end of a step is
exact whatever the step. :meth:`SteeringActuator.step` returns the mean wheel angle
over the step, the value a plant that holds gamma over the step needs (it gives the
exact heading change of the kinematic model to first order in gamma); with the
defaults (an ideal actuator) it returns the command unchanged.

Gymnasium-like: ``reset(n) -> state``, ``step(state, command, t, dt) -> (gamma, state)``
on arrays of n egos that share one clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .params import Actuator, ParameterError, Vehicle

__all__ = ["ActuatorState", "SteeringActuator", "lag_segment"]


@dataclass(frozen=True)
class ActuatorState:
    """gamma: wheel angle now [rad], shape (n,); hist_t: start times [s] of the held
    commands still needed, shape (m,); hist_u: those commands [rad], shape (m, n);
    u_before: what the delayed input is before the first command (the initial angle)."""

    gamma: np.ndarray
    hist_t: np.ndarray
    hist_u: np.ndarray
    u_before: np.ndarray

    def take(self, idx: npt.NDArray[np.intp] | npt.NDArray[np.bool_]) -> "ActuatorState":
        """The state of the egos ``idx`` (an index array or boolean mask): egos that left."""
        return ActuatorState(self.gamma[idx], self.hist_t, self.hist_u[:, idx], self.u_before[idx])

    @staticmethod
    def concat(states: "list[ActuatorState]") -> "ActuatorState":
        """One state for the egos of ``states`` in order (egos that came, or a new set).

        The command histories are merged on the union of their start times; an ego's
        command at a time is the one it held then (``u_before`` before its first), so
        every ego's delayed input is exactly what its own history gives."""
        if not states:
            raise ParameterError("ActuatorState.concat needs at least one state")
        t = np.unique(np.concatenate([s.hist_t for s in states]))
        cols = []
        for s in states:
            n = s.gamma.shape[0]
            if s.hist_t.size == 0:
                cols.append(np.broadcast_to(s.u_before, (t.size, n)))
                continue
            i = np.searchsorted(s.hist_t, t, side="right") - 1
            cols.append(np.where((i < 0)[:, None], s.u_before[None, :], s.hist_u[np.maximum(i, 0)]))
        return ActuatorState(np.concatenate([s.gamma for s in states]), t,
                             np.concatenate(cols, axis=1).astype(float),
                             np.concatenate([s.u_before for s in states]))


def lag_segment(y0: npt.ArrayLike, u: npt.ArrayLike, h: float, tau: float,
                rate: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Exact rate-limited first-order lag over ``h`` [s] with the input ``u`` held.

    Returns (y at the end, integral of y over the segment). Phase 1: |u - y| > rate*tau,
    y ramps at the rate limit; phase 2: y = u + (y1 - u) exp(-t/tau) (tau = 0: y = u).
    """
    y0 = np.asarray(y0, dtype=float)
    u = np.asarray(u, dtype=float)
    delta = u - y0
    sgn = np.sign(delta)
    if math.isinf(rate):
        t1 = np.zeros_like(delta)
        y1 = y0
        int1 = np.zeros_like(delta)
    else:
        t1 = np.clip((np.abs(delta) - rate * tau) / rate, 0.0, h)
        y1 = y0 + sgn * rate * t1
        int1 = y0 * t1 + 0.5 * sgn * rate * t1**2
    h2 = h - t1
    if tau > 0.0:
        decay = np.exp(-h2 / tau)
        y_end = u + (y1 - u) * decay
        int2 = u * h2 + (y1 - u) * tau * (1.0 - decay)
    else:
        y_end = np.where(h2 > 0.0, u, y1)
        int2 = u * h2
    return y_end, int1 + int2


@dataclass(frozen=True)
class SteeringActuator:
    """The steering actuator of n egos sharing ``params`` and the angle limit of ``vehicle``."""

    params: Actuator
    vehicle: Vehicle

    @property
    def ideal(self) -> bool:
        return self.params.ideal

    def reset(self, n: int, gamma0: npt.ArrayLike = 0.0) -> ActuatorState:
        g = np.broadcast_to(np.asarray(gamma0, dtype=float), (n,)).copy()
        return ActuatorState(gamma=g, hist_t=np.empty(0), hist_u=np.empty((0, n)),
                             u_before=g.copy())

    def step(self, state: ActuatorState, command: npt.ArrayLike, t: float, dt: float
             ) -> tuple[np.ndarray, ActuatorState]:
        """Apply ``command`` [rad] from ``t`` [s] on; advance to t + dt.

        Returns the mean wheel angle over [t, t + dt] [rad] and the new state.
        """
        if not dt > 0.0:
            raise ParameterError(f"actuator step dt must be > 0 s, got {dt!r}")
        gmax = self.vehicle.gamma_max
        u = np.clip(np.asarray(command, dtype=float), -gmax, gmax)
        p = self.params
        if p.ideal:
            return u, ActuatorState(u, state.hist_t, state.hist_u, state.u_before)
        if state.hist_t.size and t <= state.hist_t[-1]:
            raise ParameterError(f"actuator time must increase: got t={t:g} s after "
                                 f"{state.hist_t[-1]:g} s")
        hist_t = np.append(state.hist_t, t)
        hist_u = np.vstack([state.hist_u, u[None, :]])
        D = p.steer_delay
        # Breakpoints of the delayed input inside [t, t + dt): command starts + D.
        lo, hi = t - D, t + dt - D
        inside = hist_t[(hist_t > lo) & (hist_t < hi)]
        edges = np.concatenate([[lo], inside, [hi]])
        y = state.gamma
        integral = np.zeros_like(y)
        for a, b in zip(edges[:-1], edges[1:]):
            i = np.searchsorted(hist_t, a, side="right") - 1
            u_seg = state.u_before if i < 0 else hist_u[i]
            y, part = lag_segment(y, u_seg, float(b - a), p.steer_tau, p.steer_rate_max)
            integral = integral + part
        # Keep the last command that started at or before the next lookup time.
        keep_from = max(int(np.searchsorted(hist_t, hi, side="right")) - 1, 0)
        new = ActuatorState(gamma=y, hist_t=hist_t[keep_from:], hist_u=hist_u[keep_from:],
                            u_before=state.u_before)
        return integral / dt, new
