"""The studio: the pygame application built on the other layers."""

import os

# Before any module here imports pygame: its banner is not a message from the studio.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
