"""Speed caps along a path: the curve speed and lane limits, reachable by braking."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

__all__ = ["speed_envelope"]


class _Sampled(Protocol):
    @property
    def s(self) -> npt.NDArray[np.float64]: ...

    @property
    def kappa(self) -> npt.NDArray[np.float64]: ...


def speed_envelope(path: _Sampled, a_lat_max: float | None, decel: float,
                   limits: npt.ArrayLike | None = None, v_max: float = 70.0) -> npt.NDArray[np.float64]:
    """Speed cap [m/s] at the path samples, reachable by braking at ``decel`` [m/s^2]:
    v(s)^2 = min over s' >= s of cap(s')^2 + 2 decel (s' - s), where cap is the curve
    speed sqrt(a_lat_max/|kappa|) (None: no curve cap) and the lane limits [m/s]."""
    s = np.asarray(path.s, dtype=float)
    cap2 = np.full(len(s), v_max**2)
    if a_lat_max is not None:
        cap2 = np.minimum(cap2, a_lat_max / np.maximum(np.abs(path.kappa), 1e-9))
    if limits is not None:
        cap2 = np.minimum(cap2, np.asarray(limits, dtype=float) ** 2)
    q = cap2 + 2.0 * decel * s
    env2 = np.minimum.accumulate(q[::-1])[::-1] - 2.0 * decel * s
    out: npt.NDArray[np.float64] = np.sqrt(np.maximum(env2, 0.0))
    return out
