"""The lane-true path's speed band (sumo_pf.core.reference.SpeedBand, ``_ease``): a spot
sharper than the lane's speed allows (a lane jog where two lane polylines meet) is taken
at that speed by the least deviation that stays in the lane; a real curve keeps its lane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_pf.core.path import Path
from sumo_pf.core.reference import ReferenceError, SpeedBand

from test_reference import KL, _bend, _vertex_distance

V_LANE = 13.89  # [m/s]
A_LAT = 4.0  # [m/s^2]
KV = A_LAT / V_LANE**2  # [1/m] the curvature a car at the lane's speed takes
MARGIN = 0.6  # [m] a 3.2 m lane, 1.8 m body, 10 cm kept from the edge


def _jog(shift: float, over: float, lead: float = 80.0) -> np.ndarray:
    """A straight lane east to x = 0, a straight internal lane to (over, shift), a straight
    lane on east at y = shift: two lane centre lines meeting with a lateral jog (vertices
    as SUMO writes them: the ends of each lane)."""
    return np.array([(-lead, 0.0), (0.0, 0.0), (over, shift), (over + lead, shift)])


def _band(kappa: float = KV, margin: float = MARGIN) -> SpeedBand:
    return SpeedBand(np.array([0.0]), np.array([kappa]), np.array([margin]))


def _true_kappa(p: Path) -> np.ndarray:
    q = p.evaluate(np.arange(0.0, p.length, 0.05))
    psi = np.unwrap(np.arctan2(np.diff(q.y), np.diff(q.x)))
    return np.diff(psi) / 0.05


def test_small_jog_is_taken_at_the_lanes_speed_within_the_lane() -> None:
    P = _jog(0.4, 4.0)
    plain = Path.from_lanes(P, KL)
    eased = Path.from_lanes(P, KL, speed_band=_band())
    # without the band the path follows the jog within 2 cm, far sharper than the speed allows
    assert _vertex_distance(plain, P).max() <= 0.02
    assert np.max(np.abs(plain.kappa)) > 3.0 * KV
    # with it: within the lateral acceleration at the lane's speed (the SQP's linearisation:
    # 3 %), within the lane, and back on the centre line away from the jog
    assert np.max(np.abs(_true_kappa(eased))) <= 1.03 * KV
    assert _vertex_distance(eased, P).max() <= MARGIN + 2e-3
    far = eased.evaluate(np.array([10.0, eased.length - 10.0]))
    assert np.abs(far.y - np.array([0.0, 0.4])).max() <= 0.015
    # the least deviation: an S of two arcs at KV through the jog's centre needs 2 sqrt(y0 / KV)
    # of run, so the path cannot be back on a lane centre line within that of the jog
    q = eased.evaluate(np.arange(0.0, eased.length, 0.25))
    off = np.minimum(np.abs(q.y), np.abs(q.y - 0.4))
    run = q.x[off > 0.015]
    assert run.max() - run.min() >= 2.0 * math.sqrt(0.4 / KV) - 1.0


def test_jog_eased_path_is_point_symmetric_like_the_jog() -> None:
    """The jog is symmetric under a half turn about its centre (2, 0.2); so is the least-deviation path."""
    P = _jog(0.4, 4.0)
    p = Path.from_lanes(P, KL, speed_band=_band())
    q = p.evaluate(np.arange(20.0, p.length - 20.0, 0.5))
    mx, my = 4.0 - q.x, 0.4 - q.y
    back = p.project(mx, my, s_guess=p.length - np.arange(20.0, p.length - 20.0, 0.5), window=10.0)
    assert np.max(np.abs(back.e)) <= 0.01


@pytest.mark.parametrize("r, turn_deg", [(20.0, 90.0), (30.0, 60.0)])
def test_real_curve_sharper_than_its_speed_keeps_its_lane(r: float, turn_deg: float) -> None:
    """A 90 deg arc of 20 m at 13.89 m/s would need a 48 m radius: metres out of the lane, so
    the band leaves the lane-true path exactly as it was (the speed cap slows the car there)."""
    P = _bend(r, math.radians(turn_deg))
    plain = Path.from_lanes(P, KL)
    eased = Path.from_lanes(P, KL, speed_band=_band())
    assert np.array_equal(plain.x, eased.x) and np.array_equal(plain.y, eased.y)


def test_jog_wider_than_the_lane_allows_is_eased_as_far_as_the_lane_allows() -> None:
    """A lane-wide jog (3.2 m over 9 m, netconvert's lane shift at a widening) needs metres
    at the lane's speed; the path takes the gentlest of the band's steps that stays in the
    lane: sharper than KV, but at least 1.6x gentler than the lane-true path (a faster cap)."""
    P = _jog(3.2, 9.0)
    plain = Path.from_lanes(P, KL)
    eased = Path.from_lanes(P, KL, speed_band=_band())
    k_plain, k_eased = np.max(np.abs(_true_kappa(plain))), np.max(np.abs(_true_kappa(eased)))
    assert k_eased > 1.03 * KV
    assert k_eased <= 4.2 * 1.03 * KV
    assert k_eased * 1.6 <= k_plain
    assert _vertex_distance(eased, P).max() <= MARGIN + 2e-3


def test_band_follows_the_chord_stretches() -> None:
    """Only the stretch the band gives a low speed is eased: the jog at 80 m of chord under
    a stretch of 1 1/m from 70 m (no limit there) stays lane-true, under KV it is eased."""
    P = _jog(0.4, 4.0)
    loose = SpeedBand(np.array([0.0, 70.0]), np.array([KV, 1.0]), np.array([MARGIN, MARGIN]))
    assert _vertex_distance(Path.from_lanes(P, KL, speed_band=loose), P).max() <= 0.02
    tight = SpeedBand(np.array([0.0, 70.0]), np.array([1.0, KV]), np.array([MARGIN, MARGIN]))
    assert _vertex_distance(Path.from_lanes(P, KL, speed_band=tight), P).max() > 0.05


@pytest.mark.parametrize("kw, text", [
    (dict(start=[0.0, -1.0], kappa=[KV, KV], margin=[0.5, 0.5]), "ascending"),
    (dict(start=[0.0], kappa=[0.0], margin=[0.5]), "kappa must be > 0"),
    (dict(start=[0.0], kappa=[KV], margin=[-0.1]), "margin >= 0"),
    (dict(start=[0.0, 1.0], kappa=[KV], margin=[0.5]), "one value each"),
])
def test_speed_band_rejects_bad_input_in_one_line(kw: dict, text: str) -> None:
    with pytest.raises(ReferenceError, match=text) as err:
        SpeedBand(**kw)
    assert "\n" not in str(err.value)


@pytest.mark.sumo
@pytest.mark.parametrize("ease", [True, False])
def test_ego_takes_a_lane_jog_at_the_lanes_speed_with_sumo(tmp_path, ease: bool) -> None:
    """tools/road_nets.py jog_net: the internal lane jogs 0.6 m sideways in 4 m at 13.89 m/s.
    SUMO's own car drives it at the limit. The ego's lane-true path follows the jog at up to
    kappa_limit, where the curve cap (a_lat_max 4 m/s^2) slows it below 6 m/s; with the speed
    band (the default) it keeps the limit there and stays in its lane (|lane_dev| <= the
    band's 0.6 m margin, tracking error aside)."""
    from sumo_pf.sumo.loop import EgoSelector, LoopOptions
    from sumo_pf.sumo.run import RunRequest, run_sumo
    from sumo_pf.sumo.scenario import ScenarioFiles

    from test_evaluate import _road_nets

    net = _road_nets().jog_net(tmp_path)
    rou = tmp_path / "r.rou.xml"
    rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
                   '<route id="r" edges="in out"/>'
                   '<vehicle id="e" type="t" route="r" depart="0" departSpeed="max"/></routes>')
    req = RunRequest(ScenarioFiles.from_files(net, [rou]), EgoSelector(ids=frozenset({"e"})),
                     LoopOptions(lane_change="none", ease_jogs=ease), step_length=0.1)
    res, frame = run_sumo(req, keep_rows=True, warn=lambda m: None)
    assert frame is not None and res.egos[0].route_coverage > 0.95
    jog = frame[(frame.x > 60.0) & (frame.x < 150.0)]  # SUMO's coordinates: the jog is at x = 100-104
    if ease:
        # the path's curvature is the spline's through its samples, which rings by up to 7 %
        # above the band's bound where the curvature changes at its full rate (the LP bounds
        # the samples' second differences): the cap sqrt(a_lat / kappa) is then 3.5 % below
        assert jog.v.min() >= V_LANE / math.sqrt(1.07)
        assert jog.lane_dev.abs().max() <= MARGIN + 0.05
    else:
        assert jog.v.min() < 6.0
