"""Golden tests: one per operator, short traces with the robustness worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from peg_studio.errors import SpecError
from peg_studio.stl import normalize, robustness

INF = math.inf
X = [1.0, 3.0, -2.0, 0.5]  # x > 1 -> [0, 2, -3, -0.5]
Y = [0.0, -1.0, 2.0, 2.0]  # y > 0 -> [0, -1, 2, 2]
# until/since: p holds until just before the witness and fails at it
P_FAILS_AT_WITNESS = {"x": [1.0, 1.0, -5.0], "y": [-1.0, -1.0, 3.0]}
P_FAILS_AT_PAST_WITNESS = {"x": [-5.0, 1.0, 1.0], "y": [3.0, -1.0, -1.0]}

GOLDEN = [
    # predicates: strict and non-strict give the same value
    ("x > 1", {"x": X}, [0, 2, -3, -0.5]),
    ("x >= 1", {"x": X}, [0, 2, -3, -0.5]),
    ("x < 1", {"x": X}, [0, -2, 3, 0.5]),
    ("x <= 1", {"x": X}, [0, -2, 3, 0.5]),
    ("x == 1", {"x": X}, [0, -2, -3, -0.5]),
    ("x != 1", {"x": X}, [0, 2, 3, 0.5]),
    ("x !== 1", {"x": X}, [0, 2, 3, 0.5]),
    ("1 < x", {"x": X}, [0, 2, -3, -0.5]),
    ("x >= y", {"x": X, "y": Y}, [1, 4, -4, -1.5]),
    # arithmetic
    ("2 * x - 1 > 0", {"x": X}, [1, 5, -5, 0]),
    ("x / 2 > 0", {"x": X}, [0.5, 1.5, -1, 0.25]),
    ("abs(x) > 1", {"x": X}, [0, 2, 1, -0.5]),
    ("-x > 0", {"x": X}, [-1, -3, 2, -0.5]),
    ("x - 1 - 1 > 0", {"x": X}, [-1, 1, -4, -1.5]),  # left-associative
    ("x + y * 2 > 0", {"x": X, "y": Y}, [1, 1, 2, 4.5]),
    # boolean
    ("not x > 1", {"x": X}, [0, -2, 3, 0.5]),
    ("!(x > 1)", {"x": X}, [0, -2, 3, 0.5]),
    ("x > 1 and y > 0", {"x": X, "y": Y}, [0, -1, -3, -0.5]),
    ("x > 1 & y > 0", {"x": X, "y": Y}, [0, -1, -3, -0.5]),
    ("x > 1 or y > 0", {"x": X, "y": Y}, [0, 2, 2, 2]),
    ("x > 1 | y > 0", {"x": X, "y": Y}, [0, 2, 2, 2]),
    ("x > 1 implies y > 0", {"x": X, "y": Y}, [0, -1, 3, 2]),
    ("x > 1 -> y > 0", {"x": X, "y": Y}, [0, -1, 3, 2]),
    # unbounded always / eventually: suffix min / max
    ("G(x > 1)", {"x": X}, [-3, -3, -3, -0.5]),
    ("always (x > 1)", {"x": X}, [-3, -3, -3, -0.5]),
    ("F(x > 1)", {"x": X}, [2, 2, -0.5, -0.5]),
    ("eventually (x > 1)", {"x": X}, [2, 2, -0.5, -0.5]),
    # bounded: clipped at the end of the trace, +inf / -inf once the window is empty
    ("G[1,2](x > 1)", {"x": X}, [-3, -3, -0.5, INF]),
    ("always[1:2](x > 1)", {"x": X}, [-3, -3, -0.5, INF]),
    ("F[1,2](x > 1)", {"x": X}, [2, -0.5, -0.5, -INF]),
    ("G[0,0](x > 1)", {"x": X}, [0, 2, -3, -0.5]),
    ("G[0,100](x > 1)", {"x": X}, [-3, -3, -3, -0.5]),
    ("G[5,9](x > 1)", {"x": X}, [INF, INF, INF, INF]),
    ("F[5,9](x > 1)", {"x": X}, [-INF, -INF, -INF, -INF]),
    ("G[1,2](F[1,1](x > 1))", {"x": X}, [-3, -INF, -INF, INF]),
    # until: p is required before the witness, not at it
    ("x > 0 U y > 0", P_FAILS_AT_WITNESS, [1, 1, 3]),
    ("x > 0 until y > 0", P_FAILS_AT_WITNESS, [1, 1, 3]),
    ("x > 0 U[1,2] y > 0", P_FAILS_AT_WITNESS, [1, 1, -INF]),
    ("x > 0 U[0,0] y > 0", P_FAILS_AT_WITNESS, [-1, -1, 3]),
    ("x > 0 U[0,1] y > 0", P_FAILS_AT_WITNESS, [-1, 1, 3]),
    ("x > 0 U[4,9] y > 0", P_FAILS_AT_WITNESS, [-INF, -INF, -INF]),
    ("x > 1 U y > 0", {"x": X, "y": Y}, [0, 2, 2, 2]),
    # past operators
    ("once[1,2](x > 1)", {"x": X}, [-INF, 0, 2, 2]),
    ("historically[1,2](x > 1)", {"x": X}, [INF, 0, 0, -3]),
    ("once (x > 1)", {"x": X}, [0, 2, 2, 2]),
    ("historically (x > 1)", {"x": X}, [0, 0, -3, -3]),
    ("x > 0 since y > 0", P_FAILS_AT_PAST_WITNESS, [3, 1, 1]),
    ("x > 0 since[1,2] y > 0", P_FAILS_AT_PAST_WITNESS, [-INF, 1, 1]),
    # one-sample shifts: prev is +inf at the first sample, next at the last
    ("prev (x > 1)", {"x": X}, [INF, 0, 2, -3]),
    ("next (x > 1)", {"x": X}, [2, -3, -0.5, INF]),
    ("next next (x > 1)", {"x": X}, [-3, -0.5, INF, INF]),
    ("prev next (x > 1)", {"x": X}, [INF, 2, -3, -0.5]),
    # rise: min(-p[t-1], p[t]), p at the first sample; fall: min(p[t-1], -p[t]), -p first
    ("rise (x > 1)", {"x": X}, [0, 0, -3, -0.5]),
    ("fall (x > 1)", {"x": X}, [0, -2, 2, -3]),
    ("rise (y > 0)", {"y": Y}, [0, -1, 1, -2]),
    ("fall (y > 0)", {"y": Y}, [0, 0, -2, -2]),
    # iff / xor between formulas: -|p - q| / |p - q|
    ("x > 1 iff y > 0", {"x": X, "y": Y}, [0, -3, -5, -2.5]),
    ("x > 1 <-> y > 0", {"x": X, "y": Y}, [0, -3, -5, -2.5]),
    ("x > 1 xor y > 0", {"x": X, "y": Y}, [0, 3, 5, 2.5]),
    # two equal infinities are 0 apart (rtamt's inf - inf is NaN)
    ("G[5,9](x > 1) iff G[5,9](y > 0)", {"x": X, "y": Y}, [0, 0, 0, 0]),
    ("G[5,9](x > 1) xor F[5,9](y > 0)", {"x": X, "y": Y}, [INF, INF, INF, INF]),
    # unless (weak until): G[0,b] p or p U[a,b] q; unbounded G p or p U q
    ("x > 1 unless y > 0", {"x": X, "y": Y}, [0, 2, 2, 2]),
    ("x > 0 unless y > 5", {"x": [1.0, 2.0, 3.0], "y": [0.0, 0.0, 0.0]}, [1, 2, 3]),
    ("x > 0 U y > 5", {"x": [1.0, 2.0, 3.0], "y": [0.0, 0.0, 0.0]}, [-5, -5, -5]),
    ("x > 1 unless[0,2] y > 0", {"x": X, "y": Y}, [0, 2, 2, 2]),
    ("x > 1 unless[1,2] y > 0", {"x": X, "y": Y}, [0, 2, -3, -0.5]),
    ("x > 0 unless[0,1] y > 5", {"x": [1.0, 2.0, 3.0], "y": [0.0, 0.0, 0.0]}, [1, 2, 3]),
    ("x > 0 unless[4,9] y > 5", {"x": [1.0, 2.0, 3.0], "y": [0.0, 0.0, 0.0]}, [1, 2, 3]),
    # functions in terms
    ("sqrt(x) > 1", {"x": [4.0, 0.25, 0.0]}, [1, -0.5, -1]),
    ("exp(x) > 1", {"x": [0.0, -INF, INF]}, [0, -1, INF]),
    ("pow(x, 2) > 1", {"x": [3.0, -2.0, 0.5]}, [8, 3, -0.75]),
    ("pow(2, x) > 1", {"x": [3.0, -1.0, 0.0]}, [7, -0.5, 0]),
    ("min(x, y) > 0", {"x": X, "y": Y}, [0, -1, -2, 0.5]),
    ("max(x, y, 1) > 1", {"x": X, "y": Y}, [0, 2, 1, 1]),
    ("sqrt(pow(x, 2) + pow(y, 2)) < 5", {"x": [3.0, 0.0], "y": [4.0, -2.0]}, [0, 3]),
    # named constants in comparisons and bounds
    ("F[0, T](x > c)", {"x": X}, [3, 3, 0.5, 0.5]),
    # infinite signal values
    ("G(x > 1)", {"x": [INF, 1.0]}, [0, 0]),
    ("x > 1 or x < 1", {"x": [-INF, 1.0]}, [INF, 0]),
]


@pytest.mark.parametrize(("formula", "signals", "expected"), GOLDEN, ids=[g[0] for g in GOLDEN])
def test_golden(formula, signals, expected):
    result = robustness(formula, signals, params={"T": 1, "c": 0})
    assert result.dtype == np.float64
    assert result.tolist() == expected


def test_bounds_with_units_are_divided_by_dt():
    assert robustness("G[0s, 0.2s](x > 1)", {"x": X}, dt=0.1).tolist() == [-3, -3, -3, -0.5]
    assert robustness("F[100ms, 200ms](x > 1)", {"x": X}, dt=0.1).tolist() == [
        2,
        -0.5,
        -0.5,
        -INF,
    ]
    assert robustness("G[0, 0.3s](x > 1)", {"x": X}, dt=0.1).tolist() == [-3, -3, -3, -0.5]


@pytest.mark.parametrize(
    ("formula", "dt", "message"),
    [
        ("G[0s, 0.2s](x > 1)", None, "pass dt"),
        ("G[0s, 0.2s](x > 1)", 0.15, "whole sample"),
        ("G[0s, 1s](x > 1)", -1.0, "positive"),
    ],
)
def test_bounds_with_units_need_a_fitting_dt(formula, dt, message):
    with pytest.raises(SpecError, match=message):
        robustness(formula, {"x": X}, dt=dt)


@pytest.mark.parametrize("term", ["sqrt(x - 1)", "pow(x - 1, 0.5)"])
def test_a_function_outside_its_domain_names_the_sample(term):
    with pytest.raises(SpecError, match=r"sample 2: an arithmetic term is undefined.*sqrt"):
        robustness(f"{term} > 0", {"x": X})


def test_one_sample_trace():
    signals = {"x": [2.0], "y": [-1.0]}
    assert robustness("G[0,3](x > 1)", signals).tolist() == [1]
    assert robustness("F[1,2](x > 1)", signals).tolist() == [-INF]
    assert robustness("x > 1 U y > 0", signals).tolist() == [-1]
    assert robustness("x > 1 U[0,5] y > 0", signals).tolist() == [-1]
    assert robustness("once[0,2](x > 1) and historically (y < 0)", signals).tolist() == [1]
    assert robustness("prev (x > 1)", signals).tolist() == [INF]
    assert robustness("next (x > 1)", signals).tolist() == [INF]
    assert robustness("rise (x > 1) and fall (y > 0)", signals).tolist() == [1]
    assert robustness("x > 1 unless[0, 3] y > 0", signals).tolist() == [1]


def test_formula_without_signals_has_the_trace_length():
    assert robustness("2 > 1", {"x": X}).tolist() == [1, 1, 1, 1]
    assert robustness("G[1,1](2 > 1)", {"x": X}).tolist() == [1, 1, 1, INF]


def test_normalize_maps_infinities_to_plus_minus_one():
    assert normalize(INF) == 1.0
    assert normalize(-INF) == -1.0
    assert normalize(0.5, scale=0.5) == pytest.approx(math.tanh(1.0))
    np.testing.assert_allclose(normalize(np.array([-INF, 0.0, 2.0]), 2.0), [-1, 0, math.tanh(1)])
    with pytest.raises(SpecError, match="positive"):
        normalize(1.0, scale=0.0)
