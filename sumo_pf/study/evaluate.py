"""Lane-centering evaluation on any SUMO network: the library behind ``sumo-pf evaluate``.

For each network, ego routes are generated (random origin/destination pairs routed by
sumolib, or taken from a route file) and every route is driven once per controller,
each in its own SUMO run with the ego alone plus optional background traffic (the
same seed and the same traffic for every controller). The per-step logs are reduced
to one row per (run, segment class).

Segment classes (a log row can be in several; ``all`` holds every row):

* ``junction``: SUMO puts the ego on an internal lane (``lane_id`` starts with ``:``);
* ``roundabout``: on an edge of a roundabout netconvert detected
  (``net.getRoundabouts()``), or on an internal lane of one of its junctions;
* ``straight``: path curvature |kappa| < 0.002 1/m (radius > 500 m), wherever it is;
* ``lane_change``: inside a lane-change blend of the path (not counted as straight or curve);
* ``sharp_lane``: on a lane sharper than the vehicle can turn (``LanePath.sharp``, +-5 m),
  where the path must leave the lane (not counted as straight or curve either);
* ``curve``: |kappa| >= 0.002 1/m, and its bins by |kappa| [1/m]:
  ``curve:<0.01`` (R 100-500 m), ``curve:0.01-0.05`` (R 20-100 m), ``curve:>0.05`` (R < 20 m:
  turns at junctions, hairpins).

Metrics (SI units; ``e`` against the controller's path, ``lane_lat`` SUMO's lateral offset
from its lane centre): RMS / p95 / max of |e| and |lane_lat| [m]; RMS and max of the
heading error |theta - theta0| [rad]; the comfort measures in the spirit of UN R79:
lateral acceleration of the rear axle a = v^2 tan(gamma) / l [m/s^2] low-passed at
0.5 Hz (2nd-order Butterworth, zero phase), and lateral jerk [m/s^3] as the 0.5 s moving
average of its derivative (both computed on the whole run, then split by segment);
steering angle [rad] and rate [rad/s]; compliance with the comfort limits
(:mod:`sumo_pf.core.comfort`: |a_lat| <= 3 m/s^2, |jerk| <= 5 m/s^3) per segment as
``a_lat_ok`` / ``jerk_ok`` with the worst value and where (``worst_abs_a_lat``,
``t_/x_/y_worst_a_lat``, the same for jerk); ``gains``: which gains drove the ego;
``completed`` (the ego reached its route end,
never teleported nor removed, and drove the whole route: ``route_coverage`` >= 0.99).

Lane-true metrics, against the network's lane centre lines rather than the path:
``lane_dev`` (signed distance of A from the centre line of the lane the route means,
> 0 left; RMS / p95 / max per segment class), ``path_dev`` (the path's own distance from
it: max and p95), ``lane_departures`` (times any corner of the body crossed its lane's
edge outside a lane change) and ``route_coverage`` (route lane length driven / route lane
length). The gap between ``e`` and ``lane_dev`` is the path's own error. Lanes the path
cannot follow: ``sharp_lanes`` (radius below the vehicle's) and ``kinks`` (corners the path
cannot follow within 2 cm at the curvature limit), counted per route, and
``lane_departures_sharp`` on them.

Warnings: the path's (deviation, admission) and SUMO's (its message log; emergency braking,
teleports, ...) are kept per run in ``warnings`` and counted by kind, the worst of each named
(:func:`table_warnings`); SUMO's console output of a run goes to ``<route>.<controller>.console.txt``
in the work folder, not to the terminal.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..sumo.errors import NetworkError, RouteError
from ..sumo.routes import EgoRoute, generate_routes, roundabout_lanes, routes_from_file, write_route_file
from ..sumo.routes import background_flows, lane_path_of

_log = logging.getLogger(__name__)

__all__ = ["EgoRoute", "EvalNetwork", "EvalOptions", "STRAIGHT_KAPPA", "CURVE_BINS", "METRIC_COLUMNS",
           "resolve_network", "generate_routes", "routes_from_file", "write_route_file",
           "comfort_signals", "segment_metrics", "lane_departures", "warning_counts", "warning_kind",
           "table_warnings",
           "evaluate", "summarize", "plot_evaluation"]

STRAIGHT_KAPPA = 0.002
"""|kappa| [1/m] below which a row counts as ``straight`` (radius > 500 m)."""

CURVE_BINS: tuple[tuple[str, float, float], ...] = (
    ("curve:<0.01", STRAIGHT_KAPPA, 0.01),
    ("curve:0.01-0.05", 0.01, 0.05),
    ("curve:>0.05", 0.05, math.inf),
)
"""Curvature bins [1/m] of the ``curve`` class: (name, lower bound incl., upper bound excl.)."""

METRIC_COLUMNS: tuple[str, ...] = (
    "n_samples", "duration", "seg_distance",
    "rms_e", "p95_abs_e", "max_abs_e",
    "rms_lane_lat", "p95_abs_lane_lat", "max_abs_lane_lat",
    "rms_lane_dev", "p95_abs_lane_dev", "max_abs_lane_dev", "path_dev", "p95_abs_path_dev",
    "rms_dtheta", "max_abs_dtheta",
    "max_abs_a_lat", "p95_abs_a_lat", "max_abs_jerk", "p95_abs_jerk",
    "max_abs_gamma", "max_gamma_rate", "p95_gamma_rate",
    "x_max_e", "y_max_e",
)
"""Per-segment metric columns (see the module docstring for units)."""


# --------------------------------------------------------------------------- networks
@dataclass(frozen=True)
class EvalNetwork:
    """A network to evaluate on: display name and the .net.xml[.gz] file."""

    name: str
    net_file: FsPath


_GENERIC_STEMS = frozenset({"net", "network", "map", "osm", "scenario", "sim", "run", "default"})


def resolve_network(spec: str) -> EvalNetwork:
    """A bundled name (``urban``, ``paper/circle``), a .sumocfg (its net-file) or a
    .net.xml[.gz], optionally as ``NAME=PATH``; raises :class:`NetworkError` naming the
    file. The name is the file stem, or its folder's name when the stem is generic
    (``wildau/net.net.xml.gz`` is ``wildau``)."""
    from ..sumo.scenario import ScenarioFiles, bundled_config

    name = None
    if "=" in spec and not FsPath(spec).exists():
        name, spec = spec.split("=", 1)
        if not name:
            raise NetworkError(f"network spec {spec!r}: empty NAME in NAME=PATH")
    p = FsPath(spec)
    if p.suffix == ".sumocfg" or (p.exists() and p.suffix == ".cfg"):
        files = ScenarioFiles.from_config(p)
        stem = p.name[: -len(".sumocfg")] if p.name.endswith(".sumocfg") else p.stem
        return EvalNetwork(name or _display_name(stem, p), FsPath(files.net_file))
    if p.name.endswith((".net.xml", ".net.xml.gz", ".xml", ".xml.gz")) or p.exists():
        if not p.exists():
            raise NetworkError(f"network file {p} does not exist")
        if p.is_dir():
            raise NetworkError(f"network {p} is a folder: give a .net.xml[.gz] or .sumocfg file")
        stem = p.name
        for suf in (".net.xml.gz", ".net.xml", ".xml.gz", ".xml"):
            if stem.endswith(suf):
                stem = stem[: -len(suf)]
                break
        return EvalNetwork(name or _display_name(stem, p), p.resolve())
    files = ScenarioFiles.from_config(bundled_config(spec))
    return EvalNetwork(name or spec, FsPath(files.net_file))


def _display_name(stem: str, p: FsPath) -> str:
    """The stem, or the folder's name when the stem says nothing (``net``, ``osm``...)."""
    if stem.lower() in _GENERIC_STEMS:
        folder = p.resolve().parent.name
        if folder:
            return folder
    return stem


