"""The `peg-studio` command line: every headless command, one module each.

Subcommands live in `peg_studio.commands`; each module defines `HELP`,
`add_arguments(parser)` and `run(args) -> int` and keeps heavy imports inside
`run`, so that `peg-studio score` starts fast. The `studio` command is the
only one that touches `peg_studio.ui`, and lazily.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import traceback
from collections.abc import Sequence

from peg_studio import __version__, commands
from peg_studio.errors import PegError

EXIT_OK, EXIT_BAD_INPUT, EXIT_USAGE = 0, 1, 2
EXIT_BROKEN_PIPE = 141
"""128 + SIGPIPE, as a shell reports a program whose reader went away (`... | head`)."""
DEFAULT_COMMAND = "studio"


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
    except KeyboardInterrupt:
        print("peg-studio: interrupted", file=sys.stderr)
        return 130
