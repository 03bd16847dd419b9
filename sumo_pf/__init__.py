"""sumo_pf: real steering for Eclipse SUMO.

A nonlinear path-following controller whose feedback sensor sits a distance d ahead
of the rear axle (Qin & Li), driving chosen ego vehicles in SUMO. ``sumo_pf.core``
is pure numpy; ``sumo_pf.sumo`` owns every SUMO call; ``sumo_pf.app`` is the CLI.
"""

__version__ = "0.1.0"
