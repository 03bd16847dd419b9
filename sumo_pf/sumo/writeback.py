"""The write-back policy: how each ego's integrated pose reaches SUMO.

All by ``setSpeed(v)`` then ``moveToXY`` with the lane hint of the path (the recipe
measured in :class:`~sumo_pf.sumo.backend.SumoBackend`). ``mode`` "route" matches the
pose against the whole route every step (keepRoute 3: always right, but SUMO's cost
grows with route length x lane shape points); "auto" (default) uses the local match
(keepRoute 2, 5 m search radius) wherever that gives the same answer (an edge the route
visits once, the ego within :data:`FREE_MATCH_MAX_E` of its path, not within a step of
the route's end) and "route" elsewhere (tools/writeback_study.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import numpy.typing as npt

from ..core.params import ParameterError
from .backend import KEEP_ROUTE, MAY_LEAVE_NETWORK, SumoBackend
from .conventions import math_rad_to_compass_deg, point_to_bumper

__all__ = ["WriteBack", "WRITE_BACK_MODES", "FREE_MATCH_MAX_E"]

#: Write-back modes.
WRITE_BACK_MODES = ("auto", "route")
#: "auto" write-back: largest |e| [m] for the local match (beyond, the route match).
FREE_MATCH_MAX_E = 2.0
_ROUTE_KR, _ROUTE_MT = KEEP_ROUTE | MAY_LEAVE_NETWORK, 100.0  # keepRoute 3: matched on the route
_FREE_KR, _FREE_MT = MAY_LEAVE_NETWORK, 5.0  # keepRoute 2: nearest lane within 5 m, hint preferred


@dataclass(frozen=True)
class WriteBack:
    """moveToXY policy ("auto" or "route", see the module docstring)."""

    mode: str = "auto"

    def __post_init__(self) -> None:
        if self.mode not in WRITE_BACK_MODES:
            raise ParameterError(f"write_back must be one of {', '.join(WRITE_BACK_MODES)}, got {self.mode!r}")

    def match(self, unique: npt.ArrayLike, abs_e: npt.ArrayLike, to_end: npt.ArrayLike,
              step: npt.ArrayLike) -> tuple[npt.NDArray[np.int_], npt.NDArray[np.float64]]:
        """(keepRoute, matchThreshold [m]) per ego.

        unique: the piece's edge is visited once (``LanePath.single_visit``): there SUMO's
        local match (keepRoute 2) sets the route match's route index; on a second visit
        it picks the first one (measured: looped routes). abs_e: |e| [m]; to_end: path
        left ahead of the front bumper [m]; step: distance of this step [m]. Within a
        step (+5 m) of the route's end SUMO's local match no longer counts the last edge
        as on the route and replaces the route (measured: "emergency stop at the end of
        lane"), so the route match places the ego there."""
        if self.mode == "route":
            free = np.zeros(np.shape(abs_e), dtype=bool)
        else:
            free = (np.asarray(unique) & (np.asarray(abs_e) < FREE_MATCH_MAX_E)
                    & (np.asarray(to_end) > 2.0 * np.asarray(step) + 5.0))
        return np.where(free, _FREE_KR, _ROUTE_KR), np.where(free, _FREE_MT, _ROUTE_MT)

    def match_one(self, unique: bool, abs_e: float, to_end: float, step: float) -> tuple[int, float]:
        """:meth:`match` of one ego on Python values."""
        if self.mode != "route" and unique and abs_e < FREE_MATCH_MAX_E and to_end > 2.0 * step + 5.0:
            return _FREE_KR, _FREE_MT
        return _ROUTE_KR, _ROUTE_MT

    @staticmethod
    def sumo_pose_one(x: float, y: float, psi: float, rear_to_bumper: float, d: float) -> tuple[float, float, float]:
        """What :meth:`write` sends SUMO for one ego, on Python floats: the front bumper
        [m] and the compass angle [deg] of A = (x, y, psi) (the arithmetic of
        :func:`~sumo_pf.sumo.conventions.point_to_bumper` and ``math_rad_to_compass_deg``)."""
        fwd = rear_to_bumper - d
        a = (90.0 - math.degrees(psi)) % 360.0
        return x + fwd * math.cos(psi), y + fwd * math.sin(psi), (a - 360.0 if a >= 360.0 else a)

    def write(self, sim: SumoBackend, ids: Sequence[str], v: npt.ArrayLike, edges: Sequence[str],
              lanes: Sequence[int], x: npt.ArrayLike, y: npt.ArrayLike, psi: npt.ArrayLike,
              rear_to_bumper: npt.ArrayLike, d: npt.ArrayLike, keep_route: npt.ArrayLike,
              threshold: npt.ArrayLike, send: "Callable[..., None] | None" = None) -> None:
        """Tell SUMO the pose of sensor points A = (x, y, psi) [m, rad] as front-bumper
        positions and compass angles, with speed v [m/s] and lane hints (edge, lane index);
        ``send``: the call that writes them (the longitudinal policy's; default
        ``sim.set_speed_move_xy``), same arguments without ``sim``."""
        xb, yb = point_to_bumper(x, y, psi, rear_to_bumper, d)
        (send or sim.set_speed_move_xy)(ids, v, edges, lanes, xb, yb, math_rad_to_compass_deg(psi),
                                        keep_route, threshold)
