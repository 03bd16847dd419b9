"""Run a SUMO scenario with controlled egos: the library call behind ``sumo-pf run``."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Callable, Mapping

import numpy as np

from ..log import SUMO_COLUMNS, LogWriter, provenance
from ..sumo.backend import open_backend
from ..sumo.errors import EgoError
from ..sumo.loop import EgoSelector, LoopOptions, RunResult, StepLoop
from ..sumo.network import RoadNetwork, load_network
from ..sumo.scenario import ScenarioFiles

__all__ = ["RunRequest", "run_sumo", "file_sha256"]


def _stderr_warning(msg: str) -> None:
    import sys

    print(f"sumo-pf: warning: {msg}", file=sys.stderr)


def file_sha256(path: str | FsPath) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True)
class RunRequest:
    """One SUMO run: files, egos, loop options, backend ("libsumo", "traci", "gui"),
    step length [s] (None: the config's), begin/end [s], extra SUMO options."""

    files: ScenarioFiles
    selector: EgoSelector
    options: LoopOptions = LoopOptions()
    backend: str = "libsumo"
    step_length: float | None = None
    begin: float | None = None
    extra_args: tuple[str, ...] = ()
    label: str = "sumo_pf"
    stop_when_egos_done: bool = True
    measure_safety: bool = False  # SUMO's collision/emergency/teleport warnings and SSM on the --ego ids

    def sumo_args(self) -> list[str]:
        args = list(self.files.sumo_args)
        if self.step_length is not None:
            args += ["--step-length", repr(float(self.step_length))]
        if self.begin is not None:
            args += ["--begin", repr(float(self.begin))]
        if self.options.end is not None:
            args += ["--end", repr(float(self.options.end))]
        args += ["--no-step-log", "true", "--duration-log.disable", "true"]
        return args + list(self.extra_args)


@dataclass
class _Collector:
    """Keeps log rows in memory (for plots and the paper comparison)."""

    rows: list = field(default_factory=list)

    def __call__(self, row: Mapping[str, object]) -> None:
        self.rows.append(row)

    def frame(self):
        import pandas as pd

        if not self.rows:
            return pd.DataFrame(columns=list(SUMO_COLUMNS))
        return pd.DataFrame({c: np.concatenate([np.atleast_1d(r[c]) for r in self.rows]) for c in SUMO_COLUMNS})


def run_sumo(req: RunRequest, out: str | FsPath | None = None, keep_rows: bool = False,
             params: Mapping[str, object] | None = None, network: RoadNetwork | None = None,
             warn: Callable[[str], None] | None = None) -> tuple[RunResult, object]:
    """Run; returns the result and (if ``keep_rows``) the log as a DataFrame.

    The log streams to ``out`` as the run goes, so an interrupted run keeps what it
    wrote; its metadata records versions, network hash and parameters. ``network``:
    an already loaded network of ``req.files.net_file`` (large maps take seconds to
    read); ``warn``: where warnings go (default stderr; they are also in the result).
    """
    if network is None:
        network = load_network(req.files.net_file, req.selector.base.vehicle)
    if network.has_junction_links and not network.has_internal:
        (warn or _stderr_warning)(
            f"network {req.files.net_file} has no internal junction lanes (built with --no-internal-links): "
            "paths through junctions join the lane ends directly, rounded to what the vehicle can drive; "
            "rebuild the network with internal links for SUMO's junction geometry")
    meta = provenance({**(params or {}), "sumo_args": req.sumo_args(), "backend": req.backend})
    meta["sumo.version"] = "1.28.0"
    meta["network.file"] = str(req.files.net_file)
    meta["network.sha256"] = file_sha256(req.files.net_file)
    writer = LogWriter(out, SUMO_COLUMNS, meta) if out else None
    collector = _Collector() if keep_rows else None

    def sink(row):
        if writer is not None:
            writer.append(row)
        if collector is not None:
            collector(row)

    import tempfile

    from ..sumo.safety import read_safety, safety_args

    tmp = tempfile.TemporaryDirectory(prefix="sumo_pf_safety_") if req.measure_safety else None
    args = req.sumo_args()
    if tmp is not None:
        log_file = FsPath(tmp.name) / "messages.log"
        ssm_file = FsPath(tmp.name) / "ssm.xml"
        extra = safety_args(log_file, ssm_file, req.selector.ids)
        for opt in ("--log", "-l", "--message-log"):  # the user's own message log is read instead
            if opt in args[:-1]:
                log_file = FsPath(args[args.index(opt) + 1])
                extra = extra[:2] + extra[4:]
        args += extra
    try:
        with open_backend(req.backend, args, label=req.label) as sim:
            loop = StepLoop(sim, network, req.selector, req.options, sink=sink, warn=warn)
            result = loop.run(stop_when_egos_done=req.stop_when_egos_done)
            missing = loop.unseen(sorted(req.selector.ids))
    finally:
        if writer is not None:
            writer.close()
    if tmp is not None:
        result.safety = read_safety(log_file, ssm_file)
        tmp.cleanup()
    if writer is not None:
        result.rows_written = writer.rows_written
    if missing:
        raise EgoError(f"ego vehicle(s) {', '.join(missing)} never departed (unknown id, or departing after "
                       f"the end): check the route file's vehicle ids or raise --end"
                       + (f"; log so far kept in {out}" if out else ""))
    if not result.egos:
        types = f" (no vehicle of vType {', '.join(sorted(req.selector.types))} departed)" if req.selector.types else ""
        raise EgoError(f"no ego was driven{types}: select egos with --ego ID, --ego-type TYPE or a "
                       "<param key=\"sumo_pf.controller\" value=\"offset\"/> on a vehicle or vType")
    return result, (collector.frame() if collector is not None else None)
