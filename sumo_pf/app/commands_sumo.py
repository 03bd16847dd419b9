"""``sumo-pf run``: drive ego vehicles in a SUMO scenario."""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path as FsPath

from ..core.params import Gains, ParameterError
from .options import (
    add_controller_options,
    add_stage_options,
    add_vehicle_options,
    gains_request_from_args,
    limits_from_args,
    stage_config_from_args,
    stage_values,
    vehicle_from_args,
    warn_gains,
)

__all__ = ["configure_run", "execute_run", "print_summary"]


def configure_run(p: argparse.ArgumentParser) -> None:
    p.description = ("Drive ego vehicles in SUMO with the path-following controller; all other traffic "
                     "stays SUMO's. With no scenario, runs the bundled urban map (an ego with its sensor "
                     "2 m ahead of the rear axle, turning at signalised junctions among traffic).")
    p.add_argument("config", nargs="?", default=None,
                   help="a .sumocfg, or a bundled scenario name (urban, highway, roundabout, rural, paper/circle ...)")
    p.add_argument("-c", "--configuration-file", dest="config_file", default=None, metavar="SUMOCFG",
                   help="the .sumocfg, SUMO's way (same as the positional CONFIG)")
    p.add_argument("--net", default=None, help="network file (.net.xml[.gz]) instead of a config")
    p.add_argument("--routes", action="append", default=None, help="route file(s) with --net (repeatable)")
    g = p.add_argument_group("egos")
    g.add_argument("--ego", action="append", default=None, metavar="ID", help="ego vehicle id (repeatable)")
    g.add_argument("--ego-type", action="append", default=None, metavar="TYPE", help="every vehicle of this vType")
    g.add_argument("--no-param-egos", action="store_true",
                   help="ignore sumo_pf.controller params in the route file when choosing egos")
    add_controller_options(p, designed=True)
    add_vehicle_options(p)
    add_stage_options(p, seed="--noise-seed")  # --seed after '--' is SUMO's
    g = p.add_argument_group("longitudinal")
    g.add_argument("--longitudinal", choices=("sumo", "follow", "constant"), default="sumo",
                   help="the speed SUMO's own driver model chooses (default: right of way, lights, stops, "
                        "car following), 'follow' (the earlier subset: leader + next light) or constant --speed "
                        "(the paper)")
    g.add_argument("--speed", type=float, default=None, help="constant speed [m/s]")
    g.add_argument("--no-curve-cap", action="store_true",
                   help="do not cap speed at sqrt(a_lat_max/|kappa|) ahead of curves")
    g.add_argument("--follow-jogs", action="store_true",
                   help="follow lane jogs (two lane centre lines meeting with a lateral offset) on "
                        "the centre lines, at up to the vehicle's curvature limit, the curve cap slowing the ego "
                        "there; default: take them at the lane's speed by the least deviation that stays in the lane")
    g.add_argument("--lane-change", choices=("sumo", "none"), default=None,
                   help="'sumo': the path changes lane when SUMO's lane-change model (the vType's lcStrategic, "
                        "lcSpeedGain, ...) wants the ego on another lane; 'none': the route's lanes only. Default: "
                        "sumo for --net/--routes and .sumocfg runs, none for the bundled maps and constant --speed")
    g = p.add_argument_group("simulation")
    g.add_argument("--step-length", type=float, default=None, help="SUMO step length [s] (default: the config's)")
    g.add_argument("--begin", type=float, default=None, help="begin time [s]")
    g.add_argument("--end", type=float, default=None, help="end time [s]")
    g.add_argument("--keep-going", action="store_true",
                   help="run to the end of the scenario instead of stopping once the egos are done")
    g.add_argument("--traci", action="store_true", help="socket TraCI instead of libsumo")
    g.add_argument("--write-back", choices=("auto", "route"), default="auto",
                   help="how poses reach SUMO: 'auto' (default) matches locally where that is exact, "
                        "'route' always matches against the whole route (slower on long curvy routes)")
    g.add_argument("--gui", action="store_true", help="show sumo-gui (via TraCI)")
    g.add_argument("--gui-overlay", choices=("paths", "none"), default="paths",
                   help="with --gui: draw each ego's reference path and its points A (red) and D (green), "
                        "moved every step (default), or nothing")
    p.add_argument("--out", default=None, help="per-step log (.csv or .parquet)")
    p.add_argument("--plot", default=None, help="figure of the ego runs (.png)")
    p.epilog = "Extra SUMO options go after '--', e.g.: sumo-pf run urban -- --seed 7 --tripinfo-output t.xml"
    # run reports each ego's start and end on stderr (library INFO records)
    p.set_defaults(accepts_sumo_args=True, log_level=logging.INFO)


