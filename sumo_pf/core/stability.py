"""Stability and tracking analysis of the closed loop (paper section ``sec:analysis``).

The reduced linear model (eq. ``lin_model``) about the desired solution
(eq. ``equil_D``) on constant curvature kappa0, its eigenvalues, the Routh-Hurwitz
condition (eq. ``stab_cond_nec_suff``), the curvature-independent conditions of
Proposition ``prop:stab_cond_suff``, the amplification ratio M(omega) from
curvature to lateral deviation and its peak (eq. ``Mag_max``), and a gain check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .params import Gains, Vehicle

FloatArray = npt.NDArray[np.float64]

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
