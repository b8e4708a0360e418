"""Live robustness of a growing trace: the studio's spec panel while recording.

`PrefixMonitor.update(step)` returns the robustness at t = 0 of the prefix
recorded so far, i.e. `robustness(formula, prefix)[0]`, exactly, at a cost
per step that does not grow with the trace.

Three kinds of sub-formula, chosen when the monitor is built:

* At the top of the formula (under boolean operators only), an operator over
  operands without temporal operators needs only its value at t = 0: a
  running min/max (or an until's best witness) of the operands' newest
  sample, a few Python float operations a step.
* Every other node has a horizon: how far ahead of t its value at t looks (0
  for a comparison or `prev`, 1 more for `next`, b more for `F[a,b]`).
  Over a prefix of n samples, a node's value at t is final once t + horizon
  <= n - 1; only the last `horizon` samples are still open, their windows
  cut at the end of the prefix. So each such node keeps its final values,
  one more per step, and the open tail is evaluated by the offline kernels
  over the last horizon samples only. An operator without a bound at the top
  (`G(p -> F[0,50] q)`) keeps a running min/max (or the until's best witness)
  over its operand's final values and adds the open tail.
* `G` or `F` at the top over an operand with one unbounded `G`, `F`, until or
  unless inside, reached through not/and/or/implies (`G(p -> F q)`, `G(F p)`,
  `F[0,9](G p)`, `G(p -> q U r)`): over the prefix, the inner operator's value
  at t is a clamp of its value at t + 1 (a min/max with its operands' values
  at t), and the outer operator's operand at t a clamp of the inner value; clamps are
  closed under min, max and composition, so the outer fold over all final
  samples is one clamp of the inner value at the first open sample: a few
  float operations a step, then the open samples. `G(a and b)` is monitored as
  `G a and G b`, `F(a or b)` as `F a or F b`, each with one such inner operator.

Cost per step: O(nodes x horizon), whatever the trace's length. Every other
formula (unbounded future operators under other temporal operators in any
other way: `once(F p)`, `G(F(G p))`, `G(F p or F q)`, `(G p) U q`), whose
values at every sample stay open in ways one clamp of one value cannot hold,
goes to the corner monitor (`corners.py`): every open value a lattice
expression in one variable per unbounded operator, exact on every prefix too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from typing import cast

import numpy as np

from peg_studio.errors import SpecError
from peg_studio.stl import ast, kernels
from peg_studio.stl.corners import CornerMonitor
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
_LATTICE = (ast.Not, ast.And, ast.Or, ast.Implies)
_FUTURE = (ast.Always, ast.Eventually, ast.Until, ast.Unless)
_PAST = (ast.Historically, ast.Once, ast.Since)
_EXTREMA = (ast.Always, ast.Eventually, ast.Historically, ast.Once)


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

    def at(self, index: int) -> float:
        return float(self._data[index])


def _ufunc(node: ast.Formula) -> np.ufunc:
    return np.minimum if isinstance(node, ast.Always | ast.Historically) else np.maximum


def _neutral(ufunc: np.ufunc) -> float:
    return INF if ufunc is np.minimum else -INF


def _operands(node: ast.Formula) -> tuple[ast.Formula, ...]:
    """A formula node's operands, which are formulas (`ast.children` also returns terms)."""
    return cast(tuple[ast.Formula, ...], ast.children(node))


def _unbounded_future(node: ast.Formula) -> bool:
    """True if `node` holds a future operator without a bound (its values never settle)."""
    return any(isinstance(sub, _FUTURE) and sub.interval is None for sub in ast.walk(node))


class _BeyondFastPaths(Exception):
    """The formula needs the corner monitor (`corners.py`): open values under open values."""


# --- operators at the top over propositional operands: their value at t = 0 only -------------


class _Leaf:
    """The value at t = 0 of one top-level sub-formula, updated one sample at a time."""

    value: float

    def update(self, step: int, sample: Evaluation) -> None:
        raise NotImplementedError


def _now(node: ast.Formula, sample: Evaluation) -> float:
    return float(evaluate(node, sample))


