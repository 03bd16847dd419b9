"""Watch the controller in sumo-gui: your own TraCI session with the GUI, sumo_pf draws
each ego's reference path (blue polyline) and its sensor point A (red) and foot point D
(green), moved every step.

    python examples/gui_overlay.py [--seconds 60] [--config my.sumocfg --ego ego]
"""

import argparse

import traci

import sumo_pf

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--config", default=None, help="a .sumocfg (default: the bundled urban map)")
p.add_argument("--ego", default="ego")
p.add_argument("--seconds", type=float, default=60.0)
args = p.parse_args()

config = args.config or str(sumo_pf.bundled_config("urban"))
traci.start(["sumo-gui", "-c", config, "--start", "--quit-on-end", "--no-step-log", "true"])
steering = sumo_pf.attach(traci, egos=[args.ego], overlay=True)
drawn = 0
while traci.simulation.getMinExpectedNumber() > 0 and traci.simulation.getTime() < args.seconds:
    traci.simulationStep()
    if steering.egos:
        drawn = max(drawn, sum(i.startswith("sumo_pf.") for i in traci.poi.getIDList()))
steering.detach()
traci.close()
print(f"overlay: up to {drawn} POIs (A and D per ego); egos: "
      + ", ".join(f"{s.veh_id} max|e|={s.max_abs_e:.3f} m" for s in steering.summaries))
