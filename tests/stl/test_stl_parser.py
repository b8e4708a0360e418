"""Parser: precedence, error positions and messages, printing round trip."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from peg_studio.errors import PegError, SpecSyntaxError
from peg_studio.stl import ast, param_names, parse, signal_names
from peg_studio.stl.parser import tokenize

x_gt_1 = ast.Compare(">", ast.Name("x"), ast.Number(1.0))
y_lt_2 = ast.Compare("<", ast.Name("y"), ast.Number(2.0))
z_gt_0 = ast.Compare(">", ast.Name("z"), ast.Number(0.0))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x > 1", x_gt_1),
        ("((x > 1))", x_gt_1),
        ("G x > 1 and y < 2", ast.And(ast.Always(x_gt_1), y_lt_2)),
        ("always (x > 1 and y < 2)", ast.Always(ast.And(x_gt_1, y_lt_2))),
        ("x > 1 or y < 2 and z > 0", ast.Or(x_gt_1, ast.And(y_lt_2, z_gt_0))),
        ("x > 1 and y < 2 or z > 0", ast.Or(ast.And(x_gt_1, y_lt_2), z_gt_0)),
        ("x > 1 or y < 2 U z > 0", ast.Or(x_gt_1, ast.Until(y_lt_2, z_gt_0))),
        ("x > 1 U y < 2 U z > 0", ast.Until(ast.Until(x_gt_1, y_lt_2), z_gt_0)),
        ("x > 1 -> y < 2 and z > 0", ast.Implies(x_gt_1, ast.And(y_lt_2, z_gt_0))),
        ("not x > 1 U y < 2", ast.Until(ast.Not(x_gt_1), y_lt_2)),
        ("! x > 1", ast.Not(x_gt_1)),
        ("x > 1 && y < 2 || z > 0", ast.Or(ast.And(x_gt_1, y_lt_2), z_gt_0)),
        (
            "F[0, T_goal](d < 1)",
            ast.Eventually(
                ast.Compare("<", ast.Name("d"), ast.Number(1.0)),
                ast.Interval(ast.Bound(0), ast.Bound("T_goal")),
            ),
        ),
        ("G[2:5] x > 1", ast.Always(x_gt_1, ast.Interval(ast.Bound(2), ast.Bound(5)))),
        (
            "G[0s, 2.5s] x > 1",
            ast.Always(x_gt_1, ast.Interval(ast.Bound(0, "s"), ast.Bound(2.5, "s"))),
        ),
        (
            "x > 1 U[1, 100ms] y < 2",
            ast.Until(x_gt_1, y_lt_2, ast.Interval(ast.Bound(1), ast.Bound(100, "ms"))),
        ),
        (
            "x - 1 - 2 * y / 4 >= -3",
            ast.Compare(
                ">=",
                ast.Arith(
                    "-",
                    ast.Arith("-", ast.Name("x"), ast.Number(1.0)),
                    ast.Arith("/", ast.Arith("*", ast.Number(2.0), ast.Name("y")), ast.Number(4.0)),
                ),
                ast.Number(-3.0),
            ),
        ),
        ("-(x) > 1e-3", ast.Compare(">", ast.Neg(ast.Name("x")), ast.Number(0.001))),
        (
            "abs(x - y) != .5",
            ast.Compare(
                "!=", ast.Abs(ast.Arith("-", ast.Name("x"), ast.Name("y"))), ast.Number(0.5)
            ),
        ),
        ("x !== 1", ast.Compare("!=", ast.Name("x"), ast.Number(1.0))),
        # iff and xor bind loosest: `a -> b iff c` is `(a -> b) iff c`, as in rtamt
        ("x > 1 -> y < 2 iff z > 0", ast.Iff(ast.Implies(x_gt_1, y_lt_2), z_gt_0)),
        ("x > 1 <-> y < 2 or z > 0", ast.Iff(x_gt_1, ast.Or(y_lt_2, z_gt_0))),
        ("x > 1 xor y < 2 and z > 0", ast.Xor(x_gt_1, ast.And(y_lt_2, z_gt_0))),
        ("x > 1 unless y < 2 and z > 0", ast.And(ast.Unless(x_gt_1, y_lt_2), z_gt_0)),
        (
            "x > 1 unless[0, 3] y < 2",
            ast.Unless(x_gt_1, y_lt_2, ast.Interval(ast.Bound(0), ast.Bound(3))),
        ),
        ("prev x > 1 and y < 2", ast.And(ast.Prev(x_gt_1), y_lt_2)),
        ("next not rise(x > 1)", ast.Next(ast.Not(ast.Rise(x_gt_1)))),
        ("fall (x > 1) U y < 2", ast.Until(ast.Fall(x_gt_1), y_lt_2)),
        (
            "sqrt(pow(x - 1, 2) + exp(y)) < 2",
            ast.Compare(
                "<",
                ast.Sqrt(
                    ast.Arith(
                        "+",
                        ast.Pow(ast.Arith("-", ast.Name("x"), ast.Number(1.0)), ast.Number(2.0)),
                        ast.Exp(ast.Name("y")),
                    )
                ),
                ast.Number(2.0),
            ),
        ),
        (
            "min(x, y, 1) > max(x, 0)",
            ast.Compare(
                ">",
                ast.Extremum(
                    "min", ast.Extremum("min", ast.Name("x"), ast.Name("y")), ast.Number(1.0)
                ),
                ast.Extremum("max", ast.Name("x"), ast.Number(0.0)),
            ),
        ),
    ],
)
def test_parses(text, expected):
    assert parse(text) == expected
    assert parse(str(expected)) == expected


# (formula, position of the caret, words the message must contain)
FAILURES = [
    ("", 0, "empty formula"),
    ("   ", 3, "empty formula"),
    ("x", 1, "comparison operator"),
    ("x >", 3, "unexpected end"),
    ("x > 1 and", 9, "unexpected end"),
    ("(x > 1", 6, "')'"),
    ("x > 1)", 5, "end of the formula"),
    ("x > 1 y", 6, "operator or the end"),
    ("x and y > 1", 2, "comparison operator"),
    ("G x", 3, "comparison operator"),
    ("not 3", 5, "comparison operator"),
    ("x < y < z", 6, "do not chain"),
    ("x > 1 -> y > 1 -> z > 1", 15, "does not chain"),
    ("x $ 1", 2, "unexpected character"),
    ("abs x > 1", 4, "'(' after 'abs'"),
    ("abs(x > 1) > 0", 4, "numeric term"),
    ("(x > 1) + 2 > 0", 0, "numeric term"),
    ("x > 1e999", 4, "too large"),
    ("G[0,1 x > 1", 6, "']'"),
    ("G[0 1] x > 1", 4, "',' or ':'"),
    ("G[1.5, 2] x > 1", 2, "whole number of samples"),
    ("G[3, 1] x > 1", 2, "empty interval"),
    ("G[-1, 2] x > 1", 2, "expected a bound"),
    ("G[] x > 1", 2, "expected a bound"),
    ("x > 1 U[0,1]", 12, "unexpected end"),
    ("x > 1 and and y > 1", 10, "expected a signal"),
    ("F(x > 1", 7, "')'"),
    ("x > 1 iff y > 1 xor z > 1", 16, "does not chain"),
    ("x > 1 iff y", 11, "comparison operator"),
    ("prev x", 6, "comparison operator"),
    ("prev[0, 1] x > 1", 4, "expected a signal"),
    ("x > 1 unless[0 2] y > 1", 15, "',' or ':'"),
    ("sqrt x > 1", 5, "'(' after 'sqrt'"),
    ("pow(x) > 1", 5, "'pow' takes two terms, found 1"),
    ("pow(x, 2, 3) > 1", 11, "'pow' takes two terms, found 3"),
    ("exp(x, y) > 1", 8, "'exp' takes one term"),
    ("min(x) > 1", 5, "'min' takes two or more terms"),
    ("max(x > 1, y) > 0", 4, "numeric term"),
    ("min(x y) > 0", 6, "found 'y'"),
    ("1 + hypot(x, y) > 0", 4, "unknown function 'hypot': the functions are abs, sqrt"),
]


@pytest.mark.parametrize(("text", "position", "words"), FAILURES, ids=[f[0] for f in FAILURES])
def test_syntax_errors_point_at_the_problem(text, position, words):
    with pytest.raises(SpecSyntaxError) as caught:
        parse(text)
    error = caught.value
    assert error.position == position
    assert words in error.reason
    # the message quotes the formula with the caret under the problem
    quoted, caret = str(error).splitlines()[1:]
    assert quoted == "  " + text
    assert caret == "  " + " " * position + "^"
    assert isinstance(error, PegError) and isinstance(error, ValueError)


def test_too_deep_nesting_is_a_syntax_error():
    with pytest.raises(SpecSyntaxError, match="nested too deeply"):
        parse("(" * 5000 + "x > 1" + ")" * 5000)


def test_names_and_params():
    formula = parse("G(d_obs >= d_safe) and F[0, T_goal](d_goal < 1) and x > 0 U[0, 2s] y > 0")
    assert signal_names(formula) == {"d_obs", "d_safe", "d_goal", "x", "y"}
    assert signal_names(formula, {"d_safe": 1.0}) == {"d_obs", "d_goal", "x", "y"}
    assert param_names(formula) == {"T_goal"}


# ------------------------------------------------------------------ Hypothesis

ALPHABET = "xyzGFU01.5e ()[],:<>=!&|-+*/sabndortuilv"


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.text(), st.text(alphabet=ALPHABET, max_size=40)))
def test_random_text_raises_only_spec_syntax_errors(text):
    try:
        formula = parse(text)
    except SpecSyntaxError as error:
        assert 0 <= error.position <= len(text)
    else:
        assert parse(str(formula)) == formula


KEYWORDS = {*"GFU", "not", "and", "or", "implies", "always", "eventually", "until"}
KEYWORDS |= {"historically", "once", "since", "abs", "unless", "iff", "xor"}
KEYWORDS |= {"prev", "next", "rise", "fall", "sqrt", "exp", "pow", "min", "max"}
names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}", fullmatch=True).filter(
    lambda name: name not in KEYWORDS
)
numbers = st.floats(allow_nan=False, allow_infinity=False, width=64)
terms = st.recursive(
    st.one_of(names.map(ast.Name), numbers.map(ast.Number)),
    lambda inner: st.one_of(
        inner.map(ast.Neg),
        inner.map(ast.Abs),
        inner.map(ast.Sqrt),
        inner.map(ast.Exp),
        st.builds(ast.Pow, inner, inner),
        st.builds(ast.Extremum, st.sampled_from(["min", "max"]), inner, inner),
        st.builds(ast.Arith, st.sampled_from("+-*/"), inner, inner),
    ),
    max_leaves=4,
)
amounts = st.one_of(st.integers(0, 10**6), names)
bounds = st.one_of(
    st.builds(ast.Bound, amounts),
    st.builds(
        ast.Bound,
        st.one_of(amounts, st.floats(0, 1e6, allow_nan=False)),
        st.sampled_from(sorted(ast.UNITS)),
    ),
)


@st.composite
def intervals(draw):
    lo, hi = draw(bounds), draw(bounds)
    literal = not isinstance(lo.amount, str) and not isinstance(hi.amount, str)
    if literal and lo.unit == hi.unit and lo.amount > hi.amount:
        lo, hi = hi, lo
    return ast.Interval(lo, hi)


maybe_interval = st.one_of(st.none(), intervals())
formulas = st.recursive(
    st.builds(ast.Compare, st.sampled_from(ast.COMPARISONS), terms, terms),
    lambda inner: st.one_of(
        inner.map(ast.Not),
        st.builds(ast.And, inner, inner),
        st.builds(ast.Or, inner, inner),
        st.builds(ast.Implies, inner, inner),
        st.builds(ast.Iff, inner, inner),
        st.builds(ast.Xor, inner, inner),
        *(inner.map(node) for node in ast.SHIFTS),
        *(st.builds(node, inner, maybe_interval) for node in ast.UNARY_TEMPORAL),
        *(st.builds(node, inner, inner, maybe_interval) for node in ast.BINARY_TEMPORAL),
        st.builds(ast.Unless, inner, inner, maybe_interval),
    ),
    max_leaves=6,
)


@settings(max_examples=200, deadline=None)
@given(formulas)
def test_printing_then_parsing_gives_the_same_tree(formula):
    assert parse(str(formula)) == formula


def test_tokens_carry_positions():
    tokens = tokenize("G[0,2s](x>=1)")
    assert [(t.text, t.position) for t in tokens][:6] == [
        ("G", 0),
        ("[", 1),
        ("0", 2),
        (",", 3),
        ("2", 4),
        ("s", 5),
    ]
    assert tokens[-1].kind == "end" and tokens[-1].position == 13
