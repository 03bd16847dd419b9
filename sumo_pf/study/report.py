"""Aggregate tables and figures of a finished (or partly finished) study: ``sumo-pf report``.

Tables (CSV in ``STUDY_DIR/report/``): ``summary.csv`` per map x controller x swept
parameters (runs, failed, median / mean / max of rms_e [m], max |e| [m], median p95 |e| [m],
max filtered lateral acceleration [m/s^2] and jerk [m/s^3], completion rate, where failed
runs count as not completed); ``per_controller.csv`` per map x controller; ``failures.csv``.
Figures: ``metric_vs_<param>.png`` for every swept parameter, the real-ego stages'
(steer_delay, steer_tau, steer_rate_max, sensor_delay, noise_heading, ...) as the gains'
(median rms / p95 / max |e| and max steering rate over the runs at each value, the other
parameters pooled, one line per controller, one row per map) and ``stability_<controller>[_d<d>].png``: the stable
(k1, k2) region of the linearised offset-controller model (Routh-Hurwitz, eq.
``stab_cond_nec_suff``) at kappa0 = 0 (shaded) and kappa_bar (dashed), with the swept gain
points coloured by their median rms_e (x: a run that failed or did not complete).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np

from .batch import GRID_KEYS, StudyError, load_results

__all__ = ["Report", "swept_parameters", "aggregate", "report", "PARAM_UNITS"]


@dataclass
class Report:
    """Tables (name -> DataFrame) and the files written."""

    tables: dict = field(default_factory=dict)
    files: list[FsPath] = field(default_factory=list)


def swept_parameters(df) -> list[str]:
    """GRID_KEYS columns that take more than one value in the results."""
    return [k for k in GRID_KEYS if k in df.columns and df[k].nunique(dropna=True) > 1]


def _agg(df, keys):
    g = df.groupby(keys, dropna=False, sort=True)
    out = g.agg(runs=("run_id", "nunique"),
                failed=("status", lambda s: int((s != "ok").sum())),
                median_rms_e=("rms_e", "median"), mean_rms_e=("rms_e", "mean"), max_rms_e=("rms_e", "max"),
                max_abs_e=("max_abs_e", "max"), median_p95_abs_e=("p95_abs_e", "median"),
                median_rms_lane_lat=("rms_lane_lat", "median"),
                max_a_lat=("max_abs_a_lat_filtered", "max"), max_jerk=("max_abs_jerk", "max"),
                completion_rate=("completed", "mean"))
    return out.reset_index()


def aggregate(df) -> dict:
    """The report's tables from :func:`~sumo_pf.study.batch.load_results` rows."""
    swept = swept_parameters(df)
    df = df.copy()
    df["completed"] = df["completed"].astype(bool) & (df["status"] == "ok")
    tables = {
        "summary": _agg(df, ["map", "controller", *swept]),
        "per_controller": _agg(df, ["map", "controller"]),
        "failures": df[df["status"] != "ok"][["run_id", "map", "route_id", "controller", "seed", "error"]]
        .drop_duplicates("run_id").reset_index(drop=True),
    }
    return tables


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: Units of the swept parameters on a figure's axis (the study keys' units, degrees for
#: angles as on the command line).
PARAM_UNITS = {"k1": "-", "k2": "1/m", "d": "m", "l": "m", "front_overhang": "m", "gamma_max": "deg",
               "a_lat_max": "m/s^2", "speed": "m/s", "step_length": "s", "scale": "-", "traffic": "veh/h",
               "steer_delay": "s", "steer_tau": "s", "steer_rate_max": "deg/s", "sensor_delay": "s",
               "sensor_rate": "Hz", "noise_e": "m", "noise_heading": "deg", "noise_kappa": "1/m"}


