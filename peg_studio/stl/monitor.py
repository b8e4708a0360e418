"""Live robustness of a growing trace: the studio's spec panel while recording.

`PrefixMonitor.update(step)` returns the robustness at t = 0 of the prefix
recorded so far, i.e. `robustness(formula, prefix)[0]`, in O(1) per step for
formulas that are boolean combinations of propositional formulas and
temporal operators over propositional operands (every task spec, such as
`G(d_obs >= 1) and F[0, T_goal](d_goal < 1)`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import cast

import numpy as np

from peg_studio.errors import SpecError
from peg_studio.stl import ast
from peg_studio.stl.offline import (
    Evaluation,
    Values,
    as_formula,
    check_dt,
    check_params,
    combine,
    evaluate,
    signal_names,
)

INF = math.inf
_BOOLEAN = (ast.Not, ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)


class _Leaf:
    """The value at t = 0 of one top-level subformula, updated one sample at a time."""

    value: float

    def update(self, step: int, sample: Evaluation) -> None:
        raise NotImplementedError


class _AtStart(_Leaf):
    """A propositional formula: its robustness at t = 0 is fixed by the first sample."""

    def __init__(self, node: ast.Formula) -> None:
        self.node = node
        self.value = math.nan

    def update(self, step: int, sample: Evaluation) -> None:
        if step == 0:
            self.value = float(evaluate(self.node, sample))


class _Window(_Leaf):
    """always/eventually over [lo, hi] (hi None: to the end): min/max of the samples in it."""

    lo: int
    hi: int | None

    def __init__(self, node: ast.Always | ast.Eventually, window: tuple[int, int] | None) -> None:
        self.operand = node.operand
        self.take = min if isinstance(node, ast.Always) else max
        self.value = INF if isinstance(node, ast.Always) else -INF
        self.lo, self.hi = window if window is not None else (0, None)

    def update(self, step: int, sample: Evaluation) -> None:
        if step >= self.lo and (self.hi is None or step <= self.hi):
            self.value = self.take(self.value, float(evaluate(self.operand, sample)))


class _Until(_Leaf):
    """left until[lo, hi] right: best witness so far, with left's minimum before it."""

    lo: int
    hi: int | None

    def __init__(self, node: ast.Until, window: tuple[int, int] | None) -> None:
        self.left, self.right = node.left, node.right
        self.lo, self.hi = window if window is not None else (0, None)
        self.left_so_far = INF
        self.value = -INF

    def update(self, step: int, sample: Evaluation) -> None:
        if self.hi is not None and step > self.hi:
            return  # no later sample can be a witness
        if step >= self.lo:
            witness = min(float(evaluate(self.right, sample)), self.left_so_far)
            self.value = max(self.value, witness)
        self.left_so_far = min(self.left_so_far, float(evaluate(self.left, sample)))


class _PastAtStart(_Leaf):
    """A past operator at t = 0 sees only sample 0, and only if its window starts at 0."""

    def __init__(
        self, node: ast.Historically | ast.Once | ast.Since, window: tuple[int, int] | None
    ) -> None:
        self.node = node
        self.value = INF if isinstance(node, ast.Historically) else -INF
        self.sees_first = window is None or window[0] == 0

    def update(self, step: int, sample: Evaluation) -> None:
        if step == 0 and self.sees_first:
            operand = self.node.right if isinstance(self.node, ast.Since) else self.node.operand
            self.value = float(evaluate(operand, sample))


class PrefixMonitor:
    """Robustness at t = 0 of the samples seen so far, one `update` per step.

    >>> monitor = PrefixMonitor("G(x >= 1) and F(y < 1)")
    >>> monitor.update({"x": 3.0, "y": 2.0})
    -1.0
    >>> monitor.update({"x": 2.0, "y": 0.5})
    0.5

    Raises SpecError at construction for formulas with a temporal operator
    inside another one (for those, use `robustness` on the whole prefix).
    """

    def __init__(
        self,
        formula: str | ast.Formula,
        params: Mapping[str, object] | None = None,
        *,
        dt: float | None = None,
    ) -> None:
        self.formula = as_formula(formula)
        self.params = check_params(params)
        self.dt = check_dt(dt)
        self.signals = signal_names(self.formula, self.params)
        self._context = Evaluation({}, self.params, self.dt, (), None)
        self._leaves: dict[int, _Leaf] = {}
        self._collect(self.formula)
        self.steps = 0
        self.value: float | None = None

    def _collect(self, node: ast.Formula) -> None:
        if not ast.is_temporal(node):
            self._leaves[id(node)] = _AtStart(node)
            return
        if isinstance(node, _BOOLEAN):
            for child in _operands(node):
                self._collect(child)
            return
        if isinstance(node, (*ast.SHIFTS, ast.Unless)):
            raise SpecError(
                f"live monitoring is not supported for {node}: prev, next, rise, fall and "
                "unless are scored offline only; score the recorded prefix with robustness()"
            )
        if not isinstance(node, ast.TEMPORAL):
            raise TypeError(f"not an STL formula: {node!r}")
        operands = ast.children(node)
        if any(ast.is_temporal(operand) for operand in operands):
            raise SpecError(
                f"live monitoring is not supported for {node}: a temporal operator inside "
                "another one; score the recorded prefix with robustness() instead"
            )
        window = self._context.window(node.interval)
        if isinstance(node, ast.Always | ast.Eventually):
            leaf: _Leaf = _Window(node, window)
        elif isinstance(node, ast.Until):
            leaf = _Until(node, window)
        else:
            leaf = _PastAtStart(node, window)
        self._leaves[id(node)] = leaf

    def update(self, step_signals: Mapping[str, float]) -> float:
        """Add one sample (signal name -> value); return the prefix's robustness at t = 0."""
        values = {}
        for name in self.signals:
            if name not in step_signals:
                available = ", ".join(sorted(step_signals)) or "none"
                raise SpecError(
                    f"unknown signal {name!r} at step {self.steps}: available signals are "
                    f"{available}"
                )
            value = float(step_signals[name])
            if math.isnan(value):
                raise SpecError(f"signal {name!r} is NaN at step {self.steps}")
            values[name] = value
        self._context.signals = values
        with np.errstate(all="ignore"):  # 0/0 is reported by Evaluation.defined
            for leaf in self._leaves.values():
                leaf.update(self.steps, self._context)
        self.steps += 1
        self.value = float(self._combine(self.formula))
        return self.value

    def _combine(self, node: ast.Formula) -> Values:
        leaf = self._leaves.get(id(node))
        if leaf is not None:
            return leaf.value
        return combine(node, *(self._combine(child) for child in _operands(node)))


def _operands(node: ast.Formula) -> tuple[ast.Formula, ...]:
    """A boolean node's operands, which are formulas (`ast.children` also returns terms)."""
    return cast(tuple[ast.Formula, ...], ast.children(node))
