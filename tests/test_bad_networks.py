"""Networks and egos as users bring them: gzipped, without internal lanes, far off the path."""

import gzip
import math
import shutil
import subprocess

import numpy as np
import pytest

from sumo_pf.app.cli import main
from sumo_pf.sumo.run import RunRequest, run_sumo
from sumo_pf.sumo.backend import sumo_binary
from sumo_pf.sumo.loop import EgoSelector, LoopOptions
from sumo_pf.sumo.scenario import ScenarioFiles, bundled_networks_dir

pytestmark = pytest.mark.sumo
NETS = bundled_networks_dir()


def _netconvert():
    import os

    return os.path.join(os.path.dirname(sumo_binary()), "netconvert")


def test_gzipped_network_runs(tmp_path, capsys):
    gz = tmp_path / "urban.net.xml.gz"
    with open(NETS / "urban" / "urban.net.xml", "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    code = main(["run", "--net", str(gz), "--routes", str(NETS / "urban" / "urban.rou.xml"),
                 "--ego", "ego", "--step-length", "0.1"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "yes" in out  # the ego completed


def test_network_without_internal_lanes_warns_and_drives(tmp_path, capsys):
    net = tmp_path / "nointernal.net.xml"
    subprocess.run([_netconvert(), "-s", str(NETS / "urban" / "urban.net.xml"), "--no-internal-links",
                    "-o", str(net)], check=True, capture_output=True)
    code = main(["run", "--net", str(net), "--routes", str(NETS / "urban" / "urban.rou.xml"),
                 "--ego", "ego", "--step-length", "0.1"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "no internal junction lanes" in err and "rebuild" in err
    assert "yes" in out


def test_ego_far_off_its_path_converges(tmp_path):
    files = ScenarioFiles.from_config(NETS / "paper" / "straight.sumocfg")
    opts = LoopOptions(longitudinal="constant", speed=10.0, curve_cap=False, initial_e=50.0,
                       initial_theta=math.radians(170.0), end=230.0)
    req = RunRequest(files, EgoSelector(ids=frozenset({"ego"})), opts, step_length=0.05)
    res, frame = run_sumo(req, keep_rows=True)
    (ego,) = res.egos
    for col in ("x", "y", "e", "theta", "gamma"):
        assert np.all(np.isfinite(frame[col]))
    assert ego.completed
    late = frame[frame.t > 80]
    assert late.e.abs().max() < 0.05
    assert (late.lane_id == "path_3").all()  # SUMO has it back on the target lane


def test_lane_change_targets_only_lanes_the_car_may_use(tmp_path):
    from sumo_pf.sumo.network import load_network

    (tmp_path / "n.nod.xml").write_text('<nodes><node id="n0" x="0" y="0"/><node id="n1" x="200" y="0"/>'
                                        '<node id="n2" x="400" y="0"/></nodes>')
    (tmp_path / "n.edg.xml").write_text(
        '<edges><edge id="A" from="n0" to="n1" numLanes="3"><lane index="1" allow="bicycle"/></edge>'
        '<edge id="B" from="n1" to="n2" numLanes="2"><lane index="1" allow="bicycle"/></edge></edges>')
    (tmp_path / "n.con.xml").write_text(
        '<connections><connection from="A" to="B" fromLane="0" toLane="0"/>'
        '<connection from="A" to="B" fromLane="1" toLane="1"/></connections>')
    net = tmp_path / "n.net.xml"
    subprocess.run([_netconvert(), "-n", str(tmp_path / "n.nod.xml"), "-e", str(tmp_path / "n.edg.xml"),
                    "-x", str(tmp_path / "n.con.xml"), "-o", str(net)], check=True, capture_output=True)
    rn = load_network(net)
    seq = rn.lane_sequence(["A", "B"], first_lane=2)  # lane A_2 has no link to B
    lane, _, _, change, _ = seq[0]
    assert lane.getID() == "A_2" and change is not None
    assert change.getID() == "A_0"  # not the nearer bicycle lane A_1
    assert seq[-1][0].getID() == "B_0"