def _metric_vs(df, param: str, file: FsPath) -> None:
    """Median of each metric over the runs at each value of ``param`` (all other swept
    parameters pooled), one line per controller, one row of panels per map."""
    plt = _plt()
    maps = sorted(df["map"].unique())
    df = df.assign(max_gamma_rate_deg=np.degrees(df["max_gamma_rate"])) if "max_gamma_rate" in df else df
    metrics = [("rms_e", "median rms |e| [m]"), ("p95_abs_e", "median p95 |e| [m]"),
               ("max_abs_e", "median max |e| [m]"), ("max_gamma_rate_deg", "median max steering rate [deg/s]"),
               ("completed", "completion rate")]
    metrics = [(c, lab) for c, lab in metrics if c in df]
    fig, axes = plt.subplots(len(maps), len(metrics), figsize=(3.6 * len(metrics), 3.2 * len(maps)),
                             squeeze=False)
    xlabel = f"{param} [{PARAM_UNITS[param]}]" if param in PARAM_UNITS else param
    for i, m in enumerate(maps):
        sub = df[df["map"] == m]
        for j, (col, label) in enumerate(metrics):
            ax = axes[i, j]
            for c, g in sub.groupby("controller"):
                agg = g.groupby(param)[col].agg("mean" if col == "completed" else "median")
                ax.plot(agg.index, agg.values, "o-", label=c)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(label, fontsize=9)
            ax.set_title(f"{m}: {label.split(' [')[0]} vs {param}", fontsize=9)
            ax.grid(alpha=0.3)
            if col == "completed":
                ax.set_ylim(-0.05, 1.05)
            elif np.isfinite(ax.get_ylim()[0]):
                ax.set_ylim(bottom=0.0)
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def _stability(df, controller: str, vehicle, file: FsPath) -> None:
    from ..core.params import Gains
    from ..core.stability import routh_hurwitz

    plt = _plt()
    pts = df.groupby(["k1", "k2"]).agg(rms=("rms_e", "median"), ok=("completed", "all")).reset_index()
    k1lo, k1hi = min(pts["k1"].min() * 1.5, -0.1), max(pts["k1"].max() + 0.5, 0.5)
    span2 = max(pts["k2"].abs().max(), 0.05)
    k2lo, k2hi = -2.0 * span2, 2.0 * span2
    n = 161
    k1s, k2s = np.linspace(k1lo, k1hi, n), np.linspace(k2lo, k2hi, n)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    for k0, style in ((0.0, "-"), (vehicle.kappa_bar, "--")):
        stab = np.zeros((n, n))
        for i, k2 in enumerate(k2s):
            for j, k1 in enumerate(k1s):
                if k1 != 0:
                    stab[i, j] = all(routh_hurwitz(Gains(k1, k2), k0, vehicle).values())
        if k0 == 0.0:
            ax.contourf(k1s, k2s, stab, levels=[0.5, 1.5], colors=["#cde8f6"])
        ax.contour(k1s, k2s, stab, levels=[0.5], colors="k", linestyles=style)
        ax.plot([], [], "k" + style, label=f"stability boundary, kappa0={k0:.3g} 1/m")
    good = pts[pts["ok"] & pts["rms"].notna()]
    if len(good):
        sc = ax.scatter(good["k1"], good["k2"], c=good["rms"], cmap="viridis", s=70, edgecolors="k", zorder=3)
        fig.colorbar(sc, ax=ax, label="median rms |e| [m]")
    bad = pts[~pts["ok"] | pts["rms"].isna()]
    if len(bad):
        ax.scatter(bad["k1"], bad["k2"], marker="x", color="red", s=70, zorder=4, label="failed / not completed")
    ax.set_xlim(k1lo, k1hi)
    ax.set_ylim(k2lo, k2hi)
    ax.set_xlabel("k1 [-]")
    ax.set_ylabel("k2 [1/m]")
    ax.set_title(f"{controller}: swept gains (l={vehicle.l:g} m, d={vehicle.d:g} m)")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def report(study_dir: str | os.PathLike, plots: bool = True) -> Report:
    """Read ``study_dir/results``, write the tables (CSV) and figures to ``study_dir/report``."""
    from ..core.params import Gains, Vehicle

    d = FsPath(study_dir)
    if not d.is_dir():
        raise StudyError(f"study folder {d} does not exist (run sumo-pf batch STUDY --out-dir {d} first)")
    df = load_results(d)
    if df.empty:
        raise StudyError(f"no results in {d / 'results'}: run sumo-pf batch first")
    out = d / "report"
    out.mkdir(exist_ok=True)
    rep = Report(aggregate(df))
    for name, t in rep.tables.items():
        f = out / f"{name}.csv"
        t.to_csv(f, index=False)
        rep.files.append(f)
    if not plots:
        return rep
    ok = df[df["status"] == "ok"].copy()
    ok["completed"] = ok["completed"].astype(bool)
    for p in swept_parameters(df):
        f = out / f"metric_vs_{p}.png"
        _metric_vs(ok, p, f)
        rep.files.append(f)
    swept = swept_parameters(df)
    if ("k1" in swept or "k2" in swept) and len(df):
        g0, v0 = Gains(), Vehicle()
        allr = df.copy()
        allr["completed"] = allr["completed"].astype(bool) & (allr["status"] == "ok")
        allr["k1"] = allr["k1"].fillna(g0.k1)
        allr["k2"] = allr["k2"].fillna(g0.k2)
        allr["d"] = allr["d"].fillna(v0.d)
        allr["l"] = allr["l"].fillna(v0.l)
        for c, gc in allr.groupby("controller"):
            for (dd, ll), g in gc.groupby(["d", "l"]):
                veh = Vehicle(l=float(ll), d=float(dd), length=max(v0.length, float(ll) + v0.front_overhang))
                many = gc[["d", "l"]].drop_duplicates().shape[0] > 1
                f = out / (f"stability_{c}" + (f"_d{dd:g}_l{ll:g}" if many else "") + ".png")
                _stability(g, str(c), veh, f)
                rep.files.append(f)
    return rep


def format_table(t, floatfmt: str = "{:.4g}") -> str:
    """A table as aligned text."""
    if t.empty:
        return "(none)"
    return t.to_string(index=False, float_format=lambda x: floatfmt.format(x) if not math.isnan(x) else "nan")
