"""``sumo-pf paper`` and ``sumo-pf analyze``."""

from __future__ import annotations

import argparse
import json
import math


from ..core.params import ParameterError, Scenario
from ..core.stability import (
    amplification_peak,
    check_gains,
    eigenvalues,
    k1_recommended,
    lambdas,
    prop1_conditions,
    routh_hurwitz,
)
from ..log import LogWriter, check_writable, provenance
from .options import (
    add_controller_options,
    add_vehicle_options,
    gains_from_args,
    limits_from_args,
    vehicle_from_args,
    warn_gains,
)
from .paper import SCENARIOS

__all__ = ["configure_paper", "execute_paper", "configure_analyze", "execute_analyze"]

_S = Scenario()


def _metres(x: float) -> str:
    """A deviation [m] for the table: below 1e-12 m (round-off of a converged run) as '< 1e-12'."""
    return "< 1e-12" if abs(x) < 1e-12 else f"{x:.4g}"


def _eigenvalue_text(re: float, im: float) -> str:
    """-6.064 for a real eigenvalue, -0.41 +- 1.2j for a complex pair's member."""
    if abs(im) <= 1e-12 * max(1.0, abs(re)):
        return f"{re:.4g}"
    return f"{re:.4g}{'+' if im > 0 else '-'}{abs(im):.4g}j"


