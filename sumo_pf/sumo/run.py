"""Run a SUMO scenario with controlled egos: the library call behind ``sumo-pf run``."""

from __future__ import annotations

import contextlib
import hashlib
import logging
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Callable, Literal, Mapping, overload

from ..log import provenance
from .attach import attach
from .backend import BackendKind, open_backend, sumo_version
from .egos import EgoSelector
from .errors import EgoError
from .loop import LoopOptions
from .console import sumo_console
from .network import RoadNetwork, load_network
from .scenario import ScenarioFiles
from .stats import RunResult

if TYPE_CHECKING:
    import pandas as pd

_log = logging.getLogger(__name__)

__all__ = ["RunRequest", "run_sumo", "file_sha256"]


def file_sha256(path: str | FsPath) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True)
class RunRequest:
    """One SUMO run: files, egos, loop options, backend ("libsumo", "traci", "gui"),
    step length [s] (None: the config's), begin/end [s], extra SUMO options; gui_overlay:
    "paths" (draw each ego's path, A and D in sumo-gui) or "none"."""

    files: ScenarioFiles
    selector: EgoSelector
    options: LoopOptions = LoopOptions()
    backend: BackendKind = "libsumo"
    step_length: float | None = None
    begin: float | None = None
    extra_args: tuple[str, ...] = ()
    label: str = "sumo_pf"
    stop_when_egos_done: bool = True
    gui_overlay: str = "paths"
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


@overload
def run_sumo(req: RunRequest, out: str | FsPath | None = None, *, keep_rows: Literal[True],
             params: Mapping[str, object] | None = None, network: RoadNetwork | None = None,
             warn: Callable[[str], None] | None = None) -> "tuple[RunResult, pd.DataFrame]": ...


@overload
def run_sumo(req: RunRequest, out: str | FsPath | None = None, keep_rows: bool = False,
             params: Mapping[str, object] | None = None, network: RoadNetwork | None = None,
             warn: Callable[[str], None] | None = None) -> "tuple[RunResult, pd.DataFrame | None]": ...


def run_sumo(req: RunRequest, out: str | FsPath | None = None, keep_rows: bool = False,
             params: Mapping[str, object] | None = None, network: RoadNetwork | None = None,
             warn: Callable[[str], None] | None = None) -> "tuple[RunResult, pd.DataFrame | None]":
    """Run; returns the result and (if ``keep_rows``) the log as a DataFrame.

    A thin user of :func:`sumo_pf.attach`: start SUMO, attach, step to the end. The log
    streams to ``out`` as the run goes, so an interrupted run keeps what it wrote; its
    metadata records versions, network hash and parameters. ``network``: an already loaded
    network of ``req.files.net_file`` (large maps take seconds to read); ``warn``: where
    warnings go (default: logger ``sumo_pf``; they are also in the result).
    """
    if network is None:
        network = load_network(req.files.net_file, req.selector.base.vehicle,
                               a_lat_max=req.options.band_a_lat(req.selector.base.limits))
    if network.has_junction_links and not network.has_internal:
        (warn or _log.warning)(
            f"network {req.files.net_file} has no internal junction lanes (built with --no-internal-links): "
            "paths through junctions join the lane ends directly, rounded to what the vehicle can drive; "
            "rebuild the network with internal links for SUMO's junction geometry")
    meta = provenance({**(params or {}), "sumo_args": req.sumo_args(), "backend": req.backend})
    meta["sumo.version"] = sumo_version(req.backend)
    meta["network.file"] = str(req.files.net_file)
    meta["network.sha256"] = file_sha256(req.files.net_file)
    args = req.sumo_args()
    tmp = tempfile.TemporaryDirectory(prefix="sumo_pf_safety_") if req.measure_safety else None
    if tmp is not None:
        from .safety import safety_args

        log_file = FsPath(tmp.name) / "messages.log"
        ssm_file = FsPath(tmp.name) / "ssm.xml"
        extra = safety_args(log_file, ssm_file, req.selector.ids)
        for opt in ("--log", "-l", "--message-log"):  # the user's own message log is read instead
            if opt in args[:-1]:
                log_file = FsPath(args[args.index(opt) + 1])
                extra = extra[:2] + extra[4:]
        args += extra
    console = contextlib.nullcontext() if tmp is None else sumo_console(FsPath(tmp.name) / "console.txt")
    try:
        with console, open_backend(req.backend, args, label=req.label) as sim:
            options = req.options
            if options.end is None:  # SUMO under TraCI does not stop at its end time by itself
                options = replace(options, end=sim.end_time())
            steering = attach(sim, selector=req.selector, options=options, network=network, out=out,
                              metadata=meta, keep_log=keep_rows, warn=warn,
                              stop_when_egos_done=req.stop_when_egos_done,
                              overlay=req.backend == "gui" and req.gui_overlay == "paths")
            result = steering.run(progress=options.progress)
            missing = steering.unseen(sorted(req.selector.ids))
            vtypes = sorted(sim.vtype_ids()) if req.selector.types else []
        if tmp is not None:
            from .safety import read_safety

            result.safety = read_safety(log_file, ssm_file)
    except BaseException:
        if tmp is not None:  # SUMO's own words on what went wrong (its warnings are in its log)
            con = FsPath(tmp.name) / "console.txt"
            for line in (con.read_text(errors="replace").splitlines() if con.exists() else []):
                if line.strip() and not line.startswith("Warning:"):
                    print(line, file=sys.stderr)
        raise
    finally:
        if tmp is not None:
            tmp.cleanup()
    unknown = sorted(set(req.selector.types) - set(vtypes))
    if unknown:  # a selector that matches nothing is a typo, not "no such vehicle yet"
        own = [t for t in vtypes if not t.startswith("DEFAULT_")] or vtypes
        raise EgoError(f"--ego-type {', '.join(unknown)}: no such vType in this scenario; its vTypes are "
                       f"{', '.join(own)}" + (f" (log kept in {out})" if out else ""))
    if missing:
        raise EgoError(f"ego vehicle(s) {', '.join(missing)} never departed (unknown id, or departing after "
                       f"the end): check the route file's vehicle ids or raise --end"
                       + (f"; log so far kept in {out}" if out else ""))
    if not result.egos:
        types = f" (no vehicle of vType {', '.join(sorted(req.selector.types))} departed)" if req.selector.types else ""
        raise EgoError(f"no ego was driven{types}: select egos with --ego ID, --ego-type TYPE or a "
                       "<param key=\"sumo_pf.controller\" value=\"offset\"/> on a vehicle or vType")
    return result, (steering.to_pandas() if keep_rows else None)