# --------------------------------------------------------------------------- metrics
def _lowpass(x: np.ndarray, dt: float, fc: float = 0.5) -> np.ndarray:
    """Zero-phase 2nd-order Butterworth low-pass at ``fc`` [Hz]; first-order
    forward-backward filter when the signal is too short for it."""
    if len(x) == 0:
        return x
    fs = 1.0 / dt
    try:
        from scipy.signal import butter, filtfilt

        if fc < 0.5 * fs and len(x) > 12:
            b, a = butter(2, fc / (0.5 * fs))
            return filtfilt(b, a, x, padlen=min(len(x) - 1, 3 * max(len(a), len(b))))
    except ImportError:  # pragma: no cover
        pass
    alpha = dt / (dt + 1.0 / (2 * math.pi * fc))
    y = np.empty_like(x)
    acc = x[0]
    for i, v in enumerate(x):
        acc += alpha * (v - acc)
        y[i] = acc
    acc = y[-1]
    for i in range(len(y) - 1, -1, -1):
        acc += alpha * (y[i] - acc)
        y[i] = acc
    return y


def comfort_signals(t: np.ndarray, v: np.ndarray, gamma: np.ndarray, l: float,
                    fc: float = 0.5, jerk_window: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Lateral acceleration of the rear axle a = v^2 tan(gamma)/l [m/s^2], low-passed at
    ``fc`` [Hz], and jerk [m/s^3]: its derivative averaged over ``jerk_window`` [s]
    (:func:`sumo_pf.core.comfort.comfort_signals`)."""
    from ..core.comfort import ComfortLimits, comfort_signals as signals

    return signals(t, v, gamma, l, ComfortLimits(fc=fc, jerk_window=jerk_window))


def _stats(mask: np.ndarray, sig: Mapping[str, np.ndarray], dt: float) -> dict[str, float]:
    n = int(mask.sum())
    out: dict[str, float] = {"n_samples": n}
    if n == 0:
        return {**out, **{c: math.nan for c in METRIC_COLUMNS if c != "n_samples"}}
    ae, al = np.abs(sig["e"][mask]), np.abs(sig["lane_lat"][mask])
    al = al[np.isfinite(al)]  # SUMO's reading off any lane is invalid (NaN here)
    if len(al) == 0:
        al = np.array([math.nan])
    dth = np.abs(sig["dtheta"][mask])
    aa, aj = np.abs(sig["a_lat"][mask]), np.abs(sig["jerk"][mask])
    rate = np.abs(sig["gamma_rate"][mask])
    i = int(np.argmax(ae))
    ld = np.abs(sig["lane_dev"][mask]) if "lane_dev" in sig else np.array([math.nan])
    ld = ld[np.isfinite(ld)] if np.isfinite(ld).any() else np.array([math.nan])
    pd_ = np.abs(sig["path_dev"][mask]) if "path_dev" in sig else np.array([math.nan])
    pd_ = pd_[np.isfinite(pd_)] if np.isfinite(pd_).any() else np.array([math.nan])
    out.update(
        rms_lane_dev=float(np.sqrt(np.mean(ld**2))), p95_abs_lane_dev=float(np.percentile(ld, 95)),
        max_abs_lane_dev=float(ld.max()), path_dev=float(pd_.max()), p95_abs_path_dev=float(np.percentile(pd_, 95)))
    out.update(
        duration=n * dt, seg_distance=float(np.sum(sig["v"][mask]) * dt),
        rms_e=float(np.sqrt(np.mean(ae**2))), p95_abs_e=float(np.percentile(ae, 95)), max_abs_e=float(ae.max()),
        rms_lane_lat=float(np.sqrt(np.mean(al**2))), p95_abs_lane_lat=float(np.percentile(al, 95)),
        max_abs_lane_lat=float(al.max()),
        rms_dtheta=float(np.sqrt(np.mean(dth**2))), max_abs_dtheta=float(dth.max()),
        max_abs_a_lat=float(aa.max()), p95_abs_a_lat=float(np.percentile(aa, 95)),
        max_abs_jerk=float(aj.max()), p95_abs_jerk=float(np.percentile(aj, 95)),
        max_abs_gamma=float(np.abs(sig["gamma"][mask]).max()), max_gamma_rate=float(rate.max()),
        p95_gamma_rate=float(np.percentile(rate, 95)),
        x_max_e=float(sig["x"][mask][i]), y_max_e=float(sig["y"][mask][i]),
    )
    return out


def segment_metrics(frame, l: float, roundabout_lanes: Iterable[str] = (), lane_path=None) -> list[dict]:
    """One dict per segment class present in one ego's log ``frame`` (SUMO_COLUMNS);
    ``all`` always (NaN metrics when the log is empty). ``l``: wheelbase [m];
    ``lane_path``: the ego's :class:`~sumo_pf.sumo.network.LanePath` (its blends make
    the ``lane_change`` class, which straight and curve then leave out)."""
    from ..core.comfort import comfort_check
    from ..core.model import wrap_angle

    frame = frame.sort_values("t")
    t = frame["t"].to_numpy(float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    gamma = frame["gamma"].to_numpy(float)
    a_lat, jerk = comfort_signals(t, frame["v"].to_numpy(float), gamma, l)
    rate = np.zeros(len(t))
    if len(t) > 1:
        rate[1:] = np.diff(gamma) / np.maximum(np.diff(t), 1e-9)
    sig = {k: frame[k].to_numpy(float) for k in ("e", "lane_lat", "x", "y", "v", "kappa")}
    for k in ("lane_dev", "path_dev"):
        if k in frame:
            sig[k] = frame[k].to_numpy(float)
    # SUMO returns INVALID_DOUBLE_VALUE (about -2^30) when the vehicle is on no lane
    sig["lane_lat"] = np.where(np.abs(sig["lane_lat"]) < 1e5, sig["lane_lat"], np.nan)
    sig.update(dtheta=np.asarray(wrap_angle(frame["theta"].to_numpy(float) - frame["theta0"].to_numpy(float))),
               a_lat=a_lat, jerk=jerk, gamma=gamma, gamma_rate=rate)
    lane = frame["lane_id"].astype(str).to_numpy()
    ak = np.abs(sig["kappa"])
    rb = frozenset(roundabout_lanes)
    have = lane_path is not None and len(t) > 0
    s_log = frame["s"].to_numpy(float) if have else None
    lc = lane_path.in_lane_change(s_log) if have else np.zeros(len(t), bool)
    sharp = lane_path.in_sharp_lane(s_log, 5.0) & ~lc if have else np.zeros(len(t), bool)
    other = ~lc & ~sharp
    masks: list[tuple[str, np.ndarray]] = [
        ("all", np.ones(len(t), bool)),
        ("straight", (ak < STRAIGHT_KAPPA) & other),
        ("curve", (ak >= STRAIGHT_KAPPA) & other),
    ]
    masks += [(name, (ak >= lo) & (ak < hi) & other) for name, lo, hi in CURVE_BINS]
    masks += [("lane_change", lc), ("sharp_lane", sharp)]
    masks += [("junction", np.char.startswith(lane.astype(str), ":") if len(lane) else np.zeros(0, bool)),
              ("roundabout", np.isin(lane, list(rb)) if rb else np.zeros(len(t), bool))]
    rows = []
    for name, m in masks:
        if name != "all" and not m.any():
            continue
        rows.append({"segment": name, **_stats(m, sig, dt),
                     **comfort_check(t[m], a_lat[m], jerk[m], sig["x"][m], sig["y"][m])})
    return rows


def lane_departures(frame, lane_path, vehicle, width: float = 1.8, sharp: bool | None = False) -> int:
    """Times any corner of the vehicle body (``width`` [m]) crossed the edge of its lane
    outside a lane change, from one ego's log ``frame`` (x, y, psi of A, s). sharp:
    False counts those away from lanes sharper than the vehicle can turn (+-5 m), True
    only those on them, None all."""
    if lane_path is None or len(frame) == 0:
        return 0
    f = frame.sort_values("t")
    s = f["s"].to_numpy(float)
    out = lane_path.body_outside(f["x"].to_numpy(float), f["y"].to_numpy(float), f["psi"].to_numpy(float),
                                 s, vehicle, width)
    out &= ~lane_path.in_lane_change(s)
    if sharp is not None:
        on = lane_path.in_sharp_lane(s, 5.0)
        out &= on if sharp else ~on
    return int(np.count_nonzero(out[1:] & ~out[:-1]) + int(out[0]))


_WARNING_KINDS: tuple[tuple[str, str], ...] = (
    ("path deviation", "path deviation"),
    ("emergency braking", "emergency brak"),
    ("emergency stop", "emergency stop"),
    ("implied speed", "implied speed"),
    ("stuck", " stuck: "),  # the watchdog's (sumo.watchdog); its message names --time-to-teleport
    ("teleport", "teleport"),
    ("collision", "collision"),
    ("not steered", "left to sumo"),
)


def _deviation_of(msg: str) -> float:
    import re

    m = re.search(r"by up to ([0-9.]+) m", msg)
    if m:
        return float(m.group(1))
    m = re.search(r"decel=([0-9.]+)", msg)
    return float(m.group(1)) if m else 0.0


def warning_kind(message: str) -> tuple[str, float]:
    """The kind of one warning (as in :func:`warning_counts`) and its size (deviation [m] or
    deceleration [m/s^2], 0 when it has none)."""
    low = message.lower()
    return next((k for k, key in _WARNING_KINDS if key in low), "other"), _deviation_of(message)


def warning_counts(messages: Iterable[str]) -> list[tuple[str, int, str]]:
    """(kind, count, worst message) per kind of warning (path deviation, SUMO's emergency
    braking, implied speed, teleports, ...; ``other`` for the rest), most frequent first;
    the worst is the one with the largest deviation / deceleration."""
    groups: dict[str, list[str]] = {}
    for m in messages:
        low = m.lower()
        kind = next((k for k, key in _WARNING_KINDS if key in low), "other")
        groups.setdefault(kind, []).append(m)
    out = [(k, len(v), max(v, key=_deviation_of)) for k, v in groups.items()]
    return sorted(out, key=lambda r: -r[1])


def _sumo_warnings(log_file: FsPath) -> list[str]:
    """SUMO's warnings from its --error-log file (one per line starting 'Warning:')."""
    try:
        lines = log_file.read_text(errors="replace").splitlines()
    except OSError:
        return []
    return [f"SUMO: {ln.split(':', 1)[1].strip()}" for ln in lines if ln.startswith("Warning:")]


