"""``sumo-pf paper`` and ``sumo-pf analyze``."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np


import dataclasses
import sys

from ..core.params import Actuator, Limits, ParameterError, Scenario, Sensor
from ..core.simulate import STAGE_FIELDS, LoopDiverged
from ..core.stages import StageConfig
from ..core.stability import (
    amplification_peak,
    check_gains,
    design_gains,
    design_schedule,
    rate_check,
    schedule_speeds,
    eigenvalues,
    k1_recommended,
    lambdas,
    loop_margins,
    prop1_conditions,
    routh_hurwitz,
)
from ..log import CORE_COLUMNS, LogWriter, check_writable, provenance
from .options import (
    add_controller_options,
    add_stage_options,
    stages_from_args,
    add_vehicle_options,
    gains_from_args,
    limits_from_args,
    vehicle_from_args,
    warn_gains,
)
from ..study.paper import SCENARIOS

__all__ = ["configure_paper", "execute_paper", "configure_analyze", "execute_analyze",
           "add_stage_options", "stages_from_args", "margin_warnings"]

_S = Scenario()
_LINEAR_LAWS = ("offset", "rear-axle", "linear", "rear-axle-transformed")


def _json_params(obj) -> dict:
    """A params dataclass as JSON values (inf as null)."""
    return {k: (None if isinstance(v, float) and math.isinf(v) else v)
            for k, v in dataclasses.asdict(obj).items()}


def margin_warnings(gains, vehicle, speed: float, kappa0: float, actuator: Actuator,
                    sensor: Sensor, dt, controller: str) -> list[str]:
    """Warnings when the configured delays reach the delay margin of the loop."""
    if controller not in _LINEAR_LAWS or (actuator.ideal and sensor.delay == 0.0
                                          and sensor.rate is None and sensor.bandwidth is None):
        return []
    m = loop_margins(gains, vehicle, speed, kappa0, actuator, sensor, dt)
    if m.nominally_stable and not m.stable_with_delay:
        return [f"the configured delays ({m.configured_delay_s:g} s: steering + sensor) exceed the "
                f"delay margin {m.delay_margin_s:.3g} s of the loop (crossover "
                f"{m.crossover_rad_s:.3g} rad/s, lag and holds included): expect an oscillation; "
                "see 'sumo-pf analyze --design' for gains that keep it"]
    return []


def _metres(x: float) -> str:
    """A deviation [m] for the table: below 1e-12 m (round-off of a converged run) as '< 1e-12'."""
    return "< 1e-12" if abs(x) < 1e-12 else f"{x:.4g}"


def _eigenvalue_text(re: float, im: float) -> str:
    """-6.064 for a real eigenvalue, -0.41 +- 1.2j for a complex pair's member."""
    if abs(im) <= 1e-12 * max(1.0, abs(re)):
        return f"{re:.4g}"
    return f"{re:.4g}{'+' if im > 0 else '-'}{abs(im):.4g}j"


def configure_paper(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", choices=SCENARIOS + ("noise",),
                   help="noise: rms e and steering rate against heading-noise sigma on the "
                        "varying road, offset vs rear-axle-transformed")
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
    add_stage_options(p)


def _diverged_message(exc: LoopDiverged, gains, vehicle, speed, kappa0, actuator, sensor, dt,
                      controller) -> str:
    msg = str(exc)
    if controller not in _LINEAR_LAWS:
        return msg
    ev = eigenvalues(gains, kappa0, vehicle, speed)
    rep = check_gains(gains, vehicle, kappa0 if kappa0 else None)
    if ev.real.max() >= 0 or not rep.stable:
        return (f"{msg}; the linear analysis predicted it: gains k1={gains.k1:g}, k2={gains.k2:g} "
                f"are unstable at kappa0={kappa0:.4g} 1/m (eigenvalues "
                + ", ".join(f"{z.real:.3g}{z.imag:+.3g}j" for z in ev) + " 1/s)")
    m = loop_margins(gains, vehicle, speed, kappa0, actuator, sensor, dt)
    if not m.stable_with_delay:
        return (f"{msg}; the linear analysis predicted it: the configured delay "
                f"{m.configured_delay_s:g} s exceeds the delay margin {m.delay_margin_s:.3g} s")
    return (f"{msg}; the linearised loop is stable (delay margin {m.delay_margin_s:.3g} s): the "
            "initial error is outside its region of attraction")


