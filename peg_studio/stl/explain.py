"""Why a trace gets its robustness: the comparison and the sample that decide it.

The robustness at t = 0 is a min/max of the robustness of comparisons at some
samples (the shifts `prev`, `next`, `rise`, `fall` move the sample by one),
so it is one comparison's robustness at one sample, up to the sign flipped by
`not` and `implies`, until an `iff` or `xor` is reached: those are -|p - q|
and |p - q|, decided by both sides at one sample, each explained in turn (the
explanation's `parts`). `explain` follows the argmin/argmax down the formula
tree, from the same robustness arrays as `robustness`, so the explained value
is the engine's, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from peg_studio.stl import ast
from peg_studio.stl.offline import (
    Evaluation,
    as_formula,
    evaluate,
    single_trace_batch,
    term_values,
)

__all__ = ["Explanation", "explain"]


@dataclass(frozen=True)
class Explanation:
    """The deciding comparison of a trace's robustness at t = 0.

    `atom` is None when no sample decides: a temporal window that lies past
    the trace's end (the value is then its empty min/max, +-inf) or a formula
    without signals. Otherwise `atom_robustness` (the atom's robustness at
    `sample`) equals `robustness` or its negation (`negated`, an odd number of
    `not`/`implies` premises above it). `values` are the atom's signals at
    `sample`; `time` is `sample * dt` when the sampling period is known.

    When an `iff` or `xor` decides, `pair` is that sub-formula, `sample` the
    sample it is read at, `atom` None, and `parts` the explanations of its two
    sides at that sample (their `robustness` is the side's there): the pair's
    -|left - right| (iff) or |left - right| (xor), negated if `negated`, is
    `robustness`.
    """

    robustness: float
    atom: ast.Compare | None
    sample: int | None
    time: float | None
    atom_robustness: float | None
    negated: bool
    values: tuple[tuple[str, float], ...]
    left: float | None
    right: float | None
    pair: ast.Iff | ast.Xor | None = None
    parts: tuple[Explanation, ...] = ()

    @property
    def satisfied(self) -> bool:
        return self.robustness >= 0

    def when(self) -> str:
        """`at 4.2 s`, or `at sample 42` without a sampling period."""
        if self.time is not None:
            return f"at {self.time:.3g} s"
        if self.sample is None:
            return "at no sample"
        return f"at sample {self.sample}"

    def reason(self) -> str:
        """The atom as it stood at the deciding sample: `d_obs = 2.31 < 3`; for a pair, both
        sides with their moments: `x = 1 > 0 at 0.5 s iff y = -2 < 0 at 1 s`."""
        if self.pair is not None:
            op = "iff" if isinstance(self.pair, ast.Iff) else "xor"
            left, right = (f"{part.reason()} {part.when()}" for part in self.parts)
            return f"{left} {op} {right}"
        if self.atom is None or self.left is None or self.right is None:
            return "no sample in the formula's window"
        relation = "<" if self.left < self.right else ">" if self.left > self.right else "="
        return (
            f"{_shown(self.atom.left, self.left)} {relation} {_shown(self.atom.right, self.right)}"
        )

    def text(self, name: str = "") -> str:
        """One line for a person: `avoid_obstacles violated at 4.2 s: d_obs = 2.31 < 3`."""
        verdict = "satisfied" if self.satisfied else "violated"
        subject = f"{name} {verdict}" if name else verdict
        if self.sample is None:
            return f"{subject} (robustness {self.robustness:g}): {self.reason()}"
        return f"{subject} {self.when()}: {self.reason()}"

    def as_json(self) -> dict[str, object]:
        return {
            "atom": None if self.atom is None else str(self.atom),
            **({} if self.pair is None else {"pair": str(self.pair)}),
            "sample": self.sample,
            "time": self.time,
            "values": dict(self.values),
            "text": self.text(),
        }


def _shown(term: ast.Expr, value: float) -> str:
    if isinstance(term, ast.Number):
        return f"{value:g}"
    return f"{term} = {value:.3g}"


def explain(
    formula: str | ast.Formula,
    signals: Mapping[str, object],
    *,
    params: Mapping[str, object] | None = None,
    dt: float | None = None,
) -> Explanation:
    """The comparison and sample that decide `robustness(formula, signals, ...)[0]`.

    >>> e = explain("G(d_obs >= 3)", {"d_obs": [4.0, 2.5, 3.5]}, dt=0.5)
    >>> e.text("avoid_obstacles")
    'avoid_obstacles violated at 0.5 s: d_obs = 2.5 < 3'
    >>> e.robustness, e.sample
    (-0.5, 1)
    """
    formula = as_formula(formula)
    batch, length = single_trace_batch(formula, signals, params, dt)
    with np.errstate(all="ignore"):
        return _Tracer(batch, length).explain(formula)


class _Tracer:
    """Follows one sample's robustness from a node to the child sample it came from."""

    def __init__(self, batch: Evaluation, length: int) -> None:
        self.batch = batch
        self.length = length

    def rho(self, node: ast.Formula) -> np.ndarray:
        return np.asarray(self.batch.full(evaluate(node, self.batch))[0])

    def explain(self, formula: ast.Formula, sample: int = 0) -> Explanation:
        """What decides `formula`'s robustness at `sample`."""
        value = float(self.rho(formula)[sample])
        node, negated = formula, False
        while not isinstance(node, ast.Compare):
            if isinstance(node, ast.Iff | ast.Xor):
                parts = (self.explain(node.left, sample), self.explain(node.right, sample))
                dt = self.batch.dt
                time = None if dt is None else sample * dt
                return Explanation(
                    value, None, sample, time, None, negated, (), None, None, node, parts
                )
            step = self._step(node, sample, value if not negated else -value)
            if step is None:
                return Explanation(value, None, None, None, None, negated, (), None, None)
            node, sample, flip = step
            negated ^= flip
        return self._at_atom(value, node, sample, negated)

    def _at_atom(self, value: float, atom: ast.Compare, sample: int, negated: bool) -> Explanation:
        left = float(self.batch.full(term_values(atom.left, self.batch))[0, sample])
        right = float(self.batch.full(term_values(atom.right, self.batch))[0, sample])
        names = sorted(
            sub.name
            for sub in ast.walk(atom)
            if isinstance(sub, ast.Name) and sub.name not in self.batch.params
        )
        values = tuple(
            (name, float(self.batch.full(self.batch.signals[name])[0, sample]))
            for name in dict.fromkeys(names)
        )
        dt = self.batch.dt
        return Explanation(
            value,
            atom,
            sample,
            None if dt is None else sample * dt,
            float(self.rho(atom)[sample]),
            negated,
            values,
            left,
            right,
        )

    def _step(
        self, node: ast.Formula, t: int, value: float
    ) -> tuple[ast.Formula, int, bool] | None:
        """The child, its sample and whether the sign flips, whose robustness is `value`
        (the robustness of `node` at `t`); None when no sample decides it."""
        match node:
            case ast.Not(operand):
                return operand, t, True
            case ast.And(left, right) | ast.Or(left, right):
                return (left if self.rho(left)[t] == value else right), t, False
            case ast.Implies(left, right):
                if self.rho(right)[t] == value:  # on a tie, the consequent that fails
                    return right, t, False
                return left, t, True
            case ast.Prev(operand):
                return None if t == 0 else (operand, t - 1, False)
            case ast.Next(operand):
                return None if t + 1 >= self.length else (operand, t + 1, False)
            case ast.Rise(operand):  # min(-p[t-1], p[t])
                if t == 0 or self.rho(operand)[t] == value:
                    return operand, t, False
                return operand, t - 1, True
            case ast.Fall(operand):  # min(p[t-1], -p[t])
                if t == 0 or -self.rho(operand)[t] == value:
                    return operand, t, True
                return operand, t - 1, False
            case ast.Unless(left, right, interval):  # max(G[0,b] left, left U[a,b] right)
                window = self.batch.window(interval)
                lo, hi = window if window is not None else (0, self.length)
                first, last = self._clip(t, t + hi)
                if float(np.min(self.rho(left)[first : last + 1])) == value:
                    return self._pick(left, t, t + hi, value)
                return self._until(left, right, t, t + lo, t + hi, value, future=True)
            case ast.Always(operand, interval) | ast.Eventually(operand, interval):
                window = self.batch.window(interval)
                lo, hi = window if window is not None else (0, self.length)
                return self._pick(operand, t + lo, t + hi, value)
            case ast.Historically(operand, interval) | ast.Once(operand, interval):
                window = self.batch.window(interval)
                lo, hi = window if window is not None else (0, self.length)
                return self._pick(operand, t - hi, t - lo, value)
            case ast.Until(left, right, interval):
                window = self.batch.window(interval)
                lo, hi = window if window is not None else (0, self.length)
                return self._until(left, right, t, t + lo, t + hi, value, future=True)
            case ast.Since(left, right, interval):
                window = self.batch.window(interval)
                lo, hi = window if window is not None else (0, self.length)
                return self._until(left, right, t, t - hi, t - lo, value, future=False)
        raise TypeError(f"not an STL formula: {node!r}")

    def _clip(self, first: int, last: int) -> tuple[int, int]:
        return max(first, 0), min(last, self.length - 1)

    def _pick(
        self, operand: ast.Formula, first: int, last: int, value: float
    ) -> tuple[ast.Formula, int, bool] | None:
        first, last = self._clip(first, last)
        if first > last:
            return None  # the window is empty: the value is the neutral +-inf
        hits = np.flatnonzero(self.rho(operand)[first : last + 1] == value)
        return operand, first + int(hits[0]), False

    def _until(
        self,
        left: ast.Formula,
        right: ast.Formula,
        t: int,
        first: int,
        last: int,
        value: float,
        *,
        future: bool,
    ) -> tuple[ast.Formula, int, bool] | None:
        """`left until right` (future) or `left since right`: the witness sample of `right`
        whose min with `left` between it and `t` is `value`, then the side that sets it."""
        first, last = self._clip(first, last)
        if first > last:
            return None  # no witness sample: the value is the empty max, -inf
        p, q = self.rho(left), self.rho(right)
        if future:
            # witness w: min(q[w], min p[t .. w-1])
            p_run = np.minimum.accumulate(p[t : last + 1])
            before = np.concatenate(([math.inf], p_run))[first - t : last - t + 1]
        else:
            # witness w: min(q[w], min p[w+1 .. t]), w from t-b down to t-a
            p_run = np.minimum.accumulate(p[first : t + 1][::-1])[::-1]
            after = np.concatenate((p_run[1:], [math.inf]))
            before = after[: last - first + 1]
        scores = np.minimum(q[first : last + 1], before)
        index = int(np.flatnonzero(scores == value)[0])
        witness = first + index
        if q[witness] == value:
            return right, witness, False
        if future:
            span = p[t:witness]
            return left, t + int(np.flatnonzero(span == value)[0]), False
        span = p[witness + 1 : t + 1]
        return left, witness + 1 + int(np.flatnonzero(span == value)[0]), False
