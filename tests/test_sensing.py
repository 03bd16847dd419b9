"""Sensor at A: the injected noise has the configured statistics; latency, sample and
hold, dropouts and reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.params import ParameterError, Sensor
from sumo_pf.core.sensing import SensorModel


def _errors(params: Sensor, n: int, steps: int, dt: float, truth_fn=None):
    """Measured minus true (n, steps, 3) for a truth that moves (ramp in e and theta)."""
    m = SensorModel(params)
    st = m.reset(n)
    out = np.empty((steps, n, 3))
    for k in range(steps):
        t = k * dt
        tr = np.zeros((n, 3)) if truth_fn is None else truth_fn(t, n)
        y, st = m.step(st, tr, t, dt)
        out[k] = y - tr
    return out


def test_white_noise_has_the_configured_mean_sigma_and_no_correlation():
    p = Sensor(noise_e=0.05, noise_heading=math.radians(0.5), noise_kappa=1e-4,
               bias_e=0.02, bias_heading=math.radians(0.1), seed=7)
    n, steps = 400, 250
    err = _errors(p, n, steps, 0.01)
    N = n * steps
    for c, (mean, sig) in enumerate([(0.02, 0.05), (math.radians(0.1), math.radians(0.5)),
                                     (0.0, 1e-4)]):
        x = err[:, :, c].ravel()
        # 5 standard errors of the sample mean and of the sample standard deviation
        assert abs(x.mean() - mean) < 5 * sig / math.sqrt(N)
        assert abs(x.std() - sig) < 5 * sig / math.sqrt(2 * N)
    # white: lag-1 autocorrelation within 5 standard errors of zero
    x = err[:, :, 0] - 0.02
    r1 = np.mean(x[1:] * x[:-1]) / np.mean(x * x)
    assert abs(r1) < 5 / math.sqrt(N)


def test_drift_is_gauss_markov_with_the_configured_sigma_and_correlation_time():
    T, sig, dt = 0.5, 0.1, 0.01
    n, steps = 300, 500
    err = _errors(Sensor(drift_e=sig, drift_time=T, seed=3), n, steps, dt)[:, :, 0]
    # stationary from the start: sigma over all samples
    N_eff = n * steps * dt / (2 * T)  # independent samples of an exponential ACF
    assert abs(err.std() - sig) < 5 * sig / math.sqrt(2 * N_eff)
    assert abs(err.mean()) < 5 * sig / math.sqrt(N_eff)
    for lag_s in (0.25, 0.5, 1.0):
        L = int(round(lag_s / dt))
        rho = np.mean(err[L:] * err[:-L]) / np.mean(err * err)
        assert rho == pytest.approx(math.exp(-lag_s / T), abs=5 / math.sqrt(N_eff))


def test_bandwidth_filter_reduces_white_noise_as_a_first_order_low_pass():
    # discrete first-order filter y += b (x - y), b = 1 - exp(-2 pi f_c dt): the
    # variance of white noise is scaled by b / (2 - b)
    dt, fc, sig = 0.01, 2.0, 0.1
    err = _errors(Sensor(noise_e=sig, bandwidth=fc, seed=11), 300, 400, dt)[100:, :, 0]
    b = 1 - math.exp(-2 * math.pi * fc * dt)
    want = sig * math.sqrt(b / (2 - b))
    assert err.std() == pytest.approx(want, rel=0.05)


@pytest.mark.parametrize("delay, dt", [(0.0123, 0.01), (0.137, 0.02), (0.004, 0.01)])
def test_latency_is_exact_for_any_delay(delay, dt):
    # truth e = 1 + 2 t: the measurement lags by exactly the delay
    err = _errors(Sensor(delay=delay), 1, 40, dt,
                  truth_fn=lambda t, n: np.tile([1 + 2 * t, 0.0, 0.0], (n, 1)))
    k0 = int(math.ceil((delay + dt) / dt)) + 1
    np.testing.assert_allclose(err[k0:, 0, 0], -2 * delay, atol=1e-12)


def test_sample_and_hold_on_its_own_clock():
    # 30 Hz sensor, 0.01 s step: the value delivered at t is the truth at the last
    # sample instant j/30 <= t - delay
    rate, delay, dt = 30.0, 0.005, 0.01
    m = SensorModel(Sensor(rate=rate, delay=delay))
    st = m.reset(1)
    for k in range(60):
        t = k * dt
        y, st = m.step(st, np.array([[1 + t, 0.0, 0.0]]), t, dt)
        if t > 0.1:
            tj = math.floor((t - delay) * rate + 1e-9) / rate
            assert y[0, 0] == pytest.approx(1 + tj, abs=1e-12)


def test_dropouts_hold_the_last_measurement_with_the_configured_statistics():
    rate_d, length, dt = 0.5, 0.2, 0.01
    n, steps = 200, 3000
    m = SensorModel(Sensor(dropout_rate=rate_d, dropout_length=length, seed=5))
    st = m.reset(n)
    held = np.zeros((steps, n), dtype=bool)
    prev = None
    for k in range(steps):
        t = k * dt
        y, st = m.step(st, np.full((n, 3), t), t, dt)
        held[k] = y[:, 0] != t
        if prev is not None:
            # a held value is the previous one
            assert np.all(y[held[k], 0] == prev[held[k]])
        prev = y[:, 0].copy()
    frac = held.mean()
    want = rate_d * length / (1 + rate_d * length)  # two-state Markov chain
    assert frac == pytest.approx(want, rel=0.1)
    # mean length of the held runs
    runs = []
    for j in range(n):
        h = np.r_[False, held[:, j], False].astype(int)
        starts, ends = np.nonzero(np.diff(h) == 1)[0], np.nonzero(np.diff(h) == -1)[0]
        runs.extend((ends - starts) * dt)
    assert np.mean(runs) == pytest.approx(length, rel=0.1)


def test_same_seed_same_noise_other_seed_other_noise():
    p = Sensor(noise_heading=0.01, seed=42)
    a = _errors(p, 3, 50, 0.01)
    b = _errors(p, 3, 50, 0.01)
    c = _errors(Sensor(noise_heading=0.01, seed=43), 3, 50, 0.01)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_pose_mode_noise_on_position_and_heading():
    p = Sensor(mode="pose", noise_e=0.2, noise_heading=0.01, seed=1)
    err = _errors(p, 200, 200, 0.01)
    for c, sig in enumerate((0.2, 0.2, 0.01)):
        assert err[:, :, c].std() == pytest.approx(sig, rel=0.03)


def test_ideal_sensor_is_the_truth_and_bad_input_is_one_line():
    m = SensorModel(Sensor())
    tr = np.array([[0.3, 0.1, 0.002]])
    y, _ = m.step(m.reset(1), tr, 0.0, 0.01)
    np.testing.assert_array_equal(y, tr)
    with pytest.raises(ParameterError, match="sensor rate"):
        Sensor(rate=0)
    with pytest.raises(ParameterError, match="mode"):
        Sensor(mode="lidar")


def test_take_keeps_the_remaining_egos_latency_and_hold():
    m = SensorModel(Sensor(delay=0.023, rate=40.0))
    st = m.reset(3)
    ids = np.arange(3.0)  # each ego's truth is offset by its id
    for k in range(40):
        if k == 15:
            st = st.take(np.array([0, 2]))
            ids = ids[[0, 2]]
        t = k * 0.01
        truth = np.zeros((len(ids), 3))
        truth[:, 0] = 1 + t + ids
        y, st = m.step(st, truth, t, 0.01)
        if t > 0.1:
            tj = math.floor((t - 0.023) * 40.0 + 1e-9) / 40.0
            np.testing.assert_allclose(y[:, 0], 1 + tj + ids, atol=1e-12)