class _AtStart(_Leaf):
    """A formula without temporal operators, or a shift that reads sample 0 or 1 only:
    `prev p` is +inf at t = 0, `next p` is p at sample 1 (+inf before it arrives),
    `rise p` is p at sample 0 and `fall p` is -p there."""

    def __init__(self, node: ast.Formula) -> None:
        self.node, self.sample, self.sign = node, 0, 1.0
        match node:
            case ast.Prev():
                self.sample = -1
            case ast.Next(operand):
                self.node, self.sample = operand, 1
            case ast.Rise(operand):
                self.node = operand
            case ast.Fall(operand):
                self.node, self.sign = operand, -1.0
        self.value = INF if isinstance(node, ast.Prev | ast.Next) else math.nan

    def update(self, step: int, sample: Evaluation) -> None:
        if step == self.sample:
            self.value = self.sign * _now(self.node, sample)


class _Window(_Leaf):
    """always/eventually over [lo, hi] (hi None: to the end): min/max of the samples in it."""

    def __init__(self, operand: ast.Formula, always: bool, window: tuple[int, int] | None) -> None:
        self.operand = operand
        self.take = min if always else max
        self.value = INF if always else -INF
        self.lo = window[0] if window is not None else 0
        self.hi: int | None = window[1] if window is not None else None

    def update(self, step: int, sample: Evaluation) -> None:
        if step >= self.lo and (self.hi is None or step <= self.hi):
            self.value = self.take(self.value, _now(self.operand, sample))


class _Until(_Leaf):
    """left until[lo, hi] right: best witness so far, with left's minimum before it; with
    `weak` (unless), or left held on all of [0, hi]."""

    def __init__(
        self, left: ast.Formula, right: ast.Formula, window: tuple[int, int] | None, weak: bool
    ) -> None:
        self.left, self.right = left, right
        self.lo = window[0] if window is not None else 0
        self.hi: int | None = window[1] if window is not None else None
        self.left_so_far = INF  # over [0, step - 1], then over [0, hi]
        self.witness = -INF
        self.weak = weak
        self.value = INF if weak else -INF

    def update(self, step: int, sample: Evaluation) -> None:
        if self.hi is not None and step > self.hi:
            return  # no later sample can be a witness, nor breaks `always[0, hi] left`
        if step >= self.lo:
            witness = min(_now(self.right, sample), self.left_so_far)
            self.witness = max(self.witness, witness)
        self.left_so_far = min(self.left_so_far, _now(self.left, sample))
        self.value = max(self.witness, self.left_so_far) if self.weak else self.witness


class _PastAtStart(_Leaf):
    """A past operator at t = 0 sees only sample 0, and only if its window starts at 0."""

    def __init__(
        self, node: ast.Historically | ast.Once | ast.Since, window: tuple[int, int] | None
    ) -> None:
        self.operand = node.right if isinstance(node, ast.Since) else node.operand
        self.value = INF if isinstance(node, ast.Historically) else -INF
        self.sees_first = window is None or window[0] == 0

    def update(self, step: int, sample: Evaluation) -> None:
        if step == 0 and self.sees_first:
            self.value = _now(self.operand, sample)


def _leaf(node: ast.Formula, window: tuple[int, int] | None) -> _Leaf | None:
    """The fast monitor of a top-level node whose operands have no temporal operator."""
    if not ast.is_temporal(node):
        return _AtStart(node)
    if any(ast.is_temporal(operand) for operand in ast.children(node)):
        return None
    match node:
        case ast.Prev() | ast.Next() | ast.Rise() | ast.Fall():
            return _AtStart(node)
        case ast.Always(operand) | ast.Eventually(operand):
            return _Window(operand, isinstance(node, ast.Always), window)
        case ast.Until(left, right) | ast.Unless(left, right):
            return _Until(left, right, window, isinstance(node, ast.Unless))
        case ast.Historically() | ast.Once() | ast.Since():
            return _PastAtStart(node, window)
    return None


# --- G/F at the top over one unbounded operator: a fold of clamps --------------------------

_Take = Callable[[float, float], float]
_UNBOUNDED_INNER = (ast.Always, ast.Eventually, ast.Until, ast.Unless)


def _clamp(value: float, lo: float, hi: float) -> float:
    return min(max(value, lo), hi)


