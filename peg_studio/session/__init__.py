"""Sessions, one demonstration each: the crash-safe file format, recorder, reader and upgrader.

See `peg_studio.session.format` for the file layout and its versions.
"""

from peg_studio.session.format import FORMAT_VERSION, OUTCOMES, SESSION_SUFFIX
from peg_studio.session.model import Pause, Session
from peg_studio.session.reader import iter_session_paths, parse_session, read_session
from peg_studio.session.writer import (
    SessionRecorder,
    SessionWriter,
    recover_session,
    safe_name_part,
)

__all__ = [
    "FORMAT_VERSION",
    "OUTCOMES",
    "SESSION_SUFFIX",
    "Pause",
    "Session",
    "SessionRecorder",
    "SessionWriter",
    "iter_session_paths",
    "parse_session",
    "read_session",
    "recover_session",
    "safe_name_part",
]
