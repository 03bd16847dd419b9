"""The paper's scenarios through SUMO, on the bundled ``networks/paper`` roads.

The ego departs on the target lane (its centre is the paper path), is placed at
e(0), theta(0) at departure and driven at constant speed (no curve cap, as in the
paper); its reference path is built from the network's lane shapes, so the run
also exercises lane geometry, moveToXY write-back and SUMO's mapping.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.params import Gains, Limits, ParameterError, Scenario, Vehicle
from ..core.simulate import STAGE_FIELDS, SimulationResult
from ..core.stages import StageConfig, describe
from .paper import DURATIONS, PaperRun, paper_cases

__all__ = ["run_paper_sumo", "frame_to_result"]

_FIELDS = ("x", "y", "psi", "s", "e", "theta", "theta0", "kappa", "gamma", "gamma_ff", "gamma_fb", "v")


def frame_to_result(frame: Any, controller: str, veh_id: str = "ego") -> SimulationResult:
    """One ego's rows of a SUMO log as a SimulationResult, time from its first row."""
    g = frame[frame.veh_id == veh_id].sort_values("t")
    if g.empty:
        raise ParameterError(f"the SUMO run logged no rows for {veh_id!r}")
    t = g.t.to_numpy(float)
    data = {k: g[k].to_numpy(float)[:, None] for k in _FIELDS + tuple(f for f in STAGE_FIELDS if f in g)}
    return SimulationResult(t - t[0], (veh_id,), data, meta={"mode": "sumo", "controller": controller})


def run_paper_sumo(
    name: str,
    *,
    controller: str = "offset",
    vehicle: Vehicle = Vehicle(),
    gains: Gains = Gains(),
    limits: Limits = Limits(),
    scenario: Scenario = Scenario(),
    dt: float = 0.01,
    compare: bool = False,
    traci: bool = False,
    stages: StageConfig = StageConfig(),
) -> tuple[Any, list[PaperRun]]:
    """Run a paper scenario in SUMO; returns (reference Path of the first run, runs).

    stages: the ego's steering actuator, sensor and plant (default: the paper's ideal ego)."""
    from ..sumo.egos import EgoConfig, EgoSelector
    from ..sumo.loop import LoopOptions
    from ..sumo.network import load_network
    from ..sumo.scenario import ScenarioFiles, bundled_config
    from ..sumo.run import RunRequest, run_sumo

    road = {"gains": "varying"}.get(name, name)
    if road == "circle" and scenario.rho != Scenario().rho:
        raise ParameterError("the bundled SUMO circle has radius 200 m: drop --rho or use --backend kinematic")
    if scenario.speed > 30.0:
        raise ParameterError("the bundled paper roads' ego type drives at most 30 m/s: lower --speed "
                             "or use --backend kinematic")
    files = ScenarioFiles.from_config(bundled_config(f"paper/{road}"))
    duration = scenario.duration or DURATIONS.get(name, 60.0)
    runs = []
    path = None
    for i, (label, ctrl_name, g) in enumerate(paper_cases(name, controller, gains, vehicle, compare)):
        base = EgoConfig(vehicle, ctrl_name, g, limits, stages)
        overrides = {"controller": ctrl_name, "k1": g.k1, "k2": g.k2, "l": vehicle.l, "d": vehicle.d,
                     "front_overhang": vehicle.front_overhang, "a_lat_max": limits.a_lat_max,
                     "gamma_max": float(np.degrees(vehicle.gamma_max))}
        selector = EgoSelector(ids=frozenset({"ego"}), base=base, overrides=overrides)
        # One step to insert the ego, then ``duration`` of control.
        options = LoopOptions(longitudinal="constant", speed=scenario.speed, curve_cap=False,
                              initial_e=scenario.e0, initial_theta=scenario.theta0,
                              end=duration + 2 * dt + 1e-9)
        req = RunRequest(files, selector, options, backend="traci" if traci else "libsumo", step_length=dt,
                         label=f"paper{i}", stop_when_egos_done=True, measure_safety=True)
        run, frame = run_sumo(req, keep_rows=True, params={"command": "paper", "scenario": name,
                                                          "stages": describe(stages)})
        res = frame_to_result(frame, ctrl_name)
        keep = res.t <= duration + 1e-9
        res = SimulationResult(res.t[keep], res.veh_ids, {k: v[keep] for k, v in res.data.items()}, res.meta)
        # measure_safety keeps SUMO's console in its log and counts its warnings by kind
        tally = getattr(run, "safety", None)
        counts = dict(tally.warnings.counts) if tally is not None else {}
        runs.append(PaperRun(label, ctrl_name, g, res, counts))
        if path is None:
            net = load_network(files.net_file, vehicle, a_lat_max=None)  # the runs' path: constant speed
            path = net.lane_path(files.vehicle_route("ego"), 3).path
    return path, runs

