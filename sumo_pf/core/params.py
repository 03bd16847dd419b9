"""Parameters: frozen dataclasses validated on construction.

SI units and radians throughout. Defaults are the paper's Table ``tab:veh_param``
(a Kia Soul 2016).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

__all__ = ["ParameterError", "Vehicle", "Gains", "GainSchedule", "gains_at", "Limits", "Scenario", "Actuator",
           "Sensor", "SingleTrack", "finite_number", "positive_number", "kappa_limit_for"]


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
class GainSchedule:
    """Gains as a function of the rear-axle speed v [m/s]: (k1 [-], k2 [1/m]) given at the
    grid ``speeds`` (strictly increasing, > 0); a speed v in (speeds[i-1], speeds[i]] gets
    the gains of speeds[i] (the grid speed at or above it: gains designed for a higher
    speed keep their delay and phase margins at lower ones, which linear interpolation
    between two designs does not), v <= speeds[0] those of speeds[0], v above the grid
    those of its top. ``label`` says where they come from (e.g. "scheduled")."""

    speeds: tuple[float, ...]
    k1: tuple[float, ...]
    k2: tuple[float, ...]
    label: str = "scheduled"

    def __post_init__(self) -> None:
        sp = tuple(positive_number("schedule speed", v, "m/s") for v in self.speeds)
        k1 = tuple(finite_number("scheduled k1", k) for k in self.k1)
        k2 = tuple(finite_number("scheduled k2", k) for k in self.k2)
        if not sp or len(k1) != len(sp) or len(k2) != len(sp):
            raise ParameterError(f"a gain schedule needs one (k1, k2) per speed, got {len(sp)} speeds, "
                                 f"{len(k1)} k1, {len(k2)} k2")
        if any(b <= a for a, b in zip(sp, sp[1:])):
            raise ParameterError(f"gain schedule speeds must increase strictly, got {sp}")
        if any(k == 0.0 for k in k1):
            raise ParameterError("k1 = 0 switches the feedback off: use k1 < 0 (e.g. k1 = -l/d)")
        object.__setattr__(self, "speeds", sp)
        object.__setattr__(self, "k1", k1)
        object.__setattr__(self, "k2", k2)

    def at(self, v: Any) -> tuple[Any, Any]:
        """(k1, k2) at speed(s) v [m/s] (arrays for an array v)."""
        import numpy as np

        va = np.asarray(v, dtype=float)
        i = np.minimum(np.searchsorted(np.asarray(self.speeds), va, side="left"), len(self.speeds) - 1)
        return np.asarray(self.k1)[i], np.asarray(self.k2)[i]

    def gains(self, v: float) -> Gains:
        """The fixed :class:`Gains` of speed v [m/s]."""
        k1, k2 = self.at(float(v))
        return Gains(float(k1), float(k2))


def gains_at(gains: "Gains | GainSchedule", v: Any) -> tuple[Any, Any]:
    """(k1, k2) of fixed gains, or of a schedule at speed(s) v [m/s] (vectorised per ego)."""
    if isinstance(gains, GainSchedule):
        return gains.at(v)
    return gains.k1, gains.k2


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


def _nonneg(name: str, value: float, unit: str) -> float:
    v = finite_number(name, value)
    if v < 0.0:
        raise ParameterError(f"{name} must be >= 0 {unit}, got {v:g}")
    return v


@dataclass(frozen=True)
class Actuator:
    """Steering actuator between the controller's command and the road wheels.

    steer_delay: dead time [s] (any value >= 0, not rounded to steps);
    steer_tau: first-order lag time constant [s] (0: none);
    steer_rate_max: rate limit of the wheel angle [rad/s] (inf: none; the command line
    takes deg/s). The angle limit is the vehicle's gamma_max. The defaults are the ideal
    actuator of the paper (eq. ``steer_angle_track``: gamma = gamma_des).
    """

    steer_delay: float = 0.0
    steer_tau: float = 0.0
    steer_rate_max: float = math.inf

    def __post_init__(self) -> None:
        object.__setattr__(self, "steer_delay", _nonneg("steer_delay", self.steer_delay, "s"))
        object.__setattr__(self, "steer_tau", _nonneg("steer_tau", self.steer_tau, "s"))
        r = float(self.steer_rate_max)
        if not (r > 0.0):
            raise ParameterError(f"steer_rate_max must be > 0 (inf: no limit), got {r:g}")
        object.__setattr__(self, "steer_rate_max", r)

    @property
    def ideal(self) -> bool:
        return self.steer_delay == 0.0 and self.steer_tau == 0.0 and math.isinf(self.steer_rate_max)


SENSOR_MODES: tuple[str, ...] = ("lane", "pose")


@dataclass(frozen=True)
class Sensor:
    """The sensor at point A and what it does to the measured signals.

    mode: "lane" (a lane camera at A measures e [m], theta [rad], kappa [1/m]) or "pose"
    (GNSS/INS at A measures x, y [m], psi [rad]; the pose is projected on the path).
    delay: latency [s]; rate: sample rate [Hz] (None: a sample every step), sample and
    hold, on its own clock t_j = j / rate independent of the step;
    noise_e [m] (pose mode: on x and y), noise_heading [rad], noise_kappa [1/m]: standard
    deviations of white Gaussian noise per sample; bandwidth [Hz] (None: unfiltered): a
    first-order low-pass on the noisy samples (the sensor's own filter);
    bias_e [m], bias_heading [rad]: constant offsets; drift_e [m], drift_heading [rad]:
    stationary standard deviation of a first-order Gauss-Markov drift with correlation
    time drift_time [s]; dropout_rate [1/s]: rate at which dropouts start,
    dropout_length [s]: their mean length (the last measurement is held);
    seed: of the numpy Generator (reproducible runs). Defaults: an ideal sensor.
    """

    mode: str = "lane"
    delay: float = 0.0
    rate: float | None = None
    noise_e: float = 0.0
    noise_heading: float = 0.0
    noise_kappa: float = 0.0
    bandwidth: float | None = None
    bias_e: float = 0.0
    bias_heading: float = 0.0
    drift_e: float = 0.0
    drift_heading: float = 0.0
    drift_time: float = 10.0
    dropout_rate: float = 0.0
    dropout_length: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        if self.mode not in SENSOR_MODES:
            raise ParameterError(f"sensor mode {self.mode!r}: choose one of {', '.join(SENSOR_MODES)}")
        object.__setattr__(self, "delay", _nonneg("sensor delay", self.delay, "s"))
        if self.rate is not None:
            object.__setattr__(self, "rate", positive_number("sensor rate", self.rate, "Hz"))
        if self.bandwidth is not None:
            object.__setattr__(self, "bandwidth",
                               positive_number("sensor bandwidth", self.bandwidth, "Hz"))
        for name, unit in (("noise_e", "m"), ("noise_heading", "rad"), ("noise_kappa", "1/m"),
                           ("drift_e", "m"), ("drift_heading", "rad"),
                           ("dropout_rate", "1/s")):
            object.__setattr__(self, name, _nonneg(name, getattr(self, name), unit))
        for name in ("bias_e", "bias_heading"):
            object.__setattr__(self, name, finite_number(name, getattr(self, name)))
        object.__setattr__(self, "drift_time", positive_number("drift_time", self.drift_time, "s"))
        object.__setattr__(self, "dropout_length",
                           positive_number("dropout_length", self.dropout_length, "s"))
        if int(self.seed) != self.seed:
            raise ParameterError(f"seed must be a whole number, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))

    @property
    def ideal(self) -> bool:
        return (self.delay == 0.0 and self.rate is None and self.bandwidth is None
                and self.noise_e == self.noise_heading == self.noise_kappa == 0.0
                and self.bias_e == self.bias_heading == 0.0
                and self.drift_e == self.drift_heading == 0.0 and self.dropout_rate == 0.0
                and self.mode == "lane")


@dataclass(frozen=True)
class SingleTrack:
    """Linear single-track (bicycle) model with tyre side slip, constant speed.

    mass [kg], yaw_inertia Iz [kg m^2], cog_to_front a [m] (CoG behind the front axle;
    b = l - a to the rear axle), cornering_front / cornering_rear: cornering stiffness
    of the whole axle [N/rad]; v_kinematic [m/s]: below this speed the plant is the
    kinematic model (the single-track model's lateral dynamics become infinitely fast
    and its steady state tends to the kinematic one as speed -> 0).

    Defaults: the mid-size sedan of R. Rajamani, *Vehicle Dynamics and Control*, 2nd ed.
    (Springer 2012), Table 2.1 / Example sec. 2.4: m = 1573 kg, Iz = 2873 kg m^2,
    lf = 1.1 m, cornering stiffness 80 000 N/rad per tyre (160 000 N/rad per axle). The
    wheelbase is the Vehicle's l (Table I: 2.57 m), so b = l - 1.1 m.
    """

    mass: float = 1573.0
    yaw_inertia: float = 2873.0
    cog_to_front: float = 1.1
    cornering_front: float = 160_000.0
    cornering_rear: float = 160_000.0
    v_kinematic: float = 0.5

    def __post_init__(self) -> None:
        for name, unit in (("mass", "kg"), ("yaw_inertia", "kg m^2"), ("cog_to_front", "m"),
                           ("cornering_front", "N/rad"), ("cornering_rear", "N/rad"),
                           ("v_kinematic", "m/s")):
            object.__setattr__(self, name, positive_number(name, getattr(self, name), unit))

    def checked(self, vehicle: Vehicle) -> "SingleTrack":
        """Self, after checking the CoG lies between the axles of ``vehicle``."""
        if not self.cog_to_front < vehicle.l:
            raise ParameterError(
                f"cog_to_front {self.cog_to_front:g} m must be < wheelbase l {vehicle.l:g} m")
        return self


def kappa_limit_for(vehicle: Vehicle, steer_fraction: float = 0.9) -> float:
    """Path curvature bound [1/m]: what point A follows at ``steer_fraction`` of gamma_max,
    keeping a steering reserve for feedback (and |d kappa| < 1). The reference paths of
    SUMO routes are smoothed to it (``RoadNetwork.kappa_limit``)."""
    t = math.tan(steer_fraction * vehicle.gamma_max)
    return t / math.sqrt(vehicle.l**2 + vehicle.d**2 * t**2)
