"""Live robustness of any formula whose open values stay lattice expressions.

Over a prefix, a node holding an unbounded future operator V has no final
values: at every sample seen, its value depends on samples still to come. But
each such value is a min/max/negation expression (a lattice polynomial) in a
few open variables: for each unbounded operator V, y_V, its value at its
frontier m_V (the first sample at which it is evaluated directly). When the
frontier moves on, y_V = C(x at m_V, y_V') is itself such an expression of the
next one (`max(x, .)` for F, `min(x, .)` for G, `max(q, min(p, .))` for until
and unless), substituted into every stored expression. The number of
variables is the number of unbounded future operators: a constant of the
formula.

A lattice polynomial P in literals l_1..l_L (each y_V, and -y_V where an
expression holding y_V is negated, taken as independent) over the chain
[-inf, +inf] is fixed by its values at the 2^L corners (every literal +inf or
-inf): P(u) = max over S of min(P(e_S), min of u_i over i in S). So an
expression is an array of its 2^L corner values; min and max act
corner-wise, so the offline kernels run on a batch of corners unchanged;
negation permutes the corners (-P(u) = Q(u) with
Q(e_S) = -P(e_complement(swap(S)))); substituting one variable reads four
corners (two without -y_V); the live value interpolates at the variables'
current values. All of it selects or negates floats, so the result is the
offline one bit for bit.

Every node keeps: its frontier m (samples before it are stored as corner
arrays, only as far back as its parents still read, plus the samples the top
of the formula reads), and its values on [m, n) evaluated by the kernels over
that tail each step. Nodes above every unbounded operator (read at finitely
many samples from t = 0) are evaluated directly on the samples read. Cost per
step: O(nodes x horizon x 2^L), whatever the take's length.

`iff` and `xor` (rtamt's -|a - b| and |a - b|) are not lattice expressions:
with an unbounded operator inside, under an unbounded future operator, they
are refused; docs/method.md 1.5 shows why no bounded state can monitor
`F(iff(F p, q))` or `G(xor(F p, q))` exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from peg_studio.errors import SpecError
from peg_studio.stl import ast, kernels
from peg_studio.stl.offline import Evaluation, combine, evaluate

INF = math.inf
_FUTURE = (ast.Always, ast.Eventually, ast.Until, ast.Unless)
_PAST = (ast.Historically, ast.Once, ast.Since)
_DISTANCES = (ast.Iff, ast.Xor)
_NEGATING = (ast.Not, ast.Implies, ast.Rise, ast.Fall)
_Binary = Callable[[np.ndarray, np.ndarray], np.ndarray]
_MIN, _MAX = cast(_Binary, np.minimum), cast(_Binary, np.maximum)


def _operands(node: ast.Formula) -> tuple[ast.Formula, ...]:
    return cast(tuple[ast.Formula, ...], ast.children(node))


def _unbounded(node: ast.Node) -> bool:
    return isinstance(node, _FUTURE) and node.interval is None


def _holds_unbounded(node: ast.Formula) -> bool:
    return any(_unbounded(sub) for sub in ast.walk(node))


def _reverse(values: np.ndarray) -> np.ndarray:
    return values[..., ::-1]


def check_monitorable(formula: ast.Formula) -> None:
    """Raise SpecError for the one shape no live monitor can hold in bounded memory: an iff
    or xor over an unbounded future operator, under one (docs/method.md 1.5)."""
    for outer in ast.walk(formula):
        if not isinstance(outer, _FUTURE) or outer.interval is not None:
            continue
        for operand in _operands(outer):
            for inner in ast.walk(operand):
                if isinstance(inner, _DISTANCES) and _holds_unbounded(inner):
                    raise SpecError(
                        f"live monitoring is not supported for {inner}: iff and xor measure "
                        f"|a - b|, and under {outer} over every sample that needs the whole "
                        "take kept (docs/method.md 1.5); write iff as (a -> b) and (b -> a), "
                        "xor as (a and not b) or (b and not a), or give the outer operator "
                        "a bound"
                    )


@dataclass(eq=False)
class _Node:
    formula: ast.Formula
    children: list[_Node]
    window: tuple[int, int] | None
    needs: list[float] = field(default_factory=list)  # from each parent: last sample read
    direct: bool = False  # above every unbounded operator: evaluated on the samples read
    constant: bool = True  # no unbounded operator inside: corner arrays are constant
    variable: int = -1  # an unbounded operator's variable
    frontier: int = 0
    stored: dict[int, np.ndarray] = field(default_factory=dict)  # t < frontier: corners
    tail: np.ndarray = field(default_factory=lambda: np.empty((1, 0)))  # from `first`
    first: int = 0
    parents: list[_Node] = field(default_factory=list)
    temporal: bool = False
    before: int = 0  # how far before t its value at t reads its operands
    ahead: float = 0  # and how far after (inf: to the end)
    carries: bool = False  # an unbounded past operator: reads its own value before t
    pin: float = -1  # the last sample the top of the formula reads (-1: none)

    def __post_init__(self) -> None:
        self.temporal = ast.is_temporal(self.formula)
        self.before, self.ahead = self.reach()
        self.carries = isinstance(self.formula, _PAST) and self.window is None

    def reach(self) -> tuple[int, float]:
        """How far before and after t its value at t reads its operands."""
        node, window = self.formula, self.window
        match node:
            case ast.Next():
                return 0, 1
            case ast.Prev() | ast.Rise() | ast.Fall():
                return 1, 0
            case ast.Always() | ast.Eventually() | ast.Until() | ast.Unless():
                return 0, INF if window is None else window[1]
            case ast.Historically() | ast.Once() | ast.Since():
                return (0 if window is None else window[1]), 0
        return 0, 0


class CornerMonitor:
    """The prefix's robustness at t = 0 of any formula, one `update` per step (see module)."""

    def __init__(self, formula: ast.Formula, context: Evaluation) -> None:
        check_monitorable(formula)
        self.context = context
        self.nodes: list[_Node] = []  # children before parents
        by_id: dict[int, _Node] = {}
        self.root = self._build(formula, by_id)
        self._need(self.root, 0.0)
        for node in self.nodes:
            node.direct = not (
                math.isinf(max(node.needs))
                or not ast.is_temporal(node.formula)
                or _unbounded(node.formula)
            )
            node.constant = not _holds_unbounded(node.formula)
            node.pin = max((need for need in node.needs if not math.isinf(need)), default=-1)
        unbounded = [node for node in self.nodes if _unbounded(node.formula)]
        for index, node in enumerate(unbounded):
            node.variable = index
        self.affected = {id(node): self._ancestors(node) for node in unbounded}
        # y_V's literal, and -y_V's where an expression holding y_V is negated
        self.literals: list[tuple[int, int]] = []
        count = 0
        for node in unbounded:
            negated = any(isinstance(up.formula, _NEGATING) for up in self.affected[id(node)])
            self.literals.append((count, count + 1 if negated else -1))
            count += 2 if negated else 1
        self.corners = 1 << count
        corners = np.arange(self.corners)
        self.bits = ((corners[None, :] >> np.arange(count)[:, None]) & 1) == 1
        swapped = corners.copy()
        self.substitute_at: list[tuple[np.ndarray, ...]] = []
        for up, down in self.literals:
            base = corners & ~(1 << up)
            if down < 0:
                self.substitute_at.append((base, base | 1 << up))
                continue
            base &= ~(1 << down)
            both = 1 << up | 1 << down
            self.substitute_at.append((base, base | 1 << up, base | 1 << down, base | both))
            moved = ((corners >> up) & 1) << down | ((corners >> down) & 1) << up
            swapped = (swapped & ~both) | moved
        self.negation = (self.corners - 1) ^ swapped  # Q(e_S) = -P(e_negation[S])
        self.literal_values = np.zeros(count)
        self.weights = np.full(self.corners, INF)
        self.steps = 0

    def _build(self, formula: ast.Formula, by_id: dict[int, _Node]) -> _Node:
        known = by_id.get(id(formula))
        if known is not None:
            return known
        children = []
        if ast.is_temporal(formula):
            children = [self._build(child, by_id) for child in _operands(formula)]
        node = _Node(formula, children, self.context.window(getattr(formula, "interval", None)))
        for child in children:
            child.parents.append(node)
        by_id[id(formula)] = node
        self.nodes.append(node)
        return node

    def _need(self, node: _Node, need: float) -> None:
        """Record the last sample the top reads of each node (inf: all of them)."""
        if need in node.needs:
            return
        node.needs.append(need)
        ahead = node.ahead
        for child in node.children:
            self._need(child, INF if _unbounded(node.formula) else need + ahead)

    def _ancestors(self, node: _Node) -> list[_Node]:
        found, stack = {id(node): node}, [node]
        while stack:
            for parent in stack.pop().parents:
                if id(parent) not in found:
                    found[id(parent)] = parent
                    stack.append(parent)
        return [other for other in self.nodes if id(other) in found and not other.direct]

    # --- corner arrays -----------------------------------------------------------------------

    def _negate(self, values: np.ndarray) -> np.ndarray:
        negated: np.ndarray = np.negative(values if values.shape[0] == 1 else values[self.negation])
        return negated

    def _variable(self, node: _Node) -> np.ndarray:
        return np.where(self.bits[self.literals[node.variable][0]], INF, -INF)[:, None]

    def _substitute(self, node: _Node, value: np.ndarray) -> None:
        """y_node := value (its corners, in the next variable) in every stored expression."""
        at = self.substitute_at[node.variable]
        g = value[:, None]
        h = self._negate(g) if len(at) == 4 else g
        for holder in self.affected[id(node)]:
            if not holder.stored or holder.constant:
                continue
            times = list(holder.stored)
            p = np.stack([holder.stored[t] for t in times], axis=1)
            new = np.maximum(p[at[0]], np.minimum(p[at[1]], g))
            if len(at) == 4:
                np.maximum(new, np.minimum(p[at[2]], h), out=new)
                np.maximum(new, np.minimum(np.minimum(p[at[3]], g), h), out=new)
            for column, t in enumerate(times):
                holder.stored[t] = new[:, column]

    def _interpolate(self, values: np.ndarray) -> np.ndarray:
        """Corner arrays (corners, k) at the variables' current values: (1, k)."""
        best: np.ndarray = np.max(np.minimum(values, self.weights[:, None]), axis=0, keepdims=True)
        return best

    def _set(self, node: _Node, value: float) -> None:
        up, down = self.literals[node.variable]
        self.literal_values[up] = value
        if down >= 0:
            self.literal_values[down] = -value
        chosen = np.where(self.bits, self.literal_values[:, None], INF)
        self.weights = np.min(chosen, axis=0, initial=INF)

    # --- one step ----------------------------------------------------------------------------

    def update(self) -> float:
        """Add the sample in the context's signals; the prefix's robustness at t = 0."""
        self.steps += 1
        n = self.steps
        for node in self.nodes:
            if not node.direct:
                self._advance(node, n)
        for node in self.nodes:
            if not node.direct:
                self._trim(node)
        for node in self.nodes:
            self._evaluate_tail(node, n)
        return float(self._values(self.root, 0, 1)[0, 0])

    def _advance(self, node: _Node, n: int) -> None:
        """Move the frontier on, storing the corner arrays of the samples it passes."""
        old = node.frontier
        if not node.temporal:
            value = float(evaluate(node.formula, self.context))
            node.stored[n - 1] = np.full(self.corners, value)
            node.frontier = n
            return
        ahead = node.ahead
        reached = min(child.frontier for child in node.children)
        new = reached if math.isinf(ahead) else max(reached - int(ahead), 0)
        if new <= old:
            return
        end = self._variable(node) if node.variable >= 0 else None
        carry = self._stored(node, old - 1, old) if old and node.carries else None
        values = self._apply(node, old, new, self._stored, end, carry)
        if node.variable >= 0:
            self._substitute(node, values[:, 0])
        for column, t in enumerate(range(old, new)):
            node.stored[t] = values[:, column]
        node.frontier = new

    def _trim(self, node: _Node) -> None:
        """Forget stored samples no parent reads any more (the top's pinned ones stay)."""
        keep = node.frontier
        for parent in node.parents:
            if not parent.direct:
                keep = min(keep, parent.frontier - parent.before)
        if node.carries:
            keep = min(keep, node.frontier - 1)  # its own value before its frontier
        pin = node.pin
        for t in [t for t in node.stored if t < keep and t > pin]:
            del node.stored[t]

    def _evaluate_tail(self, node: _Node, n: int) -> None:
        if not node.temporal:
            node.first, node.tail = n, np.empty((1, 0))
            return
        if node.direct:
            node.first, last = 0, min(n, int(node.pin) + 1)
        else:
            node.first, last = node.frontier, n
        carry = None
        if node.first and node.carries:
            carry = self._values(node, node.first - 1, node.first)
        node.tail = self._apply(node, node.first, last, self._values, None, carry)
        if node.variable >= 0:
            if node.tail.shape[1]:
                self._set(node, float(node.tail[0, 0]))
            else:
                neutral = INF if isinstance(node.formula, ast.Always | ast.Unless) else -INF
                self._set(node, neutral)

    def _stored(self, node: _Node, lo: int, hi: int) -> np.ndarray:
        """Corner arrays of samples lo .. hi-1 (clipped to those stored before the frontier)."""
        times = range(max(lo, 0), min(hi, node.frontier))
        if not times:
            return np.empty((self.corners, 0))
        if len(times) == 1:
            return node.stored[times[0]][:, None]
        return np.stack([node.stored[t] for t in times], axis=1)

    def _values(self, node: _Node, lo: int, hi: int) -> np.ndarray:
        """Values (1, k) of samples lo .. hi-1, clipped to those known this step."""
        lo = max(lo, 0)
        parts = []
        if node.frontier > lo and not node.direct:
            stored = self._stored(node, lo, hi)
            parts.append(stored[:1] if node.constant else self._interpolate(stored))
        start = max(lo, node.first)
        parts.append(node.tail[:, start - node.first : max(hi - node.first, 0)])
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    def _apply(
        self,
        node: _Node,
        lo: int,
        hi: int,
        read: Callable[[_Node, int, int], np.ndarray],
        end: np.ndarray | None,
        carry: np.ndarray | None,
    ) -> np.ndarray:
        """The node's values on lo .. hi-1 from its operands' (`read`: corner arrays or
        values); `end` is an unbounded future operator's value after the last sample read
        (its variable), `carry` an unbounded past operator's own value at lo - 1."""
        formula, window = node.formula, node.window
        before, ahead = node.before, node.ahead
        start = max(lo - before, 0)
        stop = self.steps if math.isinf(ahead) else hi + int(ahead)
        operands = [read(child, start, stop) for child in node.children]
        length = min(operand.shape[1] for operand in operands)
        operands = [operand[:, :length] for operand in operands]
        rows = max(operand.shape[0] for operand in operands)
        if hi <= lo:
            return np.empty((rows, 0))
        if end is not None:  # p = q = y after the last sample: the recursion starts at y
            operands = [np.concatenate((op, end), axis=1) for op in operands]
        if carry is not None:  # p = q = own value before lo: the recursion carries it on
            operands = [np.concatenate((carry, op), axis=1) for op in operands]
        values = self._kernel(formula, window, operands)
        offset = lo - start + (1 if carry is not None else 0)
        return values[:, offset : offset + hi - lo]

    def _kernel(
        self, formula: ast.Formula, window: tuple[int, int] | None, ops: list[np.ndarray]
    ) -> np.ndarray:
        negate = self._negate
        match formula:
            case ast.Not():
                return negate(ops[0])
            case ast.And():
                return _MIN(ops[0], ops[1])
            case ast.Or():
                return _MAX(ops[0], ops[1])
            case ast.Implies():
                return _MAX(negate(ops[0]), ops[1])
            case ast.Iff() | ast.Xor():  # constant corners, or values
                return np.asarray(combine(formula, ops[0], ops[1]))
            case ast.Next():
                return kernels.shift(ops[0], 1, INF)
            case ast.Prev():
                return kernels.shift(ops[0], -1, INF)
            case ast.Rise() | ast.Fall():
                now = ops[0] if isinstance(formula, ast.Rise) else negate(ops[0])
                return _MIN(negate(kernels.shift(now, -1, -INF)), now)
            case ast.Always() | ast.Eventually():
                ufunc = np.minimum if isinstance(formula, ast.Always) else np.maximum
                if window is None:
                    return kernels.suffix_extremum(ops[0], ufunc)
                return kernels.bounded_extremum(ops[0], *window, ufunc)
            case ast.Until():
                if window is None:
                    return kernels.unbounded_until(ops[0], ops[1])
                return kernels.bounded_until(ops[0], ops[1], *window)
            case ast.Unless():
                lo, hi = window if window is not None else (0, ops[0].shape[1] - 1)
                return kernels.bounded_until(ops[0], ops[1], lo, hi, weak=True)
            case ast.Historically() | ast.Once():
                ufunc = np.minimum if isinstance(formula, ast.Historically) else np.maximum
                values = _reverse(ops[0])
                if window is None:
                    return _reverse(kernels.suffix_extremum(values, ufunc))
                return _reverse(kernels.bounded_extremum(values, *window, ufunc))
            case ast.Since():
                p, q = _reverse(ops[0]), _reverse(ops[1])
                if window is None:
                    return _reverse(kernels.unbounded_until(p, q))
                return _reverse(kernels.bounded_until(p, q, *window))
        raise TypeError(f"not an STL formula: {formula!r}")
