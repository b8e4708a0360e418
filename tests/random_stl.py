"""Random STL formulas and traces over the operators that explanations and live monitors know."""

from __future__ import annotations

import numpy as np

from peg_studio.stl import ast

SIGNALS = ("x", "y", "z")


def random_term(rng: np.random.Generator, depth: int) -> ast.Expr:
    choice = rng.integers(5) if depth > 0 else rng.integers(2)
    if choice == 0:
        return ast.Name(SIGNALS[rng.integers(len(SIGNALS))])
    if choice == 1:
        return ast.Number(float(np.round(rng.normal(), 1)))
    if choice == 2:
        return ast.Abs(random_term(rng, depth - 1))
    return ast.Arith("+-*"[rng.integers(3)], random_term(rng, depth - 1), random_term(rng, 0))


def random_interval(rng: np.random.Generator, max_hi: int) -> ast.Interval | None:
    if rng.random() < 0.25:
        return None
    lo = int(rng.integers(0, max_hi + 1))
    hi = lo + int(rng.integers(0, max_hi - lo + 1))
    return ast.Interval(ast.Bound(lo), ast.Bound(hi))


def random_formula(rng: np.random.Generator, depth: int, max_hi: int = 12) -> ast.Formula:
    """Nested boolean and temporal operators (future and past), comparisons at the leaves."""
    if depth == 0 or rng.random() < 0.15:
        op = ast.COMPARISONS[rng.integers(len(ast.COMPARISONS))]
        return ast.Compare(op, random_term(rng, 2), random_term(rng, 1))
    kind = rng.integers(10)
    sub = depth - 1
    if kind == 0:
        return ast.Not(random_formula(rng, sub, max_hi))
    if kind in (1, 2, 3):
        node_type = (ast.And, ast.Or, ast.Implies)[kind - 1]
        return node_type(random_formula(rng, sub, max_hi), random_formula(rng, sub, max_hi))
    if kind in (4, 5, 6, 7):
        node_type = ast.UNARY_TEMPORAL[kind - 4]
        return node_type(random_formula(rng, sub, max_hi), random_interval(rng, max_hi))
    binary = ast.Until if kind == 8 else ast.Since
    left, right = random_formula(rng, sub, max_hi), random_formula(rng, sub, max_hi)
    return binary(left, right, random_interval(rng, max_hi))


def random_signals(rng: np.random.Generator, length: int) -> dict[str, np.ndarray]:
    """Values rounded to one decimal, so that ties between samples are common."""
    return {name: np.round(rng.normal(size=length), 1) for name in SIGNALS}
