"""``sumo_pf.attach()``: steer egos in a simulation the caller already runs.

::

    import traci, sumo_pf                       # or: import libsumo as traci
    traci.start(["sumo", "-c", "my.sumocfg"])    # the user's own session, any label
    steering = sumo_pf.attach(traci, egos=["ego"], controller="offset", d=1.5)
    while traci.simulation.getMinExpectedNumber() > 0:
        traci.simulationStep()                  # sumo_pf runs after each step (a step listener)
    log = steering.to_pandas()                  # the per-step log, the same columns as `run --out`
    steering.detach()
    traci.close()

The control step (:meth:`sumo_pf.sumo.loop.StepLoop.control`) runs once at attach time
and then after every ``simulationStep`` as a TraCI step listener (``addStepListener``:
traci connections and libsumo both call it from their Python ``simulationStep`` /
``simulation.step``). The poses it sends take effect at the next step. One listener call
per ``simulationStep`` call: step one step at a time (``simulationStep()`` without a
target time), or call :meth:`Steering.control` yourself after a multi-step jump.
Fallback without listeners (``listen=False``): call ``steering.control()`` after each
``simulationStep()``. ``sumo-pf run`` is a user of this same API (:meth:`Steering.run`).
"""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping

from ..core.controllers import Controller
from ..core.params import Gains, GainSchedule, Limits, ParameterError, Vehicle
from ..core.pipeline import LateralPipeline
from ..core.stability import DesignedGains
from ..core.stages import StageConfig
from ..log import LogCollector, LogTee, LogWriter, sumo_columns
from .backend import StepListener, SumoBackend
from .egos import EgoConfig, EgoSelector
from .loop import LoopOptions, StepLoop
from .network import RoadNetwork, load_network
from .overlay import GuiOverlay
from .progress import Progress
from .stats import EgoSummary, RunResult

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["attach", "Steering"]


class _Listener(StepListener):  # type: ignore[misc]
    def __init__(self, steering: "Steering") -> None:
        self.steering = steering

    def step(self, t: float = 0) -> bool:
        if self.steering.detached or self.steering.sim.closed:
            return False  # traci / libsumo drop a listener that returns False
        self.steering._after_step()
        return True


