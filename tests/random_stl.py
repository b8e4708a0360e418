"""Random STL formulas of the whole grammar and traces with frequent ties."""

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
    """The whole grammar: boolean (iff, xor too), shifts, temporal operators (future and past,
    until, since, unless), comparisons at the leaves."""
    if depth == 0 or rng.random() < 0.15:
        op = ast.COMPARISONS[rng.integers(len(ast.COMPARISONS))]
        return ast.Compare(op, random_term(rng, 2), random_term(rng, 1))
    kind = rng.integers(14)
    sub = depth - 1
    if kind == 0:
        return ast.Not(random_formula(rng, sub, max_hi))
    if kind in (1, 2, 3, 4, 5):
        node_type = (ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)[kind - 1]
        return node_type(random_formula(rng, sub, max_hi), random_formula(rng, sub, max_hi))
    if kind in (6, 7, 8, 9):
        node_type = ast.UNARY_TEMPORAL[kind - 6]
        return node_type(random_formula(rng, sub, max_hi), random_interval(rng, max_hi))
    if kind == 10:
        return ast.SHIFTS[rng.integers(len(ast.SHIFTS))](random_formula(rng, sub, max_hi))
    binary = (ast.Until, ast.Since, ast.Unless)[kind - 11]
    left, right = random_formula(rng, sub, max_hi), random_formula(rng, sub, max_hi)
    return binary(left, right, random_interval(rng, max_hi))


def random_signals(rng: np.random.Generator, length: int) -> dict[str, np.ndarray]:
    """Values rounded to one decimal, so that ties between samples are common."""
    return {name: np.round(rng.normal(size=length), 1) for name in SIGNALS}
