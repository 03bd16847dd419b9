"""Faults during a run: Ctrl-C and a dying SUMO keep the log written so far readable."""

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

pytestmark = pytest.mark.sumo


def _start(tmp_path, out, *extra):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "sumo_pf.app.cli", "run", "rural", "--step-length", "0.01",
           "--out", str(out), "--keep-going", *extra]
    return subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for_file(out, timeout=120.0):
    # A CSV log is created (header) when the run starts.
    t0 = time.time()
    while time.time() - t0 < timeout:
        time.sleep(0.2)
        if out.exists():
            return
    raise AssertionError("the run did not start")


def test_ctrl_c_flushes_a_readable_log(tmp_path):
    out = tmp_path / "run.csv"
    p = _start(tmp_path, out)
    _wait_for_file(out)  # the run has started
    time.sleep(8.0)  # the ego departs at t = 15 s of simulated time
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert "interrupted" in stderr
    df = pd.read_csv(out)
    assert len(df) > 0 and set(["t", "veh_id", "e", "lane_id"]) <= set(df.columns)
    assert df.t.is_monotonic_increasing


def test_sumo_dying_under_traci_is_a_clear_error_and_keeps_the_log(tmp_path):
    out = tmp_path / "run.parquet"
    p = _start(tmp_path, out, "--traci")
    time.sleep(14.0)
    kids = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    assert kids, "no SUMO child process found"
    for k in kids:
        os.kill(int(k), signal.SIGKILL)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 2, stderr
    assert "SUMO connection lost" in stderr and "Traceback" not in stderr
    df = pd.read_parquet(out)
    assert len(df) > 0