class Steering:
    """Egos steered in a running simulation; made by :func:`attach`.

    ``to_pandas()``: the per-step log so far (columns :data:`sumo_pf.log.SUMO_COLUMNS`);
    ``summaries``: per-ego summaries of the egos that finished; ``result``: the
    :class:`~sumo_pf.sumo.stats.RunResult` (what ``run`` returns); ``detach()``: hand the
    egos back to SUMO and stop steering."""

    def __init__(self, sim: SumoBackend, loop: StepLoop, collector: LogCollector | None,
                 writer: LogWriter | None, stop_when_egos_done: bool = False, listen: bool = True) -> None:
        self.sim = sim
        self.loop = loop
        self._collector = collector
        self._writer = writer
        self.stop_when_egos_done = stop_when_egos_done
        self.stopped = False
        self.detached = False
        self._listener_id: int | None = None
        self._t0 = time.perf_counter()
        self.stopped = loop.finished(stop_when_egos_done)
        if not self.stopped:
            loop.control()
        if listen:
            self._listener_id = sim.add_step_listener(_Listener(self))

    # -- stepping ------------------------------------------------------------------
    def _after_step(self, take_in: bool = True) -> None:
        if self.detached:
            return
        if take_in:  # a step this backend did not make itself
            self.sim.after_step()
        self.loop.steps += 1
        self.stopped = self.loop.finished(self.stop_when_egos_done)
        if not self.stopped:
            self.loop.control()

    def control(self) -> None:
        """The listener's work, for loops without step listeners (``listen=False``): call it
        once after each ``simulationStep()``."""
        if self._listener_id is not None:
            raise ParameterError("this Steering runs as a step listener already; control() is for listen=False")
        self._after_step()

    def run(self, progress: bool = False) -> RunResult:
        """Step the simulation (this backend's own ``step``) until the run is over (see
        :meth:`StepLoop.finished`); the egos still driving end as "simulation ended"."""
        o = self.loop.options
        bar = Progress(self.sim.time, self.loop.dt, o.end, o.progress_interval) if progress else None
        try:
            while not self.stopped:
                self.sim.step()
                if self._listener_id is None:
                    self._after_step(take_in=False)  # sim.step() took the step in
                if bar is not None:
                    bar.update(self.sim.time, len(self.loop.egos), len(self.loop.done))
        finally:
            if bar is not None:
                bar.close()
            self._remove_listener()
            self.loop.finish_all()
            self._close_log()
        return self.result

    def _remove_listener(self) -> None:
        if self._listener_id is not None:
            self.sim.remove_step_listener(self._listener_id)
            self._listener_id = None

    # -- results -------------------------------------------------------------------
    @property
    def egos(self) -> Mapping[str, Any]:
        """The egos being steered now, by id."""
        return self.loop.egos

    @property
    def summaries(self) -> list[EgoSummary]:
        """Per-ego summaries of the egos whose run ended (arrived, removed, detached)."""
        return list(self.loop.done)

    @property
    def result(self) -> RunResult:
        r = self.loop.result(time.perf_counter() - self._t0)
        if self._writer is not None:
            r.rows_written = self._writer.rows_written
        return r

    def to_pandas(self) -> "pd.DataFrame":
        """The per-step log so far: one row per step and ego (SI units, radians)."""
        if self._collector is None:
            raise ParameterError("this Steering keeps no log in memory (keep_log=False); read its out= file")
        return self._collector.to_pandas()

    def unseen(self, ids: Iterable[str]) -> list[str]:
        """Which of ``ids`` never departed."""
        return self.loop.unseen(ids)

    def _close_log(self) -> None:
        if self._writer is not None:
            self._writer.close()

    def detach(self, flush: bool = False) -> RunResult:
        """Stop steering: the listener goes, every ego still steered is handed back to SUMO
        (its speed mode and lane-change mode restored, ``setSpeed(-1)``) and ends as
        "detached". Safe to call twice and after SUMO closed. The poses sent by the last
        control step still apply at the next step.

        With libsumo that step must come before ``libsumo.close()``: libsumo keeps the moved
        vehicles (pointers) in a process-wide table that only the end of a simulation step
        empties (``Helper::postProcessRemoteControl``), not ``close()``. When a vehicle of the
        same id exists at the first step of the process's next libsumo simulation, that step
        uses the freed vehicle: the process crashes (segmentation fault) or the vehicle is
        never inserted (SUMO 1.28, measured). Nothing short of a step clears the table: a
        moveToXY to the current pose, ``setSpeed(-1)`` first, a ``moveTo`` or
        ``simulation.executeMove()`` all leave it pending (measured).
        ``flush=True`` makes that one ``simulationStep`` here (libsumo, with a move
        pending; the simulation advances one step), so the script may close right after."""
        if self.detached:
            return self.result
        self.detached = True
        self._remove_listener()
        if not self.sim.closed:
            for ego in list(self.loop.egos.values()):
                self.sim.release_ego(ego.veh_id, ego.speed_mode, ego.lane_change_mode)
        self.loop.finish_all("detached")
        self._close_log()
        if flush and not self.sim.closed and self.sim.kind == "libsumo" and self.sim.moves_pending:
            self.sim.step()
        return self.result


