"""Kinematic bicycle model with the sensor point A a distance d ahead of the rear axle.

State ``(x_A, y_A, psi)`` [m, m, rad], input steering angle ``gamma`` [rad], speed
``V`` [m/s] of the rear axle centre R (eq. ``EOM_xy``). Functions are pure and
vectorised over vehicles.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
_EPS = float(np.finfo(float).eps)

__all__ = ["wrap_angle", "wrap_angle_one", "rates", "step_exact", "step_exact_one", "move_along_axis"]


def wrap_angle(a: npt.ArrayLike) -> Any:
    """Wrap angles [rad] to [-pi, pi) (the paper's generalised theta_D); a float array
    (0-d for a scalar).

    The one wrap function of the package (``sumo.conventions.wrap_pi`` is this one).
    ``(a + pi) mod 2 pi`` rounds to 2 pi for inputs just below -pi (e.g.
    ``-pi - 4e-16``), which would give +pi: that case is folded back to -pi.
    """
    w = (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi
    return np.where(w >= np.pi, w - 2.0 * np.pi, w)


def wrap_angle_one(a: float) -> float:
    """:func:`wrap_angle` of one Python float (the same arithmetic: Python's float ``%``
    is numpy's remainder)."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return w - 2.0 * math.pi if w >= math.pi else w


def rates(t: float, state: npt.ArrayLike, gamma: npt.ArrayLike, V: Any, l: float,
          d: float) -> FloatArray:
    """Right-hand side of eq. ``EOM_xy``: d/dt (x_A, y_A, psi). Shape (3, ...)."""
    x, y, psi = np.asarray(state, dtype=float)
    tg = np.tan(gamma)
    c, s = np.cos(psi), np.sin(psi)
    return np.array(
        [V * (c - d / l * s * tg), V * (s + d / l * c * tg), V / l * tg]
    )


def move_along_axis(x: Any, y: Any, psi: Any, distance: Any) -> tuple[Any, Any]:
    """Point ``distance`` [m] further forward along the vehicle axis (negative: back)."""
    return x + distance * np.cos(psi), y + distance * np.sin(psi)


def step_exact(x: npt.ArrayLike, y: npt.ArrayLike, psi: npt.ArrayLike, gamma: npt.ArrayLike,
               distance: Any, l: Any, d: Any) -> tuple[Any, Any, Any]:
    """Advance point A over a step with gamma held, R travelling ``distance`` [m].

    With gamma constant, R moves on a circle of radius l/tan(gamma) whatever the
    speed profile, so the step is exact in the distance travelled (V*dt for
    constant V). The chord is written with sinc so straight driving needs no
    special case.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    psi = np.asarray(psi, dtype=float)
    dpsi = distance * np.tan(gamma) / l
    xr, yr = move_along_axis(x, y, psi, -d)
    chord = distance * np.sinc(dpsi / (2.0 * np.pi))  # np.sinc(u) = sin(pi u)/(pi u)
    mid = psi + 0.5 * dpsi
    xr = xr + chord * np.cos(mid)
    yr = yr + chord * np.sin(mid)
    psi1 = psi + dpsi
    xa, ya = move_along_axis(xr, yr, psi1, d)
    return xa, ya, wrap_angle(psi1)


def step_exact_one(x: float, y: float, psi: float, gamma: float, distance: float, l: float,
                   d: float) -> tuple[float, float, float]:
    """:func:`step_exact` of one vehicle on Python floats (the same arithmetic; for the
    loop's small-ego step, where numpy's per-call cost dominates)."""
    dpsi = distance * math.tan(gamma) / l
    xr, yr = x + -d * math.cos(psi), y + -d * math.sin(psi)
    u = math.pi * (dpsi / (2.0 * math.pi)) or _EPS  # np.sinc's own guard of 0
    chord = distance * (math.sin(u) / u)
    mid = psi + 0.5 * dpsi
    xr = xr + chord * math.cos(mid)
    yr = yr + chord * math.sin(mid)
    psi1 = psi + dpsi
    return xr + d * math.cos(psi1), yr + d * math.sin(psi1), wrap_angle_one(psi1)
