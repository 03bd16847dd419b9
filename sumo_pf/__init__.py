"""sumo_pf: real steering for Eclipse SUMO.

A nonlinear path-following controller whose feedback sensor sits a distance d ahead
of the rear axle (Qin & Li), driving chosen ego vehicles in SUMO. ``sumo_pf.core``
is pure numpy; ``sumo_pf.sumo`` owns every SUMO call; ``sumo_pf.study`` holds the studies
(evaluate, batch, report, the paper's figures); ``sumo_pf.app`` is the CLI.

The public API is listed in ``__all__``; names are imported on first use, so
``import sumo_pf`` stays cheap (no pandas, scipy or libsumo)::

    import traci, sumo_pf
    traci.start(["sumo", "-c", "my.sumocfg"])
    steering = sumo_pf.attach(traci, egos=["ego"], controller="offset", d=1.5)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # attach to a running simulation, and what it returns
    "attach": "sumo_pf.sumo.attach",
    "Steering": "sumo_pf.sumo.attach",
    "RunResult": "sumo_pf.sumo.stats",
    "EgoSummary": "sumo_pf.sumo.stats",
    "SUMO_COLUMNS": "sumo_pf.log",
    "CORE_COLUMNS": "sumo_pf.log",
    "LogWriter": "sumo_pf.log",
    # ego selection and loop options
    "EgoSelector": "sumo_pf.sumo.egos",
    "EgoConfig": "sumo_pf.sumo.egos",
    "LoopOptions": "sumo_pf.sumo.loop",
    "StepLoop": "sumo_pf.sumo.loop",
    "SumoBackend": "sumo_pf.sumo.backend",
    "open_backend": "sumo_pf.sumo.backend",
    "bundled_config": "sumo_pf.sumo.scenario",
    # parameters
    "Vehicle": "sumo_pf.core.params",
    "Gains": "sumo_pf.core.params",
    "Limits": "sumo_pf.core.params",
    "Scenario": "sumo_pf.core.params",
    "ParameterError": "sumo_pf.core.params",
    "Actuator": "sumo_pf.core.params",
    "Sensor": "sumo_pf.core.params",
    "StageConfig": "sumo_pf.core.stages",
    "STAGE_COLUMNS": "sumo_pf.log",
    # controllers and the pipeline
    "Controller": "sumo_pf.core.controllers",
    "Observation": "sumo_pf.core.controllers",
    "SteeringCommand": "sumo_pf.core.controllers",
    "OffsetController": "sumo_pf.core.controllers",
    "RearAxleController": "sumo_pf.core.controllers",
    "LinearController": "sumo_pf.core.controllers",
    "PurePursuitController": "sumo_pf.core.controllers",
    "StanleyController": "sumo_pf.core.controllers",
    "make_controller": "sumo_pf.core.controllers",
    "controller_names": "sumo_pf.core.controllers",
    "observe": "sumo_pf.core.pipeline",
    "LateralPipeline": "sumo_pf.core.pipeline",
    "Stage": "sumo_pf.core.pipeline",
    # paths
    "Path": "sumo_pf.core.path",
    "PathError": "sumo_pf.core.path",
    "load_network": "sumo_pf.sumo.network",
    "RoadNetwork": "sumo_pf.sumo.network",
    # analysis
    "simulate_sampled": "sumo_pf.core.simulate",
    "simulate_continuous": "sumo_pf.core.simulate",
}
#: exported under another name: the controllers' output type (Steering is attach's result)
_RENAMED = {"SteeringCommand": "Steering"}

__all__ = [
    "__version__",
    # attach to a running simulation, and what it returns
    "attach", "Steering", "RunResult", "EgoSummary", "SUMO_COLUMNS", "CORE_COLUMNS", "LogWriter",
    # ego selection, loop options, the SUMO seam
    "EgoSelector", "EgoConfig", "LoopOptions", "StepLoop", "SumoBackend", "open_backend", "bundled_config",
    # parameters
    "Vehicle", "Gains", "Limits", "Scenario", "ParameterError", "Actuator", "Sensor", "StageConfig",
    "STAGE_COLUMNS",
    # controllers and the lateral pipeline
    "Controller", "Observation", "SteeringCommand", "OffsetController", "RearAxleController",
    "LinearController", "PurePursuitController", "StanleyController", "make_controller", "controller_names",
    "observe", "LateralPipeline", "Stage",
    # paths and networks
    "Path", "PathError", "load_network", "RoadNetwork",
    # analysis
    "simulate_sampled", "simulate_continuous",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'sumo_pf' has no attribute {name!r}")
    attr = _RENAMED.get(name, name)
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:  # the same names for type checkers and IDEs
    from .core.controllers import (Controller, LinearController, Observation, OffsetController,
                                   PurePursuitController, RearAxleController, StanleyController,
                                   controller_names, make_controller)
    from .core.controllers import Steering as SteeringCommand
    from .core.params import Gains, Limits, ParameterError, Scenario, Vehicle
    from .core.path import Path, PathError
    from .core.pipeline import LateralPipeline, Stage, observe
    from .core.simulate import simulate_continuous, simulate_sampled
    from .log import CORE_COLUMNS, SUMO_COLUMNS, LogWriter
    from .sumo.attach import Steering, attach
    from .sumo.backend import SumoBackend, open_backend
    from .sumo.egos import EgoConfig, EgoSelector
    from .sumo.loop import LoopOptions, StepLoop
    from .sumo.network import RoadNetwork, load_network
    from .sumo.scenario import bundled_config
    from .sumo.stats import EgoSummary, RunResult
