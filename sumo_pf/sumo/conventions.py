"""SUMO's geometric conventions, in one place (pure numpy and sumo_pf.core, no SUMO import).

SUMO (measured, see ``tools/probe_sumo_conventions.py``):

* a vehicle's position (``getPosition``, ``moveToXY`` x/y) is the centre of its
  FRONT bumper;
* angles are compass degrees: 0 = north (+y), 90 = east (+x), clockwise, in [0, 360).

sumo_pf internally:

* headings psi are math radians: 0 = +x (east), counter-clockwise, in [-pi, pi);
* the reference point of the model is the rear-axle centre R; the sensor point A
  lies ``d`` ahead of R on the symmetry axis, the front bumper ``l + front_overhang``
  ahead of R.

All functions accept scalars or numpy arrays (broadcasting) and return float64
numpy values (0-d arrays for scalar input behave like floats).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..core.model import wrap_angle

__all__ = [
    "compass_deg_to_math_rad",
    "math_rad_to_compass_deg",
    "wrap_pi",
    "wrap_360",
    "bumper_to_point",
    "point_to_bumper",
]

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]


wrap_pi = wrap_angle
"""Wrap radians into [-pi, pi): the package's one wrap function, :func:`sumo_pf.core.model.wrap_angle`."""


def wrap_360(angle_deg: ArrayLike) -> FloatArray:
    """Wrap degrees into [0, 360)."""
    w = np.mod(np.asarray(angle_deg, dtype=np.float64), 360.0)
    return np.where(w >= 360.0, w - 360.0, w)


def compass_deg_to_math_rad(angle_deg: ArrayLike) -> FloatArray:
    """SUMO compass angle [deg, 0 = north, clockwise] -> math heading [rad, 0 = east, CCW] in [-pi, pi)."""
    return wrap_pi(np.deg2rad(90.0 - np.asarray(angle_deg, dtype=np.float64)))


def math_rad_to_compass_deg(psi: ArrayLike) -> FloatArray:
    """Math heading [rad, 0 = east, CCW] -> SUMO compass angle [deg, 0 = north, clockwise] in [0, 360)."""
    return wrap_360(90.0 - np.rad2deg(np.asarray(psi, dtype=np.float64)))


def bumper_to_point(
    x_b: ArrayLike,
    y_b: ArrayLike,
    psi: ArrayLike,
    rear_to_bumper: ArrayLike,
    rear_to_point: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Point ``rear_to_point`` [m] ahead of the rear axle R, from the front-bumper position.

    x_b, y_b: front-bumper centre [m] (SUMO's position); psi: math heading [rad];
    rear_to_bumper: R to front bumper [m] (= l + front_overhang);
    rear_to_point: R to the wanted point [m] (e.g. d for the sensor point A, 0 for R;
    negative = behind R). Returns (x, y) [m].
    """
    psi = np.asarray(psi, dtype=np.float64)
    back = np.asarray(rear_to_point, dtype=np.float64) - np.asarray(rear_to_bumper, dtype=np.float64)
    return (
        np.asarray(x_b, dtype=np.float64) + back * np.cos(psi),
        np.asarray(y_b, dtype=np.float64) + back * np.sin(psi),
    )


def point_to_bumper(
    x: ArrayLike,
    y: ArrayLike,
    psi: ArrayLike,
    rear_to_bumper: ArrayLike,
    rear_to_point: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`bumper_to_point`: front-bumper centre [m] from the point ``rear_to_point`` ahead of R."""
    psi = np.asarray(psi, dtype=np.float64)
    fwd = np.asarray(rear_to_bumper, dtype=np.float64) - np.asarray(rear_to_point, dtype=np.float64)
    return (
        np.asarray(x, dtype=np.float64) + fwd * np.cos(psi),
        np.asarray(y, dtype=np.float64) + fwd * np.sin(psi),
    )
