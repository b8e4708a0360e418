"""STL text -> syntax tree, with errors that point at the problem.

Precedence, loosest first (matching rtamt where rtamt is conventional):
`iff`/`<->` and `xor` (not chainable), `implies`/`->` (not chainable:
`a -> b -> c` needs parentheses), `or`/`|`, `and`/`&`, `until`/`U`, `since`
and `unless` (left-associative), the prefix operators `not`/`!`,
`always`/`G`, `eventually`/`F`, `historically`, `once`, `prev`, `next`,
`rise`, `fall` (so `G x > 1 and y < 2` is `(G (x > 1)) and (y < 2)`),
comparisons (not chainable), `+ -`, `* /` (left-associative: `a - b + c` is
`(a - b) + c`, which rtamt gets wrong), unary minus, then atoms: numbers,
names, the functions `abs(e)`, `sqrt(e)`, `exp(e)`, `pow(a, b)`,
`min(a, b, ...)`, `max(a, b, ...)`, and parentheses. Bounds: `[a, b]` or
`[a:b]`, each a number or a named constant, with a time unit (`2.5s`,
`100ms`, `T s`), `samples` (`20 samples`) or none (samples; refused when the
signals have a sampling period, see `offline.check_interval_units`). `!==`
(rtamt's spelling) is accepted for `!=`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from peg_studio.errors import SpecSyntaxError
from peg_studio.stl import ast

_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<symbol>!==|<->|->|<=|>=|==|!=|&&|\|\||[()\[\],:+\-*/<>!&|])
    """,
    re.VERBOSE,
)

_WORD_OPERATORS = {
    "not": "not",
    "and": "and",
    "or": "or",
    "implies": "implies",
    "always": "always",
    "G": "always",
    "eventually": "eventually",
    "F": "eventually",
    "until": "until",
    "U": "until",
    "historically": "historically",
    "once": "once",
    "since": "since",
    "unless": "unless",
    "iff": "iff",
    "xor": "xor",
    "prev": "prev",
    "next": "next",
    "rise": "rise",
    "fall": "fall",
    "abs": "abs",
    "sqrt": "sqrt",
    "exp": "exp",
    "pow": "pow",
    "min": "min",
    "max": "max",
}
_SYMBOL_OPERATORS = {
    "!": "not",
    "&": "and",
    "&&": "and",
    "|": "or",
    "||": "or",
    "->": "implies",
    "<->": "iff",
    "!==": "!=",
}
# called as node_type(operand) for not and the shifts, node_type(operand, interval) for the others
_UNBOUNDED_PREFIX = {
    "not": ast.Not,
    "prev": ast.Prev,
    "next": ast.Next,
    "rise": ast.Rise,
    "fall": ast.Fall,
}
_PREFIX: dict[str, Callable[..., ast.Formula]] = {
    **_UNBOUNDED_PREFIX,
    "always": ast.Always,
    "eventually": ast.Eventually,
    "historically": ast.Historically,
    "once": ast.Once,
}
_LOGICAL = {"or": (3, ast.Or), "and": (4, ast.And)}
_EQUIVALENCE = {"iff": ast.Iff, "xor": ast.Xor}
_TEMPORAL_BINARY = {"until": ast.Until, "since": ast.Since, "unless": ast.Unless}
_ARITH_POWER = {"+": 8, "-": 8, "*": 9, "/": 9}
_EQUIVALENCE_POWER, _IMPLIES_POWER, _UNTIL_POWER, _PREFIX_POWER = 1, 2, 5, 6
_COMPARE_POWER, _NEG_POWER = 7, 10
_UNARY_FUNCTIONS = {"abs": ast.Abs, "sqrt": ast.Sqrt, "exp": ast.Exp}

EXPECT_OPERAND = (
    "a signal, a number, '(', a function (abs, sqrt, exp, pow, min, max), 'not' or a "
    "temporal operator"
)
EXPECT_COMPARISON = "a comparison operator (<, <=, >, >=, ==, !=)"


@dataclass(frozen=True, slots=True)
class Token:
    kind: str  # "number", "name", "op", "end"
    text: str
    position: int
    op: str = ""  # canonical operator for kind "op" (keywords and symbols)


def tokenize(text: str) -> list[Token]:
    """Split `text` into tokens; the last is an "end" token at len(text)."""
    tokens = []
    position = 0
    while position < len(text):
        match = _TOKEN.match(text, position)
        if match is None:
            raise SpecSyntaxError(
                f"unexpected character {text[position]!r}, expected {EXPECT_OPERAND}",
                text,
                position,
            )
        kind, value = str(match.lastgroup), match.group()  # every alternative is named
        if kind == "name" and value in _WORD_OPERATORS:
            tokens.append(Token("op", value, position, _WORD_OPERATORS[value]))
        elif kind == "symbol":
            tokens.append(Token("op", value, position, _SYMBOL_OPERATORS.get(value, value)))
        elif kind != "space":
            tokens.append(Token(kind, value, position))
        position = match.end()
    tokens.append(Token("end", "", len(text)))
    return tokens


