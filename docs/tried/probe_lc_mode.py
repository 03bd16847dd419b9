"""Probe: a moveToXY-driven copy on lane 0 of tools/road_nets.py's split net, its route needing
lane 1, a car on lane 1 (level with it, or CARPOS=16: 6 m ahead). Prints SUMO's lane-change
state (getLaneChangeState: [0] before, [1] after the lane-change mode's filter), the copy's
getSpeedWithoutTraCI (w) and the car's speed.

    python docs/tried/probe_lc_mode.py alone            # both cars SUMO's own
    python docs/tried/probe_lc_mode.py xy 0             # the copy: moveToXY each step, lane-change mode 0
    python docs/tried/probe_lc_mode.py xy 1             # ... mode 1 (strategic only)
    python docs/tried/probe_lc_mode.py xy 512 change    # ... mode 512 + changeLane(copy, 1) requests
    CARPOS=16 python docs/tried/probe_lc_mode.py xy 0   # the car 6 m ahead
"""
import sys
from pathlib import Path
import os
import tempfile
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import road_nets as rn  # noqa: E402
import libsumo as L  # noqa: E402

TMP = Path(tempfile.mkdtemp())
net = rn.split_net(TMP / "net")
CARPOS = float(os.environ.get("CARPOS", "10"))
rou = TMP / "r.rou.xml"
rou.write_text('<routes><vType id="t" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>'
               + "".join(f'<vehicle id="{v}" type="t" depart="0" departLane="{k}" departPos="{10 if v == "ego" else CARPOS}" '
                         'departSpeed="max"><route edges="in on"/></vehicle>' for v, k in (("ego", 0), ("car", 1)))
               + "</routes>")
variant = sys.argv[1]
lcmode = int(sys.argv[2]) if len(sys.argv) > 2 else 0
req = sys.argv[3] if len(sys.argv) > 3 else ""
DT = 0.1
L.start(["sumo", "-n", str(net), "-r", str(rou), "--step-length", str(DT), "--no-step-log", "true",
         "--collision.action", "warn"])
L.simulationStep()
if variant == "xy":
    L.vehicle.setSpeedMode("ego", 31)
    L.vehicle.setLaneChangeMode("ego", lcmode)
x = None
while L.simulation.getMinExpectedNumber() > 0 and L.simulation.getTime() < 40:
    t = L.simulation.getTime()
    ids = L.vehicle.getIDList()
    if "ego" not in ids:
        print(f"t={t:.1f} ego gone"); break
    xe, ye = L.vehicle.getPosition("ego")
    w = L.vehicle.getSpeedWithoutTraCI("ego")
    v = L.vehicle.getSpeed("ego")
    st0, st1 = L.vehicle.getLaneChangeState("ego", 1)
    vc = L.vehicle.getSpeed("car") if "car" in ids else float("nan")
    xc = L.vehicle.getPosition("car")[0] if "car" in ids else float("nan")
    lane = L.vehicle.getLaneID("ego")
    if "-all" in sys.argv or int(t * 10) % 5 == 0 or variant == "xy" and xe > 240:
        print(f"t={t:.1f} ego {lane} x {xe:.1f} y {ye:.2f} v {v:.2f} w {w:.2f} st0 {st0:#x} st1 {st1:#x} | car x {xc:.1f} v {vc:.2f}  dx {xe - xc:.1f}")
    if variant == "xy":
        if req == "change" and t >= 1.0:
            L.vehicle.changeLane("ego", 1, 1.0)
        if x is None:
            x = xe
        x = x + w * DT
        if x > 292:
            print("end of lane 0 reached"); break
        L.vehicle.setPreviousSpeed("ego", w)
        L.vehicle.moveToXY("ego", "in", 0, x, 58.4, 90.0, 2)
    L.simulationStep()
L.close()
