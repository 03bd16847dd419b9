"""Stability and tracking analysis of the closed loop (paper section ``sec:analysis``).

The reduced linear model (eq. ``lin_model``) about the desired solution
(eq. ``equil_D``) on constant curvature kappa0, its eigenvalues, the Routh-Hurwitz
condition (eq. ``stab_cond_nec_suff``), the curvature-independent conditions of
Proposition ``prop:stab_cond_suff``, the amplification ratio M(omega) from
curvature to lateral deviation and its peak (eq. ``Mag_max``), and a gain check.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import pathlib
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import numpy.typing as npt

from .params import Actuator, Gains, GainSchedule, Limits, Sensor, Vehicle
from .usercache import user_cache_directory

FloatArray = npt.NDArray[np.float64]

_log = logging.getLogger(__name__)

__all__ = [
    "lambdas",
    "linear_model",
    "eigenvalues",
    "routh_hurwitz",
    "prop1_conditions",
    "prop1_k2_bound",
    "amplification",
    "amplification_peak",
    "amplification_peak_grid",
    "stable_mask",
    "k1_recommended",
    "GainReport",
    "check_gains",
    "loop_plant",
    "loop_response",
    "LoopMargins",
    "loop_margins",
    "GainDesign",
    "design_gains",
    "design_schedule",
    "design_speeds",
    "schedule_speeds",
    "DesignedGains",
    "DesignStore",
    "GainDesigner",
    "describe_gains",
    "rate_check",
    "RateCheck",
]


def lambdas(kappa0: float, vehicle: Vehicle) -> tuple[float, float]:
    """lambda1, lambda2 of eq. ``lambda_1_2``."""
    l, d = vehicle.l, vehicle.d
    lam1 = math.sqrt(1.0 - (d * kappa0) ** 2)
    lam2 = 1.0 + (l**2 - d**2) * kappa0**2
    return lam1, lam2


def _lambda3_k(k1: Any, k2: Any, kappa0: float, vehicle: Vehicle) -> Any:
    """lambda3 of eq. ``char_eqn``; k1, k2 may be arrays."""
    lam1, lam2 = lambdas(kappa0, vehicle)
    return lam1 * lam2 * k1 * k2 - vehicle.d * kappa0**2 * lam2 * k1 - vehicle.l * kappa0**2


def _lambda3(gains: Gains, kappa0: float, vehicle: Vehicle) -> float:
    return float(_lambda3_k(gains.k1, gains.k2, kappa0, vehicle))


def stable_mask(k1: npt.ArrayLike, k2: npt.ArrayLike, kappa0: float, vehicle: Vehicle) -> Any:
    """eq. ``stab_cond_nec_suff`` over arrays of gains (e.g. a (k1, k2) grid)."""
    a1, a2 = np.asarray(k1, dtype=float), np.asarray(k2, dtype=float)
    lam1, _ = lambdas(kappa0, vehicle)
    return (a1 * (lam1 + vehicle.d * a2) < 0.0) & (_lambda3_k(a1, a2, kappa0, vehicle) < 0.0)


def amplification_peak_grid(k1: npt.ArrayLike, k2: npt.ArrayLike, kappa0: float, vehicle: Vehicle) -> Any:
    """M_max of eq. ``Mag_max`` over arrays of gains (inf where the denominator vanishes)."""
    a1, a2 = np.asarray(k1, dtype=float), np.asarray(k2, dtype=float)
    lam1, lam2 = lambdas(kappa0, vehicle)
    l, d = vehicle.l, vehicle.d
    lam3 = _lambda3_k(a1, a2, kappa0, vehicle)
    den = np.sqrt(2 * l * (lam3 + np.abs(lam3)) + lam2**2 * a1**2 * (lam1 + d * a2) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, d / lam1 * np.abs(l + d * lam2 * a1) / den, np.inf)


def linear_model(gains: Gains, kappa0: float, vehicle: Vehicle,
                 speed: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, B, C) of eq. ``lin_model``: state (e~, theta~), input dkappa/dt, output e~."""
    lam1, lam2 = lambdas(kappa0, vehicle)
    l, d, V = vehicle.l, vehicle.d, speed
    k1, k2 = gains.k1, gains.k2
    A = np.array(
        [
            [V * d / l * lam2 / lam1 * k1 * k2, V / lam1 * (1.0 + d / l * lam2 * k1)],
            [V / l * (lam2 * k1 * k2 - l / lam1 * kappa0**2), V * lam2 / l * k1],
        ]
    )
    B = np.array([[0.0], [d / lam1]])
    C = np.array([[1.0, 0.0]])
    return A, B, C


