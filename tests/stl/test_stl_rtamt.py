"""Cross-check of the STL engine against rtamt 0.4 (discrete-time offline) on random formulas."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from peg_studio.stl import ast, parse, robustness, robustness_batch

rtamt = pytest.importorskip("rtamt")

SIGNALS = ("x", "y", "z")
FORMULAS = 520


def random_term(rng: np.random.Generator, depth: int) -> ast.Expr:
    choice = rng.integers(6) if depth > 0 else rng.integers(2)
    if choice == 0:
        return ast.Name(SIGNALS[rng.integers(len(SIGNALS))])
    if choice == 1:
        return ast.Number(float(np.round(rng.normal(), 2)))
    if choice == 2:
        return ast.Abs(random_term(rng, depth - 1))
    op = "+-*"[rng.integers(3)] if choice < 5 else "/"
    right = random_term(rng, depth - 1)
    if op == "/":  # never divide by something that can be zero
        right = ast.Number(float(rng.choice([0.5, 2.0, -4.0])))
    return ast.Arith(op, random_term(rng, depth - 1), right)


def random_interval(rng: np.random.Generator, max_hi: int) -> ast.Interval | None:
    if rng.random() < 0.25:
        return None
    lo = int(rng.integers(0, 6)) if rng.random() < 0.8 else int(rng.integers(0, max_hi + 1))
    hi = lo + int(rng.integers(0, max_hi - lo + 1)) if lo < max_hi else lo
    return ast.Interval(ast.Bound(lo), ast.Bound(hi))


def random_formula(rng: np.random.Generator, depth: int) -> ast.Formula:
    if depth == 0 or rng.random() < 0.15:
        op = ast.COMPARISONS[rng.integers(len(ast.COMPARISONS))]
        return ast.Compare(op, random_term(rng, 2), random_term(rng, 1))
    kind = rng.integers(12)
    sub = depth - 1
    if kind == 0:
        return ast.Not(random_formula(rng, sub))
    if kind in (1, 2, 3):
        node_type = (ast.And, ast.Or, ast.Implies)[kind - 1]
        return node_type(random_formula(rng, sub), random_formula(rng, sub))
    if kind in (4, 5, 6, 7):
        node_type = ast.UNARY_TEMPORAL[kind - 4]
        return node_type(random_formula(rng, sub), random_interval(rng, 70))
    node_type = ast.Until if kind < 10 else ast.Since
    # rtamt's bounded until is O(N W^2): keep its windows moderate
    return node_type(random_formula(rng, sub), random_formula(rng, sub), random_interval(rng, 30))


def rtamt_robustness(formula: ast.Formula, signals: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in signals:
        spec.declare_var(name, "float")
    spec.spec = str(formula).replace("!=", "!==")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec.parse()
        length = len(next(iter(signals.values())))
        # rtamt may modify the lists it is given: hand it fresh copies
        data = {"time": list(range(length))}
        data.update({name: [float(v) for v in values] for name, values in signals.items()})
        return np.array([value for _, value in spec.evaluate(data)], dtype=np.float64)


def assert_same(ours: np.ndarray, reference: np.ndarray, formula: ast.Formula) -> None:
    assert ours.shape == reference.shape, formula
    infinite = np.isinf(reference)
    assert np.array_equal(np.isinf(ours), infinite), formula
    assert np.array_equal(ours[infinite], reference[infinite]), formula
    np.testing.assert_allclose(
        ours[~infinite], reference[~infinite], rtol=0, atol=1e-9, err_msg=str(formula)
    )


def random_signals(rng: np.random.Generator, length: int) -> dict[str, np.ndarray]:
    return {name: np.round(rng.normal(size=length), 3) for name in SIGNALS}


def test_random_formulas_match_rtamt():
    rng = np.random.default_rng(20240607)
    for _ in range(FORMULAS):
        formula = random_formula(rng, int(rng.integers(1, 5)))
        assert parse(str(formula)) == formula
        signals = random_signals(rng, int(rng.integers(2, 41)))
        assert_same(robustness(formula, signals), rtamt_robustness(formula, signals), formula)


def test_batch_matches_rtamt_on_traces_of_different_lengths():
    rng = np.random.default_rng(7)
    for _ in range(40):
        formula = random_formula(rng, int(rng.integers(1, 4)))
        traces = [random_signals(rng, int(rng.integers(2, 30))) for _ in range(5)]
        for signals, ours in zip(traces, robustness_batch(formula, traces), strict=True):
            assert_same(ours, rtamt_robustness(formula, signals), formula)
