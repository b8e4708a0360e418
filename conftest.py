"""Shared test setup for tests/ and the package's docstring examples (--doctest-modules).

Headless SDL and a non-interactive matplotlib before anything can import pygame or pyplot.
"""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

# `python -m peg_studio` runs the CLI when imported: not a module to collect examples from
collect_ignore = ["peg_studio/__main__.py"]
