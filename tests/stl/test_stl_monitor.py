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


def _distance_under_unbounded(formula: ast.Formula) -> bool:
    """An iff/xor with an unbounded future operator inside, under one: the shape no bounded
    state can monitor exactly (docs/method.md 1.5)."""
    return any(
        isinstance(inner, ast.Iff | ast.Xor) and any(map(_unbounded, ast.walk(inner)))
        for outer in ast.walk(formula)
        if _unbounded(outer)
        for child in ast.children(outer)
        if isinstance(child, ast.Formula)
        for inner in ast.walk(child)
    )


def _unbounded(node: ast.Node) -> bool:
    return isinstance(node, ast.Always | ast.Eventually | ast.Until | ast.Unless) and (
        node.interval is None
    )


@pytest.mark.parametrize(
    "formula",
    [
        "G((F x > 0) iff y > 0)",
        "F(not ((G x > 0) xor y > 0))",
        "(x > 0) U (y > 0 and (F x > 0) iff y > 1)",
    ],
)
def test_a_distance_to_an_open_value_under_an_unbounded_operator_is_refused(formula):
    with pytest.raises(SpecError, match=r"live monitoring is not supported .* iff and xor measure"):
        PrefixMonitor(formula)


def test_g_of_xor_with_an_open_value_reads_the_distance_to_every_past_sample():
    # the lower bound of docs/method.md 1.5: after the prefix below and one sample p = q' = y,
    # G(xor(F p, q)) is the distance from y to the set of past q values, for any y
    rng = np.random.default_rng(4)
    past_q = rng.uniform(0, 1, size=12)
    for y in rng.uniform(0, 1, size=20):
        trace = {"p": np.append(np.full(12, -100.0), y), "q": np.append(past_q, 1000.0)}
        value = robustness("G((F p > 0) xor (q > 0))", trace)[0]
        assert value == np.min(np.abs(y - past_q))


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
        if _distance_under_unbounded(formula):
            with pytest.raises(SpecError, match="iff and xor measure"):
                PrefixMonitor(formula)
            continue
        monitored += 1
        assert _prefix_values(formula, trace) == _expected_on_prefixes(formula, trace), formula
    assert monitored >= 396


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
        # two or more open values at once: the corner monitor
        "once(F p > 0)",
        "p > 0 since (G q > 0)",
        "(G p > 0) U q > 0",
        "G(F(G p > 0))",
        "G(F p > 0 or F q > 0)",
        "F[0,5](G[0,2](F p > 1))",
        "G(historically[0,4](F p > 1) -> prev(G q > -2) or rise(F q > 1))",
        "F[0,3]((F p > 0) iff q > 0) and G(p > 0 -> F(q > 0 and F[0,20] p > 1))",
        "G(not (F p > 1 unless (q > 0 U p > 1.5)))",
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
