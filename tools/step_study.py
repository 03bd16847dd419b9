#!/usr/bin/env python3
"""Step-length study: how the paper's figures change with the step length (kinematic backend).

For the circle and the varying-curvature scenario (``sumo-pf paper circle|varying --dt DT``,
offset controller and the sensor-ignorant rear-axle baseline) print the late max |e|
(t > ``--late`` s, default 20 s, the converged part the paper's figures discuss) for
dt = 0.01 ... 0.2 s, and its change from dt = 0.01 s.

Usage::

    python tools/step_study.py
    python tools/step_study.py --dt 0.01 0.05 0.1 0.2 --late 30
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path as FsPath

import numpy as np

sys.path.insert(0, str(FsPath(__file__).resolve().parents[1]))

from sumo_pf.study.paper import run_paper


def late_max(run, late: float) -> float:
    r = run.result
    m = np.asarray(r.t) > late
    return float(np.abs(np.asarray(r["e"])[m]).max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dt", type=float, nargs="*", default=[0.01, 0.02, 0.05, 0.1, 0.15, 0.2])
    ap.add_argument("--late", type=float, default=20.0, help="late window starts here [s] (default 20)")
    a = ap.parse_args(argv)
    print(f"late max |e| [m] for t > {a.late:g} s, kinematic backend (sumo-pf paper SCENARIO --dt DT --compare)")
    print(f"{'scenario':9} {'controller':10} {'continuous':>11} "
          + " ".join(f"{'dt=' + format(d, 'g'):>11}" for d in a.dt))
    for name in ("circle", "varying"):
        vals: dict[str, list[float]] = {}
        for dt in [None, *a.dt]:  # None: the paper's continuous-time loop, the reference
            _, runs = run_paper(name, dt=dt, compare=True)
            for run in runs:
                vals.setdefault(run.controller, []).append(late_max(run, a.late))
        for ctrl, v in vals.items():
            print(f"{name:9} {ctrl:10} " + " ".join(f"{x:11.5f}" for x in v))
            print(f"{'':9} {'  vs cont.':10} " + " ".join(f"{x - v[0]:+11.5f}" for x in v))
    return 0


if __name__ == "__main__":
    sys.exit(main())
