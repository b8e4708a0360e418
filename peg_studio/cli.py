"""The `peg-studio` command line: every headless command, one module each.

Subcommands live in `peg_studio.commands`; each module defines `HELP`,
`add_arguments(parser)` and `run(args) -> int` and keeps heavy imports inside
`run`, so that `peg-studio score` starts fast. The `studio` command is the
only one that touches `peg_studio.ui`, and lazily.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import pkgutil
import signal
import sys
import threading
import traceback
from collections.abc import Iterator, Sequence

from peg_studio import __version__, commands
from peg_studio.errors import PegError

EXIT_OK, EXIT_BAD_INPUT, EXIT_USAGE = 0, 1, 2
EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE, as a shell reports a program whose reader went away (`... | head`)."""
DEFAULT_COMMAND = "studio"
STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name)
)
"""Signals that ask a command to stop (a service manager, a closed terminal): handled as
Ctrl+C is, so that a take being recorded is closed with its footer and workers stop."""


class Terminated(KeyboardInterrupt):
    """A stop signal (`STOP_SIGNALS`), raised where the command is, as Ctrl+C raises
    KeyboardInterrupt: every `finally` that closes a take or stops workers runs."""

    def __init__(self, signal_number: int) -> None:
        super().__init__(signal.Signals(signal_number).name)
        self.signal_number = signal_number


def _raise_terminated(signal_number: int, frame: object) -> None:
    raise Terminated(signal_number)


@contextlib.contextmanager
def _stop_signals_interrupt() -> Iterator[None]:
    """While a command runs, `STOP_SIGNALS` raise `Terminated`; the old handlers come back.
    Only the main thread may set handlers: called from another, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {number: signal.signal(number, _raise_terminated) for number in STOP_SIGNALS}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def _command_modules() -> dict[str, object]:
    found = {}
    for info in pkgutil.iter_modules(commands.__path__):
        if not info.name.startswith("_"):
            # a trailing _ lets a command be named like a keyword (import_ -> import)
            found[info.name.rstrip("_").replace("_", "-")] = importlib.import_module(
                f"{commands.__name__}.{info.name}"
            )
    return dict(sorted(found.items()))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="peg-studio",
        description="Record demonstrations, score them with STL, learn performance graphs.",
    )
    parser.add_argument("--version", action="version", version=f"peg-studio {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show full tracebacks instead of one-line errors"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in _command_modules().items():
        command = sub.add_parser(name, help=module.HELP, description=module.HELP)
        command.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS
        )
        module.add_arguments(command)
        command.set_defaults(handler=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; return its exit status (0 ok, 1 bad input, 2 usage)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not any(not a.startswith("-") for a in argv) and not {"-h", "--help", "--version"} & set(
        argv
    ):
        names = _command_modules()
        argv = [*argv, DEFAULT_COMMAND] if DEFAULT_COMMAND in names else [*argv, "--help"]
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    except PegError as error:  # an argument type that loads its layer (the studio's --size)
        print(f"peg-studio: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        with _stop_signals_interrupt():
            status = int(args.handler(args) or EXIT_OK)
        sys.stdout.flush()  # a reader that went away shows here, not as a traceback at exit
        return status
    except BrokenPipeError:
        # `peg-studio score ... | head`: stop quietly; what is still buffered goes nowhere
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except PegError as error:
        if args.debug:
            traceback.print_exc()
        print(f"peg-studio: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated as stop:
        print(f"peg-studio: stopped by {stop}", file=sys.stderr)
        return 128 + stop.signal_number
    except KeyboardInterrupt:
        print("peg-studio: interrupted", file=sys.stderr)
        return 130
