"""Command-line options shared by the commands, and their conversion to parameters.

Degrees on the command line, radians inside.
"""

from __future__ import annotations

import argparse
import math
import sys

from ..core.controllers import CONTROLLER_NAMES, ENTRY_POINT_GROUP, controller_names
from ..core.params import Gains, Limits, Vehicle
from ..core.stability import check_gains

__all__ = ["add_vehicle_options", "add_controller_options", "vehicle_from_args",
           "gains_from_args", "limits_from_args", "warn_gains"]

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


def add_controller_options(p: argparse.ArgumentParser, multiple: bool = False) -> None:
    g = p.add_argument_group("controller")
    names = (f"{', '.join(CONTROLLER_NAMES)}, or one an installed package registers "
             f"(entry-point group {ENTRY_POINT_GROUP})")
    if multiple:
        g.add_argument("--controller", action="append", type=controller_arg, default=None, metavar="NAME",
                       help=f"controller (repeatable; default offset): {names}")
    else:
        g.add_argument("--controller", type=controller_arg, default=None, metavar="NAME",
                       help=f"controller (default offset): {names}")
    g.add_argument("--k1", type=float, default=None, help=f"gain k1 [-] (default {_G.k1})")
    g.add_argument("--k2", type=float, default=None, help=f"gain k2 [1/m] (default {_G.k2})")
    g.add_argument("--a-lat-max", type=float, default=None, metavar="MPS2",
                   help=f"lateral acceleration limit [m/s^2] (default {_L.a_lat_max})")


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
