"""`peg-studio stl FORMULA --csv FILE`."""

from __future__ import annotations

import subprocess
import sys

import pytest

from peg_studio.cli import main


@pytest.fixture
def trace_csv(tmp_path):
    path = tmp_path / "trace.csv"
    path.write_text("x, y\n1.0, 0\n3.0, -1\n-2.0, 2\n0.5, 2\n")
    return path


def test_robustness_at_start(trace_csv, capsys):
    assert main(["stl", "G[1,2](x > 1)", "--csv", str(trace_csv)]) == 0
    assert capsys.readouterr().out == "-3.0\n"


def test_full_signal_with_params_and_dt(trace_csv, capsys):
    argv = ["stl", "F[0s, 0.1s](x > c)", "--csv", str(trace_csv), "--param", "c=1", "--dt", "0.1"]
    assert main([*argv, "--full"]) == 0
    assert capsys.readouterr().out.splitlines() == ["2.0", "2.0", "-0.5", "-0.5"]
    assert main(["stl", "G[1,2](x > 1)", "--csv", str(trace_csv), "--full"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "inf"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "empty file"),
        ("x,y\n", "no samples"),
        ("x,y\n1,2\n3\n", "trace.csv:3: 1 values for 2 columns"),
        ("x,y\n1,abc\n", "trace.csv:2: column 'y' is not a number: 'abc'"),
        ("x,x\n1,2\n", "distinct"),
    ],
)
def test_bad_csv_is_one_line_error(tmp_path, capsys, content, message):
    path = tmp_path / "trace.csv"
    path.write_text(content)
    assert main(["stl", "G(x > 1)", "--csv", str(path)]) == 1
    error = capsys.readouterr().err
    assert message in error
    assert error.count("\n") == 1


def test_bad_formula_signal_and_param(trace_csv, tmp_path, capsys):
    assert main(["stl", "G(x >", "--csv", str(trace_csv)]) == 1
    assert "position 5" in capsys.readouterr().err
    assert main(["stl", "G(speed > 1)", "--csv", str(trace_csv)]) == 1
    assert "available signals are x, y" in capsys.readouterr().err
    assert main(["stl", "F[0, T](x > 1)", "--csv", str(trace_csv)]) == 1
    assert "missing param 'T' used as a time bound" in (err := capsys.readouterr().err)
    assert "--param T=VALUE" in err  # the fix as the command line spells it
    assert main(["stl", "F[0s, 1s](x > 1)", "--csv", str(trace_csv)]) == 1
    assert "--dt SECONDS" in capsys.readouterr().err
    assert main(["stl", "F[0, 2](x > 1)", "--csv", str(trace_csv), "--dt", "0.1"]) == 1
    assert "2 s = 20 samples as rtamt reads it: write [0, 2 samples] or [0, 2s]" in (
        err := capsys.readouterr().err
    )
    assert err.count("\n") == 1
    assert main(["stl", "G(x > 1)", "--csv", str(tmp_path / "missing.csv")]) == 1
    assert "cannot read" in capsys.readouterr().err
    assert main(["stl", "G(x > 1)", "--csv", str(trace_csv), "--param", "T"]) == 2


def test_runs_as_a_program(trace_csv):
    completed = subprocess.run(
        [sys.executable, "-m", "peg_studio", "stl", "F(y > 1)", "--csv", str(trace_csv)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout == "1.0\n"


def test_a_t_column_holds_uneven_samples_on_a_grid(tmp_path, capsys):
    even = tmp_path / "even.csv"
    even.write_text("t,x\n0,1.0\n0.1,3.0\n0.2,-2.0\n0.30000000000000004,0.5\n")
    assert main(["stl", "F[0s, 0.1s](x > 1)", "--csv", str(even), "--full"]) == 0
    assert capsys.readouterr().out.splitlines() == ["0.0,2.0", "0.1,2.0", "0.2,-0.5", "0.3,-0.5"]
    uneven = tmp_path / "uneven.csv"
    uneven.write_text("t,x\n0,0\n0.1,1\n0.3,3\n0.35,0\n")
    assert main(["stl", "F[0, 0.1s](x > 0.5)", "--csv", str(uneven)]) == 0
    assert capsys.readouterr().out == "0.5\n"
    assert main(["stl", "F(x > 2 and t < 0.32)", "--csv", str(uneven), "--dt", "0.05"]) == 0
    assert float(capsys.readouterr().out) == pytest.approx(0.02)  # t is the grid time, 0.3 s
    assert main(["stl", "F[0, 2](x > 0.5)", "--csv", str(uneven)]) == 1
    assert "sampled every 0.05 s" in capsys.readouterr().err
    assert main(["stl", "G(x > 0)", "--csv", str(uneven), "--dt", "0.1"]) == 1
    error = capsys.readouterr().err
    assert "uneven.csv: column t: time stamps 2 and 3 are 0.05 s apart" in error
    assert error.count("\n") == 1


def test_a_spreadsheet_s_byte_order_mark_is_not_part_of_the_first_name(tmp_path, capsys):
    path = tmp_path / "exported.csv"
    path.write_bytes("\ufeffx,y\n1.0,0\n3.0,-1\n".encode())  # as Excel saves "CSV UTF-8"
    assert main(["stl", "G(x > 0)", "--csv", str(path)]) == 0
    assert capsys.readouterr().out == "1.0\n"