# --------------------------------------------------------------------------- the evaluation
@dataclass(frozen=True)
class EvalOptions:
    """How each run is made. routes: random routes per network (ignored with
    ``route_file``); seed: route choice and SUMO's seed; traffic: background veh/h;
    min/max_length [m], min_junctions: random-route filters; step_length [s];
    warmup [s]: ego departure when there is traffic (0 without); longitudinal /
    speed [m/s], write_back: as ``sumo-pf run``; end_margin [s]: a run ends at most
    depart + end_margin + route length / 2 m/s."""

    controllers: tuple[str, ...] = ("offset",)
    routes: int = 5
    route_file: str | None = None
    seed: int = 0
    traffic: float = 0.0
    min_length: float = 300.0
    max_length: float = 2000.0
    min_junctions: int = 3
    step_length: float = 0.1
    warmup: float = 30.0
    longitudinal: str = "sumo"
    speed: float | None = None
    curve_cap: bool = True
    ease_jogs: bool = True  # lane jogs at the lane's speed within the lane (LoopOptions.ease_jogs)
    write_back: str = "auto"
    end_margin: float = 60.0
    overrides: Mapping[str, float | str] = field(default_factory=dict)


def evaluate(networks: Sequence[str], options: EvalOptions, work_dir: str | os.PathLike,
             progress: bool = True):
    """Evaluate every controller on routes over every network; returns the tidy table
    (pandas DataFrame, one row per run and segment class)."""
    import pandas as pd

    from ..core.params import Limits, Vehicle
    from ..core.stability import DesignedGains
    from ..sumo.egos import STAGE_KEYS
    from ..sumo.loop import EgoConfig, EgoSelector, LoopOptions
    from ..sumo.network import load_network
    from ..sumo.scenario import ScenarioFiles
    from ..sumo.run import RunRequest, run_sumo
    from ..sumo.console import sumo_console
    from ..sumo.safety import read_safety, safety_args, safety_columns

    work = FsPath(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    nets = [resolve_network(n) for n in networks]
    names = [n.name for n in nets]
    if len(set(names)) != len(names):  # two files with one stem: keep them apart
        nets = [EvalNetwork(f"{n.name}#{i}", n.net_file) for i, n in enumerate(nets)]
    plan = []
    vehicle = Vehicle(**{k: float(v) for k, v in options.overrides.items() if k in ("l", "d", "front_overhang")})
    rows = []
    for en in nets:
        network = load_network(en.net_file, vehicle, a_lat_max=(
            float(options.overrides.get("a_lat_max", Limits().a_lat_max))
            if options.ease_jogs and options.longitudinal != "constant" else None))
        try:
            if options.route_file:
                routes = routes_from_file(network, options.route_file)
            else:
                routes = generate_routes(network, options.routes, options.seed, options.min_length,
                                         options.max_length, options.min_junctions)
        except RouteError as exc:  # one net without routes is a row; the others go on
            rows.append({"net": en.name, "net_file": str(en.net_file), "route_id": "", "controller": "",
                         "segment": "all", **_stats(np.zeros(0, bool), {}, 0.0), "completed": False,
                         "end_reason": f"no routes: {exc}", "distance": 0.0, "wall_time": math.nan,
                         "warnings": ""})
            _log.warning("%s", exc)
            continue
        bg = background_flows(network, options.traffic, options.seed)
        depart = options.warmup if bg else 0.0
        rb = roundabout_lanes(network)
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in en.name)
        for r in routes:
            rf = write_route_file(work / safe / f"{r.route_id}.rou.xml", r, depart, bg)
            for c in options.controllers:
                plan.append((en, network, rb, r, rf, c, depart))
    bar = None
    if progress:
        from .progress import Progress  # a bar on a terminal, plain lines in a log

        bar = Progress(len(plan), "evaluate", delay=1.0)
    try:
        for en, network, rb, r, rf, c, depart in plan:
            ov = {**options.overrides, "controller": c}
            selector = EgoSelector(ids=frozenset({r.vehicle_id}), use_params=False,
                                   base=EgoConfig(controller=c, gains=DesignedGains()), overrides=ov)
            end = depart + options.end_margin + r.length / 2.0
            lo = LoopOptions(longitudinal=options.longitudinal, speed=options.speed,
                             curve_cap=options.curve_cap, end=end, write_back=options.write_back,
                             ease_jogs=options.ease_jogs)
            ssm = rf.with_suffix(f".{c}.ssm.xml")  # SUMO's safety tools (sumo/safety.py) on the ego
            req = RunRequest(ScenarioFiles.from_files(en.net_file, [rf]), selector, lo, backend="libsumo",
                             step_length=options.step_length,
                             extra_args=("--seed", str(options.seed), "--error-log", str(rf.with_suffix(f".{c}.log")),
                                         *safety_args(rf.with_suffix(f".{c}.msg.log"), ssm, [r.vehicle_id])),
                             label=f"eval_{r.route_id}_{c}")
            base = {"net": en.name, "net_file": str(en.net_file), "route_id": r.route_id,
                    "route_source": r.source, "controller": c, "route_length": r.length,
                    "n_junctions": r.n_junctions, "via_roundabout": r.via_roundabout,
                    "seed": options.seed, "traffic": options.traffic, "step_length": options.step_length,
                    **{k: v for k, v in options.overrides.items() if k in STAGE_KEYS and k != "seed"}}
            run_warnings: list[str] = []
            try:  # SUMO's own warnings go to its logs, counted below, not one by one to the terminal
                with sumo_console(rf.with_suffix(f".{c}.console.txt")):
                    result, frame = run_sumo(req, keep_rows=True, network=network, warn=run_warnings.append)
            except Exception as exc:  # one failing run must not stop the evaluation
                rows.append({**base, "segment": "all", **_stats(np.zeros(0, bool), {}, 0.0),
                             "completed": False, "end_reason": f"error: {exc.__class__.__name__}: {exc}",
                             "distance": 0.0, "wall_time": math.nan})
                if bar is not None:
                    bar.update(1)
                continue
            run_warnings += _sumo_warnings(rf.with_suffix(f".{c}.log"))
            summ = {e.veh_id: e for e in result.egos}.get(r.vehicle_id)
            l = float(ov.get("l", EgoConfig().vehicle.l))
            ego_frame = frame[frame["veh_id"] == r.vehicle_id]
            rep = read_safety(rf.with_suffix(f".{c}.msg.log"), ssm)  # decel 4.5: ego_car is SUMO's passenger
            safety = safety_columns(rep, r.vehicle_id, rep.pose_brakings(r.vehicle_id, ego_frame.t, ego_frame.v, 4.5))
            lp = lane_path_of(network, r, ego_frame)
            veh = vehicle.with_(l=l) if l != vehicle.l else vehicle
            n_dep = lane_departures(ego_frame, lp, veh)
            n_dep_sharp = lane_departures(ego_frame, lp, veh, sharp=True)
            cov = summ.route_coverage if summ else 0.0
            for seg in segment_metrics(ego_frame, l, rb, lp):
                rows.append({**base, **seg,
                             "completed": bool(summ.completed) if summ else False,
                             "end_reason": summ.end_reason if summ else "never driven",
                             "distance": summ.distance if summ else 0.0, "wall_time": result.wall_time,
                             "route_coverage": cov, "lane_departures": n_dep, "gains": summ.gains if summ else "",
                             "lane_departures_sharp": n_dep_sharp,
                             "sharp_lanes": sum(sl.kind != "kink" for sl in lp.sharp) if lp else 0,
                             "kinks": sum(sl.kind == "kink" for sl in lp.sharp) if lp else 0,
                             **safety, "warnings": " | ".join(run_warnings)})
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    df = pd.DataFrame(rows)
    lead = ["net", "route_id", "controller", "segment", "rms_e", "p95_abs_e", "max_abs_e",
            "rms_lane_dev", "p95_abs_lane_dev", "max_abs_lane_dev", "path_dev", "completed"]
    for c in lead + ["route_coverage", "lane_departures", "warnings"]:
        if c not in df.columns:
            df[c] = math.nan
    return df[lead + [c for c in df.columns if c not in lead]]


