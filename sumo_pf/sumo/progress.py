"""Progress of a run: a bar on a terminal, else an INFO record per interval of simulated time."""

from __future__ import annotations

import logging
import math
import sys
from typing import Any

__all__ = ["Progress"]

_log = logging.getLogger("sumo_pf.sumo.loop")


class Progress:
    """Reports a run's progress: ``update(t, active, done)`` after each step, ``close()`` at the end.

    On a terminal (stderr is a tty, tqdm installed) a bar of steps up to ``end`` [s];
    otherwise one INFO record on logger ``sumo_pf.sumo.loop`` every ``interval`` [s] of
    simulated time."""

    def __init__(self, t0: float, dt: float, end: float | None, interval: float) -> None:
        self.interval = float(interval)
        self._bar: Any = None
        self._next = math.inf
        if sys.stderr.isatty():
            try:
                from tqdm import tqdm

                total = round((end - t0) / dt) if end is not None else None
                self._bar = tqdm(total=total, unit="step", file=sys.stderr, leave=False, mininterval=0.5, delay=3.0)
            except ImportError:  # pragma: no cover
                self._bar = None
        if self._bar is None:
            self._next = t0 + self.interval

    def update(self, t: float, active: int, done: int) -> None:
        if self._bar is not None:
            self._bar.update(1)
        elif t >= self._next - 1e-9:
            self._next += self.interval
            _log.info("t=%.1f s: %d ego(s) steered, %d done", t, active, done)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
