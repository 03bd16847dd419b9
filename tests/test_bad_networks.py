"""Networks and egos as users bring them: gzipped, without internal lanes, far off the path."""

import gzip
import math
import shutil
import subprocess

import numpy as np
import pytest

from sumo_pf.app.cli import main
from sumo_pf.app.run import RunRequest, run_sumo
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
