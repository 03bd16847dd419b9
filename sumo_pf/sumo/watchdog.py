"""The stuck-ego watchdog: SUMO's own teleport rule, applied to the egos.

SUMO teleports one of its cars that has waited longer than ``--time-to-teleport`` (default
300 s; <= 0: never). Its waiting time (``MSVehicle::updateWaitingTime``) counts the steps in a
row whose speed is at most ``SUMO_const_haltingSpeed`` (0.1 m/s) while the car is not
accelerating harder than half its ``accel`` and is not at a planned stop; any other step sets
it back to 0; the car is teleported (``MSLane::executeMovements``) in the step its waiting
time exceeds the option. An ego's SUMO copy is written by sumo_pf every step, so SUMO's count
for the copy is not the ego's (a copy moved a few mm reads as moving); the step loop counts the
same thing on the ego's own speed (the speed it moves along its path with: standing still is
making no progress) and ends the control of an ego whose count exceeds the option, handing the
vehicle back to SUMO, whose teleport rule then treats it as one of its own cars.
"""

from __future__ import annotations

import logging
import math
from typing import Protocol

__all__ = ["HALTING_SPEED", "DEFAULT_TIME_TO_TELEPORT", "WAIT_ACCEL_FRACTION", "parse_sumo_time",
           "time_to_teleport", "wait_limit", "stuck_message"]

_log = logging.getLogger(__name__)

#: [m/s] SUMO_const_haltingSpeed: at or below it a vehicle waits
HALTING_SPEED = 0.1
#: [s] SUMO's default ``--time-to-teleport``
DEFAULT_TIME_TO_TELEPORT = 300.0
#: a vehicle accelerating by more than this fraction of its accel does not wait
#: (``MSVehicle::accelThresholdForWaiting``)
WAIT_ACCEL_FRACTION = 0.5


class _Options(Protocol):
    def get_option(self, name: str) -> str: ...


def parse_sumo_time(text: str) -> float:
    """A SUMO time value [s]: seconds ("300", "20.5") or "[[D:]H:]M:S" (raises ValueError)."""
    parts = str(text).strip().split(":")
    if len(parts) == 1:
        return float(parts[0])
    if len(parts) > 4:
        raise ValueError(f"not a SUMO time: {text!r}")
    value = 0.0
    for unit, p in zip((86400.0, 3600.0, 60.0, 1.0)[-len(parts):], parts):
        value += unit * float(p)
    return value


def time_to_teleport(sim: _Options) -> float:
    """The run's ``--time-to-teleport`` [s] as SUMO has it (``simulation.getOption``); SUMO's
    default when SUMO cannot say (an older TraCI server)."""
    try:
        return parse_sumo_time(sim.get_option("time-to-teleport"))
    except Exception as exc:  # an old server without getOption, or a value it wrote oddly
        _log.debug("time-to-teleport not read from SUMO (%s): SUMO's default %g s", exc, DEFAULT_TIME_TO_TELEPORT)
        return DEFAULT_TIME_TO_TELEPORT


def wait_limit(time_to_teleport_s: float, dt: float) -> int | None:
    """The most steps an ego may stand still in a row before it is stuck (SUMO's rule: waiting
    time > time-to-teleport, both whole milliseconds); None when SUMO never teleports (<= 0)."""
    if not time_to_teleport_s > 0 or not math.isfinite(time_to_teleport_s):
        return None
    return int(round(time_to_teleport_s * 1000.0)) // max(int(round(dt * 1000.0)), 1)


def stuck_message(veh_id: str, t: float, waited: float, ttt: float, lane: str, pos: float,
                  x: float, y: float) -> str:
    """The one-line warning for an ego ended as stuck: SUMO's lane and position [m] of its copy,
    and the ego's sensor point (x, y) [m]."""
    where = (f"on lane {lane!r} at {pos:.1f} m" if lane else "on no lane (SUMO has its copy off the network)")
    return (f"ego {veh_id} stuck: it stood still (<= {HALTING_SPEED:g} m/s) for {waited:.1f} s, longer than "
            f"SUMO's --time-to-teleport {ttt:g} s, {where}, x={x:.1f} y={y:.1f} m (t={t:.2f} s); its control "
            f"ends and SUMO gets the vehicle back (SUMO teleports its own cars after that wait). Cause: "
            f"something ahead does not clear (a jam or deadlock, a light that stays red, a lane end the "
            f"route needs to leave); --time-to-teleport -1 keeps it waiting, as SUMO's cars then do")
