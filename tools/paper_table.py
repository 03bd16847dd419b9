#!/usr/bin/env python3
"""Print the paper's figures on both backends side by side (README table).

Usage: python tools/paper_table.py [--dt 0.01] [--scenarios straight circle varying gains]
Late max |e| is max |e| for t >= 20 s (after the transient from e(0) = -10 m). Continuous
time is the paper's loop (the reference); kinematic dt and SUMO dt are the sampled-data loop
without and with SUMO (same step), so their difference isolates what SUMO adds.
"""

from __future__ import annotations

import argparse
import sys

from sumo_pf.study.paper import run_paper, sumo_warning_line
from sumo_pf.study.paper_sumo import run_paper_sumo
from sumo_pf.core.simulate import summarize


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--scenarios", nargs="+", default=["straight", "circle", "varying", "gains"])
    args = ap.parse_args()
    print(f"| scenario | case | late max abs(e), continuous time [m] | kinematic, dt={args.dt:g} s [m] | "
          f"SUMO, dt={args.dt:g} s [m] | max abs(e_kin - e_sumo) [m] | settling continuous / kinematic / SUMO [s] |")
    print("|---|---|---|---|---|---|---|")
    for sc in args.scenarios:
        compare = sc != "gains"
        _, cont = run_paper(sc, dt=None, compare=compare)
        _, kin = run_paper(sc, dt=args.dt, compare=compare)
        _, sumo = run_paper_sumo(sc, dt=args.dt, compare=compare)
        for c, a, b in zip(cont, kin, sumo):
            rc, ra, rb = (summarize(x.result)[0] for x in (c, a, b))
            n = min(len(a.result.t), len(b.result.t))
            diff = abs(a.result["e"][:n, 0] - b.result["e"][:n, 0]).max()
            print(f"| {sc} | {a.label} | {rc['late_max_abs_e']:.4g} | {ra['late_max_abs_e']:.4g} | "
                  f"{rb['late_max_abs_e']:.4g} | {diff:.3g} | {rc['settling_time']:.2f} / "
                  f"{ra['settling_time']:.2f} / {rb['settling_time']:.2f} |")
        line = sumo_warning_line(sumo)
        if line is not None:
            print(f"{sc}: {line}", file=sys.stderr)  # stdout is the README's table


if __name__ == "__main__":
    main()
