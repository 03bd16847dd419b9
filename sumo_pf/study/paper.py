"""The paper's scenarios (section ``sec:sim_res``) on the kinematic or the SUMO backend."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Mapping

import numpy as np

from ..core.controllers import make_controller
from ..core.dynamics import make_plant
from ..core.params import Actuator, Gains, Limits, ParameterError, Scenario, Sensor, Vehicle
from ..core.path import Path
from ..core.simulate import InitialState, SimulationResult, simulate_continuous, simulate_sampled
from ..core.stability import k1_recommended

__all__ = ["SCENARIOS", "DURATIONS", "PaperRun", "scenario_path", "paper_cases", "run_paper",
           "NOISE_SIGMAS_DEG", "noise_study", "plot_noise", "sumo_warning_line"]

SCENARIOS: tuple[str, ...] = ("straight", "circle", "varying", "gains")
DURATIONS: dict[str, float] = {"straight": 30.0, "circle": 60.0, "varying": 75.0, "gains": 75.0}
"""Default simulated time [s]: the varying path (4 x 250 m + 500 m) takes 75 s at 20 m/s."""


@dataclass(frozen=True)
class PaperRun:
    """One simulated case: label (column title), controller name, gains, result;
    sumo_warnings: SUMO's warnings of the run counted by kind (SUMO backend only; they are
    kept in SUMO's log, off the terminal)."""

    label: str
    controller: str
    gains: Gains
    result: SimulationResult
    sumo_warnings: Mapping[str, int] = field(default_factory=dict)


def sumo_warning_line(runs: "list[PaperRun]") -> str | None:
    """One line counting SUMO's warnings over ``runs`` by kind (None: there were none).

    On the paper roads they come from the e(0) = -10 m start: SUMO maps the ego's pose onto
    the one lane, so 10 m off it the lane position jumps between polyline segments and SUMO
    reads an implied speed; at constant speed SUMO's reading of the speed is not used."""
    counts: dict[str, int] = {}
    for run in runs:
        for kind, n in run.sumo_warnings.items():
            counts[kind] = counts.get(kind, 0) + n
    if not counts:
        return None
    kinds = ", ".join(f"{n} x {k}" for k, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))
    return f"SUMO warnings (in its log, not shown one by one): {kinds}"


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
    actuator: Actuator = Actuator(),
    sensor: Sensor = Sensor(),
    plant: str = "kinematic",
) -> tuple[Path, list[PaperRun]]:
    """Run a paper scenario on the kinematic backend; returns the path and the runs.

    dt None: the paper's closed loop in continuous time (gamma = gamma_des at every
    instant, eq. ``steer_angle_track``), logged every 0.01 s; dt [s]: the sampled-data
    loop a SUMO step makes (steering held over each step), through the sensor, the
    actuator and the plant given (defaults: ideal sensor and actuator, the kinematic
    plant; anything else needs dt).
    """
    staged = not (actuator.ideal and sensor.ideal and plant == "kinematic")
    if staged and dt is None:
        raise ParameterError("a sensor, actuator or dynamic plant model needs the sampled-data "
                             "loop: give --dt (e.g. --dt 0.01)")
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
            res = simulate_sampled(path, ctrl, vehicle, scenario.speed, init, duration, dt,
                                   veh_ids=[vid], actuator=actuator, sensor=sensor,
                                   plant=make_plant(plant, vehicle))
        runs.append(PaperRun(label, ctrl_name, g, res))
    return path, runs



NOISE_SIGMAS_DEG: tuple[float, ...] = (0.0, 0.1, 0.2, 0.5, 1.0)
"""Heading-noise standard deviations [deg] of ``paper noise``."""