def summarize(table):
    """Per net x controller (segment ``all``): runs, median and max rms_e [m], max |e| [m],
    completion rate, and the comfort pass rates and worst values. ``max_path_dev`` [m] is the
    path's largest distance from the lanes where they are drivable (``straight`` and ``curve``
    segments: the 2 cm bound), ``max_path_dev_sharp`` where they are not (``sharp_lane``); a
    lane-change blend's distance from its source lane is neither."""
    keys = ["net", "controller"]
    a = table[table["segment"] == "all"]
    g = a.groupby(keys, sort=False)
    out = g.agg(runs=("route_id", "size"), median_rms_e=("rms_e", "median"), max_rms_e=("rms_e", "max"),
                max_abs_e=("max_abs_e", "max"), median_rms_lane_lat=("rms_lane_lat", "median"),
                median_p95_lane_dev=("p95_abs_lane_dev", "median"),
                min_route_coverage=("route_coverage", "min"), lane_departures=("lane_departures", "sum"),
                max_abs_jerk=("max_abs_jerk", "max"), completion_rate=("completed", "mean"),
                **_comfort_summary(a)).reset_index()
    for col, segs in (("max_path_dev", ("straight", "curve")), ("max_path_dev_sharp", ("sharp_lane",))):
        dev = table[table["segment"].isin(segs)].groupby(keys, sort=False)["path_dev"].max().rename(col)
        out = out.merge(dev, how="left", left_on=keys, right_index=True)
    return out


