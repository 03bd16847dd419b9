"""Figures (matplotlib, Agg). Imported only when a plot is asked for."""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["plot_paper", "plot_stability_region", "plot_run", "check_figure_path"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def check_figure_path(path, option: str = "--plot"):
    """Fail before any simulation if the figure ``path`` cannot be written (like ``--out``)."""
    import os
    from pathlib import Path as FsPath

    from ..log import OutputError

    p = FsPath(path)
    if p.suffix.lower() not in FIGURE_SUFFIXES:
        raise OutputError(f"{option} {p}: use a {', '.join(FIGURE_SUFFIXES)} file name")
    parent = p.parent if str(p.parent) else FsPath(".")
    if not parent.is_dir():
        raise OutputError(f"{option} {p}: folder {parent} does not exist (create it first)")
    if p.is_dir():
        raise OutputError(f"{option} {p}: is a folder, give a file name")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise OutputError(f"{option} {p}: not writable (check permissions or pick another path)")
    return p


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_paper(path, runs: Sequence, file: str, title: str = "", late_start: float = 20.0) -> None:
    """The paper's layout, one column per run: plane view of path and point A; e [m];
    e after ``late_start`` [m] (zoomed); theta, theta0 and theta - theta0 [deg]; gamma and
    its parts [deg], each over time on its own labelled axes."""
    plt = _plt()
    n = len(runs)
    fig, axes = plt.subplots(5, n, figsize=(5.4 * n, 15), squeeze=False,
                             gridspec_kw={"height_ratios": [1.3, 1, 1, 1, 1]})
    s = np.linspace(0, path.length, 4000)
    p = path.evaluate(s)
    for j, run in enumerate(runs):
        r = run.result
        t = r.t
        ax = axes[0, j]
        ax.plot(p.x, p.y, "k:", lw=1.2, label="path")
        ax.plot(r["x"][:, 0], r["y"][:, 0], "r-", lw=1.2, label="point A")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(run.label)
        ax.legend(loc="best", fontsize=8)
        ax = axes[1, j]
        ax.plot(t, r["e"][:, 0], "b-")
        ax.set_ylabel("lateral deviation e [m]")
        ax.grid(alpha=0.3)
        ax = axes[2, j]
        late = t >= late_start
        if late.any():
            ax.plot(t[late], r["e"][late, 0], "b-", lw=0.9)
        ax.set_ylabel(f"e after {late_start:g} s [m]")
        ax.grid(alpha=0.3)
        ax = axes[3, j]
        ax.plot(t, np.degrees(r["theta"][:, 0]), "r-", label="theta")
        ax.plot(t, np.degrees(r["theta0"][:, 0]), "k--", label="theta0 (desired)")
        ax.plot(t, np.degrees(r["theta"][:, 0] - r["theta0"][:, 0]), "g:", label="theta - theta0")
        ax.set_ylabel("yaw angle error [deg]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        ax = axes[4, j]
        ax.plot(t, np.degrees(r["gamma"][:, 0]), "b-", label="gamma")
        ax.plot(t, np.degrees(r["gamma_ff"][:, 0]), "g-", label="gamma_ff")
        ax.plot(t, np.degrees(r["gamma_fb"][:, 0]), "r-", label="gamma_fb")
        ax.set_ylabel("steering [deg]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        for ax in axes[1:, j]:
            ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=12)
    fig.tight_layout(rect=(0, 0, 1, 0.965 if title else 1))
    fig.savefig(file, dpi=100)
    plt.close(fig)


def plot_stability_region(vehicle, speed: float, kappa0: float, file: str,
                          k1_range: tuple[float, float] = (-4.0, 4.0),
                          k2_range: tuple[float, float] = (-1.5, 1.5), n: int = 401,
                          marks: Sequence[tuple[str, float, float]] = ()) -> dict:
    """Stable region of eq. ``stab_cond_nec_suff`` in the (k1, k2) plane for kappa0 = 0
    (shaded) with M_max contours (eq. ``Mag_max``), and its boundary at kappa_bar/2,
    kappa_bar and the given kappa0 (paper Fig. ``fig:stab_diag``)."""
    from ..core.stability import amplification_peak_grid, stable_mask

    plt = _plt()
    (k1_lo, k1_hi), (k2_lo, k2_hi) = k1_range, k2_range
    K1, K2 = np.meshgrid(np.linspace(k1_lo, k1_hi, n), np.linspace(k2_lo, k2_hi, n))
    fig, ax = plt.subplots(figsize=(7, 6))
    base = stable_mask(K1, K2, 0.0, vehicle)
    ax.contourf(K1, K2, base.astype(float), levels=[0.5, 1.5], colors=["#cde8f6"])
    mm = np.where(base, amplification_peak_grid(K1, K2, 0.0, vehicle), np.nan)
    cs = ax.contour(K1, K2, mm, levels=[0.5, 1, 2, 5, 10, 20], colors="gray", linewidths=0.7)
    ax.clabel(cs, fontsize=7, fmt="M=%g")
    kb = vehicle.kappa_bar
    curves = [(0.0, "k", "solid"), (kb / 2, "orange", "dashed"), (kb, "gold", "dashdot")]
    if kappa0 not in (0.0, kb / 2, kb):
        curves.append((kappa0, "purple", "dotted"))
    boundaries = {}
    for k0, color, style in curves:
        boundaries[k0] = ax.contour(K1, K2, stable_mask(K1, K2, k0, vehicle).astype(float), levels=[0.5],
                                    colors=[color], linestyles=[style])
        ax.plot([], [], color=color, linestyle=style, label=f"boundary, kappa0={k0:.3g} 1/m")
    if vehicle.d != 0:
        ax.axvline(-vehicle.l / vehicle.d, color="k", ls="--", lw=0.8, label="k1 = -l/d (Claim 2)")
    for name, k1, k2 in marks:
        ax.plot(k1, k2, "o")
        ax.annotate(name, (k1, k2), textcoords="offset points", xytext=(4, 4))
    ax.set_xlabel("k1 [-]")
    ax.set_ylabel("k2 [1/m]")
    ax.set_title(f"Stable gains (l={vehicle.l:g} m, d={vehicle.d:g} m); M_max contours at kappa0=0")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
    # what was drawn, for a caller (or a test) to check: the axes and each boundary's contour
    return {"axes": ax, "boundaries": {k0: [np.asarray(p.vertices) for p in cs.get_paths()]
                                       for k0, cs in boundaries.items()}}


def _draw_network(ax, net_file, bbox=None) -> None:
    """Lane centre lines of a network (light grey), only those within bbox if given."""
    from matplotlib.collections import LineCollection

    from ..sumo.network import lane_shapes

    segs = lane_shapes(net_file, bbox)
    ax.add_collection(LineCollection(segs, colors="0.75", linewidths=0.6, zorder=1))
    ax.autoscale_view()


def plot_run(frame, net_file, file: str, title: str = "") -> None:
    """Plane view of the network with each ego's sensor-point track, and e(t) per ego;
    ``title``: e.g. the map and the controller."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(14, 6), gridspec_kw={"width_ratios": [1.2, 1]})
    ax = axes[0]
    pad = 30.0
    bbox = (frame.x.min() - pad, frame.x.max() + pad, frame.y.min() - pad, frame.y.max() + pad) if len(frame) else None
    _draw_network(ax, net_file, bbox)
    for vid, g in frame.groupby("veh_id"):
        ax.plot(g.x, g.y, "-", lw=1.4, label=f"{vid} (point A)", zorder=3)
    if bbox:
        ax.set_xlim(bbox[0], bbox[1])
        ax.set_ylim(bbox[2], bbox[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8)
    ax = axes[1]
    for vid, g in frame.groupby("veh_id"):
        ax.plot(g.t, g.e, lw=1.0, label=f"{vid}: e")
        junction = g.lane_id.astype(str).str.startswith(":")
        ax.plot(g.t[junction], g.e[junction], ".", ms=2, color="k")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("lateral deviation e [m] (dots: inside junctions)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    axes[0].set_title("network (grey) and sensor point A tracks")
    ax.set_title("lateral deviation of A from its lane path")
    if title:
        fig.suptitle(title, fontsize=12)
    fig.tight_layout(rect=(0, 0, 1, 0.95 if title else 1))
    fig.savefig(file, dpi=110)
    plt.close(fig)
