"""Live robustness of a growing trace: the studio's spec panel while recording.

`PrefixMonitor.update(step)` returns the robustness at t = 0 of the prefix
recorded so far, i.e. `robustness(formula, prefix)[0]`, exactly, at a cost
per step that does not grow with the trace.

Every node has a horizon: how far ahead of t its value at t looks (0 for a
comparison, b + the operand's for `F[a,b]`, unbounded for `G`, `F`, `U`
without a window). Over a prefix of n samples, a node's value at t is final
once t + horizon <= n - 1; only the last `horizon` samples are still open,
their windows cut at the end of the prefix. So each node of finite horizon
keeps its final values, one more per step, and the open tail is evaluated by
the offline kernels over the last horizon samples only, reading earlier
final values where a past operator looks back. An operator without a bound
at the top of the formula (`G(p -> F[0,50] q)`) keeps a running min/max (or
the until's best witness) over its operand's final values and adds the open
tail. Cost per step: O(nodes x horizon), whatever the trace's length.

Not monitored live (a SpecError says so): an unbounded future operator inside
another temporal operator (`G(F p)`), whose value at every sample stays open.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import cast

import numpy as np

from peg_studio.errors import SpecError
from peg_studio.stl import ast, kernels
from peg_studio.stl.offline import (
    Evaluation,
    as_formula,
    check_dt,
    check_params,
    combine,
    evaluate,
    signal_names,
)

INF = math.inf
_BOOLEAN = (ast.Not, ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)
_FUTURE = (ast.Always, ast.Eventually, ast.Until)
_PAST = (ast.Historically, ast.Once, ast.Since)


class _Stream:
    """A growing float64 array: append in amortized O(1), slices without copies."""

    def __init__(self) -> None:
        self._data = np.empty(64)
        self.size = 0

    def append(self, value: float) -> None:
        if self.size == self._data.shape[0]:
            grown = np.empty(2 * self.size)
            grown[: self.size] = self._data
            self._data = grown
        self._data[self.size] = value
        self.size += 1

    def window(self, start: int, stop: int) -> np.ndarray:
        return self._data[max(start, 0) : stop]


def _ufunc(node: ast.Formula) -> np.ufunc:
    return np.minimum if isinstance(node, ast.Always | ast.Historically) else np.maximum


def _neutral(ufunc: np.ufunc) -> float:
    return INF if ufunc is np.minimum else -INF


def _operands(node: ast.Formula) -> tuple[ast.Formula, ...]:
    """A formula node's operands, which are formulas (`ast.children` also returns terms)."""
    return cast(tuple[ast.Formula, ...], ast.children(node))


