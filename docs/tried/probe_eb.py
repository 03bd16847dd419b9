"""Probe: what SUMO's driver sees when an ego's copy brakes at 9 m/s^2 (city run onset)."""
import sys, math
sys.path.insert(0, "/work/main/tools"); sys.path.insert(0, "/work/main")
from pathlib import Path
import tempfile
import city_compare as C
from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.egos import EgoConfig
from sumo_pf.core.params import Gains
from sumo_pf.sumo.scenario import ScenarioFiles
import libsumo as L

vid, t_on = sys.argv[1], float(sys.argv[2])
files = ScenarioFiles.from_config("/work/shared/nets/tavf_hamburg/run_simulation.sumocfg")
egos = C._ego_ids(files, 10, "PKW")
tmp = Path(tempfile.mkdtemp())
net = load_network(files.net_file)
with open_backend("libsumo", C._base_args(files, 0.1, t_on + 1.0, tmp / "x.log")) as sim:
    loop = StepLoop(sim, net, EgoSelector(ids=egos, base=EgoConfig(gains=Gains())),
                    LoopOptions(longitudinal="sumo", end=t_on + 1.0, lane_change="none"), warn=lambda m: None)
    while sim.time < t_on - 3.0:
        loop.step()
    while sim.time < t_on + 3.0:
        loop.step()
        t = sim.time
        try:
            ln = L.vehicle.getLaneID(vid); pos = L.vehicle.getLanePosition(vid)
            v = L.vehicle.getSpeed(vid); w = L.vehicle.getSpeedWithoutTraCI(vid)
            lead = L.vehicle.getLeader(vid, 100.0)
            ego = loop.registry.active.get(vid)
            ve = ego.v if ego is not None else float("nan")
            extra = ""
            if lead and lead[0]:
                lid, gap = lead
                extra = (f"leader {lid} gap {gap:.2f} v {L.vehicle.getSpeed(lid):.2f} a {L.vehicle.getAcceleration(lid):.2f} "
                         f"lane {L.vehicle.getLaneID(lid)} ego? {lid in egos}")
            tls = L.vehicle.getNextTLS(vid)
            foes = L.vehicle.getJunctionFoes(vid, 50.0) if hasattr(L.vehicle, "getJunctionFoes") else []
            lat = L.vehicle.getLateralLanePosition(vid); ol = "-"
            print(f"t={t:.1f} lane {ln} lat {lat:.2f} pos {pos:.2f} [231 on {ol}] v_sumo {v:.2f} v_ego {ve:.2f} w {w:.2f} {extra} tls {tls[:1]} "
                  f"foes {[f[0] for f in foes][:4]}", flush=True)
            for f in foes[:3]:
                print("    foe", f, flush=True)
        except Exception as exc:
            print(t, "err", exc)
