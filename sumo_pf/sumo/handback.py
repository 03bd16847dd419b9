"""Hand-back: when sumo_pf stops steering a vehicle, SUMO gets it back as one of its own cars.

An ego ends its run on a teleport, a collision, the end of control (``--end``), a detach or
the end of the run. Left as it was, the SUMO vehicle keeps what the loop set: speed mode 0
(no safe speed, no right of way, no red lights), lane-change mode 0 and the last ``setSpeed``
(the issue's 50 %-egos run: such cars made 46 324 of 46 412 emergency stops). ``hand_back``
restores SUMO's defaults so its driver and lane-change model drive on.
"""

from __future__ import annotations

import logging

from .backend import LANE_CHANGE_MODE_DEFAULT, SPEED_MODE_DEFAULT, SumoBackend, SumoError

__all__ = ["hand_back"]

_log = logging.getLogger(__name__)


def hand_back(sim: SumoBackend, veh_id: str) -> bool:
    """Give ``veh_id`` back to SUMO: speed mode 31, lane-change mode 1621, ``setSpeed(-1)``
    (SUMO's driver chooses the speed again), subscription ended. Returns False when the
    vehicle is no longer known to SUMO (removed, arrived) or SUMO is gone; never raises."""
    try:
        sim.set_speed_mode(veh_id, SPEED_MODE_DEFAULT)
        sim.set_lane_change_mode(veh_id, LANE_CHANGE_MODE_DEFAULT)
        sim.set_speed(veh_id, -1.0)
        sim.unsubscribe(veh_id)
    except SumoError as exc:  # gone (or SUMO lost): nothing to hand back
        _log.debug("hand-back of %s skipped: %s", veh_id, exc)
        return False
    _log.info("t=%.2f s: %s handed back to SUMO (speed mode %d, lane-change mode %d)",
              sim.time, veh_id, SPEED_MODE_DEFAULT, LANE_CHANGE_MODE_DEFAULT)
    return True
