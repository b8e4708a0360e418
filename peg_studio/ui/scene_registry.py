"""Which scene each navigation target opens; imports are lazy so Home starts fast."""

from __future__ import annotations

from typing import Any

from peg_studio.errors import PegError
from peg_studio.ui.scenes import Scene

TARGETS = ("record", "review", "graph", "train", "replay")


def make(target: str, context: Any, catalog: Any = None) -> Scene:
    """A new scene for `target` (one of TARGETS), given the catalog Home has loaded."""
    if target == "record":
        from peg_studio.ui.record import RecordScene

        return RecordScene()
    if target == "review":
        from peg_studio.ui.review import ReviewScene

        return ReviewScene(catalog)
    if target == "graph":
        from peg_studio.ui.graph import GraphScene

        return GraphScene(catalog)
    if target == "train":
        from peg_studio.ui.train import TrainScene

        return TrainScene(catalog)
    if target == "replay":
        from peg_studio.ui.replay import ReplayScene

        return ReplayScene(catalog)
    raise PegError(f"unknown screen {target!r}; screens: {', '.join(TARGETS)}")
