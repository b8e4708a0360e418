"""The studio: the pygame application built on the other layers.

Importing it first checks that the `pygame` module is pygame-ce alone: upstream pygame
(which an older dependency can pull in) installs into the same folder, and pygame_gui
then fails deep inside with a long traceback; `require_pygame_ce` says it in one line.
"""

import importlib
import importlib.metadata
import os
import sys
from collections.abc import Callable

from peg_studio.errors import DependencyError

# Before any module here imports pygame: its banner is not a message from the studio.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

REPAIR_PYGAME = (
    f"{sys.executable} -m pip uninstall -y pygame && "
    f"{sys.executable} -m pip install --force-reinstall pygame-ce"
)
"""Removes upstream pygame, then reinstalls pygame-ce's files that it overwrote."""


def installed_version(distribution: str) -> str | None:
    """The installed version of `distribution`, or None."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def pygame_problem(
    version_of: Callable[[str], str | None] = installed_version,
    import_pygame: Callable[[], object] = lambda: importlib.import_module("pygame"),
) -> str | None:
    """Why this environment's `pygame` cannot run the studio, with the repair; None if it can."""
    upstream, community = version_of("pygame"), version_of("pygame-ce")
    if upstream and community:
        return (
            f"pygame {upstream} and pygame-ce {community} are both installed and share one "
            f"folder; the studio needs pygame-ce alone: run {REPAIR_PYGAME}"
        )
    pygame = import_pygame()
    if not getattr(pygame, "IS_CE", False):
        version = getattr(getattr(pygame, "version", None), "ver", "of an unknown version")
        return f"the pygame module is upstream pygame {version}, not pygame-ce: run {REPAIR_PYGAME}"
    return None


def require_pygame_ce() -> None:
    """Raise DependencyError (one line, with the repair command) unless pygame is pygame-ce."""
    problem = pygame_problem()
    if problem:
        raise DependencyError(problem)


require_pygame_ce()
