"""The per-step log: one row per step and vehicle, SI units and radians.

Rows are streamed to disk in chunks (Parquet row groups or CSV appends) so a long
run's memory stays flat and an interrupted run keeps what it wrote. Every file
states how it was made (package versions, parameters) in its metadata: Parquet
key-value metadata, or a JSON sidecar ``FILE.meta.json`` for CSV.
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from .core.simulate import STAGE_FIELDS

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["CORE_COLUMNS", "SUMO_COLUMNS", "STAGE_COLUMNS", "sumo_columns", "LogWriter", "LogCollector", "LogTee",
           "OutputError", "check_writable", "provenance"]

CORE_COLUMNS: tuple[str, ...] = (
    "t", "veh_id", "x", "y", "psi", "s", "e", "theta", "theta0",
    "kappa", "gamma", "gamma_ff", "gamma_fb", "v",
)
"""t [s], veh_id, x/y of sensor point A [m], psi [rad], s [m] of D, e [m] (>0: A left
of path), theta = psi - psi_D [rad], theta0 [rad], kappa [1/m] at D, gamma and its
parts [rad], v [m/s] of the rear axle."""

SUMO_COLUMNS: tuple[str, ...] = CORE_COLUMNS + (
    "lane_id", "lane_lat", "lane_dev", "path_dev",
)
"""Plus SUMO's lane id and SUMO's own lateral lane position [m] (>0 left); lane_dev [m]:
signed distance (>0 left) of A from the centre line of the lane the route means
(network lane polylines); path_dev [m]: the path's own distance from it at D. The one list of
the SUMO loop's columns: the loop's row (:meth:`sumo_pf.sumo.loop.StepLoop.control`) names
every value, the sinks write these."""

STAGE_COLUMNS: tuple[str, ...] = STAGE_FIELDS
"""Added when a sensor, actuator or plant model is on (the same as
:data:`sumo_pf.core.simulate.STAGE_FIELDS`): the controller's command gamma_cmd [rad]
(gamma is then the mean road-wheel angle over the step) and what the sensor delivered,
e_meas [m], theta_meas [rad], kappa_meas [1/m]; e, theta, kappa stay the true values."""


def sumo_columns(staged: bool = False) -> tuple[str, ...]:
    """The SUMO loop's columns: :data:`SUMO_COLUMNS`, plus :data:`STAGE_COLUMNS` when staged."""
    return SUMO_COLUMNS + (STAGE_COLUMNS if staged else ())


class LogCollector:
    """A sink that keeps the rows in memory; :meth:`to_pandas` gives the per-step log."""

    def __init__(self, columns: tuple[str, ...] = SUMO_COLUMNS) -> None:
        self.columns = columns
        self.rows: list[Mapping[str, object]] = []

    def __call__(self, row: Mapping[str, object]) -> None:
        self.rows.append(row)

    def to_pandas(self) -> "pd.DataFrame":
        import pandas as pd

        if not self.rows:
            return pd.DataFrame(columns=list(self.columns))
        return pd.DataFrame({c: np.concatenate([np.atleast_1d(np.asarray(r[c])) for r in self.rows])
                             for c in self.columns})


class LogTee:
    """A sink passing each row to several sinks (e.g. a LogWriter and a LogCollector)."""

    def __init__(self, *sinks: Any) -> None:
        self.sinks = [s for s in sinks if s is not None]

    def __call__(self, row: Mapping[str, object]) -> None:
        for s in self.sinks:
            s(row)


class OutputError(OSError):
    """An output file cannot be written; raised before a run starts."""


def check_writable(path: str | os.PathLike) -> FsPath:
    """Fail early (before any simulation) if ``path`` cannot be created."""
    p = FsPath(path)
    if p.suffix.lower() not in (".csv", ".parquet"):
        raise OutputError(f"--out {p}: use a .csv or .parquet file name")
    parent = p.parent if str(p.parent) else FsPath(".")
    if not parent.exists():
        raise OutputError(f"--out {p}: folder {parent} does not exist (create it first)")
    if p.is_dir():
        raise OutputError(f"--out {p}: is a folder, give a file name")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise OutputError(f"--out {p}: not writable (check permissions or pick another path)")
    return p