def _files(args):
    from ..sumo.scenario import DEFAULT_SCENARIO, ScenarioFiles, bundled_config

    if getattr(args, "config_file", None):
        if args.config:
            raise ParameterError(f"give the config once: {args.config} or -c {args.config_file}")
        args.config = args.config_file
    if args.net:
        if args.config:
            raise ParameterError("give either a config or --net/--routes, not both")
        return ScenarioFiles.from_files(args.net, args.routes or ())
    if args.routes:
        raise ParameterError("--routes needs --net")
    cfg = args.config or DEFAULT_SCENARIO
    if cfg.endswith(".sumocfg") or "/" in cfg and cfg.endswith((".xml", ".cfg")):
        return ScenarioFiles.from_config(cfg)
    import os

    if os.path.exists(cfg):
        return ScenarioFiles.from_config(cfg)
    return ScenarioFiles.from_config(bundled_config(cfg))


def _step_length(args, files, extra) -> float | None:
    """The step [s] to ask SUMO for: the command line's, else the config's (None: keep it, with a
    warning above MAX_DESIGN_STEP_LENGTH), else DEFAULT_STEP_LENGTH (not SUMO's 1 s)."""
    import sys

    from ..sumo.scenario import DEFAULT_STEP_LENGTH, MAX_DESIGN_STEP_LENGTH

    if args.step_length is not None or "--step-length" in extra:
        return args.step_length
    cfg = files.config_step_length()
    if cfg is None:
        return DEFAULT_STEP_LENGTH
    if cfg > MAX_DESIGN_STEP_LENGTH:
        print(f"sumo-pf: warning: the config's step length {cfg:g} s is above the {MAX_DESIGN_STEP_LENGTH:g} s "
              f"the controller is designed for (README 'Step length'): pass --step-length "
              f"{DEFAULT_STEP_LENGTH:g} for centimetre-level tracking", file=sys.stderr)
    return None


def print_summary(result, step_length: float | None = None) -> None:
    print(f"{'ego':<14} {'controller':<12} {'rms|e|[m]':>9} {'max|e|[m]':>9} {'max|th-th0|[deg]':>16} "
          f"{'max a_lat[m/s2]':>15} {'max rate[deg/s]':>15} {'dist[m]':>8} "
          f"{'rms|lane_dev|[m]':>16} {'max|lane_dev|[m]':>16} {'coverage':>8} {'completed':>9}")
    for e in result.egos:
        print(f"{e.veh_id:<14} {e.controller:<12} {e.rms_e:>9.4f} {e.max_abs_e:>9.4f} "
              f"{math.degrees(e.max_abs_dtheta):>16.3f} {e.max_a_lat:>15.3f} "
              f"{math.degrees(e.max_gamma_rate):>15.2f} {e.distance:>8.1f} "
              f"{e.rms_lane_dev:>16.4f} {e.max_abs_lane_dev:>16.4f} {e.route_coverage:>8.3f} "
              f"{'yes' if e.completed else 'no (' + e.end_reason + ')':>9}")
    for e in result.egos:  # which gains drove each ego (designed for it unless --k1/--k2/--gains paper)
        if e.gains:
            print(f"gains of {e.veh_id}: {e.gains}")
    rep = getattr(result, "safety", None)
    if rep is not None:  # SUMO's own accounting (issue 11)
        print(f"{'safety of ego':<21} {'max decel':>9} {'collisions':>10} {'emerg.brakings':>14} "
              f"{'caused[<=]':>10} {'teleports':>9} "
              f"{'minTTC[s]':>9} {'maxDRAC':>8} {'minPET[s]':>9}")
        egos = [e.veh_id for e in result.egos]
        for vid in egos:
            v = rep.of(vid)
            caused = rep.caused_brakings([vid])
            dec = next(e.max_decel for e in result.egos if e.veh_id == vid)
            print(f"safety {vid:<14} {dec:>9.2f} {v.collisions:>10d} {v.emergency_brakings:>14d} "
                  f"{caused:>10d} {v.teleports:>9d} "
                  f"{v.min_ttc:>9.2f} {v.max_drac:>8.2f} {v.min_pet:>9.2f}")
        print(f"all vehicles: {len(rep.collisions)} collision(s), {rep.emergency_brakings()} emergency braking(s)")
        tally = rep.warnings
        print(f"SUMO warnings (from its log, not shown one by one): {tally.total}")
        for line in tally.lines("  "):
            print(line)
    step = f" of {step_length:g} s" if step_length is not None else ""
    print(f"{result.steps} steps{step}, {result.sim_time:.2f} s simulated in {result.wall_time:.2f} s wall")


