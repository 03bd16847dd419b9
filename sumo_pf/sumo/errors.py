"""Errors of the SUMO side; each message names the culprit and the fix."""

from __future__ import annotations

__all__ = ["SumoPfError", "NetworkError", "RouteError", "EgoError"]


class SumoPfError(RuntimeError):
    """Base of the errors the command line reports as one line."""


class NetworkError(SumoPfError):
    """A network file is missing, unreadable or malformed."""


class RouteError(SumoPfError):
    """A route cannot be driven: unknown or disconnected edges, no lane geometry."""


class EgoError(SumoPfError):
    """An ego id or vType is unknown, or an ego never departs."""
