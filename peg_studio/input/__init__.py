"""Input devices turned into one control model; pygame only in the event adapter."""

from peg_studio.input.base import InputSource
from peg_studio.input.control import ControlFrame, ControlState
from peg_studio.input.sources import open_source

__all__ = ["ControlFrame", "ControlState", "InputSource", "open_source"]
