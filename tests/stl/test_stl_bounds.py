"""Bounds and units: a bare number counts samples only where there is no sampling period."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from peg_studio.errors import SpecError, SpecSyntaxError
from peg_studio.stl import ast, check_bounds, parse, robustness

X = {"x": [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]}


def test_without_a_period_a_bare_bound_counts_samples():
    bare = robustness("F[0,2](x > 1)", X).tolist()
    assert bare == robustness("F[0, 2 samples](x > 1)", X).tolist()
    assert robustness("F[0,2](x > 1)", X).tolist() == [2, 2, 2, -1, -1, -1]


def test_with_a_period_samples_and_seconds_read_as_written():
    as_samples = robustness("F[0, 2 samples](x > 1)", X, dt=0.1).tolist()
    assert as_samples == robustness("F[0, 0.2s](x > 1)", X, dt=0.1).tolist()
    assert as_samples == [2, 2, 2, -1, -1, -1]
    # 2 s at 0.1 s per sample is 20 samples: the window reaches the end of the trace
    assert robustness("F[0, 2s](x > 1)", X, dt=0.1).tolist() == [2, 2, 2, -1, -1, -1]
    assert (
        robustness("G[1 samples, 3 samples](x > 1)", X, dt=0.5).tolist()
        == robustness("G[0.5s, 1.5s](x > 1)", X, dt=0.5).tolist()
    )


def test_a_bare_bound_with_a_period_is_refused_with_both_readings():
    with pytest.raises(SpecError) as caught:
        robustness("F[0,2](x > 1)", X, dt=0.1)
    message = str(caught.value)
    assert "sampled every 0.1 s" in message
    assert "2 samples = 0.2 s here, or 2 s = 20 samples as rtamt reads it" in message
    assert "write [0, 2 samples] or [0, 2s]" in message


def test_a_bare_named_bound_with_a_period_is_refused():
    with pytest.raises(SpecError, match=r"T samples here, or T s as rtamt reads it.*\[1s, T s\]"):
        robustness("F[1s, T](x > 1)", X, params={"T": 2}, dt=0.1)
    assert robustness("F[0, T samples](x > 1)", X, params={"T": 2}, dt=0.1)[0] == 2
    assert robustness("F[0, T s](x > 1)", X, params={"T": 0.2}, dt=0.1)[0] == 2


def test_zero_needs_no_unit():
    assert robustness("F[0, 0.2s](x > 1)", X, dt=0.1)[0] == 2
    assert robustness("F[0, 0](x > 1)", X, dt=0.1)[0] == -1


def test_samples_are_whole_and_print_apart():
    with pytest.raises(SpecSyntaxError, match="whole number of samples"):
        parse("F[0, 2.5 samples](x > 1)")
    formula = parse("F[0, 20 samples](x > 1) and G[0, T samples](x < 9)")
    assert str(formula) == (
        "((eventually[0, 20 samples] (x > 1)) and (always[0, T samples] (x < 9)))"
    )
    assert parse(str(formula)) == formula
    assert formula.left.interval.hi == ast.Bound(20, ast.SAMPLES)


def test_check_bounds_without_a_trace():
    check_bounds("F[0, 2s](x > 1) and G[0, T samples](x < 9)", 0.1)
    check_bounds("F[0, 2](x > 1)", None)
    for formula, dt, message in [
        ("F[0, 2](x > 1)", 0.1, "20 samples as rtamt"),
        ("F[0, 0.25s](x > 1)", 0.1, "whole sample"),
        ("F[0, 2s](x > 1)", None, "no sampling period"),
    ]:
        with pytest.raises(SpecError, match=message):
            check_bounds(formula, dt)


def test_seconds_agree_with_rtamt_at_its_sampling_period():
    rtamt = pytest.importorskip("rtamt")
    rng = np.random.default_rng(3)
    x = np.round(rng.normal(size=30), 3)
    for ours, theirs in [
        ("F[0.2s, 0.5s](x > 0)", "eventually[0.2, 0.5](x > 0)"),
        ("G[0, 1s](x > -1)", "always[0, 1](x > -1)"),
        ("(x > 0) U[0.1s, 0.3s] (x < -0.5)", "(x > 0) until[0.1, 0.3] (x < -0.5)"),
    ]:
        spec = rtamt.StlDiscreteTimeSpecification()
        spec.declare_var("x", "float")
        spec.set_sampling_period(100, "ms", 0.1)
        spec.spec = theirs
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            spec.parse()
            times = [round(0.1 * k, 10) for k in range(len(x))]
            reference = [value for _, value in spec.evaluate({"time": times, "x": list(x)})]
        np.testing.assert_allclose(robustness(ours, {"x": x}, dt=0.1), reference, atol=1e-12)
