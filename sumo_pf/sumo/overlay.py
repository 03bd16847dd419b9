"""What sumo-gui shows of the controller: each ego's reference path as a polyline, its
sensor point A and foot point D as POIs, moved every step (``--gui``; ``--gui-overlay none``
turns it off). The path is the lane-true reference: where it leaves a lane centre
(kinks, junction corners) the gap between the drawn path and the lane is visible."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np
import numpy.typing as npt

from .backend import SumoBackend

if TYPE_CHECKING:
    from .egos import Ego

__all__ = ["GuiOverlay", "OVERLAY_MODES", "MAX_SHAPE_POINTS"]

OVERLAY_MODES = ("paths", "none")
#: Polyline points per path (the path is resampled to at most this many; TraCI shapes
#: stay small and sumo-gui draws them fast).
MAX_SHAPE_POINTS = 250
_PATH_COLOR = (0, 200, 255, 255)
_A_COLOR = (255, 0, 0, 255)
_D_COLOR = (0, 255, 0, 255)


def path_id(veh_id: str) -> str:
    return f"sumo_pf.path.{veh_id}"


def a_id(veh_id: str) -> str:
    return f"sumo_pf.A.{veh_id}"


def d_id(veh_id: str) -> str:
    return f"sumo_pf.D.{veh_id}"


class GuiOverlay:
    """Draws and moves the objects through the backend (polygon / POI calls)."""

    def __init__(self, sim: SumoBackend) -> None:
        self.sim = sim
        self._shown: set[str] = set()

    def add(self, ego: "Ego") -> None:
        p = ego.lane_path.path
        k = max(1, int(np.ceil(len(p.s) / MAX_SHAPE_POINTS)))
        idx = np.unique(np.append(np.arange(0, len(p.s), k), len(p.s) - 1))
        self.sim.add_polygon(path_id(ego.veh_id), np.column_stack([p.x[idx], p.y[idx]]), _PATH_COLOR)
        self.sim.add_poi(a_id(ego.veh_id), ego.x, ego.y, _A_COLOR, size=1.2)
        self.sim.add_poi(d_id(ego.veh_id), ego.x, ego.y, _D_COLOR, size=1.0)
        self._shown.add(ego.veh_id)

    def update(self, ids: Sequence[str], ax: npt.ArrayLike, ay: npt.ArrayLike, dx: npt.ArrayLike,
               dy: npt.ArrayLike) -> None:
        """A = (ax, ay), D = (dx, dy) [m] of the egos ``ids`` at this step."""
        self.sim.set_poi_positions([a_id(i) for i in ids], ax, ay)
        self.sim.set_poi_positions([d_id(i) for i in ids], dx, dy)

    def remove(self, veh_id: str) -> None:
        if veh_id in self._shown and not self.sim.closed:
            self._shown.discard(veh_id)
            self.sim.remove_polygon(path_id(veh_id))
            self.sim.remove_poi(a_id(veh_id))
            self.sim.remove_poi(d_id(veh_id))
