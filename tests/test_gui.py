"""sumo-gui through the same seam, on a virtual display (Xvfb)."""

import os
import shutil
import subprocess
import sys
import time

import pytest

pytestmark = [
    pytest.mark.sumo,
    pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb (apt-get install xvfb)"),
]


@pytest.fixture
def display():
    num = 90 + os.getpid() % 50
    xvfb = subprocess.Popen(["Xvfb", f":{num}", "-screen", "0", "1280x1024x24"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sock = f"/tmp/.X11-unix/X{num}"
    t0 = time.monotonic()
    while not os.path.exists(sock):  # the display is up when its socket exists
        if xvfb.poll() is not None or time.monotonic() - t0 > 60.0:
            pytest.fail(f"Xvfb :{num} did not start (exit {xvfb.poll()})")
        time.sleep(0.05)
    try:
        yield f":{num}"
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def test_gui_run_equals_the_libsumo_run(display, tmp_path):
    """sumo-gui (over TraCI) simulates exactly what libsumo does: the same ego log, row by row."""
    import json

    import numpy as np
    import pandas as pd

    env = {**os.environ, "DISPLAY": display}
    logs = {}
    for name, extra in (("gui", ["--gui"]), ("libsumo", [])):
        out = tmp_path / f"{name}.csv"
        p = subprocess.run([sys.executable, "-m", "sumo_pf.app.cli", "run", "roundabout", *extra,
                            "--step-length", "0.1", "--out", str(out)],
                           env=env, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        ego = [ln.split() for ln in p.stdout.splitlines() if ln.startswith("ego ") and "controller" not in ln]
        assert ego and ego[0][-1] == "yes", p.stdout  # completed its route
        params = json.loads(json.loads((tmp_path / f"{name}.csv.meta.json").read_text())["sumo_pf.params"])
        assert params["backend"] == name
        logs[name] = pd.read_csv(out)
    a, b = logs["gui"], logs["libsumo"]
    assert len(a) == len(b) > 100 and list(a.veh_id) == list(b.veh_id)
    for c in ("t", "x", "y", "e", "v", "gamma"):
        np.testing.assert_allclose(a[c], b[c], rtol=0, atol=1e-6, err_msg=c)
