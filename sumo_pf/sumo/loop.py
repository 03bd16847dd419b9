"""The step loop: SUMO's lateral model replaced by a path-following controller for egos.

Each control step (after a SUMO step, before the next) for the egos, all at once: admit
the departed egos (:mod:`~sumo_pf.sumo.egos`), end those that left; read their state
(one subscription), choose their speeds (:mod:`~sumo_pf.sumo.longitudinal` plus the
curve cap), run the lateral pipeline (:mod:`sumo_pf.core.pipeline`: ONE warm-started
projection for all egos, one controller call per (controller, vehicle) group, the exact
arc with gamma held), log (the sink gets one mapping column -> array per step, columns
:data:`sumo_pf.log.SUMO_COLUMNS`), accumulate statistics (:mod:`~sumo_pf.sumo.stats`)
and write the poses back (:mod:`~sumo_pf.sumo.writeback`). All other traffic stays
SUMO's. With sensor/actuator/plant models on (:class:`~sumo_pf.core.stages.StageSet`,
per-ego parameters from :class:`~sumo_pf.sumo.egos.EgoConfig`), each ego's stage state is
stored in its record when the set of egos changes and joined again after, and the log
gets :data:`sumo_pf.log.STAGE_COLUMNS`. The integrated state is the truth; SUMO's reading of the written pose is logged
beside it (``lane_id``, ``lane_lat``). At the route end the ego is removed as *arrived*; an ego
that stood still longer than SUMO's ``--time-to-teleport`` is handed back to SUMO as *stuck*
(:mod:`~sumo_pf.sumo.watchdog`), as SUMO would teleport one of its own cars.

Up to :data:`SMALL_MAX` egos (ideal stages, laws with a float form ``steer_one``) the step runs
ego by ego on Python floats (:meth:`StepLoop._steer_floats`: numpy's per-call cost dominates
there), more egos on arrays; both give the same trajectories (tests/test_small_step.py). A
path swapped mid-run re-enters the step through :meth:`StepLoop.rebuild`.

:meth:`StepLoop.control` is the control step alone (what :func:`sumo_pf.attach` runs
after each of the user's ``simulationStep`` calls); :meth:`StepLoop.step` is control
then one SUMO step; :meth:`StepLoop.run` steps to the end.
"""

from __future__ import annotations

import logging
import math
import time
from bisect import bisect_right
from dataclasses import dataclass
from functools import partial
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from ..core.params import Limits, ParameterError
from ..core.model import step_exact_one, wrap_angle_one
from ..core.pipeline import V_OBS_MIN, LateralPipeline, PipelineState, project
from ..core.projection import warm_project_one
from ..core.speed import speed_envelope
from ..core.stages import StageSet
from ..log import sumo_columns
from .backend import LANE_CHANGE_MODE_STRATEGIC, SumoBackend
from .egos import Ego, EgoConfig, EgoRegistry, EgoSelector, NotDriven, PARAM_PREFIX
from .lanechange import LaneChanger, LaneChangeOptions
from .longitudinal import LONGITUDINAL_MODES, SpeedCaps, SpeedsFloats, SumoDriverSpeed, make_longitudinal
from .network import RoadNetwork
from .overlay import GuiOverlay
from .progress import Progress
from .stats import EgoSummary, RunResult, TrackStats, not_driven, summarise
from .watchdog import HALTING_SPEED, WAIT_ACCEL_FRACTION, stuck_message, time_to_teleport, wait_limit
from .writeback import FREE_MATCH_MAX_E, WRITE_BACK_MODES, WriteBack

__all__ = ["EgoConfig", "EgoSelector", "LoopOptions", "EgoSummary", "RunResult", "StepLoop",
           "PARAM_PREFIX", "WRITE_BACK_MODES", "FREE_MATCH_MAX_E", "speed_envelope"]

_log = logging.getLogger(__name__)

Sink = Callable[[Mapping[str, object]], None]

#: Up to this many egos (with ideal stages and controllers that have a float law,
#: ``steer_one``) the step runs on Python floats (:meth:`StepLoop._steer_floats`); numpy's
#: per-call cost dominates there. More egos: the vectorised step. The ONE threshold of the
#: step: every part (tracker, lane pieces, copy lead, write-back) follows it
#: (``EgoArrays.floats``). Both give the same trajectories (tests/test_small_step.py).
#: Crossover measured on the straight road of tools/bench.py (us per ego and step with
#: SUMO's, floats / numpy): SUMO's driver 16 egos 249 / 324, 32: 198 / 254, 64: 187 / 186;
#: constant speed with a log 16: 265 / 305, 32: 184 / 185, 48: 149 / 129.
SMALL_MAX = 32


