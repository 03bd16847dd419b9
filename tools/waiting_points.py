"""Internal-junction waiting points that the crossing traffic does not see.

    python tools/waiting_points.py [NET] [--max-dist 1.6]

A car that must yield inside a junction waits at the end of its internal lane (the internal
junction before its via lane). A car on another internal lane F watches, through its exit
link's foe lanes (``MSLink::getLeaderInfo`` iterates ``myFoeLanes``; ``lane.getInternalFoes``
lists them), only the lanes named there. Lists each waiting lane L whose end lies within
``--max-dist`` [m] of the centre line of a foe lane F of L that does not name L: a car
waiting at L's end is invisible to the cars on F, which run into it where the two overlap
(issue 11: ``:cluster_9_6_0`` / ``:cluster_9_10_0`` and ``:cluster4_14_0`` / ``:cluster4_5_1``
on the Hamburg test field; docs/history.md, session 9). netconvert places most such ends at
half the foe lane's width (1.6 m); the distance of the end point alone does not decide
whether the cars' bodies overlap (the heading there does).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT.parent / "shared" / "nets" / "tavf_hamburg" / "network.net.xml.gz"


def _distance(pt: np.ndarray, shape: np.ndarray) -> float:
    """Distance [m] of the point from the polyline."""
    best = np.inf
    for a, b in zip(shape[:-1], shape[1:]):
        d = b - a
        n = float(np.dot(d, d))
        u = min(max(float(np.dot(pt - a, d)) / n, 0.0), 1.0) if n > 0.0 else 0.0
        best = min(best, float(np.hypot(*(a + u * d - pt))))
    return best


def scan(net: str, max_dist: float) -> list[tuple[str, float, str, float]]:
    """(waiting lane, its end's distance to the foe's centre line [m], foe lane, foe lane's width [m])."""
    import libsumo as traci

    traci.start(["sumo", "-n", net, "--no-step-log", "true", "--no-warnings", "true"])
    try:
        lanes = [ln for ln in traci.lane.getIDList() if ln.startswith(":")]
        foes = {ln: set(traci.lane.getInternalFoes(ln)) for ln in lanes}
        out = []
        for ln in lanes:
            links = traci.lane.getLinks(ln)
            if not links or not links[0][4]:  # no via lane after it: not an internal junction's wait
                continue
            end = np.asarray(traci.lane.getShape(ln)[-1], dtype=float)
            for foe in sorted(foes[ln]):
                if ln in foes.get(foe, set()):
                    continue  # the foe watches this lane
                d = _distance(end, np.asarray(traci.lane.getShape(foe), dtype=float))
                if d <= max_dist:
                    out.append((ln, d, foe, traci.lane.getWidth(foe)))
        return out
    finally:
        traci.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("net", nargs="?", default=str(DEFAULT))
    ap.add_argument("--max-dist", type=float, default=1.6,
                    help="largest distance [m] of a waiting lane's end from the foe's centre line")
    a = ap.parse_args(argv)
    if not Path(a.net).exists():
        print(f"net {a.net} not found", file=sys.stderr)
        return 2
    rows = scan(a.net, a.max_dist)
    for ln, d, foe, w in sorted(rows, key=lambda r: r[1]):
        print(f"{ln}: end {d:.2f} m from the centre line of {foe} (width {w:.1f} m), which does not watch it")
    print(f"{len(rows)} waiting points within {a.max_dist:g} m of a foe lane that does not watch them")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