def eigenvalues(gains: Gains, kappa0: float, vehicle: Vehicle, speed: float) -> Any:
    """Eigenvalues [1/s] of the reduced linear model."""
    return np.linalg.eigvals(linear_model(gains, kappa0, vehicle, speed)[0])


def routh_hurwitz(gains: Gains, kappa0: float, vehicle: Vehicle) -> dict[str, bool]:
    """The two inequalities of eq. ``stab_cond_nec_suff`` (both needed and sufficient)."""
    lam1, _ = lambdas(kappa0, vehicle)
    return {
        "k1*(lambda1 + d*k2) < 0": gains.k1 * (lam1 + vehicle.d * gains.k2) < 0.0,
        "lambda3 < 0": _lambda3(gains, kappa0, vehicle) < 0.0,
    }


def prop1_k2_bound(vehicle: Vehicle) -> float:
    """k2 lower bound [1/m] of Proposition ``prop:stab_cond_suff`` condition 1."""
    t2 = math.tan(vehicle.gamma_max) ** 2
    return vehicle.d / vehicle.l * t2 / math.sqrt(vehicle.l**2 + vehicle.d**2 * t2)


def prop1_conditions(gains: Gains, vehicle: Vehicle) -> dict[str, bool]:
    """Curvature-independent sufficient conditions of Proposition ``prop:stab_cond_suff``."""
    k1, k2 = gains.k1, gains.k2
    out = {"1: k1 < 0 and k2 > (d/l) tan^2(gmax)/sqrt(l^2 + d^2 tan^2(gmax))":
           k1 < 0 and k2 > prop1_k2_bound(vehicle)}
    out["2: k1 > 0 and k2 < -1/d"] = (
        k1 > 0 and vehicle.d > 0 and k2 < -1.0 / vehicle.d
    )
    return out


def amplification(omega: npt.ArrayLike, gains: Gains, kappa0: float, vehicle: Vehicle, speed: float) -> Any:
    """M(omega) = |G(j omega)|, curvature variation [1/m] to lateral deviation [m]."""
    lam1, lam2 = lambdas(kappa0, vehicle)
    l, d, V = vehicle.l, vehicle.d, speed
    k1, k2 = gains.k1, gains.k2
    lam3 = _lambda3(gains, kappa0, vehicle)
    lam4 = V**2 / (l**2 * lam1**2) * (2 * l * lam3 + lam2**2 * k1**2 * (lam1 + d * k2) ** 2)
    w2 = np.asarray(omega, dtype=float) ** 2
    num = V**2 * d**2 / lam1**4 * (1 + d / l * lam2 * k1) ** 2 * w2
    den = w2**2 + lam4 * w2 + V**4 * lam3**2 / (l**2 * lam1**4)
    return np.sqrt(num / den)


def amplification_peak(gains: Gains, kappa0: float, vehicle: Vehicle, speed: float) -> tuple[float, float]:
    """(M_max [m*m], omega_m [rad/s]) of eq. ``Mag_max``."""
    lam1, lam2 = lambdas(kappa0, vehicle)
    l, d, V = vehicle.l, vehicle.d, speed
    k1, k2 = gains.k1, gains.k2
    lam3 = _lambda3(gains, kappa0, vehicle)
    den = math.sqrt(2 * l * (lam3 + abs(lam3)) + lam2**2 * k1**2 * (lam1 + d * k2) ** 2)
    m_max = d / lam1 * abs(l + d * lam2 * k1) / den if den > 0 else math.inf
    omega_m = V / lam1 * math.sqrt(abs(lam3) / l)
    return m_max, omega_m


def k1_recommended(vehicle: Vehicle) -> float:
    """k1 = -l/d of Claim ``claim:gain_opt`` (M = 0 on straight-ish roads)."""
    return -vehicle.l / vehicle.d if vehicle.d != 0 else -1.0


@dataclass(frozen=True)
class GainReport:
    """Outcome of :func:`check_gains`: ``stable`` over |kappa0| <= kappa_max_checked."""

    stable: bool
    kappa_max_checked: float
    routh_hurwitz: dict[str, bool]
    prop1: dict[str, bool]
    worst_kappa0: float
    suggestion: Gains | None
    messages: tuple[str, ...] = field(default=())
    notes: tuple[str, ...] = field(default=())