def _json_value(obj: object) -> object:
    """JSON form of what parameters hold: dataclasses as objects of their fields, paths
    as strings, numpy numbers as numbers, sets as sorted lists (``json.dumps`` default)."""
    import dataclasses

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    if isinstance(obj, (np.integer, np.floating, np.bool_)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=str)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, Mapping):
        return dict(obj)
    return str(obj)


def provenance(params: Mapping[str, object] | None = None) -> dict[str, str]:
    """How a result was made: versions, and the parameters as one JSON object
    (``sumo_pf.params``; e.g. ``"gains": {"k1": -0.8, "k2": 0.02}``, SI units and radians)."""
    from . import __version__

    meta = {
        "sumo_pf.version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    if params:
        meta["sumo_pf.params"] = json.dumps(params, sort_keys=True, default=_json_value)
    return meta


class LogWriter:
    """Chunked writer for .parquet or .csv; use as a context manager.

    ``append`` takes a mapping column -> 1-D array (one entry per vehicle) and
    buffers rows; every ``chunk_rows`` rows they are written out.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        columns: tuple[str, ...] = CORE_COLUMNS,
        metadata: Mapping[str, str] | None = None,
        chunk_rows: int = 50_000,
    ) -> None:
        self.path = check_writable(path)
        self.columns = columns
        self.metadata = dict(metadata or {})
        self.chunk_rows = chunk_rows
        self._buf: list[dict[str, np.ndarray]] = []
        self._nbuf = 0
        self._pq: Any = None
        self._csv_started = False
        self.rows_written = 0
        self._closed = False
        if self.path.suffix.lower() == ".csv":
            meta_path = self.path.with_name(self.path.name + ".meta.json")
            meta_path.write_text(json.dumps(self.metadata, indent=1, sort_keys=True))
            import pandas as pd

            # The header at once: the file is readable from the start of a run.
            pd.DataFrame(columns=list(columns)).to_csv(self.path, index=False)
            self._csv_started = True
        elif self.path.exists():
            self.path.unlink()

    def append(self, row: Mapping[str, object]) -> None:
        cols = {c: np.atleast_1d(np.asarray(row[c])) for c in self.columns}
        n = max(len(v) for v in cols.values())
        cols = {c: (np.repeat(v, n) if len(v) == 1 and n > 1 else v) for c, v in cols.items()}
        self._buf.append(cols)
        self._nbuf += n
        if self._nbuf >= self.chunk_rows:
            self.flush()

    def flush(self) -> None:
        if not self._buf:
            return
        import pandas as pd

        df = pd.DataFrame({c: np.concatenate([b[c] for b in self._buf]) for c in self.columns})
        self._buf.clear()
        self._nbuf = 0
        if self.path.suffix.lower() == ".csv":
            df.to_csv(self.path, mode="a" if self._csv_started else "w",
                      header=not self._csv_started, index=False)
            self._csv_started = True
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            if self._pq is None:
                schema = table.schema.with_metadata(
                    {**(table.schema.metadata or {}), **{k: str(v) for k, v in self.metadata.items()}}
                )
                self._pq = pq.ParquetWriter(self.path, schema)
            self._pq.write_table(table.cast(self._pq.schema))
        self.rows_written += len(df)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.flush()
        if self._pq is not None:
            self._pq.close()
        elif self.rows_written == 0 and self.path.suffix.lower() != ".csv":
            # An empty run still leaves a readable file with the right columns.
            self._buf.append({c: np.array([], dtype=float) for c in self.columns})
            self._nbuf = 0
            self.flush()
            if self._pq is not None:
                self._pq.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
