"""The speed written to SUMO's copy of an ego stays at the copy's maximum on the lane
written to (SumoDriver.write_back): the lanes of an internal edge share one length, so on
one of a shorter shape an ego at the limit moves above the limit in SUMO's units."""

import numpy as np
import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import SMALL_MAX, EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.safety import read_safety, safety_args

from test_evaluate import _road_nets

pytestmark = pytest.mark.sumo

LIMIT = 30.0  # [m/s]


@pytest.mark.parametrize("small_max", [SMALL_MAX, 0])
def test_no_emergency_braking_on_an_internal_lane_longer_for_sumo(tmp_path, small_max):
    """tools/road_nets.py widen at 30 m/s: ``:j_0_1`` runs straight on a shape of 8.0 m that
    SUMO gives its edge's length, 8.4 m, so an ego at the limit moves at 31.5 m/s in SUMO's
    units there. Written so, SUMO's driver read its steps down to its maximum (30 m/s) as
    brakings at 15 and 10.5 m/s^2, two emergency brakings of each ego; written at that
    maximum it warns of none, and reads the copy nowhere above the limit. Both the few-ego float step
    (``small_max`` SMALL_MAX) and the vectorised one (0)."""
    net = _road_nets().widen_net(tmp_path, speed=LIMIT)
    rou = tmp_path / "r.rou.xml"
    veh = "".join(f'<vehicle id="ego{i}" type="t" route="r" depart="{4 * i}" departLane="1" departSpeed="max"/>'
                  for i in range(2))
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   f'<route id="r" edges="in out"/>{veh}</routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    sel = EgoSelector(ids=frozenset({"ego0", "ego1"}))
    on_short: list[float] = []  # SUMO's speed of the copies on :j_0_1 [m/s]
    top = 0.0
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), sel, LoopOptions(longitudinal="sumo", lane_change="none", end=30.0))
        loop.small_max = small_max
        for _ in range(300):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            st = sim.ego_states(list(loop.egos))  # SUMO's reading of the copies
            top = max([top, *st.speed])
            on_short += [float(v) for v, lane in zip(st.speed, st.lane_id) if lane == ":j_0_1"]
        res = loop.run()
    assert sorted(e.end_reason for e in res.egos) == ["arrived"] * 2
    assert len(on_short) >= 2 * 2  # each copy read on :j_0_1 in 2-3 steps
    assert top <= LIMIT + 1e-6  # the limit x speed factor 1, nowhere above
    assert min(on_short) > LIMIT - 0.5  # the egos went through at the limit
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]


@pytest.mark.parametrize("small_max", [SMALL_MAX, 0])
def test_no_emergency_braking_onto_a_lane_longer_for_sumo_than_its_shape(tmp_path, small_max):
    """tools/road_nets.py stretch: ``long`` is 43 m for SUMO on a shape of 20 m (Hamburg's
    ``51215083#1``: 44.86 m on 20.85 m), so SUMO's lane positions there run 2.15 times the
    distance driven. Where the copy's move onto it reads as a stalled lane position
    (SumoDriver._stalls) the speed written is the one SUMO will read from the move, 2.15 x
    the ego's: above the lane's limit, which SUMO's implied speed of a moved vehicle never
    exceeds (its lane's maximum), so SUMO read the step down to the limit as an emergency
    braking (Hamburg: 15.04 -> 13.89 m/s read as 11.5 m/s^2). Written at that limit too, none,
    and the copy is read nowhere above the limit."""
    net = _road_nets().stretch_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    veh = "".join(f'<vehicle id="ego{i}" type="t" route="r" depart="{6 * i}" departSpeed="{v}"/>'
                  for i, v in enumerate((13.0, 8.0)))
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   f'<route id="r" edges="in long out"/>{veh}</routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    sel = EgoSelector(ids=frozenset({"ego0", "ego1"}))
    on_long = 0
    top = 0.0
    limit = 13.89
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), sel, LoopOptions(longitudinal="sumo", lane_change="none", end=60.0))
        loop.small_max = small_max
        for _ in range(600):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            st = sim.ego_states(list(loop.egos))
            top = max([top, *st.speed])
            on_long += sum(1 for lane in st.lane_id if lane == "long_0")
        res = loop.run()
    assert sorted(e.end_reason for e in res.egos) == ["arrived"] * 2
    assert on_long >= 2 * 10  # each copy read on long_0 for a second or more
    assert top <= limit + 1e-6
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]


