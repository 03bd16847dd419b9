"""Comfort and compliance of a run (UN R79 / ISO 11270 style): lateral acceleration
<= 3 m/s^2 and lateral jerk <= 5 m/s^3, pass/fail with the worst value and where.

The signals are those of the evaluation: lateral acceleration of the rear axle
a = v^2 tan(gamma) / l (eq. ``lat_accel_R``) low-passed at 0.5 Hz (2nd-order
Butterworth, zero phase), and jerk as the 0.5 s moving average of its derivative.
Pure functions on arrays of one ego's run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .params import positive_number

__all__ = ["ComfortLimits", "comfort_signals", "comfort_check", "COMFORT_COLUMNS"]

COMFORT_COLUMNS: tuple[str, ...] = (
    "a_lat_ok", "worst_abs_a_lat", "t_worst_a_lat", "x_worst_a_lat", "y_worst_a_lat",
    "jerk_ok", "worst_abs_jerk", "t_worst_jerk", "x_worst_jerk", "y_worst_jerk",
)
"""a_lat_ok / jerk_ok: within the limit over the whole run; worst |a_lat| [m/s^2],
worst |jerk| [m/s^3]; t [s], x, y [m] where the worst value occurs."""


@dataclass(frozen=True)
class ComfortLimits:
    """a_lat_max [m/s^2] (UN R79 lane keeping: 3 m/s^2), jerk_max [m/s^3] (5 m/s^3),
    filter cut-off fc [Hz], jerk averaging window [s]."""

    a_lat_max: float = 3.0
    jerk_max: float = 5.0
    fc: float = 0.5
    jerk_window: float = 0.5

    def __post_init__(self) -> None:
        for name, unit in (("a_lat_max", "m/s^2"), ("jerk_max", "m/s^3"), ("fc", "Hz"),
                           ("jerk_window", "s")):
            object.__setattr__(self, name, positive_number(name, getattr(self, name), unit))


def _lowpass(x: np.ndarray, dt: float, fc: float) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth at fc [Hz]; unfiltered if too short or fc >= Nyquist."""
    from scipy.signal import butter, filtfilt

    fs = 1.0 / dt
    if len(x) <= 12 or fc >= 0.5 * fs:
        return np.asarray(x, float).copy()
    b, a = butter(2, fc / (0.5 * fs))
    y: np.ndarray = filtfilt(b, a, x, padlen=min(len(x) - 1, 3 * max(len(a), len(b))))
    return y


def comfort_signals(t: npt.ArrayLike, v: npt.ArrayLike, gamma: npt.ArrayLike, l: float,
                    limits: ComfortLimits = ComfortLimits()
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(a_lat [m/s^2], jerk [m/s^3]) of one ego's run: t [s], v [m/s], gamma [rad],
    wheelbase l [m]."""
    t = np.asarray(t, float)
    if len(t) < 2:
        return np.zeros(len(t)), np.zeros(len(t))
    dt = float(np.median(np.diff(t)))
    a = np.asarray(v, float) ** 2 * np.tan(np.asarray(gamma, float)) / l
    af = _lowpass(a, dt, limits.fc)
    j = np.gradient(af, t)
    w = max(int(round(limits.jerk_window / dt)), 1)
    if w > 1 and len(j) >= w:
        j = np.convolve(j, np.ones(w) / w, mode="same")
    return af, j


def _worst(sig: npt.NDArray[np.float64], t: npt.NDArray[np.float64], x: npt.NDArray[np.float64] | None,
           y: npt.NDArray[np.float64] | None) -> tuple[float, float, float, float]:
    if len(sig) == 0:
        return math.nan, math.nan, math.nan, math.nan
    i = int(np.argmax(np.abs(sig)))

    def pick(z: npt.NDArray[np.float64] | None) -> float:
        return float(z[i]) if z is not None else math.nan

    return float(abs(sig[i])), float(t[i]), pick(x), pick(y)


def comfort_check(t: npt.ArrayLike, a_lat: npt.ArrayLike, jerk: npt.ArrayLike,
                  x: npt.ArrayLike | None = None, y: npt.ArrayLike | None = None,
                  limits: ComfortLimits = ComfortLimits()) -> dict[str, float | bool]:
    """Pass/fail of the filtered signals against the limits, worst values and where
    (keys :data:`COMFORT_COLUMNS`). An empty run passes with NaN worst values."""
    t = np.asarray(t, float)
    a_lat, jerk = np.asarray(a_lat, float), np.asarray(jerk, float)
    x = None if x is None else np.asarray(x, float)
    y = None if y is None else np.asarray(y, float)
    wa, ta, xa, ya = _worst(a_lat, t, x, y)
    wj, tj, xj, yj = _worst(jerk, t, x, y)
    return {
        "a_lat_ok": bool(not (wa > limits.a_lat_max)), "worst_abs_a_lat": wa,
        "t_worst_a_lat": ta, "x_worst_a_lat": xa, "y_worst_a_lat": ya,
        "jerk_ok": bool(not (wj > limits.jerk_max)), "worst_abs_jerk": wj,
        "t_worst_jerk": tj, "x_worst_jerk": xj, "y_worst_jerk": yj,
    }
