"""The three scipy calls of the lane-true reference line, without importing scipy's packages.

``import scipy.linalg``, ``scipy.interpolate``, ``scipy.optimize`` and ``scipy.spatial`` cost
about 1 s of CPU together (each package's ``__init__`` imports most of scipy), nearly all of
what building a route's lane path costs at the start of a one-ego run; the path needs four
compiled routines from them: LAPACK's ``dpbsv`` (``solveh_banded``), LAPACK's ``dgtsv``
(the natural cubic spline's ``solve_banded``), HiGHS and the k-d tree. Here the compiled
extension modules that hold them (``scipy.linalg._flapack``, ``scipy.optimize._highspy._core``,
``scipy.spatial._ckdtree``) are
loaded by their file alone (some ms), registered under their own names (so a later
``import scipy.linalg`` uses the same module), and called as the public functions call them,
so the results are theirs bit for bit (tests/test_reference.py). Where scipy's layout is not
the one expected, the public functions are used.
"""

from __future__ import annotations

import glob
import importlib.machinery
import importlib.util
import os
import sys
from types import ModuleType
from typing import Any

import numpy as np

__all__ = ["extension", "kd_tree", "natural_spline_derivatives", "solveh_banded_upper"]

_loaded: dict[str, ModuleType | None] = {}


def extension(name: str) -> ModuleType | None:
    """The compiled scipy module ``name`` (e.g. ``scipy.linalg._flapack``), loaded from its
    file without importing its parent packages; None where it is not found."""
    if name in _loaded:
        return _loaded[name]
    mod = sys.modules.get(name)
    if mod is None:
        try:
            spec0 = importlib.util.find_spec("scipy")  # finds scipy, imports nothing
            base = os.path.dirname(spec0.origin) if spec0 is not None and spec0.origin else None
            parts = name.split(".")
            found = sorted(glob.glob(os.path.join(base, *parts[1:-1], parts[-1] + ".*.so"))) if base else []
            if parts[0] == "scipy" and found:
                loader = importlib.machinery.ExtensionFileLoader(name, found[0])
                spec = importlib.util.spec_from_file_location(name, found[0], loader=loader)
                if spec is not None:
                    mod = importlib.util.module_from_spec(spec)
                    loader.exec_module(mod)
                    sys.modules[name] = mod
        except (ImportError, OSError):  # pragma: no cover - another scipy layout
            mod = None
    _loaded[name] = mod
    return mod


def kd_tree(points: np.ndarray) -> Any:
    """``scipy.spatial.cKDTree(points)``: the class from its compiled module
    (``scipy.spatial._ckdtree``, 0.3 s to load) without ``scipy.spatial``'s package (0.5 s)."""
    ck = extension("scipy.spatial._ckdtree")
    if ck is None:  # pragma: no cover - the public class
        from scipy.spatial import cKDTree

        return cKDTree(points)
    return ck.cKDTree(points)


def solveh_banded_upper(ab: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``scipy.linalg.solveh_banded(ab, b, lower=False, check_finite=False)`` for a band of
    three or more rows (LAPACK dpbsv, as it calls it); LinAlgError where it raises one."""
    flapack = extension("scipy.linalg._flapack")
    if flapack is None or ab.shape[0] < 3 or b.size == 0:  # pragma: no cover - the public call
        from scipy.linalg import solveh_banded

        out: np.ndarray = solveh_banded(ab, b, lower=False, check_finite=False)
        return out
    _, x, info = flapack.dpbsv(np.asarray(ab, dtype=float), np.asarray(b, dtype=float), lower=0,
                               overwrite_ab=0, overwrite_b=0)
    if info > 0:
        raise np.linalg.LinAlgError(f"{info}th leading minor not positive definite")
    if info < 0:  # pragma: no cover - the arguments are built here
        raise ValueError(f"illegal value in {-info}th argument of internal pbsv")
    return np.asarray(x)


def natural_spline_derivatives(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives at the knots x (n,) of the natural cubic spline through
    y (n, k): ``cs = scipy.interpolate.CubicSpline(x, y, axis=0, bc_type="natural")``;
    ``(cs(x, 1), cs(x, 2))``, with scipy's arithmetic in its order (the tridiagonal system
    of ``CubicSpline``, solved by LAPACK dgtsv as ``solve_banded`` does; the coefficients
    of ``CubicHermiteSpline``; ``PPoly``'s evaluation at the knots: the interval a knot
    starts, the last one for the last knot). x strictly increasing, all finite."""
    flapack = extension("scipy.linalg._flapack")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.shape[0]
    if flapack is None or n < 3 or y.ndim != 2:  # pragma: no cover - the public call
        from scipy.interpolate import CubicSpline

        cs = CubicSpline(x, y, axis=0, bc_type="natural")
        return np.asarray(cs(x, 1)), np.asarray(cs(x, 2))
    dx = np.diff(x)
    if np.any(dx <= 0) or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("natural_spline_derivatives: x must be strictly increasing, x and y finite")
    dxr = dx.reshape(-1, 1)
    slope = np.diff(y, axis=0) / dxr
    # CubicSpline's system for the slopes s, the natural condition (2, 0) at both ends
    A = np.zeros((3, n))
    b = np.empty(y.shape)
    A[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
    A[0, 2:] = dx[:-1]
    A[-1, :-2] = dx[1:]
    b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
    zero = np.zeros(y.shape[1])
    A[1, 0] = 2 * dx[0]
    A[0, 1] = dx[0]
    b[0] = -0.5 * zero * dx[0] ** 2 + 3 * (y[1] - y[0])
    A[1, -1] = 2 * dx[-1]
    A[-1, -2] = dx[-1]
    b[-1] = 0.5 * zero * dx[-1] ** 2 + 3 * (y[-1] - y[-2])
    _, _, _, s, info = flapack.dgtsv(A[2, :-1], A[1, :], A[0, 1:], b, 1, 1, 1, 1)
    if info > 0:  # pragma: no cover - diagonally dominant for increasing x
        raise np.linalg.LinAlgError("singular matrix")
    # CubicHermiteSpline's coefficients (c0 dx^3 + c1 dx^2 + c2 dx + c3 on each interval)
    t = (s[:-1] + s[1:] - 2 * slope) / dxr
    c0 = t / dxr
    c1 = (slope - s[:-1]) / dxr - t
    c2 = s[:-1]
    # PPoly at the knots: interval i for knot i, the last interval (at its length) for the last
    iv = np.minimum(np.arange(n), n - 2)
    h = (x - x[iv]).reshape(-1, 1)
    a0, a1, a2 = c0[iv], c1[iv], c2[iv]
    # evaluate_poly1: res = 0 + c * z * prefactor term by term, z the powers of h
    d1 = 0.0 + a2 * 1.0 * 1.0
    d1 = d1 + a1 * h * 2.0
    d1 = d1 + a0 * (h * h) * 3.0
    d2 = 0.0 + a1 * 1.0 * 2.0
    d2 = d2 + a0 * h * 6.0
    return d1, d2
