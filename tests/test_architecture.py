"""The core never imports SUMO; importing the package does no work."""

import subprocess
import sys
from pathlib import Path

CORE = Path(__file__).resolve().parents[1] / "sumo_pf" / "core"


def test_core_sources_do_not_import_sumo():
    banned = ("libsumo", "traci", "sumolib")
    for f in CORE.glob("*.py"):
        text = f.read_text()
        for name in banned:
            assert f"import {name}" not in text and f"from {name}" not in text, f"{f.name} imports {name}"


def test_importing_core_loads_no_sumo_module():
    code = (
        "import sys, sumo_pf.core.path, sumo_pf.core.model, sumo_pf.core.controllers, "
        "sumo_pf.core.stability, sumo_pf.core.simulate, sumo_pf.core.params\n"
        "bad=[m for m in sys.modules if m.split('.')[0] in ('libsumo','traci','sumolib')]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_cli_import_is_light():
    code = "import sys, sumo_pf.app.cli\nprint(','.join(m for m in ('libsumo','traci','matplotlib','dask') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
