"""A fast start (issue 13): ``--help`` and ``--version`` load no heavy module; the command line
explains typos and SUMO habits in one line."""

import subprocess
import sys

import pytest

from sumo_pf.app.cli import main

HEAVY = ("numpy", "pandas", "pyarrow", "scipy", "matplotlib", "dask", "distributed", "libsumo", "traci", "sumolib")

_PROBE = """
import sys
from sumo_pf.app.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print("LOADED=" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize("argv", [["--help"], ["--version"], []])
def test_help_and_version_import_no_heavy_module(argv):
    out = subprocess.run([sys.executable, "-c", _PROBE.format(argv=argv, heavy=HEAVY)],
                         capture_output=True, text=True, check=True).stdout
    loaded = [ln for ln in out.splitlines() if ln.startswith("LOADED=")]
    assert loaded == ["LOADED="], out


def test_a_command_help_still_lists_its_options(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--controller" in text and "--ego-type" in text and "after '--'" in text


def _error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err.strip().splitlines()[-1]


def test_misspelt_option_suggests_the_right_one(capsys):
    assert _error(["run", "--controler", "stanley"], capsys) == \
        "sumo-pf run: error: unknown option --controler: did you mean --controller?"
    assert "did you mean --kappa0?" in _error(["analyze", "--kapa0", "0.1"], capsys)


def test_sumo_option_before_the_separator_says_where_it_goes(capsys):
    msg = _error(["run", "my.sumocfg", "--seed", "7"], capsys)
    assert "--seed is a SUMO option" in msg and "sumo-pf run my.sumocfg -- --seed 7" in msg


def test_sumo_style_config_option_is_accepted(capsys):
    # -c names the config as for SUMO: a missing file is reported as the config, not as a bad option
    assert main(["run", "-c", "no/such.sumocfg"]) == 2
    assert "SUMO config no/such.sumocfg does not exist" in capsys.readouterr().err


def test_gui_without_a_display_fails_at_once_naming_the_fix(tmp_path):
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "sumo_pf.app.cli", "run", "roundabout", "--gui", "--end", "5"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "DISPLAY" in p.stderr and "xvfb-run" in p.stderr and "Retrying" not in p.stderr + p.stdout
    assert len(p.stderr.strip().splitlines()) == 1 and not p.stdout


@pytest.mark.sumo
def test_traci_run_keeps_tracis_retry_chatter_off_stdout():
    p = subprocess.run([sys.executable, "-m", "sumo_pf.app.cli", "run", "roundabout", "--traci",
                        "--step-length", "0.1", "--end", "60"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[0].split()[:2] == ["ego", "controller"] and "Retrying" not in p.stdout
    assert lines[-1].startswith("600 steps of 0.1 s, 60.00 s simulated")


def test_probe_tool_help_does_not_run_the_probe():
    from pathlib import Path

    tool = Path(__file__).resolve().parents[1] / "tools" / "probe_sumo_conventions.py"
    p = subprocess.run([sys.executable, str(tool), "--help"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.startswith("usage: probe_sumo_conventions.py")
    assert "network built" not in p.stdout