def check_gains(
    gains: Gains, vehicle: Vehicle, kappa_max: float | None = None, n: int = 41
) -> GainReport:
    """Check eq. ``stab_cond_nec_suff`` over |kappa0| <= kappa_max (default kappa_bar).

    Proposition 1 is sufficient, not necessary (the paper's own k2 = 0.02 fails it
    yet is stable on every drivable curvature), so only a Routh-Hurwitz violation
    somewhere in the range is reported as unstable; messages name the condition and
    suggest gains that satisfy Proposition 1 condition 1.
    """
    kb = vehicle.kappa_bar
    kmax = kb if kappa_max is None else min(abs(kappa_max), kb)
    kappas = np.linspace(0.0, kmax, n)
    worst = None
    rh0 = routh_hurwitz(gains, 0.0, vehicle)
    for k0 in kappas:
        rh = routh_hurwitz(gains, float(k0), vehicle)
        if not all(rh.values()):
            worst, rh0 = float(k0), rh
            break
    p1 = prop1_conditions(gains, vehicle)
    stable = worst is None
    msgs: list[str] = []
    notes: list[str] = []
    suggestion = None
    if not stable:
        failed = [c for c, ok in rh0.items() if not ok]
        k2_ok = max(gains.k2, 1.5 * prop1_k2_bound(vehicle))
        suggestion = Gains(k1=k1_recommended(vehicle), k2=round(k2_ok, 4))
        msgs.append(
            f"gains k1={gains.k1:g}, k2={gains.k2:g} are unstable at curvature "
            f"kappa0={worst:.4g} 1/m: eq. stab_cond_nec_suff fails ({'; '.join(failed)}). "
            f"Try k1={suggestion.k1:.4g}, k2={suggestion.k2:.4g} "
            "(Proposition 1, condition 1: stable for every curvature)."
        )
    elif not any(p1.values()):
        notes.append(
            f"gains k1={gains.k1:g}, k2={gains.k2:g} are stable for |kappa0| <= {kmax:.4g} 1/m "
            "but satisfy neither condition of Proposition 1 (curvature-independent "
            f"stability); k2 > {prop1_k2_bound(vehicle):.4g} 1/m with k1 < 0 would."
        )
    if stable and gains.k1 > 0:
        msgs.append(
            "k1 > 0 is positive feedback (Remark 1): it saturates and oscillates for large "
            f"initial errors; prefer k1={k1_recommended(vehicle):.4g} with k2 > 0."
        )
    return GainReport(
        stable=stable,
        kappa_max_checked=kmax,
        routh_hurwitz=rh0,
        prop1=p1,
        worst_kappa0=worst if worst is not None else float("nan"),
        suggestion=suggestion,
        messages=tuple(msgs),
        notes=tuple(notes),
    )


# --- Frequency-domain margins of the loop broken at the steering command ------------------

# A loop frequency response: omega [rad/s] -> L(j omega).
_Response = Callable[[npt.NDArray[np.float64]], npt.NDArray[np.complex128]]


