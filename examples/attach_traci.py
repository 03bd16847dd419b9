"""Steer an ego from your own TraCI (or libsumo) script with ``sumo_pf.attach``.

    python examples/attach_traci.py                      # the bundled urban map, TraCI
    python examples/attach_traci.py --libsumo --out log.parquet
    python examples/attach_traci.py --config my.sumocfg --ego ego --d 1.5

The script owns the simulation; sumo_pf only steers the ego after each step.
"""

import argparse

import sumo_pf

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--config", default=None, help="a .sumocfg (default: the bundled urban map)")
p.add_argument("--ego", default="ego", help="ego vehicle id")
p.add_argument("--d", type=float, default=1.5, help="sensor point A ahead of the rear axle [m]")
p.add_argument("--controller", default="offset")
p.add_argument("--end", type=float, default=None, help="stop stepping at this time [s]")
p.add_argument("--libsumo", action="store_true", help="libsumo (in process) instead of TraCI")
p.add_argument("--out", default=None, help="write the per-step log here (.parquet or .csv)")
args = p.parse_args()

if args.libsumo:
    import libsumo as traci
else:
    import traci

config = args.config or str(sumo_pf.bundled_config("urban"))
traci.start(["sumo", "-c", config, "--no-step-log", "true"])  # your own session

steering = sumo_pf.attach(traci, egos=[args.ego], controller=args.controller, d=args.d, end=args.end)
while traci.simulation.getMinExpectedNumber() > 0:
    if args.end is not None and traci.simulation.getTime() >= args.end - 1e-9:
        break
    traci.simulationStep()  # sumo_pf runs after each step (a step listener)
log = steering.to_pandas()  # the per-step log, the same columns as `sumo-pf run --out`
steering.detach()
traci.close()

for s in steering.summaries:
    print(f"{s.veh_id}: rms|e| = {s.rms_e:.3f} m, max|e| = {s.max_abs_e:.3f} m over {s.distance:.0f} m "
          f"({s.end_reason})")
if args.out:
    log.to_parquet(args.out) if args.out.endswith(".parquet") else log.to_csv(args.out, index=False)
    print(f"log: {args.out} ({len(log)} rows)")
