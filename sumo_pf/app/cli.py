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


def _chosen_command(argv: Sequence[str]) -> str | None:
    """The command named in ``argv`` (the first word that is one), or None."""
    for a in argv:
        if a == "--":
            return None
        if not a.startswith("-"):
            return a if a in COMMANDS else None
    return None


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; ``commands``: the commands whose options are defined (default all).

    The others get a bare entry (name and help line): ``sumo-pf --help`` and
    ``--version`` import no command module, so none of numpy, scipy, pandas, pyarrow,
    matplotlib, dask or SUMO loads before a command needs it.
    """
    from .. import __version__

    wanted = set(COMMANDS if commands is None else commands)
    p = argparse.ArgumentParser(
        prog="sumo-pf",
        description="Real steering for Eclipse SUMO: the sensor-offset path-following controller "
                    "(Qin & Li) driving ego vehicles; the paper's scenarios and analysis.",
        epilog="sumo-pf COMMAND --help shows a command's options. Designed gains and the routes' "
               "reference lines are kept across runs in $SUMO_PF_CACHE_DIR (default ~/.cache/sumo_pf; "
               "'off' keeps none).")
    p.add_argument("--version", action="version", version=f"sumo-pf {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for cmd, (mod, help_) in COMMANDS.items():
        sp = sub.add_parser(cmd, help=help_, description=help_)
        sp.add_argument("--debug", action="store_true", help="show tracebacks on errors")
        if cmd in wanted:
            m = _module(mod)
            getattr(m, f"configure_{cmd}")(sp)
            sp.set_defaults(_execute=getattr(m, f"execute_{cmd}"))
    p._sumo_pf_subparsers = sub.choices  # type: ignore[attr-defined]
    return p


def _option_strings(parser: argparse.ArgumentParser) -> list[str]:
    return [o for a in parser._actions for o in a.option_strings if o.startswith("--")]


def _reject_unknown(parser: argparse.ArgumentParser, command: str | None, unknown: list[str],
                    argv: Sequence[str] = ()) -> None:
    """One error for options the command does not have: the close option if there is one,
    else (for ``run``) where SUMO's own options go."""
    import difflib

    sub = parser._sumo_pf_subparsers.get(command) if command else None  # type: ignore[attr-defined]
    target = sub or parser
    opts = [u for u in unknown if u.startswith("-")]
    if not opts:
        target.error(f"unexpected argument(s): {' '.join(unknown)}")
    bad = opts[0].split("=", 1)[0]
    if command == "run":
        from ..sumo.backend import sumo_option_names

        if bad in sumo_option_names():
            target.error(f"{bad} is a SUMO option: SUMO's own options go after '--', "
                         f"e.g. sumo-pf {' '.join(a for a in argv if a not in unknown)} -- {' '.join(unknown)}")
    close = difflib.get_close_matches(bad, _option_strings(target), n=1, cutoff=0.75)
    if close:
        target.error(f"unknown option {bad}: did you mean {close[0]}?")
    if command == "run":
        target.error(f"unknown option {bad}: not a sumo-pf run option (sumo-pf run --help); "
                     "SUMO's own options go after '--'")
    target.error(f"unknown option {bad} (sumo-pf {command or ''} --help lists the options)".replace("  ", " "))


_USER_ERRORS = {"sumo_pf.core.params": "ParameterError", "sumo_pf.log": "OutputError",
                "sumo_pf.core.path": "PathError", "sumo_pf.sumo.errors": "SumoPfError"}


def _user_errors() -> tuple[type[BaseException], ...]:
    """Errors shown as one line. Only from modules already loaded: one that was never
    imported raised nothing (and importing it now would cost seconds)."""
    own = tuple(getattr(sys.modules[m], n) for m, n in _USER_ERRORS.items() if m in sys.modules)
    return own + (FileNotFoundError, PermissionError, IsADirectoryError)


class _CliFormatter(logging.Formatter):
    """``sumo-pf: message``, and ``sumo-pf: warning: message`` for warnings and errors."""

    def format(self, record: logging.LogRecord) -> str:
        msg = record.getMessage()
        if record.levelno >= logging.WARNING:
            return f"sumo-pf: {record.levelname.lower()}: {msg}"
        return f"sumo-pf: {msg}"


class _StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """A stream handler on whatever ``sys.stderr`` is when a record comes (not the stream
    of the first call: ``main`` may run many times in one process, e.g. under pytest)."""

    @property  # type: ignore[override]
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, _value) -> None:
        pass


def _show_library_logs(level: int) -> None:
    """Library records (logger ``sumo_pf``) go to stderr as ``sumo-pf: message``."""
    lib = logging.getLogger("sumo_pf")
    if not any(getattr(h, "_sumo_pf_cli", False) for h in lib.handlers):
        h = _StderrHandler()
        h.setFormatter(_CliFormatter())
        h._sumo_pf_cli = True  # type: ignore[attr-defined]
        lib.addHandler(h)
    lib.setLevel(level)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _chosen_command(argv)
    parser = build_parser([command] if command else [])
    # Everything after a bare "--" is passed to SUMO untouched (argparse cannot keep an
    # optional positional and a remainder apart).
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        _reject_unknown(parser, command, unknown, argv)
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
    except Exception as exc:
        if args.debug or not isinstance(exc, _user_errors()):
            raise
        print(f"sumo-pf {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
