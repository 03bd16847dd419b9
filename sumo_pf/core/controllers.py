"""Lateral controllers behind one call: ``controller.steer(obs, vehicle) -> Steering``.

All are vectorised over vehicles that share one :class:`~sumo_pf.core.params.Vehicle`.
Equation names are the paper's labels. Signs: ``e > 0`` when A is left of the path,
``theta = psi - psi_D`` in [-pi, pi), ``gamma > 0`` steers left.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .model import move_along_axis, wrap_angle, wrap_angle_one
from .params import Gains, GainSchedule, Limits, ParameterError, Vehicle, gains_at

if TYPE_CHECKING:
    from .path import Path

__all__ = [
    "Observation",
    "Steering",
    "Controller",
    "OffsetController",
    "RearAxleController",
    "RearAxleTransformedController",
    "rear_axle_from_sensor",
    "LinearController",
    "PurePursuitController",
    "StanleyController",
    "CONTROLLER_NAMES",
    "CONTROLLERS",
    "ENTRY_POINT_GROUP",
    "controller_names",
    "controller_name",
    "is_controller",
    "make_controller",
    "gamma_sat",
    "wrapper",
    "feedforward",
    "theta0_desired",
]


@dataclass(frozen=True)
class Observation:
    """What a controller sees, arrays over vehicles.

    x, y, psi: pose of sensor point A [m, rad]; v: speed of R [m/s];
    s, e, theta, kappa: closest point D of A on the path (arc length [m], lateral
    deviation [m], yaw error [rad], curvature [1/m]); path: the reference path
    (geometric controllers look ahead on it), shared by these vehicles.

    ahead: the same vehicles' state when a command given now reaches the road wheels
    (predicted over the actuator's known dead time,
    :meth:`~sumo_pf.core.stages.StageSet.sense`); ``offset-predicted`` steers on it,
    the other laws ignore it. None (no dead time): none.
    """

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    v: np.ndarray
    s: np.ndarray
    e: np.ndarray
    theta: np.ndarray
    kappa: np.ndarray
    path: "Path | None" = field(default=None, repr=False)
    ahead: "Observation | None" = field(default=None, repr=False)


@dataclass(frozen=True)
class Steering:
    """Controller output [rad]: applied gamma (within +-gamma_max) and its parts."""

    gamma: np.ndarray
    gamma_ff: np.ndarray
    gamma_fb: np.ndarray
    theta0: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """A lateral controller: ONE vectorised call per step for vehicles sharing a Vehicle.

    ``steer(obs, vehicle)`` gets the :class:`Observation` arrays (one entry per vehicle;
    build it with :func:`sumo_pf.core.pipeline.observe` in your own loop) and returns a
    :class:`Steering` of the same length [rad]. ``name`` labels results; ``uses_path``:
    True if ``steer`` reads ``obs.path`` (then vehicles are grouped by path). Both are
    read-only here, so frozen dataclasses (and plain class attributes) satisfy it.
    Two optional attributes steer the automatic gain design in a SUMO run: a law with a
    ``gains`` attribute (k1, k2) gets gains designed for its ego, one without keeps its
    own; ``predicted = True`` says the law predicts over the actuator's dead time, so its
    gains are designed without it.
    """

    @property
    def name(self) -> str: ...

    @property
    def uses_path(self) -> bool: ...

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering: ...


def gamma_sat(v: npt.ArrayLike, vehicle: Vehicle, limits: Limits) -> Any:
    """Maximum allowable feedback steering angle, eq. ``max_allow_steer_ang`` [rad]."""
    va = np.maximum(np.abs(np.asarray(v, dtype=float)), 1e-6)
    return np.minimum(vehicle.gamma_max, np.arctan(limits.a_lat_max * vehicle.l / va**2))


def wrapper(x: Any, g_sat: Any) -> Any:
    """Saturating wrapper g(x) of eq. ``satfunction``; g'(0) = 1, |g| < g_sat."""
    k = 2.0 * g_sat / np.pi
    return k * np.arctan(x / k)


