"""Shared test setup for tests/ and the package's docstring examples (--doctest-modules).

Headless SDL and a non-interactive matplotlib before anything can import pygame or pyplot;
one compute thread, as the CLI's training commands and the studio's workers have.
"""

import os

from peg_studio.compute import use_one_compute_thread

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
use_one_compute_thread()

# `python -m peg_studio` runs the CLI when imported: not a module to collect examples from
collect_ignore = ["peg_studio/__main__.py"]
