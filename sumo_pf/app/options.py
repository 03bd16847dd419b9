"""Command-line options shared by the commands, and their conversion to parameters.

Degrees on the command line, radians inside.
"""

from __future__ import annotations

import argparse
import math
import sys

from ..core.controllers import CONTROLLER_NAMES, ENTRY_POINT_GROUP, controller_names
from ..core.dynamics import PLANT_NAMES
from ..core.params import SENSOR_MODES, Actuator, Gains, Limits, Sensor, Vehicle
from ..core.stages import StageConfig
from ..core.stability import DesignedGains, check_gains

__all__ = ["add_vehicle_options", "add_controller_options", "vehicle_from_args",
           "gains_from_args", "gains_request_from_args", "GAIN_CHOICES", "limits_from_args", "warn_gains",
           "add_stage_options", "stages_from_args",
           "stage_values", "stage_config_from_args", "STAGE_OPTIONS"]

_D = Vehicle()
_G = Gains()
_L = Limits()


def add_vehicle_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("vehicle (paper Table tab:veh_param defaults)")
    g.add_argument("--l", type=float, default=None, metavar="M", help=f"wheelbase [m] (default {_D.l})")
    g.add_argument("--d", type=float, default=None, metavar="M",
                   help=f"sensor point A ahead of the rear axle [m] (default {_D.d})")
    g.add_argument("--gamma-max", type=float, default=None, metavar="DEG",
                   help=f"steering limit [deg] (default {math.degrees(_D.gamma_max):g})")
    g.add_argument("--front-overhang", type=float, default=None, metavar="M",
                   help=f"front axle to front bumper [m] (default {_D.front_overhang})")


def controller_arg(name: str) -> str:
    """A controller name: built-in, or registered by an installed package (entry points)."""
    if name in CONTROLLER_NAMES:
        return name
    names = controller_names()
    if name not in names:
        raise argparse.ArgumentTypeError(f"unknown controller {name!r} (choose from {', '.join(names)})")
    return name


GAIN_CHOICES = ("designed", "scheduled", "paper")


def add_controller_options(p: argparse.ArgumentParser, multiple: bool = False, designed: bool = False) -> None:
    """Controller, gains and limit options. designed: the command's default gains are
    designed for each ego (``--gains``; run, evaluate); else the paper's Table I."""
    g = p.add_argument_group("controller")
    names = (f"{', '.join(CONTROLLER_NAMES)}, or one an installed package registers "
             f"(entry-point group {ENTRY_POINT_GROUP})")
    if multiple:
        g.add_argument("--controller", action="append", type=controller_arg, default=None, metavar="NAME",
                       help=f"controller (repeatable; default offset): {names}")
    else:
        g.add_argument("--controller", type=controller_arg, default=None, metavar="NAME",
                       help=f"controller (default offset): {names}")
    dflt = "designed for the ego, see --gains" if designed else f"{_G.k1}"
    g.add_argument("--k1", type=float, default=None, help=f"gain k1 [-] (default {dflt})")
    dflt = "designed for the ego" if designed else f"{_G.k2}"
    g.add_argument("--k2", type=float, default=None, help=f"gain k2 [1/m] (default {dflt})")
    if designed:
        g.add_argument("--gains", choices=GAIN_CHOICES, default=None,
                       help="without --k1/--k2: 'designed' (default): sumo-pf analyze --design for each ego's "
                            "vehicle, top speed, actuator/sensor delays and the step (Claim 2, Proposition 1, "
                            "delay margin >= 2x the delays); 'scheduled': designed over a speed grid, following "
                            f"the current speed; 'paper': Table I (k1={_G.k1}, k2={_G.k2})")
    g.add_argument("--a-lat-max", type=float, default=None, metavar="MPS2",
                   help=f"lateral acceleration limit [m/s^2] (default {_L.a_lat_max})")


STAGE_OPTIONS: tuple[str, ...] = ("steer_delay", "steer_tau", "steer_rate_max", "sensor_delay", "sensor_rate",
                                  "sensor_bandwidth", "sensor_mode", "noise_e", "noise_heading", "noise_kappa",
                                  "seed", "plant")
"""The stage options' destinations, the same names as the ``sumo_pf.*`` route-file keys
(:data:`sumo_pf.sumo.egos.STAGE_KEYS`) and the study keys, in command-line units."""