def _dkappa_clip(kappa: Any, vehicle: Vehicle) -> Any:
    # The path builder keeps |kappa| < kappa_bar; clip again so a user-made path can
    # never make sqrt(1 - (d kappa)^2) undefined.
    lim = vehicle.kappa_bar if vehicle.d != 0 else np.inf
    return np.clip(kappa, -lim, lim)


def feedforward(kappa: npt.ArrayLike, vehicle: Vehicle) -> Any:
    """Feedforward steering for point A on curvature kappa, eq. ``steer_controller_ff_sum``."""
    k = _dkappa_clip(np.asarray(kappa, dtype=float), vehicle)
    return np.arctan(vehicle.l * k / np.sqrt(1.0 - (vehicle.d * k) ** 2))


def theta0_desired(kappa: npt.ArrayLike, vehicle: Vehicle) -> Any:
    """Desired yaw angle error, eq. ``theta0_des`` [rad]."""
    k = _dkappa_clip(np.asarray(kappa, dtype=float), vehicle)
    return -np.arcsin(vehicle.d * k)


def _finish(ff: Any, fb: Any, theta0: Any, vehicle: Vehicle) -> Steering:
    # The actuator cannot exceed gamma_max; ff + fb can near kappa_bar.
    gamma = np.clip(ff + fb, -vehicle.gamma_max, vehicle.gamma_max)
    return Steering(gamma=gamma, gamma_ff=ff, gamma_fb=fb, theta0=theta0)


@dataclass(frozen=True)
class OffsetController:
    """The paper's controller, eqs. ``lateral_controller``, ``steer_controller_ff_sum``,
    ``steer_controller_fb_sum``, ``theta0_des`` with wrapper ``satfunction``.

    Delay compensation (``predicted=True``, the law ``offset-predicted``): with
    ``obs.ahead`` (an ego whose actuator has a known dead time T) the law is evaluated
    on the state predicted over T (a Smith predictor with the kinematic model), so its
    feedforward uses the curvature at about s + v T (as openpilot's
    ``get_lag_adjusted_curvature`` previews the plan over the actuator delay) and what
    reaches the wheels is what the undelayed law would apply then. Without (``ahead``
    None, or ``predicted`` False: the paper's law, whose delay margin ``analyze``
    gives) it is the paper's law exactly."""

    gains: "Gains | GainSchedule" = Gains()  #: fixed, or scheduled on the speed
    limits: Limits = Limits()
    name: str = "offset"
    uses_path: bool = False
    predicted: bool = False  #: steer on ``obs.ahead`` when given (delay compensation)

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering:
        if self.predicted and obs.ahead is not None:
            obs = obs.ahead
        ff = feedforward(obs.kappa, vehicle)
        th0 = theta0_desired(obs.kappa, vehicle)
        k1, k2 = gains_at(self.gains, obs.v)
        x = k1 * (wrap_angle(obs.theta - th0) + np.arctan(k2 * obs.e))
        fb = wrapper(x, gamma_sat(obs.v, vehicle, self.limits))
        return _finish(ff, fb, th0, vehicle)

    def steer_one(self, e: float, theta: float, kappa: float, v: float,
                  vehicle: Vehicle) -> tuple[float, float, float, float]:
        """:meth:`steer` of one ego on Python floats (e [m], theta [rad], kappa [1/m], v [m/s]
        as the Observation holds them; no ``ahead``): (gamma, gamma_ff, gamma_fb, theta0)
        [rad], the same arithmetic (the loop's small-ego step; tested equal)."""
        lim = vehicle.kappa_bar if vehicle.d != 0 else math.inf
        k = -lim if -lim > kappa else kappa  # min(max(kappa, -lim), lim) written out (the same result)
        k = lim if lim < k else k
        dk = vehicle.d * k
        ff = math.atan(vehicle.l * k / math.sqrt(1.0 - dk * dk))
        th0 = -math.asin(dk)
        g = self.gains
        if isinstance(g, GainSchedule):
            i = min(bisect_left(g.speeds, v), len(g.speeds) - 1)
            k1, k2 = float(g.k1[i]), float(g.k2[i])
        else:
            k1, k2 = g.k1, g.k2
        x = k1 * (wrap_angle_one(theta - th0) + math.atan(k2 * e))
        va = abs(v)
        va = 1e-6 if 1e-6 > va else va
        g_sat = math.atan(self.limits.a_lat_max * vehicle.l / (va * va))
        g_sat = g_sat if g_sat < vehicle.gamma_max else vehicle.gamma_max
        kw = 2.0 * g_sat / math.pi
        fb = kw * math.atan(x / kw)
        gm = vehicle.gamma_max
        gam = ff + fb
        gam = -gm if -gm > gam else gam
        return (gm if gm < gam else gam), ff, fb, th0


