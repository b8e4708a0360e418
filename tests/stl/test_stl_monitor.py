"""PrefixMonitor: live robustness equals offline robustness at t = 0 on every prefix."""

from __future__ import annotations

import math

import numpy as np
import pytest
from random_stl import random_formula, random_signals

from peg_studio.errors import SpecError
from peg_studio.stl import PrefixMonitor, ast, parse, robustness

SIGNALS = ("x", "y")


def random_proposition(rng: np.random.Generator, depth: int = 1) -> ast.Formula:
    if depth == 0 or rng.random() < 0.5:
        op = ast.COMPARISONS[rng.integers(len(ast.COMPARISONS))]
        name = ast.Name(SIGNALS[rng.integers(2)])
        return ast.Compare(op, name, ast.Number(float(np.round(rng.normal(), 1))))
    node_type = (ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)[rng.integers(5)]
    return node_type(random_proposition(rng, depth - 1), random_proposition(rng, depth - 1))


def random_interval(rng: np.random.Generator) -> ast.Interval | None:
    if rng.random() < 0.3:
        return None
    lo = int(rng.integers(0, 5))
    return ast.Interval(ast.Bound(lo), ast.Bound(lo + int(rng.integers(0, 12))))


def random_monitorable(rng: np.random.Generator, depth: int = 2) -> ast.Formula:
    """A boolean combination of propositions and temporal operators over propositions."""
    kind = rng.integers(5) if depth > 0 else rng.integers(2)
    if kind == 0:
        return random_proposition(rng)
    if kind == 1:
        interval = random_interval(rng)
        node_type = ast.TEMPORAL[rng.integers(len(ast.TEMPORAL))]
        if node_type in ast.BINARY_TEMPORAL:
            return node_type(random_proposition(rng), random_proposition(rng), interval)
        return node_type(random_proposition(rng), interval)
    if kind == 2:
        return ast.Not(random_monitorable(rng, depth - 1))
    node_type = (ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)[rng.integers(5)]
    return node_type(random_monitorable(rng, depth - 1), random_monitorable(rng, depth - 1))


def test_monitor_matches_offline_robustness_on_every_prefix():
    rng = np.random.default_rng(5)
    for _ in range(150):
        formula = random_monitorable(rng)
        n = int(rng.integers(1, 25))
        trace = {name: np.round(rng.normal(size=n), 2) for name in SIGNALS}
        monitor = PrefixMonitor(formula)
        assert monitor.value is None
        for step in range(n):
            value = monitor.update({name: trace[name][step] for name in SIGNALS})
            prefix = {name: values[: step + 1] for name, values in trace.items()}
            expected = robustness(formula, prefix)[0]
            assert value == pytest.approx(expected, abs=1e-12) or value == expected, formula
            assert monitor.value == value


def test_task_spec_with_params_and_units():
    spec = "G(d_obs >= 1) and F[0, T_goal samples](d_goal < 1) and G[0s, 0.5s](v <= v_max)"
    params = {"T_goal": 3, "v_max": 2.0}
    monitor = PrefixMonitor(spec, params, dt=0.25)
    trace = {"d_obs": [3.0, 2.0, 1.5, 2.0], "d_goal": [4.0, 3.0, 2.0, 0.5], "v": [1.0, 1.5, 1.0, 3]}
    for step in range(4):
        value = monitor.update({name: values[step] for name, values in trace.items()})
        prefix = {name: values[: step + 1] for name, values in trace.items()}
        assert value == robustness(spec, prefix, params=params, dt=0.25)[0]
    assert monitor.value == 0.5
    assert monitor.steps == 4


@pytest.mark.parametrize(
    "formula",
    ["G(F(x > 1))", "F[0,5](x > 1 U y > 0)", "(G x > 1) U y > 0", "once(F x > 0)"],
)
def test_an_unbounded_future_operator_inside_a_temporal_one_is_refused(formula):
    with pytest.raises(SpecError, match="an operator without a bound inside another temporal"):
        PrefixMonitor(formula)


@pytest.mark.parametrize(
    "formula", ["prev (x > 1)", "x > 0 and next (x > 1)", "rise (x > 1)", "x > 0 unless y > 0"]
)
def test_operators_scored_offline_only_are_refused(formula):
    with pytest.raises(SpecError, match=r"live monitoring is not supported.*scored offline only"):
        PrefixMonitor(formula)


def _prefix_values(formula, trace, params=None, dt=None):
    monitor = PrefixMonitor(formula, params, dt=dt)
    return [
        monitor.update({name: values[step] for name, values in trace.items()})
        for step in range(len(next(iter(trace.values()))))
    ]


def test_nested_formulas_match_offline_robustness_on_every_prefix_exactly():
    rng = np.random.default_rng(18)
    monitored = 0
    for _ in range(300):
        formula = random_formula(rng, int(rng.integers(1, 5)))
        trace = random_signals(rng, int(rng.integers(1, 40)))
        try:
            live = _prefix_values(formula, trace)
        except SpecError as error:
            assert "without a bound inside another temporal operator" in str(error)
            continue
        monitored += 1
        expected = [
            robustness(formula, {name: values[: step + 1] for name, values in trace.items()})[0]
            for step in range(len(live))
        ]
        assert live == expected, formula
    assert monitored > 200


def test_a_request_answered_within_its_window_and_one_answered_too_late():
    formula = "G(p > 0 -> F[0,2] q > 0)"
    trace = {
        "p": [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        "q": [-1.0, -2.0, 3.0, -1.0, -1.0, -1.0, 2.0],
    }
    live = _prefix_values(formula, trace)
    assert live[2] == 3.0  # the first request is answered at sample 2
    assert live[3:] == [-1.0, -1.0, -1.0, -1.0]  # the second one never is within 2 samples


def test_bad_steps_are_reported():
    monitor = PrefixMonitor(parse("G(x > 1)"))
    with pytest.raises(SpecError, match=r"unknown signal 'x' at step 0: available signals are y"):
        monitor.update({"y": 1.0})
    with pytest.raises(SpecError, match="NaN"):
        monitor.update({"x": math.nan})
    with pytest.raises(SpecError, match="undefined"):
        PrefixMonitor("x / y > 0").update({"x": 0.0, "y": 0.0})
    with pytest.raises(SpecError, match="missing param 'T'"):
        PrefixMonitor("F[0, T](x > 1)")
