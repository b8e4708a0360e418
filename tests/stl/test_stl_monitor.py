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
    ("formula", "why"),
    [
        ("F[0,5](G[0,2](F x > 0))", "without a bound inside always inside another temporal"),
        ("once(F x > 0)", "an operator without a bound inside another temporal"),
        ("G(F x > 0 or F y > 0)", "two operators without a bound under one temporal"),
        ("G((F x > 0) iff y > 0)", "an operator without a bound inside iff inside another"),
        ("G(F(G x > 0))", "an operator without a bound inside two temporal operators"),
    ],
)
def test_open_values_one_clamp_cannot_hold_are_refused(formula, why):
    with pytest.raises(SpecError, match=f"live monitoring is not supported.*{why}"):
        PrefixMonitor(formula)


def _prefix_values(formula, trace, params=None, dt=None):
    monitor = PrefixMonitor(formula, params, dt=dt)
    return [
        monitor.update({name: values[step] for name, values in trace.items()})
        for step in range(len(next(iter(trace.values()))))
    ]


def _expected_on_prefixes(formula, trace, params=None, dt=None):
    length = len(next(iter(trace.values())))
    return [
        robustness(
            formula,
            {name: values[: step + 1] for name, values in trace.items()},
            params=params,
            dt=dt,
        )[0]
        for step in range(length)
    ]


def test_formulas_of_the_whole_grammar_match_offline_robustness_on_every_prefix_exactly():
    rng = np.random.default_rng(18)
    monitored = 0
    for _ in range(400):
        formula = random_formula(rng, int(rng.integers(1, 5)))
        trace = random_signals(rng, int(rng.integers(1, 40)))
        try:
            live = _prefix_values(formula, trace)
        except SpecError as error:
            assert "live monitoring is not supported" in str(error)
            assert "without a bound" in str(error)
            continue
        monitored += 1
        assert live == _expected_on_prefixes(formula, trace), formula
    assert monitored > 340


@pytest.mark.parametrize(
    "formula",
    [
        "G(p > 0 -> F q > 0)",
        "G(F p > 0.5)",
        "F(G q > -1)",
        "G(not (p > 0 and G q > 0.5))",
        "F[5,30](p > 0 -> G q > -1.5)",
        "G[0,40](p > 1 implies F q > 1) and G(p > -3 -> F[0,7] q > 0)",
        "G((p > 0 -> F[0,3] q > 0) -> F(historically[0,2] p > -1 and next q > 0))",
        "(p > 0) unless (q > 1) or G(rise (p > 0) -> F fall (q > 0))",
        "G(p > 0.5 -> (q > -1) U (p < -0.5))",
        "F[0,100](not (q > 0 implies (p > -1) unless (q > 1.5)))",
        "F[0,5](p > 1 U q > 1)",
        "G(F p > 1 and (q > 0 -> F q > 1.5) and G[0,3] p > -2)",
    ],
)
def test_unbounded_operators_inside_g_and_f_match_offline_robustness_on_long_takes(formula):
    # rising, falling and noisy stretches: the suffix stacks grow, collapse and merge
    rng = np.random.default_rng(3)
    n = 600
    ramp = np.concatenate((np.linspace(-2, 2, n // 3), np.linspace(2, -2, n // 3)))
    trace = {
        "p": np.round(np.concatenate((ramp, rng.normal(size=n - ramp.size))), 1),
        "q": np.round(np.concatenate((rng.normal(size=n - ramp.size), -ramp)), 1),
    }
    assert _prefix_values(formula, trace) == _expected_on_prefixes(formula, trace)


def test_a_request_answered_late_counts_when_the_response_has_no_bound():
    trace = {"p": [1.0, 0.0, 0.0, 1.0, 0.0], "q": [-1.0, -2.0, 3.0, -1.0, -0.5]}
    live = _prefix_values("G(p > 0 -> F q > 0)", trace)
    assert live == [-1.0, -1.0, 3.0, -1.0, -0.5]  # the open request at 3: q's best since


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
