"""The per-ego reference loop (the step loop before issue #14, one ego at a time).

Kept only as a reference: the product's one step (sumo_pf.sumo.loop.StepLoop) must give
the same trajectories (tests/test_loop_vectorised.py). Its arithmetic and SUMO call
order are today's code, independent of the loop's parts (egos, longitudinal, pipeline,
write-back, stats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping

import numpy as np

from sumo_pf.core.controllers import Controller, Observation, make_controller
from sumo_pf.core.model import step_exact, wrap_angle
from sumo_pf.core.path import PathError
from sumo_pf.core.speed import speed_envelope
from sumo_pf.sumo.backend import KEEP_ROUTE, MAY_LEAVE_NETWORK, SumoBackend, SumoConnectionLost, SumoError
from sumo_pf.sumo.conventions import bumper_to_point, compass_deg_to_math_rad, math_rad_to_compass_deg, point_to_bumper
from sumo_pf.sumo.egos import EgoConfig, EgoSelector
from sumo_pf.sumo.errors import RouteError
from sumo_pf.sumo.loop import LoopOptions
from sumo_pf.sumo.network import LanePath, RoadNetwork
from sumo_pf.sumo.stats import EgoSummary, RunResult

FREE_MATCH_MAX_E = 2.0
_ROUTE_KR, _ROUTE_MT = KEEP_ROUTE | MAY_LEAVE_NETWORK, 100.0
_FREE_KR, _FREE_MT = MAY_LEAVE_NETWORK, 5.0


@dataclass
class _Ego:
    veh_id: str
    cfg: EgoConfig
    controller: Controller
    lane_path: LanePath
    envelope: np.ndarray
    x: float
    y: float
    psi: float
    s: float
    v: float
    accel: float
    decel: float
    depart_time: float
    distance: float = 0.0
    last_gamma: float = 0.0
    max_speed: float = math.inf
    stats: dict = field(default_factory=lambda: {"n": 0, "sum_e2": 0.0, "max_e": 0.0, "max_dtheta": 0.0,
                                                 "max_alat": 0.0, "max_gamma_rate": 0.0})


_STAT_KEYS = ("n", "sum_e2", "max_e", "max_dtheta", "max_alat", "max_gamma_rate")



class ReferenceLoop:
    """Drives egos in a running SUMO simulation; ``run()`` steps until the end.

    ``sink`` receives one mapping of column -> array per step (all egos), e.g. a
    :class:`~sumo_pf.log.LogWriter`'s ``append``.
    """

    def __init__(self, sim: SumoBackend, network: RoadNetwork, selector: EgoSelector,
                 options: LoopOptions = LoopOptions(),
                 sink: Callable[[Mapping[str, object]], None] | None = None,
                 warn: Callable[[str], None] | None = None) -> None:
        self.sim = sim
        self.network = network
        self.selector = selector
        self.options = options
        self.sink = sink
        self._warn_fn = warn or (lambda m: None)
        self.dt = sim.step_length
        self.egos: dict[str, _Ego] = {}
        self.done: list[EgoSummary] = []
        self.warnings: list[str] = []
        self.steps = 0
        self._seen: set[str] = set()
        self._t_last = 0.0  # last control time [s], for summaries after SUMO is gone
        self._env_cache: dict[tuple, np.ndarray] = {}

    def warn(self, msg: str) -> None:
        self.warnings.append(msg)
        self._warn_fn(msg)

    # -- egos coming and going ---------------------------------------------------
    def _admit(self, veh_id: str) -> None:
        sim = self.sim
        type_id = sim.get_type(veh_id)
        if not self.selector.is_ego(sim, veh_id, type_id):
            return
        cfg = self.selector.config(sim, veh_id, type_id, sim.get_length(veh_id))
        veh = cfg.vehicle
        route = sim.get_route(veh_id)
        ridx = max(sim.get_route_index(veh_id), 0)
        lane_index = sim.get_lane_index(veh_id)
        try:
            lp = self.network.lane_path(route[ridx:], lane_index)
        except (RouteError, PathError) as exc:
            # One undrivable route must not end the run for every other ego.
            self.warn(f"ego {veh_id} is left to SUMO (not steered): {exc}")
            self.done.append(EgoSummary(veh_id, cfg.controller, math.nan, math.nan, math.nan, math.nan,
                                        math.nan, 0.0, False, f"not driven: {exc}", sim.time, sim.time))
            return
        xb, yb = sim.get_position(veh_id)
        psi = float(compass_deg_to_math_rad(sim.get_angle(veh_id)))
        x, y = bumper_to_point(xb, yb, psi, veh.rear_to_bumper, veh.d)
        x, y = float(x), float(y)
        # SUMO's lane position of the bumper tells where on the first lane A is, so a
        # late or mid-edge departure is found without a global search.
        s_hint = max(sim.get_lane_position(veh_id) - (veh.rear_to_bumper - veh.d), 0.0)
        proj = lp.path.project(np.array([x]), np.array([y]), s_guess=np.array([s_hint]), window=30.0)
        s = float(proj.s[0])
        if self.options.initial_e is not None:
            p = lp.path.evaluate(np.array([s]))
            e0 = self.options.initial_e
            x = float(p.x[0] - e0 * math.sin(p.psi[0]))
            y = float(p.y[0] + e0 * math.cos(p.psi[0]))
            psi = float(wrap_angle(p.psi[0] + self.options.initial_theta))
        v = self.options.speed if self.options.longitudinal == "constant" else sim.get_speed(veh_id)
        # SUMO mode anticipates lane speed limits (turns inside junctions are slower)
        # as SUMO's drivers do; constant mode is the paper's: only the curve cap.
        sf = sim.get_speed_factor(veh_id) if self.options.longitudinal != "constant" else None
        a_lat = cfg.limits.a_lat_max if self.options.curve_cap else None
        decel = sim.get_decel(veh_id)
        env_key = (id(lp), a_lat, decel, sf)
        env = self._env_cache.get(env_key)
        if env is None:  # egos of one vType on one route share the envelope
            lane_limits = lp.speed_limits() * sf if sf is not None else None
            env = speed_envelope(lp.path, a_lat, decel, lane_limits)
            env.setflags(write=False)
            self._env_cache[env_key] = env
        if lp.max_deviation > 0.3:
            piece = lp.piece_at(lp.deviation_s)
            self.warn(f"ego {veh_id}: near lane {piece.lane_id} (path s={lp.deviation_s:.0f} m) the lane geometry "
                      f"has kinks or curvature beyond what the vehicle can drive (|kappa| <= "
                      f"{self.network.kappa_limit:.3g} 1/m at 90% of gamma_max; kappa_bar={veh.kappa_bar:.3g} 1/m): "
                      f"the path rounds it and leaves the lane centre by up to {lp.max_deviation:.2f} m there")
        sim.prepare_ego(veh_id)
        ego = _Ego(veh_id, cfg, make_controller(cfg.controller, cfg.gains, cfg.limits), lp, env,
                   x, y, psi, s, float(v), sim.get_accel(veh_id), decel, sim.time)
        if self.options.longitudinal != "constant":
            ego.max_speed = sim.get_max_speed(veh_id)
        self.egos[veh_id] = ego

    def _finish(self, ego: _Ego, reason: str, completed: bool) -> None:
        st = ego.stats
        n = max(st["n"], 1)
        self.done.append(EgoSummary(
            ego.veh_id, ego.cfg.controller, math.sqrt(st["sum_e2"] / n), st["max_e"], st["max_dtheta"],
            st["max_alat"], st["max_gamma_rate"], ego.distance, completed, reason, ego.depart_time,
            self._t_last if self.sim.closed else self.sim.time))
        self.egos.pop(ego.veh_id, None)

    # -- longitudinal ------------------------------------------------------------
    def _speed(self, ego: _Ego) -> float:
        o = self.options
        if o.longitudinal == "constant":
            v = float(o.speed)
        else:
            v = self._sumo_speed(ego.veh_id, ego.v, ego.accel, ego.decel, ego.max_speed)
        v = min(v, float(np.interp(ego.s, ego.lane_path.path.s, ego.envelope)))
        return v

    def _sumo_speed(self, veh_id: str, v0: float, accel: float, decel: float, max_speed: float) -> float:
        """SUMO's car-following speed for the next step (before the curve/lane envelope)."""
        sim, o, dt = self.sim, self.options, self.dt
        v = min(v0 + accel * dt, max_speed)
        lead = sim.get_leader(veh_id, o.leader_range)
        if lead is not None:
            lid, gap = lead
            try:
                v = min(v, sim.get_follow_speed(veh_id, v0, gap, sim.get_speed(lid),
                                                sim.get_decel(lid), lid))
            except SumoConnectionLost:
                raise  # SUMO is gone: not a leader that left
            except SumoError:
                pass  # the leader left during this step
        for _tls, _idx, dist, state in sim.get_next_tls(veh_id)[:1]:
            # Like SUMO's drivers: stop for red/yellow only where a comfortable stop
            # is still possible; past that point (or inside the junction) go on.
            can_stop = v0**2 / (2.0 * decel) <= dist - 0.5
            if state in "rRyY" and dist < o.leader_range and can_stop:
                v = min(v, sim.get_stop_speed(veh_id, v0, max(dist - 1.0, 0.0)))
        return max(v, v0 - 2.0 * decel * dt, 0.0)

    # -- the step ----------------------------------------------------------------
    def step(self) -> None:
        """One control step for every ego, then one SUMO step."""
        sim = self.sim
        for vid in sim.departed_ids():
            if vid not in self._seen:
                self._seen.add(vid)
                self._admit(vid)
        arrived = set(sim.arrived_ids())
        teleported = set(sim.starting_teleport_ids())
        colliding = set(sim.colliding_ids())
        # An ego no longer in the network has left it, whatever removed it (teleport,
        # collision, another TraCI client, SUMO itself); getIDList is live, unlike the
        # subscription results, which are those of the last step.
        present = set(sim.vehicle_ids()) if self.egos else set()
        for vid in list(self.egos):
            if vid in teleported or vid in colliding or vid not in present:
                reason = ("teleported" if vid in teleported else "collision" if vid in colliding
                          else "arrived" if vid in arrived else "removed by SUMO")
                if reason != "arrived":
                    self.warn(f"ego {vid} {reason} at t={sim.time:.2f} s; its run ends, the others go on")
                self._finish(self.egos[vid], reason, reason == "arrived")
        if self.egos:
            self._control()
        sim.step()
        self.steps += 1

    def _control(self) -> None:
        sim, dt, t = self.sim, self.dt, self.sim.time
        self._t_last = t
        egos = list(self.egos.values())
        states = sim.ego_states([e.veh_id for e in egos])
        rows: dict[str, list] = {k: [] for k in ("t", "veh_id", "x", "y", "psi", "s", "e", "theta", "theta0",
                                                  "kappa", "gamma", "gamma_ff", "gamma_fb", "v",
                                                  "lane_id", "lane_lat", "lane_dev", "path_dev")}
        for i, ego in enumerate(egos):
            path = ego.lane_path.path
            veh = ego.cfg.vehicle
            proj = path.project(np.array([ego.x]), np.array([ego.y]), s_guess=np.array([ego.s]))
            ego.s = float(proj.s[0])
            b_ahead = veh.rear_to_bumper - veh.d
            if ego.s + b_ahead >= path.length - 0.05 or ego.s >= path.length - 1e-6:
                sim.remove(ego.veh_id, "arrived")
                self._finish(ego, "arrived", True)
                continue
            v_next = self._speed(ego)
            theta = float(wrap_angle(ego.psi - proj.psi[0]))
            obs = Observation(x=np.array([ego.x]), y=np.array([ego.y]), psi=np.array([ego.psi]),
                              v=np.array([max(v_next, 0.1)]), s=proj.s, e=proj.e, theta=np.array([theta]),
                              kappa=proj.kappa, path=path)
            st = ego.controller.steer(obs, veh)
            gamma = float(st.gamma[0])
            e = float(proj.e[0])
            # statistics and log at time t (state before the step)
            sts = ego.stats
            sts["n"] += 1
            sts["sum_e2"] += e * e
            sts["max_e"] = max(sts["max_e"], abs(e))
            sts["max_dtheta"] = max(sts["max_dtheta"], abs(float(wrap_angle(theta - st.theta0[0]))))
            sts["max_alat"] = max(sts["max_alat"], abs(ego.v**2 * math.tan(ego.last_gamma) / veh.l))
            if sts["n"] > 1:
                sts["max_gamma_rate"] = max(sts["max_gamma_rate"], abs(gamma - ego.last_gamma) / dt)
            for k, val in (("t", t), ("veh_id", ego.veh_id), ("x", ego.x), ("y", ego.y), ("psi", ego.psi),
                           ("s", ego.s), ("e", e), ("theta", theta), ("theta0", float(st.theta0[0])),
                           ("kappa", float(proj.kappa[0])), ("gamma", gamma),
                           ("gamma_ff", float(st.gamma_ff[0])), ("gamma_fb", float(st.gamma_fb[0])),
                           ("v", ego.v), ("lane_id", states.lane_id[i]),
                           ("lane_lat", float(states.lateral_offset[i])),
                           ("lane_dev", float(ego.lane_path.lane_offset(np.array([ego.x]), np.array([ego.y]),
                                                                        proj.s)[0])),
                           ("path_dev", float(ego.lane_path.path_offset(proj.s)[0]))):
                rows[k].append(val)
            # advance over the step with gamma held
            x1, y1, psi1 = step_exact(ego.x, ego.y, ego.psi, gamma, v_next * dt, veh.l, veh.d)
            ego.distance += v_next * dt
            ego.x, ego.y, ego.psi, ego.v, ego.last_gamma = float(x1), float(y1), float(psi1), v_next, gamma
            xb, yb = point_to_bumper(ego.x, ego.y, ego.psi, veh.rear_to_bumper, veh.d)
            j = int(ego.lane_path.piece_index(ego.s + b_ahead))
            piece = ego.lane_path.pieces[j]
            kr, mt = self._match(bool(ego.lane_path.single_visit[j]), abs(e),
                                 path.length - (ego.s + b_ahead), v_next * dt)
            sim.set_speed(ego.veh_id, v_next)
            sim.move_to_xy(ego.veh_id, piece.edge_id, piece.lane_index, float(xb), float(yb),
                           float(math_rad_to_compass_deg(ego.psi)), kr, mt)
        if self.sink is not None and rows["t"]:
            self.sink({k: np.asarray(v) for k, v in rows.items()})

    def _match(self, unique, abs_e, to_end, step):
        """(keepRoute, matchThreshold [m]) of the write-back, per ego (arrays) or for one.

        unique: the piece's edge is visited once (``LanePath.single_visit``): there SUMO's
        local match (keepRoute 2) sets the route match's route index; on a second visit
        it picks the first one (measured: looped routes).
        to_end: path left ahead of the front bumper [m]; step: distance of this step [m].
        Within a step (+5 m) of the route's end SUMO's local match no longer counts the
        last edge as on the route and replaces the route (measured: "emergency stop at
        the end of lane"), so the route match places the ego there."""
        if self.options.write_back == "route":
            free = np.zeros(np.shape(abs_e), dtype=bool)
        else:
            free = (np.asarray(unique) & (np.asarray(abs_e) < FREE_MATCH_MAX_E)
                    & (np.asarray(to_end) > 2.0 * np.asarray(step) + 5.0))
        kr = np.where(free, _FREE_KR, _ROUTE_KR)
        mt = np.where(free, _FREE_MT, _ROUTE_MT)
        if kr.ndim == 0:
            return int(kr), float(mt)
        return kr, mt

    def run(self, stop_when_egos_done: bool = False) -> RunResult:
        o = self.options
        try:
            while True:
                if o.end is not None and self.sim.time >= o.end - 1e-9:
                    break
                if self.sim.min_expected_number() <= 0 and not self.egos:
                    break
                if (stop_when_egos_done and self.done and not self.egos
                        and not self.unseen(self.selector.ids)):
                    break
                self.step()
        finally:
            for ego in list(self.egos.values()):
                self._finish(ego, "simulation ended", False)
        return RunResult(self.done, self.steps, 0.0, self.sim.time, warnings=list(self.warnings))

    def unseen(self, ids: Iterable[str]) -> list[str]:
        """Which of ``ids`` never departed (for a clear error after the run)."""
        return [i for i in ids if i not in self._seen]