def execute_run(args) -> int:
    if args.gui:  # before any work: without a display sumo-gui would retry for a minute
        from ..sumo.backend import check_display

        check_display()
    from ..core.stages import describe
    from ..log import check_writable
    from ..sumo.loop import EgoConfig, EgoSelector, LoopOptions
    from ..sumo.run import RunRequest, run_sumo

    files = _files(args)
    vehicle = vehicle_from_args(args)
    gains = gains_request_from_args(args)
    limits = limits_from_args(args)
    controller = args.controller or "offset"
    out = check_writable(args.out) if args.out else None
    if args.plot:
        from ..study.plots import check_figure_path

        check_figure_path(args.plot)
    overrides: dict[str, float | str] = {}
    for name in ("k1", "k2", "l", "d", "front_overhang", "gamma_max", "a_lat_max", "controller"):
        val = getattr(args, name, None)
        if val is not None:
            overrides[name] = val
    if args.step_length is not None and args.step_length <= 0:
        raise ParameterError(f"--step-length must be > 0 s, got {args.step_length:g}")
    if args.longitudinal == "constant" and args.speed is None:
        raise ParameterError("--longitudinal constant needs --speed M/S")
    if args.speed is not None and args.speed <= 0:
        raise ParameterError(f"--speed must be > 0 m/s (the controller assumes forward driving, V > 0), "
                             f"got {args.speed:g}")
    stages = stage_config_from_args(args)
    overrides.update(stage_values(args))  # the command line wins over sumo_pf.* route-file params
    if isinstance(gains, Gains):
        warn_gains(gains, vehicle, None, controller)
    selector = EgoSelector(ids=frozenset(args.ego or ()), types=frozenset(args.ego_type or ()),
                           use_params=not args.no_param_egos,
                           base=EgoConfig(vehicle, controller, gains, limits, stages), overrides=overrides)
    lane_change = args.lane_change
    if lane_change is None:  # the user's own scenarios get SUMO's lane changes; the paper's runs stay as they were
        own = bool(args.net) or (args.config is not None and FsPath(args.config).is_file())
        lane_change = "sumo" if own and args.longitudinal != "constant" else "none"
    options = LoopOptions(longitudinal=args.longitudinal, speed=args.speed, curve_cap=not args.no_curve_cap,
                          end=args.end, write_back=args.write_back, progress=True, lane_change=lane_change,
                          ease_jogs=not args.follow_jogs)
    extra = tuple(args.sumo_args or ())
    step = _step_length(args, files, extra)
    req = RunRequest(files, selector, options, backend="gui" if args.gui else "traci" if args.traci else "libsumo",
                     step_length=step, begin=args.begin, extra_args=extra,
                     stop_when_egos_done=not args.keep_going, gui_overlay=args.gui_overlay, measure_safety=True)
    params = {"command": "run", "vehicle": vehicle, "gains": gains, "limits": limits, "controller": controller,
              "overrides": overrides, "options": options, "stages": describe(stages)}
    result, frame = run_sumo(req, out=out, keep_rows=bool(args.plot), params=params)
    print_summary(result, step if step is not None else files.config_step_length())
    if out is not None:
        print(f"log: {out} ({result.rows_written} rows)")
    if args.plot:
        from ..study.plots import plot_run

        where = args.config or (files.config.name if files.config else files.net_file.name)
        ctrls = ", ".join(sorted({e.controller for e in result.egos}))
        plot_run(frame, files.net_file, args.plot,
                 title=f"sumo-pf run {where}: {len(result.egos)} ego(s), controller {ctrls}")
        print(f"figure: {args.plot}")
    return 0
