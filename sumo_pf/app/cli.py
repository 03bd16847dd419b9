"""``sumo-pf``: a thin command line over the library. It parses, calls, prints and
returns an exit code; errors are one line (``--debug`` shows the traceback)."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Sequence

__all__ = ["main", "build_parser"]

# Command name -> module of sumo_pf.app providing configure(parser) and execute(args).
COMMANDS: dict[str, tuple[str, str]] = {
    "paper": ("commands_core", "reproduce the paper's scenarios (kinematic or SUMO backend)"),
    "analyze": ("commands_core", "stability and tracking analysis of a gain pair"),
    "run": ("commands_sumo", "drive ego vehicles in a SUMO scenario with the controller"),
    "evaluate": ("commands_study", "lane-centering evaluation across SUMO networks"),
    "batch": ("commands_study", "run a study (parameter sweeps x maps x seeds) on Dask"),
    "report": ("commands_study", "aggregate tables and plots of a finished study"),
}


def _module(name: str):
    return importlib.import_module(f"sumo_pf.app.{name}")


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = argparse.ArgumentParser(
        prog="sumo-pf",
        description="Real steering for Eclipse SUMO: the sensor-offset path-following controller "
                    "(Qin & Li) driving ego vehicles; the paper's scenarios and analysis.")
    p.add_argument("--version", action="version", version=f"sumo-pf {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for cmd, (mod, help_) in COMMANDS.items():
        m = _module(mod)
        sp = sub.add_parser(cmd, help=help_, description=help_)
        sp.add_argument("--debug", action="store_true", help="show tracebacks on errors")
        getattr(m, f"configure_{cmd}")(sp)
        sp.set_defaults(_execute=getattr(m, f"execute_{cmd}"))
    return p


def _user_errors() -> tuple[type[BaseException], ...]:
    from ..core.params import ParameterError
    from ..log import OutputError

    from ..core.path import PathError
    from ..sumo.errors import SumoPfError

    return (ParameterError, OutputError, PathError, SumoPfError, FileNotFoundError,
            PermissionError, IsADirectoryError)


class _CliFormatter(logging.Formatter):
    """``sumo-pf: message``, and ``sumo-pf: warning: message`` for warnings and errors."""

    def format(self, record: logging.LogRecord) -> str:
        msg = record.getMessage()
        if record.levelno >= logging.WARNING:
            return f"sumo-pf: {record.levelname.lower()}: {msg}"
        return f"sumo-pf: {msg}"


def _show_library_logs(level: int) -> None:
    """Library records (logger ``sumo_pf``) go to stderr as ``sumo-pf: message``."""
    lib = logging.getLogger("sumo_pf")
    if not any(getattr(h, "_sumo_pf_cli", False) for h in lib.handlers):
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(_CliFormatter())
        h._sumo_pf_cli = True  # type: ignore[attr-defined]
        lib.addHandler(h)
    lib.setLevel(level)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # Everything after a bare "--" is passed to SUMO untouched (argparse cannot keep an
    # optional positional and a remainder apart).
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    args = parser.parse_args(argv)
    if extra and not getattr(args, "accepts_sumo_args", False):
        parser.error(f"extra SUMO options after '--' are only for 'run', got {' '.join(extra)}")
    args.sumo_args = extra
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    _show_library_logs(getattr(args, "log_level", logging.WARNING))
    try:
        return int(args._execute(args) or 0)
    except KeyboardInterrupt:
        print("sumo-pf: interrupted", file=sys.stderr)
        return 130
    except _user_errors() as exc:
        if args.debug:
            raise
        print(f"sumo-pf {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