@dataclass(frozen=True)
class LoopOptions:
    """Loop behaviour.

    longitudinal: "sumo" (SUMO's own car-following speed: leader and red lights, via
    the vType's model) or "constant" (``speed`` [m/s], the paper); curve_cap: keep
    v <= sqrt(a_lat_max/|kappa|) with a braking preview; initial_e / initial_theta:
    move each ego to this lateral deviation [m] / yaw error [rad] at departure;
    end: stop at this simulation time [s] (None: when SUMO has nothing left);
    write_back: "auto" or "route" (:mod:`sumo_pf.sumo.writeback`); leader_range [m]:
    how far ahead SUMO mode looks for leaders and lights; progress: a bar on a
    terminal, else (a log) an INFO record every ``progress_interval`` [s] of simulated time;
    lane_change: "sumo" (the path re-planned when SUMO's lane-change model wants another
    lane, :mod:`~sumo_pf.sumo.lanechange`) or "none" (the route's lanes only);
    lane_change_cooperate: the route plan's own changes led by SUMO's strategic model (one blend
    per lane, started when SUMO says the lane is free; the copies keep strategic changes in their
    lane-change mode, so SUMO adapts their speed and its followers let them in; False: the
    route plan's blends as planned, lane-change mode 0); ease_jogs:
    with SUMO's speeds, lane paths take lane jogs at the lane's speed within the lane
    (:class:`~sumo_pf.core.reference.SpeedBand`; False: on the centre lines, as at constant speed).
    """

    longitudinal: str = "sumo"
    speed: float | None = None
    curve_cap: bool = True
    initial_e: float | None = None
    initial_theta: float = 0.0
    end: float | None = None
    write_back: str = "auto"
    leader_range: float = 150.0
    progress: bool = False
    progress_interval: float = 10.0
    lane_change: str = "none"
    lane_change_cooperate: bool = True
    ease_jogs: bool = True

    def __post_init__(self) -> None:
        WriteBack(self.write_back)  # validates
        LaneChangeOptions(self.lane_change, cooperate=self.lane_change_cooperate)  # validates
        if self.longitudinal not in LONGITUDINAL_MODES:
            raise ParameterError("longitudinal must be 'sumo' or 'constant'")
        if self.longitudinal == "constant" and (self.speed is None or self.speed <= 0):
            raise ParameterError("constant longitudinal mode needs speed > 0 m/s (the paper assumes V > 0)")
        if not self.progress_interval > 0:
            raise ParameterError(f"progress_interval must be > 0 s, got {self.progress_interval!r}")

    def band_a_lat(self, limits: Limits) -> float | None:
        """The lateral acceleration [m/s^2] the lane paths take lane jogs at (``RoadNetwork``'s
        ``a_lat_max``): the egos' limit where SUMO sets the speeds and ``ease_jogs``, else None."""
        return limits.a_lat_max if self.ease_jogs and self.longitudinal != "constant" else None


