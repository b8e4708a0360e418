"""What an env declares about each STL signal it reports, for task files to check against."""

from __future__ import annotations

from dataclasses import dataclass

SIGNAL_TYPES = ("real", "integer")
"""`integer`: the signal only takes whole values (grid cells, step counts)."""


@dataclass(frozen=True)
class Signal:
    """One signal's unit (e.g. "m", "m/s", "cells") and type (one of SIGNAL_TYPES)."""

    unit: str
    type: str = "real"
