"""The scipy calls of the lane-true reference line, without importing scipy's packages.

``import scipy.linalg``, ``scipy.interpolate``, ``scipy.optimize`` and ``scipy.spatial`` cost
about 1 s of CPU together (each package's ``__init__`` imports most of scipy), nearly all of
what building a route's lane path costs at the start of a one-ego run; the path needs four
compiled routines from them: LAPACK's ``dpbsv`` (``solveh_banded``), LAPACK's ``dgtsv``
(the natural cubic spline's ``solve_banded``), HiGHS and the k-d tree. Here the compiled
extension modules that hold them (``scipy.linalg._flapack``, ``scipy.optimize._highspy._core``,
``scipy.spatial._ckdtree``) are loaded by their file alone (some ms), registered under their
own names (so a later ``import scipy.linalg`` uses the same module), and called as the public
functions call them, so the results are theirs bit for bit (tests/test_reference.py).

These modules are scipy's private layout (checked on scipy 1.17): wherever one is not found,
fails to load, or does not take or return what is expected here (another scipy version), the
public function is called instead (``solveh_banded``, ``CubicSpline``, ``linprog(method=
"highs-ds")``, ``cKDTree``), with the same results (tests/test_reference.py forces that path).
"""

from __future__ import annotations

import glob
import importlib.machinery
import importlib.util
import math
import os
import sys
from types import ModuleType
from typing import Any

import numpy as np

__all__ = ["extension", "highs_ds", "kd_tree", "natural_spline_derivatives", "solveh_banded_upper"]

_loaded: dict[str, ModuleType | None] = {}  # a memo of sys.modules' entries and of the misses


def extension(name: str) -> ModuleType | None:
    """The compiled scipy module ``name`` (e.g. ``scipy.linalg._flapack``), loaded from its
    file without importing its parent packages; None where it is not found or fails to load."""
    if name in _loaded:
        return _loaded[name]
    mod = sys.modules.get(name)
    if mod is None:
        try:
            spec0 = importlib.util.find_spec("scipy")  # finds scipy, imports nothing
            base = os.path.dirname(spec0.origin) if spec0 is not None and spec0.origin else None
            parts = name.split(".")
            found = sorted(f for suffix in importlib.machinery.EXTENSION_SUFFIXES
                           for f in glob.glob(os.path.join(base, *parts[1:-1], parts[-1] + suffix))) if base else []
            if parts[0] == "scipy" and found:
                loader = importlib.machinery.ExtensionFileLoader(name, found[0])
                spec = importlib.util.spec_from_file_location(name, found[0], loader=loader)
                if spec is not None:
                    mod = importlib.util.module_from_spec(spec)
                    loader.exec_module(mod)
                    sys.modules[name] = mod
                    parent = sys.modules.get(name.rpartition(".")[0])
                    if parent is not None:  # (as an import would: scipy.linalg._flapack)
                        setattr(parent, parts[-1], mod)
        except Exception:  # another scipy layout or build: the public functions
            mod = None
    _loaded[name] = mod
    return mod


def kd_tree(points: np.ndarray) -> Any:
    """``scipy.spatial.cKDTree(points)``: the class from its compiled module
    (``scipy.spatial._ckdtree``, 0.3 s to load) without ``scipy.spatial``'s package (0.5 s)."""
    ck = extension("scipy.spatial._ckdtree")
    if ck is not None:
        try:
            return ck.cKDTree(points)
        except Exception:  # another scipy's class: the public one (which raises on bad points)
            pass
    from scipy.spatial import cKDTree

    return cKDTree(points)


