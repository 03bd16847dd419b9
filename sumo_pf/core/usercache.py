"""The user cache directory that sumo_pf's stores keep their files in (gain designs,
reference lines)."""

from __future__ import annotations

import os
import pathlib

__all__ = ["user_cache_directory"]


def user_cache_directory(name: str) -> pathlib.Path | None:
    """``$SUMO_PF_CACHE_DIR/name`` (empty or ``off``, ``0``, ``none``: None, no store), else
    ``$XDG_CACHE_HOME/sumo_pf/name`` or ``~/.cache/sumo_pf/name``."""
    env = os.environ.get("SUMO_PF_CACHE_DIR")
    if env is not None:
        if env.strip().lower() in ("", "off", "0", "none"):
            return None
        return pathlib.Path(env).expanduser() / name
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "sumo_pf" / name