class StepLoop:
    """Drives egos in a running SUMO simulation, composed of the parts named in the module
    docstring. ``sink`` receives one mapping column -> array per step (all egos), e.g. a
    :class:`~sumo_pf.log.LogWriter`'s ``append``; ``warn`` gets each warning (default: the
    ``sumo_pf`` logger); ``pipeline``: the lateral chain (sensor / actuator stages);
    ``overlay``: draws paths, A and D in sumo-gui (:mod:`~sumo_pf.sumo.overlay`)."""

    def __init__(self, sim: SumoBackend, network: RoadNetwork, selector: EgoSelector,
                 options: LoopOptions = LoopOptions(), sink: Sink | None = None,
                 warn: Callable[[str], None] | None = None, vectorised: bool = True,
                 pipeline: LateralPipeline = LateralPipeline(), overlay: GuiOverlay | None = None) -> None:
        if not vectorised:
            raise ParameterError("the per-ego reference loop moved to tests/reference_loop.py; "
                                 "StepLoop has one (vectorised) step")
        self.sim = sim
        self.network = network
        self.selector = selector
        self.options = options
        self.sink = sink
        self.pipeline = pipeline
        self.overlay = overlay
        self._warn_fn = warn or (lambda m: _log.warning("%s", m))
        self.dt = sim.step_length
        self.longitudinal = make_longitudinal(options.longitudinal, options.speed, options.leader_range, sim)
        self.writeback = WriteBack(options.write_back)
        self.registry = EgoRegistry(sim, network, selector, self.longitudinal, SpeedCaps(), options.curve_cap,
                                    options.initial_e, options.initial_theta, warn=self.warn)
        lc = LaneChangeOptions(options.lane_change, cooperate=options.lane_change_cooperate)
        # (mode "none" too: the route plan's own changes are led by SUMO's strategic model)
        self.lane_changer = LaneChanger(network, lc) if lc.mode == "sumo" or lc.cooperate else None
        self.done: list[EgoSummary] = []
        self.warnings: list[str] = []
        self.steps = 0
        self._t_last = 0.0  # last control time [s], for summaries after SUMO is gone
        self._stats: TrackStats | None = None
        self._pstate: PipelineState | None = None
        self._stages: StageSet | None = None
        self._stages_for: object = None  # the EgoArrays the stages were built for
        #: the log's columns: :data:`~sumo_pf.log.SUMO_COLUMNS`, plus the stage columns
        #: when the selector turns a sensor/actuator/plant model on
        self._log_stages = selector.staged
        self.small_max = SMALL_MAX
        self._plan_for: object = None  # the EgoArrays the float step's plan was made for
        self._plan: _FloatPlan | None = None
        self.columns = sumo_columns(self._log_stages)
        self._warned_columns = False
        #: the stuck-ego watchdog (:mod:`~sumo_pf.sumo.watchdog`): SUMO's --time-to-teleport of this
        #: run [s] and the most steps an ego may stand still in a row (None: SUMO never teleports).
        #: With SUMO's driver the copy is written a step ahead of the ego and stands a step before it
        #: (SUMO's count for the copy leads the ego's by one): one step less, so that the vehicle
        #: is SUMO's again in the step SUMO would teleport it
        self.time_to_teleport = time_to_teleport(sim)
        limit = wait_limit(self.time_to_teleport, self.dt)
        ahead = 1 if isinstance(self.longitudinal, SumoDriverSpeed) else 0
        self.wait_limit = None if limit is None else max(limit - ahead, 0)
        self._wait_ahead = ahead

    @property
    def small_max(self) -> int:
        """Largest ego count of the float step (0: always the vectorised one): ONE threshold for
        every part of the step (projection, speeds' tables, copy lead, write-back), handed down
        with the set of egos (``EgoArrays.floats``)."""
        return self.registry.float_max

    @small_max.setter
    def small_max(self, n: int) -> None:
        self.registry.float_max = int(n)
        self._sync_out()  # the next step lays the egos out again with the new choice

    @property
    def egos(self) -> Mapping[str, Ego]:
        """The active egos by id."""
        return self.registry.active

    def warn(self, msg: str) -> None:
        self.warnings.append(msg)
        self._warn_fn(msg)

    def unseen(self, ids: Iterable[str]) -> list[str]:
        """Which of ``ids`` never departed (for a clear error after the run)."""
        return self.registry.unseen(list(ids))

    # -- egos coming and going ---------------------------------------------------
    def _sync_out(self) -> None:
        """Store the arrays' state in the Ego records before the set of egos changes."""
        arrays = self.registry.drop_arrays()
        if arrays is not None and self._stats is not None:
            arrays.store(self._stats.per_ego())
        if arrays is not None and self._stages is not None and self._stages_for is arrays:
            for ego, st in zip(arrays.egos, self._stages.split()):
                ego.stage_state = st
        self._stats = None
        self._pstate = None
        self._stages = None
        self._stages_for = None

    def rebuild(self) -> None:
        """Call after changing an active ego's path (or another per-ego constant) mid-run,
        e.g. a lane change's new LanePath with its ``s`` on it: the step's state goes back
        into the Ego records and the arrays, statistics, stages and the float step's plan
        are made again from them at the next step (the projection starts there from the
        ego's ``s``: set it on the new path)."""
        self._sync_out()

    def _admit(self, veh_id: str) -> None:
        # the arrays' state is stored (and the arrays, statistics and plan made again next
        # step) only when an ego comes: most departures in real traffic are SUMO's own cars
        try:
            ego = self.registry.admit(veh_id, before=self._sync_out)
        except NotDriven as nd:
            self.warn(f"ego {veh_id} is left to SUMO (not steered): {nd.reason}")
            self.done.append(not_driven(veh_id, nd.controller, nd.reason, self.sim.time))
            return
        if ego is not None:
            if not ego.cfg.stages.ideal and not self._log_stages and not self._warned_columns:
                self._warned_columns = True
                self.warn(f"ego {veh_id} has sensor/actuator/plant models from its route-file params; "
                          "the log has no gamma_cmd/e_meas columns unless the command line turns a stage "
                          "on too (e.g. --steer-delay)")
            if self.overlay is not None:
                self.overlay.add(ego)
            if self.lane_changer is not None and self.lane_changer.options.cooperate:
                # SUMO's LC2013 keeps the copy's strategic wish: its speed adaptation and the
                # target lane's cooperation for the route plan's changes (lanechange.py)
                self.sim.set_lane_change_mode(veh_id, LANE_CHANGE_MODE_STRATEGIC)
            _log.info("t=%.2f s: ego %s steered (controller %s, d=%.3g m)", self.sim.time, veh_id,
                      ego.controller_label, ego.cfg.vehicle.d)

    def _finish(self, veh_id: str, reason: str, completed: bool) -> None:
        self._sync_out()
        ego = self.registry.remove(veh_id)
        if ego is None:
            return
        self.longitudinal.forget(veh_id)
        if self.lane_changer is not None:
            self.lane_changer.forget(veh_id)
        if not completed and not self.sim.closed:  # SUMO gets the vehicle back as one of its own
            self.registry.hand_back(ego)
        cov = ego.lane_path.route_coverage(ego.s0, ego.s, ego.cfg.vehicle, before=ego.cov_before)
        if self.overlay is not None:
            self.overlay.remove(veh_id)
        self.done.append(summarise(ego.veh_id, ego.controller_label, ego.stats, ego.distance, completed, reason,
                                   ego.depart_time, self._t_last if self.sim.closed else self.sim.time, cov,
                                   gains=ego.gains_label))
        _log.info("t=%.2f s: ego %s done (%s)", self.done[-1].end_time, veh_id, reason)

    def finish_all(self, reason: str = "simulation ended") -> None:
        """End every active ego's run (not completed)."""
        for vid in list(self.registry.active):
            self._finish(vid, reason, False)

    # -- the step ----------------------------------------------------------------
    def control(self) -> None:
        """The control step at the current time: admissions and ends, then every ego's
        speed, steering and pose for the next SUMO step."""
        sim = self.sim
        for vid in sim.departed_ids():
            if vid not in self.registry.seen:
                self._admit(vid)
        active = self.registry.active
        if active:
            teleported_l = sim.starting_teleport_ids()
            colliding_l = sim.colliding_ids()
            # An ego no longer in the network has left it, whatever removed it (teleport,
            # collision, another TraCI client, SUMO itself); getIDList is live, unlike the
            # subscription results, which are those of the last step. (The egos less the
            # ids listed: no set of every vehicle's id built per step.)
            gone = set(active).difference(sim.vehicle_ids())
            if teleported_l or colliding_l or gone:
                teleported, colliding = set(teleported_l), set(colliding_l)
                arrived = set(sim.arrived_ids())
                for vid in list(active):
                    if vid in teleported or vid in colliding or vid in gone:
                        reason = ("teleported" if vid in teleported else "collision" if vid in colliding
                                  else "arrived" if vid in arrived else "removed by SUMO")
                        if reason != "arrived":
                            self.warn(f"ego {vid} {reason} at t={sim.time:.2f} s; its run ends, the others go on")
                        self._finish(vid, reason, reason == "arrived")
        if self.registry.active and self.lane_changer is not None:
            self._change_lanes()
        if self.registry.active:
            self._steer()

    def _change_lanes(self) -> None:
        """Re-plan the paths of the egos SUMO's lane-change model wants on another lane (a real
        jump of the path: the arrays are rebuilt and each projection re-admitted on the new one)."""
        assert self.lane_changer is not None
        plans = self.lane_changer.plans(self.sim, self.registry.arrays(), self.sim.time)
        if not plans:
            return
        self.rebuild()  # state stored; arrays, stats and the float plan made again next step
        for p in plans:
            ego = self.registry.replan(p.veh_id, p.lane_path, p.s, p.s_cut)
            if self.overlay is not None:
                self.overlay.remove(p.veh_id)
                self.overlay.add(ego)
            if p.kind == "postpone":
                _log.info("t=%.2f s: ego %s waits for a gap on lane %d of %s", self.sim.time, p.veh_id,
                          p.target_lane, p.edge_id)
            else:
                _log.info("t=%.2f s: ego %s changes to lane %d of %s (%s)", self.sim.time, p.veh_id, p.target_lane,
                          p.edge_id, ", ".join(p.wish.reasons))

    def step(self) -> None:
        """One control step for every ego, then one SUMO step."""
        self.control()
        self.sim.step()
        self.steps += 1

    def _small_plan(self, b: Any) -> "_FloatPlan | None":
        """The float step's constants for ``b`` when it serves b (few egos, ideal stages,
        float laws), else None; made once per set of egos (a swapped path comes as a new
        set: the plan is made again)."""
        if self._plan_for is b:
            return self._plan
        plan = None
        if (b.floats and len(b) and self._stages is None and self.pipeline.sensor is None
                and self.pipeline.actuator is None and self.overlay is None
                and all(callable(getattr(g.controller, "steer_one", None)) for g in b.groups)):
            plan = _FloatPlan(b)
        self._plan_for, self._plan = b, plan
        return plan

    def _steer(self) -> None:
        sim, dt, t = self.sim, self.dt, self.sim.time
        self._t_last = t
        b = self.registry.arrays()
        if self._stats is None:
            self._stats = TrackStats([e.stats for e in b.egos])
        if self._pstate is None:
            self._pstate = self.pipeline.reset(len(b))
        if self._stages_for is not b:
            self._stages_for = b
            self._stages = None
            if any(not e.cfg.stages.ideal for e in b.egos):
                self._stages = StageSet([e.cfg.stages for e in b.egos], [e.cfg.vehicle for e in b.egos], b.ids,
                                        [e.stage_state for e in b.egos], b.x, b.y, b.psi, b.s)
        n = len(b)
        plan = self._small_plan(b)
        if plan is not None:  # of the subscription it needs only the lanes (values as ego_states reads them)
            self._steer_floats(b, plan, sim.ego_lanes(b.ids), t, dt)
            return
        states = sim.ego_states(b.ids)
        ps = b.ps
        floats = b.floats  # the loop's choice for the tracker too (few egos with stages)
        foot = project(ps, b.pid, b.x, b.y, b.s, b.v * dt, b.g, floats)  # b.v * dt: the last step's distance

        def locate(sel: np.ndarray, x: np.ndarray, y: np.ndarray, s_guess: np.ndarray):
            """Measured poses of egos ``sel`` projected on their own paths (pose sensors)."""
            f = project(ps, b.pid[sel], x, y, s_guess, 0.0, b.g[sel], floats)
            return f.s, f.e, f.psi_path, f.kappa
        s, e = foot.s, foot.e
        if self.overlay is not None:
            self.overlay.update(b.ids, b.x, b.y, foot.x, foot.y)
        L = ps.length[b.pid]
        arr = (s + b.b_ahead >= L - 0.05) | (s >= L - 1e-6)
        pol = self.longitudinal
        if pol.arrive_early:  # a move past the route's end would read as a braking in SUMO
            arr |= s + b.b_ahead + (2.0 * b.v + 3.0 * b.accel * dt) * dt >= L - 0.05  # step + copy lead
        arrived: list[str] = []

        def remove(i: int) -> None:
            sim.remove(b.ids[i], "arrived")
            arrived.append(b.ids[i])

        v_pre = pol.speeds(sim, b.speed_inputs(states.lane_id, states.lane_pos), dt, arr, remove)
        if pol.gentle_cap:  # the path's envelope brakes at most at decel; SUMO's own choice as it is
            v_env = SpeedCaps.cap(np.full(n, np.inf), b.env, b.env_shift, ps, s, foot.g)
            for i in np.flatnonzero((v_env < v_pre) & (v_env < b.v)).tolist():  # the cap would slow it
                if pol.holds_speed(b.ids[i]):  # SUMO's driver goes on over a yellow light: not before the line
                    v_env[i] = max(float(v_env[i]), float(b.v[i]))
            v_next = np.minimum(v_pre, np.maximum(v_env, b.v - b.decel * dt))
        else:
            v_next = SpeedCaps.cap(v_pre, b.env, b.env_shift, ps, s, foot.g)
        dist = v_next * dt
        stuck: list[int] = []
        if self.wait_limit is not None:  # SUMO's waiting-time count (watchdog module), on the ego's own speed
            w0 = b.wait  # standing: at most 0.1 m/s and not accelerating by more than accel/2
            halt = v_next <= np.minimum(b.v + b.accel * (WAIT_ACCEL_FRACTION * dt), HALTING_SPEED)
            wait = (w0 + 1.0) * halt
            if wait.max() > self.wait_limit or w0.min() < 0:
                for i in np.flatnonzero((wait > self.wait_limit) | (w0 < 0)).tolist():
                    wait[i] = self._waited(b.ids[i], bool(halt[i]), float(wait[i]), float(w0[i]), stuck, i)
                if stuck:  # no pose written for it: SUMO moves (and may teleport) it in this step
                    arr = arr.copy()
                    arr[stuck] = True
        out = self.pipeline.step(self._pstate, b.groups, b.x, b.y, b.psi, v_next, foot, dist, b.l, b.d, t, dt,
                                 stages=self._stages, locate=locate if self._stages is not None else None)
        st, gamma = out.steering, out.gamma
        keep = ~arr if arr.any() else None
        # statistics and log at time t (state before the step)
        lane_dev, path_dev = b.lane_true(s, path=self.sink is not None)  # path_dev: a log column only
        self._stats.update(e, out.obs.theta, st.theta0, b.v, b.last_gamma, gamma, b.l, dt, keep, lane_dev, v_next)
        if self.sink is not None and (keep is None or keep.any()):
            assert path_dev is not None  # computed whenever there is a sink
            row = {"t": np.full(n, t), "veh_id": b.ids_arr, "x": b.x, "y": b.y, "psi": b.psi,
                   "s": s + b.s_offset, "e": e,
                   "theta": out.obs.theta, "theta0": st.theta0, "kappa": foot.kappa, "gamma": gamma,
                   "gamma_ff": st.gamma_ff, "gamma_fb": st.gamma_fb, "v": b.v,
                   "lane_id": np.asarray(states.lane_id), "lane_lat": states.lateral_offset,
                   "lane_dev": lane_dev, "path_dev": path_dev}
            if self._log_stages:
                seen = out.seen if out.seen is not None else out.obs
                row.update(gamma_cmd=st.gamma, e_meas=seen.e, theta_meas=seen.theta, kappa_meas=seen.kappa)
            self.sink({c: (row[c] if keep is None else row[c][keep]) for c in self.columns})
        # write-back of the pose after the step (SUMO's copy ahead of it by ``lead``), then the new state
        lead = pol.copy_lead(b.ids, v_next)
        x1, y1, psi1 = out.x1, out.y1, out.psi1
        if lead is not None:  # on along the arc of the path's curvature
            lead = np.minimum(lead, np.maximum(L - 0.05 - (s + b.b_ahead + dist), 0.0))
            turn = foot.kappa * lead
            x1, y1 = x1 + lead * np.cos(psi1 + 0.5 * turn), y1 + lead * np.sin(psi1 + 0.5 * turn)
            psi1 = psi1 + turn
        ahead = s + b.b_ahead if lead is None else s + b.b_ahead + lead
        pj = b.piece_index(ahead)
        kr, mt = self.writeback.match(b.piece_unique[pj], np.abs(e), L - ahead, dist)
        if keep is None:  # every ego (no copies)
            ids, pjk, lanes_now = b.ids, pj.tolist(), list(states.lane_id)
            wv, wx, wy, wpsi, wrtb, wd, wkr, wmt = v_next, x1, y1, psi1, b.rtb, b.d, kr, mt
        else:
            ik = np.flatnonzero(keep)
            ids = [b.ids[i] for i in ik.tolist()]
            pjk = pj[ik].tolist()
            lanes_now = [states.lane_id[i] for i in ik.tolist()]
            wv, wx, wy, wpsi, wrtb, wd, wkr, wmt = (v_next[ik], x1[ik], y1[ik], psi1[ik], b.rtb[ik],
                                                    b.d[ik], kr[ik], mt[ik])
        self.writeback.write(sim, ids, wv, [b.piece_edge[j] for j in pjk], [b.piece_lane[j] for j in pjk],
                             wx, wy, wpsi, wrtb, wd, wkr, wmt, send=partial(pol.send, sim, lanes_now=lanes_now))
        if keep is None:
            b.x, b.y, b.psi, b.v, b.last_gamma = out.x1, out.y1, out.psi1, v_next, gamma
            b.distance = b.distance + dist
        else:
            b.x, b.y, b.psi = (np.where(keep, out.x1, b.x), np.where(keep, out.y1, b.y),
                               np.where(keep, out.psi1, b.psi))
            b.v, b.last_gamma = np.where(keep, v_next, b.v), np.where(keep, gamma, b.last_gamma)
            b.distance = np.where(keep, b.distance + dist, b.distance)
        b.s, b.g = s, foot.g
        if self.wait_limit is not None:
            b.wait = wait
        for vid in arrived:
            self._finish(vid, "arrived", True)
        for i in stuck:
            if b.ids[i] not in arrived:
                self._stuck(b.ids[i], float(wait[i]), states.lane_id[i], float(states.lane_pos[i]),
                            float(b.x[i]), float(b.y[i]))

    def _steer_floats(self, b: Any, plan: "_FloatPlan", states: Any, t: float, dt: float) -> None:
        """:meth:`_steer` for a few egos on Python floats, ego by ego: the same steps and
        arithmetic (projection, arrival, speeds and the curve cap, the controller law, the
        exact arc, statistics, the copy lead and the write-back arguments); SUMO's calls
        and the log rows as the vectorised step makes them. The state stays Python lists
        from step to step (:meth:`EgoArrays.lists`); the per-ego constants are the plan's."""
        sim, pol, ps = self.sim, self.longitudinal, b.ps
        n = len(b)
        X, Y, PSI, S, V, D, LG, G, W = b.lists()
        window, glob = ps.window, ps._global
        early = pol.arrive_early
        foot = []
        arr = []
        S1: list[float] = []  # the new foot points and their segments (the next step's state)
        G1: list[int] = []
        for i, (p, L, ah, acc) in enumerate(plan.track):
            si, vi = S[i], V[i]
            f = warm_project_one(ps, p, X[i], Y[i], si, window, glob, si + vi * dt, G[i])
            foot.append(f)
            si = f[0]
            S1.append(si)
            G1.append(f[6])
            a = si + ah >= L - 0.05 or si >= L - 1e-6
            if early:
                a = a or si + ah + (2.0 * vi + 3.0 * acc * dt) * dt >= L - 0.05
            arr.append(a)
        arrived: list[str] = []
        remove = self._remover(b.ids, arrived) if any(arr) else _no_arrival  # (no closure made per step)

        speeds_floats: SpeedsFloats | None = getattr(pol, "speeds_floats", None)  # its float form, if any
        if speeds_floats is not None:
            v_pre = speeds_floats(sim, b.ids, V, states.lane_id, states.lane_pos, arr, remove)
        else:
            v_pre = pol.speeds(sim, b.speed_inputs(states.lane_id, states.lane_pos), dt, np.array(arr),
                               remove).tolist()
        stats = self._stats
        assert stats is not None
        sink = self.sink
        gentle, ids = pol.gentle_cap, b.ids
        V1: list[float] = []
        X1: list[float] = []
        Y1: list[float] = []
        PSI1: list[float] = []
        GAM: list[float] = []
        DIST: list[float] = []
        D1: list[float] = []  # the distances driven after the step
        OUT = []
        limit = self.wait_limit
        W1: list[float] = W if limit is None else []
        stuck: list[int] = []
        for i, (ctrl, veh, l, d, lp, env, first, HL, SL, dec) in enumerate(plan.law):
            s_i, e_i, _px, _py, ppsi, k_i, g_i = foot[i]
            gl = g_i - first  # the ego's own tables (local index): SpeedCaps.cap's values
            e0 = env[gl]
            v_env = (env[gl + 1] - e0) / HL[gl] * (s_i - SL[gl]) + e0
            vp, vi = v_pre[i], V[i]
            if gentle:  # as SpeedCaps.cap(inf, ...) then the decel floor
                if v_env < vp and v_env < vi and pol.holds_speed(ids[i]):  # as the array form
                    v_env = _fmax(v_env, vi)
                v_next = _fmin(vp, _fmax(_fmin(math.inf, v_env), vi - dec * dt))
            else:
                v_next = _fmin(vp, v_env)
            dist = v_next * dt
            if limit is not None:  # SUMO's waiting-time count (watchdog module), on the ego's own speed
                w0 = W[i]
                h = v_next <= HALTING_SPEED and v_next - vi <= WAIT_ACCEL_FRACTION * plan.accel[i] * dt
                w = w0 + 1.0 if h else 0.0
                if w > limit or w0 < 0:
                    w = self._waited(ids[i], h, w, w0, stuck, i)
                W1.append(w)
            xi, yi, psii = X[i], Y[i], PSI[i]
            theta = wrap_angle_one(psii - ppsi)
            gamma, gff, gfb, th0 = ctrl.steer_one(e_i, theta, k_i, _fmax(v_next, V_OBS_MIN), veh)
            x1, y1, psi1 = step_exact_one(xi, yi, psii, gamma, dist, l, d)
            V1.append(v_next)
            X1.append(x1)
            Y1.append(y1)
            PSI1.append(psi1)
            GAM.append(gamma)
            DIST.append(dist)
            D1.append(D[i] + dist)
            if sink is None:  # statistics at time t (state before the step)
                if not arr[i]:
                    stats.update_one(i, e_i, theta, th0, vi, LG[i], gamma, l, dt, lp.lane_offset_one(xi, yi, s_i),
                                     v_next)
            else:
                OUT.append((theta, th0, gff, gfb))
        for i in stuck:  # no pose written for it: SUMO moves (and may teleport) it in this step
            arr[i] = True
        keep = None if not any(arr) else [not a for a in arr]
        if sink is not None:  # the log's lane columns as the vectorised step makes them
            lane_dev_a, path_dev = b.lane_true(np.array([f[0] for f in foot]), path=True)
            LDEV = lane_dev_a.tolist()
            for i in range(n):
                if not arr[i]:
                    theta, th0 = OUT[i][0], OUT[i][1]
                    stats.update_one(i, foot[i][1], theta, th0, V[i], LG[i], GAM[i], plan.law[i][2], dt, LDEV[i],
                                     V1[i])
            keep_a = None if keep is None else np.array(keep)
            if keep_a is None or keep_a.any():
                assert path_dev is not None
                fa = [np.array(c) for c in zip(*foot)]
                oa = [np.array(c) for c in zip(*OUT)]
                row = {"t": np.full(n, t), "veh_id": b.ids_arr, "x": b.x, "y": b.y, "psi": b.psi,
                       "s": fa[0] + b.s_offset,
                       "e": fa[1], "theta": oa[0], "theta0": oa[1], "kappa": fa[5], "gamma": np.array(GAM),
                       "gamma_ff": oa[2], "gamma_fb": oa[3], "v": b.v,
                       "lane_id": np.asarray(states.lane_id),
                       "lane_lat": np.array(states.lateral_offset, dtype=float),
                       "lane_dev": np.array(LDEV), "path_dev": path_dev}
                sink({c: (row[c] if keep_a is None else row[c][keep_a]) for c in self.columns})
        # write-back of the pose after the step (SUMO's copy ahead of it by ``lead``), then the new state
        lead = pol.copy_lead(ids, V1, floats=True)  # Python floats (the loop's choice)
        wb = self.writeback
        pkey, pst, B, unique = plan.pkey, plan.piece_starts, ps._B, plan.unique
        piece_edge, piece_lane, lane_ids = b.piece_edge, b.piece_lane, states.lane_id
        wids: list[str] = []
        wv: list[float] = []
        edges: list[str] = []
        lanes: list[int] = []
        xb: list[float] = []
        yb: list[float] = []
        ang: list[float] = []
        kr: list[int] = []
        mt: list[float] = []
        lanes_now: list[str] = []
        for i, (p, L, ah, lo, hi, rtb, d) in enumerate(plan.write):
            if arr[i]:
                continue
            f = foot[i]
            s_i, e_i, k_i = f[0], f[1], f[5]
            x1, y1, psi1 = X1[i], Y1[i], PSI1[i]
            ahead = s_i + ah
            if lead is not None:  # on along the arc of the path's curvature
                ld_ = _fmin(lead[i], _fmax(L - 0.05 - (s_i + ah + DIST[i]), 0.0))
                turn = k_i * ld_
                x1, y1 = x1 + ld_ * math.cos(psi1 + 0.5 * turn), y1 + ld_ * math.sin(psi1 + 0.5 * turn)
                psi1 = psi1 + turn
                ahead = s_i + ah + ld_
            # b.piece_index(ahead) on floats
            j = bisect_right(pkey, ahead + p * B) - 1  # min(max(j, lo), hi) written out
            j = lo if lo > j else j
            j = hi if hi < j else j
            if j > lo and pst[j] > ahead:
                j -= 1
            k_r, m_t = wb.match_one(unique[j], abs(e_i), L - ahead, DIST[i])
            bx, by, ba = wb.sumo_pose_one(x1, y1, psi1, rtb, d)
            wids.append(ids[i])
            wv.append(V1[i])
            edges.append(piece_edge[j])
            lanes.append(piece_lane[j])
            xb.append(bx)
            yb.append(by)
            ang.append(ba)
            kr.append(k_r)
            mt.append(m_t)
            lanes_now.append(lane_ids[i])
        pol.send(sim, wids, wv, edges, lanes, xb, yb, ang, kr, mt, lanes_now=lanes_now)
        if keep is None:
            b.set_lists(X1, Y1, PSI1, S1, V1, D1, GAM, G1, W1)
        else:  # as np.where(keep, new, old)
            kept = keep

            def pick(new: list[float], old: list[float]) -> list[float]:
                return [c if k else o for k, c, o in zip(kept, new, old)]
            b.set_lists(pick(X1, X), pick(Y1, Y), pick(PSI1, PSI), S1, pick(V1, V),
                        [o + c if k else o for k, c, o in zip(keep, DIST, D)], pick(GAM, LG), G1, W1)
        for vid in arrived:
            self._finish(vid, "arrived", True)
        for i in stuck:
            if ids[i] not in arrived:
                self._stuck(ids[i], W1[i], lane_ids[i], float(states.lane_pos[i]), X[i], Y[i])

    def _remover(self, ids: list[str], arrived: list[str]) -> Callable[[int], None]:
        """``remove(i)`` for a speed policy: ego i (of ``ids``) arrives, SUMO removes it, its id
        goes to ``arrived``."""
        sim = self.sim

        def remove(i: int) -> None:
            sim.remove(ids[i], "arrived")
            arrived.append(ids[i])
        return remove

    def _waited(self, veh_id: str, halt: bool, w: float, w0: float, stuck: list[int], i: int) -> float:
        """The rare branch of the watchdog's count: an ego past the limit (``w`` steps standing,
        ``w0`` before this step; ``halt``: it stands this step), or one that stood at a planned stop
        (``w0`` -1). SUMO counts no waiting at a planned stop (its count restarts after it): one
        TraCI call tells, made only here. Appends ``i`` to ``stuck`` when the ego is stuck; returns
        its new count."""
        if self.sim.is_stopped(veh_id):
            return -1.0  # at a planned stop: asked again each step until it leaves
        if w0 < 0:  # the stop has just ended: counted from here, as SUMO does
            return 1.0 if halt else 0.0
        stuck.append(i)
        return w

    def _stuck(self, veh_id: str, waited_steps: float, lane: str, pos: float, x: float, y: float) -> None:
        """End an ego that stood still longer than SUMO's time-to-teleport (the watchdog): SUMO
        gets the vehicle back, and its own teleport rule then handles it like one of its cars."""
        waited = (waited_steps + self._wait_ahead) * self.dt  # as SUMO counts its copy's
        self.warn(stuck_message(veh_id, self.sim.time, waited, self.time_to_teleport, lane, pos, x, y))
        self._finish(veh_id, "stuck", False)

    # -- the run -----------------------------------------------------------------
    def finished(self, stop_when_egos_done: bool = False) -> bool:
        """True when the run is over: ``options.end`` reached, SUMO expects no vehicle and
        no ego is active, or (``stop_when_egos_done``) every ego that came has finished and
        every id the selector names has departed (background traffic need not drain)."""
        o = self.options
        if o.end is not None and self.sim.time >= o.end - 1e-9:
            return True
        if not self.registry.active and self.sim.min_expected_number() <= 0:
            return True
        return bool(stop_when_egos_done and self.done and not self.registry.active
                    and not self.unseen(self.selector.ids))

    def run(self, stop_when_egos_done: bool = False) -> RunResult:
        """Step until :meth:`finished`; every ego still driving then ends as "simulation ended"."""
        t0 = time.perf_counter()
        o = self.options
        progress = Progress(self.sim.time, self.dt, o.end, o.progress_interval) if o.progress else None
        try:
            while not self.finished(stop_when_egos_done):
                self.step()
                if progress is not None:
                    progress.update(self.sim.time, len(self.registry.active), len(self.done))
        finally:
            if progress is not None:
                progress.close()
            self.finish_all()
        return self.result(time.perf_counter() - t0)

    def result(self, wall_time: float = math.nan) -> RunResult:
        """The run's result so far (summaries of the egos that finished)."""
        return RunResult(list(self.done), self.steps, wall_time, self._t_last if self.sim.closed else self.sim.time,
                         warnings=list(self.warnings))