def attach(sim: Any, egos: Iterable[str] = (), ego_type: str | Iterable[str] = (),
           controller: "str | Controller | None" = None, d: float | None = None, *,
           vehicle: Vehicle | None = None, gains: "Gains | GainSchedule | DesignedGains | None" = None,
           limits: Limits | None = None,
           overrides: Mapping[str, float | str] | None = None, use_params: bool = True,
           network: "RoadNetwork | str | os.PathLike[str] | None" = None,
           out: "str | os.PathLike[str] | None" = None, metadata: Mapping[str, str] | None = None,
           keep_log: bool = True, warn: Callable[[str], None] | None = None,
           pipeline: LateralPipeline = LateralPipeline(), listen: bool = True, overlay: bool = False,
           stop_when_egos_done: bool = False, selector: EgoSelector | None = None,
           stages: StageConfig | None = None,
           options: LoopOptions | None = None, **option_fields: Any) -> Steering:
    """Steer egos in a running simulation ``sim``: the ``traci`` module, a ``traci.Connection``
    (any label), the ``libsumo`` module, or a :class:`~sumo_pf.sumo.backend.SumoBackend`.

    Egos are chosen as in ``sumo-pf run``: ``egos`` (ids), ``ego_type`` (vType ids) and,
    with ``use_params``, every vehicle or vType with a ``sumo_pf.controller`` param.
    ``controller``: a name (built-in or from the ``sumo_pf.controllers`` entry points) or any
    :class:`~sumo_pf.core.controllers.Controller` object; ``d`` [m]: sensor distance ahead of
    the rear axle. Both, and ``overrides`` (route-file param keys), win over route-file
    params; ``vehicle``, ``gains``, ``limits``: the base values the params refine.
    ``network``: the RoadNetwork or its file (default: the simulation's ``net-file``).
    ``out``: stream the log to a .csv/.parquet file; ``keep_log``: keep it for
    :meth:`Steering.to_pandas`. ``warn``: where warnings go (default: logger ``sumo_pf``).
    ``pipeline``: the lateral chain (custom sensor / actuator stages for all egos);
    ``stages``: the egos' steering actuator, sensor and plant models
    (:class:`~sumo_pf.core.stages.StageConfig`; ``sumo_pf.steer_delay`` ... params refine it
    per ego; the log then has :data:`sumo_pf.log.STAGE_COLUMNS`). ``overlay``: draw each ego's
    reference path (polyline) and its points A and D (POIs) in sumo-gui, moved every step.
    ``listen=False``: no step
    listener, call :meth:`Steering.control` after each step. ``stop_when_egos_done``: the
    run counts as over once every ego came and went (:attr:`Steering.stopped`). The other
    keyword arguments are :class:`~sumo_pf.sumo.loop.LoopOptions` fields (longitudinal,
    speed, curve_cap, initial_e, initial_theta, end, write_back, leader_range), or pass
    ``options=LoopOptions(...)``; ``selector=EgoSelector(...)`` replaces egos, ego_type,
    controller, d, vehicle, gains, limits, overrides and use_params.
    """
    backend = SumoBackend.adopt(sim)
    if options is not None and option_fields:
        raise ParameterError("attach(): give options=LoopOptions(...) or its fields as keywords, not both")
    try:
        opts = options if options is not None else LoopOptions(**option_fields)
    except TypeError as exc:
        raise ParameterError(f"attach(): {exc}; the options are the fields of LoopOptions") from None
    base_vehicle = vehicle or Vehicle()
    ov: dict[str, Any] = dict(overrides or {})
    if d is not None:
        ov["d"] = float(d)
    if controller is not None:
        ov["controller"] = controller
    types = frozenset([ego_type] if isinstance(ego_type, str) else ego_type)
    if isinstance(egos, str):
        egos = [egos]
    if selector is None:
        selector = EgoSelector(ids=frozenset(egos), types=types, use_params=use_params,
                               base=EgoConfig(base_vehicle, controller if controller is not None else "offset",
                                              gains or Gains(), limits or Limits(), stages or StageConfig()),
                               overrides=ov)
    else:
        if stages is not None:
            raise ParameterError("attach(): give stages in selector.base (EgoConfig(stages=...)), not both")
        base_vehicle = selector.base.vehicle
    if network is None:
        network = backend.get_option("net-file").split(",")[0]
    if not isinstance(network, RoadNetwork):
        # with SUMO's speeds the paths take lane jogs at the lane's speed where they can;
        # at the paper's constant speed they are the lanes' geometry
        network = load_network(network, base_vehicle, a_lat_max=opts.band_a_lat(selector.base.limits))
    columns = sumo_columns(selector.staged)
    writer = LogWriter(out, columns, metadata) if out is not None else None
    collector = LogCollector(columns) if keep_log else None
    sink = LogTee(writer.append if writer is not None else None, collector)
    try:
        loop = StepLoop(backend, network, selector, opts, sink=sink if sink.sinks else None, warn=warn,
                        pipeline=pipeline, overlay=GuiOverlay(backend) if overlay else None)
        return Steering(backend, loop, collector, writer, stop_when_egos_done=stop_when_egos_done, listen=listen)
    except BaseException:
        if writer is not None:
            writer.close()
        raise