def _execute_noise(args, vehicle, gains, limits, scen, actuator, sensor, plant) -> int:
    from ..study.paper import NOISE_SIGMAS_DEG, noise_study, plot_noise

    dt = 0.01 if args.dt is None else args.dt
    n = 1 if args.backend == "sumo" else 4  # SUMO: one run per realisation (55 s of 100 Hz samples each)
    rows = noise_study(NOISE_SIGMAS_DEG, vehicle=vehicle, gains=gains, limits=limits,
                       scenario=scen, dt=dt, sensor=sensor, actuator=actuator, plant=plant, realisations=n,
                       backend=args.backend, traci=bool(getattr(args, "traci", False)))
    print(f"noise ({args.backend} backend, dt={dt:g} s, lane sensor at A, white heading noise, "
          f"{n} realisation(s)), l={vehicle.l:g} m, d={vehicle.d:g} m, V={scen.speed:g} m/s, "
          f"k1={gains.k1:g}, k2={gains.k2:g} 1/m")
    print(f"{'controller':<24} {'sigma[deg]':>10} {'rms e[m]':>10} {'max|e|[m]':>10} "
          f"{'rms rate[deg/s]':>16}")
    for r in rows:
        print(f"{r['controller']:<24} {r['sigma_deg']:>10.2f} {r['rms_e_m']:>10.4g} "
              f"{r['late_max_abs_e_m']:>10.4g} {r['rms_rate_deg_s']:>16.4g}")
    if args.plot:
        plot_noise(rows, args.plot, title=f"Heading noise on the varying road ({args.backend}, "
                                          f"V={scen.speed:g} m/s, d={vehicle.d:g} m, dt={dt:g} s)")
        print(f"figure: {args.plot}")
    return 0


