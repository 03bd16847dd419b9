"""Controllers by name, by object, and from installed packages (entry-point group
``sumo_pf.controllers``), through ``sumo-pf run --controller NAME`` (issue #14)."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path as FsPath

import numpy as np
import pandas as pd
import pytest

from sumo_pf.core.controllers import (CONTROLLER_NAMES, CONTROLLERS, ENTRY_POINT_GROUP, Controller,
                                      OffsetController, controller_names, is_controller, make_controller)
from sumo_pf.core.params import Gains, Limits, ParameterError

ROOT = FsPath(__file__).resolve().parents[1]


def test_every_builtin_is_a_controller_and_made_with_its_gains():
    for name in CONTROLLER_NAMES:
        c = make_controller(name, Gains(0.7, 0.3), Limits(2.5))
        assert is_controller(c) and isinstance(c, Controller) and c.name == name
    assert make_controller("offset", Gains(0.7, 0.3)).gains == Gains(0.7, 0.3)
    assert set(CONTROLLER_NAMES) == set(CONTROLLERS)


def test_objects_pass_through_and_bad_ones_are_one_line_errors():
    c = OffsetController()
    assert make_controller(c) is c
    with pytest.raises(ParameterError, match="Controller protocol"):
        make_controller(object())
    with pytest.raises(ParameterError, match="unknown controller 'nope'.*offset"):
        make_controller("nope")
    assert not is_controller(OffsetController)  # a class is a factory, not a controller


def _install_tiny(root: FsPath) -> None:
    """A real (if tiny) installed distribution: a module plus a .dist-info with entry points."""
    (root / "tiny_sumo_pf_ctrl.py").write_text(textwrap.dedent('''
        from dataclasses import dataclass
        from sumo_pf.core.controllers import RearAxleController
        from sumo_pf.core.params import Gains, Limits

        @dataclass(frozen=True)
        class Tiny:
            """The rear-axle law under another name (a third party's controller)."""
            gains: Gains = Gains()
            limits: Limits = Limits()
            name: str = "tiny"
            uses_path: bool = False

            def steer(self, obs, vehicle):
                return RearAxleController(self.gains, self.limits).steer(obs, vehicle)

        def make(gains, limits):
            return Tiny(gains, limits)
    '''))
    info = root / "tiny_sumo_pf_ctrl-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tiny-sumo-pf-ctrl\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\ntiny = tiny_sumo_pf_ctrl:make\n")
    (info / "RECORD").write_text("")


def test_entry_point_name_resolves(tmp_path, monkeypatch):
    _install_tiny(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "tiny" in controller_names()
    c = make_controller("tiny", Gains(0.9, 0.2))
    assert c.name == "tiny" and c.gains == Gains(0.9, 0.2) and is_controller(c)


def test_a_study_accepts_an_installed_controller(tmp_path, monkeypatch):
    """batch studies take entry-point names like run and evaluate; unknown names stay errors."""
    from sumo_pf.study.batch import StudyError, parse_study

    study = {"name": "s", "maps": ["urban"], "controllers": ["offset", "tiny"]}
    with pytest.raises(StudyError, match="unknown controller 'tiny'"):
        parse_study(study)
    _install_tiny(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "tiny" in parse_study(study).controllers


@pytest.mark.sumo
def test_sumo_pf_run_with_an_entry_point_controller(tmp_path):
    """`sumo-pf run --controller tiny` drives the ego with the installed package's law: the
    log equals `--controller rear-axle` (what tiny computes) and differs from offset."""
    _install_tiny(tmp_path)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]))
    logs = {}
    for name in ("tiny", "rear-axle", "offset"):
        out = tmp_path / f"{name}.parquet"
        done = subprocess.run([sys.executable, "-m", "sumo_pf.app.cli", "run", "paper/circle", "--end", "15",
                               "--controller", name, "--out", str(out)], capture_output=True, text=True,
                              env=env, cwd=tmp_path, timeout=600)
        assert done.returncode == 0, done.stderr
        logs[name] = pd.read_parquet(out)
        if name == "tiny":
            assert " tiny " in done.stdout  # the summary names it
    a, b, c = logs["tiny"], logs["rear-axle"], logs["offset"]
    assert len(a) == len(b) > 200
    assert np.abs(a.gamma.to_numpy() - b.gamma.to_numpy()).max() < 1e-12
    assert np.abs(a.e.to_numpy() - c.e.to_numpy()).max() > 1e-3  # a different law drove it
    # an unknown name: one line naming the choices, no traceback
    done = subprocess.run([sys.executable, "-m", "sumo_pf.app.cli", "run", "--controller", "nope"],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert done.returncode == 2 and "unknown controller 'nope'" in done.stderr and "tiny" in done.stderr
    assert "Traceback" not in done.stderr


def test_gain_design_traits_come_from_the_controller_not_its_name():
    """The automatic design reads ``gains`` / ``predicted`` off the law itself: the
    built-ins by their attributes, and a user's object the same way (issue #14's seam)."""
    from dataclasses import dataclass

    from sumo_pf.sumo.egos import _design_traits

    lim = Limits()
    assert _design_traits("offset", lim) == (True, False)
    assert _design_traits("rear-axle", lim) == (True, False)
    assert _design_traits("offset-predicted", lim) == (True, True)
    assert _design_traits("stanley", lim) == (False, False)
    assert _design_traits("pure-pursuit", lim) == (False, False)

    @dataclass(frozen=True)
    class MyPredictor:  # a user's law that predicts like offset-predicted, under another name
        gains: Gains = Gains()
        name: str = "mine"
        uses_path: bool = False
        predicted: bool = True

        def steer(self, obs, vehicle):  # pragma: no cover - never stepped here
            raise AssertionError

    @dataclass(frozen=True)
    class MyGainless:
        name: str = "bare"
        uses_path: bool = False

        def steer(self, obs, vehicle):  # pragma: no cover
            raise AssertionError

    assert _design_traits(MyPredictor(), lim) == (True, True)
    assert _design_traits(MyGainless(), lim) == (False, False)
