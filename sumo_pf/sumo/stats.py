"""Per-ego run statistics: accumulated per step as arrays, summarised when an ego ends.

No SUMO calls here; :class:`EgoSummary` and :class:`RunResult` are what a run returns.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ..core.model import wrap_angle, wrap_angle_one

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["EgoSummary", "RunResult", "TrackStats", "STAT_KEYS", "summarise", "not_driven"]

FloatArray = npt.NDArray[np.float64]

#: Accumulated per ego: steps, sum of e^2 [m^2], max |e| [m], max |theta - theta0| [rad],
#: max lateral acceleration of R [m/s^2], max steering rate [rad/s], sum of lane_dev^2
#: [m^2], max |lane_dev| [m] (A against the network lane the route means), largest braking
#: of the ego's true speed [m/s^2].
STAT_KEYS = ("n", "sum_e2", "max_e", "max_dtheta", "max_alat", "max_gamma_rate", "sum_ld2", "max_ld",
             "max_decel")


def empty_stats() -> dict[str, float]:
    """One ego's accumulators before its first step."""
    return {k: 0.0 for k in STAT_KEYS}


@dataclass(frozen=True)
class EgoSummary:
    """Per-ego results: RMS and max |e| [m], max |theta - theta0| [rad], max lateral
    acceleration of R [m/s^2], max steering rate [rad/s], distance [m], completed (the
    whole route driven), why it ended, departure and end time [s]; RMS and max |lane_dev|
    [m] (A against the route's lane centre lines of the network) and the route coverage
    (route lane length driven / route lane length)."""

    veh_id: str
    controller: str
    rms_e: float
    max_abs_e: float
    max_abs_dtheta: float
    max_a_lat: float
    max_gamma_rate: float
    distance: float
    completed: bool
    end_reason: str
    depart_time: float
    end_time: float
    rms_lane_dev: float = math.nan
    max_abs_lane_dev: float = math.nan
    route_coverage: float = math.nan
    max_decel: float = 0.0  #: largest braking of the ego's true speed [m/s^2]
    gains: str = ""  #: the gains that drove it: "designed k1=.. k2=..", "scheduled ...", "fixed ..."


@dataclass
class RunResult:
    """What a run produced: per-ego summaries, steps, wall time [s], simulated time [s],
    the log rows written, the warnings issued."""

    egos: list[EgoSummary]
    steps: int
    wall_time: float
    sim_time: float
    rows_written: int = 0
    warnings: list[str] = field(default_factory=list)
    safety: Any = None  #: a :class:`sumo_pf.sumo.safety.SafetyReport` when measured (``run``)

    def to_pandas(self) -> "pd.DataFrame":
        """The per-ego summaries, one row each."""
        import pandas as pd

        return pd.DataFrame([asdict(e) for e in self.egos], columns=list(EgoSummary.__dataclass_fields__))


def _max(a: float, b: float) -> float:
    """np.maximum of two floats (NaN when either is)."""
    return a if a >= b else (b if b >= a else math.nan)