def execute_paper(args) -> int:
    from ..study.paper import run_paper, sumo_warning_line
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
        from ..study.plots import check_figure_path

        check_figure_path(args.plot)
    controller = args.controller or "offset"
    actuator, sensor, plant = stages_from_args(args)
    staged = not (actuator.ideal and sensor.ideal and plant == "kinematic")
    if args.scenario == "noise":
        if out is not None:
            raise ParameterError("paper noise writes a table and --plot, no per-step log: drop --out")
        return _execute_noise(args, vehicle, gains, limits, scen, actuator, sensor, plant)
    if staged and args.dt is None:
        args.dt = 0.01
        print("sumo-pf: note: sensor/actuator/plant models run the sampled-data loop: --dt 0.01",
              file=sys.stderr)
    kap = {"straight": 0.0, "circle": 1.0 / scen.rho}.get(args.scenario, scen.kappa_max)
    if args.scenario != "gains":
        warn_gains(gains, vehicle, kap, controller)
        k0 = kap if args.scenario != "varying" else 0.0
        for m in margin_warnings(gains, vehicle, scen.speed, k0, actuator, sensor, args.dt,
                                 controller):
            print(f"sumo-pf: warning: {m}", file=sys.stderr)
    if args.backend == "sumo":
        from ..study.paper_sumo import run_paper_sumo

        dt = 0.01 if args.dt is None else args.dt
        path, runs = run_paper_sumo(args.scenario, controller=controller, vehicle=vehicle,
                                    gains=gains, limits=limits, scenario=scen, dt=dt,
                                    compare=args.compare, traci=args.traci,
                                    stages=StageConfig(actuator, sensor, plant))
    else:
        dt = args.dt
        try:
            path, runs = run_paper(args.scenario, controller=controller, vehicle=vehicle,
                                   gains=gains, limits=limits, scenario=scen, dt=dt,
                                   compare=args.compare, actuator=actuator, sensor=sensor,
                                   plant=plant)
        except LoopDiverged as exc:
            k0 = kap if args.scenario in ("straight", "circle") else 0.0
            print("sumo-pf paper: error: "
                  + _diverged_message(exc, gains, vehicle, scen.speed, k0, actuator, sensor, dt,
                                      controller), file=sys.stderr)
            return 1
    print(f"{args.scenario} ({args.backend}, {'continuous time' if dt is None else f'dt={dt:g} s'}), "
          f"l={vehicle.l:g} m, d={vehicle.d:g} m, V={scen.speed:g} m/s")
    print(f"{'case':<44} {'settle[s]':>9} {'late max|e|[m]':>15} {'final|e|[m]':>12} {'max|gamma|[deg]':>16}")
    for run in runs:
        for row in summarize(run.result, late_start=args.late_start):
            print(f"{run.label:<44} {row['settling_time']:>9.2f} {_metres(row['late_max_abs_e']):>15} "
                  f"{_metres(row['final_abs_e']):>12} {math.degrees(row['max_abs_gamma']):>16.3f}")
    line = sumo_warning_line(runs)
    if line is not None:
        print(line)
    if out is not None:
        meta = provenance({"command": "paper", "scenario": args.scenario, "backend": args.backend,
                           "vehicle": vehicle, "gains": gains, "limits": limits, "scenario_params": scen,
                           "dt": dt, "actuator": _json_params(actuator),
                           "sensor": _json_params(sensor), "plant": plant})
        cols = CORE_COLUMNS + (STAGE_FIELDS if staged else ()) + ("case", "controller")
        with LogWriter(out, columns=cols, metadata=meta) as w:
            for run in runs:
                for row in run.result.rows():
                    w.append({**row, "veh_id": "ego", "case": run.label, "controller": run.controller})
        print(f"log: {out} ({w.rows_written} rows)")
    if args.plot:
        from ..study.plots import plot_paper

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
    p.add_argument("--dt", type=float, default=None,
                   help="step length [s] whose sample-and-hold is in the loop (default: "
                        "continuous time, the paper's loop)")
    p.add_argument("--design", action="store_true",
                   help="design k1, k2 for the vehicle, speed range and delays (Claim 2, "
                        "Proposition 1, delay margin >= 2x the delays, highest bandwidth)")
    p.add_argument("--speed-range", type=float, nargs=2, default=None, metavar=("VMIN", "VMAX"),
                   help="--design: speeds [m/s] the gains must serve (default: --speed)")
    p.add_argument("--scheduled", action="store_true",
                   help="--design: gains scheduled on the speed (as run --gains scheduled): one design per "
                        "2.5 m/s grid speed up to VMAX (or --speed)")
    p.add_argument("--e-step", type=float, default=0.1, metavar="M",
                   help="lateral step [m] for the steering-rate check against --steer-rate-max (default 0.1)")
    add_stage_options(p, sensing=False)


def rate_warnings(rc) -> list[str]:
    """The rate-limit check's warning: the linear margins hold only below its onset."""
    if rc.within:
        return []
    return [f"the steering rate limit {math.degrees(rc.limit_rad_s):.4g} deg/s is below the "
            f"{math.degrees(rc.rate_rad_s):.4g} deg/s the linear loop commands for a {rc.e_step_m:g} m lateral "
            f"step at {rc.speed:g} m/s: the limit acts for steps above {rc.e_onset_m:.3g} m, where the margins "
            "(linear analysis, no rate limit) do not describe the loop"]