def noise_study(
    sigmas_deg=NOISE_SIGMAS_DEG,
    controllers=("offset", "rear-axle-transformed"),
    *,
    vehicle: Vehicle = Vehicle(),
    gains: Gains = Gains(),
    limits: Limits = Limits(),
    scenario: Scenario = Scenario(),
    dt: float = 0.01,
    sensor: Sensor = Sensor(),
    actuator: Actuator = Actuator(),
    plant: str = "kinematic",
    realisations: int = 4,
    skip: float = 5.0,
    backend: str = "kinematic",
    traci: bool = False,
) -> list[dict]:
    """The paper's motivation measured: on the varying road, starting on the path,
    rms e [m] (at A, true) and rms steering rate [deg/s] (of the applied angle) for
    each controller against the heading-noise sigma of a lane sensor at A (a sample
    every step, white). ``realisations`` egos with independent noise (kinematic: run
    together; sumo: one SUMO run each, sensor seeds seed, seed + 1, ...); the rms is
    over them and over t >= skip [s]. Rows: controller, sigma_deg, rms_e_m,
    rms_rate_deg_s, late_max_abs_e_m.
    """
    if backend not in ("kinematic", "sumo"):
        raise ParameterError(f"backend must be kinematic or sumo, got {backend!r}")
    duration = scenario.duration or DURATIONS["varying"]
    path = scenario_path("varying", scenario, duration)
    inits = [InitialState(0.0, 0.0, 0.0)] * realisations
    rows = []
    for name in controllers:
        ctrl = make_controller(name, gains, limits)
        for sig in sigmas_deg:
            sens = replace(sensor, noise_heading=math.radians(float(sig)))
            if backend == "sumo":
                e, rate = _noise_runs_sumo(name, vehicle, gains, limits, scenario, dt, sens, actuator, plant,
                                           realisations, skip, traci)
            else:
                res = simulate_sampled(path, ctrl, vehicle, scenario.speed, inits, duration, dt,
                                       veh_ids=[f"{name}-{i}" for i in range(realisations)],
                                       actuator=actuator, sensor=sens, plant=make_plant(plant, vehicle))
                late = res.t >= skip
                e = res["e"][late]
                rate = np.diff(res["gamma"], axis=0)[late[1:]] / dt
            rows.append({"controller": name, "sigma_deg": float(sig),
                         "rms_e_m": float(np.sqrt(np.mean(e**2))),
                         "rms_rate_deg_s": float(np.degrees(np.sqrt(np.mean(rate**2)))),
                         "late_max_abs_e_m": float(np.abs(e).max())})
    return rows


def _noise_runs_sumo(name: str, vehicle: Vehicle, gains: Gains, limits: Limits, scenario: Scenario, dt: float,
                     sensor: Sensor, actuator: Actuator, plant: str, realisations: int, skip: float,
                     traci: bool) -> tuple[np.ndarray, np.ndarray]:
    """(e [m], steering rate [rad/s]) after ``skip`` of ``realisations`` SUMO runs of the
    varying road, one per sensor seed (the ego's id is the same in each)."""
    from ..core.stages import StageConfig
    from .paper_sumo import run_paper_sumo

    es, rates = [], []
    scenario = replace(scenario, e0=0.0, theta0=0.0)  # starting on the path, as the kinematic study
    for i in range(realisations):
        stages = StageConfig(actuator, replace(sensor, seed=sensor.seed + i), plant)
        _, runs = run_paper_sumo("varying", controller=name, vehicle=vehicle, gains=gains, limits=limits,
                                 scenario=scenario, dt=dt, traci=traci, stages=stages)
        res = runs[0].result
        late = res.t >= skip
        es.append(res["e"][late])
        rates.append(np.diff(res["gamma"], axis=0)[late[1:]] / dt)
    return np.concatenate(es), np.concatenate(rates)


def plot_noise(rows: list[dict], file: str, title: str = "") -> None:
    """rms e and rms steering rate against heading-noise sigma, one line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for name in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == name]
        sig = [r["sigma_deg"] for r in rs]
        axes[0].plot(sig, [100 * r["rms_e_m"] for r in rs], "o-", label=name)
        axes[1].plot(sig, [r["rms_rate_deg_s"] for r in rs], "o-", label=name)
    axes[0].set_ylabel("rms lateral deviation e at A [cm]")
    axes[1].set_ylabel("rms steering rate [deg/s]")
    for ax in axes:
        ax.set_xlabel("heading noise sigma [deg]")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(title or "Heading noise on the varying road")
    fig.savefig(file, dpi=120)
    plt.close(fig)