class TrackStats:
    """The accumulators of the active egos: arrays (one entry per ego, :meth:`update`) or,
    for the loop's small-ego step, one list of Python floats per ego (:meth:`update_one`,
    the same arithmetic); whichever was updated last is converted when the other is used."""

    def __init__(self, per_ego: list[dict[str, float]]) -> None:
        self._rows: list[list[float]] | None = [[float(st[k]) for k in STAT_KEYS] for st in per_ego]
        self._arrays: dict[str, FloatArray] | None = None

    @property
    def arrays(self) -> dict[str, FloatArray]:
        """The accumulators as arrays by key (:data:`STAT_KEYS`)."""
        if self._arrays is None:
            rows = self._rows or []
            self._arrays = {k: np.array([r[j] for r in rows], dtype=float) for j, k in enumerate(STAT_KEYS)}
            self._rows = None
        return self._arrays

    @property
    def rows(self) -> list[list[float]]:
        """The accumulators as one list per ego, in :data:`STAT_KEYS` order."""
        if self._rows is None:
            cols = [self.arrays[k].tolist() for k in STAT_KEYS]
            self._rows = [list(r) for r in zip(*cols)]
            self._arrays = None
        return self._rows

    def update(self, e: FloatArray, theta: FloatArray, theta0: FloatArray, v: FloatArray, last_gamma: FloatArray,
               gamma: FloatArray, l: FloatArray, dt: float, keep: npt.NDArray[np.bool_] | None = None,
               lane_dev: FloatArray | None = None, v_next: FloatArray | None = None) -> None:
        """Add one step at time t (the state before the step; v, last_gamma: the last step's
        speed [m/s] and steering [rad]; lane_dev [m]: A against its network lane);
        ``keep``: only these egos count (None: all)."""
        a = self.arrays
        n1 = a["n"] + 1
        new = {
            "n": n1,
            "sum_e2": a["sum_e2"] + e * e,
            "max_e": np.maximum(a["max_e"], np.abs(e)),
            "sum_ld2": a["sum_ld2"] + (0.0 if lane_dev is None else lane_dev * lane_dev),
            "max_ld": a["max_ld"] if lane_dev is None else np.maximum(a["max_ld"], np.abs(lane_dev)),
            "max_decel": (a["max_decel"] if v_next is None else
                          np.where(n1 > 1, np.maximum(a["max_decel"], (v - v_next) / dt), a["max_decel"])),
            "max_dtheta": np.maximum(a["max_dtheta"], np.abs(wrap_angle(theta - theta0))),
            "max_alat": np.maximum(a["max_alat"], np.abs(v**2 * np.tan(last_gamma) / l)),
            "max_gamma_rate": np.where(n1 > 1, np.maximum(a["max_gamma_rate"], np.abs(gamma - last_gamma) / dt),
                                       a["max_gamma_rate"]),
        }
        self._arrays = new if keep is None else {k: np.where(keep, new[k], a[k]) for k in STAT_KEYS}

    def update_one(self, i: int, e: float, theta: float, theta0: float, v: float, last_gamma: float,
                   gamma: float, l: float, dt: float, lane_dev: float | None, v_next: float) -> None:
        """:meth:`update` of ego i alone on Python floats (the same arithmetic)."""
        r = self.rows[i]
        n, sum_e2, max_e, max_dtheta, max_alat, max_gr, sum_ld2, max_ld, max_decel = r
        n1 = n + 1
        later = n1 > 1
        r[0] = n1
        r[1] = sum_e2 + e * e
        r[2] = _max(max_e, abs(e))
        r[3] = _max(max_dtheta, abs(wrap_angle_one(theta - theta0)))
        r[4] = _max(max_alat, abs(v * v * math.tan(last_gamma) / l))
        r[5] = _max(max_gr, abs(gamma - last_gamma) / dt) if later else max_gr
        if lane_dev is not None:
            r[6] = sum_ld2 + lane_dev * lane_dev
            r[7] = _max(max_ld, abs(lane_dev))
        else:
            r[6] = sum_ld2 + 0.0
        r[8] = _max(max_decel, (v - v_next) / dt) if later else max_decel

    def per_ego(self) -> list[dict[str, float]]:
        """The accumulators back as one dict per ego."""
        return [{k: (int(r[j]) if k == "n" else float(r[j])) for j, k in enumerate(STAT_KEYS)} for r in self.rows]


def summarise(veh_id: str, controller: str, st: dict[str, Any], distance: float, completed: bool, reason: str,
              depart_time: float, end_time: float, route_coverage: float = math.nan, gains: str = "") -> EgoSummary:
    """An ego's summary from its accumulators; ``completed`` only with the whole route
    driven (``route_coverage`` >= 0.99 where it is known)."""
    n = max(st["n"], 1)
    if route_coverage == route_coverage:  # known (not NaN)
        completed = completed and route_coverage >= 0.99
    return EgoSummary(veh_id, controller, math.sqrt(st["sum_e2"] / n), st["max_e"], st["max_dtheta"],
                      st["max_alat"], st["max_gamma_rate"], distance, completed, reason, depart_time, end_time,
                      math.sqrt(st["sum_ld2"] / n), st["max_ld"], route_coverage, st.get("max_decel", 0.0), gains)


def not_driven(veh_id: str, controller: str, reason: str, t: float) -> EgoSummary:
    """The summary of an ego left to SUMO (its route could not be driven)."""
    nan = math.nan
    return EgoSummary(veh_id, controller, nan, nan, nan, nan, nan, 0.0, False, f"not driven: {reason}", t, t)
