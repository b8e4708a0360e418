"""No traceback for the user: a plain message that names the log file, details in the file."""

import logging

from peg_studio.errors import DeviceError, SessionFormatError
from peg_studio.ui.failures import describe_failure, setup_logging


def test_messages_say_what_and_what_to_do_and_log_the_traceback(tmp_path):
    path = setup_logging(tmp_path)
    try:
        try:
            {}["missing"]
        except KeyError as error:
            failure = describe_failure(error, "opening the graph")
        device = describe_failure(DeviceError("wheel G29 unplugged"), "recording")
        damaged = describe_failure(
            SessionFormatError("a.jsonl", "not a session", 3), "reading sessions"
        )
        for handler in logging.getLogger("peg_studio").handlers:
            handler.flush()
        assert failure.title == "Something went wrong while opening the graph"
        assert failure.log_path == path
        assert any(str(path) in line for line in failure.lines())
        assert "Traceback" in path.read_text()
        assert "Check the cable" in device.todo
        assert damaged.what == "a.jsonl:3: not a session"
        assert all("Traceback" not in line for line in failure.lines())
    finally:
        root = logging.getLogger("peg_studio")
        for handler in list(root.handlers):
            if isinstance(handler, logging.FileHandler):
                root.removeHandler(handler)
                handler.close()
