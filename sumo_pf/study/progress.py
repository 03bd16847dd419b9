"""Progress of many runs (``evaluate``, ``batch``) on stderr: a bar on a terminal, plain
lines in a log (no ``\\r``), and each distinct warning shown once, with a count at the end."""

from __future__ import annotations

import sys
import time
from collections import Counter
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """``update()`` after each run, ``warn(msg)`` for a run's warning, ``close()`` at the end.

    On a terminal: a tqdm bar, warnings printed above it. Otherwise one line
    ``sumo-pf: DESC: done/total runs ...`` at most every ``interval`` seconds of wall
    time and at the end. A warning seen again is counted, not printed again.
    """

    def __init__(self, total: int, desc: str, unit: str = "run", stream: TextIO | None = None,
                 interval: float = 10.0, delay: float = 0.0) -> None:
        self.total, self.desc, self.unit = int(total), desc, unit
        self.stream = stream if stream is not None else sys.stderr
        self.interval = float(interval)
        self.done = 0
        self.failed = 0
        self.warnings: Counter[str] = Counter()
        self._t0 = self._last = time.monotonic()
        isatty = getattr(self.stream, "isatty", None)
        self._bar = None
        if isatty is not None and isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, unit=unit, file=self.stream, desc=desc, delay=delay,
                             smoothing=0.1, leave=False)

    def _line(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def warn(self, message: str) -> None:
        self.warnings[message] += 1
        if self.warnings[message] == 1:
            self._line(f"sumo-pf: warning: {message}")

    def update(self, n: int = 1, failed: bool = False) -> None:
        self.done += n
        self.failed += int(failed)
        if self._bar is not None:
            self._bar.update(n)
            if self.failed:
                self._bar.set_postfix(failed=self.failed, refresh=False)
            return
        now = time.monotonic()
        if self.done >= self.total or now - self._last >= self.interval:
            self._last = now
            fail = f", {self.failed} failed" if self.failed else ""
            self._line(f"sumo-pf: {self.desc}: {self.done}/{self.total} {self.unit}s done{fail}, "
                       f"{now - self._t0:.0f} s")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        for msg, n in self.warnings.items():
            if n > 1:
                short = msg if len(msg) <= 100 else msg[:97] + "..."
                print(f"sumo-pf: the warning above came {n} times (once per run): {short}", file=self.stream)
        self.warnings.clear()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
