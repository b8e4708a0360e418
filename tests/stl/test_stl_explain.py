"""Explanations of a robustness: the deciding comparison and sample, equal to the engine's value."""

from __future__ import annotations

import numpy as np
import pytest
from random_stl import random_formula, random_signals

from peg_studio.errors import SpecError
from peg_studio.stl import ast, explain, parse, robustness


def test_explained_robustness_is_the_engines_on_random_nested_formulas():
    rng = np.random.default_rng(18)
    for _ in range(600):
        formula = random_formula(rng, int(rng.integers(1, 5)))
        signals = random_signals(rng, int(rng.integers(1, 30)))
        expected = float(robustness(formula, signals)[0])
        explanation = explain(formula, signals)
        assert explanation.robustness == expected, formula
        if explanation.atom is None:
            assert np.isinf(expected), formula
            continue
        atom_rho = robustness(explanation.atom, signals)[explanation.sample]
        assert explanation.atom_robustness == atom_rho, formula
        signed = -atom_rho if explanation.negated else atom_rho
        assert signed == expected, formula
        assert explanation.atom in set(ast.walk(formula)), formula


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


def test_an_operator_explanations_do_not_follow_yet_is_named():
    with pytest.raises(SpecError, match=r"explanations are not supported yet for Iff"):
        explain("G(x > 0 iff y > 0)", {"x": [1.0], "y": [2.0]})
