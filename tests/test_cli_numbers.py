"""Seeds and counts are checked by the parser in every command: a usage error, never a traceback."""

import pytest

from peg_studio.cli import main


@pytest.mark.parametrize(
    ("argv", "option", "minimum", "value"),
    [
        (["replay", "m.npz", "--task", "grid-5x5"], "--seed", 0, "-1"),
        (["replay", "m.npz", "--task", "grid-5x5"], "--episodes", 1, "0"),
        (["train", "--task", "grid-5x5", "s", "--out", "o"], "--seed", 0, "-2"),
        (["train", "--task", "grid-5x5", "s", "--out", "o"], "--episodes", 1, "0"),
        (["experiment", "grid"], "--seed", 0, "-1"),
        (["experiment", "grid"], "--trials", 1, "0"),
        (["experiment", "car"], "--timesteps", 1, "0"),
        (["studio", "--headless"], "--frames", 1, "0"),
        (["studio", "--headless"], "--seed", 0, "x"),
    ],
)
def test_out_of_range_numbers_are_usage_errors(capsys, argv, option, minimum, value):
    assert main([*argv, option, value]) == 2
    err = capsys.readouterr().err
    assert f"{option}: expected a whole number >= {minimum}, got {value!r}" in err
    assert "Traceback" not in err
