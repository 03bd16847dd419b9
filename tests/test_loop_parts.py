"""The step loop's parts on their own: pipeline, longitudinal policy, write-back policy,
statistics, ego parameters (issue #14)."""

import math

import numpy as np
import pytest

from sumo_pf.core.controllers import OffsetController, Observation, PurePursuitController
from sumo_pf.core.params import Gains, ParameterError, Vehicle
from sumo_pf.core.path import Path
from sumo_pf.core.pathset import PathSet
from sumo_pf.core.pipeline import ControllerGroup, LateralPipeline, observe, project, steer
from sumo_pf.core.speed import speed_envelope
from sumo_pf.log import LogCollector, SUMO_COLUMNS
from sumo_pf.sumo.egos import EgoConfig, EgoSelector
from sumo_pf.sumo.errors import EgoError
from sumo_pf.sumo.longitudinal import ConstantSpeed, SpeedCaps, SpeedInputs, make_longitudinal
from sumo_pf.sumo.stats import TrackStats, empty_stats, summarise
from sumo_pf.sumo.writeback import FREE_MATCH_MAX_E, WriteBack

VEH = Vehicle()


def test_observe_on_a_circle_is_the_closed_form():
    """A at radius R - e from the centre of a left circle: e > 0 (left of the path), the foot
    point at the same polar angle, kappa = 1/R, theta = psi - psi_D."""
    R = 50.0
    path = Path.circle(R, 200.0)  # centre (0, R), starts at the origin heading east
    phi = np.array([0.3, 1.0, 2.0])
    e = np.array([0.5, -1.0, 2.0])
    x = (R - e) * np.sin(phi)
    y = R - (R - e) * np.cos(phi)
    psi = phi + 0.05
    obs = observe(path, x, y, psi, 10.0, s_guess=R * phi)
    assert np.allclose(obs.s, R * phi, atol=1e-6)
    assert np.allclose(obs.e, e, atol=1e-6)
    assert np.allclose(obs.theta, 0.05, atol=1e-6)
    assert np.allclose(obs.kappa, 1.0 / R, rtol=1e-6)
    assert obs.path is path and np.all(obs.v == 10.0)


def test_steer_groups_equal_one_call_per_group():
    rng = np.random.default_rng(1)
    n = 9
    path = Path.circle(80.0, 400.0)
    obs = Observation(*(rng.normal(0, 1, n) for _ in range(3)), np.full(n, 12.0), rng.uniform(5, 300, n),
                      rng.normal(0, 1, n), rng.normal(0, 0.1, n), np.full(n, 1 / 80.0), None)
    a, b = OffsetController(Gains(0.8, 0.4)), PurePursuitController()
    v2 = Vehicle(d=-0.5)
    sel_a, sel_b = np.array([0, 2, 4, 6, 8]), np.array([1, 3, 5, 7])
    st = steer([ControllerGroup(a, VEH, None, sel_a), ControllerGroup(b, v2, path, sel_b)], obs)
    for ctrl, veh, path_, sel in ((a, VEH, None, sel_a), (b, v2, path, sel_b)):
        sub = Observation(obs.x[sel], obs.y[sel], obs.psi[sel], obs.v[sel], obs.s[sel], obs.e[sel],
                          obs.theta[sel], obs.kappa[sel], path_)
        ref = ctrl.steer(sub, veh)
        assert np.array_equal(st.gamma[sel], ref.gamma) and np.array_equal(st.theta0[sel], ref.theta0)


class HalfActuator:
    """An actuator stage that applies half the commanded angle and counts its calls."""

    def reset(self, n):
        return np.zeros(n)

    def step(self, state, value, t, dt):
        return 0.5 * value, state + 1


