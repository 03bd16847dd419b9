"""``sumo-pf evaluate``, ``sumo-pf batch``, ``sumo-pf report``: studies across networks and parameters.

Light to import: the work lives in :mod:`.evaluate`, :mod:`.batch` and :mod:`.report`,
imported when a command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path as FsPath

from ..core.params import ParameterError
from .options import add_controller_options, add_stage_options, add_vehicle_options, stage_values

__all__ = ["configure_evaluate", "execute_evaluate", "configure_batch", "execute_batch",
           "configure_report", "execute_report"]


_UNITS = {"k1": "-", "k2": "1/m", "d": "m", "l": "m", "front_overhang": "m", "gamma_max": "deg",
          "a_lat_max": "m/s2", "speed": "m/s", "step_length": "s", "traffic": "veh/h", "scale": "-",
          "completion_rate": "0-1", "wall_time": "s", "distance": "m"}


def _unit(col: str) -> str | None:
    if col in _UNITS:
        return _UNITS[col]
    if col.endswith(("_e", "_lane_lat")):
        return "m"
    if col.endswith("a_lat"):
        return "m/s2"
    if col.endswith("jerk"):
        return "m/s3"
    return None


def with_units(table):
    """The table with each physical column's unit in its header (``median_rms_e [m]``)."""
    return table.rename(columns={c: f"{c} [{_unit(c)}]" for c in table.columns if _unit(c)})


# --------------------------------------------------------------------------- evaluate
def configure_evaluate(p: argparse.ArgumentParser) -> None:
    p.description = ("Lane-centering evaluation on any SUMO network: generate ego routes (random, or from a "
                     "route file), drive each with each controller in its own SUMO run (same seed, same "
                     "traffic) and report tracking and comfort metrics per segment class (all, straight, "
                     "curve bins, junction, roundabout).")
    p.add_argument("nets", nargs="+", metavar="NET",
                   help="network: .net.xml[.gz], a .sumocfg (its net-file) or a bundled name (urban ...)")
    g = p.add_argument_group("routes")
    g.add_argument("--routes", type=int, default=5, metavar="N", help="random ego routes per network (default 5)")
    g.add_argument("--route-file", default=None, metavar="FILE",
                   help="take the ego routes from this route file's vehicles/trips/routes instead")
    g.add_argument("--seed", type=int, default=0,
                   help="route choice, SUMO and sensor-noise seed (default 0)")
    g.add_argument("--min-length", type=float, default=300.0, metavar="M", help="shortest random route [m] (300)")
    g.add_argument("--max-length", type=float, default=2000.0, metavar="M", help="longest random route [m] (2000)")
    g.add_argument("--min-junctions", type=int, default=3, help="junctions a random route crosses at least (3)")
    g.add_argument("--traffic", type=float, default=0.0, metavar="VEH_PER_HOUR",
                   help="background traffic [veh/h] on random routes (default 0: the ego alone)")
    add_controller_options(p, multiple=True, designed=True)
    add_vehicle_options(p)
    add_stage_options(p, seed=None)
    g = p.add_argument_group("simulation")
    g.add_argument("--step-length", type=float, default=0.1, help="SUMO step length [s] (default 0.1)")
    g.add_argument("--longitudinal", choices=("sumo", "follow", "constant"), default="sumo",
                   help="SUMO's car-following speed (default) or constant --speed")
    g.add_argument("--speed", type=float, default=None, help="constant speed [m/s]")
    g.add_argument("--write-back", choices=("auto", "route"), default="auto",
                   help="how poses reach SUMO (as sumo-pf run; default auto)")
    g.add_argument("--follow-jogs", action="store_true",
                   help="follow lane jogs (two lane centre lines meeting with a lateral offset) on "
                        "the centre lines, at up to the vehicle's curvature limit, the curve cap slowing the ego "
                        "there; default: take them at the lane's speed by the least deviation that stays in the lane")
    g.add_argument("--work-dir", default=None, metavar="DIR",
                   help="where the generated route files go (default: a temporary folder)")
    p.add_argument("--out", default=None, metavar="FILE", help="tidy table (.parquet or .csv)")
    p.add_argument("--plot-dir", default=None, metavar="DIR", help="figures: rms_e distributions, worst segments")


def _overrides(args) -> dict[str, float | str]:
    import math

    ov: dict[str, float | str] = {}
    for name in ("k1", "k2", "l", "d", "front_overhang", "gamma_max", "a_lat_max"):
        v = getattr(args, name, None)
        if v is not None:
            fv = float(v)
            ov[name] = fv
            if not math.isfinite(fv):
                raise ParameterError(f"--{name.replace('_', '-')} must be finite")
    if getattr(args, "gains", None) and "k1" not in ov and "k2" not in ov:
        ov["gains"] = args.gains  # else designed for each ego (study/evaluate's default)
    stages = {k: v for k, v in stage_values(args).items() if k != "seed"}
    if stages:  # the real-ego stages, as sumo_pf.* keys (command-line units); noise seeded by --seed
        ov.update(stages)
        ov["seed"] = int(args.seed)
    return ov


