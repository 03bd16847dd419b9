"""Reference lines kept on disk across runs.

A route's lane-true reference line (:func:`~sumo_pf.core.reference.reference_line`) is
most of what a many-ego run spends (its window LPs); a batch or evaluate study runs the
same network and demand again and again. :class:`ReferenceLineStore` keeps each line in
one ``.npz`` file named by a SHA-256 of the call's exact inputs (the polyline's float
bytes, every option, the speed band's arrays) and of a version: the source of the modules
that compute the line and the numpy and scipy versions. A stored line is therefore the
line the call computes, bit for bit (float64 arrays stored as they are), and any change
to the code or the libraries gives new keys (stale files are never read). The warnings
the computation gave are stored with it and given again on a hit.

The directory is the user cache (``$SUMO_PF_CACHE_DIR``, as for the gain designs); it is
kept under ``max_bytes`` by removing the least recently used files. Unreadable or foreign
files are ignored (computed again); a directory that cannot be written leaves the lines
uncached (logged at debug level).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pathlib
import warnings
import zipfile
from typing import Any

import numpy as np

from .reference import Departure, ReferenceLine, SpeedBand, reference_line
from .usercache import user_cache_directory

__all__ = ["ReferenceLineStore"]

_log = logging.getLogger(__name__)

# the modules whose source decides a reference line (any edit: new keys)
_SOURCES = ("reference.py", "_lapack.py", "turnaround.py", "linestore.py")
_FIELDS = ("s", "x", "y", "psi", "kappa", "dkappa")


class ReferenceLineStore:
    """Reference lines on disk under ``directory``, at most ``max_bytes`` bytes of them
    (default 1 GiB; a 2 km route's line is ~0.2 MB)."""

    def __init__(self, directory: "str | os.PathLike[str]", max_bytes: int = 1 << 30) -> None:
        if not int(max_bytes) > 0:
            raise ValueError(f"ReferenceLineStore: max_bytes must be > 0, got {max_bytes!r}")
        self.directory = pathlib.Path(directory)
        self.max_bytes = int(max_bytes)
        self.hits = 0  #: lines read from the store
        self.misses = 0  #: lines computed (and stored)
        self._version: str | None = None
        self._puts = 0

    @classmethod
    def default(cls) -> "ReferenceLineStore | None":
        """The user cache directory: ``$SUMO_PF_CACHE_DIR`` (empty or ``off``: no store),
        else ``$XDG_CACHE_HOME/sumo_pf`` or ``~/.cache/sumo_pf``; under it ``reference-lines``."""
        directory = user_cache_directory("reference-lines")
        return None if directory is None else cls(directory)

    def version(self) -> str:
        """SHA-256 of the computing modules' sources and the numpy and scipy versions."""
        if self._version is None:
            import scipy

            h = hashlib.sha256()
            here = os.path.dirname(__file__)
            for name in _SOURCES:
                with open(os.path.join(here, name), "rb") as fh:
                    h.update(fh.read())
            h.update(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
            self._version = h.hexdigest()
        return self._version

    def key(self, P: np.ndarray, kappa_limit: float, options: dict[str, Any],
            speed_band: SpeedBand | None) -> str:
        """The file key of a :func:`reference_line` call: its inputs' exact bytes and reprs."""
        h = hashlib.sha256(self.version().encode())
        P = np.ascontiguousarray(P, dtype=float)
        h.update(repr((P.shape, float(kappa_limit), sorted(options.items()))).encode())
        h.update(P.tobytes())
        if speed_band is None:
            h.update(b"no band")
        else:
            for a in (speed_band.start, speed_band.kappa, speed_band.margin):
                h.update(repr(a.shape).encode())
                h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        return h.hexdigest()

    def reference_line(self, P: np.ndarray, kappa_limit: float, *, speed_band: SpeedBand | None = None,
                       **options: Any) -> ReferenceLine:
        """:func:`reference_line` with the same arguments, read from the store when it holds
        it (its warnings given again); a computed line is stored. Errors are not stored."""
        P = np.asarray(P, dtype=float)
        try:
            key = self.key(P, kappa_limit, options, speed_band)
        except OSError as exc:  # the sources unreadable (e.g. a zipped install): no store
            _log.debug("reference line store: no version key (%s): computing without it", exc)
            return reference_line(P, kappa_limit, speed_band=speed_band, **options)
        hit = self._get(key)
        if hit is not None:
            line, said = hit
            self.hits += 1
            for category, text in said:
                warnings.warn(text, category, stacklevel=2)
            return line
        caught: list[warnings.WarningMessage] = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                line = reference_line(P, kappa_limit, speed_band=speed_band, **options)
        finally:  # given to the caller's filters as the computation gave them (also on an error)
            said = [(w.category, str(w.message)) for w in caught]
            for category, text in said:
                warnings.warn(text, category, stacklevel=2)
        self.misses += 1
        self._put(key, line, said)
        return line

    # -- files ------------------------------------------------------------------
    def _file(self, key: str) -> pathlib.Path:
        return self.directory / f"{key}.npz"

    def _get(self, key: str) -> tuple[ReferenceLine, list[tuple[type[Warning], str]]] | None:
        f = self._file(key)
        try:
            with np.load(f, allow_pickle=False) as z:
                if str(z["key"]) != key:
                    return None
                arrays = [np.array(z[n], dtype=float) for n in _FIELDS]
                deps = tuple(Departure(*map(float, row)) for row in np.array(z["departures"], dtype=float))
                said = [(_category(c), str(t)) for c, t in json.loads(str(z["warnings"]))]
            if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
                return None
            os.utime(f)  # recently used: kept when the store is trimmed
            s, x, y, psi, kappa, dkappa = arrays
            return ReferenceLine(s, x, y, psi, kappa, dkappa, deps), said
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as exc:
            _log.debug("reference line store: %s unreadable (%s): computing again", f, exc)
            return None

    def _put(self, key: str, line: ReferenceLine, said: list[tuple[type[Warning], str]]) -> None:
        f = self._file(key)
        deps = np.array([[d.s_start, d.s_end, d.s_max, d.max_deviation, d.needed_radius]
                         for d in line.departures], dtype=float).reshape(-1, 5)
        text = json.dumps([[c.__name__, t] for c, t in said])
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            tmp = self.directory / f"{key}.{os.getpid()}.tmp.npz"
            np.savez(tmp, key=np.array(key), departures=deps, warnings=np.array(text),
                     **{n: getattr(line, n) for n in _FIELDS})
            os.replace(tmp, f)
        except OSError as exc:
            _log.debug("reference line store: cannot write %s (%s)", f, exc)
            return
        self._puts += 1
        if self._puts % 64 == 1:
            self.trim()

    def trim(self) -> None:
        """Remove the least recently used lines until the store holds at most 3/4 of
        ``max_bytes`` (only when it holds more than ``max_bytes``)."""
        try:
            files = [(e.stat().st_mtime, e.stat().st_size, e.path) for e in os.scandir(self.directory)
                     if e.name.endswith(".npz") and e.is_file()]
        except OSError as exc:
            _log.debug("reference line store: cannot list %s (%s)", self.directory, exc)
            return
        total = sum(size for _, size, _ in files)
        if total <= self.max_bytes:
            return
        for _, size, path in sorted(files):
            if total <= 0.75 * self.max_bytes:
                break
            try:
                os.remove(path)
                total -= size
            except OSError:
                pass


def _category(name: str) -> type[Warning]:
    """The warning class named ``name`` (builtin categories; others as UserWarning)."""
    import builtins

    cat = getattr(builtins, str(name), None)
    return cat if isinstance(cat, type) and issubclass(cat, Warning) else UserWarning
