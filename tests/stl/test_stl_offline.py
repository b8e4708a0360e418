"""Offline robustness: input checking, inputs left alone, batch scoring, large windows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from peg_studio.errors import SpecError
from peg_studio.stl import (
    parse,
    robustness,
    robustness_at_start_batch,
    robustness_batch,
)
from peg_studio.stl.kernels import (
    SHORT_WINDOW,
    bounded_extremum,
    bounded_until,
    unbounded_until,
)

INF = math.inf


@pytest.mark.parametrize(
    ("signals", "message"),
    [
        ({"x": [1.0, 2.0], "y": [1.0]}, "unequal lengths"),
        ({"x": [], "y": []}, "empty trace"),
        ({}, "empty trace"),
        ({"x": [1.0, math.nan], "y": [0.0, 0.0]}, "'x' is NaN at sample 1"),
        ({"x": [[1.0, 2.0]], "y": [[1.0, 2.0]]}, "must be 1-D"),
        ({"x": ["a", "b"], "y": [1.0, 2.0]}, "not numeric"),
        ({"x": [1.0], "z": [1.0]}, r"unknown signal 'y': available signals are x, z"),
    ],
)
def test_bad_signals_are_rejected(signals, message):
    with pytest.raises(SpecError, match=message):
        robustness("x > 0 and y > 0", signals)


def test_nan_in_an_unused_signal_is_fine():
    assert robustness("x > 0", {"x": [1.0], "w": [math.nan]}).tolist() == [1.0]


def test_missing_and_ambiguous_params():
    with pytest.raises(SpecError, match="missing param 'T_goal'"):
        robustness("F[0, T_goal](x > 0)", {"x": [1.0]})
    with pytest.raises(SpecError, match=r"unknown signal 'c'.*params: T"):
        robustness("F[0, T](x > c)", {"x": [1.0]}, params={"T": 1})
    with pytest.raises(SpecError, match="both a signal and a param"):
        robustness("x > c", {"x": [1.0], "c": [0.0]}, params={"c": 1})
    with pytest.raises(SpecError, match="whole number of samples"):
        robustness("F[0, T](x > 0)", {"x": [1.0]}, params={"T": 1.5})
    with pytest.raises(SpecError, match="empty interval"):
        robustness("F[A, B](x > 0)", {"x": [1.0]}, params={"A": 3, "B": 1})
    with pytest.raises(SpecError, match="must be a number"):
        robustness("x > c", {"x": [1.0]}, params={"c": "high"})


def test_nan_produced_by_arithmetic_is_reported():
    with pytest.raises(SpecError, match="NaN"):
        robustness("x / y > 0", {"x": [0.0], "y": [0.0]})
    assert robustness("x / y > 0", {"x": [1.0], "y": [0.0]}).tolist() == [INF]


def test_inputs_are_never_modified():
    x = np.array([3.0, -1.0, 2.0, 0.5])
    y = [0.5, 2.0, -1.0, 1.0]
    x_before, y_before = x.copy(), list(y)
    formula = "G[0,2](x > 0) or (x > 0 U[1,3] y > 0) and historically (y < 3) or F x > 1"
    robustness(formula, {"x": x, "y": y})
    robustness_batch(formula, [{"x": x, "y": y}, {"x": x[:2], "y": y[:2]}])
    np.testing.assert_array_equal(x, x_before)
    assert y == y_before
    # read-only inputs work too
    x.setflags(write=False)
    robustness(formula, {"x": x, "y": y})


def test_result_is_a_fresh_array():
    x = np.array([1.0, 2.0])
    result = robustness("x > 0", {"x": x})
    result[0] = 99.0
    assert x[0] == 1.0


def test_batch_equals_one_by_one_with_per_trace_params():
    rng = np.random.default_rng(3)
    formula = parse("G[0, T](x > -1) and F(y > c) or (x > 0 U[1, 4] y > 0) or once[0,2](x > 1)")
    lengths = [1, 7, 40, 41, 3, 120, 5]
    traces = [{"x": rng.normal(size=n), "y": rng.normal(size=n)} for n in lengths]
    params = [{"T": t % 3, "c": 0.5 if t % 2 else 0.0} for t in range(len(traces))]
    batch = robustness_batch(formula, traces, params=params)
    starts = robustness_at_start_batch(formula, traces, params=params)
    for trace, trace_params, result, start in zip(traces, params, batch, starts, strict=True):
        expected = robustness(formula, trace, params=trace_params)
        np.testing.assert_array_equal(result, expected)
        assert start == expected[0]
    assert starts.dtype == np.float64 and starts.shape == (len(traces),)


def test_batch_errors_name_the_trace():
    with pytest.raises(SpecError, match="trace 1: signals have unequal lengths"):
        robustness_batch("x > 0", [{"x": [1.0]}, {"x": [1.0], "y": [1.0, 2.0]}])
    with pytest.raises(SpecError, match="one per trace"):
        robustness_batch("x > 0", [{"x": [1.0]}], params=[{}, {}])
    with pytest.raises(SpecError, match=r"trace 1: robustness is undefined \(NaN\) at sample 0"):
        robustness_batch("x / y > 0", [{"x": [1.0], "y": [1.0]}, {"x": [0.0, 1], "y": [0.0, 1]}])
    assert robustness_batch("x > 0", []) == []


def brute_force_until(p, q, lo, hi, times=None):
    """The definition, directly: max over witnesses of min(q there, p before it)."""
    n = len(p)
    times = range(n) if times is None else times
    out = []
    for t in times:
        best, p_before = -INF, min(p[t : t + lo], default=INF)
        for witness in range(t + lo, min(t + hi, n - 1) + 1):
            best = max(best, min(q[witness], p_before))
            p_before = min(p_before, p[witness])
        out.append(best)
    return np.array(out)


@pytest.mark.parametrize("n", [1, 2, 3, 17, 64, 257])
def test_kernels_against_brute_force(n):
    rng = np.random.default_rng(n)
    p, q = rng.normal(size=n), rng.normal(size=n)
    for lo, hi in [(0, 0), (0, 1), (1, 5), (0, 63), (3, 300), (0, n - 1), (2, 10 * n), (n, n)]:
        expected_until = brute_force_until(p, q, lo, hi)
        np.testing.assert_array_equal(bounded_until(p[None], q[None], lo, hi)[0], expected_until)
        windows = [p[t + lo : t + hi + 1] for t in range(n)]
        expected_min = [w.min() if w.size else INF for w in windows]
        np.testing.assert_array_equal(
            bounded_extremum(p[None], lo, hi, np.minimum)[0], expected_min
        )
    np.testing.assert_array_equal(
        unbounded_until(p[None], q[None])[0], brute_force_until(p, q, 0, n)
    )


def test_wide_windows_take_the_van_herk_path_exactly():
    # a window wider than the doubling threshold takes the van Herk path
    rng = np.random.default_rng(11)
    n = 5000
    p, q = rng.normal(size=n), rng.normal(size=n)
    wide = SHORT_WINDOW + 1
    for lo, hi in [(0, wide - 1), (10, 10 + 2 * wide)]:
        got = bounded_extremum(p[None], lo, hi, np.maximum)[0]
        expected = [p[t + lo : t + hi + 1].max() if t + lo < n else -INF for t in range(n)]
        np.testing.assert_array_equal(got, expected)
    for lo, hi in [(0, 700), (5, 1200)]:
        checks = list(range(0, n, 97))
        got = bounded_until(p[None], q[None], lo, hi)[0][checks]
        np.testing.assert_array_equal(got, brute_force_until(p, q, lo, hi, checks))


def reference_until_rows(p, q):
    """The backward recursion, one column at a time, vectorized over rows."""
    out = np.empty_like(p)
    y = np.full(p.shape[0], -INF)
    for index in range(p.shape[1] - 1, -1, -1):
        y = np.maximum(q[:, index], np.minimum(p[:, index], y))
        out[:, index] = y
    return out


@pytest.mark.parametrize("shape", [(1, 140_001), (200, 2500)])
def test_unbounded_until_in_several_segments(shape):
    rng = np.random.default_rng(shape[0])
    p, q = rng.normal(size=shape), rng.normal(size=shape) - 2.0
    np.testing.assert_array_equal(unbounded_until(p, q), reference_until_rows(p, q))


@pytest.mark.parametrize("shape", [(1, 300_000), (100, 3000)])
def test_narrow_windows_in_cache_sized_pieces(shape):
    from numpy.lib.stride_tricks import sliding_window_view

    rng = np.random.default_rng(shape[0])
    x = rng.normal(size=shape)
    for lo, hi in [(0, 50), (7, 100)]:
        width = hi - lo + 1
        padded = np.concatenate([x, np.full((shape[0], hi), INF)], axis=1)
        expected = sliding_window_view(padded[:, lo:], width, axis=1)[:, : shape[1]].min(axis=2)
        np.testing.assert_array_equal(bounded_extremum(x, lo, hi, np.minimum), expected)