def test_no_emergency_braking_where_a_pose_past_the_lane_end_lands_on_a_slower_lane(tmp_path):
    """tools/road_nets.py kink, route ``in up``: the left turn ``:j_1_0`` has the limit 6.81 m/s
    (netconvert's turn speed), ``in_0`` 13.89. A pose 0.3 m past ``in_0``'s end on the turn, still hinted
    on ``in_0`` (the path's piece boundary lies a little after SUMO's lane end), puts the copy
    on ``:j_1_0``, where SUMO's implied speed of the move is capped at 6.81 m/s; the speed
    written (the previous speed SUMO reads the braking from), capped by ``in_0``'s limit only,
    stayed at the ego's 9 m/s: read as a braking at (9 - 6.81) / 0.1 = 21.9 m/s^2 (Hamburg
    PKW400 onto ``:cluster_13_3_0``, 6.06 m/s: 14.0 m/s^2). Capped by the lane the pose lands
    on, none."""
    from sumo_pf.sumo.driver import SumoDriver

    net = _road_nets().kink_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   '<route id="r" edges="in up"/>'
                   '<vehicle id="e" type="t" route="r" depart="0" departPos="87.7" departSpeed="9"/></routes>')
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    with open_backend("libsumo", args) as sim:
        sim.step()
        drv = SumoDriver(sim)
        drv.prepare("e")
        assert abs(sim.lane_max_speed(":j_1_0") - 6.81) < 1e-6
        # poses along in_0 at 9 m/s (0.9 m a step), then 0.3 m into the turn, hinted on in_0
        poses = [(88.6 + 0.9 * k, 0.0, 90.0) for k in range(6)] + [(94.26, 0.15, 60.0)]
        for x, y, angle in poses:
            drv.write_back(["e"], [9.0], ["in"], [0], [x], [y], [angle], 2, 5.0, [sim.get_lane_id("e")])
            sim.step()
        lane, v = sim.get_lane_id("e"), sim.get_speed("e")
    assert lane == ":j_1_0"
    assert v <= 6.81 + 1e-6
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]



def _egos_one_after_another(tmp_path, n: int, edges: str, depart_speed: float):
    """Route file of n egos ``ego0..`` on route ``edges``, departing 10 s apart at
    ``depart_speed`` [m/s], each 0.2 m further on (so their steps fall elsewhere on a lane)."""
    rou = tmp_path / "r.rou.xml"
    veh = "".join(f'<vehicle id="ego{i}" type="t" route="r" depart="{10 * i}" departPos="{0.2 * i:.1f}" '
                  f'departSpeed="{depart_speed:g}"/>' for i in range(n))
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   f'<route id="r" edges="{edges}"/>{veh}</routes>')
    return rou


def _logged_run(tmp_path, net, rou, n: int, dt: float, end: float, prepare):
    """Egos ``ego0..`` of the route file driven on ``net`` with SUMO's driver to ``end`` [s];
    ``prepare(sim)`` before the loop. Returns the log's v, veh_id and lane_id columns (arrays)
    and SUMO's message log."""
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", str(dt), "--no-step-log", "true", *safety_args(log)]
    rows = []
    with open_backend("libsumo", args) as sim:
        prepare(sim)
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset(f"ego{i}" for i in range(n))),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=end), sink=rows.append)
        while not loop.finished():
            loop.step()
        loop.finish_all()
    cols = [np.concatenate([np.asarray(r[c]) for r in rows]) for c in ("v", "veh_id", "lane_id")]
    return cols[0], cols[1], cols[2], log


