"""The keyhole ("light-bulb") turn: how a vehicle of minimum radius R turns back between
two antiparallel lanes closer than 2R, in continuous curvature.

Three arcs of radius R: away from the other lane by alpha, towards it by pi + 2 alpha,
away again by alpha. Symmetric about the mid-line between the lanes, which the middle
arc's centre lies on: 2 R cos(alpha) - R = w / 2, so

    cos(alpha) = (1 + w / (2 R)) / 2,   excursion beyond each lane = 2 R (1 - cos alpha) = R - w/2.

Here the arcs are joined by clothoids (curvature linear in arc length, |kappa'| = kappa /
ramp): 0 -> -kappa -> +kappa -> -kappa -> 0. The length ``a`` of the outer arcs is solved
(scipy brentq) so that the turn's mid-point lies on the mid-line; by symmetry its end is
then on the other lane, heading reversed, at zero curvature.

The clothoids add nothing to the excursion: the heading is negative (away from the other
lane) from the start until it crosses zero inside the middle arc (the -kappa -> +kappa
clothoid's heading change is zero, so the middle arc starts at heading -kappa (ramp/2 +
a) < 0), so the farthest point from the lanes is on that arc, whose centre is on the
mid-line: it lies exactly R - w/2 beyond the lane. They lengthen the turn instead.

Pure numpy + scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["KeyholeTurn", "keyhole_turn", "keyhole_excursion"]


def keyhole_excursion(gap: float, radius: float) -> float:
    """Closed form [m]: how far the keyhole turn of ``radius`` [m] between lanes ``gap`` [m]
    apart runs beyond each lane, 2 R (1 - cos alpha) with cos alpha = (1 + w/(2R)) / 2."""
    ca = 0.5 * (1.0 + gap / (2.0 * radius))
    return 2.0 * radius * (1.0 - ca)


@dataclass(frozen=True)
class KeyholeTurn:
    """A left keyhole turn in its own frame: it starts at (0, 0) heading +x on the lane
    y = 0 and ends at (0, gap) heading -x on the lane y = gap, turning through pi.

    s, x, y, psi, kappa: samples [m, m, m, rad, 1/m] at a uniform arc-length step;
    centre_x [m]: x of the middle arc's centre (on the mid-line y = gap/2); outer_arc [m]:
    the length a of each outer arc; excursion [m]: max distance beyond the lanes (-min y)."""

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray
    centre_x: float
    outer_arc: float
    excursion: float


def _profile(a: float, kappa: float, ramp: float) -> list[tuple[float, float, float]]:
    """Pieces (length, curvature at start, at end) of the turn with outer arcs of length a."""
    big = 2.0 * ramp  # -kappa -> +kappa at the same rate
    middle = math.pi / kappa + 2.0 * a + ramp  # total heading change pi
    return [(ramp, 0.0, -kappa), (a, -kappa, -kappa), (big, -kappa, kappa), (middle, kappa, kappa),
            (big, kappa, -kappa), (a, -kappa, -kappa), (ramp, -kappa, 0.0)]


def _integrate(pieces: list[tuple[float, float, float]],
               step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(s, x, y, psi, kappa) of the curvature profile from (0, 0) heading 0, on a fine grid:
    heading exact (curvature is piecewise linear, trapezoid), positions by the midpoint rule."""
    knots = np.concatenate([[0.0], np.cumsum([p[0] for p in pieces])])
    n = int(math.ceil(knots[-1] / step))
    s = np.linspace(0.0, knots[-1], n + 1)
    k = np.interp(s, knots, [pieces[0][1]] + [p[2] for p in pieces])
    # (the pieces meet at equal curvature: interpolating the knots' values is exact, a
    # piece of zero length included)
    ds = np.diff(s)
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * ds)])
    pm = 0.5 * (psi[1:] + psi[:-1])  # (error ~ kappa' ds^2 / 8: below 1e-7 rad at 2 mm)
    x = np.concatenate([[0.0], np.cumsum(np.cos(pm) * ds)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(pm) * ds)])
    return s, x, y, psi, k


def keyhole_turn(gap: float, kappa: float, ramp: float, step: float, fine: float = 2e-3) -> KeyholeTurn | None:
    """The left keyhole turn between lanes ``gap`` [m] apart at curvature ``kappa`` [1/m]
    (radius 1/kappa), curvature changing by ``kappa`` over ``ramp`` [m], sampled every
    ~``step`` m; None when the lanes are not closer than 2/kappa - (what the clothoids
    need): a turn without the outward arcs fits then (not a keyhole)."""
    if not (gap > 0.0 and kappa > 0.0 and ramp > 0.0 and step > 0.0):
        return None

    def mid_offset(a: float) -> float:
        s, _, y, _, _ = _integrate(_profile(a, kappa, ramp), fine)
        return float(np.interp(0.5 * s[-1], s, y)) - 0.5 * gap

    hi = 0.5 * math.pi / kappa  # outer arcs of a quarter turn: the mid-point well below the lanes
    if not mid_offset(0.0) > 0.0 or not mid_offset(hi) < 0.0:
        return None
    from scipy.optimize import brentq

    a = float(brentq(mid_offset, 0.0, hi, xtol=1e-7))
    s, x, y, psi, k = _integrate(_profile(a, kappa, ramp), fine)
    # exact symmetry: the second half mirrors the first about the mid-line
    half = s <= 0.5 * s[-1]
    sf, xf, yf = s[half], x[half], y[half]
    L = float(s[-1])
    n = max(int(math.ceil(L / step)), 4)
    su = np.linspace(0.0, L, n + 1)
    first = su <= 0.5 * L
    xs = np.empty_like(su)
    ys = np.empty_like(su)
    xs[first], ys[first] = np.interp(su[first], sf, xf), np.interp(su[first], sf, yf)
    back = L - su[~first]
    xs[~first], ys[~first] = np.interp(back, sf, xf), gap - np.interp(back, sf, yf)
    ps = np.interp(su, s, psi)
    ks = np.interp(su, s, k)
    tip = int(np.argmin(np.abs(s - 0.5 * L)))
    return KeyholeTurn(su, xs, ys, ps, ks, float(x[tip]) - 1.0 / kappa, a, float(-y.min()))