class _FloatPlan:
    """What the float step needs of one set of egos that does not change while the set
    stays: each ego's (controller, vehicle), path index and length, lane path, the envelope
    and the route pieces' tables, as Python values."""

    def __init__(self, b: Any) -> None:
        n = len(b)
        self.controller: list[Any] = [None] * n
        self.vehicle: list[Any] = [None] * n
        for grp in b.groups:
            for i in (range(n)[grp.sel] if isinstance(grp.sel, slice) else grp.sel.tolist()):
                self.controller[i], self.vehicle[i] = grp.controller, grp.vehicle
        ps = b.ps
        self.pid: list[int] = b.pid.tolist()
        self.length: list[float] = ps.length[b.pid].tolist()
        self.lane_path = [e.lane_path for e in b.egos]
        self.ahead, self.accel, self.decel = b.b_ahead.tolist(), b.accel.tolist(), b.decel.tolist()
        self.rtb: list[float] = b.rtb.tolist()
        # each ego's own envelope and path tables (not the set's concatenated ones: a plan is made
        # whenever egos come or go, and those are as long as all their paths together)
        self.env: list[list[float]] = [e.envelope_list() for e in b.egos]
        own = [ps.local(p) for p in self.pid]
        self.first: list[int] = [t[8] for t in own]
        self.h: list[list[float]] = [t[6] for t in own]
        self.s: list[list[float]] = [t[0] for t in own]
        self.pkey: list[float] = b._pkey.tolist()
        self.piece_starts: list[float] = b.piece_starts.tolist()
        self.p_lo: list[int] = b.p_lo.tolist()
        self.p_hi: list[int] = b.p_hi.tolist()
        self.unique: list[bool] = b.piece_unique.tolist()
        # per ego, what each part of the step reads (one tuple each: no per-step lookups)
        self.track = list(zip(self.pid, self.length, self.ahead, self.accel))
        self.law = list(zip(self.controller, self.vehicle, [v.l for v in self.vehicle], [v.d for v in self.vehicle],
                            self.lane_path, self.env, self.first, self.h, self.s, self.decel))
        self.write = list(zip(self.pid, self.length, self.ahead, self.p_lo, self.p_hi, self.rtb,
                              [v.d for v in self.vehicle]))


def _no_arrival(i: int) -> None:
    """The float step's ``remove`` when no ego arrives in the step (never called)."""
    raise AssertionError(f"ego {i} removed in a step where none arrives")


def _fmax(a: float, b: float) -> float:
    """np.maximum of two floats (NaN when either is)."""
    return a if a >= b else (b if b >= a else math.nan)


def _fmin(a: float, b: float) -> float:
    """np.minimum of two floats (NaN when either is)."""
    return a if a <= b else (b if b <= a else math.nan)