def add_stage_options(p: argparse.ArgumentParser, sensing: bool = True, seed: str | None = "--seed") -> None:
    """Options of the real ego: actuator, sensor and plant (defaults: ideal, kinematic).

    sensing: also the noise, sensor mode, seed and plant options; seed: the option that
    seeds the sensor noise (``--noise-seed`` in ``run``, whose ``--seed`` is SUMO's after
    ``--``; None for a command whose ``--seed`` already seeds the whole run)."""
    g = p.add_argument_group("real ego: steering actuator, sensor at A, plant (default: ideal)")
    g.add_argument("--steer-delay", type=float, default=None, metavar="S",
                   help="steering dead time [s] (exact, not rounded to steps; default 0)")
    g.add_argument("--steer-tau", type=float, default=None, metavar="S",
                   help="steering first-order lag time constant [s] (default 0)")
    g.add_argument("--steer-rate-max", type=float, default=None, metavar="DEG_S",
                   help="steering rate limit [deg/s] (default none)")
    g.add_argument("--sensor-delay", type=float, default=None, metavar="S", help="sensor latency [s] (default 0)")
    g.add_argument("--sensor-rate", type=float, default=None, metavar="HZ",
                   help="sensor sample rate [Hz], sample and hold (default: every step)")
    g.add_argument("--sensor-bandwidth", type=float, default=None, metavar="HZ",
                   help="sensor first-order filter bandwidth [Hz] (default: none)")
    if sensing:
        g.add_argument("--sensor-mode", choices=SENSOR_MODES, default=None,
                       help="lane (default): e, theta, kappa at A; pose: noisy pose of A projected on the path")
        g.add_argument("--noise-e", type=float, default=None, metavar="M",
                       help="white noise sigma on e [m] (pose mode: on x and y; default 0)")
        g.add_argument("--noise-heading", type=float, default=None, metavar="DEG",
                       help="white noise sigma on the heading [deg] (default 0)")
        g.add_argument("--noise-kappa", type=float, default=None, metavar="1/M",
                       help="white noise sigma on kappa [1/m] (default 0)")
        if seed:
            g.add_argument(seed, dest="seed", type=int, default=None, help="seed of the sensor noise (default 0)")
        g.add_argument("--plant", choices=PLANT_NAMES, default=None,
                       help="kinematic (the paper's, default) or dynamic (linear single-track with tyre slip)")


def stage_values(args) -> dict[str, float | str]:
    """The stage options given on the command line (command-line units), by their key."""
    return {k: getattr(args, k) for k in STAGE_OPTIONS if getattr(args, k, None) is not None}


def stages_from_args(args) -> tuple[Actuator, Sensor, str]:
    """(Actuator, Sensor, plant name) from the options; degrees to radians."""
    v = stage_values(args)
    rate = v.get("steer_rate_max")
    srate = v.get("sensor_rate")
    bw = v.get("sensor_bandwidth")
    act = Actuator(steer_delay=float(v.get("steer_delay", 0.0)), steer_tau=float(v.get("steer_tau", 0.0)),
                   steer_rate_max=math.inf if rate is None else math.radians(float(rate)))
    sens = Sensor(mode=str(v.get("sensor_mode", "lane")), delay=float(v.get("sensor_delay", 0.0)),
                  rate=None if srate is None else float(srate), bandwidth=None if bw is None else float(bw),
                  noise_e=float(v.get("noise_e", 0.0)),
                  noise_heading=math.radians(float(v.get("noise_heading", 0.0))),
                  noise_kappa=float(v.get("noise_kappa", 0.0)), seed=int(v.get("seed", 0)))
    return act, sens, str(v.get("plant", "kinematic"))


def stage_config_from_args(args) -> StageConfig:
    """The :class:`~sumo_pf.core.stages.StageConfig` of the options."""
    return StageConfig(*stages_from_args(args))


def _given(args, **names):
    return {field: getattr(args, opt) for field, opt in names.items()
            if getattr(args, opt, None) is not None}


def vehicle_from_args(args, base: Vehicle = _D) -> Vehicle:
    kw = _given(args, l="l", d="d", front_overhang="front_overhang")
    if getattr(args, "gamma_max", None) is not None:
        kw["gamma_max"] = math.radians(args.gamma_max)
    if "l" in kw or "front_overhang" in kw:
        kw.setdefault("length", max(base.length, kw.get("l", base.l) + kw.get("front_overhang", base.front_overhang)))
    return base.with_(**kw) if kw else base


def gains_request_from_args(args) -> "Gains | DesignedGains":
    """The base gains of run / evaluate: --k1/--k2 (fixed; the other from Table I), else
    --gains (designed by default, scheduled, or Table I)."""
    if getattr(args, "k1", None) is not None or getattr(args, "k2", None) is not None:
        return gains_from_args(args)
    mode = getattr(args, "gains", None) or "designed"
    return Gains() if mode == "paper" else DesignedGains(scheduled=(mode == "scheduled"))


def gains_from_args(args, base: Gains = _G) -> Gains:
    kw = _given(args, k1="k1", k2="k2")
    return Gains(**{"k1": base.k1, "k2": base.k2, **kw})


def limits_from_args(args, base: Limits = _L) -> Limits:
    kw = _given(args, a_lat_max="a_lat_max")
    return Limits(**{"a_lat_max": base.a_lat_max, **kw})


def warn_gains(gains: Gains, vehicle: Vehicle, kappa_max: float | None = None,
               controller: str = "offset", stream=None) -> bool:
    """Print the gain check's messages (stderr); True when the gains are stable."""
    if controller not in ("offset", "rear-axle", "linear"):
        return True
    rep = check_gains(gains, vehicle, kappa_max)
    out = stream or sys.stderr
    for m in rep.messages:
        print(f"sumo-pf: warning: {m}", file=out)
    return rep.stable
