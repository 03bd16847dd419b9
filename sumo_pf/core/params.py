"""Parameters: frozen dataclasses validated on construction.

SI units and radians throughout. Defaults are the paper's Table ``tab:veh_param``
(a Kia Soul 2016).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

__all__ = ["ParameterError", "Vehicle", "Gains", "Limits", "Scenario", "finite_number", "positive_number"]


class ParameterError(ValueError):
    """A parameter is outside its valid range; the message names it and the fix."""


def finite_number(name: str, value: float, error: type[ValueError] = ParameterError) -> float:
    """``value`` as a finite float, else ``error`` naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise error(f"{name} must be finite, got {value!r}")
    return v


def positive_number(name: str, value: float, unit: str = "",
                    error: type[ValueError] = ParameterError) -> float:
    """``value`` as a finite float > 0, else ``error`` naming ``name`` and its unit."""
    v = finite_number(name, value, error)
    if v <= 0.0:
        raise error(f"{name} must be > 0{' ' + unit if unit else ''}, got {v:g}")
    return v



@dataclass(frozen=True)
class Vehicle:
    """Kinematic bicycle with a sensor on the symmetry axis.

    l: wheelbase [m]; d: sensor point A ahead of the rear axle centre R [m]
    (may be negative: behind R, or > l: ahead of the front axle);
    gamma_max: physical steering limit [rad]; front_overhang: front axle to front
    bumper [m] (SUMO reports the front-bumper centre); length: bumper to bumper [m].
    """

    l: float = 2.57
    d: float = 2.0
    gamma_max: float = math.radians(30.0)
    front_overhang: float = 0.9
    length: float = 4.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "l", positive_number("wheelbase l", self.l, "m"))
        object.__setattr__(self, "d", finite_number("sensor offset d", self.d))
        g = finite_number("gamma_max", self.gamma_max)
        if not 0.0 < g < math.pi / 2:
            raise ParameterError(
                f"gamma_max must be in (0, 90) deg, got {math.degrees(g):g} deg "
                "(pass radians to Vehicle, degrees on the command line)"
            )
        object.__setattr__(self, "gamma_max", g)
        oh = finite_number("front_overhang", self.front_overhang)
        if oh < 0.0:
            raise ParameterError(f"front_overhang must be >= 0 m, got {oh:g}")
        object.__setattr__(self, "front_overhang", oh)
        length = positive_number("vehicle length", self.length, "m")
        if length < self.l + oh:
            raise ParameterError(
                f"vehicle length {length:g} m is shorter than wheelbase + front overhang "
                f"({self.l + oh:g} m): raise length or lower l/front_overhang"
            )
        object.__setattr__(self, "length", length)

    @property
    def kappa_bar(self) -> float:
        """Largest curvature point A can follow, Claim ``claim:lamda2_pos`` [1/m]."""
        t = math.tan(self.gamma_max)
        return t / math.sqrt(self.l**2 + self.d**2 * t**2)

    @property
    def lambda1_bar(self) -> float:
        """Lower bound of lambda1 over |kappa0| <= kappa_bar, Claim ``claim:lamda2_pos``."""
        t = math.tan(self.gamma_max)
        return self.l / math.sqrt(self.l**2 + self.d**2 * t**2)

    @property
    def rear_to_bumper(self) -> float:
        """Distance from rear axle centre R forward to the front bumper [m]."""
        return self.l + self.front_overhang

    def with_(self, **changes: float) -> "Vehicle":
        return replace(self, **changes)


@dataclass(frozen=True)
class Gains:
    """Feedback gains of eq. ``steer_controller_fb_sum``: k1 [-], k2 [1/m]."""

    k1: float = -0.8
    k2: float = 0.02

    def __post_init__(self) -> None:
        object.__setattr__(self, "k1", finite_number("k1", self.k1))
        object.__setattr__(self, "k2", finite_number("k2", self.k2))
        if self.k1 == 0.0:
            raise ParameterError("k1 = 0 switches the feedback off: use k1 < 0 (e.g. k1 = -l/d)")


@dataclass(frozen=True)
class Limits:
    """Comfort limits: a_lat_max [m/s^2] bounds the feedback steering (eq.
    ``max_allow_steer_ang``) and the curve speed cap v <= sqrt(a_lat_max/|kappa|)."""

    a_lat_max: float = 4.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "a_lat_max", positive_number("a_lat_max", self.a_lat_max, "m/s^2"))


@dataclass(frozen=True)
class Scenario:
    """The paper's path and initial-condition parameters (Table ``tab:veh_param``).

    rho: circle radius [m]; s_T: curvature period [m]; N: periods; kappa_max [1/m];
    e0: initial lateral deviation [m]; theta0: initial yaw angle error [rad];
    speed [m/s]; duration [s] (None: the scenario's own).
    """

    rho: float = 200.0
    s_T: float = 250.0
    N: int = 4
    kappa_max: float = 0.004 * math.pi
    e0: float = -10.0
    theta0: float = 0.0
    speed: float = 20.0
    duration: float | None = None
    straight_after: float = 500.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rho", positive_number("rho", self.rho, "m"))
        object.__setattr__(self, "s_T", positive_number("s_T", self.s_T, "m"))
        if int(self.N) != self.N or self.N < 1:
            raise ParameterError(f"N must be a whole number >= 1, got {self.N!r}")
        object.__setattr__(self, "N", int(self.N))
        object.__setattr__(self, "kappa_max", finite_number("kappa_max", self.kappa_max))
        object.__setattr__(self, "e0", finite_number("e0", self.e0))
        object.__setattr__(self, "theta0", finite_number("theta0", self.theta0))
        object.__setattr__(self, "speed", positive_number("speed", self.speed, "m/s"))
        if self.duration is not None:
            object.__setattr__(self, "duration", positive_number("duration", self.duration, "s"))
        object.__setattr__(
            self, "straight_after", finite_number("straight_after", self.straight_after)
        )
