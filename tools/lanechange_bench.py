"""Cost of SUMO's lane-change query for egos (issue 11 item 4), libsumo.

    python tools/lanechange_bench.py [--egos 20]

Runs networks/scenarios/overtake with ``--egos`` copies of ego0 (departing 3 s apart, on
alternating lanes) driven by sumo_pf with ``lane_change="sumo"`` and prints: the time of one
``vehicle.getLaneChangeState`` call [us], the time of the lane-change part of the step
(``LaneChanger.plans``: the gating, the queries, the wishes decoded, re-plans included) per
ego and step [us], and the number of queries and re-plans. Times are CPU time of this
process (time.process_time: the machine may be shared), libsumo included.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sumo_pf.sumo.backend import open_backend  # noqa: E402
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop  # noqa: E402
from sumo_pf.sumo.network import load_network  # noqa: E402


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--egos", type=int, default=20)
    a = ap.parse_args(argv)
    sc = ROOT / "networks" / "scenarios" / "overtake"
    egos = [f"ego{i}" for i in range(a.egos)]
    with tempfile.TemporaryDirectory() as tmp:
        rou = Path(tmp) / "r.rou.xml"
        trips = "\n".join(f'  <trip id="{e}" type="car" depart="{3 * i}" from="WE" to="WE" departLane="{i % 2}" '
                          'departSpeed="max"/>' for i, e in enumerate(egos))
        head = (sc / "routes.rou.xml").read_text().split('  <trip id="ego0"')[0]
        rou.write_text(head + trips + "\n</routes>\n")
        args = ["-n", str(sc / "net.net.xml"), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true"]
        net = load_network(sc / "net.net.xml")
        with open_backend("libsumo", args) as sim:
            loop = StepLoop(sim, net, EgoSelector(ids=frozenset(egos)), LoopOptions(end=400.0, lane_change="sumo"),
                            warn=lambda m: None)
            lc = loop.lane_changer
            assert lc is not None
            plans = lc.plans
            spent, ego_steps, call_t, calls = [0.0], [0], [], 0

            def timed(sim_, b, t):
                t0 = time.process_time()
                out = plans(sim_, b, t)
                spent[0] += time.process_time() - t0
                ego_steps[0] += len(b)
                return out

            lc.plans = timed  # type: ignore[method-assign]
            replan, in_replan, n_replan = lc._replan, [0.0], [0]

            def timed_replan(*args_, **kw):
                t0 = time.process_time()
                out = replan(*args_, **kw)
                in_replan[0] += time.process_time() - t0
                n_replan[0] += 1
                return out

            lc._replan = timed_replan  # type: ignore[method-assign]
            while not loop.finished(stop_when_egos_done=True):
                loop.step()
                active = list(loop.egos)
                if active and calls < 20000:
                    t0 = time.process_time()
                    for _ in range(200):
                        sim.lane_change_state(active[0], 1)
                    call_t.append((time.process_time() - t0) / 200)
                    calls += 200
            loop.finish_all()
    call_t.sort()
    print(f"getLaneChangeState: {1e6 * call_t[len(call_t) // 2]:.1f} us per call (median of {len(call_t)} x 200)")
    print(f"lane-change step part: {1e6 * spent[0] / max(ego_steps[0], 1):.1f} us per ego and step "
          f"({ego_steps[0]} ego-steps, {lc.queries} queries, {lc.counts['change']} re-plans, "
          f"{lc.counts['abort']} aborts)")
    rest = spent[0] - in_replan[0]
    print(f"  without the re-plans: {1e6 * rest / max(ego_steps[0], 1):.1f} us per ego and step; "
          f"a re-plan (a wish checked, the path rebuilt): {1e3 * in_replan[0] / max(n_replan[0], 1):.1f} ms "
          f"({n_replan[0]} tried)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