def execute_evaluate(args) -> int:
    import tempfile

    from ..log import check_writable
    from ..study.evaluate import EvalOptions, evaluate, plot_evaluation, summarize, table_warnings
    from ..study.report import format_table

    if args.routes < 1:
        raise ParameterError(f"--routes must be >= 1, got {args.routes}")
    if args.step_length <= 0:
        raise ParameterError(f"--step-length must be > 0 s, got {args.step_length:g}")
    if args.traffic < 0:
        raise ParameterError(f"--traffic must be >= 0 veh/h, got {args.traffic:g}")
    if args.longitudinal == "constant" and (args.speed is None or args.speed <= 0):
        raise ParameterError("--longitudinal constant needs --speed M/S > 0")
    out = check_writable(args.out) if args.out else None
    controllers = tuple(dict.fromkeys(args.controller or ["offset"]))
    opts = EvalOptions(controllers=controllers, routes=args.routes, route_file=args.route_file, seed=args.seed,
                       traffic=args.traffic, min_length=args.min_length, max_length=args.max_length,
                       min_junctions=args.min_junctions, step_length=args.step_length,
                       longitudinal=args.longitudinal, speed=args.speed, write_back=args.write_back,
                       ease_jogs=not args.follow_jogs,
                       overrides=_overrides(args))
    with tempfile.TemporaryDirectory(prefix="sumo_pf_eval_") as tmp:
        work = FsPath(args.work_dir) if args.work_dir else FsPath(tmp)
        table = evaluate(args.nets, opts, work)
    print(format_table(with_units(summarize(table))))
    counts = table_warnings(table)
    print("warnings: " + (", ".join(f"{n} {kind}" for kind, n, _ in counts) if counts else "none"))
    for kind, _, worst in counts:
        print(f"  worst {kind}: {worst}")
    if out is not None:
        if out.suffix.lower() == ".csv":
            table.to_csv(out, index=False)
        else:
            table.to_parquet(out, index=False)
        print(f"table: {out} ({len(table)} rows)")
    if args.plot_dir:
        for f in plot_evaluation(table, args.plot_dir):
            print(f"figure: {f}")
    return 0


# --------------------------------------------------------------------------- batch
def configure_batch(p: argparse.ArgumentParser) -> None:
    p.description = ("Run a study (maps x controllers x parameter grid x seeds, a TOML or YAML file) on Dask "
                     "distributed, one libsumo run per task; results land in OUT/results/run_id=<id>/ as runs "
                     "finish, and a re-run skips the finished ones.")
    p.add_argument("study", help="study file (.toml or .yaml), see studies/example.toml")
    p.add_argument("--out-dir", default=None, metavar="DIR",
                   help="study folder (default: runs/<study name> in the current folder)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use this Dask scheduler (e.g. tcp://host:8786) instead of a local cluster; "
                        "its workers must run one thread each (--nthreads 1)")
    p.add_argument("--retry-failed", action="store_true", help="re-run runs recorded as failed")
    p.add_argument("--inline", action="store_true", help="run in this process one by one, without Dask")
    p.add_argument("--dry-run", action="store_true", help="list the runs and exit")


def execute_batch(args) -> int:
    from ..study.batch import expand_study, load_study, run_study

    study = load_study(args.study)
    out = FsPath(args.out_dir) if args.out_dir else FsPath("runs") / study.name
    if args.dry_run:
        specs = expand_study(study, out)
        for s in specs:
            print(f"{s.run_id}  {s.map:<14} {s.route_id:<8} {s.controller:<12} seed={s.seed} "
                  + " ".join(f"{k}={v:g}" for k, v in s.params))
        print(f"{len(specs)} runs")
        return 0
    res = run_study(study, out, n_workers=args.workers, scheduler=args.scheduler,
                    retry_failed=args.retry_failed, inline=args.inline)
    print(f"study {study.name}: {res.total} runs, {len(res.executed)} executed, {len(res.skipped)} already "
          f"finished, {len(res.failed)} failed, {res.wall_time:.1f} s wall")
    for rid, err in res.failed[:10]:
        print(f"  failed {rid}: {err}", file=sys.stderr)
    print(f"warnings of the runs executed: {res.warnings.total}"
          + (" by kind (the worst named):" if res.warnings.total else ""))
    for line in res.warnings.lines("  "):
        print(line)
    print(f"results: {out / 'results'}  (sumo-pf report {out})")
    return 1 if res.failed and len(res.failed) == len(res.executed) and res.executed else 0


# --------------------------------------------------------------------------- report
def configure_report(p: argparse.ArgumentParser) -> None:
    p.description = ("Aggregate a study folder: tables (printed, and CSV in DIR/report) and figures (metric vs "
                     "parameter per controller, swept gains on the stability region).")
    p.add_argument("study_dir", metavar="STUDY_DIR", help="folder written by sumo-pf batch")
    p.add_argument("--no-plots", action="store_true", help="tables only")


def execute_report(args) -> int:
    from ..study.report import format_table, report

    rep = report(args.study_dir, plots=not args.no_plots)
    print("per map x controller:")
    print(format_table(with_units(rep.tables["per_controller"])))
    if len(rep.tables["summary"]) != len(rep.tables["per_controller"]):
        print("\nper map x controller x swept parameters:")
        print(format_table(with_units(rep.tables["summary"])))
    if len(rep.tables["failures"]):
        print(f"\n{len(rep.tables['failures'])} failed run(s):")
        print(format_table(rep.tables["failures"]))
    for f in rep.files:
        print(f"written: {f}")
    return 0
