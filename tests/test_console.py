"""sumo_pf.sumo.console: SUMO's console (file descriptor 2) goes to a file, Python's stderr stays."""

from __future__ import annotations

import os
import sys

from sumo_pf.sumo.console import sumo_console


def test_sumo_console_keeps_python_stderr(tmp_path, capfd):
    path = tmp_path / "console.txt"
    with sumo_console(path):
        os.write(2, b"Warning: from SUMO\n")  # what libsumo's C++ writes
        print("from python", file=sys.stderr)
    print("after", file=sys.stderr)
    os.write(2, b"fd 2 restored\n")
    err = capfd.readouterr().err
    assert "from python" in err and "after" in err and "fd 2 restored" in err
    assert "from SUMO" not in err
    assert path.read_text() == "Warning: from SUMO\n"
