"""Probe (session 14): one ego's speed read and write-back each step in the Hamburg city run
(issue 11: the other cars' emergency brakings behind egos). Usage: probe_writeback.py VEH T0 T1
prints, for VEH between T0 and T1 [s], SUMO's choice for its copy, the hold, the speed written and
the copy lead."""
import sys, math, tempfile
sys.path.insert(0, "/work/main/tools"); sys.path.insert(0, "/work/main")
from pathlib import Path
import city_compare as C
from sumo_pf.sumo import driver as D
from sumo_pf.sumo.backend import open_backend
from sumo_pf.sumo.loop import EgoSelector, LoopOptions, StepLoop
from sumo_pf.sumo.network import load_network
from sumo_pf.sumo.egos import EgoConfig
from sumo_pf.core.params import Gains
from sumo_pf.sumo.scenario import ScenarioFiles
import libsumo as L
VID, T0, T1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
orig_wb = D.SumoDriver.write_back
orig_sp = D.SumoDriver.speed
def speed(self, veh_id, v_now, lane_id="", lane_pos=math.nan):
    held = self._held.get(veh_id); w_raw = self.sim.get_speed_without_traci(veh_id)
    out = orig_sp(self, veh_id, v_now, lane_id, lane_pos)
    if veh_id == VID and T0 <= self.sim.time <= T1:
        print(f"t={self.sim.time:.1f} SPEED v_now {v_now:.3f} lane {lane_id} pos {lane_pos:.2f} v_sumo {L.vehicle.getSpeed(veh_id):.3f} w_raw {w_raw:.3f} held {held} lead_used {self._lead_used.get(veh_id)} -> {out:.3f}")
    return out
def write_back(self, veh_ids, speeds, edge_ids, lane_indices, x, y, angle_deg, keep_route, match_threshold, lane_ids_now):
    calls = []
    o = self.sim.set_speed_move_xy
    def rec(*a, **k):
        calls.append(a); return o(*a, **k)
    self.sim.set_speed_move_xy = rec
    try:
        return orig_wb(self, veh_ids, speeds, edge_ids, lane_indices, x, y, angle_deg, keep_route, match_threshold, lane_ids_now)
    finally:
        self.sim.set_speed_move_xy = o
        if T0 <= self.sim.time <= T1 and VID in list(veh_ids):
            i = list(veh_ids).index(VID); a = calls[0]
            print(f"t={self.sim.time:.1f} WRITE v {float(list(speeds)[i]):.3f} -> written {list(a[1])[i]:.3f} hint {a[2][i]}_{a[3][i]} now {lane_ids_now[i]} held {self._held.get(VID)} lead {self._lead.get(VID)}")
D.SumoDriver.speed = speed; D.SumoDriver.write_back = write_back
files = ScenarioFiles.from_config("/work/shared/nets/tavf_hamburg/run_simulation.sumocfg")
egos = C._ego_ids(files, 10, "PKW")
tmp = Path(tempfile.mkdtemp())
net = load_network(files.net_file)
with open_backend("libsumo", C._base_args(files, 0.1, T1 + 1.0, tmp / "x.log")) as sim:
    loop = StepLoop(sim, net, EgoSelector(ids=egos, base=EgoConfig(gains=Gains())),
                    LoopOptions(longitudinal="sumo", end=T1 + 1.0, lane_change="none"), warn=lambda m: None)
    while sim.time < T1:
        loop.step()