def loop_plant(gains: Gains, kappa0: float, vehicle: Vehicle,
               speed: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(A_p, B_p, K): eq. ``EOM_gen_point`` linearised about eq. ``equil_D`` with the
    steering angle as input, state (e~, theta^~), and the linearised feedback
    gamma~ = K x (wrapper slope g'(0) = 1). A_p + B_p K is eq. ``lin_model``'s A.

    A_p = [[0, V/lambda1], [-V kappa0^2/lambda1, 0]],
    B_p = [V d lambda2/(l lambda1), V lambda2/l], K = [k1 k2, k1].
    """
    lam1, lam2 = lambdas(kappa0, vehicle)
    l, d, V = vehicle.l, vehicle.d, float(speed)
    A = np.array([[0.0, V / lam1], [-V * kappa0**2 / lam1, 0.0]])
    B = np.array([V * d * lam2 / (l * lam1), V * lam2 / l])
    K = np.array([gains.k1 * gains.k2, gains.k1])
    return A, B, K


def _zoh(omega: npt.NDArray[np.float64], period: float | None) -> npt.NDArray[np.complex128]:
    """Frequency response of a sample-and-hold of ``period`` [s] (fundamental only):
    exp(-j w T/2) sin(w T/2)/(w T/2)."""
    if not period:
        return np.ones_like(omega, dtype=complex)
    x = omega * period / 2.0
    h: npt.NDArray[np.complex128] = np.sinc(x / np.pi) * np.exp(-1j * x)
    return h


def loop_response(omega: npt.ArrayLike, gains: Gains, vehicle: Vehicle, speed: float, kappa0: float = 0.0,
                  actuator: Actuator = Actuator(), sensor: Sensor = Sensor(),
                  dt: float | None = None, delay: float = 0.0) -> npt.NDArray[np.complex128]:
    """Loop transfer L(j omega) broken at the steering command (negative-feedback
    convention: the loop is 1 + L), omega [rad/s]:

    L = -K (j w I - A_p)^-1 B_p * lag * H_step * H_sensor * F_sensor * exp(-j w delay)

    lag = 1/(1 + j w steer_tau); H_step: the hold of the step dt (None: continuous
    time); H_sensor: the sensor's sample-and-hold at 1/rate; F_sensor: its first-order
    bandwidth filter. ``delay`` [s] is the dead time included (0: the loop "without
    added delay"; the configured one is actuator.steer_delay + sensor.delay). The rate
    limit is a nonlinearity and not in L.
    """
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    A, B, K = loop_plant(gains, kappa0, vehicle, speed)
    s = 1j * w
    # (sI - A)^-1 B for a 2x2 A, closed form.
    det = (s - A[0, 0]) * (s - A[1, 1]) - A[0, 1] * A[1, 0]
    x0 = ((s - A[1, 1]) * B[0] + A[0, 1] * B[1]) / det
    x1 = (A[1, 0] * B[0] + (s - A[0, 0]) * B[1]) / det
    L = -(K[0] * x0 + K[1] * x1)
    L = L / (1.0 + s * actuator.steer_tau)
    L = L * _zoh(w, dt)
    if sensor.rate is not None:
        L = L * _zoh(w, 1.0 / sensor.rate)
    if sensor.bandwidth is not None:
        L = L / (1.0 + s / (2.0 * math.pi * sensor.bandwidth))
    out: npt.NDArray[np.complex128] = L * np.exp(-s * delay)
    return out


@dataclass(frozen=True)
class LoopMargins:
    """Margins of the loop broken at the steering command.

    crossover_rad_s: gain crossover |L| = 1 [rad/s] (the one setting the delay margin);
    phase_margin_deg [deg]; delay_margin_s: the added dead time that makes the loop
    unstable [s] (0 when it already is); configured_delay_s: steer_delay + sensor delay;
    stable_with_delay: the verdict for the configured delay; crossover / phase margin
    with the configured delay included; nominally_stable: closed loop without delay,
    lag or holds (eq. ``stab_cond_nec_suff``).
    """

    crossover_rad_s: float
    phase_margin_deg: float
    delay_margin_s: float
    configured_delay_s: float
    stable_with_delay: bool
    crossover_with_delay_rad_s: float
    phase_margin_with_delay_deg: float
    nominally_stable: bool

    def as_dict(self) -> dict[str, Any]:
        return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v))
                for k, v in self.__dict__.items()}


def _crossings(fn: _Response, w_lo: float = 1e-3, w_hi: float = 1e4, n: int = 1400) -> list[float]:
    """Frequencies where |L| crosses 1 (log grid, refined with brentq)."""
    from scipy.optimize import brentq

    w = np.logspace(math.log10(w_lo), math.log10(w_hi), n)
    g = np.log(np.abs(fn(w)))
    out = []
    for i in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]:
        out.append(float(brentq(lambda x: math.log(abs(fn(np.array([x]))[0])), w[i], w[i + 1],
                                xtol=1e-12, rtol=1e-12)))
    return out


def _margin(fn: _Response) -> tuple[float, float, float]:
    """(crossover, phase margin [rad], delay margin [s]) over all gain crossovers."""
    best = (math.nan, math.nan, math.inf)
    for wc in _crossings(fn):
        pm = float(np.angle(-fn(np.array([wc]))[0]))  # angle from -1, in (-pi, pi]
        dm = pm / wc if pm > 0 else 0.0
        if dm < best[2]:
            best = (wc, pm, dm)
    return best


def loop_margins(gains: Gains, vehicle: Vehicle, speed: float, kappa0: float = 0.0,
                 actuator: Actuator = Actuator(), sensor: Sensor = Sensor(),
                 dt: float | None = None) -> LoopMargins:
    """Crossover, phase margin and delay margin of :func:`loop_response` (computed
    exactly on the frequency response: the delays and holds are not approximated),
    and the verdict for the configured delay (steer_delay + sensor delay).

    The phase and delay margins assume the closed loop without delay is stable (it is
    checked: ``nominally_stable``; when it is not, the delay margin is 0).
    """
    tau_c = actuator.steer_delay + sensor.delay
    stable0 = bool(all(routh_hurwitz(gains, kappa0, vehicle).values()))

    def base(w: npt.NDArray[np.float64]) -> npt.NDArray[np.complex128]:
        return loop_response(w, gains, vehicle, speed, kappa0, actuator, sensor, dt, 0.0)

    def delayed(w: npt.NDArray[np.float64]) -> npt.NDArray[np.complex128]:
        return loop_response(w, gains, vehicle, speed, kappa0, actuator, sensor, dt, tau_c)

    wc, pm, dm = _margin(base)
    wcd, pmd, dmd = _margin(delayed)
    if not stable0:
        dm = 0.0
    return LoopMargins(
        crossover_rad_s=wc, phase_margin_deg=math.degrees(pm),
        delay_margin_s=dm if math.isfinite(dm) else math.inf,
        configured_delay_s=tau_c,
        stable_with_delay=bool(stable0 and tau_c < dm and dmd > 0.0),
        crossover_with_delay_rad_s=wcd, phase_margin_with_delay_deg=math.degrees(pmd),
        nominally_stable=stable0,
    )


@dataclass(frozen=True)
class GainDesign:
    """Outcome of :func:`design_gains`. gains: the chosen pair; feasible: every
    constraint holds; crossover_min_rad_s: the lowest crossover over the speeds (the
    bandwidth maximised); delay_margin_min_s: the smallest delay margin over the
    speeds; required_delay_margin_s; claim2: k1 = -l/d was kept; notes."""

    gains: Gains
    feasible: bool
    crossover_min_rad_s: float
    delay_margin_min_s: float
    required_delay_margin_s: float
    phase_margin_min_deg: float
    speeds: tuple[float, ...]
    claim2: bool
    notes: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict[str, Any]:
        return {"k1": self.gains.k1, "k2": self.gains.k2, "feasible": self.feasible,
                "crossover_min_rad_s": self.crossover_min_rad_s,
                "delay_margin_min_s": self.delay_margin_min_s,
                "required_delay_margin_s": self.required_delay_margin_s,
                "phase_margin_min_deg": self.phase_margin_min_deg,
                "speeds": list(self.speeds), "claim2_k1": self.claim2, "notes": list(self.notes)}


def design_gains(vehicle: Vehicle, speeds: npt.ArrayLike = (20.0,), actuator: Actuator = Actuator(),
                 sensor: Sensor = Sensor(), dt: float | None = 0.01, *,
                 headroom: float = 2.0, min_delay_margin_s: float = 0.1,
                 min_phase_margin_deg: float = 30.0, k2_max: float = 1.0,
                 n_k2: int = 16) -> GainDesign:
    """Choose (k1, k2) for ``vehicle`` over ``speeds`` [m/s] with the configured delays.

    Constraints, at every speed: Proposition 1 condition 1 (k1 < 0, k2 above its bound,
    with 5 % headroom: stable on every constant curvature); delay margin of the loop
    (lag and holds included, :func:`loop_margins`) >= max(headroom x (steer_delay +
    sensor delay), min_delay_margin_s) (the floor keeps a design for an ideal actuator
    robust to unmodelled delay); phase margin of that loop >= min_phase_margin_deg
    (damping; with the delay margin at 2x the delay, the phase margin left with the
    delay is about half of it). Claim 2's k1 = -l/d (no curvature-to-deviation
    amplification) is kept when some k2 meets them; otherwise |k1| is lowered until one
    does. Among the k2 that pass, the highest bandwidth: the largest lowest-over-speeds
    crossover. The rate limit is not in the linear analysis.
    """
    speeds = tuple(float(v) for v in np.atleast_1d(speeds))
    if not speeds or min(speeds) <= 0:
        raise ValueError("design speeds must be > 0 m/s")
    tau_c = actuator.steer_delay + sensor.delay
    need = max(headroom * tau_c, min_delay_margin_s)
    k2_lo = 1.05 * prop1_k2_bound(vehicle)
    if k2_lo >= k2_max:
        k2_max = 10.0 * k2_lo
    k2s = np.geomspace(k2_lo, k2_max, n_k2)
    k1_claim = k1_recommended(vehicle)

    def margins(g: Gains) -> npt.NDArray[np.float64]:
        out = []
        for v in speeds:
            def response(w: npt.NDArray[np.float64], v: float = v) -> npt.NDArray[np.complex128]:
                return loop_response(w, g, vehicle, v, 0.0, actuator, sensor, dt, 0.0)

            wc, pm, dm = _margin(response)
            out.append((wc, math.degrees(pm), dm))
        return np.array(out)

    best = None
    for f in np.geomspace(1.0, 0.03, 25):
        k1 = k1_claim * f
        for k2 in k2s:
            g = Gains(float(k1), float(k2))
            ms = margins(g)
            wc, pm, dm = ms[:, 0].min(), ms[:, 1].min(), ms[:, 2].min()
            if dm >= need and pm >= min_phase_margin_deg:
                if best is None or wc > best[0]:
                    best = (wc, g, dm, pm)
        if best is not None:
            wc, g, dm, pm = best
            notes = () if f == 1.0 else (
                f"k1 = -l/d = {k1_claim:.4g} leaves no k2 with a {need:.3g} s delay margin and "
                f"a {min_phase_margin_deg:g} deg phase margin; |k1| lowered to {abs(g.k1):.4g}",)
            return GainDesign(g, True, float(wc), float(dm), need, float(pm), speeds,
                              bool(f == 1.0), notes)
    g = Gains(k1_claim * 0.03, float(k2_lo))
    ms = margins(g)
    return GainDesign(g, False, float(ms[:, 0].min()), float(ms[:, 2].min()), need,
                      float(ms[:, 1].min()), speeds, False,
                      (f"no gains reach a {need:.3g} s delay margin over speeds {speeds} m/s: "
                       "shorten the delays or lower the speed range",))


def design_speeds(v_top: float, n: int = 4) -> tuple[float, ...]:
    """The speeds [m/s] a fixed design must serve for an ego reaching ``v_top``: n
    geometrically spaced from v_top/4 to v_top (the delay margin binds at the top, the
    bandwidth maximised is the lowest one)."""
    v = float(v_top)
    if not v > 0:
        raise ValueError(f"design top speed must be > 0 m/s, got {v:g}")
    return tuple(float(x) for x in np.geomspace(v / 4.0, v, n))


def schedule_speeds(v_top: float, step: float = 2.5) -> tuple[float, ...]:
    """The grid [m/s] of a speed schedule up to ``v_top``: step, 2 step, ... , the first
    grid speed >= v_top (so the top speed is covered by a design at or above it)."""
    n = max(int(math.ceil(float(v_top) / step - 1e-9)), 1)
    return tuple(step * (i + 1) for i in range(n))


def design_schedule(vehicle: Vehicle, speeds: npt.ArrayLike, actuator: Actuator = Actuator(),
                    sensor: Sensor = Sensor(), dt: float | None = 0.01,
                    **design: Any) -> tuple[GainSchedule, tuple[GainDesign, ...]]:
    """Gains scheduled on the speed: :func:`design_gains` at each grid speed alone (same
    constraints: Claim 2, Proposition 1, the delay-margin headroom); between grid speeds
    the design of the grid speed at or above (:class:`~sumo_pf.core.params.GainSchedule`),
    so the margins required hold at every speed of the grid's range, not only on it.
    Returns the schedule and the design of every grid speed (so at a grid speed the
    schedule's gains are that speed's design)."""
    grid = tuple(float(v) for v in np.atleast_1d(speeds))
    designs = tuple(design_gains(vehicle, (v,), actuator, sensor, dt, **design) for v in grid)
    sched = GainSchedule(grid, tuple(d.gains.k1 for d in designs), tuple(d.gains.k2 for d in designs))
    return sched, designs


@dataclass(frozen=True)
class DesignedGains:
    """A request, resolved per ego when it is admitted: gains from :func:`design_gains`
    for the ego's vehicle, its top speed (its route's speed envelope) and its configured
    actuator/sensor delays at the run's step; ``scheduled``: a :func:`design_schedule` over
    :func:`schedule_speeds` instead (gains following the current speed)."""

    scheduled: bool = False

    @property
    def label(self) -> str:
        return "scheduled" if self.scheduled else "designed"


def describe_gains(gains: "Gains | GainSchedule", origin: str = "") -> str:
    """A short human-readable account of gains (for summaries and tables)."""
    head = f"{origin} " if origin else ""
    if isinstance(gains, GainSchedule):
        return (f"{head}k1 {gains.k1[0]:.3g}..{gains.k1[-1]:.3g}, k2 {gains.k2[0]:.3g}..{gains.k2[-1]:.3g} "
                f"over {gains.speeds[0]:g}-{gains.speeds[-1]:g} m/s").strip()
    return f"{head}k1={gains.k1:.4g} k2={gains.k2:.4g}"



class DesignStore:
    """Designs kept on disk, one JSON file per distinct input, so a run whose ego was
    designed before (same vehicle, speeds, actuator, sensor, step and design options)
    reads the result instead of searching again. The key is a SHA-256 of the inputs'
    exact reprs (floats to the last digit) and of a version: the source of this module
    and of ``params`` and the numpy and scipy versions, so any change to the design
    code, the parameter types or the libraries gives new keys (stale files are never
    read). A stored design is the computed one, floats round-tripped exactly by JSON
    (``float.__repr__``). Unreadable or foreign files are ignored (designed again);
    a directory that cannot be written leaves the design uncached (logged)."""

    def __init__(self, directory: "str | os.PathLike[str]") -> None:
        self.directory = pathlib.Path(directory)

    @classmethod
    def default(cls) -> "DesignStore | None":
        """The user cache directory: ``$SUMO_PF_CACHE_DIR`` (empty or ``off``: no store),
        else ``$XDG_CACHE_HOME/sumo_pf`` or ``~/.cache/sumo_pf``; under it ``gain-designs``."""
        directory = user_cache_directory("gain-designs")
        return None if directory is None else cls(directory)

    @staticmethod
    def _version() -> str:
        import scipy  # loaded already in a run (its path was built with it)

        h = hashlib.sha256()
        for mod in (__file__, os.path.join(os.path.dirname(__file__), "params.py")):
            with open(mod, "rb") as fh:
                h.update(fh.read())
        h.update(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
        return h.hexdigest()

    def key(self, vehicle: Vehicle, speeds: tuple[float, ...], actuator: Actuator, sensor: Sensor,
            dt: float | None, options: dict[str, Any]) -> str:
        """The file key of a :func:`design_gains` call (its inputs' reprs and the version)."""
        text = repr((self._version(), vehicle, tuple(float(v) for v in speeds), actuator, sensor,
                     None if dt is None else float(dt), sorted(options.items())))
        return hashlib.sha256(text.encode()).hexdigest()

    def get(self, key: str) -> GainDesign | None:
        """The stored design of ``key``, or None (none stored, or unreadable)."""
        f = self.directory / f"{key}.json"
        try:
            with open(f, encoding="utf-8") as fh:
                d = json.load(fh)
            if d.get("key") != key:
                return None
            return GainDesign(Gains(float(d["k1"]), float(d["k2"])), bool(d["feasible"]),
                              float(d["crossover_min_rad_s"]), float(d["delay_margin_min_s"]),
                              float(d["required_delay_margin_s"]), float(d["phase_margin_min_deg"]),
                              tuple(float(v) for v in d["speeds"]), bool(d["claim2_k1"]),
                              tuple(str(n) for n in d["notes"]))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            _log.debug("gain design store: %s unreadable (%s): designing again", f, exc)
            return None

    def put(self, key: str, design: GainDesign) -> None:
        """Store ``design`` under ``key`` (atomically; a failure is logged, not raised)."""
        f = self.directory / f"{key}.json"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            tmp = f.with_suffix(f".{os.getpid()}.tmp")
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump({"key": key, **design.as_dict()}, fh)
            os.replace(tmp, f)
        except OSError as exc:
            _log.debug("gain design store: cannot write %s (%s)", f, exc)

    def design(self, vehicle: Vehicle, speeds: npt.ArrayLike, actuator: Actuator = Actuator(),
               sensor: Sensor = Sensor(), dt: float | None = 0.01, **options: Any) -> GainDesign:
        """:func:`design_gains` with the same arguments, read from the store when it holds it."""
        sp = tuple(float(v) for v in np.atleast_1d(speeds))
        try:
            key = self.key(vehicle, sp, actuator, sensor, dt, options)
        except OSError as exc:  # the version's sources unreadable (e.g. a zipped install): no store
            _log.debug("gain design store: no version key (%s): designing without it", exc)
            return design_gains(vehicle, sp, actuator, sensor, dt, **options)
        hit = self.get(key)
        if hit is not None:
            return hit
        d = design_gains(vehicle, sp, actuator, sensor, dt, **options)
        self.put(key, d)
        return d


class GainDesigner:
    """Designs gains for egos and remembers each design (a run designs once per distinct
    (vehicle, actuator, sensor, step, top speed)). The top speed is rounded up to
    ``speed_step`` [m/s]: a design over a slightly wider range is the conservative one.
    Infeasible designs are reported through ``warnings`` (the best gains found are used).
    ``store``: a :class:`DesignStore` that keeps the designs across runs (None: none)."""

    def __init__(self, speed_step: float = 1.0, schedule_step: float = 2.5,
                 store: DesignStore | None = None) -> None:
        self.speed_step = float(speed_step)
        self.schedule_step = float(schedule_step)
        self.store = store
        self._cache: dict[tuple[Any, ...], tuple[Gains | GainSchedule, tuple[GainDesign, ...]]] = {}

    def top_speed(self, v_max: float) -> float:
        """``v_max`` [m/s] rounded up to the designer's speed step (at least one step)."""
        v = float(v_max) if math.isfinite(v_max) and v_max > 0 else self.speed_step
        return max(math.ceil(v / self.speed_step - 1e-9), 1) * self.speed_step

    def resolve(self, request: DesignedGains, vehicle: Vehicle, actuator: Actuator, sensor: Sensor,
                dt: float | None, v_max: float) -> tuple["Gains | GainSchedule", tuple[GainDesign, ...]]:
        """The gains of ``request`` for an ego reaching ``v_max`` [m/s], and the design(s)."""
        import warnings

        v_top = self.top_speed(v_max)
        key = (request.scheduled, vehicle, actuator, sensor, dt, v_top)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        out: tuple[Gains | GainSchedule, tuple[GainDesign, ...]]
        design = design_gains if self.store is None else self.store.design
        if request.scheduled:
            grid = schedule_speeds(v_top, self.schedule_step)
            designs = tuple(design(vehicle, (v,), actuator, sensor, dt) for v in grid)
            out = (GainSchedule(grid, tuple(d.gains.k1 for d in designs), tuple(d.gains.k2 for d in designs)),
                   designs)
        else:
            d = design(vehicle, design_speeds(v_top), actuator, sensor, dt)
            out = (d.gains, (d,))
        for d in out[1]:
            if not d.feasible:
                warnings.warn(f"gain design: {'; '.join(d.notes)}", stacklevel=2)
        self._cache[key] = out
        return out


@dataclass(frozen=True)
class RateCheck:
    """The steering rate the linear loop commands, against the actuator's rate limit.

    The rate limit is a nonlinearity and not in :func:`loop_response`; the loop is linear
    only while the commanded rate stays below it. For a lateral step of ``e_step_m`` [m]
    (an initial offset of A, the loop's typical disturbance) the linear closed loop (lag
    included; a delay only shifts the response in time) commands a peak wheel-angle rate
    ``rate_rad_s`` [rad/s]; being linear, the rate scales with the step, so the limit
    ``limit_rad_s`` starts acting for steps above ``e_onset_m`` [m] (inf: no limit).
    The wrapper (eq. ``satfunction``) bounds the feedback angle by gamma_sat(V), so the
    rate is also at most ``wrapper_bound_rad_s`` = 2 gamma_sat / max(tau, dt) however
    large the error: when that is below the limit, the limit never acts on a straight
    path (``e_onset_m`` = inf). ``within``: the step stays in the linear range."""

    e_step_m: float
    speed: float
    rate_rad_s: float
    limit_rad_s: float
    e_onset_m: float
    within: bool
    wrapper_bound_rad_s: float = math.inf

    def as_dict(self) -> dict[str, Any]:
        return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else float(v)) for k, v in self.__dict__.items()}


