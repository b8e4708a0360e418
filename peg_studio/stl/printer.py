"""Print STL syntax trees as fully parenthesized text that `parse` reads back."""

from __future__ import annotations

from peg_studio.stl import ast

_UNARY_KEYWORD = {
    ast.Always: "always",
    ast.Eventually: "eventually",
    ast.Historically: "historically",
    ast.Once: "once",
    ast.Prev: "prev",
    ast.Next: "next",
    ast.Rise: "rise",
    ast.Fall: "fall",
}
_BINARY_KEYWORD = {
    ast.And: "and",
    ast.Or: "or",
    ast.Implies: "implies",
    ast.Until: "until",
    ast.Since: "since",
    ast.Unless: "unless",
    ast.Iff: "iff",
    ast.Xor: "xor",
}
_FUNCTION = {ast.Abs: "abs", ast.Sqrt: "sqrt", ast.Exp: "exp"}


def number_text(value: float) -> str:
    """Shortest text that reads back as exactly `value`."""
    if float(value).is_integer() and abs(value) < 1e16:
        return str(int(value))
    return repr(float(value))


def bound_text(bound: ast.Bound) -> str:
    amount = bound.amount
    text = amount if isinstance(amount, str) else number_text(amount)
    if bound.unit is None:
        return text
    # a unit right after a name would merge with it into one identifier; a word reads apart
    apart = isinstance(amount, str) or bound.unit == ast.SAMPLES
    return f"{text} {bound.unit}" if apart else f"{text}{bound.unit}"


def interval_text(interval: ast.Interval | None) -> str:
    if interval is None:
        return ""
    return f"[{bound_text(interval.lo)}, {bound_text(interval.hi)}]"


def to_text(node: ast.Node) -> str:
    """The text of `node`; `parse(to_text(node)) == node`."""
    match node:
        case ast.Name(name):
            return name
        case ast.Number(value):
            return number_text(value)
        case ast.Neg(operand):
            return f"-({to_text(operand)})"
        case ast.Abs(operand) | ast.Sqrt(operand) | ast.Exp(operand):
            return f"{_FUNCTION[type(node)]}({to_text(operand)})"
        case ast.Pow(base, exponent):
            return f"pow({to_text(base)}, {to_text(exponent)})"
        case ast.Extremum(op, left, right):
            return f"{op}({to_text(left)}, {to_text(right)})"
        case ast.Arith(op, left, right) | ast.Compare(op, left, right):
            return f"({to_text(left)} {op} {to_text(right)})"
        case ast.Not(operand):
            return f"(not {to_text(operand)})"
        case ast.Prev(operand) | ast.Next(operand) | ast.Rise(operand) | ast.Fall(operand):
            return f"({_UNARY_KEYWORD[type(node)]} {to_text(operand)})"
        case ast.Always() | ast.Eventually() | ast.Historically() | ast.Once():
            keyword = _UNARY_KEYWORD[type(node)]
            return f"({keyword}{interval_text(node.interval)} {to_text(node.operand)})"
        case ast.Until() | ast.Since() | ast.Unless():
            keyword = _BINARY_KEYWORD[type(node)]
            return (
                f"({to_text(node.left)} {keyword}{interval_text(node.interval)} "
                f"{to_text(node.right)})"
            )
        case (
            ast.And(left, right)
            | ast.Or(left, right)
            | ast.Implies(left, right)
            | ast.Iff(left, right)
            | ast.Xor(left, right)
        ):
            return f"({to_text(left)} {_BINARY_KEYWORD[type(node)]} {to_text(right)})"
    raise TypeError(f"not an STL syntax node: {node!r}")
