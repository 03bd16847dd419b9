#!/usr/bin/env python3
"""Print the paper's figures on both backends side by side (README table).

Usage: python tools/paper_table.py [--dt 0.01] [--scenarios straight circle varying gains]
Late max |e| is max |e| for t >= 20 s (after the transient from e(0) = -10 m).
"""

from __future__ import annotations

import argparse

from sumo_pf.app.paper import run_paper
from sumo_pf.app.paper_sumo import run_paper_sumo
from sumo_pf.core.simulate import summarize


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--scenarios", nargs="+", default=["straight", "circle", "varying", "gains"])
    args = ap.parse_args()
    print(f"| scenario | case | late max abs(e) kinematic [m] | late max abs(e) SUMO [m] | "
          f"max abs(e_kin - e_sumo) [m] | settling kinematic / SUMO [s] |")
    print("|---|---|---|---|---|---|")
    for sc in args.scenarios:
        compare = sc != "gains"
        _, kin = run_paper(sc, dt=args.dt, compare=compare)
        _, sumo = run_paper_sumo(sc, dt=args.dt, compare=compare)
        for a, b in zip(kin, sumo):
            ra, rb = summarize(a.result)[0], summarize(b.result)[0]
            n = min(len(a.result.t), len(b.result.t))
            diff = abs(a.result["e"][:n, 0] - b.result["e"][:n, 0]).max()
            print(f"| {sc} | {a.label} | {ra['late_max_abs_e']:.4g} | {rb['late_max_abs_e']:.4g} | "
                  f"{diff:.3g} | {ra['settling_time']:.2f} / {rb['settling_time']:.2f} |")


if __name__ == "__main__":
    main()
