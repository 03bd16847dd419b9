"""Safety measured with SUMO's own tools: its warnings (collisions, emergency braking and stops,
teleports, from the message log) and its SSM device (min TTC, max DRAC, min PET).

``safety_args`` gives the SUMO options of a measured run; after the run ``read_safety``
reads the files SUMO wrote. Pure file parsing: no SUMO calls here.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

__all__ = ["VehicleSafety", "SafetyReport", "safety_args", "read_safety", "parse_message_log", "parse_ssm",
           "safety_columns", "warning_kind", "WarningTally"]

_BRAKE = re.compile(r"Vehicle '([^']+)' performs emergency braking .*?decel=([-0-9.]+).*?time=([-0-9]+(?:\.[0-9]+)?)")
_STOP = re.compile(r"Vehicle '([^']+)' performs emergency stop")
_TELE = re.compile(r"Teleporting vehicle '([^']+)'")
_COLL = re.compile(
    r"(?:Vehicle|Teleporting vehicle) '([^']+)'; (?:junction )?collision with (?:vehicle|person) '([^']+)'"
)


_DECEL = re.compile(r"decel=([-0-9.]+)")
_KINDS = (  # (kind, pattern) of SUMO's warnings, first match wins
    ("collision", re.compile(r"collision with")),
    ("emergency braking", re.compile(r"performs emergency braking")),
    ("emergency stop", re.compile(r"performs emergency stop")),
    ("teleport", re.compile(r"Teleporting vehicle")),
    ("teleport end", re.compile(r"ends teleporting")),
    ("implied speed", re.compile(r"implied speed|speed .*(?:implied|moveToXY)", re.I)),
    ("no connection", re.compile(r"no connection|has no valid route|is not connected", re.I)),
    ("waiting too long", re.compile(r"waiting too long|jam", re.I)),
)


def warning_kind(line: str) -> str:
    """The kind of one of SUMO's ``Warning:`` lines: a known kind (collision, emergency
    braking, emergency stop, teleport, teleport end, implied speed, no connection, waiting
    too long) or
    the message with its quoted names and numbers taken out."""
    text = line.split("Warning:", 1)[-1].strip()
    for kind, pat in _KINDS:
        if pat.search(text):
            return kind
    text = re.sub(r"'[^']*'", "'_'", text)
    text = re.sub(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", "#", text)
    return text[:80]


@dataclass
class WarningTally:
    """Warnings counted by kind, with the worst of each kind: the one with the largest
    ``value`` (e.g. the deceleration of an emergency braking [m/s^2], a path's deviation
    [m]; the first one when kinds carry no value)."""

    counts: dict[str, int] = field(default_factory=dict)
    worst: dict[str, tuple[float, str]] = field(default_factory=dict)

    def add(self, kind: str, text: str, value: float = math.nan, n: int = 1) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + n
        old = self.worst.get(kind)
        if old is None or (math.isfinite(value) and not (value <= old[0])):
            self.worst[kind] = (value, text)

    def merge(self, other: "WarningTally") -> None:
        for kind, n in other.counts.items():
            value, text = other.worst[kind]
            self.add(kind, text, value, n)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def lines(self, prefix: str = "") -> list[str]:
        """One line per kind, most frequent first: count, kind and the worst one."""
        out = []
        for kind, n in sorted(self.counts.items(), key=lambda kv: (-kv[1], kv[0])):
            value, text = self.worst[kind]
            out.append(f"{prefix}{n:>6} x {kind}; worst: {text}")
        return out


@dataclass
class VehicleSafety:
    """Counts for one vehicle: emergency brakings it performed (max decel [m/s^2]), emergency
    stops, teleports, collisions it was in (as either party); from SSM: min TTC [s], max DRAC
    [m/s^2], min PET [s] over its conflicts (nan: none measured)."""

    emergency_brakings: int = 0
    max_emergency_decel: float = 0.0
    emergency_stops: int = 0
    teleports: int = 0
    collisions: int = 0
    min_ttc: float = math.nan
    max_drac: float = math.nan
    min_pet: float = math.nan
    braking_times: list[float] = field(default_factory=list)  # of the emergency-braking warnings [s]


@dataclass
class SafetyReport:
    """Per-vehicle safety (only vehicles with something to report) and the collision pairs."""

    vehicles: dict[str, VehicleSafety] = field(default_factory=dict)
    collisions: list[tuple[str, str]] = field(default_factory=list)
    conflicts: list[tuple[str, str]] = field(default_factory=list)  # (ego, foe) of SSM conflicts
    #: every one of SUMO's warnings in the log, by kind (:func:`warning_kind`)
    warnings: WarningTally = field(default_factory=WarningTally)

    def of(self, veh_id: str) -> VehicleSafety:
        return self.vehicles.get(veh_id, VehicleSafety())

    def emergency_brakings(self, ids: Iterable[str] | None = None, exclude: Iterable[str] = ()) -> int:
        """Emergency brakings of ``ids`` (all vehicles when None), without ``exclude``."""
        ex = set(exclude)
        sel = self.vehicles if ids is None else {i: self.of(i) for i in ids}
        return sum(v.emergency_brakings for k, v in sel.items() if k not in ex)

    def pose_brakings(self, ego: str, t: Sequence[float], v: Sequence[float], decel: float) -> int:
        """How many of SUMO's emergency-braking warnings for ``ego`` came from its pose, not
        its speed: at the warning's time the ego's true speed (``t`` [s], ``v`` [m/s], its
        log) braked at most at ``decel`` [m/s^2] over the two steps around it. SUMO computes
        a moveToXY vehicle's speed from the advance of its position along the lane; where the
        written pose is off the lane's centre line on a curve (a path through a junction that
        does not follow SUMO's internal lane), that advance is not the distance driven."""
        times = self.of(ego).braking_times
        if not times or len(t) < 2:
            return 0
        tt, vv = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
        dec = np.r_[0.0, -np.diff(vv) / np.diff(tt)]  # braking over the step ending at tt[i]
        n = 0
        for tw in times:
            i = int(np.searchsorted(tt, tw - 1e-6))
            near = dec[max(i - 1, 0):i + 2]
            n += int(near.size > 0 and near.max() <= decel + 1e-6)
        return n

    def caused_brakings(self, egos: Iterable[str]) -> int:
        """Emergency brakings of other vehicles in a conflict with an ego (SSM foe or collision
        partner): an upper bound of the brakings the egos caused."""
        egos = set(egos)
        partners = {b if a in egos else a for a, b in self.collisions if (a in egos) != (b in egos)}
        partners |= {f for e, f in self.conflicts if e in egos and f not in egos}
        return sum(self.of(k).emergency_brakings for k in partners)


