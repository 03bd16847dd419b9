"""Issue 11: an ego that cannot go on is treated as SUMO treats its own cars (the watchdog).

SUMO teleports a car that waited (speed <= 0.1 m/s, not at a planned stop) longer than
``--time-to-teleport``. An ego's SUMO copy is written every step, so without the watchdog an
ego that never gets free keeps the run going. The scenario: the bundled traffic_light junction
with a program that holds the ego's approach at red (then green), one car on it.
"""

from __future__ import annotations

import pytest

from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import SMALL_MAX, EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.scenario import bundled_networks_dir
from sumo_pf.sumo.watchdog import parse_sumo_time, wait_limit

pytestmark = pytest.mark.sumo

NET = bundled_networks_dir() / "scenarios" / "traffic_light" / "net.net.xml"
DT = 0.1
TTT = 20.0


def _files(tmp_path, red: float, stop: float | None = None) -> list[str]:
    """SUMO's options: the junction's light red for ``red`` [s] from t=0 (then green), ego0
    from the south to the north; ``stop``: a planned stop of that duration [s] on the way."""
    add = tmp_path / "held.add.xml"
    add.write_text(f'<additional><tlLogic id="C" type="static" programID="held" offset="0">'
                   f'<phase duration="{red:g}" state="rrrrrrr"/><phase duration="100" state="GGGGGGG"/>'
                   f'</tlLogic></additional>\n')
    stop_xml = f'<stop lane="SC_0" endPos="150" duration="{stop:g}"/>' if stop is not None else ""
    rou = tmp_path / "ego.rou.xml"
    rou.write_text('<routes><vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" sigma="0" speedDev="0"/>'
                   f'<trip id="ego0" type="car" depart="0" from="SC" to="CN" departSpeed="max">{stop_xml}</trip>'
                   '</routes>\n')
    return ["-n", str(NET), "-r", str(rou), "-a", str(add), "--step-length", str(DT), "--no-step-log", "true",
            "--no-warnings", "true"]


def _sumo_alone(args: list[str]) -> float:
    """When SUMO teleports ego0 as its own car: the start time [s] of the step it does it in."""
    with open_backend("libsumo", args) as sim:
        while sim.min_expected_number() > 0 and sim.time < 200:
            t = sim.time
            sim.step()
            if "ego0" in sim.starting_teleport_ids():
                return t
    raise AssertionError("SUMO did not teleport its own car")


def _with_ego(args: list[str], small_max: int = SMALL_MAX):
    """The run with ego0 an ego, stepped here to look at the hand-back: (result, loop's rows,
    SUMO's (speed mode, lane-change mode) when the ego was handed back, the step start times of
    SUMO's teleports of ego0, the time SUMO's copy arrived, the time the run ended)."""
    rows: list[tuple[float, float]] = []

    def sink(row):
        rows.extend(zip(row["t"].tolist(), row["v"].tolist()))
    with open_backend("libsumo", args) as sim:
        loop = StepLoop(sim, load_network(NET), EgoSelector(ids=frozenset({"ego0"})), LoopOptions(),
                        sink=sink, warn=lambda m: None)
        loop.small_max = small_max
        modes, teleports, arrived = None, [], None
        while not loop.finished() and sim.time < 500:
            loop.control()
            if loop.done and modes is None and not loop.done[0].completed:
                modes = sim.get_speed_mode("ego0"), sim.get_lane_change_mode("ego0")
            t = sim.time
            sim.step()
            loop.steps += 1
            if "ego0" in sim.starting_teleport_ids():
                teleports.append(t)
            if "ego0" in sim.arrived_ids():
                arrived = sim.time
        end = sim.time
        loop.finish_all()
        return loop.result(), rows, modes, teleports, arrived, end, loop.warnings


@pytest.mark.parametrize("small_max", [SMALL_MAX, 0], ids=["float-step", "array-step"])
def test_stuck_ego_is_handed_back_when_sumo_would_teleport_it(tmp_path, small_max):
    args = _files(tmp_path, red=60.0) + ["--time-to-teleport", f"{TTT:g}"]
    t_sumo = _sumo_alone(args)
    res, rows, modes, teleports, arrived, end, warnings = _with_ego(args, small_max)
    (e,) = res.egos
    assert e.end_reason == "stuck" and not e.completed
    # SUMO's rule on the ego's own speed: the ego stands from the control step before its first
    # logged v <= 0.1 m/s (a row logs the speed of the step before); its copy, written a step
    # ahead, a step earlier, so SUMO's count for the copy passes 20 s at t_halt + 20 s - dt
    t_halt = next(t for t, v in rows if v <= 0.1) - DT
    assert e.end_time == pytest.approx(t_halt + TTT - DT, abs=1e-6)
    assert e.end_time == pytest.approx(t_sumo, abs=1e-6)  # when SUMO teleports its own car there
    assert rows[-1][0] < e.end_time  # no row (and no pose written) in the step it was handed back
    assert modes == (31, 1621)  # SUMO's car again
    assert teleports == [pytest.approx(t_sumo, abs=1e-6)]  # ... which SUMO teleports in that same step
    assert arrived is not None and end == pytest.approx(arrived)  # and the run ends by itself
    (w,) = [m for m in warnings if "stuck" in m]
    assert "ego0" in w and "'SC_0'" in w and "time-to-teleport 20" in w


@pytest.mark.parametrize("ttt", ["-1", "0"])
def test_no_stuck_ego_when_sumo_never_teleports(tmp_path, ttt):
    """time-to-teleport <= 0: SUMO never teleports, so the ego waits for the light (310 s,
    longer than SUMO's default 300 s) and arrives, as SUMO's own car would."""
    res, rows, modes, teleports, arrived, end, _ = _with_ego(_files(tmp_path, red=330.0) +
                                                            ["--time-to-teleport", ttt])
    (e,) = res.egos
    assert e.completed and e.end_reason == "arrived", e.end_reason
    stood = sum(DT for _, v in rows if v <= 0.1)
    assert stood > 300.0 and not teleports


def test_planned_stop_is_not_stuck(tmp_path):
    """A stop in the route longer than time-to-teleport is no waiting (SUMO counts none there)."""
    res, rows, _, teleports, _, _, _ = _with_ego(_files(tmp_path, red=1.0, stop=40.0) +
                                                 ["--time-to-teleport", f"{TTT:g}"])
    (e,) = res.egos
    assert e.completed and e.end_reason == "arrived", e.end_reason
    assert sum(DT for _, v in rows if v <= 0.1) > 38.0 and not teleports


def test_time_to_teleport_values():
    assert parse_sumo_time("300") == 300.0 and parse_sumo_time("20.5") == 20.5
    assert parse_sumo_time("0:05:00") == 300.0 and parse_sumo_time("1:00:00:10") == 86410.0
    assert wait_limit(20.0, 0.1) == 200 and wait_limit(20.05, 0.1) == 200 and wait_limit(0.3, 0.1) == 3
    assert wait_limit(-1.0, 0.1) is None and wait_limit(0.0, 0.1) is None