def test_pipeline_applies_the_actuator_stage_to_the_plant():
    path = Path.straight(300.0)
    ps = PathSet([path])
    pid = np.zeros(2, dtype=np.intp)
    x, y, psi = np.array([10.0, 20.0]), np.array([1.0, -1.0]), np.zeros(2)
    foot = project(ps, pid, x, y, x.copy(), np.full(2, 3.0), None)
    assert np.allclose(foot.e, y)  # e > 0: A left of the path
    groups = [ControllerGroup(OffsetController(), VEH, None, slice(None))]
    ideal = LateralPipeline()
    half = LateralPipeline(actuator=HalfActuator())
    dist = np.full(2, 1.5)
    l, d = np.full(2, VEH.l), np.full(2, VEH.d)
    o1 = ideal.step(ideal.reset(2), groups, x, y, psi, np.full(2, 15.0), foot, dist, l, d, 0.0, 0.1)
    st2 = half.reset(2)
    o2 = half.step(st2, groups, x, y, psi, np.full(2, 15.0), foot, dist, l, d, 0.0, 0.1)
    assert np.array_equal(o2.steering.gamma, o1.steering.gamma)  # same command
    assert np.allclose(o2.gamma, 0.5 * o1.gamma) and np.all(st2.actuator == 1)
    assert np.all(np.sign(o1.gamma) == -np.sign(y))  # steers back towards the path
    # the plant: yaw change over the step is distance * tan(gamma) / l (exact arc)
    assert np.allclose(o2.psi1, dist * np.tan(o2.gamma) / VEH.l)


def test_constant_speed_removes_arriving_egos_and_sumo_mode_validates():
    removed = []
    eg = SpeedInputs(["a", "b", "c"], np.zeros(3), np.ones(3), np.ones(3), np.full(3, 30.0))
    v = ConstantSpeed(12.0).speeds(None, eg, 0.1, np.array([False, True, False]), removed.append)
    assert removed == [1] and np.all(v == 12.0)
    with pytest.raises(ParameterError):
        make_longitudinal("constant", None)
    with pytest.raises(ParameterError):
        make_longitudinal("fast")


def test_speed_cap_is_the_interpolated_braking_envelope():
    p1, p2 = Path.circle(40.0, 300.0), Path.straight(200.0)
    ps = PathSet([p1, p2])
    env1 = speed_envelope(p1, 3.0, 4.5)
    env2 = speed_envelope(p2, 3.0, 4.5, limits=np.full(len(p2), 13.9))
    assert np.allclose(env1[:-50], math.sqrt(3.0 * 40.0))  # sqrt(a_lat_max / kappa) on the circle
    assert np.allclose(env2, 13.9)
    pid = np.array([0, 1, 0], dtype=np.intp)
    s = np.array([10.2, 55.55, 299.9])
    g = ps.segment(pid, s)
    env = np.concatenate([env1, env2])
    shift = np.array([0, len(env1), 0]) - ps.start[pid]
    v = SpeedCaps.cap(np.full(3, 50.0), env, shift, ps, s, g)
    ref = [np.interp(s[0], p1.s, env1), np.interp(s[1], p2.s, env2), np.interp(s[2], p1.s, env1)]
    assert np.allclose(v, ref, atol=1e-12)


def test_write_back_auto_uses_the_local_match_only_where_it_is_exact():
    wb = WriteBack("auto")
    unique = np.array([True, False, True, True, True])
    abs_e = np.array([0.1, 0.1, FREE_MATCH_MAX_E + 0.1, 0.1, 0.1])
    to_end = np.array([100.0, 100.0, 100.0, 6.0, 100.0])
    step = np.full(5, 1.5)
    kr, mt = wb.match(unique, abs_e, to_end, step)
    assert kr.tolist() == [2, 3, 3, 3, 2] and mt.tolist() == [5.0, 100.0, 100.0, 100.0, 5.0]
    kr, mt = WriteBack("route").match(unique, abs_e, to_end, step)
    assert np.all(kr == 3) and np.all(mt == 100.0)
    with pytest.raises(ParameterError):
        WriteBack("fast")


