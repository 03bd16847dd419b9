"""The sensor at point A: what the controller measures instead of the truth.

Each sample, taken on the sensor's own clock (t_j = j / rate, independent of the
simulation step; a sample every step when rate is None), goes through

    truth(t_j)  (linear interpolation of the truth history between steps)
    + bias + drift (first-order Gauss-Markov, exact discretisation over the sample gap)
    + white Gaussian noise (one independent draw per sample)
    -> first-order low-pass of the sensor's bandwidth (exact for a held input)
    -> dropout (a two-state Markov chain: starts at dropout_rate [1/s], mean length
       dropout_length [s]; a sample lost in a dropout is not delivered)
    -> delivered ``delay`` seconds later; the controller holds the last delivered value.

With rate None the delivered stream is read at t - delay by linear interpolation
between samples, so any latency is exact; with a rate the samples are discrete
packets, held until the next one is delivered (sample and hold). Before the first
sample is due, the sensor reports as if the ego had driven steadily before t0.

Two modes (``Sensor.mode``): "lane", channels (e [m], theta [rad], kappa [1/m]) of a
lane camera at A; "pose", channels (x [m], y [m], psi [rad]) of A, to be projected
on the path by the caller (bias and drift on "e" act sideways in the vehicle frame).

Gymnasium-like: ``reset(n) -> state``, ``step(state, truth, t, dt) -> (measured, state)``
with truth and measured of shape (n, 3). The numpy Generator lives in the state and
is advanced by ``step``: the same seed gives the same run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from .model import wrap_angle
from .params import ParameterError, Sensor

__all__ = ["SensorState", "SensorModel", "LANE_CHANNELS", "POSE_CHANNELS"]

LANE_CHANNELS: tuple[str, ...] = ("e", "theta", "kappa")
POSE_CHANNELS: tuple[str, ...] = ("x", "y", "psi")
_ANGLE = {"lane": (False, True, False), "pose": (False, False, True)}


@dataclass(frozen=True)
class SensorState:
    """rng: the noise Generator; hist_t (m,), hist_x (m, n, 3): truth history;
    next_j: index of the next sample instant (rate mode); last_ts: time of the last
    sample [s]; drift (n, 2): Gauss-Markov drift of (e, heading); filt (n, 3): the
    low-pass output; out_t (q,), out_x (q, n, 3), out_ok (q, n): processed samples
    waiting for delivery; dropout (n,): in a dropout now; held (n, 3): last delivered."""

    rng: np.random.Generator
    hist_t: np.ndarray
    hist_x: np.ndarray
    next_j: int
    last_ts: float
    drift: np.ndarray
    filt: np.ndarray | None
    out_t: np.ndarray
    out_x: np.ndarray
    out_ok: np.ndarray
    dropout: np.ndarray
    held: np.ndarray | None

    def take(self, idx: npt.NDArray[np.intp] | npt.NDArray[np.bool_]) -> "SensorState":
        """The state of the egos ``idx`` (an index array or boolean mask): egos that left.
        The Generator is shared, so the kept egos' noise differs from a run without them."""
        return replace(self, hist_x=self.hist_x[:, idx], drift=self.drift[idx],
                       filt=None if self.filt is None else self.filt[idx],
                       out_x=self.out_x[:, idx], out_ok=self.out_ok[:, idx],
                       dropout=self.dropout[idx],
                       held=None if self.held is None else self.held[idx])