@pytest.mark.parametrize("small_max", [SMALL_MAX, 0])
def test_no_emergency_braking_on_an_s_turn_shorter_for_sumo_than_its_shape(tmp_path, small_max):
    """tools/road_nets.py s_turn: ``:j_0_0`` is Hamburg's ``:122352_0_0``, an S of 11.17 m that
    SUMO gives 9.87 m, so the speed written there is the ego's times 0.883. The curve cap
    slows the egos to about 5 m/s in it while the path cuts the S at up to 22 deg, and SUMO's
    lane position of the copy stalls against that (SumoDriver._stalls). The stall rule lets
    through a braking the ego itself makes: compared in mixed units (the ego's speed against
    the speed written, 0.883 times it) the lane's scale read as the ego braking by
    v (1 - 0.883) / dt, 6.8 m/s^2 at 5.8 m/s, which hid the stall, and SUMO read the move as
    an emergency braking (Hamburg's solo route at 103.2 s). Whether a step's stall reaches
    SUMO's 9 m/s^2 depends on where the steps fall on the S: seven egos, one after the other,
    start 0.2 m apart (a step at 13 m/s is 1.3 m); in mixed units 2 of them were read braking
    at 9 m/s^2, compared in SUMO's units none."""
    net = _road_nets().s_turn_net(tmp_path)
    n = 7
    rou = _egos_one_after_another(tmp_path, n, "in out", 13)
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true", *safety_args(log)]
    sel = EgoSelector(ids=frozenset(f"ego{i}" for i in range(n)))
    on_s = 0
    with open_backend("libsumo", args) as sim:
        assert abs(sim.lane_length(":j_0_0") - 9.87) < 1e-6
        # (the lanes' own S, not the speed band's eased one: the band takes the S faster and
        # the steps fall elsewhere on it; the stall rule is what is tested here)
        loop = StepLoop(sim, load_network(net, a_lat_max=None), sel,
                        LoopOptions(longitudinal="sumo", lane_change="none", end=10.0 * n + 30.0))
        loop.small_max = small_max
        for _ in range(int(10 * (10 * n + 30))):
            if sim.min_expected_number() <= 0 and not loop.egos:
                break
            loop.step()
            on_s += sum(1 for lane in sim.ego_states(list(loop.egos)).lane_id if lane == ":j_0_0")
        res = loop.run()
    assert sorted(e.end_reason for e in res.egos) == ["arrived"] * n
    assert on_s >= n * 10  # each copy read on the S for a second or more (about 5 m/s on 11 m)
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]


def test_an_envelope_is_never_given_to_another_lane_path_at_a_dead_ones_address():
    """SpeedCaps keys its envelopes by the lane path's id: a lane path built for one ego
    (a lane-change abort's) that is dropped frees its address, and CPython gives the next
    object of its size that same address. The next lane path there (another route, another
    length) must get its own envelope, not the dead one's."""
    from dataclasses import replace

    from sumo_pf.core.speed import speed_envelope
    from sumo_pf.sumo.longitudinal import SpeedCaps
    from sumo_pf.sumo.scenario import bundled_config

    net = load_network(bundled_config("urban").parent / "urban.net.xml")
    short = net.lane_path(["w0_c00", "c00_c10"], 0)
    long = net.lane_path(["w1_c01", "c01_c11", "c11_c12", "c12_c22", "c22_e2"], 0)
    assert short.path.s.size != long.path.s.size
    caps = SpeedCaps()
    reused = 0
    for _ in range(20):
        dead = replace(short)
        caps.envelope(dead, 4.0, 4.5, 1.0)
        address = id(dead)
        del dead  # (its entry goes with it)
        new = replace(long)
        reused += id(new) == address
        np.testing.assert_array_equal(caps.envelope(new, 4.0, 4.5, 1.0),
                                      speed_envelope(long.path, 4.0, 4.5, long.speed_limits()))
        del new
    assert reused  # the case arose (CPython reuses a freed block of the same size at once)
    assert len(caps._cache) == 0  # entries die with their lane paths


@pytest.mark.parametrize("dt", [0.02, 0.1])
def test_the_egos_true_speed_steps_not_at_a_lane_shorter_for_sumo_than_its_shape(tmp_path, dt):
    """Entering ``:j_0_0`` (Hamburg's ``:122352_0_0``: SUMO's 9.87 m on a shape of 11.17) while
    SUMO's driver accelerates the ego (20 m before the S from 3 m/s, the band's eased S: no
    curve cap there): in the step where the pose is hinted onto the S, the speed written is in
    the S's units (0.883 of the ego's), while SUMO's driver plans from it with the copy still
    on the lane before. Its choice read in that lane's units gave the ego's true speed a step
    of the lanes' ratio: 10.64 -> 9.40 m/s in 0.02 s, a braking of 62 m/s^2 that SUMO never
    saw (two of seven egos at 0.02 s). Taken as SUMO's change of the speed it was given, the
    ego brakes at most at its vType's decel (4.5 m/s^2) in the whole run, SUMO none."""
    net = _road_nets().s_turn_net(tmp_path, lead=20.0)
    n = 7
    rou = _egos_one_after_another(tmp_path, n, "in out", 3)
    log = tmp_path / "log.txt"
    args = ["-n", str(net), "-r", str(rou), "--step-length", str(dt), "--no-step-log", "true", *safety_args(log)]
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(net), EgoSelector(ids=frozenset(f"ego{i}" for i in range(n))),
                        LoopOptions(longitudinal="sumo", lane_change="none", end=10.0 * n + 30.0))
        res = loop.run()
    assert sorted(e.end_reason for e in res.egos) == ["arrived"] * n
    assert max(e.max_decel for e in res.egos) <= 4.5 + 1e-6, [e.max_decel for e in res.egos]
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]


