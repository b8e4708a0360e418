"""STL abstract syntax: small frozen dataclasses, no semantics.

Two kinds of node: `Expr` (real-valued terms: signals, constants, arithmetic)
and `Formula` (robustness-valued: comparisons, boolean and temporal
operators). `str(node)` prints fully parenthesized text that `parse` reads
back to the same tree (and that rtamt reads too, apart from `!=`, which rtamt
spells `!==`, `min`/`max` of terms and `unless` without an interval).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
"""Time units allowed after a bound, in seconds; divided by the task's `dt`."""
SAMPLES = "samples"
"""The unit of a bound counted in samples, required when the signals have a sampling period."""


class Node:
    """Base of every syntax node; printing lives in `printer.py`."""

    __slots__ = ()

    def __str__(self) -> str:
        from peg_studio.stl.printer import to_text

        return to_text(self)


class Expr(Node):
    """A real-valued term."""

    __slots__ = ()


class Formula(Node):
    """A formula: its robustness is a real signal, >= 0 where it holds."""

    __slots__ = ()


# ----------------------------------------------------------------- terms


@dataclass(frozen=True, slots=True)
class Name(Expr):
    """An identifier: a signal, or a named constant given in `params`."""

    name: str


@dataclass(frozen=True, slots=True)
class Number(Expr):
    """A numeric literal (finite)."""

    value: float


@dataclass(frozen=True, slots=True)
class Neg(Expr):
    """Unary minus of a term."""

    operand: Expr


@dataclass(frozen=True, slots=True)
class Abs(Expr):
    """`abs(e)`."""

    operand: Expr


@dataclass(frozen=True, slots=True)
class Sqrt(Expr):
    """`sqrt(e)`; NaN (an error) where e < 0."""

    operand: Expr


@dataclass(frozen=True, slots=True)
class Exp(Expr):
    """`exp(e)`."""

    operand: Expr


@dataclass(frozen=True, slots=True)
class Pow(Expr):
    """`pow(base, exponent)`."""

    base: Expr
    exponent: Expr


@dataclass(frozen=True, slots=True)
class Extremum(Expr):
    """`min(a, b)` or `max(a, b)` of two terms (op "min" or "max")."""

    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Arith(Expr):
    """`left op right` with op one of `+ - * /`."""

    op: str
    left: Expr
    right: Expr


# ----------------------------------------------------------------- bounds


@dataclass(frozen=True, slots=True)
class Bound:
    """One end of a time interval.

    `amount` is an int (samples, or a count of `unit`), a float (only with a
    time unit), or a str naming a constant from `params`; `unit` is None
    (samples, allowed only when there is no sampling period, or for 0),
    `SAMPLES`, or a key of `UNITS` (converted with the sampling period `dt`).
    """

    amount: int | float | str
    unit: str | None = None


@dataclass(frozen=True, slots=True)
class Interval:
    """A closed time window `[lo, hi]` relative to the current sample."""

    lo: Bound
    hi: Bound


# ----------------------------------------------------------------- formulas

COMPARISONS = ("<", "<=", ">", ">=", "==", "!=")


@dataclass(frozen=True, slots=True)
class Compare(Formula):
    """`left op right`; robustness left - right (>, >=), right - left (<, <=),
    -|left - right| (==), |left - right| (!=)."""

    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True, slots=True)
class Not(Formula):
    operand: Formula


@dataclass(frozen=True, slots=True)
class And(Formula):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Or(Formula):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Implies(Formula):
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Iff(Formula):
    """`p iff q`: -|p - q|, as rtamt."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Xor(Formula):
    """`p xor q`: |p - q|, as rtamt."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Prev(Formula):
    """`prev p`: p one sample earlier; +inf at the first sample."""

    operand: Formula


@dataclass(frozen=True, slots=True)
class Next(Formula):
    """`next p`: p one sample later; +inf at the last sample."""

    operand: Formula


@dataclass(frozen=True, slots=True)
class Rise(Formula):
    """`rise p`: p holds now and did not one sample earlier (min(-prev p, p), first: p)."""

    operand: Formula


@dataclass(frozen=True, slots=True)
class Fall(Formula):
    """`fall p`: p held one sample earlier and does not now (min(prev p, -p), first: -p)."""

    operand: Formula


@dataclass(frozen=True, slots=True)
class Always(Formula):
    """`always[a,b] p`; unbounded (to the end of the trace) when interval is None."""

    operand: Formula
    interval: Interval | None = None


@dataclass(frozen=True, slots=True)
class Eventually(Formula):
    operand: Formula
    interval: Interval | None = None


@dataclass(frozen=True, slots=True)
class Until(Formula):
    """`left until[a,b] right`: right at some t' in the window, left on [t, t')."""

    left: Formula
    right: Formula
    interval: Interval | None = None


@dataclass(frozen=True, slots=True)
class Historically(Formula):
    """Past dual of `always`: `historically[a,b] p` looks at [t-b, t-a]."""

    operand: Formula
    interval: Interval | None = None


@dataclass(frozen=True, slots=True)
class Once(Formula):
    """Past dual of `eventually`."""

    operand: Formula
    interval: Interval | None = None


@dataclass(frozen=True, slots=True)
class Since(Formula):
    """`left since[a,b] right`: right at some t' in [t-b, t-a], left on (t', t]."""

    left: Formula
    right: Formula
    interval: Interval | None = None


@dataclass(frozen=True, slots=True)
class Unless(Formula):
    """`left unless[a,b] right` (weak until): `always[0,b] left or left until[a,b] right`,
    unbounded `always left or left until right`."""

    left: Formula
    right: Formula
    interval: Interval | None = None


UNARY_TEMPORAL = (Always, Eventually, Historically, Once)
BINARY_TEMPORAL = (Until, Since)
TEMPORAL = UNARY_TEMPORAL + BINARY_TEMPORAL
"""always, eventually, until and their past duals (the windows the live monitor follows)."""
SHIFTS = (Prev, Next, Rise, Fall)
"""The operators that look one sample away."""
_ACROSS_SAMPLES = (*TEMPORAL, *SHIFTS, Unless)


def children(node: Node) -> tuple[Node, ...]:
    """The direct sub-nodes of `node` (terms and formulas, not bounds)."""
    match node:
        case Name() | Number():
            return ()
        case Neg(operand) | Abs(operand) | Sqrt(operand) | Exp(operand) | Not(operand):
            return (operand,)
        case Prev(operand) | Next(operand) | Rise(operand) | Fall(operand):
            return (operand,)
        case Pow(base, exponent):
            return (base, exponent)
        case Always(operand) | Eventually(operand) | Historically(operand) | Once(operand):
            return (operand,)
        case (
            Arith(_, left, right)
            | Extremum(_, left, right)
            | Compare(_, left, right)
            | And(left, right)
            | Or(left, right)
            | Implies(left, right)
            | Iff(left, right)
            | Xor(left, right)
            | Until(left, right)
            | Since(left, right)
            | Unless(left, right)
        ):
            return (left, right)
    raise TypeError(f"not an STL syntax node: {node!r}")


def walk(node: Node) -> Iterator[Node]:
    """Every node of the tree, parents before children."""
    stack = [node]
    while stack:
        current = stack.pop()
        yield current
        stack.extend(reversed(children(current)))


def is_temporal(node: Node) -> bool:
    """True if `node` or any of its sub-nodes looks at other samples than the current one."""
    return any(isinstance(sub, _ACROSS_SAMPLES) for sub in walk(node))