def _interp(t_hist: npt.NDArray[np.float64], x_hist: npt.NDArray[np.float64], tq: float,
            angle_mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """Truth at tq by linear interpolation (angles along the short way)."""
    i = int(np.searchsorted(t_hist, tq, side="right")) - 1
    i = min(max(i, 0), len(t_hist) - 1)
    if i == len(t_hist) - 1 or t_hist[i] == tq:
        now: npt.NDArray[np.float64] = x_hist[i].copy()
        return now
    f = (tq - t_hist[i]) / (t_hist[i + 1] - t_hist[i])
    a, b = x_hist[i], x_hist[i + 1]
    diff = b - a
    diff[:, angle_mask] = wrap_angle(diff[:, angle_mask])
    out: npt.NDArray[np.float64] = a + f * diff
    return out


@dataclass(frozen=True)
class SensorModel:
    """The sensor of n egos sharing ``params``."""

    params: Sensor

    @property
    def ideal(self) -> bool:
        return self.params.ideal

    @property
    def channels(self) -> tuple[str, ...]:
        return LANE_CHANNELS if self.params.mode == "lane" else POSE_CHANNELS

    def reset(self, n: int) -> SensorState:
        p = self.params
        rng = np.random.default_rng(p.seed)
        drift = rng.standard_normal((n, 2)) * np.array([p.drift_e, p.drift_heading])
        empty = np.empty((0, n, 3))
        return SensorState(rng=rng, hist_t=np.empty(0), hist_x=empty, next_j=0,
                           last_ts=math.nan, drift=drift, filt=None, out_t=np.empty(0),
                           out_x=empty, out_ok=np.empty((0, n), dtype=bool),
                           dropout=np.zeros(n, dtype=bool), held=None)

    # -- one sample -------------------------------------------------------------------
    def _sample(self, st: SensorState, x: np.ndarray,
                gap: float) -> tuple[SensorState, np.ndarray, npt.NDArray[np.bool_]]:
        """Corrupt the true sample x (n, 3) taken ``gap`` [s] after the previous one."""
        p = self.params
        rng = st.rng
        n = x.shape[0]
        if math.isfinite(gap) and gap > 0:
            a = math.exp(-gap / p.drift_time)
            sig = np.array([p.drift_e, p.drift_heading]) * math.sqrt(1.0 - a * a)
            drift = a * st.drift + sig * rng.standard_normal((n, 2))
        else:
            drift = st.drift
        err_e = p.bias_e + drift[:, 0]
        err_h = p.bias_heading + drift[:, 1]
        y = x.copy()
        if p.mode == "lane":
            sig = np.array([p.noise_e, p.noise_heading, p.noise_kappa])
            y[:, 0] += err_e
            y[:, 1] += err_h
        else:
            sig = np.array([p.noise_e, p.noise_e, p.noise_heading])
            psi = x[:, 2]
            y[:, 0] -= err_e * np.sin(psi)
            y[:, 1] += err_e * np.cos(psi)
            y[:, 2] += err_h
        if sig.any():
            y = y + sig * rng.standard_normal((n, 3))
        amask = np.array(_ANGLE[p.mode])
        filt = st.filt
        if p.bandwidth is None or filt is None or not (math.isfinite(gap) and gap > 0):
            filt = y
        else:
            b = 1.0 - math.exp(-2.0 * math.pi * p.bandwidth * gap)
            diff = y - filt
            diff[:, amask] = wrap_angle(diff[:, amask])
            filt = filt + b * diff
        filt = filt.copy()
        filt[:, amask] = wrap_angle(filt[:, amask])
        drop = st.dropout
        if p.dropout_rate > 0.0 and math.isfinite(gap) and gap > 0:
            u = rng.random(n)
            leave = u < 1.0 - math.exp(-gap / p.dropout_length)
            enter = u < 1.0 - math.exp(-gap * p.dropout_rate)
            drop = np.where(drop, ~leave, enter)
        return replace(st, drift=drift, filt=filt, dropout=drop), filt, ~drop

    def step(self, state: SensorState, truth: npt.ArrayLike, t: float, dt: float
             ) -> tuple[np.ndarray, SensorState]:
        """Take the truth (n, 3) at time t [s]; return what is measured at t."""
        p = self.params
        x = np.array(truth, dtype=float, copy=True)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ParameterError(f"sensor truth must have shape (n, 3), got {x.shape}")
        if p.ideal:
            return x, state
        amask = np.array(_ANGLE[p.mode])
        st = state
        period = 1.0 / p.rate if p.rate is not None else dt
        if st.hist_t.size == 0:
            # Steady driving before t0: a constant truth back to the first needed sample.
            t_pre = t - p.delay - 2.0 * period - dt
            st = replace(st, hist_t=np.array([t_pre]), hist_x=x[None].copy(),
                         next_j=(math.ceil(t_pre * p.rate) if p.rate is not None else 0))
            if p.rate is None:
                st, y, ok = self._sample(st, x, math.nan)
                st = replace(st, out_t=np.array([t_pre]), out_x=y[None], out_ok=ok[None],
                             last_ts=t_pre)
        elif t <= st.hist_t[-1]:
            raise ParameterError(f"sensor time must increase: got t={t:g} s after "
                                 f"{st.hist_t[-1]:g} s")
        st = replace(st, hist_t=np.append(st.hist_t, t),
                     hist_x=np.concatenate([st.hist_x, x[None]], axis=0))
        # Samples taken up to now.
        times: list[float] = []
        if p.rate is None:
            times.append(t)
            j_next = st.next_j
        else:
            j_next = st.next_j
            while j_next / p.rate <= t + 1e-12:
                times.append(j_next / p.rate)
                j_next += 1
        new_t, new_x, new_ok = [], [], []
        for ts in times:
            xs = _interp(st.hist_t, st.hist_x, ts, amask)
            gap = ts - st.last_ts if math.isfinite(st.last_ts) else math.nan
            st, y, ok = self._sample(st, xs, gap)
            st = replace(st, last_ts=ts)
            new_t.append(ts)
            new_x.append(y)
            new_ok.append(ok)
        if new_t:
            st = replace(st, out_t=np.append(st.out_t, new_t),
                         out_x=np.concatenate([st.out_x, np.array(new_x)], axis=0),
                         out_ok=np.concatenate([st.out_ok, np.array(new_ok)], axis=0),
                         next_j=j_next)
        # Deliver what is due at t.
        tq = t - p.delay
        i = int(np.searchsorted(st.out_t, tq + 1e-12, side="right")) - 1
        held = st.held
        if i >= 0:
            if p.rate is None and i + 1 < len(st.out_t) and st.out_t[i] < tq:
                f = (tq - st.out_t[i]) / (st.out_t[i + 1] - st.out_t[i])
                a, b = st.out_x[i], st.out_x[i + 1]
                diff = b - a
                diff[:, amask] = wrap_angle(diff[:, amask])
                val = a + f * diff
                ok = st.out_ok[i] & st.out_ok[i + 1]
            else:
                val, ok = st.out_x[i], st.out_ok[i]
            if held is None:
                held = val.copy()
            else:
                held = np.where(ok[:, None], val, held)
            # Keep the sample at i (next interpolation) and everything after it.
            st = replace(st, out_t=st.out_t[i:], out_x=st.out_x[i:], out_ok=st.out_ok[i:])
        elif held is None:
            held = x.copy()
        held = held.copy()
        held[:, amask] = wrap_angle(held[:, amask])
        # Truth history: keep what a later sample instant can still need.
        t_keep = min(tq - 2.0 * period, st.last_ts if math.isfinite(st.last_ts) else tq)
        k = max(int(np.searchsorted(st.hist_t, t_keep, side="right")) - 1, 0)
        st = replace(st, hist_t=st.hist_t[k:], hist_x=st.hist_x[k:], held=held)
        return held.copy(), st