class PrefixMonitor:
    """Robustness at t = 0 of the samples seen so far, one `update` per step.

    >>> monitor = PrefixMonitor("G(p > 0 -> F[0, 2] q > 0)")
    >>> [monitor.update({"p": p, "q": q}) for p, q in [(1, -1), (0, -2), (0, 3), (1, -1)]]
    [-1.0, -1.0, 3.0, -1.0]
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
        self._windows: dict[int, tuple[int, int] | None] = {}
        self._horizons: dict[int, float] = {}
        self._finite: list[ast.Formula] = []  # children before parents
        self._propositions: set[int] = set()  # nodes of finite horizon without temporal ones
        self._top: list[ast.Formula] = []  # unbounded nodes, children before parents
        self._plan(self.formula, top=True)
        self._names = sorted(self.signals)
        self._finals = {id(node): _Stream() for node in self._finite}
        self._running: dict[int, list[float]] = {id(node): [] for node in self._top}
        self._folded = {id(node): 0 for node in self._top}
        self._open: dict[int, np.ndarray] = {}
        """Per node of finite horizon, its values after the final ones (this step's)."""
        """Per unbounded operator, how many of its operands' final samples it folded in."""
        self.steps = 0
        self.value: float | None = None

    # --- the plan ----------------------------------------------------------------------------

    def _plan(self, node: ast.Formula, *, top: bool) -> float:
        """The horizon of `node` (in samples), recording which nodes keep what state."""
        if id(node) in self._horizons:  # one sub-formula object used twice
            return self._horizons[id(node)]
        if not isinstance(node, (ast.Compare, *_BOOLEAN, *_FUTURE, *_PAST)):
            raise SpecError(
                f"live monitoring is not supported for {node}: {type(node).__name__.lower()} "
                "is scored offline only; score the recorded prefix with robustness()"
            )
        window = self._context.window(getattr(node, "interval", None))
        self._windows[id(node)] = window
        unbounded = isinstance(node, _FUTURE) and window is None
        child_top = top and isinstance(node, _BOOLEAN)
        propositional = not ast.is_temporal(node)  # one leaf: fixed by its own sample
        operands = () if propositional else _operands(node)
        horizons = [self._plan(child, top=child_top) for child in operands]
        horizon = max(horizons, default=0.0)
        if unbounded:
            horizon = INF
        elif isinstance(node, _FUTURE) and window is not None:
            horizon += window[1]
        if math.isinf(horizon) and not top:
            raise SpecError(
                f"live monitoring is not supported for {node}: an operator without a bound "
                "inside another temporal operator; score the recording with robustness() instead"
            )
        self._horizons[id(node)] = horizon
        if propositional:
            self._propositions.add(id(node))
        if math.isinf(horizon):
            if unbounded:
                self._top.append(node)
        else:
            self._finite.append(node)
        return horizon

    # --- one step ----------------------------------------------------------------------------

    def update(self, step_signals: Mapping[str, float]) -> float:
        """Add one sample (signal name -> value); return the prefix's robustness at t = 0."""
        for name in self._names:
            if name not in step_signals:
                available = ", ".join(sorted(step_signals)) or "none"
                raise SpecError(
                    f"unknown signal {name!r} at step {self.steps}: available signals are "
                    f"{available}"
                )
            value = float(step_signals[name])
            if math.isnan(value):
                raise SpecError(f"signal {name!r} is NaN at step {self.steps}")
        self._context.signals = {name: float(step_signals[name]) for name in self._names}
        self.steps += 1
        with np.errstate(all="ignore"):  # 0/0 is reported by Evaluation.defined
            for node in self._finite:  # children first: each node's open values once a step
                if id(node) in self._propositions:  # final at once
                    self._finals[id(node)].append(float(evaluate(node, self._context)))
                    continue
                start = self._final_count(node)
                values = self._evaluate_open(node, start)
                if start <= self.steps - 1 - self._horizons[id(node)]:
                    self._finals[id(node)].append(float(values[0]))  # its window is complete
                    values = values[1:]
                self._open[id(node)] = values
            for node in self._top:
                self._advance_running(node)
            self.value = float(self._live(self.formula))
        return self.value

    def _final_count(self, node: ast.Formula) -> int:
        return self._finals[id(node)].size

    def _advance_running(self, node: ast.Formula) -> None:
        """Fold the operands' newly final samples into an unbounded operator's running state:
        [extremum] for always/eventually, [best witness, min of left so far] for until."""
        state = self._running[id(node)]
        if isinstance(node, ast.Until):
            left, right = node.left, node.right
            if not state:
                state.extend([-INF, INF])
            ready = min(self._final_count(left), self._final_count(right))
            while self._done(node) < ready:
                w = self._done(node)
                right_w = self._finals[id(right)].window(w, w + 1)[0]
                state[0] = max(state[0], min(float(right_w), state[1]))
                state[1] = min(state[1], float(self._finals[id(left)].window(w, w + 1)[0]))
                self._folded[id(node)] = w + 1
            return
        (operand,) = _operands(node)
        ufunc = _ufunc(node)
        if not state:
            state.append(_neutral(ufunc))
        ready = self._final_count(operand)
        done = self._done(node)
        if ready > done:
            take = min if ufunc is np.minimum else max  # on Python floats: one a step
            for value in self._finals[id(operand)].window(done, ready).tolist():
                state[0] = take(state[0], value)
            self._folded[id(node)] = ready

    def _done(self, node: ast.Formula) -> int:
        return self._folded[id(node)]

    def _live(self, node: ast.Formula) -> float:
        """The value at t = 0 over the prefix so far."""
        if id(node) in self._finals:
            if self._final_count(node):
                return float(self._finals[id(node)].window(0, 1)[0])
            return float(self._tail(node, 0)[0])
        if isinstance(node, _BOOLEAN):
            return float(combine(node, *(self._live(child) for child in _operands(node))))
        start = self._done(node)
        state = self._running[id(node)]
        if isinstance(node, ast.Until):
            p, q = self._tail(node.left, start), self._tail(node.right, start)
            if not q.size:
                return state[0]
            before = np.minimum(state[1], np.concatenate(([INF], np.minimum.accumulate(p)[:-1])))
            return max(state[0], float(np.max(np.minimum(q, before))))
        (operand,) = _operands(node)
        ufunc = _ufunc(node)
        tail = self._tail(operand, start)
        return float(ufunc(state[0], ufunc.reduce(tail))) if tail.size else state[0]

    # --- open values -------------------------------------------------------------------------

    def _tail(self, node: ast.Formula, start: int) -> np.ndarray:
        """The values of a node of finite horizon at samples start .. steps-1 over the prefix
        so far, `start` at most its count of final values: those, then its open values."""
        final = self._final_count(node)
        if id(node) in self._propositions:
            return self._finals[id(node)].window(start, final)
        if final == start:
            return self._open[id(node)]
        return np.concatenate((self._finals[id(node)].window(start, final), self._open[id(node)]))

    def _evaluate_open(self, node: ast.Formula, start: int) -> np.ndarray:
        """The values of a node of finite horizon at samples start .. steps-1, from its
        operands' (`start` at most its count of final values, so that what a past operator
        reads before `start` is final)."""
        n = self.steps
        if start >= n:
            return np.empty(0)
        window = self._windows[id(node)]
        match node:
            case ast.Not() | ast.And() | ast.Or() | ast.Implies() | ast.Iff() | ast.Xor():
                operands = [self._tail(child, start) for child in _operands(node)]
                return np.asarray(combine(node, *operands))
            case ast.Always(operand) | ast.Eventually(operand):
                assert window is not None  # an unbounded one is not of finite horizon
                values = self._tail(operand, start)[None, :]
                return np.asarray(kernels.bounded_extremum(values, *window, _ufunc(node))[0])
            case ast.Until(left, right):
                assert window is not None
                p, q = self._tail(left, start)[None, :], self._tail(right, start)[None, :]
                return np.asarray(kernels.bounded_until(p, q, *window)[0])
            case ast.Historically(operand) | ast.Once(operand):
                ufunc = _ufunc(node)
                if window is None:
                    carried = self._finals[id(node)].window(start - 1, start)
                    values = np.concatenate((carried, self._tail(operand, start)))
                    return ufunc.accumulate(values)[carried.size :]
                back = start - window[1]
                values = self._with_past(operand, back, start)
                result = kernels.bounded_extremum(values[None, ::-1], *window, ufunc)[0, ::-1]
                return result[start - max(back, 0) :]
            case ast.Since(left, right):
                if window is None:
                    p, q = self._tail(left, start), self._tail(right, start)
                    own = kernels.unbounded_until(p[None, ::-1], q[None, ::-1])[0, ::-1]
                    if start == 0:
                        return own
                    carried = self._finals[id(node)].window(start - 1, start)[0]
                    return np.asarray(
                        np.maximum(own, np.minimum(carried, np.minimum.accumulate(p)))
                    )
                back = start - window[1]
                p, q = self._with_past(left, back, start), self._with_past(right, back, start)
                result = kernels.bounded_until(p[None, ::-1], q[None, ::-1], *window)[0, ::-1]
                return result[start - max(back, 0) :]
        raise TypeError(f"not an STL formula: {node!r}")

    def _with_past(self, node: ast.Formula, back: int, start: int) -> np.ndarray:
        """Final values of `node` on back .. start-1 (clipped at 0), then its open tail."""
        return np.concatenate((self._finals[id(node)].window(back, start), self._tail(node, start)))
