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
    time.sleep(1.5)
    try:
        yield f":{num}"
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)


def test_gui_run_completes(display, tmp_path):
    env = {**os.environ, "DISPLAY": display}
    out = tmp_path / "gui.csv"
    p = subprocess.run([sys.executable, "-m", "sumo_pf.app.cli", "run", "roundabout", "--gui",
                        "--step-length", "0.1", "--out", str(out)],
                       env=env, capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr
    assert " yes" in p.stdout
    assert out.stat().st_size > 1000
