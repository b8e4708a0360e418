"""Time-stamped signals: sample-and-hold onto a uniform grid, then the usual semantics."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from peg_studio.errors import SpecError
from peg_studio.session import read_session
from peg_studio.stl import resample_hold, robustness

INF = float("inf")


def test_even_stamps_are_the_grid_and_agree_with_rtamt():
    rtamt = pytest.importorskip("rtamt")
    rng = np.random.default_rng(11)
    x, y = np.round(rng.normal(size=(2, 40)), 3)
    times = [round(0.1 * k, 10) for k in range(40)]  # as a CSV writes them
    grid, held, dt = resample_hold(times, {"x": x, "y": y})
    assert dt == pytest.approx(0.1) and np.allclose(grid, times)
    assert np.array_equal(held["x"], x) and np.array_equal(held["y"], y)
    for ours, theirs in [
        ("G[0.2s, 0.5s](x > -1)", "always[0.2, 0.5](x > -1)"),
        ("F[0, 1s](x > 1) and G(y < 2)", "eventually[0, 1](x > 1) and always(y < 2)"),
        ("(x > -1) U[0.1s, 0.4s] (y > 1)", "(x > -1) until[0.1, 0.4] (y > 1)"),
        ("once[0.3s, 0.6s](y > 1)", "once[0.3, 0.6](y > 1)"),
    ]:
        spec = rtamt.StlDiscreteTimeSpecification()
        spec.declare_var("x", "float")
        spec.declare_var("y", "float")
        spec.set_sampling_period(100, "ms", 0.1)
        spec.spec = theirs
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            spec.parse()
            data = {"time": list(times), "x": list(x), "y": list(y)}
            reference = [value for _, value in spec.evaluate(data)]
        np.testing.assert_allclose(robustness(ours, held, dt=dt), reference, atol=1e-12)


def test_uneven_stamps_hold_the_last_sample():
    # samples at 0, 0.1, 0.3 and 0.35 s; the smallest gap, 0.05 s, is the grid's period
    grid, held, dt = resample_hold([0.0, 0.1, 0.3, 0.35], {"x": [0.0, 1.0, 3.0, 0.0]})
    assert dt == pytest.approx(0.05)
    assert np.allclose(grid, [0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35])
    assert held["x"].tolist() == [0, 0, 1, 1, 1, 1, 3, 0]
    # worked by hand: F over the next 0.1 s (3 grid points) of x > 0.5
    assert robustness("F[0, 0.1s](x > 0.5)", held, dt=dt).tolist() == [
        0.5,
        0.5,
        0.5,
        0.5,
        2.5,
        2.5,
        2.5,
        -0.5,
    ]
    # x held at 1 from 0.1 s to 0.3 s: G over [0.1 s, 0.25 s] holds from t = 0 only
    assert robustness("G[0.1s, 0.25s](x > 0.5)", held, dt=dt)[0] == 0.5


def test_a_coarser_grid_covers_the_last_stamp():
    grid, held, dt = resample_hold([0.0, 0.25, 0.35], {"x": [1.0, 2.0, 3.0]}, dt=0.1)
    assert dt == 0.1 and np.allclose(grid, [0, 0.1, 0.2, 0.3, 0.4])
    assert held["x"].tolist() == [1, 1, 1, 2, 3]  # 0.3 holds the 0.25 s sample, 0.4 the last
    assert robustness("F[0.3s, 0.4s](x > 2.5)", held, dt=dt)[0] == 0.5


def test_one_sample_needs_no_period():
    grid, held, dt = resample_hold([2.0], {"x": [5.0]})
    assert grid.tolist() == [2.0] and held["x"].tolist() == [5.0] and dt is None


@pytest.mark.parametrize(
    ("times", "values", "dt", "message"),
    [
        ([0.0, 0.2, 0.2], [1, 2, 3], None, r"time stamp 2 \(0.2 s\) is not after the one before"),
        ([0.0, 0.3, 0.1], [1, 2, 3], None, "increase strictly"),
        ([0.0, float("nan")], [1, 2], None, "time stamp 1 is nan"),
        ([0.0, 0.1], [1, 2, 3], None, "'x' has 3 values for 2 time stamps"),
        ([0.0, 0.1, 0.3], [1, 2, 3], 0.2, r"0 and 1 are 0.1 s apart: a grid of dt=0.2 s would"),
        ([0.0, 0.1], [1, 2], -1.0, "positive"),
        ([], [], None, "non-empty"),
    ],
)
def test_bad_stamps_are_refused(times, values, dt, message):
    with pytest.raises(SpecError, match=message):
        resample_hold(times, {"x": values}, dt=dt)


def test_recorded_sessions_are_already_on_their_grid():
    examples = sorted((Path(__file__).parents[2] / "assets" / "examples").glob("car-2d-*.pegs"))
    session = read_session(examples[0], use_cache=False)
    grid, held, dt = resample_hold(session.sim_time, session.signals)
    assert dt == pytest.approx(session.dt) and np.allclose(grid, session.sim_time)
    assert all(np.array_equal(held[name], session.signals[name]) for name in session.signals)