@dataclass(frozen=True)
class RearAxleController:
    """Sensor-ignorant baseline, eqs. ``steer_controller_ff_D_0``, ``steer_controller_fb_D_0``:
    the law designed for the rear axle applied to the sensor's e and theta."""

    gains: "Gains | GainSchedule" = Gains()  #: fixed, or scheduled on the speed
    limits: Limits = Limits()
    name: str = "rear-axle"
    uses_path: bool = False

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering:
        kappa = np.asarray(obs.kappa, dtype=float)
        ff = np.arctan(vehicle.l * kappa)
        k1, k2 = gains_at(self.gains, obs.v)
        fb = wrapper(
            k1 * (obs.theta + np.arctan(k2 * obs.e)),
            gamma_sat(obs.v, vehicle, self.limits),
        )
        return _finish(ff, fb, np.zeros_like(kappa), vehicle)


def rear_axle_from_sensor(e: npt.ArrayLike, theta: npt.ArrayLike, kappa: npt.ArrayLike,
                          d: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(e_R, theta_R) of the rear axle centre R from what a lane sensor at A reports.

    A is at (0, e) in the path frame at D (x along the tangent, y to the left), R is d
    behind A along the heading theta: R = (-d cos theta, e - d sin theta). With the
    path locally the circle of curvature kappa through D (what a lane sensor reports),
    R's deviation and yaw error are exact:

        e_R = (2 y - kappa (x^2 + y^2)) / (1 + sqrt((kappa x)^2 + (1 - kappa y)^2)),
        theta_R = theta - atan2(kappa x, 1 - kappa y)

    (the distance to the circle's centre written without cancellation; kappa = 0 gives
    e_R = e - d sin theta, theta_R = theta). The transform multiplies heading noise by
    d into e_R: the error propagation the paper argues against.
    """
    e = np.asarray(e, dtype=float)
    th = np.asarray(theta, dtype=float)
    k = np.asarray(kappa, dtype=float)
    x = -d * np.cos(th)
    y = e - d * np.sin(th)
    e_r = (2.0 * y - k * (x * x + y * y)) / (1.0 + np.sqrt((k * x) ** 2 + (1.0 - k * y) ** 2))
    theta_r = wrap_angle(th - np.arctan2(k * x, 1.0 - k * y))
    return e_r, theta_r


@dataclass(frozen=True)
class RearAxleTransformedController:
    """Rear-axle law (eqs. ``steer_controller_ff_D_0``, ``steer_controller_fb_D_0``) fed
    the sensor's measurements transformed exactly from A to the rear axle centre R
    (:func:`rear_axle_from_sensor`). It regulates R, not A, onto the path: with R on a
    circle of radius 1/kappa, A (d ahead of R on the tangent) is at radius
    sqrt(1/kappa^2 + d^2), i.e. about d^2 kappa / 2 outside the path, so the logged e
    (at A) settles there, not at zero. This is the baseline the paper argues against:
    transforming by d feeds heading noise, times d, into e_R."""

    gains: "Gains | GainSchedule" = Gains()  #: fixed, or scheduled on the speed
    limits: Limits = Limits()
    name: str = "rear-axle-transformed"
    uses_path: bool = False

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering:
        kappa = np.asarray(obs.kappa, dtype=float)
        e_r, theta_r = rear_axle_from_sensor(obs.e, obs.theta, kappa, vehicle.d)
        ff = np.arctan(vehicle.l * kappa)
        k1, k2 = gains_at(self.gains, obs.v)
        fb = wrapper(k1 * (theta_r + np.arctan(k2 * e_r)),
                     gamma_sat(obs.v, vehicle, self.limits))
        return _finish(ff, fb, np.zeros_like(kappa), vehicle)


@dataclass(frozen=True)
class LinearController:
    """Linear feedback eq. ``steer_linear_fb`` (k1 theta + k1 k2 e, no wrapper) plus the
    sensor-aware feedforward and theta0, clipped only by gamma_max."""

    gains: "Gains | GainSchedule" = Gains()  #: fixed, or scheduled on the speed
    limits: Limits = Limits()
    name: str = "linear"
    uses_path: bool = False

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering:
        ff = feedforward(obs.kappa, vehicle)
        th0 = theta0_desired(obs.kappa, vehicle)
        k1, k2 = gains_at(self.gains, obs.v)
        fb = k1 * wrap_angle(obs.theta - th0) + k1 * k2 * obs.e
        return _finish(ff, fb, th0, vehicle)


def _path_point(path: "Path", s: Any) -> tuple[Any, Any, Any, Any]:
    p = path.evaluate(s)
    return p.x, p.y, p.psi, p.kappa


@dataclass(frozen=True)
class PurePursuitController:
    """Pure pursuit (Coulter 1992) about the rear axle centre R.

    The goal G is the path point ahead of D at Euclidean distance L_d from R,
    L_d = clip(lookahead_time * v, lookahead_min, lookahead_max) [m];
    gamma = atan(2 l sin(alpha) / L_d), alpha the angle from the heading to R->G.
    Reported entirely as feedback (gamma_ff = 0). Cuts corners by design: its
    steady-state offset on a circle grows with L_d.
    """

    lookahead_time: float = 0.8
    lookahead_min: float = 4.0
    lookahead_max: float = 40.0
    limits: Limits = Limits()
    name: str = "pure-pursuit"
    uses_path: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.lookahead_min <= self.lookahead_max:
            raise ParameterError("pure pursuit needs 0 < lookahead_min <= lookahead_max [m]")
        if self.lookahead_time < 0:
            raise ParameterError("pure pursuit lookahead_time must be >= 0 s")

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering:
        if obs.path is None:
            raise ValueError("pure pursuit needs the reference path in the observation")
        ld = np.clip(self.lookahead_time * np.abs(obs.v), self.lookahead_min, self.lookahead_max)
        xr, yr = move_along_axis(obs.x, obs.y, obs.psi, -vehicle.d)
        # Goal at |G - R| = L_d on the path ahead of D: a few Newton steps on
        # f(s) = |P(s) - R| - L_d, started from the arc-length guess.
        s = obs.s + np.maximum(ld - vehicle.d, 0.5)
        length = obs.path.length
        for _ in range(4):
            gx, gy, gpsi, _k = _path_point(obs.path, s)
            dx, dy = gx - xr, gy - yr
            dist = np.hypot(dx, dy)
            slope = (dx * np.cos(gpsi) + dy * np.sin(gpsi)) / np.maximum(dist, 1e-9)
            s = np.clip(s - (dist - ld) / np.maximum(slope, 0.2), obs.s, length)
        gx, gy, _, _ = _path_point(obs.path, s)
        alpha = wrap_angle(np.arctan2(gy - yr, gx - xr) - obs.psi)
        dist = np.maximum(np.hypot(gx - xr, gy - yr), 1e-6)
        fb = np.arctan(2.0 * vehicle.l * np.sin(alpha) / dist)
        zero = np.zeros_like(fb)
        return _finish(zero, fb, zero, vehicle)


@dataclass(frozen=True)
class StanleyController:
    """Stanley (Hoffmann et al. 2007) about the front axle centre F.

    F (l - d ahead of A) is projected on the path; gamma = -theta_F -
    atan(k * e_F / (k_soft + v)) with e_F, theta_F in the paper's signs; gain
    k [1/s], k_soft [m/s]. No feedforward is needed: with F on a circle the front
    wheel is tangent, so theta_F = -gamma holds in steady state for any curvature.
    Reported entirely as feedback (gamma_ff = 0).
    """

    k: float = 1.0
    k_soft: float = 1.0
    limits: Limits = Limits()
    name: str = "stanley"
    uses_path: bool = True

    def __post_init__(self) -> None:
        if self.k <= 0 or self.k_soft <= 0:
            raise ParameterError("Stanley needs k > 0 [1/s] and k_soft > 0 [m/s]")

    def steer(self, obs: Observation, vehicle: Vehicle) -> Steering:
        if obs.path is None:
            raise ValueError("Stanley needs the reference path in the observation")
        xf, yf = move_along_axis(obs.x, obs.y, obs.psi, vehicle.l - vehicle.d)
        pf = obs.path.project(xf, yf, s_guess=obs.s + (vehicle.l - vehicle.d))
        theta_f = wrap_angle(obs.psi - pf.psi)
        fb = -theta_f - np.arctan(self.k * pf.e / (self.k_soft + np.abs(obs.v)))
        zero = np.zeros_like(fb)
        return _finish(zero, fb, zero, vehicle)


#: A controller law by name: factory(gains, limits) -> Controller. Adding a law is one entry.
ControllerFactory = Callable[["Gains | GainSchedule", Limits], Controller]

CONTROLLERS: Mapping[str, ControllerFactory] = {
    "offset": lambda g, lim: OffsetController(g, lim),
    "rear-axle": lambda g, lim: RearAxleController(g, lim),
    "linear": lambda g, lim: LinearController(g, lim),
    "pure-pursuit": lambda g, lim: PurePursuitController(limits=lim),
    "stanley": lambda g, lim: StanleyController(limits=lim),
    "rear-axle-transformed": lambda g, lim: RearAxleTransformedController(g, lim),
    "offset-predicted": lambda g, lim: OffsetController(g, lim, name="offset-predicted", predicted=True),
}

#: The built-in names (entry points add more: :func:`controller_names`).
CONTROLLER_NAMES: tuple[str, ...] = tuple(CONTROLLERS)

#: Entry-point group through which installed packages add controllers: each entry point
#: names a factory ``f(gains, limits) -> Controller`` (e.g. a controller class taking
#: them) or a Controller object.
ENTRY_POINT_GROUP = "sumo_pf.controllers"


def _entry_points() -> dict[str, object]:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def controller_names() -> tuple[str, ...]:
    """Built-in names, then those of installed packages (entry-point group ``sumo_pf.controllers``)."""
    return CONTROLLER_NAMES + tuple(sorted(n for n in _entry_points() if n not in CONTROLLERS))


def is_controller(obj: object) -> bool:
    """True if ``obj`` satisfies the :class:`Controller` protocol (has steer, name, uses_path)."""
    return not isinstance(obj, type) and isinstance(obj, Controller)


def make_controller(name: "str | Controller", gains: "Gains | GainSchedule" = Gains(),
                    limits: Limits = Limits()) -> Controller:
    """Controller by name (built-in, or from an installed package's entry point), or
    ``name`` itself when it already is a :class:`Controller` object."""
    if not isinstance(name, str):
        if is_controller(name):
            return name
        raise ParameterError(f"controller {name!r} is neither a name nor an object with steer(obs, vehicle), "
                             "name and uses_path (the Controller protocol)")
    factory = CONTROLLERS.get(name)
    if factory is not None:
        return factory(gains, limits)
    ep = _entry_points().get(name)
    if ep is None:
        raise ParameterError(
            f"unknown controller {name!r}: choose one of {', '.join(controller_names())} "
            f"(or install a package that registers it in the entry-point group {ENTRY_POINT_GROUP!r})"
        )
    try:
        target = ep.load()  # type: ignore[attr-defined]
    except Exception as exc:  # a broken third-party package: say which one
        raise ParameterError(f"controller {name!r} ({ep.value}): cannot be loaded: {exc}") from None  # type: ignore[attr-defined]
    ctrl = target if is_controller(target) else target(gains, limits)
    if not is_controller(ctrl):
        raise ParameterError(f"controller {name!r} ({ep.value}) does not give an object with steer(obs, vehicle), "  # type: ignore[attr-defined]
                             "name and uses_path (the Controller protocol)")
    return ctrl  # type: ignore[no-any-return, unused-ignore]


def controller_name(ctrl: "str | Controller") -> str:
    """The label of a controller (its ``name``, or the name it was made from)."""
    return ctrl if isinstance(ctrl, str) else str(getattr(ctrl, "name", type(ctrl).__name__))