@pytest.mark.parametrize("dt", [0.02, 0.1])
def test_a_lane_shorter_than_a_step_does_not_set_the_speed_of_the_way_past_it(tmp_path, dt):
    """tools/road_nets.py tiny_lane: ``:j_0_0`` is a geometry node's internal lane, 0.27 m long
    for SUMO on 0.19 m of shape (Hamburg's ``:582609102_0_0``), 15 m before a red light. The
    egos brake for the light as SUMO's own cars do (4.5 m/s^2 at most, SUMO alone on the same
    files); where SUMO's copy stood on the short lane, the stop speed for the line was taken in
    that lane's units (1.41 SUMO metres per metre) for the whole way to it: ego0 went from 13.9
    to 9.6 m/s in one step (165 m/s^2 at 0.02 s) and SUMO read an emergency braking. Measured
    over the way a step or a stop spans (:meth:`SumoDriver.scale_over`), no ego brakes beyond
    decel above 2 m/s but by the copy's lead (SUMO stops its copy, a step ahead of the ego,
    within d - v dt of the line instead of d: 4 % more in ego0's last metres, measured 4.61 and
    4.65 m/s^2), none beyond emergencyDecel at all, and SUMO reads no emergency braking. (Left:
    below 1.1 m/s in ego0's last metre, up to 7 m/s^2 at 0.02 s, where the short lane's 8 cm
    between SUMO's way to the line and the ego's remain; 4.5 with a short lane as long as its
    shape.)"""
    import libsumo

    net = _road_nets().tiny_lane_net(tmp_path)
    n = 7
    rou = _egos_one_after_another(tmp_path, n, "in out after", 13.89)
    def red(sim):
        assert abs(sim.lane_length(":j_0_0") - 0.27) < 1e-9
        libsumo.trafficlight.setRedYellowGreenState("b", "r")

    v, ids, lanes, log = _logged_run(tmp_path, net, rou, n, dt, 10.0 * n + 5.0, red)
    if dt < 0.05:  # (at 0.1 s the steps pass over it)
        assert (lanes == ":j_0_0").sum() >= 1  # a copy was read on the short lane
    worst = hardest = 0.0
    for vid in np.unique(ids):
        vi = v[ids == vid]
        dec = (vi[:-1] - vi[1:]) / dt
        worst = max(worst, float(np.max(dec[vi[:-1] > 2.0], initial=0.0)))
        hardest = max(hardest, float(np.max(dec, initial=0.0)))
    assert worst <= 1.05 * 4.5, worst
    assert hardest <= 9.0, hardest
    assert max(float(np.min(v[ids == vid])) for vid in np.unique(ids)) < 0.1  # they all stood at the light
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]


def test_a_pose_past_two_short_lanes_is_read_where_sumo_puts_the_copy(tmp_path):
    """tools/road_nets.py short_chain: Hamburg's lane 0 of ``596230215#0`` onto ``20439102#0``,
    through a geometry node's internal lane (0.26 m on 0.53 m of shape) and a 0.35 m edge, both
    within one step at 13.9 m/s. A pose past both was read on the second, at its end
    (SumoDriver._landing), as a stall: the copy written at SUMO's reading of that (5.4 m/s at
    13.7), which SUMO warned of as an emergency braking, and the ego's next speed read from it
    braked the ego at 49 and 59 m/s^2 (2 of 12 egos; Hamburg: 5 egos on :cluster3_1_0/1 at 13-52
    m/s^2). Read where SUMO puts the copy (0.55 m into the junction's lane), no ego brakes beyond
    decel and SUMO reads no emergency braking."""
    net = _road_nets().short_chain_net(tmp_path)
    n, dt = 12, 0.1
    rou = _egos_one_after_another(tmp_path, n, "in mid out", 13.89)
    def lengths(sim):
        assert abs(sim.lane_length(":j1_0_0") - 0.26) < 1e-9 and abs(sim.lane_length("mid_0") - 0.35) < 1e-9

    v, ids, _, log = _logged_run(tmp_path, net, rou, n, dt, 10.0 * n + 20.0, lengths)
    assert len(np.unique(ids)) == n
    worst = max(float(np.max((v[ids == vid][:-1] - v[ids == vid][1:]) / dt)) for vid in np.unique(ids))
    assert worst <= 4.5 + 1e-6, worst  # the curve cap's braking for the junction's lane, at decel
    assert read_safety(log).emergency_brakings() == 0, log.read_text()[-600:]
