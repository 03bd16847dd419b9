"""Comfort columns: lateral acceleration and jerk against their closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.comfort import COMFORT_COLUMNS, ComfortLimits, comfort_check, comfort_signals
from sumo_pf.core.params import ParameterError

L = 2.57


def test_steady_turn_has_the_closed_form_acceleration_and_no_jerk():
    t = np.arange(0, 20, 0.01)
    v, gamma = 20.0, 0.02  # 3.11 m/s^2: just above the 3 m/s^2 limit
    a, j = comfort_signals(t, np.full_like(t, v), np.full_like(t, gamma), L)
    np.testing.assert_allclose(a, v * v * math.tan(gamma) / L, rtol=1e-9)
    assert np.abs(j).max() < 1e-9
    res = comfort_check(t, a, j)
    assert set(res) == set(COMFORT_COLUMNS)
    assert res["worst_abs_a_lat"] == pytest.approx(v * v * math.tan(gamma) / L, rel=1e-9)
    assert not res["a_lat_ok"]
    assert comfort_check(t, a / 1.1, j)["a_lat_ok"]  # 2.83 m/s^2 passes
    assert res["jerk_ok"]


def test_limits_pass_and_fail_at_the_threshold_with_the_place():
    t = np.arange(0, 10, 0.01)
    # a_lat ramps at 0.5 m/s^3 from 0 to 5 m/s^2 (slow: the 0.5 Hz filter keeps it)
    a = 0.5 * t
    j = np.full_like(t, 0.5)
    x, y = 3 * t, -t
    res = comfort_check(t, a, j, x, y)
    assert not res["a_lat_ok"] and res["jerk_ok"]
    assert res["worst_abs_a_lat"] == pytest.approx(a[-1])
    assert (res["t_worst_a_lat"], res["x_worst_a_lat"], res["y_worst_a_lat"]) == (t[-1], x[-1], y[-1])
    ok = comfort_check(t, 0.25 * t, j, limits=ComfortLimits(a_lat_max=3.0))
    assert ok["a_lat_ok"]


def test_a_ramp_in_steering_gives_the_closed_form_jerk():
    # a = v^2 tan(gamma)/l with tan(gamma) ramping: jerk = v^2/l * d tan(gamma)/dt
    t = np.arange(0, 30, 0.01)
    v = 10.0
    rate = 0.002  # d tan(gamma)/dt [1/s]
    gamma = np.arctan(rate * t)
    a, j = comfort_signals(t, np.full_like(t, v), gamma, L)
    mid = (t > 5) & (t < 25)
    np.testing.assert_allclose(j[mid], v * v / L * rate, rtol=1e-4)  # filtfilt edge effects decay
    assert comfort_check(t, a, j)["jerk_ok"]


def test_bad_limits_are_one_line_errors():
    with pytest.raises(ParameterError, match="jerk_max"):
        ComfortLimits(jerk_max=0)
