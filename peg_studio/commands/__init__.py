"""One module per `peg-studio` subcommand: each defines `HELP`, `add_arguments` and `run`.

The argparse types below check numbers where they are parsed, so that a value out of range
is a usage error (exit 2, one line naming the option), never a traceback or a late exit 1.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from peg_studio.scaleout import ScaleOut

T = TypeVar("T")

FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
"""How a spreadsheet cell starts when a spreadsheet would run it as a formula."""


def spreadsheet_safe(text: str) -> str:
    """A text cell of a CSV file that a spreadsheet shows as text, never runs as a formula
    (a session or demonstration named `=HYPERLINK(...)`): such a cell starts with a quote.

    >>> spreadsheet_safe("=1+1"), spreadsheet_safe("grid-5x5-alice-1.pegs")
    ("'=1+1", 'grid-5x5-alice-1.pegs')
    """
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def one_line(text: str) -> str:
    """`text` for one line of terminal output: control characters (a newline in a file name
    would forge a line of the table) are shown escaped.

    >>> one_line("a\\nb.pegs")
    'a\\\\nb.pegs'
    """
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)


def whole_number(minimum: int) -> Callable[[str], int]:
    """An argparse type for counts and seeds: an integer >= `minimum`, else a usage error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {text!r}")
        return value

    return parse


def real_number(
    low: float, high: float | None = None, *, low_open: bool = False
) -> Callable[[str], float]:
    """An argparse type for a finite number >= `low` (> `low` if `low_open`) and < `high`.

    `real_number(0, 1)` is a probability in [0, 1); `real_number(0, low_open=True)` a duration
    or rate that must be positive; NaN and infinities are refused like any other bad value.
    """
    if high is None:
        wanted = f"a number {'>' if low_open else '>='} {low:g}"
    else:
        wanted = f"a number in {'(' if low_open else '['}{low:g}, {high:g})"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        too_low = value <= low if low_open else value < low
        if not math.isfinite(value) or too_low or (high is not None and value >= high):
            raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}")
        return value

    return parse


def number_list(item: Callable[[str], T], example: str) -> Callable[[str], tuple[T, ...]]:
    """An argparse type for comma-separated values, each checked by the argparse type `item`."""

    def parse(text: str) -> tuple[T, ...]:
        values = []
        for part in text.split(","):
            try:
                values.append(item(part.strip()))
            except argparse.ArgumentTypeError as error:
                raise argparse.ArgumentTypeError(
                    f"{error} in {text!r} (a list like {example})"
                ) from None
        return tuple(values)

    return parse


_LOCAL_CLUSTER = re.compile(r"local:([1-9][0-9]*)")


def local_cluster_size(text: str) -> int:
    """An argparse type: "local:N", a Dask LocalCluster of N worker processes."""
    match = _LOCAL_CLUSTER.fullmatch(text.strip())
    if match is None:
        raise argparse.ArgumentTypeError(f"expected local:N such as local:4, got {text!r}")
    return int(match.group(1))


def add_scaleout_arguments(parser: argparse.ArgumentParser) -> None:
    """Where a command's independent units run (`peg_studio.scaleout`): `--workers N` local
    processes, or Dask: `--scheduler ADDRESS` (a running cluster), `--cluster local:N`."""
    group = parser.add_argument_group("scale-out (docs/scale-out.md)")
    group.add_argument(
        "--workers", type=whole_number(1), default=1, metavar="N", help="processes (1)"
    )
    where = group.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="run the units on this Dask cluster (tcp://...)"
    )
    where.add_argument(
        "--cluster",
        type=local_cluster_size,
        metavar="local:N",
        help="run the units on a Dask LocalCluster of N workers",
    )


def scaleout_from_args(args: argparse.Namespace) -> ScaleOut:
    """Where the units of a command run, from its `add_scaleout_arguments` options."""
    from peg_studio.scaleout import ScaleOut

    return ScaleOut(workers=args.workers, scheduler=args.scheduler, cluster=args.cluster)
