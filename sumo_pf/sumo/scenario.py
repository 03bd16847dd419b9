"""A SUMO scenario on disk: a .sumocfg, or a network plus route files; bundled networks."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Sequence

from .errors import NetworkError

__all__ = ["ScenarioFiles", "bundled_networks_dir", "bundled_config", "DEFAULT_SCENARIO",
           "DEFAULT_STEP_LENGTH", "MAX_DESIGN_STEP_LENGTH"]

DEFAULT_SCENARIO = "urban"
#: Step [s] when neither the config nor the command line sets one (README "Step length": the
#: controller stays at centimetre level up to 0.2 s; 0.05 s reproduces the paper's residual to
#: 7.6 mm; SUMO's own default of 1 s gives 12-18x the rms error on a city map).
DEFAULT_STEP_LENGTH = 0.05
#: Steps [s] above this are beyond what the controller is designed for (a warning).
MAX_DESIGN_STEP_LENGTH = 0.2


def bundled_networks_dir() -> FsPath:
    """The ``networks/`` folder (``$SUMO_PF_NETWORKS`` overrides the checkout's)."""
    env = os.environ.get("SUMO_PF_NETWORKS")
    d = FsPath(env) if env else FsPath(__file__).resolve().parents[2] / "networks"
    if not d.is_dir():
        raise NetworkError(f"bundled networks not found at {d}: run from a checkout "
                           "(pip install -e .) or set SUMO_PF_NETWORKS")
    return d


def bundled_config(name: str) -> FsPath:
    """Config of a bundled map (``urban``) or paper road (``paper/circle``)."""
    base = bundled_networks_dir()
    stem = name.split("/")[-1]
    cfg = base / name / f"{stem}.sumocfg" if "/" not in name else base / f"{name}.sumocfg"
    if not cfg.exists():
        names = sorted(p.parent.name for p in base.glob("*/*.sumocfg") if p.parent.name != "paper")
        raise NetworkError(f"no bundled scenario {name!r}: choose one of {', '.join(names)} "
                           "or paper/straight, paper/circle, paper/varying")
    return cfg


@dataclass(frozen=True)
class ScenarioFiles:
    """What SUMO is started with: ``sumo_args`` and the network file lane paths come from."""

    net_file: FsPath
    sumo_args: tuple[str, ...]
    config: FsPath | None = None

    def config_step_length(self) -> float | None:
        """The ``<step-length>`` [s] the config sets (None: no config, or it sets none)."""
        if self.config is None:
            return None
        try:
            el = ET.parse(self.config).getroot().find(".//step-length")
            value = el.get("value") if el is not None else None
            return float(value) if value else None
        except (ET.ParseError, ValueError, OSError):
            return None

    @classmethod
    def from_config(cls, cfg: str | os.PathLike) -> "ScenarioFiles":
        cfg = FsPath(cfg)
        if not cfg.exists():
            raise NetworkError(f"SUMO config {cfg} does not exist")
        try:
            root = ET.parse(cfg).getroot()
        except ET.ParseError as exc:
            raise NetworkError(f"SUMO config {cfg} is not valid XML: {exc}") from None
        el = root.find(".//net-file")
        if el is None or not el.get("value"):
            raise NetworkError(f"SUMO config {cfg} names no <net-file>: add one or use --net/--routes")
        net = (cfg.parent / (el.get("value") or "").split(",")[0].strip()).resolve()
        if not net.exists():
            raise NetworkError(f"network {net} named by {cfg} does not exist")
        for rf in root.findall(".//route-files"):
            for part in (rf.get("value") or "").split(","):
                if part.strip() and not (cfg.parent / part.strip()).exists():
                    raise NetworkError(f"route file {cfg.parent / part.strip()} named by {cfg} does not exist")
        return cls(net, ("-c", str(cfg)), cfg)

    @classmethod
    def from_files(cls, net: str | os.PathLike, routes: Sequence[str | os.PathLike] = ()) -> "ScenarioFiles":
        net = FsPath(net)
        if not net.exists():
            raise NetworkError(f"network file {net} does not exist")
        for r in routes:
            if not FsPath(r).exists():
                raise NetworkError(f"route file {r} does not exist")
        args: list[str] = ["-n", str(net)]
        if routes:
            args += ["-r", ",".join(str(r) for r in routes)]
        return cls(net.resolve(), tuple(args), None)

    def vehicle_route(self, veh_id: str) -> list[str]:
        """Edge ids of vehicle ``veh_id``'s route in the config's first route file."""
        import xml.etree.ElementTree as ET

        if self.config is None:
            raise NetworkError("vehicle_route needs a scenario made from a .sumocfg")
        rf_el = ET.parse(self.config).getroot().find(".//route-files")
        rf = (rf_el.get("value") if rf_el is not None else None) or ""
        if not rf:
            raise NetworkError(f"SUMO config {self.config} names no <route-files>")
        root = ET.parse(self.config.parent / rf.split(",")[0].strip()).getroot()
        el = root.find(f".//vehicle[@id='{veh_id}']/route")
        edges = el.get("edges") if el is not None else None
        if not edges:
            raise NetworkError(f"no vehicle {veh_id!r} with a <route> in {rf}")
        return edges.split()
