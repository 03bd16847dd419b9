"""Studies: maps x controllers x parameter grids x seeds, run on Dask distributed.

A study file (TOML, or YAML) is validated into a frozen :class:`Study`::

    name = "gains"
    maps = ["roundabout", "urban", {path = "networks/highway/highway.net.xml", name = "highway"}]
    controllers = ["offset", "stanley"]
    seeds = [1, 2]
    [grid]            # every combination is run; scalars are one value
    k1 = [-0.8, -1.5]
    k2 = [0.02, 0.1]
    [settings]        # fixed for the whole study
    step_length = 0.1

Grid keys (:data:`GRID_KEYS`): k1 [-], k2 [1/m], d, l, front_overhang [m], gamma_max [deg],
a_lat_max [m/s^2] (the ego's parameters), speed [m/s] (constant-speed longitudinal mode),
step_length [s], scale (SUMO's ``--scale`` of the demand), traffic [veh/h] (background on
maps given as a bare network), and the real-ego stages (the ``sumo_pf.*`` route-file keys):
steer_delay, steer_tau [s], steer_rate_max [deg/s], sensor_delay [s], sensor_rate [Hz],
noise_e [m], noise_heading [deg], noise_kappa [1/m] (the noise seed is the run's seed).
Maps: a bundled name, a .sumocfg (its egos: the vehicles
with a ``sumo_pf.controller`` param, or ``egos = [...]``), or a .net.xml[.gz] (``routes``
random ego routes are generated, as by ``sumo-pf evaluate``).

Each run is one :func:`~sumo_pf.sumo.run.run_sumo` call with libsumo in a worker process;
its rows land in ``OUT/results/run_id=<id>/part.parquet`` (written atomically: temp file and
rename) as soon as it finishes, so a killed study resumes where it stopped. A failing run
(exception, or a worker process that died) is recorded there with ``status = "failed"`` and
its ``error``; the others go on.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import logging
import os
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from ..core.params import ParameterError

if TYPE_CHECKING:
    from ..sumo.safety import WarningTally

_log = logging.getLogger(__name__)

__all__ = ["StudyError", "MapSpec", "Settings", "Study", "RunSpec", "BatchResult", "GRID_KEYS",
           "SETTINGS_KEYS", "load_study", "parse_study", "expand_study", "execute_run", "run_study",
           "load_results", "RESULT_COLUMNS"]

_STAGE_GRID: tuple[str, ...] = ("steer_delay", "steer_tau", "steer_rate_max", "sensor_delay", "sensor_rate",
                                "noise_e", "noise_heading", "noise_kappa")

GRID_KEYS: tuple[str, ...] = ("k1", "k2", "d", "l", "front_overhang", "gamma_max", "a_lat_max",
                              "speed", "step_length", "scale", "traffic") + _STAGE_GRID
"""Parameters a study may sweep (see the module docstring for units)."""

_EGO_KEYS = ("k1", "k2", "d", "l", "front_overhang", "gamma_max", "a_lat_max") + _STAGE_GRID

SETTINGS_KEYS: tuple[str, ...] = ("step_length", "end", "routes", "route_seed", "min_route_length",
                                  "max_route_length", "min_junctions", "traffic", "warmup", "longitudinal",
                                  "curve_cap", "speed", "scale", "write_back")
_TOP_KEYS = ("name", "maps", "controllers", "seeds", "grid", "settings", "description")
_MAP_KEYS = ("name", "path", "egos")

_SUMMARY_FLOATS = ("rms_e", "max_abs_e", "max_abs_dtheta", "max_a_lat", "max_gamma_rate", "distance",
                   "depart_time", "end_time", "p95_abs_e", "rms_lane_lat", "max_abs_lane_lat",
                   "max_abs_a_lat_filtered", "max_abs_jerk", "wall_time", "sim_time")
RESULT_COLUMNS: tuple[str, ...] = (
    ("run_key", "status", "error", "map", "route_id", "controller", "seed", "veh_id")
    + GRID_KEYS + _SUMMARY_FLOATS + ("completed", "end_reason", "gains", "steps", "worker"))
"""Columns of every result file: identity, status/error, all GRID_KEYS (NaN: the default /
the config's), the run summary per ego (units as :class:`~sumo_pf.sumo.loop.EgoSummary`;
``gains``: which gains drove the ego, designed for it unless the study sets k1/k2;
``max_abs_a_lat_filtered`` and ``max_abs_jerk`` as ``sumo-pf evaluate``), steps, worker."""


class StudyError(ParameterError):
    """A study file is missing or invalid; the message names the file and the key."""


# --------------------------------------------------------------------------- the study file
@dataclass(frozen=True)
class MapSpec:
    """A map: display name, source (bundled name or path), ego ids (empty: by param)."""

    name: str
    source: str
    egos: tuple[str, ...] = ()


@dataclass(frozen=True)
class Settings:
    """Fixed for the whole study: step_length [s], end [s] (None: the config's, or for a
    bare network depart + 60 s + route length / 2 m/s), routes per bare network,
    route_seed, min/max_route_length [m], min_junctions, traffic [veh/h], warmup [s],
    longitudinal ("sumo" / "constant"), curve_cap, speed [m/s], scale [-],
    write_back ("auto" / "route": see :class:`~sumo_pf.sumo.loop.LoopOptions`)."""

    step_length: float = 0.1
    end: float | None = None
    routes: int = 1
    route_seed: int = 0
    min_route_length: float = 300.0
    max_route_length: float = 2000.0
    min_junctions: int = 3
    traffic: float = 0.0
    warmup: float = 30.0
    longitudinal: str = "sumo"
    curve_cap: bool = True
    speed: float | None = None
    scale: float | None = None
    write_back: str = "auto"


@dataclass(frozen=True)
class Study:
    """A validated study; ``base_dir`` resolves relative map paths."""

    name: str
    maps: tuple[MapSpec, ...]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    grid: tuple[tuple[str, tuple[float, ...]], ...]
    settings: Settings = Settings()
    base_dir: str = "."
    description: str = ""

    @property
    def n_runs_per_route(self) -> int:
        n = len(self.controllers) * len(self.seeds)
        for _, vals in self.grid:
            n *= len(vals)
        return n


def _num(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise StudyError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _int(where: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise StudyError(f"{where}: expected an integer, got {v!r}")
    return int(v)


def _unknown(where: str, keys, allowed) -> None:
    bad = [k for k in keys if k not in allowed]
    if bad:
        raise StudyError(f"{where}: unknown key(s) {', '.join(map(repr, bad))}; allowed: {', '.join(allowed)}")


def parse_study(data: Mapping[str, Any], source: str = "<study>", base_dir: str = ".") -> Study:
    """Validate a decoded study (dict) into a :class:`Study`; errors name ``source`` and the key."""
    from ..core.controllers import controller_names

    if not isinstance(data, Mapping):
        raise StudyError(f"{source}: a study is a table of keys, got {type(data).__name__}")
    _unknown(source, data.keys(), _TOP_KEYS)
    name = data.get("name") or FsPath(source).stem
    if not isinstance(name, str) or not name.strip() or "/" in name:
        raise StudyError(f"{source}: name must be a non-empty string without '/', got {name!r}")
    raw_maps = data.get("maps")
    if isinstance(raw_maps, (str, Mapping)):
        raw_maps = [raw_maps]
    if not raw_maps or not isinstance(raw_maps, list):
        raise StudyError(f"{source}: maps must be a non-empty list (bundled names or paths)")
    maps: list[MapSpec] = []
    for i, m in enumerate(raw_maps):
        where = f"{source}: maps[{i}]"
        if isinstance(m, str):
            m = {"path": m}
        if not isinstance(m, Mapping):
            raise StudyError(f"{where}: a map is a string or a table with {', '.join(_MAP_KEYS)}")
        _unknown(where, m.keys(), _MAP_KEYS)
        src = m.get("path")
        if not isinstance(src, str) or not src:
            raise StudyError(f"{where}: needs path = \"<bundled name or file>\"")
        egos = m.get("egos", [])
        if isinstance(egos, str):
            egos = [egos]
        if not isinstance(egos, list) or not all(isinstance(e, str) for e in egos):
            raise StudyError(f"{where}: egos must be a list of vehicle ids")
        mname = m.get("name") or _stem(src)
        maps.append(MapSpec(str(mname), src, tuple(egos)))
    if len({m.name for m in maps}) != len(maps):
        raise StudyError(f"{source}: two maps share a name ({', '.join(m.name for m in maps)}): give name = ...")
    ctrls = data.get("controllers", ["offset"])
    if isinstance(ctrls, str):
        ctrls = [ctrls]
    if not isinstance(ctrls, list) or not ctrls:
        raise StudyError(f"{source}: controllers must be a non-empty list")
    known = controller_names()  # built-in and installed packages' (entry points)
    for c in ctrls:
        if c not in known:
            raise StudyError(f"{source}: controllers: unknown controller {c!r}; choose from "
                             f"{', '.join(known)}")
    seeds = data.get("seeds", [42])
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = [seeds]
    if not isinstance(seeds, list) or not seeds:
        raise StudyError(f"{source}: seeds must be a non-empty list of integers")
    seeds_t = tuple(_int(f"{source}: seeds", s) for s in seeds)
    raw_grid = data.get("grid", {}) or {}
    if not isinstance(raw_grid, Mapping):
        raise StudyError(f"{source}: grid must be a table of parameter = [values]")
    _unknown(f"{source}: [grid]", raw_grid.keys(), GRID_KEYS)
    grid = []
    for k in GRID_KEYS:
        if k not in raw_grid:
            continue
        vals = raw_grid[k]
        vals = vals if isinstance(vals, list) else [vals]
        if not vals:
            raise StudyError(f"{source}: grid.{k} is empty: give at least one value")
        grid.append((k, tuple(_num(f"{source}: grid.{k}", v) for v in vals)))
    raw_set = data.get("settings", {}) or {}
    if not isinstance(raw_set, Mapping):
        raise StudyError(f"{source}: settings must be a table")
    _unknown(f"{source}: [settings]", raw_set.keys(), SETTINGS_KEYS)
    both = [k for k in raw_set if k in raw_grid]
    if both:
        raise StudyError(f"{source}: {', '.join(both)} given in both [grid] and [settings]: keep one")
    kw: dict[str, Any] = {}
    d = Settings()
    for k, v in raw_set.items():
        where = f"{source}: settings.{k}"
        default = getattr(d, k)
        if k == "longitudinal":
            if v not in ("sumo", "constant"):
                raise StudyError(f"{where}: must be 'sumo' or 'constant', got {v!r}")
            kw[k] = v
        elif k == "write_back":
            from ..sumo.loop import WRITE_BACK_MODES

            if v not in WRITE_BACK_MODES:
                raise StudyError(f"{where}: must be one of {', '.join(WRITE_BACK_MODES)}, got {v!r}")
            kw[k] = v
        elif k == "curve_cap":
            if not isinstance(v, bool):
                raise StudyError(f"{where}: must be true or false, got {v!r}")
            kw[k] = v
        elif isinstance(default, int) and not isinstance(default, bool):
            kw[k] = _int(where, v)
        else:
            kw[k] = _num(where, v)
    settings = Settings(**kw)
    grid_d = dict(grid)
    for k, lo in (("step_length", 0.0), ("speed", 0.0), ("scale", -1e-12), ("traffic", -1e-12),
                  ("l", 0.0), ("a_lat_max", 0.0)):
        vals = list(grid_d.get(k, ())) + ([getattr(settings, k)] if getattr(settings, k, None) is not None
                                          and k in SETTINGS_KEYS else [])
        bad = [v for v in vals if v <= lo]
        if bad:
            raise StudyError(f"{source}: {k} must be > {max(lo, 0):g}, got {bad[0]:g}")
    for v in grid_d.get("k1", ()):
        if v == 0:
            raise StudyError(f"{source}: grid.k1 = 0 switches the feedback off: use k1 < 0")
    if settings.routes < 1:
        raise StudyError(f"{source}: settings.routes must be >= 1")
    if "speed" in grid_d and settings.longitudinal != "constant":
        settings = Settings(**{**asdict(settings), "longitudinal": "constant"})
    if settings.longitudinal == "constant" and settings.speed is None and "speed" not in grid_d:
        raise StudyError(f"{source}: longitudinal = 'constant' needs a speed (settings.speed or grid.speed)")
    desc = data.get("description", "")
    return Study(name.strip(), tuple(maps), tuple(ctrls), seeds_t, tuple(grid), settings, str(base_dir),
                 str(desc))


def load_study(path: str | os.PathLike) -> Study:
    """Read and validate a .toml (tomllib) or .yaml/.yml (pyyaml) study file."""
    p = FsPath(path)
    if not p.exists():
        raise StudyError(f"study file {p} does not exist")
    if p.is_dir():
        raise StudyError(f"study file {p} is a folder: give a .toml or .yaml file")
    text = p.read_bytes()
    if p.suffix.lower() == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text.decode("utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise StudyError(f"study file {p} is not valid TOML: {exc}") from None
    elif p.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise StudyError(f"study file {p} is not valid YAML: {' '.join(str(exc).split())}") from None
    else:
        raise StudyError(f"study file {p}: use a .toml or .yaml file")
    return parse_study(data if data is not None else {}, str(p), str(p.resolve().parent))


def _stem(src: str) -> str:
    name = FsPath(src).name
    for suf in (".net.xml.gz", ".net.xml", ".sumocfg", ".xml.gz", ".xml"):
        if name.endswith(suf):
            return name[: -len(suf)]
    return src.replace("/", "_")


# --------------------------------------------------------------------------- runs
@dataclass(frozen=True)
class RunSpec:
    """One SUMO run of a study, picklable for the workers.

    sumo_args / net_file: the scenario; ego_ids (empty: egos by ``sumo_pf.controller``
    param); params: the GRID_KEYS values of this run (others: defaults); prepare_error:
    set when the map could not be prepared (the run is then recorded as failed).
    """

    run_id: str
    map: str
    route_id: str
    controller: str
    seed: int
    params: tuple[tuple[str, float], ...]
    net_file: str
    sumo_args: tuple[str, ...]
    ego_ids: tuple[str, ...]
    step_length: float
    end: float | None
    longitudinal: str
    curve_cap: bool
    prepare_error: str = ""
    write_back: str = "auto"

    def param(self, key: str, default: float | None = None) -> float | None:
        return dict(self.params).get(key, default)


def _run_id(identity: Mapping[str, Any]) -> str:
    blob = json.dumps(identity, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def expand_study(study: Study, out_dir: str | os.PathLike) -> list[RunSpec]:
    """All runs of the study (deterministic order and ids). Bare networks get their
    ego route files written under ``out_dir/routes/``."""
    from ..sumo.errors import SumoPfError
    from ..sumo.scenario import ScenarioFiles, bundled_config

    out = FsPath(out_dir)
    s = study.settings
    grid_keys = [k for k, _ in study.grid]
    combos = list(itertools.product(*[v for _, v in study.grid])) or [()]
    specs: list[RunSpec] = []
    for m in study.maps:
        # what to run on this map: [(route_id, net_file, sumo_args(traffic), ego_ids, end, route_key, err)]
        src = m.source
        path = FsPath(src) if FsPath(src).is_absolute() else FsPath(study.base_dir) / src
        if not path.exists() and FsPath(src).exists():
            path = FsPath(src).resolve()
        targets: list[dict] = []
        try:
            is_net = src.endswith((".net.xml", ".net.xml.gz")) or (
                src.endswith((".xml", ".xml.gz")) and not src.endswith(".sumocfg"))
            if src.endswith(".sumocfg") or (not is_net and not path.exists()):
                cfg = path if src.endswith(".sumocfg") else bundled_config(src)
                files = ScenarioFiles.from_config(cfg)
                targets.append(dict(route_id="config", net_file=str(files.net_file), args=files.sumo_args,
                                    egos=m.egos, end=s.end, key=str(src), traffic_file=None))
            else:
                targets += _net_targets(m, path, study, out)
        except SumoPfError as exc:
            targets.append(dict(route_id="", net_file=str(path), args=(), egos=m.egos, end=s.end, key=src,
                                error=f"{exc.__class__.__name__}: {exc}", traffic_file=None))
        for t, c, seed, combo in itertools.product(targets, study.controllers, study.seeds, combos):
            params = dict(zip(grid_keys, combo))
            for k in ("speed", "scale", "traffic"):
                if k not in params and getattr(s, k) is not None and (k != "traffic" or s.traffic):
                    params[k] = float(getattr(s, k))
            args = tuple(t["args"])
            if t.get("traffic_file") is not None:
                args = t["traffic_file"](params.get("traffic", 0.0))
            step = float(params.get("step_length", s.step_length))
            ident = {"map": m.name, "route": t["key"], "controller": c, "seed": seed,
                     "params": sorted(params.items()), "step_length": step, "end": t["end"],
                     "longitudinal": s.longitudinal, "curve_cap": s.curve_cap, "egos": list(t["egos"])}
            if s.write_back != "auto":  # run ids of the default stay as they were
                ident["write_back"] = s.write_back
            specs.append(RunSpec(_run_id(ident), m.name, t["route_id"], c, int(seed),
                                 tuple(sorted(params.items())), t["net_file"], tuple(args), tuple(t["egos"]),
                                 step, t["end"], s.longitudinal, s.curve_cap, t.get("error", ""), s.write_back))
    ids = [sp.run_id for sp in specs]
    if len(set(ids)) != len(ids):  # identical runs listed twice (e.g. a repeated grid value)
        seen: set[str] = set()
        unique = []
        for sp in specs:
            if sp.run_id not in seen:
                seen.add(sp.run_id)
                unique.append(sp)
        specs = unique
    return specs


def _net_targets(m: MapSpec, path: FsPath, study: Study, out: FsPath) -> list[dict]:
    """Random ego routes on a bare network; a route file per (route, traffic level)."""
    from ..sumo.network import load_network
    from ..sumo.routes import background_flows, generate_routes, write_route_file

    s = study.settings
    network = load_network(path)
    routes = generate_routes(network, s.routes, s.route_seed, s.min_route_length, s.max_route_length,
                             s.min_junctions)
    targets = []
    for r in routes:
        def make(traffic: float, r=r) -> tuple[str, ...]:
            bg = background_flows(network, traffic, s.route_seed) if traffic > 0 else []
            depart = s.warmup if bg else 0.0
            f = write_route_file(out / "routes" / m.name / f"{r.route_id}_tr{traffic:g}.rou.xml", r, depart, bg)
            return ("-n", str(path.resolve()), "-r", str(f.resolve()))

        uses_traffic = bool(s.traffic) or any(k == "traffic" for k, _ in study.grid)
        end = s.end if s.end is not None else (s.warmup if uses_traffic else 0.0) + 60.0 + r.length / 2.0
        targets.append(dict(route_id=r.route_id, net_file=str(path.resolve()), args=(),
                            egos=(r.vehicle_id,), end=end, key=" ".join(r.edges), traffic_file=make))
    return targets


def _nan_row(spec: RunSpec) -> dict:
    row: dict[str, Any] = {c: math.nan for c in RESULT_COLUMNS}
    row.update(run_key=spec.run_id, map=spec.map, route_id=spec.route_id, controller=spec.controller,
               seed=spec.seed, veh_id="", completed=False, end_reason="", steps=0, error="", status="ok",
               worker=f"{os.uname().nodename}:{os.getpid()}")
    for k, v in spec.params:
        row[k] = v
    row["step_length"] = spec.step_length
    return row


def _frame(rows: list[dict]):
    import pandas as pd

    df = pd.DataFrame(rows, columns=list(RESULT_COLUMNS))
    for c in ("run_key", "status", "error", "map", "route_id", "controller", "veh_id", "end_reason", "gains",
              "worker"):
        df[c] = df[c].astype(object).fillna("").astype(str)  # an all-missing column is float64: "" not a float
    for c in GRID_KEYS + _SUMMARY_FLOATS:
        df[c] = df[c].astype("float64")
    df["seed"] = df["seed"].astype("int64")
    df["steps"] = df["steps"].astype("int64")
    df["completed"] = df["completed"].astype(bool)
    return df


def _result_path(results_dir: FsPath, run_id: str) -> FsPath:
    return results_dir / f"run_id={run_id}" / "part.parquet"


def _write_atomic(df, target: FsPath) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".part.{os.getpid()}.{uuid.uuid4().hex}.tmp"
    try:
        df.to_parquet(tmp, index=False)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def failure_frame(spec: RunSpec, error: str):
    """The single result row of a failed run."""
    row = _nan_row(spec)
    row.update(status="failed", error=error)
    return _frame([row])


def simulate(spec: RunSpec, warn=None, tally=None):
    """Do one run in this process (libsumo) and return its result rows (DataFrame, one
    row per ego). Raises on failure. ``warn``: where the run's warnings go (default stderr);
    ``tally``: a :class:`~sumo_pf.sumo.safety.WarningTally` that gets SUMO's own warnings of
    the run, counted by kind from its message log (they stay off the terminal)."""
    import tempfile

    from ..core.stability import DesignedGains
    from ..sumo.errors import NetworkError
    from ..sumo.loop import EgoConfig, EgoSelector, LoopOptions
    from ..sumo.scenario import ScenarioFiles
    from .evaluate import segment_metrics
    from ..sumo.run import RunRequest, run_sumo

    if spec.prepare_error:
        raise NetworkError(spec.prepare_error)
    overrides: dict[str, float | str] = {k: v for k, v in spec.params if k in _EGO_KEYS}
    overrides["controller"] = spec.controller
    if any(k in overrides for k in _STAGE_GRID):
        overrides["seed"] = spec.seed  # the sensor noise: reproducible per run
    selector = EgoSelector(ids=frozenset(spec.ego_ids), use_params=not spec.ego_ids,
                           base=EgoConfig(controller=spec.controller, gains=DesignedGains()), overrides=overrides)
    speed = spec.param("speed")
    options = LoopOptions(longitudinal=spec.longitudinal, speed=speed, curve_cap=spec.curve_cap, end=spec.end,
                          write_back=spec.write_back)
    extra = ["--seed", str(spec.seed)]
    scale = spec.param("scale")
    if scale is not None:
        extra += ["--scale", repr(float(scale))]
    files = ScenarioFiles(FsPath(spec.net_file), spec.sumo_args)
    if not FsPath(spec.net_file).exists():
        raise NetworkError(f"network file {spec.net_file} does not exist")
    from ..sumo.console import sumo_console
    from ..sumo.safety import parse_message_log

    with tempfile.TemporaryDirectory(prefix="sumo_pf_batch_") as tmp:
        log = FsPath(tmp) / "messages.log"
        req = RunRequest(files, selector, options, backend="libsumo", step_length=spec.step_length,
                         extra_args=(*extra, "--log", str(log)), label=f"batch_{spec.run_id}")
        try:
            with sumo_console(FsPath(tmp) / "console.txt"):
                result, frame = run_sumo(req, keep_rows=True, params={"run_id": spec.run_id}, warn=warn)
        finally:
            if tally is not None and log.exists():
                tally.merge(parse_message_log(log.read_text(errors="replace")).warnings)
    l = float(overrides.get("l", EgoConfig().vehicle.l))
    rows = []
    for e in result.egos:
        row = _nan_row(spec)
        seg = segment_metrics(frame[frame["veh_id"] == e.veh_id], l)[0]
        row.update(veh_id=e.veh_id, rms_e=e.rms_e, max_abs_e=e.max_abs_e, max_abs_dtheta=e.max_abs_dtheta,
                   max_a_lat=e.max_a_lat, max_gamma_rate=e.max_gamma_rate, distance=e.distance,
                   completed=e.completed, end_reason=e.end_reason, gains=e.gains, depart_time=e.depart_time,
                   end_time=e.end_time, p95_abs_e=seg["p95_abs_e"], rms_lane_lat=seg["rms_lane_lat"],
                   max_abs_lane_lat=seg["max_abs_lane_lat"], max_abs_a_lat_filtered=seg["max_abs_a_lat"],
                   max_abs_jerk=seg["max_abs_jerk"], wall_time=result.wall_time, sim_time=result.sim_time,
                   steps=result.steps)
        rows.append(row)
    return _frame(rows)


def execute_run(spec: RunSpec, results_dir: str) -> dict:
    """Worker task: run, write the result file atomically, return {run_id, status, error,
    warnings} (the run's warnings, shown once by the caller however many runs give them).
    An exception is recorded as a failed run, never raised."""
    from ..sumo.safety import WarningTally

    target = _result_path(FsPath(results_dir), spec.run_id)
    warnings: list[str] = []
    tally = WarningTally()
    try:
        df = simulate(spec, warn=warnings.append, tally=tally)
        status, error = "ok", ""
    except Exception as exc:  # recorded, the study goes on
        error = f"{exc.__class__.__name__}: {' '.join(str(exc).split())}"
        df, status = failure_frame(spec, error), "failed"
    _write_atomic(df, target)
    return {"run_id": spec.run_id, "status": status, "error": error, "warnings": warnings,
            "sumo_warnings": {k: (n, *tally.worst[k]) for k, n in tally.counts.items()}}


# --------------------------------------------------------------------------- the runner
@dataclass
class BatchResult:
    """What ``run_study`` did: run ids executed (this call), skipped (already finished),
    failed (this call), wall time [s], the output folder."""

    out_dir: FsPath
    total: int
    executed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    wall_time: float = 0.0
    #: every warning of the runs executed, by kind (the path's and SUMO's), the worst named
    warnings: WarningTally = field(default_factory=lambda: _tally())


def _tally() -> WarningTally:
    from ..sumo.safety import WarningTally

    return WarningTally()


def _finished(results_dir: FsPath, run_id: str, retry_failed: bool) -> bool:
    p = _result_path(results_dir, run_id)
    if not p.exists():
        return False
    if not retry_failed:
        return True
    import pandas as pd

    try:
        st = pd.read_parquet(p, columns=["status"])["status"]
    except Exception:
        return False
    return bool((st == "ok").all())


def run_study(study: Study, out_dir: str | os.PathLike, n_workers: int = 2, scheduler: str | None = None,
              progress: bool = True, retry_failed: bool = False, inline: bool = False) -> BatchResult:
    """Run every unfinished run of ``study`` into ``out_dir`` on Dask distributed.

    Default: a ``LocalCluster(processes=True, threads_per_worker=1, n_workers)`` made for
    this call, with no task retried on another worker (a worker that dies fails its run);
    ``scheduler``: the address of an existing cluster (its workers must have one thread
    each). ``inline``: run in this process one by one (no Dask; debugging). Results are
    written as runs finish; finished runs are skipped (``retry_failed``: re-run failed ones).
    """
    t0 = time.perf_counter()
    out = FsPath(out_dir)
    results = out / "results"
    results.mkdir(parents=True, exist_ok=True)
    specs = expand_study(study, out)
    (out / "study.json").write_text(json.dumps(_study_json(study, specs), indent=1, default=str))
    res = BatchResult(out, len(specs))
    todo = []
    for sp in specs:
        if _finished(results, sp.run_id, retry_failed):
            res.skipped.append(sp.run_id)
        else:
            todo.append(sp)
    bar = None
    if progress and todo:
        from .progress import Progress

        bar = Progress(len(todo), study.name)

    def record(sp: RunSpec, outcome: Mapping[str, Any]) -> None:
        res.executed.append(sp.run_id)
        failed = outcome["status"] != "ok"
        if failed:
            res.failed.append((sp.run_id, str(outcome["error"])))
        from .evaluate import warning_kind

        for w in outcome.get("warnings", ()) or ():
            kind, size = warning_kind(w)
            res.warnings.add(kind, f"{sp.map}: {w}", size)
            if bar is not None:
                bar.warn(f"{sp.map}: {w}")
            else:
                _log.warning("%s: %s", sp.map, w)
        for kind, (n, value, text) in (outcome.get("sumo_warnings") or {}).items():
            res.warnings.add(f"SUMO: {kind}", f"{sp.map} {sp.run_id}: {text}", value, n)
        if bar is not None:
            bar.update(1, failed=failed)

    try:
        if inline or not todo:
            for sp in todo:
                record(sp, execute_run(sp, str(results)))
        else:
            _run_dask(todo, results, n_workers, scheduler, record)
    finally:
        if bar is not None:
            bar.close()
    res.wall_time = time.perf_counter() - t0
    return res


def _run_dask(todo: Sequence[RunSpec], results: FsPath, n_workers: int, scheduler: str | None, record) -> None:
    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
        try:
            info = client.scheduler_info(n_workers=-1)
        except TypeError:  # older distributed lists every worker by default
            info = client.scheduler_info()
        multi = [w for w, v in info.get("workers", {}).items() if v.get("nthreads", 1) > 1]
        if multi:
            client.close()
            raise ParameterError(f"--scheduler {scheduler}: worker(s) {', '.join(multi)} run several threads; "
                                 "libsumo allows one simulation per process: start workers with --nthreads 1")
    else:
        if n_workers < 1:
            raise ParameterError(f"--workers must be >= 1, got {n_workers}")
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR,
                                   scheduler_kwargs={"allowed_failures": 0, "dashboard": False})
        client = Client(cluster)
    try:
        by_key = {f"sumo_pf-run-{sp.run_id}": sp for sp in todo}
        futures = client.map(execute_run, list(todo), results_dir=str(results), pure=False, retries=0,
                             key=list(by_key))
        for fut in as_completed(futures):
            sp = by_key[fut.key]
            try:
                outcome = fut.result()
            except Exception as exc:  # KilledWorker (worker died), lost connection ...
                error = (f"worker process died during the run ({exc.__class__.__name__}: "
                         f"{' '.join(str(exc).split())[:300]})")
                _write_atomic(failure_frame(sp, error), _result_path(results, sp.run_id))
                outcome = {"run_id": sp.run_id, "status": "failed", "error": error}
            record(sp, outcome)
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _study_json(study: Study, specs: Sequence[RunSpec]) -> dict:
    return {"study": asdict(study), "runs": [{"run_id": s.run_id, "map": s.map, "route_id": s.route_id,
                                              "controller": s.controller, "seed": s.seed,
                                              "params": dict(s.params)} for s in specs]}


def load_results(out_dir: str | os.PathLike):
    """All result rows of a study folder (DataFrame with ``run_id``); empty frame if none."""
    import pandas as pd

    d = FsPath(out_dir) / "results"
    files = sorted(d.glob("run_id=*/part.parquet")) if d.is_dir() else []
    if not files:
        return pd.DataFrame(columns=["run_id", *RESULT_COLUMNS])
    frames = []
    for f in files:
        df = pd.read_parquet(f)
        rid = f.parent.name.split("=", 1)[1]
        if "run_id" in df.columns:  # pyarrow adds the hive partition key itself
            df = df.drop(columns=["run_id"])
        df.insert(0, "run_id", rid)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)