def test_statistics_accumulate_rms_max_and_rates():
    st = TrackStats([empty_stats()] * 2)
    l = np.full(2, 2.5)
    gam = [np.array([0.0, 0.1]), np.array([0.02, 0.1]), np.array([0.0, -0.1])]
    es = [np.array([0.3, -1.0]), np.array([-0.4, 0.0]), np.array([0.0, 2.0])]
    last = np.zeros(2)
    for k in range(3):
        st.update(es[k], np.zeros(2), np.zeros(2), np.full(2, 10.0), last, gam[k], l, 0.1,
                  keep=np.array([True, k < 2]), lane_dev=es[k] + 0.5)
        last = gam[k]
    a, b = st.per_ego()
    assert a["n"] == 3 and b["n"] == 2
    sa = summarise("a", "offset", a, 1.0, True, "arrived", 0.0, 1.0)
    assert sa.rms_e == pytest.approx(math.sqrt((0.09 + 0.16) / 3)) and sa.max_abs_e == pytest.approx(0.4)
    assert sa.max_gamma_rate == pytest.approx(0.2)  # (0.02 - 0) / 0.1 and back
    assert b["max_e"] == 1.0 and b["max_gamma_rate"] == pytest.approx(0.0)
    assert b["max_alat"] == pytest.approx(100.0 * math.tan(0.1) / 2.5)  # v^2 tan(gamma_last) / l
    # lane_dev accumulates like e (here e + 0.5 m): a: 0.8, 0.1, 0.5; b: -0.5, 0.5
    assert sa.rms_lane_dev == pytest.approx(math.sqrt((0.64 + 0.01 + 0.25) / 3)) and sa.max_abs_lane_dev == 0.8
    assert b["max_ld"] == 0.5 and b["sum_ld2"] == pytest.approx(0.5)
    assert math.isnan(sa.route_coverage) and sa.completed  # unknown coverage leaves completed alone
    assert not summarise("a", "offset", a, 1.0, True, "arrived", 0.0, 1.0, route_coverage=0.9).completed


class _Params:
    """Route-file parameters as SUMO reports them (vehicle and vType), nothing else."""

    def __init__(self, veh, vtype):
        self.veh, self.vtype = veh, vtype

    def get_param(self, veh_id, key):
        return self.veh.get(key, "")

    def get_type_param(self, type_id, key):
        return self.vtype.get(key, "")


def test_ego_parameters_vehicle_over_vtype_over_base_and_overrides_win():
    sim = _Params({"sumo_pf.d": "1.5", "sumo_pf.k2": "0.7"}, {"sumo_pf.d": "0.5", "sumo_pf.controller": "linear",
                                                               "sumo_pf.gamma_max": "25"})
    sel = EgoSelector(base=EgoConfig(Vehicle(d=2.0), "offset", Gains(1.0, 0.2)))
    assert sel.is_ego(sim, "v", "t")
    cfg = sel.config(sim, "v", "t", 4.6)
    assert cfg.vehicle.d == 1.5 and cfg.controller == "linear" and cfg.gains.k2 == 0.7
    assert cfg.vehicle.gamma_max == pytest.approx(math.radians(25)) and cfg.vehicle.length == 4.6
    sel2 = EgoSelector(base=sel.base, overrides={"d": 0.0, "controller": "stanley"})
    cfg2 = sel2.config(sim, "v", "t", 4.6)
    assert cfg2.vehicle.d == 0.0 and cfg2.controller == "stanley"
    with pytest.raises(EgoError, match="ego 'v'.*bad sumo_pf parameter"):
        EgoSelector().config(_Params({"sumo_pf.controller": "nope"}, {}), "v", "t", 4.6)
    assert not EgoSelector(use_params=False).is_ego(sim, "v", "t")


def test_log_collector_keeps_the_columns():
    c = LogCollector()
    c({k: np.array([1.0, 2.0]) if k not in ("veh_id", "lane_id") else np.array(["a", "b"]) for k in SUMO_COLUMNS})
    df = c.to_pandas()
    assert list(df.columns) == list(SUMO_COLUMNS) and len(df) == 2
    assert list(LogCollector().to_pandas().columns) == list(SUMO_COLUMNS)