def _comfort_summary(a) -> dict:
    """Comfort / compliance aggregates (UN R79 style, :mod:`sumo_pf.core.comfort`): the share
    of runs within 3 m/s^2 and 5 m/s^3, and the worst filtered values [m/s^2, m/s^3]."""
    if "a_lat_ok" not in a:
        return {}

    def rate(x):
        x = x.dropna()
        return float(x.astype(bool).mean()) if len(x) else math.nan

    return {"a_lat_ok_rate": ("a_lat_ok", rate), "jerk_ok_rate": ("jerk_ok", rate),
            "worst_abs_a_lat": ("worst_abs_a_lat", "max"), "worst_abs_jerk": ("worst_abs_jerk", "max")}


def table_warnings(table) -> list[tuple[str, int, str]]:
    """:func:`warning_counts` over every run of an evaluation table (its ``warnings``)."""
    a = table[table["segment"] == "all"] if "segment" in table else table
    msgs: list[str] = []
    for w in a.get("warnings", []):
        if isinstance(w, str) and w:
            msgs += w.split(" | ")
    for reason in a.get("end_reason", []):
        if isinstance(reason, str) and reason.startswith("no routes"):
            msgs.append(reason)
    out = warning_counts(msgs)
    for col, kind in (("sharp_lanes", "sharp lanes (radius below the vehicle's)"),
                      ("kinks", "sharp lanes (kinks the path cannot follow within 2 cm)")):
        if col in a and a[col].fillna(0).sum() > 0:
            n = a[col].fillna(0).astype(int)
            i = n.idxmax()
            out.append((kind, int(n.sum()), f"{int(n[i])} on route {a.loc[i, 'route_id']} of {a.loc[i, 'net']}"))
    return sorted(out, key=lambda r: -r[1])