def solveh_banded_upper(ab: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``scipy.linalg.solveh_banded(ab, b, lower=False, check_finite=False)`` for a band of
    three or more rows (LAPACK dpbsv, as it calls it); LinAlgError where it raises one."""
    flapack = extension("scipy.linalg._flapack")
    b = np.asarray(b, dtype=float)
    if flapack is not None and ab.shape[0] >= 3 and b.size > 0:
        try:
            _, x, info = flapack.dpbsv(np.asarray(ab, dtype=float), b, lower=0, overwrite_ab=0, overwrite_b=0)
            ok = isinstance(x, np.ndarray) and x.shape == b.shape and int(info) >= 0
        except Exception:  # another scipy's signature: the public call
            ok = False
        if ok:
            if info > 0:
                raise np.linalg.LinAlgError(f"{info}th leading minor not positive definite")
            return np.asarray(x)
    from scipy.linalg import solveh_banded

    out: np.ndarray = solveh_banded(ab, b, lower=False, check_finite=False)
    return out


def natural_spline_derivatives(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives at the knots x (n,) of the natural cubic spline through
    y (n, k): ``cs = scipy.interpolate.CubicSpline(x, y, axis=0, bc_type="natural")``;
    ``(cs(x, 1), cs(x, 2))``, with scipy's arithmetic in its order (the tridiagonal system
    of ``CubicSpline``, solved by LAPACK dgtsv as ``solve_banded`` does; the coefficients
    of ``CubicHermiteSpline``; ``PPoly``'s evaluation at the knots: the interval a knot
    starts, the last one for the last knot). x strictly increasing, all finite."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.shape[0]
    s = None
    flapack = extension("scipy.linalg._flapack") if n >= 3 and y.ndim == 2 and y.shape[0] == n else None
    if flapack is not None:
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
        try:
            _, _, _, s, info = flapack.dgtsv(A[2, :-1], A[1, :], A[0, 1:], b, 1, 1, 1, 1)
            if not (isinstance(s, np.ndarray) and s.shape == b.shape and int(info) == 0):
                s = None  # (diagonally dominant for increasing x: never singular here)
        except Exception:  # another scipy's signature: the public call
            s = None
    if s is None:
        from scipy.interpolate import CubicSpline

        cs = CubicSpline(x, y, axis=0, bc_type="natural")
        return np.asarray(cs(x, 1)), np.asarray(cs(x, 2))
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


# Devex pricing: on the window programs of city routes (162 LPs, 8 Hamburg routes) 38 % less
# time than HiGHS's default (steepest edge) and 17 % fewer iterations, the same optima
HIGHS_DS_OPTIONS = (("presolve", False), ("simplex_dual_edge_weight_strategy", "devex"))


def highs_ds(c: np.ndarray, A: tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]], b: np.ndarray,
             bounds: np.ndarray) -> np.ndarray | None:
    """x minimising c x subject to A x <= b, bounds[:, 0] <= x <= bounds[:, 1] (dual simplex
    of HiGHS, no presolve, devex pricing), A as compressed columns (indptr, indices, data,
    shape): ``scipy.optimize.linprog(method="highs-ds", options=HIGHS_DS_OPTIONS)``'s solution,
    None where linprog's status is not 0. HiGHS is called through scipy's own binding (the
    model, options and feasibility check linprog uses) without linprog's per-column Python
    loop over the marginals, which this program does not read (a third of the LP time)."""
    h = extension("scipy.optimize._highspy._core")  # (not scipy.optimize: its import is 0.8 s)
    if h is not None:
        try:
            return _highs_direct(h, c, A, b, bounds)
        except Exception:  # another scipy's binding (or _NotThisBinding): linprog
            pass
    from scipy.optimize import linprog
    from scipy.sparse import csc_array

    indptr, indices, data, shape = A
    res = linprog(c, A_ub=csc_array((data, indices, indptr), shape=shape), b_ub=b, bounds=bounds,
                  method="highs-ds", options=dict(HIGHS_DS_OPTIONS))
    return np.asarray(res.x) if res.status == 0 and res.x is not None else None


class _NotThisBinding(Exception):
    """The HiGHS binding refused the options or the model: not the binding expected here."""


def _highs_direct(h: ModuleType, c: np.ndarray, A: tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]],
                  b: np.ndarray, bounds: np.ndarray) -> np.ndarray | None:
    """highs_ds through ``scipy.optimize._highspy._core`` (scipy 1.17's binding); raises where
    that binding does not take this model (the caller then uses linprog)."""
    indptr, indices, data, shape = A
    n, m = c.size, b.size
    inf = h.kHighsInf  # (linprog maps +-inf to +-kHighsInf, itself inf)
    lb, ub = (np.clip(v, -inf, inf) for v in bounds.T)
    rhs = np.clip(b, -inf, inf)
    highs = h._Highs()
    opts = h.HighsOptions()
    opts.presolve, opts.solver, opts.output_flag, opts.log_to_console = "off", "simplex", False, False
    opts.simplex_strategy = 1  # dual (linprog's kSimplexStrategyDual for highs-ds)
    opts.simplex_dual_edge_weight_strategy = 1  # devex (linprog's "devex")
    if highs.passOptions(opts) == h.HighsStatus.kError:
        raise _NotThisBinding("options")
    # the model as arrays (HiGHS copies them in C++; a HighsLp's fields would be converted
    # element by element, a quarter of the LP time): linprog's model, all columns continuous
    status = highs.passModel(n, m, int(indptr[-1]), int(h.MatrixFormat.kColwise), int(h.ObjSense.kMinimize), 0.0,
                             np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(lb),
                             np.ascontiguousarray(ub), np.full(m, -inf), np.ascontiguousarray(rhs), indptr, indices,
                             np.ascontiguousarray(data, dtype=float), np.zeros(n, dtype=np.int32))
    if status == h.HighsStatus.kError:
        raise _NotThisBinding("model")
    if highs.run() == h.HighsStatus.kError or highs.getModelStatus() != h.HighsModelStatus.kOptimal:
        return None
    sol = highs.getSolution()
    x = np.array(sol.col_value)
    slack = rhs - np.asarray(sol.row_value)
    if x.shape != (n,) or slack.shape != (m,):
        raise _NotThisBinding("solution")
    tol = math.sqrt(1e-9) * 10.0  # linprog's feasibility check of a solution (_check_result)
    fun = highs.getInfo().objective_function_value
    if (np.isnan(x).any() or np.isnan(slack).any() or math.isnan(fun)
            or not np.all((x >= bounds[:, 0] - tol) & (x <= bounds[:, 1] + tol)) or (slack < -tol).any()):
        return None
    return x