def describe(token: Token) -> str:
    return "the end of the formula" if token.kind == "end" else repr(token.text)


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = tokenize(text)
        self.index = 0

    # -- helpers
    @property
    def token(self) -> Token:
        return self.tokens[self.index]

    def advance(self) -> Token:
        token = self.tokens[self.index]
        self.index += 1
        return token

    def fail(self, message: str, token: Token | None = None) -> SpecSyntaxError:
        token = token or self.token
        return SpecSyntaxError(message, self.text, token.position)

    def expect(self, op: str, what: str) -> Token:
        if self.token.kind == "op" and self.token.op == op:
            return self.advance()
        raise self.fail(f"expected {what}, found {describe(self.token)}")

    # -- grammar
    def parse(self) -> ast.Formula:
        if self.token.kind == "end":
            raise self.fail(f"empty formula: expected {EXPECT_OPERAND}")
        node, _ = self.expression(0)
        if self.token.kind != "end":
            raise self.fail(
                f"expected an operator or the end of the formula, found {describe(self.token)}"
            )
        return self.as_formula(node, self.token)

    def expression(self, min_power: int) -> tuple[ast.Node, Token]:
        """Precedence climbing over terms and formulas alike; types are checked per operator."""
        start = self.token
        left = self.prefix()
        while True:
            token = self.token
            if token.kind != "op":
                if token.kind == "end":
                    return left, start
                raise self.fail(
                    f"expected an operator or the end of the formula, found {describe(token)}"
                )
            op = token.op
            if op in _ARITH_POWER and _ARITH_POWER[op] > min_power:
                self.advance()
                right, right_start = self.expression(_ARITH_POWER[op])
                left = ast.Arith(
                    op, self.as_expr(left, start, op), self.as_expr(right, right_start, op)
                )
            elif op in ast.COMPARISONS and min_power < _COMPARE_POWER:
                self.advance()
                right, right_start = self.expression(_COMPARE_POWER)
                if self.token.kind == "op" and self.token.op in ast.COMPARISONS:
                    raise self.fail(
                        "comparisons do not chain: write `a < b and b < c`, found "
                        f"{describe(self.token)}"
                    )
                left = ast.Compare(
                    op, self.as_expr(left, start, op), self.as_expr(right, right_start, op)
                )
            elif op in _TEMPORAL_BINARY and min_power < _UNTIL_POWER:
                self.advance()
                interval = self.interval()
                right, _ = self.expression(_UNTIL_POWER)
                left = _TEMPORAL_BINARY[op](
                    self.as_formula(left, token),
                    self.as_formula(right, self.token),
                    interval,
                )
            elif op in _LOGICAL and _LOGICAL[op][0] > min_power:
                power, node_type = _LOGICAL[op]
                self.advance()
                right, _ = self.expression(power)
                left = node_type(self.as_formula(left, token), self.as_formula(right, self.token))
            elif op == "implies" and min_power < _IMPLIES_POWER:
                self.advance()
                right, _ = self.expression(_IMPLIES_POWER)
                if self.token.kind == "op" and self.token.op == "implies":
                    raise self.fail(
                        "'implies' does not chain: add parentheses, e.g. `(a -> b) -> c` "
                        "or `a -> (b -> c)`"
                    )
                left = ast.Implies(self.as_formula(left, token), self.as_formula(right, self.token))
            elif op in _EQUIVALENCE and min_power < _EQUIVALENCE_POWER:
                self.advance()
                right, _ = self.expression(_EQUIVALENCE_POWER)
                if self.token.kind == "op" and self.token.op in _EQUIVALENCE:
                    raise self.fail(
                        f"{op!r} does not chain: add parentheses, e.g. `(a {op} b) "
                        f"{self.token.op} c`"
                    )
                left = _EQUIVALENCE[op](
                    self.as_formula(left, token), self.as_formula(right, self.token)
                )
            else:
                return left, start

    def prefix(self) -> ast.Node:
        token = self.token
        if token.kind == "number":
            return ast.Number(self.number(self.advance()))
        if token.kind == "name":
            self.advance()
            if self.token.kind == "op" and self.token.op == "(":
                raise self.fail(
                    f"unknown function {token.text!r}: the functions are abs, sqrt, exp, pow, "
                    "min and max (a signal is not called)",
                    token,
                )
            return ast.Name(token.text)
        if token.kind == "end":
            raise self.fail(f"unexpected end of the formula, expected {EXPECT_OPERAND}")
        op = token.op
        if op == "(":
            self.advance()
            inner, _ = self.expression(0)
            self.expect(")", "')' to close the '(' at position " + str(token.position))
            return inner
        if op == "-":
            self.advance()
            if self.token.kind == "number":
                return ast.Number(-self.number(self.advance()))
            operand_start = self.token
            return ast.Neg(self.as_expr(self.expression(_NEG_POWER)[0], operand_start, "-"))
        if op in _UNARY_FUNCTIONS or op in ("pow", "min", "max"):
            return self.function(op)
        if op in _PREFIX:
            self.advance()
            node_type = _PREFIX[op]
            unbounded = op in _UNBOUNDED_PREFIX
            interval = None if unbounded else self.interval()
            operand, _ = self.expression(_PREFIX_POWER)
            operand = self.as_formula(operand, self.token)
            return node_type(operand) if unbounded else node_type(operand, interval)
        raise self.fail(f"expected {EXPECT_OPERAND}, found {describe(token)}")

    def function(self, name: str) -> ast.Expr:
        """`name(term, ...)`: abs, sqrt, exp take one term, pow two, min and max two or more."""
        self.advance()
        self.expect("(", f"'(' after {name!r}")
        args = [self.argument(name)]
        while self.token.kind == "op" and self.token.op == ",":
            self.advance()
            args.append(self.argument(name))
        closing = self.token
        self.expect(")", f"')' to close {name!r}(")
        wanted = 1 if name in _UNARY_FUNCTIONS else 2
        if len(args) != wanted and not (name in ("min", "max") and len(args) > 2):
            count = (
                "one term" if wanted == 1 else "two terms" if name == "pow" else "two or more terms"
            )
            raise self.fail(f"{name!r} takes {count}, found {len(args)}", closing)
        if name in _UNARY_FUNCTIONS:
            return _UNARY_FUNCTIONS[name](args[0])
        if name == "pow":
            return ast.Pow(args[0], args[1])
        result = ast.Extremum(name, args[0], args[1])
        for arg in args[2:]:  # min(a, b, c) is min(min(a, b), c)
            result = ast.Extremum(name, result, arg)
        return result

    def argument(self, name: str) -> ast.Expr:
        start = self.token
        node, _ = self.expression(0)
        return self.as_expr(node, start, name)

    def number(self, token: Token) -> float:
        value = float(token.text)
        if not math.isfinite(value):
            raise self.fail(f"number {token.text} is too large", token)
        return value

    def interval(self) -> ast.Interval | None:
        if not (self.token.kind == "op" and self.token.op == "["):
            return None
        self.advance()
        lo_token = self.token
        lo = self.bound()
        if not (self.token.kind == "op" and self.token.op in (",", ":")):
            raise self.fail(f"expected ',' or ':' between the bounds, found {describe(self.token)}")
        self.advance()
        hi = self.bound()
        self.expect("]", "']' to close the interval")
        if (
            not isinstance(lo.amount, str)
            and not isinstance(hi.amount, str)
            and lo.unit == hi.unit
            and lo.amount > hi.amount
        ):
            raise self.fail(
                f"empty interval: the lower bound {lo.amount} is above the upper bound {hi.amount}",
                lo_token,
            )
        return ast.Interval(lo, hi)

    def bound(self) -> ast.Bound:
        token = self.token
        if token.kind == "number":
            self.advance()
            amount: int | float | str = float(token.text)
        elif token.kind == "name":
            self.advance()
            amount = token.text
        else:
            raise self.fail(
                "expected a bound: a time such as 2.5s, a count such as 20 samples, or a "
                f"named constant, found {describe(token)}"
            )
        unit = None
        if self.token.kind == "name" and self.token.text in (*ast.UNITS, ast.SAMPLES):
            unit = self.advance().text
        if isinstance(amount, float):
            if not math.isfinite(amount):
                raise self.fail(f"bound {token.text} is too large", token)
            if unit in (None, ast.SAMPLES):
                if not amount.is_integer():
                    raise self.fail(
                        f"bound {token.text} is not a whole number of samples: use an integer "
                        "or give a time unit (s, ms, us, ns)",
                        token,
                    )
                amount = int(amount)
            elif amount.is_integer():
                amount = int(amount)
        return ast.Bound(amount, unit)

    # -- type checks
    def as_expr(self, node: ast.Node, start: Token, context: str) -> ast.Expr:
        if isinstance(node, ast.Expr):
            return node
        raise self.fail(
            f"{context!r} needs a numeric term here (a signal, number or arithmetic), "
            "found a formula",
            start,
        )

    def as_formula(self, node: ast.Node, following: Token) -> ast.Formula:
        """`node` if it is a formula; a bare term is missing its comparison before `following`."""
        if isinstance(node, ast.Formula):
            return node
        raise self.fail(f"expected {EXPECT_COMPARISON}, found {describe(following)}", following)


def parse(text: str) -> ast.Formula:
    """Parse STL `text` into a `Formula`; raise SpecSyntaxError pointing at the problem.

    >>> str(parse("G[0, 10](x >= 1) and F y < 0.5"))
    '((always[0, 10] (x >= 1)) and (eventually (y < 0.5)))'
    """
    if not isinstance(text, str):
        raise TypeError(f"parse() takes formula text, got {type(text).__name__}")
    try:
        return _Parser(text).parse()
    except RecursionError:
        raise SpecSyntaxError(
            "formula nested too deeply: simplify it or split it into several specs", text, 0
        ) from None
