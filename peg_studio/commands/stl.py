"""`peg-studio stl`: evaluate one STL formula on the signals of a CSV file.

A column named `t` holds time stamps in seconds: the samples are then held onto a uniform
grid (sample-and-hold, `peg_studio.stl.timestamps`), `--dt` defaults to the smallest gap
between stamps, and the formula's `t` is the grid time.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Mapping
from pathlib import Path

from peg_studio.commands import real_number

HELP = "evaluate an STL formula on a CSV of signals (robustness at t=0, or --full)"


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep or not name.strip():
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected NAME=NUMBER, e.g. T_goal=12, got {text!r}"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("formula", metavar="FORMULA", help="STL formula, e.g. 'G(d_obs >= 1)'")
    parser.add_argument(
        "--csv",
        required=True,
        type=Path,
        metavar="FILE",
        help="CSV file whose header names the signals, one row per sample; a column t holds "
        "time stamps (s), held onto a uniform grid of --dt",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        type=_param,
        metavar="NAME=VALUE",
        help="a named constant used in the formula (repeatable)",
    )
    parser.add_argument(
        "--dt",
        type=real_number(0, low_open=True),
        metavar="SECONDS",
        help="sampling period (with a t column: the grid's, default the smallest gap between "
        "stamps); with it every bound needs a unit: [0s, 2.5s] or [0, 25 samples]",
    )
    parser.add_argument(
        "--full",
        action="store_true",
        help="print the whole robustness signal, one line per sample (with a t column: t,value)",
    )


def read_signals(path: Path) -> dict[str, list[float]]:
    """Columns of a numeric CSV file by header name; ConfigError naming file and line if bad."""
    from peg_studio.errors import ConfigError

    try:
        with path.open(newline="", encoding="utf-8-sig") as file:  # a spreadsheet's BOM
            rows = [(number, row) for number, row in enumerate(csv.reader(file), 1) if row]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise ConfigError(f"cannot read {path}: {error}") from None
    if not rows:
        raise ConfigError(f"{path}: empty file, expected a header line naming the signals")
    header = [name.strip() for name in rows[0][1]]
    if any(not name for name in header) or len(set(header)) != len(header):
        raise ConfigError(f"{path}:1: header needs distinct, non-empty signal names: {header}")
    columns: dict[str, list[float]] = {name: [] for name in header}
    for number, row in rows[1:]:
        if len(row) != len(header):
            raise ConfigError(
                f"{path}:{number}: {len(row)} values for {len(header)} columns "
                f"({', '.join(header)})"
            )
        for name, cell in zip(header, row, strict=True):
            try:
                columns[name].append(float(cell))
            except ValueError:
                raise ConfigError(
                    f"{path}:{number}: column {name!r} is not a number: {cell!r}"
                ) from None
    if len(rows) == 1:
        raise ConfigError(f"{path}: no samples after the header line")
    return columns


def _format(value: float) -> str:
    return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def run(args: argparse.Namespace) -> int:
    from peg_studio.errors import ConfigError, SpecError
    from peg_studio.stl import resample_hold, robustness

    columns = read_signals(args.csv)
    signals: Mapping[str, object] = columns
    dt, times = args.dt, None
    if "t" in columns:
        try:
            times, held, dt = resample_hold(columns["t"], columns, args.dt)
        except SpecError as error:
            raise ConfigError(f"{args.csv}: column t: {error}") from None
        signals = {**held, "t": times}
    result = robustness(args.formula, signals, params=dict(args.param), dt=dt)
    if not args.full:
        print(_format(float(result[0])))
    elif times is None:
        for value in result.tolist():
            print(_format(value))
    else:
        for time, value in zip(times.tolist(), result.tolist(), strict=True):
            print(f"{round(time, 9)!r},{_format(value)}")
    return 0
