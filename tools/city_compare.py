"""Issue 11 "Done when": a real city scenario with its published demand, every N-th car an ego,
against the same demand under SUMO alone.

    python tools/city_compare.py [--config ../shared/nets/tavf_hamburg/run_simulation.sumocfg]
                                 [--end 900] [--every 10] [--step-length 0.1] [--longitudinal sumo]
                                 [--lane-change none]

Reports: red-light crossings by egos (an ego entering a junction while the light of its link
shows red, from getNextTLS just before), collisions, emergency brakings, emergency stops and
teleports (SUMO's own warnings, --collision.check-junctions), and the egos' travel times
against the same cars driven by SUMO (ratio p5 / median / p95 / worst).
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sumo_pf.core.params import Gains  # noqa: E402
from sumo_pf.core.stability import DesignedGains  # noqa: E402
from sumo_pf.sumo.backend import open_backend  # noqa: E402
from sumo_pf.sumo.console import sumo_console  # noqa: E402
from sumo_pf.sumo.egos import EgoConfig  # noqa: E402
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop  # noqa: E402
from sumo_pf.sumo.network import load_network  # noqa: E402
from sumo_pf.sumo.safety import read_safety, safety_args  # noqa: E402
from sumo_pf.sumo.scenario import ScenarioFiles  # noqa: E402

DEFAULT = ROOT.parent / "shared" / "nets" / "tavf_hamburg" / "run_simulation.sumocfg"


def _ego_ids(files: ScenarioFiles, every: int, prefix: str) -> frozenset[str]:
    """Every ``every``-th vehicle id of the form <prefix><number> in the route files."""
    ids = set()
    cfg_dir = files.config.parent if files.config else Path(".")
    import gzip
    import xml.etree.ElementTree as ET

    root = ET.parse(files.config).getroot()
    el = root.find(".//route-files")
    for name in (el.get("value") if el is not None else "").split(","):
        p = cfg_dir / name.strip()
        if not p.exists():
            continue
        text = (gzip.open(p, "rt") if p.suffix == ".gz" else open(p)).read()
        for m in re.finditer(r'id="(' + re.escape(prefix) + r'(\d+))"', text):
            if int(m.group(2)) % every == 0:
                ids.add(m.group(1))
    return frozenset(ids)


def _base_args(files, dt, end, log):
    return (list(files.sumo_args) + ["--step-length", str(dt), "--end", str(end), "--no-step-log", "true",
                                     "--no-warnings", "false", "--duration-log.disable", "true"]
            + safety_args(log))


def reference(files, dt, end, tmp, extra=(), name="ref"):
    """SUMO alone: each car's travel time [s] and SUMO's safety report; ``extra``: SUMO options
    appended (the chaos floor's perturbation)."""
    log = tmp / f"{name}.log"
    dep, trip = {}, {}
    with sumo_console(tmp / f"{name}.console.txt"), \
            open_backend("libsumo", _base_args(files, dt, end, log) + list(extra)) as sim:
        while sim.time < end - 1e-9 and sim.min_expected_number() > 0:
            sim.step()
            for v in sim.departed_ids():
                dep[v] = sim.time
            for v in sim.arrived_ids():
                if v in dep:
                    trip[v] = sim.time - dep[v]
    return trip, read_safety(log)


class _RedLightWatch:
    """Counts egos entering a junction while the next light of their lane showed red."""

    def __init__(self, loop: StepLoop) -> None:
        self.loop = loop
        self.last: dict[str, tuple[str, str]] = {}
        self.crossings: list[tuple[float, str, float]] = []

    def before(self) -> None:
        sim = self.loop.sim
        self.last = {}
        for vid in self.loop.egos:
            try:
                lane = sim.get_lane_id(vid)
                tls = sim.get_next_tls(vid)
                to_end = sim.lane_length(lane) - sim.get_lane_position(vid) if lane else 0.0
            except Exception:
                continue
            # only a light at the end of the current lane: the junction the ego enters next
            if tls and tls[0][2] <= to_end + 1.0:
                self.last[vid] = (lane, tls[0][3])

    def after(self) -> None:
        sim = self.loop.sim
        for vid, (lane, state) in self.last.items():
            if vid not in self.loop.egos:
                continue
            try:
                now = sim.get_lane_id(vid)
            except Exception:
                continue
            if now.startswith(":") and not lane.startswith(":") and state in "rR":
                self.crossings.append((sim.time, vid, sim.get_speed(vid)))


def with_egos(files, dt, end, egos, longitudinal, tmp, gains="paper", lane_change="none", extra=()):
    log = tmp / "ego.log"
    net = load_network(files.net_file)
    with sumo_console(tmp / "ego.console.txt"), \
            open_backend("libsumo", _base_args(files, dt, end, log) + list(extra)) as sim:
        speeds: dict[str, list[float]] = {}
        times: dict[str, list[float]] = {}
        lanes: dict[str, list[str]] = {}
        kappas: dict[str, list[float]] = {}
        capped: dict[str, list[float]] = {}  # per step: the speed SUMO's driver chose minus the one driven
        pre = {"cur": {}, "prev": {}}

        def sink(row):  # the egos' true speeds (SUMO's warnings also read its implied speed)
            for vid, v, t, ln, k in zip(row["veh_id"].tolist(), row["v"].tolist(), row["t"].tolist(),
                                        row["lane_id"].tolist(), row["kappa"].tolist()):
                speeds.setdefault(vid, []).append(v)
                times.setdefault(vid, []).append(t)
                lanes.setdefault(vid, []).append(ln)
                kappas.setdefault(vid, []).append(k)
                w = pre["prev"].get(vid)
                capped.setdefault(vid, []).append(max(w - v, 0.0) if w is not None else 0.0)

        base = EgoConfig(gains=DesignedGains() if gains == "designed" else Gains())
        loop = StepLoop(sim, net, EgoSelector(ids=egos, base=base),
                        LoopOptions(longitudinal=longitudinal, end=end, lane_change=lane_change),
                        sink=sink, warn=lambda m: None)
        speeds_fn = loop.longitudinal.speeds

        def recorded(sim_, inputs, dt_, arr, remove):  # SUMO's driver's choice, before the curve cap
            v = speeds_fn(sim_, inputs, dt_, arr, remove)
            pre["prev"], pre["cur"] = pre["cur"], dict(zip(inputs.ids, v.tolist()))
            return v

        loop.longitudinal.speeds = recorded
        watch = _RedLightWatch(loop)
        step = loop.step

        dep: dict[str, float] = {}
        everyone: dict[str, float] = {}  # every car's travel time [s] (the egos' and the others')

        def watched_step():
            watch.before()
            step()
            watch.after()
            for v in sim.departed_ids():
                dep[v] = sim.time
            for v in sim.arrived_ids():
                if v in dep:
                    everyone[v] = sim.time - dep[v]

        loop.step = watched_step
        res = loop.run()
        if loop.lane_changer is not None:
            lc = loop.lane_changer
            res.lane_changes = (lc.counts["change"], lc.counts["abort"], lc.queries, lc.counts.get("route", 0),
                                lc.counts.get("postpone", 0))
    trip = {e.veh_id: e.end_time - e.depart_time for e in res.egos if e.completed}
    res.true_speeds = speeds
    res.true_times = times
    res.true_lanes = lanes
    res.true_kappas = kappas
    res.capped = capped
    res.everyone = everyone
    return trip, read_safety(log), watch.crossings, res


def _write_csv(path, header, rows) -> None:
    """A CSV file at ``path``: the ``header`` names, then one line per row (values as str())."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def _changed_lane(lanes: list[str], k: int, back: int) -> bool:
    """Did the ego's lane on the edge of ``lanes[k]`` have another index in the ``back``
    steps before step k (its own lane change: a route-plan blend or a model's change)?"""
    edge, _, idx = lanes[k].rpartition("_")
    return any(ln.rpartition("_")[0] == edge and ln.rpartition("_")[2] != idx for ln in lanes[max(k - back, 0):k])


def _details(a, res, trip, ref_trip) -> None:
    """Per-trip time losses and braking onsets (--trips, --onsets)."""
    dt = a.step_length
    ts, lanes, kap, cap = res.true_speeds, res.true_lanes, res.true_kappas, res.capped
    onsets = []
    for vid, v in ts.items():
        dec = -np.diff(np.asarray(v)) / dt
        for k in np.flatnonzero((dec >= 9.0 - 1e-6) & np.r_[True, dec[:-1] < 9.0 - 1e-6]).tolist():
            onsets.append((res.true_times[vid][k + 1], vid, lanes[vid][k + 1], v[k], v[k + 1], kap[vid][k + 1],
                           cap[vid][k + 1], _changed_lane(lanes[vid], k + 1, int(round(2.0 / dt)))))
    if onsets:
        internal = sum(1 for o in onsets if o[2].startswith(":"))
        changed = [o for o in onsets if o[7]]
        print(f"  braking onsets >= 9 m/s^2: {len(onsets)}, {internal} on internal lanes; with the curve cap "
              f"binding (SUMO's choice above the speed driven) {sum(1 for o in onsets if o[6] > 1e-3)}; "
              f"within 2 s of the ego's own lane change on the edge {len(changed)} "
              f"({len({o[1] for o in changed})} of {len({o[1] for o in onsets})} egos)")
    if a.onsets:
        _write_csv(a.onsets, ("t", "veh_id", "lane_id", "v_before", "v_after", "kappa", "capped_by",
                              "after_lane_change"), onsets)
    rows = []
    for vid in sorted(set(trip) & set(ref_trip)):
        v = np.asarray(ts.get(vid, []))
        c = np.asarray(cap.get(vid, []))
        w = c + v  # the speed SUMO's driver chose for the step
        lost_cap = float(np.sum(np.where(w > 0.1, c / np.maximum(w, 0.1), 0.0)) * dt)  # time lost to the cap [s]
        stopped = float(np.sum(v < 0.1) * dt)
        rows.append((vid, trip[vid], ref_trip[vid], trip[vid] / ref_trip[vid], lost_cap, stopped))
    if rows:
        r = np.array([x[3] for x in rows])
        slow = sorted(rows, key=lambda x: -x[3])[:5]
        print("  slowest egos (trip / SUMO's [s], time lost to the curve cap [s], time stopped [s]):")
        for x in slow:
            print(f"    {x[0]}: {x[1]:.1f} / {x[2]:.1f} = {x[3]:.2f}, cap {x[4]:.1f}, stopped {x[5]:.1f}")
        print(f"  over all {len(rows)} trips: time lost to the cap median {np.median([x[4] for x in rows]):.1f} s, "
              f"excess trip time median {np.median([x[1] - x[2] for x in rows]):.1f} s "
              f"(ratio median {np.median(r):.2f})")
    if a.trips:
        _write_csv(a.trips, ("veh_id", "trip", "ref_trip", "ratio", "lost_to_cap", "stopped"), rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(DEFAULT))
    ap.add_argument("--end", type=float, default=900.0)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--prefix", default="PKW")
    ap.add_argument("--step-length", type=float, default=0.1)
    ap.add_argument("--longitudinal", default="sumo", choices=("sumo", "follow"))
    ap.add_argument("--lane-change", default="none", choices=("sumo", "none"),
                    help="egos change lanes as SUMO's lane-change model decides (sumo) or keep the route's plan")
    ap.add_argument("--keep", default=None, help="keep SUMO's message logs in this folder")
    ap.add_argument("--gains", default="paper", choices=("paper", "designed"),
                    help="the egos' gains: Table I (the library's EgoConfig default) or designed for each ego")
    ap.add_argument("--trips", default=None, help="CSV of each ego trip against SUMO's, with where it lost time")
    ap.add_argument("--onsets", default=None, help="CSV of the egos' braking onsets >= 9 m/s^2 (true speed)")
    ap.add_argument("--floor", default=None, metavar="SUMO_ARGS",
                    help='also run SUMO alone a second time with these SUMO options (e.g. "--seed 1") and report '
                         "its travel times of the same cars against the first run: what a city's chaos alone "
                         "gives the ratio, without any ego")
    ap.add_argument("--sumo", default=None, metavar="SUMO_ARGS",
                    help='SUMO options for both runs, SUMO alone and with the egos (e.g. "--seed 1"): the same '
                         "comparison on another realisation of the city's traffic")
    a = ap.parse_args(argv)
    if not Path(a.config).exists():
        print(f"config {a.config} not found (../shared/nets is needed)", file=sys.stderr)
        return 2
    files = ScenarioFiles.from_config(a.config)
    egos = _ego_ids(files, a.every, a.prefix)
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(a.keep or t)
        tmp.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        both_args = a.sumo.split() if a.sumo else []
        ref_trip, ref_s = reference(files, a.step_length, a.end, tmp, both_args)
        t1 = time.perf_counter()
        floor = None
        if a.floor:
            floor = reference(files, a.step_length, a.end, tmp, both_args + a.floor.split(), "floor")
        trip, s, red, res = with_egos(files, a.step_length, a.end, egos, a.longitudinal, tmp, a.gains,
                                      a.lane_change, both_args)
        t2 = time.perf_counter()
    driven = [e for e in res.egos if not e.end_reason.startswith("not driven")]
    both = sorted(set(trip) & set(ref_trip))
    ratio = np.array([trip[e] / ref_trip[e] for e in both])
    print(f"{a.config}: {a.end:g} s at {a.step_length:g} s, longitudinal {a.longitudinal}, gains {a.gains}, "
          f"every {a.every}th {a.prefix} an ego, lane changes {a.lane_change}: {len(driven)} egos driven "
          f"({len(res.egos) - len(driven)} left to SUMO)")
    print(f"wall: reference {t1 - t0:.0f} s, with egos {t2 - t1:.0f} s")
    lc = getattr(res, "lane_changes", None)
    if lc is not None:
        print(f"lane changes: {lc[0]} re-plans, {lc[1]} aborted in the blend, {lc[2]} lane-change states read; "
              f"the route plan's: {lc[3]} started when SUMO's state said free, {lc[4]} postponed (blocked)")
    print(f"red-light crossings by egos: {len(red)} by {len({v for _, v, _ in red})} egos"
          + (f" (median speed {np.median([x for *_, x in red]):.1f} m/s)" if red else ""))
    egoset = {e.veh_id for e in driven}
    for label, rep in (("SUMO alone", ref_s), ("with egos", s)):
        stops = sum(v.emergency_stops for v in rep.vehicles.values())
        tele = sum(v.teleports for v in rep.vehicles.values())
        print(f"{label:>11}: collisions {len(rep.collisions)}, emergency brakings {rep.emergency_brakings()}, "
              f"emergency stops {stops}, teleports {tele}")
    eb_ego = s.emergency_brakings(egoset)
    col_ego = sum(1 for c in s.collisions if set(c) & egoset)
    ts = getattr(res, "true_speeds", {})
    tt = getattr(res, "true_times", {})
    pose = sum(s.pose_brakings(e, tt[e], ts[e], 4.5) for e in egoset if e in ts and e in tt)
    print(f"  of which involve egos: collisions {col_ego}, emergency brakings by egos {eb_ego} ({pose} of them "
          f"their pose's: true speed within decel), by their collision/SSM partners {s.caused_brakings(egoset)}")
    if col_ego:  # who ran into whom (SUMO names the collider first)
        by: dict[tuple[str, str], int] = {}
        for a_, b_ in s.collisions:
            for who, role in ((a_, "ran into a car"), (b_, "was run into")):
                if who in egoset:
                    by[(who, role)] = by.get((who, role), 0) + 1
        top = sorted(by.items(), key=lambda kv: -kv[1])[:6]
        print("  collisions with egos, by ego: " + ", ".join(f"{e} {role} {n}x" for (e, role), n in top))
    # the same ids under SUMO alone: SUMO's own cars stand at the waiting position of some
    # cluster junctions' internal junctions, which the crossing cars ignore (docs/history.md)
    alone = [c for c in ref_s.collisions if set(c) & egoset]
    per_id: dict[str, int] = {}
    for c in alone:
        for e in set(c) & egoset:
            per_id[e] = per_id.get(e, 0) + 1
    top_alone = sorted(per_id.items(), key=lambda kv: -kv[1])[:4]
    print(f"  SUMO alone, the same ids: collisions {len(alone)}"
          + (" (" + ", ".join(f"{e} {n}x" for e, n in top_alone) + ")" if alone else ""))
    # SUMO's criterion (decel >= emergencyDecel, 9 m/s^2 here), on the egos' true speeds
    hard = above = 0
    for v in getattr(res, "true_speeds", {}).values():
        dec = -np.diff(np.asarray(v)) / a.step_length if len(v) > 1 else np.zeros(0)
        hard += int(np.sum((dec[1:] >= 9.0 - 1e-6) & (dec[:-1] < 9.0 - 1e-6)))
        hard += int(len(dec) > 0 and dec[0] >= 9.0 - 1e-6)
        above += int(np.sum(dec > 4.5 + 1e-6))
    print(f"  egos' true speeds: {hard} emergency braking onsets (>= 9 m/s^2), {above} steps braking above 4.5 m/s^2")
    _details(a, res, trip, ref_trip)
    for label, rep in (("SUMO alone", ref_s), ("with egos", s)):
        print(f"SUMO's warnings by kind, {label}: {rep.warnings.total}")
        for line in rep.warnings.lines("  "):
            print(line)
    reasons = {}
    for e in res.egos:
        reasons[e.end_reason.split(":")[0]] = reasons.get(e.end_reason.split(":")[0], 0) + 1
    print(f"ego end reasons: {reasons}")
    if len(ratio):
        print(f"travel time ego/SUMO over {len(ratio)} trips: p5 {np.percentile(ratio, 5):.3f}, median "
              f"{np.median(ratio):.3f}, p95 {np.percentile(ratio, 95):.3f}, worst {ratio.max():.3f}")
    others = getattr(res, "everyone", {})
    ob = sorted(set(others) & set(ref_trip) - egos)
    if ob:  # do the egos slow the traffic, or themselves?
        r = np.array([others[e] / ref_trip[e] for e in ob])
        print(f"travel time of the other cars (not egos), with egos / SUMO alone, over {len(r)} trips: p5 "
              f"{np.percentile(r, 5):.3f}, median {np.median(r):.3f}, p95 {np.percentile(r, 95):.3f}, "
              f"worst {r.max():.3f}")
    if floor is not None:
        f_trip, f_s = floor
        fb = sorted(set(f_trip) & set(ref_trip) & egos)
        fr = np.array([f_trip[e] / ref_trip[e] for e in fb])
        stops = sum(v.emergency_stops for v in f_s.vehicles.values())
        tele = sum(v.teleports for v in f_s.vehicles.values())
        print(f"chaos floor, SUMO alone with {a.floor}: collisions {len(f_s.collisions)}, emergency brakings "
              f"{f_s.emergency_brakings()}, emergency stops {stops}, teleports {tele}")
        if len(fr):
            print(f"  travel time of the same cars, SUMO ({a.floor}) / SUMO, over {len(fr)} trips: p5 "
                  f"{np.percentile(fr, 5):.3f}, median {np.median(fr):.3f}, p95 {np.percentile(fr, 95):.3f}, "
                  f"worst {fr.max():.3f}, best {fr.min():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