def rate_check(gains: Gains, vehicle: Vehicle, speed: float, actuator: Actuator = Actuator(),
               e_step: float = 0.1, dt: float | None = 0.01, limits: Limits = Limits()) -> RateCheck:
    """:class:`RateCheck` of the loop linearised on a straight path at ``speed`` [m/s].

    With a lag tau the wheel angle's rate is (gamma_cmd - gamma)/tau, finite at the step;
    without one the command jumps by k1 k2 e_step at the step, i.e. a rate of that jump
    over the step ``dt`` (the actuator's rate limit then acts on the first step whatever
    the gains). The peak over the response is taken on a fine grid of the exact
    (matrix-exponential) solution."""
    from scipy.linalg import expm

    A, B, K = loop_plant(gains, 0.0, vehicle, speed)
    tau = actuator.steer_tau
    if tau > 0:
        Acl = np.array([[A[0, 0], A[0, 1], B[0]], [A[1, 0], A[1, 1], B[1]],
                        [K[0] / tau, K[1] / tau, -1.0 / tau]])
        x0 = np.array([e_step, 0.0, 0.0])
        c_rate = np.array([K[0] / tau, K[1] / tau, -1.0 / tau])
        jump = 0.0
    else:
        Acl = A + np.outer(B, K)
        x0 = np.array([e_step, 0.0])
        c_rate = K @ Acl
        jump = abs(float(K @ x0)) / dt if dt else math.inf
    slowest = float(np.min(np.abs(np.linalg.eigvals(Acl).real)))
    horizon = 8.0 / max(slowest, 1e-3)
    t = np.linspace(0.0, horizon, 4001)
    step_m = expm(Acl * (t[1] - t[0]))
    x = x0.copy()
    peak = 0.0
    for _ in t:
        peak = max(peak, abs(float(c_rate @ x)))
        x = step_m @ x
    rate = max(peak, jump)
    lim = float(actuator.steer_rate_max)
    g_sat = math.atan(limits.a_lat_max * vehicle.l / max(speed, 1e-6) ** 2)
    g_sat = min(vehicle.gamma_max, g_sat)
    t_min = max(tau, dt or 0.0)
    bound = 2.0 * g_sat / t_min if t_min > 0 else math.inf
    onset = math.inf if not math.isfinite(lim) or bound <= lim else (e_step * lim / rate if rate > 0 else math.inf)
    return RateCheck(float(e_step), float(speed), rate, lim, onset, bool(rate <= lim or bound <= lim), bound)
