"""The paper's scenarios (section ``sec:sim_res``) on the kinematic or the SUMO backend."""

from __future__ import annotations

from dataclasses import dataclass

from ..core.controllers import make_controller
from ..core.params import Gains, Limits, ParameterError, Scenario, Vehicle
from ..core.path import Path
from ..core.simulate import InitialState, SimulationResult, simulate_continuous, simulate_sampled
from ..core.stability import k1_recommended

__all__ = ["SCENARIOS", "DURATIONS", "PaperRun", "scenario_path", "paper_cases", "run_paper"]

SCENARIOS: tuple[str, ...] = ("straight", "circle", "varying", "gains")
DURATIONS: dict[str, float] = {"straight": 30.0, "circle": 60.0, "varying": 75.0, "gains": 75.0}
"""Default simulated time [s]: the varying path (4 x 250 m + 500 m) takes 75 s at 20 m/s."""


@dataclass(frozen=True)
class PaperRun:
    """One simulated case: label (column title), controller name, gains, result."""

    label: str
    controller: str
    gains: Gains
    result: SimulationResult


def scenario_path(name: str, scen: Scenario, duration: float) -> Path:
    """The reference path of a scenario, long enough for ``duration`` at scen.speed."""
    reach = scen.speed * duration + 100.0
    if name == "straight":
        return Path.straight(reach)
    if name == "circle":
        return Path.circle(scen.rho, reach)
    if name in ("varying", "gains"):
        straight = max(scen.straight_after, reach - scen.N * scen.s_T)
        return Path.varying_curvature(scen.kappa_max, scen.s_T, scen.N, straight_after=straight)
    raise ParameterError(f"unknown scenario {name!r}: choose one of {', '.join(SCENARIOS)}")


def paper_cases(name: str, controller: str, gains: Gains, vehicle: Vehicle, compare: bool):
    """The runs of a scenario: [(label, controller name, gains)]."""
    if name == "gains":
        # Fig. neg_pos_feedback: k1 = -l/d vs positive feedback k1 = 0.8, k2 = -2.
        return [
            (f"negative feedback k1=-l/d={k1_recommended(vehicle):.3g}, k2={gains.k2:g}",
             "offset", Gains(k1_recommended(vehicle), gains.k2)),
            ("positive feedback k1=0.8, k2=-2", "offset", Gains(0.8, -2.0)),
        ]
    if compare:
        return [("sensor ignored (rear-axle)", "rear-axle", gains),
                ("sensor considered (offset)", "offset", gains)]
    return [(controller, controller, gains)]


def run_paper(
    name: str,
    *,
    controller: str = "offset",
    vehicle: Vehicle = Vehicle(),
    gains: Gains = Gains(),
    limits: Limits = Limits(),
    scenario: Scenario = Scenario(),
    dt: float | None = None,
    compare: bool = False,
) -> tuple[Path, list[PaperRun]]:
    """Run a paper scenario on the kinematic backend; returns the path and the runs.

    dt None: the paper's closed loop in continuous time (gamma = gamma_des at every
    instant, eq. ``steer_angle_track``), logged every 0.01 s; dt [s]: the sampled-data
    loop a SUMO step makes (steering held over each step).
    """
    duration = scenario.duration or DURATIONS.get(name, 60.0)
    path = scenario_path(name, scenario, duration)
    init = InitialState(0.0, scenario.e0, scenario.theta0)
    runs = []
    for label, ctrl_name, g in paper_cases(name, controller, gains, vehicle, compare):
        ctrl = make_controller(ctrl_name, g, limits)
        vid = ctrl_name if name != "gains" else f"k1={g.k1:.3g}"
        if dt is None:
            res = simulate_continuous(path, ctrl, vehicle, scenario.speed, init, duration, veh_id=vid)
        else:
            res = simulate_sampled(path, ctrl, vehicle, scenario.speed, init, duration, dt, veh_ids=[vid])
        runs.append(PaperRun(label, ctrl_name, g, res))
    return path, runs

