"""SUMO's console: where its own messages go while sumo_pf counts them from its log.

SUMO (1.28) has no option that keeps its warnings in a log file (``--log``, ``--error-log``)
but off the terminal: ``--no-warnings`` drops them from the log too (the bundled urban run's
8 emergency-braking warnings then counted 0). libsumo writes them to the process's
standard error (file descriptor 2), socket TraCI's SUMO to the one it inherits. So for a run
whose log sumo_pf reads, :func:`sumo_console` points descriptor 2 at a file for the run and
keeps Python's own ``sys.stderr`` (and the logging handlers writing to it) on the terminal.
Nothing is lost: every message is in SUMO's log, which sumo_pf parses and counts by kind
(:func:`sumo_pf.sumo.safety.warning_kinds`).
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import sys
from pathlib import Path
from typing import Iterator

__all__ = ["sumo_console"]


def _stream_handlers(stream: object) -> list[logging.StreamHandler]:
    loggers = [logging.getLogger()] + [lg for lg in logging.Logger.manager.loggerDict.values()
                                        if isinstance(lg, logging.Logger)]
    return [h for lg in loggers for h in lg.handlers
            if isinstance(h, logging.StreamHandler) and getattr(h, "stream", None) is stream]


def _fd_of(stream: object) -> int | None:
    try:
        return int(stream.fileno())  # type: ignore[attr-defined]
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        return None


@contextlib.contextmanager
def sumo_console(path: str | Path) -> Iterator[Path]:
    """Within the block, what is written to file descriptor 2 by SUMO goes to ``path``
    (appended); Python's ``sys.stderr`` and the logging handlers on it stay where they were.
    Yields the path."""
    p = Path(path)
    for s in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            s.flush()
    saved = os.dup(2)
    fh = open(p, "ab")
    old = sys.stderr
    term = None
    handlers: list[logging.StreamHandler] = []
    try:
        os.dup2(fh.fileno(), 2)
        if _fd_of(old) == 2:  # Python's stderr is the descriptor: keep it on the terminal
            term = open(saved, "w", buffering=1, encoding=getattr(old, "encoding", None) or "utf-8",
                        errors="backslashreplace", closefd=False)
            handlers = _stream_handlers(old)
            for h in handlers:
                h.setStream(term)
            sys.stderr = term
        yield p
    finally:
        if term is not None:
            with contextlib.suppress(Exception):
                term.flush()
            sys.stderr = old
            for h in handlers:
                h.setStream(old)
            term.close()
        os.dup2(saved, 2)
        os.close(saved)
        fh.close()
