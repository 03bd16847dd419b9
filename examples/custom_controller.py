"""Your own lateral controller in SUMO: any object with ``name``, ``uses_path`` and one
vectorised ``steer(obs, vehicle)`` call (the ``sumo_pf.Controller`` protocol).

    python examples/custom_controller.py [--libsumo]

Here a plain proportional law on the sensor point's deviation and yaw error, with the
paper's feedforward, drives the ego of the bundled paper circle from 2 m off its path.
"""

import argparse

import numpy as np

import sumo_pf
from sumo_pf.core.controllers import feedforward, theta0_desired


class ProportionalSteering:
    """gamma = ff(kappa) - k_theta (theta - theta0) - k_e e, clipped to gamma_max [rad]."""

    name = "proportional"
    uses_path = False

    def __init__(self, k_theta: float = 0.8, k_e: float = 0.15) -> None:
        self.k_theta, self.k_e = k_theta, k_e

    def steer(self, obs: sumo_pf.Observation, vehicle: sumo_pf.Vehicle) -> sumo_pf.SteeringCommand:
        ff = feedforward(obs.kappa, vehicle)
        th0 = theta0_desired(obs.kappa, vehicle)
        fb = -self.k_theta * (obs.theta - th0) - self.k_e * obs.e
        gamma = np.clip(ff + fb, -vehicle.gamma_max, vehicle.gamma_max)
        return sumo_pf.SteeringCommand(gamma=gamma, gamma_ff=ff, gamma_fb=fb, theta0=th0)


p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--libsumo", action="store_true")
p.add_argument("--seconds", type=float, default=30.0)
args = p.parse_args()
if args.libsumo:
    import libsumo as traci
else:
    import traci

traci.start(["sumo", "-c", str(sumo_pf.bundled_config("paper/circle")), "--no-step-log", "true"])
# initial_e: the ego is put 2 m right of its path at departure (SUMO notes the jump once)
steering = sumo_pf.attach(traci, egos=["ego"], controller=ProportionalSteering(), d=1.0,
                          initial_e=-2.0, longitudinal="constant", speed=20.0)
while traci.simulation.getTime() < args.seconds:
    traci.simulationStep()
log = steering.to_pandas()
steering.detach()
traci.close()
first, last = log.iloc[0], log.iloc[-1]
print(f"e: {first.e:+.3f} m at t={first.t:.2f} s -> {last.e:+.3f} m at t={last.t:.2f} s "
      f"(controller {steering.summaries[0].controller})")
