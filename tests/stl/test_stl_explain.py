"""Explanations of a robustness: the deciding comparison and sample, equal to the engine's value."""

from __future__ import annotations

import numpy as np
import pytest
from random_stl import random_formula, random_signals

from peg_studio.errors import SpecError
from peg_studio.stl import ast, explain, parse, robustness


def deciding_value(explanation, formula, signals, sample):
    """The value the explanation says decides `formula` at `sample`, checked part by part."""
    if explanation.pair is not None:
        assert explanation.sample is not None and explanation.pair in set(ast.walk(formula))
        sides = []
        pair_sides = (explanation.pair.left, explanation.pair.right)
        for part, side in zip(explanation.parts, pair_sides, strict=True):
            assert part.robustness == robustness(side, signals)[explanation.sample]
            assert deciding_value(part, side, signals, explanation.sample) == part.robustness
            sides.append(part.robustness)
        with np.errstate(invalid="ignore"):
            distance = abs(sides[0] - sides[1])
        distance = 0.0 if np.isnan(distance) else distance  # two equal infinities
        value = -distance if isinstance(explanation.pair, ast.Iff) else distance
    elif explanation.atom is None:
        return explanation.robustness  # no sample decides: an empty window's +-inf
    else:
        assert explanation.atom in set(ast.walk(formula))
        value = robustness(explanation.atom, signals)[explanation.sample]
        assert explanation.atom_robustness == value
    return -value if explanation.negated else value


def test_explained_robustness_is_the_engines_on_random_formulas_of_the_whole_grammar():
    rng = np.random.default_rng(18)
    kinds = set()
    for _ in range(800):
        formula = random_formula(rng, int(rng.integers(1, 5)))
        signals = random_signals(rng, int(rng.integers(1, 30)))
        expected = float(robustness(formula, signals)[0])
        explanation = explain(formula, signals)
        assert explanation.robustness == expected, formula
        if explanation.atom is None and explanation.pair is None:
            assert np.isinf(expected), formula
        assert deciding_value(explanation, formula, signals, 0) == expected, formula
        kinds.update(type(node).__name__ for node in ast.walk(formula))
    assert {"Iff", "Xor", "Prev", "Next", "Rise", "Fall", "Unless"} <= kinds


def test_always_is_decided_by_its_worst_sample():
    explanation = explain(
        "G(d_obs >= 3) and F(d_goal < 1)",
        {"d_obs": [5.0, 4.0, 2.31, 2.8, 6.0], "d_goal": [9.0, 5.0, 3.0, 0.5, 0.2]},
        dt=2.1,
    )
    assert explanation.sample == 2
    assert explanation.time == pytest.approx(4.2)
    assert explanation.values == (("d_obs", 2.31),)
    assert explanation.text("avoid_obstacles") == (
        "avoid_obstacles violated at 4.2 s: d_obs = 2.31 < 3"
    )


def test_nested_formula_names_the_sample_inside_the_inner_window():
    # the request at sample 1 is answered at 3, too late for F[0,1]: q at sample 2 decides
    signals = {"p": [0.0, 2.0, 0.0, 0.0], "q": [0.0, -1.0, -0.5, 1.0]}
    explanation = explain(parse("G(p > 0.5 -> F[0,1] q > 0)"), signals)
    assert explanation.robustness == -0.5
    assert (str(explanation.atom), explanation.sample) == ("(q > 0)", 2)
    assert explanation.text() == "violated at sample 2: q = -0.5 < 0"


def test_until_names_the_premise_that_breaks_before_the_witness():
    signals = {"p": [1.0, 0.2, 1.0, 1.0], "q": [-1.0, -1.0, -1.0, 2.0]}
    explanation = explain("(p > 0) U (q > 0)", signals)
    assert (str(explanation.atom), explanation.sample, explanation.robustness) == (
        "(p > 0)",
        1,
        0.2,
    )


def test_negation_flips_the_sign_of_the_atom():
    explanation = explain("not F(x > 2)", {"x": [1.0, 3.0, 2.5]})
    assert explanation.robustness == -1.0
    assert (explanation.sample, explanation.atom_robustness, explanation.negated) == (1, 1.0, True)


def test_window_past_the_end_has_no_deciding_sample():
    explanation = explain("F[5,9](x > 0)", {"x": [1.0, 2.0]})
    assert explanation.robustness == -np.inf
    assert explanation.atom is None and explanation.sample is None
    assert "no sample" in explanation.text()


def test_params_are_not_listed_as_signal_values():
    explanation = explain("G(x < limit)", {"x": [1.0, 4.0]}, params={"limit": 3})
    assert explanation.values == (("x", 4.0),)
    assert explanation.reason() == "x = 4 > limit = 3"


def test_bad_trace_is_refused_as_robustness_refuses_it():
    with pytest.raises(SpecError, match="unknown signal 'y'"):
        explain("G(y > 0)", {"x": [1.0]})


def test_iff_is_decided_by_both_sides_at_one_sample():
    signals = {"x": [1.0, 3.0, 0.5], "y": [0.0, -2.0, 1.0]}
    explanation = explain("G(x > 0 iff y > 0)", signals, dt=0.5)
    assert (explanation.robustness, explanation.sample) == (-5.0, 1)  # -|3 - -2|
    assert str(explanation.pair) == "((x > 0) iff (y > 0))"
    assert [part.robustness for part in explanation.parts] == [3.0, -2.0]
    assert explanation.text() == "violated at 0.5 s: x = 3 > 0 at 0.5 s iff y = -2 < 0 at 0.5 s"
    assert explanation.as_json()["pair"] == "((x > 0) iff (y > 0))"


def test_rise_is_decided_by_the_sample_before_when_it_already_held():
    explanation = explain("F[1,2] rise(x > 0)", {"x": [0.0, 2.0, 3.0, 1.0]})
    # rise at 1: min(-(0 - 0), 2) = 0, at 2: min(-2, 3) = -2; the max is at 1, from sample 0
    assert (explanation.robustness, explanation.sample, explanation.negated) == (0.0, 0, True)


def test_unless_holding_left_throughout_is_decided_by_its_worst_left_sample():
    explanation = explain("(x > 0) unless[0,2] (y > 0)", {"x": [1.0, 0.5, 2.0], "y": [-1.0] * 3})
    assert (str(explanation.atom), explanation.sample, explanation.robustness) == (
        "(x > 0)",
        1,
        0.5,
    )