def plot_evaluation(table, plot_dir: str | os.PathLike, worst: int = 10) -> list[FsPath]:
    """Figures into ``plot_dir``: ``rms_e.png`` (per network, rms_e distribution per
    controller) and ``worst_<net>.png`` (the ``worst`` segments by max |e| on the map)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = FsPath(plot_dir)
    d.mkdir(parents=True, exist_ok=True)
    files = []
    a = table[(table["segment"] == "all") & table["rms_e"].notna()]
    nets = list(dict.fromkeys(table["net"]))
    fig, axes = plt.subplots(1, len(nets), figsize=(4.5 * len(nets), 4), squeeze=False)
    for ax, net in zip(axes[0], nets):
        sub = a[a["net"] == net]
        ctrls = list(dict.fromkeys(sub["controller"]))
        data = [sub[sub["controller"] == c]["rms_e"].to_numpy() for c in ctrls]
        if ctrls:
            ax.boxplot(data, showfliers=True)
            ax.set_xticks(range(1, len(ctrls) + 1), ctrls, rotation=20)
            for i, vals in enumerate(data, 1):
                ax.plot(np.full(len(vals), i) + np.linspace(-0.08, 0.08, len(vals)), vals, "k.", ms=3)
        ax.set_title(net)
        ax.set_ylabel("rms |e| per run [m]")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    f = d / "rms_e.png"
    fig.savefig(f, dpi=110)
    plt.close(fig)
    files.append(f)
    for net in nets:
        sub = table[(table["net"] == net) & (table["segment"] != "all") & table["max_abs_e"].notna()]
        if sub.empty:
            continue
        top = sub.sort_values("max_abs_e", ascending=False).head(worst)
        fig, ax = plt.subplots(figsize=(8, 7 + 0.13 * worst))
        from .plots import _draw_network

        _draw_network(ax, top["net_file"].iloc[0])
        sc = ax.scatter(top["x_max_e"], top["y_max_e"], c=top["max_abs_e"], s=60, cmap="inferno_r",
                        edgecolors="k", zorder=5)
        # segments of one run often peak at the same place: one number per place on the map,
        # its runs listed under the map (labels on the map would cover each other)
        places: dict = {}
        for _, r in top.iterrows():
            key = (round(float(r["x_max_e"])), round(float(r["y_max_e"])))
            runs = places.setdefault(key, {})
            runs.setdefault(f"{r['route_id']}/{r['controller']}", []).append((r["segment"], r["max_abs_e"]))
        legend = []
        for i, ((x, y), runs) in enumerate(places.items(), start=1):
            ax.annotate(str(i), (x, y), fontsize=8, fontweight="bold", textcoords="offset points", xytext=(5, 5),
                        zorder=6, bbox={"boxstyle": "circle,pad=0.15", "fc": "white", "ec": "0.5", "alpha": 0.8})
            legend += [f"{i}: {run} {max(e for _, e in segs):.2f} m ({', '.join(sg for sg, _ in segs)})"
                       for run, segs in runs.items()]
        xs, ys = top["x_max_e"].to_numpy(float), top["y_max_e"].to_numpy(float)
        half = 0.5 * max(np.ptp(xs), np.ptp(ys)) * 1.15 + 40.0  # a square around the worst places
        cx, cy = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
        ax.set_xlim(cx - half, cx + half)
        ax.set_ylim(cy - half, cy + half)
        fig.text(0.02, 0.01, "\n".join(legend), fontsize=7, va="bottom", ha="left", family="monospace")
        fig.colorbar(sc, ax=ax, label="max |e| in segment [m]", fraction=0.046, pad=0.03)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"{net}: {len(top)} worst segments (location of max |e|)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        fig.tight_layout(rect=(0, min(0.5, (0.12 * len(legend) + 0.25) / fig.get_figheight()), 1, 1))
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in net)
        f = d / f"worst_{safe}.png"
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(f)
    return files
