"""One exception hierarchy for everything PeG Studio reports to a user.

Every message says what was wrong, what was expected and what to do; the CLI
and the studio print `str(error)` as one line and never a traceback.
"""

from __future__ import annotations


class PegError(Exception):
    """Base of every error PeG Studio raises on purpose."""


class SpecSyntaxError(PegError, ValueError):
    """An STL formula that does not parse.

    `position` is the 0-based character offset of the problem; the message
    quotes the formula with a caret under that position: the whole formula when
    short, else `EXCERPT_CHARS` of it around the position (a hostile task file's
    formula may be thousands of characters long).
    """

    EXCERPT_CHARS = 60

    def __init__(self, message: str, text: str, position: int) -> None:
        self.text = text
        self.position = position
        self.reason = message
        start = max(0, min(position - self.EXCERPT_CHARS // 2, len(text) - self.EXCERPT_CHARS))
        end = start + self.EXCERPT_CHARS
        before = "..." if start > 0 else ""
        excerpt = before + text[start:end] + ("..." if end < len(text) else "")
        caret = " " * (len(before) + position - start) + "^"
        super().__init__(f"{message} at position {position}\n  {excerpt}\n  {caret}")


class SpecError(PegError, ValueError):
    """A formula that parses but cannot be evaluated on the given signals or params."""


class ConfigError(PegError, ValueError):
    """A task, device or input configuration file (or value) that is invalid."""


class RenderModeError(ConfigError, TypeError):
    """An env asked for a render mode it does not offer.

    A TypeError too: SB3's `make_vec_env` asks for "rgb_array" and falls back to no render
    mode only on a TypeError (what an env without the `render_mode` keyword raises).
    """


class FileFormatError(PegError, ValueError):
    """A file that cannot be read as what it should be; the message starts with ``file:line``."""

    def __init__(self, path: object, message: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class SessionFormatError(FileFormatError):
    """A session file that is damaged or not a session; names the file and line."""


class DependencyError(PegError):
    """A package the command needs that is missing or broken; says what to install."""


class DeviceError(PegError):
    """An input device that is missing, unplugged or cannot be read."""


class ConvergenceError(PegError, RuntimeError):
    """An iterative fit that hit its step cap, or could not improve, before its tolerance."""


class TakeError(PegError):
    """A take (one recording) asked for a transition its state does not allow."""


class Cancelled(PegError):
    """A long job stopped because its progress callback asked it to."""
