"""Faults during a run: Ctrl-C and a dying SUMO keep the log written so far readable.

Deterministic: each fault is injected on an observed event (the run's own progress line
on stderr once the ego, departing at t = 15 s, has been steered until t = 20 s), never
after a wall-clock sleep; from that line the run has about 80 % of its ~110 s of
simulated time left (seconds of wall time), so the fault always lands inside it.
"""

import os
import signal
import subprocess
import sys

import pandas as pd
import pytest

pytestmark = pytest.mark.sumo


def _start(tmp_path, out, *extra):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "sumo_pf.app.cli", "run", "rural", "--step-length", "0.01",
           "--out", str(out), "--keep-going", *extra]
    # SIGINT back to its default in the child: a test run started in the background of a
    # non-interactive shell inherits SIGINT ignored, and Python then installs no
    # KeyboardInterrupt handler (the Ctrl-C below would be lost, the run go to its end)
    return subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_until_steering(p) -> list[str]:
    """Read the run's stderr until its progress line says the ego has been steered for a
    while (t = 20 s, 5 s after its departure); returns the lines read."""
    lines = []
    steered = False
    for line in p.stderr:
        lines.append(line)
        steered = steered or "ego ego steered" in line
        if steered and "1 ego(s) steered" in line:
            return lines
    p.wait()
    raise AssertionError(f"the run ended (exit {p.returncode}) before steering its ego: {''.join(lines)}")


def test_ctrl_c_flushes_a_readable_log(tmp_path):
    out = tmp_path / "run.csv"
    p = _start(tmp_path, out)
    before = _wait_until_steering(p)
    assert out.exists()  # a CSV log exists (with its header) from the start
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    stderr = "".join(before) + stderr
    assert p.returncode == 130, stderr
    assert "interrupted" in stderr
    df = pd.read_csv(out)
    assert len(df) > 0 and set(["t", "veh_id", "e", "lane_id"]) <= set(df.columns)
    assert df.t.is_monotonic_increasing
    assert 15.0 - 1e-9 <= df.t.iloc[0] and df.t.iloc[-1] >= 20.0 - 0.02  # from departure past the line


def test_sumo_dying_under_traci_is_a_clear_error_and_keeps_the_log(tmp_path):
    out = tmp_path / "run.parquet"
    p = _start(tmp_path, out, "--traci")
    _wait_until_steering(p)
    kids = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
    assert kids, "no SUMO child process found"
    for k in kids:
        os.kill(int(k), signal.SIGKILL)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 2, stderr
    assert "SUMO connection lost" in stderr and "Traceback" not in stderr
    df = pd.read_parquet(out)
    assert len(df) > 0