class _Nested:
    """`outer[a,b] X` (G or F, window optional) with X a not/and/or/implies tree over one
    unbounded G, F, until or unless (`inner`) and operands of finite horizon.

    Over a prefix, the inner value at t is y_t = C_t(y_{t+1}) with y at the prefix's end
    its neutral value, and each step C_t a clamp: max(x_t, .) for F, min(x_t, .) for G,
    max(q_t, min(p_t, .)) for until and unless (which starts from +inf: left held to the
    end). At an old sample t (every finite operand final there) X is a clamp of s * y_t too
    (a min/max with the other operands' final values, s the sign of the path). Clamps are
    closed under min, max and composition, so the outer fold over the old samples, as a
    function of s * y at the first sample not yet folded, is one clamp: each new sample
    folds its own clamp in and composes with its C. The open samples after it are
    evaluated directly.
    """

    def __init__(
        self,
        monitor: PrefixMonitor,
        outer_always: bool,
        window: tuple[int, int] | None,
        path: list[tuple[ast.Formula, int]],
        inner: ast.Always | ast.Eventually | ast.Until | ast.Unless,
    ) -> None:
        self.monitor = monitor
        self.outer_always = outer_always
        self.fold: _Take = min if self.outer_always else max
        self.outer_neutral = INF if self.outer_always else -INF
        self.lo = window[0] if window is not None else 0
        self.hi: int | None = window[1] if window is not None else None
        self.path = path
        self.inner = inner
        self.inner_start = INF if isinstance(inner, ast.Always | ast.Unless) else -INF
        self.sign = 1.0
        for node, index in path:
            if isinstance(node, ast.Not) or (isinstance(node, ast.Implies) and index == 0):
                self.sign = -self.sign
        self.others = [
            operand
            for node, index in path
            for position, operand in enumerate(_operands(node))
            if position != index
        ]
        self.inputs = list(_operands(inner))
        self.low = self.high = self.outer_neutral  # the fold so far: clamp(s * y, low, high)
        self.pushed = 0

    def _clamp_at(self, t: int) -> tuple[float, float]:
        """(lo, hi) with X at old sample t = clamp(s * y_t, lo, hi)."""
        if t < self.lo or (self.hi is not None and t > self.hi):
            return self.outer_neutral, self.outer_neutral
        finals = self.monitor.finals
        lo, hi = -INF, INF
        for node, index in reversed(self.path):
            if isinstance(node, ast.Not):
                lo, hi = -hi, -lo
                continue
            c = finals[id(_operands(node)[1 - index])].at(t)
            if isinstance(node, ast.And):
                lo, hi = min(lo, c), min(hi, c)
            elif isinstance(node, ast.Or):
                lo, hi = max(lo, c), max(hi, c)
            elif index == 1:  # implies, consequent on the path: max(-c, .)
                lo, hi = max(lo, -c), max(hi, -c)
            else:  # implies, premise on the path: max(-., c)
                lo, hi = max(-hi, c), max(-lo, c)
        return lo, hi

    def _step_at(self, t: int) -> tuple[float, float]:
        """(a, b) with y_t = clamp(y_{t+1}, a, b)."""
        finals = self.monitor.finals
        if isinstance(self.inner, ast.Eventually):
            return finals[id(self.inputs[0])].at(t), INF
        if isinstance(self.inner, ast.Always):
            return -INF, finals[id(self.inputs[0])].at(t)
        p, q = (finals[id(operand)].at(t) for operand in self.inputs)
        return q, max(p, q)

    def advance(self) -> None:
        """Fold in the samples that became old this step."""
        finals = self.monitor.finals
        ready = min(finals[id(operand)].size for operand in (*self.inputs, *self.others))
        fold = self.fold
        while self.pushed < ready:
            t = self.pushed
            lo, hi = self._clamp_at(t)
            low, high = fold(self.low, lo), fold(self.high, hi)
            a, b = self._step_at(t)
            if self.sign < 0:  # s * clamp(s * w, a, b) = clamp(w, -b, -a)
                a, b = -b, -a
            self.low, self.high = _clamp(a, low, high), _clamp(b, low, high)
            self.pushed += 1

    def value(self) -> float:
        monitor = self.monitor
        start = self.pushed
        inputs = [monitor.tail(operand, start)[None, :] for operand in self.inputs]
        if not inputs[0].size:
            return _clamp(self.sign * self.inner_start, self.low, self.high)
        # the inner operator over the open samples, from its neutral value at the end
        match self.inner:
            case ast.Always() | ast.Eventually():
                inner = kernels.suffix_extremum(inputs[0], _ufunc(self.inner))[0]
            case ast.Until():
                inner = kernels.unbounded_until(*inputs)[0]
            case ast.Unless():
                inner = kernels.bounded_until(inputs[0], inputs[1], 0, inputs[0].size, weak=True)[0]
        result = _clamp(self.sign * float(inner[0]), self.low, self.high)
        values: np.ndarray = inner
        for node, index in reversed(self.path):
            operands = [
                values if position == index else monitor.tail(operand, start)
                for position, operand in enumerate(_operands(node))
            ]
            values = np.asarray(combine(node, *operands))
        first = max(start, self.lo) - start
        last = values.size if self.hi is None else min(values.size, self.hi - start + 1)
        if first < last:
            taken = values[first:last]
            extremum = np.min(taken) if self.outer_always else np.max(taken)
            result = self.fold(result, float(extremum))
        return result