def analysis(gains, vehicle, speed: float, kappa0: float, actuator: Actuator = Actuator(),
             sensor: Sensor = Sensor(), dt: float | None = None, e_step: float = 0.1,
             limits: Limits = Limits()) -> dict:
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
    mg = loop_margins(gains, vehicle, speed, kappa0, actuator, sensor, dt)
    warnings = list(rep.messages) + margin_warnings(gains, vehicle, speed, kappa0, actuator,
                                                    sensor, dt, "offset")
    rc = rate_check(gains, vehicle, speed, actuator, e_step, dt or 0.01, limits)
    warnings += rate_warnings(rc)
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
        "loop": {"dt": dt, "steer_tau": actuator.steer_tau, "steer_delay": actuator.steer_delay,
                 "sensor_delay": sensor.delay, "sensor_rate": sensor.rate,
                 "sensor_bandwidth": sensor.bandwidth},
        "crossover_rad_s": mg.crossover_rad_s, "phase_margin_deg": mg.phase_margin_deg,
        "delay_margin_s": mg.delay_margin_s, "configured_delay_s": mg.configured_delay_s,
        "delay_verdict": "stable" if mg.stable_with_delay else "unstable",
        "crossover_with_delay_rad_s": mg.crossover_with_delay_rad_s,
        "phase_margin_with_delay_deg": mg.phase_margin_with_delay_deg,
        "rate_limit": rc.as_dict(),
        "warnings": warnings, "notes": list(rep.notes),
    }


def _execute_design(args, vehicle, actuator, sensor) -> int:
    speeds = tuple(args.speed_range) if args.speed_range else (args.speed,)
    if args.speed_range:
        lo, hi = sorted(speeds)
        if lo <= 0:
            raise ParameterError("--speed-range needs speeds > 0 m/s")
        speeds = tuple(float(v) for v in np.linspace(lo, hi, 3)) if hi > lo else (lo,)
    dt = args.dt if args.dt else 0.01
    if args.scheduled:
        return _execute_schedule(args, vehicle, actuator, sensor, max(speeds), dt)
    des = design_gains(vehicle, speeds, actuator, sensor, dt)
    rc = rate_check(des.gains, vehicle, max(speeds), actuator, args.e_step, dt, limits_from_args(args))
    if args.json:
        print(json.dumps({**des.as_dict(), "rate_limit": rc.as_dict()}, indent=2))
        return 0 if des.feasible else 1
    print(f"designed gains: k1={des.gains.k1:.4g}, k2={des.gains.k2:.4g} 1/m "
          f"({'feasible' if des.feasible else 'NOT feasible'}) for l={vehicle.l:g} m, d={vehicle.d:g} m, "
          f"speeds {', '.join(f'{v:g}' for v in speeds)} m/s, steer delay {actuator.steer_delay:g} s, "
          f"lag {actuator.steer_tau:g} s, sensor delay {sensor.delay:g} s, dt {args.dt or 0.01:g} s")
    print(f"  lowest crossover {des.crossover_min_rad_s:.4g} rad/s, smallest delay margin "
          f"{des.delay_margin_min_s:.3g} s (required {des.required_delay_margin_s:.3g} s), "
          f"smallest phase margin {des.phase_margin_min_deg:.3g} deg; "
          f"Claim 2 k1=-l/d kept: {'yes' if des.claim2 else 'no'}")
    for n in des.notes:
        print(f"note: {n}")
    _print_rate(rc)
    return 0 if des.feasible else 1


def _print_rate(rc) -> None:
    lim = "no rate limit" if not math.isfinite(rc.limit_rad_s) else f"limit {math.degrees(rc.limit_rad_s):.4g} deg/s"
    print(f"  steering rate for a {rc.e_step_m:g} m lateral step at {rc.speed:g} m/s: "
          f"{math.degrees(rc.rate_rad_s):.4g} deg/s ({lim}; not in the linear margins"
          + (f", acts above {rc.e_onset_m:.3g} m)" if math.isfinite(rc.e_onset_m) else ")"))
    for w in rate_warnings(rc):
        print(f"warning: {w}")


