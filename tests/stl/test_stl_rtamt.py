"""Cross-check of the STL engine against rtamt 0.4 (discrete-time offline) on random formulas."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from peg_studio.stl import ast, parse, robustness, robustness_batch

rtamt = pytest.importorskip("rtamt")

SIGNALS = ("x", "y", "z")
FORMULAS = 1000


def random_term(rng: np.random.Generator, depth: int) -> ast.Expr:
    choice = rng.integers(10) if depth > 0 else rng.integers(2)
    if choice == 0:
        return ast.Name(SIGNALS[rng.integers(len(SIGNALS))])
    if choice == 1:
        return ast.Number(float(np.round(rng.normal(), 2)))
    if choice == 2:
        return ast.Abs(random_term(rng, depth - 1))
    # rtamt's math.sqrt, math.pow and math.exp raise where numpy gives NaN or inf: keep
    # their arguments in the domain and small
    if choice == 6:
        return ast.Sqrt(ast.Abs(random_term(rng, depth - 1)))
    if choice == 7:
        return ast.Exp(random_term(rng, 0))
    if choice == 8:
        if rng.random() < 0.5:
            return ast.Pow(ast.Abs(random_term(rng, depth - 1)), ast.Number(0.5))
        return ast.Pow(random_term(rng, depth - 1), ast.Number(float(rng.integers(0, 4))))
    if choice == 9:
        op = ("min", "max")[rng.integers(2)]
        return ast.Extremum(op, random_term(rng, depth - 1), random_term(rng, depth - 1))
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


BOOLEAN = (ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)
WINDOWED_BINARY = (ast.Until, ast.Since, ast.Unless)


def random_formula(rng: np.random.Generator, depth: int) -> ast.Formula:
    if depth == 0 or rng.random() < 0.15:
        op = ast.COMPARISONS[rng.integers(len(ast.COMPARISONS))]
        return ast.Compare(op, random_term(rng, 2), random_term(rng, 1))
    sub = depth - 1
    kind = rng.choice(["not", "boolean", "unary", "shift", "binary"], p=[0.1, 0.3, 0.25, 0.15, 0.2])
    if kind == "not":
        return ast.Not(random_formula(rng, sub))
    if kind == "boolean":
        node_type = BOOLEAN[rng.integers(len(BOOLEAN))]
        return node_type(random_formula(rng, sub), random_formula(rng, sub))
    if kind == "unary":
        node_type = ast.UNARY_TEMPORAL[rng.integers(len(ast.UNARY_TEMPORAL))]
        return node_type(random_formula(rng, sub), random_interval(rng, 70))
    if kind == "shift":
        return ast.SHIFTS[rng.integers(len(ast.SHIFTS))](random_formula(rng, sub))
    node_type = WINDOWED_BINARY[rng.integers(len(WINDOWED_BINARY))]
    # rtamt's bounded until is O(N W^2): keep its windows moderate
    return node_type(random_formula(rng, sub), random_formula(rng, sub), random_interval(rng, 30))


def for_rtamt(node: ast.Node) -> ast.Node:
    """The same formula in what rtamt can read: min/max of terms through abs, and the
    unbounded unless (which rtamt's parser cannot build) by its definition."""
    children = {
        field.name: for_rtamt(value)
        for field in dataclasses.fields(node)  # type: ignore[arg-type]  # every node is one
        if isinstance(value := getattr(node, field.name), ast.Node)
    }
    node = dataclasses.replace(node, **children)  # type: ignore[type-var]
    match node:
        case ast.Extremum(op, left, right):
            spread = ast.Abs(ast.Arith("-", left, right))
            total = ast.Arith("+", left, right)
            middle = ast.Arith("-" if op == "min" else "+", total, spread)
            return ast.Arith("/", middle, ast.Number(2.0))
        case ast.Unless(left, right, None):
            return ast.Or(ast.Always(left), ast.Until(left, right))
    return node


def equal_infinities(formula: ast.Formula, signals: dict[str, np.ndarray]) -> bool:
    """True if an iff/xor in `formula` meets two equal infinities somewhere: rtamt's
    inf - inf is NaN there (ours is 0), and Python's min/max pass a NaN on unpredictably."""
    return any(
        np.any((a == b) & np.isinf(a))
        for node in ast.walk(formula)
        if isinstance(node, ast.Iff | ast.Xor)
        for a, b in [(robustness(node.left, signals), robustness(node.right, signals))]
    )


def rtamt_robustness(formula: ast.Formula, signals: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in signals:
        spec.declare_var(name, "float")
    spec.spec = str(for_rtamt(formula)).replace("!=", "!==")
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
    compared = 0
    used = set()
    while compared < FORMULAS:
        formula = random_formula(rng, int(rng.integers(1, 5)))
        assert parse(str(formula)) == formula
        signals = random_signals(rng, int(rng.integers(2, 41)))
        if equal_infinities(formula, signals):
            continue
        assert_same(robustness(formula, signals), rtamt_robustness(formula, signals), formula)
        used.update(type(node) for node in ast.walk(formula))
        compared += 1
    new_operators = {ast.Prev, ast.Next, ast.Rise, ast.Fall, ast.Iff, ast.Xor, ast.Unless}
    new_functions = {ast.Sqrt, ast.Exp, ast.Pow, ast.Extremum}
    assert new_operators | new_functions <= used


def test_batch_matches_rtamt_on_traces_of_different_lengths():
    rng = np.random.default_rng(7)
    for _ in range(40):
        formula = random_formula(rng, int(rng.integers(1, 4)))
        traces = [random_signals(rng, int(rng.integers(2, 30))) for _ in range(5)]
        for signals, ours in zip(traces, robustness_batch(formula, traces), strict=True):
            if not equal_infinities(formula, signals):
                assert_same(ours, rtamt_robustness(formula, signals), formula)