# --- the monitor ------------------------------------------------------------------------------


class PrefixMonitor:
    """Robustness at t = 0 of the samples seen so far, one `update` per step.

    >>> monitor = PrefixMonitor("G(p > 0 -> F[0, 2] q > 0)")
    >>> [monitor.update({"p": p, "q": q}) for p, q in [(1, -1), (0, -2), (0, 3), (1, -1)]]
    [-1.0, -1.0, 3.0, -1.0]
    >>> monitor = PrefixMonitor("G(p > 0 -> F q > 0)")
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
        self._top: list[ast.Formula] = []  # unbounded nodes over finite ones
        self._leaves: dict[int, _Leaf] = {}  # top-level nodes over propositional operands
        self._nested: dict[int, list[_Nested]] = {}
        """Per G/F at the top over unbounded operators, one fold per piece of its operand."""
        self._corners: CornerMonitor | None = None
        try:
            self._plan(self.formula, top=True)
        except _BeyondFastPaths:
            self._corners = CornerMonitor(self.formula, self._context)
        self._names = sorted(self.signals)
        self.finals = {id(node): _Stream() for node in self._finite}
        self._running: dict[int, list[float]] = {id(node): [] for node in self._top}
        """Per unbounded operator, [extremum] or the until's [best witness, min of left]."""
        self._folded = {id(node): 0 for node in self._top}
        """Per unbounded operator, how many of its operands' final samples it folded in."""
        self._open: dict[int, np.ndarray] = {}
        """Per node of finite horizon, its values after the final ones (this step's)."""
        self.steps = 0
        self.value: float | None = None

    # --- the plan ----------------------------------------------------------------------------

    def _plan(self, node: ast.Formula, *, top: bool) -> float:
        """The horizon of `node` (in samples), recording which nodes keep what state."""
        if not isinstance(node, (ast.Compare, *_BOOLEAN, *_FUTURE, *_PAST, *ast.SHIFTS)):
            raise TypeError(f"not an STL formula: {node!r}")
        window = self._context.window(getattr(node, "interval", None))
        if top and isinstance(node, _BOOLEAN) and ast.is_temporal(node):
            # combined at t = 0 only; a node used again below is planned again there
            return max(self._plan(child, top=True) for child in _operands(node))
        if top and id(node) not in self._horizons:
            leaf = _leaf(node, window)
            if leaf is not None:
                self._leaves[id(node)] = leaf
                return 0.0
        if id(node) in self._horizons:  # one sub-formula object used twice
            return self._horizons[id(node)]
        self._windows[id(node)] = window
        propositional = not ast.is_temporal(node)  # one leaf: fixed by its own sample
        operands = () if propositional else _operands(node)
        unbounded = isinstance(node, _FUTURE) and window is None
        if (
            top
            and isinstance(node, ast.Always | ast.Eventually)
            and _unbounded_future(node.operand)
        ):
            self._plan_nested(node, window)
            self._horizons[id(node)] = INF
            return INF
        horizons = [self._plan(child, top=False) for child in operands]
        horizon = max(horizons, default=0.0)
        if math.isinf(horizon) or (unbounded and not top):
            raise _BeyondFastPaths
        if unbounded:
            horizon = INF
        elif isinstance(node, _FUTURE) and window is not None:
            horizon += window[1]
        elif isinstance(node, ast.Next):
            horizon += 1
        self._horizons[id(node)] = horizon
        if propositional:
            self._propositions.add(id(node))
        if unbounded:
            self._top.append(node)
        else:
            self._finite.append(node)
        return horizon

    def _plan_nested(
        self, outer: ast.Always | ast.Eventually, window: tuple[int, int] | None
    ) -> None:
        """G over `a and b`, F over `a or b`, is the min (max) of the operator over each: one
        fold per term with an unbounded operator, each with the terms without one."""
        always = isinstance(outer, ast.Always)
        split = ast.And if always else ast.Or
        terms, stack = [], [outer.operand]
        while stack:  # the operand's conjuncts (G) or disjuncts (F)
            term = stack.pop()
            if isinstance(term, split):
                stack.extend(reversed(_operands(term)))
            else:
                terms.append(term)
        opened = [term for term in terms if _unbounded_future(term)]
        settled = [term for term in terms if not _unbounded_future(term)]
        pieces = [outer.operand]
        if len(opened) > 1:
            rest = functools.reduce(split, settled) if settled else None
            pieces = [term if rest is None else split(term, rest) for term in opened]
        self._nested[id(outer)] = [
            self._plan_piece(outer, always, window, piece) for piece in pieces
        ]

    def _plan_piece(
        self,
        outer: ast.Formula,
        always: bool,
        window: tuple[int, int] | None,
        piece: ast.Formula,
    ) -> _Nested:
        path: list[tuple[ast.Formula, int]] = []
        current = piece
        while not (isinstance(current, _UNBOUNDED_INNER) and current.interval is None):
            if not isinstance(current, _LATTICE):
                raise _BeyondFastPaths
            operands = _operands(current)
            open_positions = [i for i, child in enumerate(operands) if _unbounded_future(child)]
            if len(open_positions) > 1:
                raise _BeyondFastPaths
            (position,) = open_positions
            for index, child in enumerate(operands):
                if index != position:
                    self._plan(child, top=False)
            path.append((current, position))
            current = operands[position]
        for operand in _operands(current):
            if _unbounded_future(operand):
                raise _BeyondFastPaths
            self._plan(operand, top=False)
        return _Nested(self, always, window, path, current)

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
        step = self.steps
        self.steps += 1
        with np.errstate(all="ignore"):
            if self._corners is not None:
                self.value = self._corners.update()
                return self.value  # 0/0 is reported by Evaluation.defined
            for leaf in self._leaves.values():
                leaf.update(step, self._context)
            for node in self._finite:  # children first: each node's open values once a step
                if id(node) in self._propositions:  # final at once
                    self.finals[id(node)].append(float(evaluate(node, self._context)))
                    continue
                start = self._final_count(node)
                values = self._evaluate_open(node, start)
                if start <= self.steps - 1 - self._horizons[id(node)]:
                    self.finals[id(node)].append(float(values[0]))  # its window is complete
                    values = values[1:]
                self._open[id(node)] = values
            for node in self._top:
                self._advance_running(node)
            for handlers in self._nested.values():
                for nested in handlers:
                    nested.advance()
            self.value = float(self._live(self.formula))
        return self.value

    def _final_count(self, node: ast.Formula) -> int:
        return self.finals[id(node)].size

    def _advance_running(self, node: ast.Formula) -> None:
        """Fold the operands' newly final samples into an unbounded operator's running state:
        [extremum] for always/eventually, [best witness, min of left so far] for until and
        unless."""
        state = self._running[id(node)]
        if isinstance(node, ast.Until | ast.Unless):
            left, right = node.left, node.right
            if not state:
                state.extend([-INF, INF])
            ready = min(self._final_count(left), self._final_count(right))
            done = self._folded[id(node)]
            if ready > done:
                lefts = self.finals[id(left)].window(done, ready).tolist()
                rights = self.finals[id(right)].window(done, ready).tolist()
                for p, q in zip(lefts, rights, strict=True):
                    state[0] = max(state[0], min(q, state[1]))
                    state[1] = min(state[1], p)
                self._folded[id(node)] = ready
            return
        (operand,) = _operands(node)
        ufunc = _ufunc(node)
        if not state:
            state.append(_neutral(ufunc))
        ready = self._final_count(operand)
        done = self._folded[id(node)]
        if ready > done:
            take = min if ufunc is np.minimum else max  # on Python floats: one a step
            for value in self.finals[id(operand)].window(done, ready).tolist():
                state[0] = take(state[0], value)
            self._folded[id(node)] = ready

    def _live(self, node: ast.Formula) -> float:
        """The value at t = 0 over the prefix so far."""
        leaf = self._leaves.get(id(node))
        if leaf is not None:
            return leaf.value
        handlers = self._nested.get(id(node))
        if handlers is not None:
            take = min if isinstance(node, ast.Always) else max
            return take(nested.value() for nested in handlers)
        if id(node) in self.finals:
            if self._final_count(node):
                return self.finals[id(node)].at(0)
            return float(self.tail(node, 0)[0])
        if isinstance(node, _BOOLEAN):
            return float(combine(node, *(self._live(child) for child in _operands(node))))
        start = self._folded[id(node)]
        state = self._running[id(node)]
        if isinstance(node, ast.Until | ast.Unless):
            p, q = self.tail(node.left, start), self.tail(node.right, start)
            witness, left_min = state[0], state[1]
            if q.size:
                before = np.minimum(
                    left_min, np.concatenate(([INF], np.minimum.accumulate(p)[:-1]))
                )
                witness = max(witness, float(np.max(np.minimum(q, before))))
                left_min = min(left_min, float(np.min(p)))
            return max(witness, left_min) if isinstance(node, ast.Unless) else witness
        (operand,) = _operands(node)
        ufunc = _ufunc(node)
        tail = self.tail(operand, start)
        return float(ufunc(state[0], ufunc.reduce(tail))) if tail.size else state[0]

    # --- open values -------------------------------------------------------------------------

    def tail(self, node: ast.Formula, start: int) -> np.ndarray:
        """The values of a node of finite horizon at samples start .. steps-1 over the prefix
        so far, `start` at most its count of final values: those, then its open values."""
        final = self._final_count(node)
        if id(node) in self._propositions:
            return self.finals[id(node)].window(start, final)
        if final == start:
            return self._open[id(node)]
        return np.concatenate((self.finals[id(node)].window(start, final), self._open[id(node)]))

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
                operands = [self.tail(child, start) for child in _operands(node)]
                return np.asarray(combine(node, *operands))
            case ast.Next(operand):
                return np.asarray(kernels.shift(self.tail(operand, start)[None, :], 1, INF)[0])
            case ast.Prev(operand) | ast.Rise(operand) | ast.Fall(operand):
                # one final sample before `start` (none at 0), shifted in, then dropped
                values = self._with_past(operand, start - 1, start)
                if isinstance(node, ast.Prev):
                    shifted = kernels.shift(values[None, :], -1, INF)[0]
                else:
                    now = values if isinstance(node, ast.Rise) else -values
                    shifted = np.minimum(-kernels.shift(now[None, :], -1, -INF)[0], now)
                return np.asarray(shifted[1:] if start else shifted)
            case ast.Unless(left, right):
                assert window is not None  # an unbounded one is not of finite horizon
                p, q = self.tail(left, start)[None, :], self.tail(right, start)[None, :]
                return np.asarray(kernels.bounded_until(p, q, *window, weak=True)[0])
            case ast.Always(operand) | ast.Eventually(operand):
                assert window is not None
                values = self.tail(operand, start)[None, :]
                return np.asarray(kernels.bounded_extremum(values, *window, _ufunc(node))[0])
            case ast.Until(left, right):
                assert window is not None
                p, q = self.tail(left, start)[None, :], self.tail(right, start)[None, :]
                return np.asarray(kernels.bounded_until(p, q, *window)[0])
            case ast.Historically(operand) | ast.Once(operand):
                ufunc = _ufunc(node)
                if window is None:
                    carried = self.finals[id(node)].window(start - 1, start)
                    values = np.concatenate((carried, self.tail(operand, start)))
                    return ufunc.accumulate(values)[carried.size :]
                back = start - window[1]
                values = self._with_past(operand, back, start)
                result = kernels.bounded_extremum(values[None, ::-1], *window, ufunc)[0, ::-1]
                return result[start - max(back, 0) :]
            case ast.Since(left, right):
                if window is None:
                    p, q = self.tail(left, start), self.tail(right, start)
                    own = kernels.unbounded_until(p[None, ::-1], q[None, ::-1])[0, ::-1]
                    if start == 0:
                        return own
                    before = self.finals[id(node)].at(start - 1)
                    return np.asarray(np.maximum(own, np.minimum(before, np.minimum.accumulate(p))))
                back = start - window[1]
                p, q = self._with_past(left, back, start), self._with_past(right, back, start)
                result = kernels.bounded_until(p[None, ::-1], q[None, ::-1], *window)[0, ::-1]
                return result[start - max(back, 0) :]
        raise TypeError(f"not an STL formula: {node!r}")

    def _with_past(self, node: ast.Formula, back: int, start: int) -> np.ndarray:
        """Final values of `node` on back .. start-1 (clipped at 0), then its open tail."""
        return np.concatenate((self.finals[id(node)].window(back, start), self.tail(node, start)))