def _execute_schedule(args, vehicle, actuator, sensor, v_top: float, dt: float) -> int:
    grid = schedule_speeds(v_top)
    sched, designs = design_schedule(vehicle, grid, actuator, sensor, dt)
    rcs = [rate_check(d.gains, vehicle, v, actuator, args.e_step, dt, limits_from_args(args))
           for v, d in zip(grid, designs)]
    ok = all(d.feasible for d in designs)
    if args.json:
        print(json.dumps({"speeds": list(grid), "k1": list(sched.k1), "k2": list(sched.k2), "feasible": ok,
                          "designs": [d.as_dict() for d in designs],
                          "rate_limit": [r.as_dict() for r in rcs]}, indent=2))
        return 0 if ok else 1
    print(f"scheduled gains (the design at each grid speed; a speed gets the gains of the grid speed at or "
          f"above it) for l={vehicle.l:g} m, d={vehicle.d:g} m, steer delay {actuator.steer_delay:g} s, "
          f"lag {actuator.steer_tau:g} s, sensor delay {sensor.delay:g} s, dt {dt:g} s")
    print(f"{'v [m/s]':>8} {'k1':>8} {'k2 [1/m]':>9} {'w_c [rad/s]':>11} {'delay m. [s]':>12} "
          f"{'phase m. [deg]':>14} {'claim2':>6} {'rate [deg/s]':>12}")
    for v, d, r in zip(grid, designs, rcs):
        print(f"{v:>8g} {d.gains.k1:>8.4g} {d.gains.k2:>9.4g} {d.crossover_min_rad_s:>11.4g} "
              f"{d.delay_margin_min_s:>12.3g} {d.phase_margin_min_deg:>14.3g} {'yes' if d.claim2 else 'no':>6} "
              f"{math.degrees(r.rate_rad_s):>12.4g}")
    for w in {w for r in rcs for w in rate_warnings(r)}:
        print(f"warning: {w}")
    return 0 if ok else 1


def execute_analyze(args) -> int:
    vehicle = vehicle_from_args(args)
    gains = gains_from_args(args)
    if args.plot:
        from ..study.plots import check_figure_path

        check_figure_path(args.plot)
    if args.dt is not None and args.dt <= 0:
        raise ParameterError(f"--dt must be > 0 s, got {args.dt:g}")
    actuator, sensor, _ = stages_from_args(args)
    if args.design:
        return _execute_design(args, vehicle, actuator, sensor)
    res = analysis(gains, vehicle, args.speed, args.kappa0, actuator, sensor, args.dt, args.e_step,
                   limits_from_args(args))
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
        hold = "dt=" + format(args.dt, "g") + " s hold" if args.dt else "continuous time"
        print(f"loop broken at the steering command ({hold}, "
              f"steer lag {actuator.steer_tau:g} s): crossover {res['crossover_rad_s']:.4g} rad/s, "
              f"phase margin {res['phase_margin_deg']:.4g} deg, delay margin {res['delay_margin_s']:.4g} s")
        print(f"configured delay {res['configured_delay_s']:g} s (steering + sensor): "
              f"{res['delay_verdict']} (phase margin with it {res['phase_margin_with_delay_deg']:.4g} deg)")
        r = res["rate_limit"]
        print(f"steering rate for a {r['e_step_m']:g} m lateral step: {math.degrees(r['rate_rad_s']):.4g} deg/s "
              "(the rate limit is a nonlinearity, not in the margins above"
              + (f"; the {math.degrees(r['limit_rad_s']):.4g} deg/s limit acts above {r['e_onset_m']:.3g} m)"
                 if math.isfinite(r["limit_rad_s"]) else ")"))
        for m in res["warnings"]:
            print(f"warning: {m}")
        for m in res["notes"]:
            print(f"note: {m}")
    if args.plot:
        from ..study.plots import plot_stability_region

        plot_stability_region(vehicle, args.speed, args.kappa0, args.plot,
                              marks=[("gains", gains.k1, gains.k2)])
        if not args.json:
            print(f"figure: {args.plot}")
    return 0