def configure_paper(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", choices=SCENARIOS)
    add_controller_options(p)
    add_vehicle_options(p)
    g = p.add_argument_group("scenario (paper Table tab:veh_param defaults)")
    g.add_argument("--speed", type=float, default=_S.speed, help="speed V [m/s] (default 20)")
    g.add_argument("--dt", type=float, default=None,
                   help="step length [s]: kinematic backend without --dt integrates the paper's "
                        "continuous-time loop (logged every 0.01 s); with --dt, the sampled-data loop "
                        "a SUMO step makes; sumo backend: SUMO's step length (default 0.01)")
    g.add_argument("--e0", type=float, default=_S.e0, help="initial lateral deviation [m] (default -10)")
    g.add_argument("--theta0", type=float, default=0.0, help="initial yaw angle error [deg] (default 0)")
    g.add_argument("--rho", type=float, default=_S.rho, help="circle radius [m] (default 200)")
    g.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    g.add_argument("--late-start", type=float, default=20.0,
                   help="'late' |e| is measured from this time on [s] (default 20)")
    p.add_argument("--backend", choices=("kinematic", "sumo"), default="kinematic")
    p.add_argument("--traci", action="store_true", help="sumo backend: socket TraCI instead of libsumo")
    p.add_argument("--compare", action="store_true",
                   help="offset and rear-axle side by side (the paper's figure layout)")
    p.add_argument("--out", default=None, help="per-step log, .csv or .parquet")
    p.add_argument("--plot", default=None, help="figure file (.png)")


def execute_paper(args) -> int:
    from .paper import run_paper
    from ..core.simulate import summarize

    vehicle = vehicle_from_args(args)
    gains = gains_from_args(args)
    limits = limits_from_args(args)
    if args.dt is not None and args.dt <= 0:
        raise ParameterError(f"--dt must be > 0 s, got {args.dt:g}")
    scen = Scenario(rho=args.rho, e0=args.e0, theta0=math.radians(args.theta0),
                    speed=args.speed, duration=args.duration)
    out = check_writable(args.out) if args.out else None
    if args.plot:
        from .plots import check_figure_path

        check_figure_path(args.plot)
    controller = args.controller or "offset"
    if args.scenario != "gains":
        kap = {"straight": 0.0, "circle": 1.0 / scen.rho}.get(args.scenario, scen.kappa_max)
        warn_gains(gains, vehicle, kap, controller)
    if args.backend == "sumo":
        from .paper_sumo import run_paper_sumo

        dt = 0.01 if args.dt is None else args.dt
        path, runs = run_paper_sumo(args.scenario, controller=controller, vehicle=vehicle,
                                    gains=gains, limits=limits, scenario=scen, dt=dt,
                                    compare=args.compare, traci=args.traci)
    else:
        dt = args.dt
        path, runs = run_paper(args.scenario, controller=controller, vehicle=vehicle, gains=gains,
                               limits=limits, scenario=scen, dt=dt, compare=args.compare)
    print(f"{args.scenario} ({args.backend}, {'continuous time' if dt is None else f'dt={dt:g} s'}), "
          f"l={vehicle.l:g} m, d={vehicle.d:g} m, V={scen.speed:g} m/s")
    print(f"{'case':<44} {'settle[s]':>9} {'late max|e|[m]':>15} {'final|e|[m]':>12} {'max|gamma|[deg]':>16}")
    for run in runs:
        for row in summarize(run.result, late_start=args.late_start):
            print(f"{run.label:<44} {row['settling_time']:>9.2f} {_metres(row['late_max_abs_e']):>15} "
                  f"{_metres(row['final_abs_e']):>12} {math.degrees(row['max_abs_gamma']):>16.3f}")
    if out is not None:
        meta = provenance({"command": "paper", "scenario": args.scenario, "backend": args.backend,
                           "vehicle": vehicle, "gains": gains, "limits": limits, "scenario_params": scen,
                           "dt": dt})
        from ..log import CORE_COLUMNS

        with LogWriter(out, CORE_COLUMNS + ("case", "controller"), metadata=meta) as w:
            for run in runs:
                for row in run.result.rows():
                    w.append({**row, "veh_id": "ego", "case": run.label, "controller": run.controller})
        print(f"log: {out} ({w.rows_written} rows)")
    if args.plot:
        from .plots import plot_paper

        road = {"straight": "straight road", "circle": f"circle of radius {scen.rho:g} m",
                "varying": "varying-curvature road",
                "gains": "gains on the varying-curvature road: k1 = -l/d vs positive feedback"}[args.scenario]
        plot_paper(path, runs, args.plot, late_start=args.late_start,
                   title=f"paper: {road}\n{args.backend} backend, V = {scen.speed:g} m/s, "
                         f"l = {vehicle.l:g} m, d = {vehicle.d:g} m")
        print(f"figure: {args.plot}")
    return 0


def configure_analyze(p: argparse.ArgumentParser) -> None:
    add_controller_options(p)
    add_vehicle_options(p)
    p.add_argument("--speed", type=float, default=_S.speed, help="speed V [m/s] (default 20)")
    p.add_argument("--kappa0", type=float, default=0.0, help="nominal curvature [1/m] (default 0)")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--plot", default=None, help="stability region with M_max contours (.png)")


def analysis(gains, vehicle, speed: float, kappa0: float) -> dict:
    """Everything ``analyze`` reports, as plain data."""
    if abs(kappa0) > vehicle.kappa_bar:
        raise ParameterError(
            f"--kappa0 {kappa0:g} 1/m exceeds what the vehicle can follow "
            f"(kappa_bar = {vehicle.kappa_bar:.4g} 1/m, Claim 1): lower it or raise --gamma-max"
        )
    ev = eigenvalues(gains, kappa0, vehicle, speed)
    rh = routh_hurwitz(gains, kappa0, vehicle)
    p1 = prop1_conditions(gains, vehicle)
    m_max, w_m = amplification_peak(gains, kappa0, vehicle, speed)
    lam1, lam2 = lambdas(kappa0, vehicle)
    rep = check_gains(gains, vehicle)
    return {
        "k1": gains.k1, "k2": gains.k2, "kappa0": kappa0, "l": vehicle.l, "d": vehicle.d,
        "speed": speed, "gamma_max_deg": round(math.degrees(vehicle.gamma_max), 9),
        "eigenvalues": [[float(z.real), float(z.imag)] for z in sorted(ev, key=lambda z: z.real)],
        "stable": bool(all(rh.values())),
        "conditions": {**{f"routh_hurwitz: {k}": bool(v) for k, v in rh.items()},
                       **{f"proposition_1: {k}": bool(v) for k, v in p1.items()}},
        "stable_for_all_drivable_curvatures": rep.stable,
        "lambda1": lam1, "lambda2": lam2,
        "kappa0_bar": vehicle.kappa_bar, "lambda1_bar": vehicle.lambda1_bar,
        "M_max": m_max, "omega_m": w_m,
        "k1_recommended": k1_recommended(vehicle),
        "warnings": list(rep.messages), "notes": list(rep.notes),
    }


def execute_analyze(args) -> int:
    vehicle = vehicle_from_args(args)
    gains = gains_from_args(args)
    if args.plot:
        from .plots import check_figure_path

        check_figure_path(args.plot)
    res = analysis(gains, vehicle, args.speed, args.kappa0)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(f"Gains k1={gains.k1:g}, k2={gains.k2:g} 1/m; l={vehicle.l:g} m, d={vehicle.d:g} m, "
              f"V={args.speed:g} m/s, kappa0={args.kappa0:g} 1/m")
        print("eigenvalues [1/s]: " + ", ".join(_eigenvalue_text(re, im) for re, im in res["eigenvalues"]))
        print(f"stable at kappa0: {'yes' if res['stable'] else 'NO'}; "
              f"for every drivable curvature |kappa0| <= {vehicle.kappa_bar:.4g} 1/m: "
              f"{'yes' if res['stable_for_all_drivable_curvatures'] else 'NO'}")
        for k, v in res["conditions"].items():
            print(f"  [{'x' if v else ' '}] {k}")
        print(f"lambda1={res['lambda1']:.6g}, lambda2={res['lambda2']:.6g}, "
              f"kappa0_bar={res['kappa0_bar']:.4g} 1/m, lambda1_bar={res['lambda1_bar']:.4g}")
        print(f"M_max={res['M_max']:.4g} m^2 at omega_m={res['omega_m']:.4g} rad/s "
              "(curvature [1/m] -> lateral deviation [m])")
        print(f"recommended k1 = -l/d = {res['k1_recommended']:.4g} (Claim 2)")
        for m in res["warnings"]:
            print(f"warning: {m}")
        for m in res["notes"]:
            print(f"note: {m}")
    if args.plot:
        from .plots import plot_stability_region

        plot_stability_region(vehicle, args.speed, args.kappa0, args.plot,
                              marks=[("gains", gains.k1, gains.k2)])
        if not args.json:
            print(f"figure: {args.plot}")
    return 0
