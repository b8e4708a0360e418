"""Numbers are checked by the parser in every command: a usage error, never a traceback.

Every `type=int` / `type=float` option of `peg_studio/commands` uses one of the shared types
(`whole_number`, `real_number`, `number_list`); the last test keeps it that way.
"""

import re
from pathlib import Path

import pytest

from peg_studio import commands
from peg_studio.cli import main

SWEEP = ["experiment", "grid-sweep", "--out", "never-written"]
CAN_MONITOR = ["can-monitor", "--interface", "virtual", "--channel", "never-opened"]
CAN_REPLAY = ["can-replay", "never-read.asc", "--channel", "never-opened"]
REPLAY = ["replay", "m.npz", "--task", "grid-5x5"]
STL = ["stl", "G(x > 0)", "--csv", "never-read.csv"]


@pytest.mark.parametrize(
    ("argv", "option", "minimum", "value"),
    [
        (REPLAY, "--seed", 0, "-1"),
        (REPLAY, "--episodes", 1, "0"),
        (REPLAY, "--gif-episodes", 1, "-3"),
        (["train", "--task", "grid-5x5", "s", "--out", "o"], "--seed", 0, "-2"),
        (["train", "--task", "grid-5x5", "s", "--out", "o"], "--episodes", 1, "0"),
        (["experiment", "grid"], "--seed", 0, "-1"),
        (["experiment", "grid"], "--trials", 1, "0"),
        (["experiment", "grid"], "--size", 2, "0"),
        (["experiment", "grid"], "--size", 2, "-8"),
        (["experiment", "grid"], "--size", 2, "eight"),
        (["experiment", "grid"], "--size", 2, "8.5"),
        (["experiment", "car"], "--timesteps", 1, "0"),
        (SWEEP, "--seeds", 1, "0"),
        (SWEEP, "--seeds", 1, "-5"),
        (SWEEP, "--seeds", 1, "five"),
        (SWEEP, "--workers", 1, "0"),
        (SWEEP, "--workers", 1, "-2"),
        (SWEEP, "--workers", 1, "x"),
        (CAN_MONITOR, "--bitrate", 1, "-500000"),
        (CAN_REPLAY, "--bitrate", 1, "0"),
        (["studio", "--headless"], "--frames", 1, "0"),
        (["studio", "--headless"], "--seed", 0, "x"),
    ],
)
def test_out_of_range_whole_numbers_are_usage_errors(capsys, argv, option, minimum, value):
    assert main([*argv, option, value]) == 2
    err = capsys.readouterr().err
    assert f"{option}: expected a whole number >= {minimum}, got {value!r}" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "option", "wanted", "value"),
    [
        (["experiment", "grid"], "--slip", "a number in [0, 1)", "1"),
        (["experiment", "grid"], "--slip", "a number in [0, 1)", "-0.1"),
        (["experiment", "grid"], "--slip", "a number in [0, 1)", "nan"),
        (["experiment", "grid"], "--slip", "a number in [0, 1)", "slippery"),
        (REPLAY, "--fps", "a number > 0", "0"),
        (CAN_MONITOR, "--duration", "a number >= 0", "-1"),
        (CAN_MONITOR, "--interval", "a number > 0", "0"),
        (CAN_MONITOR, "--interval", "a number > 0", "inf"),
        (CAN_REPLAY, "--skip", "a number > 0", "-60"),
        (STL, "--dt", "a number > 0", "0"),
        (STL, "--dt", "a number > 0", "-0.1"),
    ],
)
def test_out_of_range_real_numbers_are_usage_errors(capsys, argv, option, wanted, value):
    assert main([*argv, option, value]) == 2
    err = capsys.readouterr().err
    assert f"{option}: expected {wanted}, got {value!r}" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--sizes", "5,0", "expected a whole number >= 2, got '0' in '5,0'"),
        ("--sizes", "5,,8", "expected a whole number >= 2, got '' in '5,,8'"),
        ("--slips", "0.2,1.5", "expected a number in [0, 1), got '1.5' in '0.2,1.5'"),
        ("--demos", "5,-1", "expected a whole number >= 1, got '-1' in '5,-1'"),
    ],
)
def test_out_of_range_list_items_are_usage_errors(capsys, option, value, message):
    assert main([*SWEEP, option, value]) == 2
    err = capsys.readouterr().err
    assert f"{option}: {message}" in err
    assert len([line for line in err.splitlines() if "error:" in line]) == 1
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("10x10", "expected a window of at least 960x640, got '10x10'"),
        ("800x600", "expected a window of at least 960x640, got '800x600'"),
        ("-1280x800", "expected a window of at least 960x640, got '-1280x800'"),
        ("0x0", "expected a window of at least 960x640, got '0x0'"),
        ("big", "expected WIDTHxHEIGHT such as 1280x800, got 'big'"),
        ("1280x", "expected WIDTHxHEIGHT such as 1280x800, got '1280x'"),
    ],
)
def test_studio_window_sizes_are_checked_by_the_parser(capsys, value, message):
    assert main(["studio", "--headless", f"--size={value}"]) == 2
    err = capsys.readouterr().err
    assert f"--size: {message}" in err
    assert "Traceback" not in err


def test_no_command_takes_an_unchecked_int_or_float():
    folder = Path(commands.__file__).parent
    unchecked = [
        f"{path.name}: {match.group(0)}"
        for path in sorted(folder.glob("*.py"))
        for match in re.finditer(r"type=(int|float)\b", path.read_text(encoding="utf-8"))
    ]
    assert not unchecked, "use whole_number / real_number from peg_studio.commands"