def safety_args(log_file: str | Path, ssm_file: str | Path | None = None,
                ssm_ids: Iterable[str] = ()) -> list[str]:
    """SUMO options of a measured run: junction collisions checked, messages to ``log_file``,
    and (with ``ssm_file`` and ids) the SSM device on those vehicles."""
    args = ["--collision.check-junctions", "true", "--log", str(log_file)]
    ids = sorted(set(ssm_ids))
    if ssm_file is not None and ids:
        args += ["--device.ssm.explicit", ",".join(ids), "--device.ssm.measures", "TTC DRAC PET",
                 "--device.ssm.file", str(ssm_file)]
    return args


def parse_message_log(text: str, report: SafetyReport | None = None) -> SafetyReport:
    """Count SUMO's warnings in a message log (``--log``)."""
    rep = report or SafetyReport()
    v = rep.vehicles
    for line in text.splitlines():
        if line.startswith("Warning:"):
            kind = warning_kind(line)
            md = _DECEL.search(line) if kind == "emergency braking" else None
            rep.warnings.add(kind, line[len("Warning:"):].strip(), float(md.group(1)) if md else math.nan)
        m = _COLL.search(line)
        if m:
            a, b = m.group(1), m.group(2)
            rep.collisions.append((a, b))
            for x in (a, b):
                v.setdefault(x, VehicleSafety()).collisions += 1
        m = _BRAKE.search(line)
        if m:
            s = v.setdefault(m.group(1), VehicleSafety())
            s.emergency_brakings += 1
            s.max_emergency_decel = max(s.max_emergency_decel, float(m.group(2)))
            s.braking_times.append(float(m.group(3)))
            continue
        m = _STOP.search(line)
        if m:
            v.setdefault(m.group(1), VehicleSafety()).emergency_stops += 1
            continue
        m = _TELE.search(line)
        if m and "ends teleporting" not in line:
            v.setdefault(m.group(1), VehicleSafety()).teleports += 1
    return rep


def _num(el) -> float:
    if el is None:
        return math.nan
    try:
        v = float(el.get("value", "nan"))
    except ValueError:  # "NA"
        return math.nan
    return v if abs(v) < 1e300 else math.nan  # SUMO writes -DBL_MAX for "none" (e.g. a PET not measured)


def parse_ssm(path: str | Path, report: SafetyReport | None = None) -> SafetyReport:
    """Min TTC / max DRAC / min PET per ego from an SSM device output file."""
    rep = report or SafetyReport()
    root = ET.parse(str(path)).getroot()
    for c in root.iter("conflict"):
        ego = c.get("ego")
        if ego is None:
            continue
        s = rep.vehicles.setdefault(ego, VehicleSafety())
        foe = c.get("foe")
        if foe:
            rep.conflicts.append((ego, foe))
        ttc, drac, pet = _num(c.find("minTTC")), _num(c.find("maxDRAC")), _num(c.find("PET"))
        if math.isfinite(ttc):
            s.min_ttc = ttc if math.isnan(s.min_ttc) else min(s.min_ttc, ttc)
        if math.isfinite(drac):
            s.max_drac = drac if math.isnan(s.max_drac) else max(s.max_drac, drac)
        if math.isfinite(pet):
            s.min_pet = pet if math.isnan(s.min_pet) else min(s.min_pet, pet)
    return rep


def read_safety(log_file: str | Path, ssm_file: str | Path | None = None) -> SafetyReport:
    """Read what SUMO wrote: the message log, then (when it exists) the SSM output."""
    p = Path(log_file)
    rep = parse_message_log(p.read_text(errors="replace") if p.exists() else "")
    if ssm_file is not None and Path(ssm_file).exists() and Path(ssm_file).stat().st_size > 0:
        try:
            parse_ssm(ssm_file, rep)
        except ET.ParseError:
            pass  # SUMO still writing / cut short: no SSM figures
    return rep


def safety_columns(report: SafetyReport, ego: str, pose_brakings: int = 0) -> dict[str, float]:
    """One ego's safety as table columns: collisions it was in, emergency brakings it
    performed (SUMO's warnings without the ``pose_brakings``: see
    :meth:`SafetyReport.pose_brakings`, their own column) and those of its collision/SSM
    partners (``caused_brakings``), its emergency stops and teleports, SSM min TTC [s], max
    DRAC [m/s^2], min PET [s] (nan: none)."""
    s = report.of(ego)
    return {"collisions": s.collisions, "emergency_brakings": s.emergency_brakings - pose_brakings,
            "emergency_brakings_pose": pose_brakings,
            "emergency_brakings_caused": report.caused_brakings([ego]), "emergency_stops": s.emergency_stops,
            "teleports": s.teleports, "min_ttc": s.min_ttc, "max_drac": s.max_drac, "min_pet": s.min_pet}
