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
* `G` or `F` at the top over an operand with one unbounded `G`/`F` inside,
  reached through not/and/or/implies (`G(p -> F q)`, `G(F p)`, `F[0,9](G p)`):
  the inner operator's value at t over the prefix is the suffix min/max of
  its operand, a step function kept as a monotone stack of segments; at each
  sample the operand of the outer operator is a clamp of that value (a
  min/max with the other operands' final values, up to sign), and clamps are
  closed under min, max and composition. So each segment keeps the clamp
  its samples fold to, and the stack the fold of its segments: one push (and
  the pops it causes, amortized O(1)) a step.

Cost per step: O(nodes x horizon), whatever the trace's length. Refused with
a SpecError naming the operator: other unbounded future operators inside a
temporal operator (`F[0,5](x U y)`, `G(F p and F q)`, `G(iff(F p, q))`,
`once(F p)`), whose value at every sample stays open in ways one clamp
cannot hold.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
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


def _refuse(node: ast.Node, why: str) -> SpecError:
    return SpecError(
        f"live monitoring is not supported for {node}: {why}; score the recording with "
        "robustness() instead"
    )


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
        self.lo, self.hi = window if window is not None else (0, None)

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
        self.lo, self.hi = window if window is not None else (0, None)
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


# --- G/F at the top over one unbounded G/F: a stack of clamps --------------------------------

_Take = Callable[[float, float], float]


class _Nested:
    """`outer[a,b] X` (G or F, window optional) with X a not/and/or/implies tree over one
    unbounded G/F (`inner`) and operands of finite horizon.

    At an old sample t (every finite operand final there) X is clamp(s * v, lo_t, hi_t) of
    the inner value v, with a sign s fixed by the path; v is agg(S_t, T), S_t the suffix
    extremum of the inner operand's pushed samples (a segment of the stack) and T that of
    the samples after them (the open tail, recomputed each step). The outer fold over a
    segment is one clamp of s * T, and so is the fold of all segments up to one: each stack
    entry keeps its own and the running one.
    """

    def __init__(
        self,
        monitor: PrefixMonitor,
        outer: ast.Always | ast.Eventually,
        window: tuple[int, int] | None,
        path: list[tuple[ast.Formula, int]],
        inner: ast.Always | ast.Eventually,
    ) -> None:
        self.monitor = monitor
        self.outer_always = isinstance(outer, ast.Always)
        self.fold: _Take = min if self.outer_always else max
        self.outer_neutral = INF if self.outer_always else -INF
        self.lo, self.hi = window if window is not None else (0, None)
        self.path = path
        self.inner = inner
        self.inner_max = isinstance(inner, ast.Eventually)
        self.sign = 1.0
        for node, index in path:
            if isinstance(node, ast.Not) or (isinstance(node, ast.Implies) and index == 0):
                self.sign = -self.sign
        # w = s * agg(S, T) = clamp(s T, s S, inf) when it is a max, clamp(s T, -inf, s S) else
        self.w_is_max = self.inner_max == (self.sign > 0)
        self.others = [
            operand
            for node, index in path
            for position, operand in enumerate(_operands(node))
            if position != index
        ]
        self.stack: list[list[float]] = []  # [S, lo, hi, running low, running high]
        self.pushed = 0

    def _counted(self, t: int) -> bool:
        return t >= self.lo and (self.hi is None or t <= self.hi)

    def _clamp_at(self, t: int) -> tuple[float, float]:
        """(lo, hi) with X at old sample t = clamp(s * v, lo, hi)."""
        if not self._counted(t):
            return self.outer_neutral, self.outer_neutral
        finals = self.monitor.finals
        lo, hi = -INF, INF
        for node, index in reversed(self.path):
            if isinstance(node, ast.Not):
                lo, hi = -hi, -lo
                continue
            other = _operands(node)[1 - index]
            c = finals[id(other)].at(t)
            if isinstance(node, ast.And):
                lo, hi = min(lo, c), min(hi, c)
            elif isinstance(node, ast.Or):
                lo, hi = max(lo, c), max(hi, c)
            elif index == 1:  # implies, consequent on the path: max(-c, .)
                lo, hi = max(lo, -c), max(hi, -c)
            else:  # implies, premise on the path: max(-., c)
                lo, hi = max(-hi, c), max(-lo, c)
        return lo, hi

    def advance(self) -> None:
        """Push the samples that became old this step."""
        finals = self.monitor.finals
        x = finals[id(self.inner.operand)]
        ready = min([x.size, *(finals[id(other)].size for other in self.others)])
        fold = self.fold
        while self.pushed < ready:
            t = self.pushed
            value = x.at(t)
            lo, hi = self._clamp_at(t)
            stack = self.stack
            while stack and (stack[-1][0] <= value if self.inner_max else stack[-1][0] >= value):
                popped = stack.pop()
                lo, hi = fold(lo, popped[1]), fold(hi, popped[2])
            # the segment as a clamp of u = s * T: clamp(clamp(u, a, b), lo, hi)
            edge = self.sign * value
            a, b = (edge, INF) if self.w_is_max else (-INF, edge)
            low, high = min(max(a, lo), hi), min(max(b, lo), hi)
            if stack:
                low, high = fold(stack[-1][3], low), fold(stack[-1][4], high)
            stack.append([value, lo, hi, low, high])
            self.pushed += 1

    def value(self) -> float:
        monitor = self.monitor
        start = self.pushed
        x = monitor.tail(self.inner.operand, start)
        ufunc = np.maximum if self.inner_max else np.minimum
        tail_extremum = float(ufunc.reduce(x)) if x.size else _neutral(ufunc)
        result = self.outer_neutral
        if self.stack:
            u = self.sign * tail_extremum
            result = min(max(u, self.stack[-1][3]), self.stack[-1][4])
        if not x.size:
            return result
        # the open samples: X evaluated on them directly
        values: np.ndarray = ufunc.accumulate(x[::-1])[::-1]
        for node, index in reversed(self.path):
            operands = [
                values if position == index else monitor.tail(operand, start)
                for position, operand in enumerate(_operands(node))
            ]
            values = np.asarray(combine(node, *operands))
        first = max(start, self.lo) - start
        last = x.size if self.hi is None else min(x.size, self.hi - start + 1)
        if first < last:
            taken = values[first:last]
            result = self.fold(result, float(np.min(taken) if self.outer_always else np.max(taken)))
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
        self._nested: dict[int, _Nested] = {}
        self._plan(self.formula, top=True)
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
            raise _refuse(node, "an operator without a bound inside another temporal operator")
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
        path: list[tuple[ast.Formula, int]] = []
        current = outer.operand
        while not (isinstance(current, ast.Always | ast.Eventually) and current.interval is None):
            if isinstance(current, _FUTURE) and current.interval is None:
                raise _refuse(
                    outer,
                    f"{type(current).__name__.lower()} without a bound inside another temporal "
                    "operator",
                )
            if not isinstance(current, _LATTICE):
                raise _refuse(
                    outer,
                    f"an operator without a bound inside {type(current).__name__.lower()} "
                    "inside another temporal operator",
                )
            operands = _operands(current)
            open_positions = [i for i, child in enumerate(operands) if _unbounded_future(child)]
            if len(open_positions) > 1:
                raise _refuse(outer, "two operators without a bound under one temporal operator")
            (position,) = open_positions
            for index, child in enumerate(operands):
                if index != position:
                    self._plan(child, top=False)
            path.append((current, position))
            current = operands[position]
        if _unbounded_future(current.operand):
            raise _refuse(outer, "an operator without a bound inside two temporal operators")
        self._plan(current.operand, top=False)
        self._nested[id(outer)] = _Nested(self, outer, window, path, current)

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
        with np.errstate(all="ignore"):  # 0/0 is reported by Evaluation.defined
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
            for nested in self._nested.values():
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
        nested = self._nested.get(id(node))
        if nested is not None:
            return nested.value()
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
                return kernels.shift(self.tail(operand, start)[None, :], 1, INF)[0]
            case ast.Prev(operand) | ast.Rise(operand) | ast.Fall(operand):
                # one final sample before `start` (none at 0), shifted in, then dropped
                values = self._with_past(operand, start - 1, start)
                if isinstance(node, ast.Prev):
                    shifted = kernels.shift(values[None, :], -1, INF)[0]
                else:
                    now = values if isinstance(node, ast.Rise) else -values
                    shifted = np.minimum(-kernels.shift(now[None, :], -1, -INF)[0], now)
                return shifted[1:] if start else shifted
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
                    carried = self.finals[id(node)].at(start - 1)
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
        return np.concatenate((self.finals[id(node)].window(back, start), self.tail(node, start)))
