"""Synthetic raters: ratings follow robustness, bias and noise are the rater's, attention fails."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.learn.raters import SyntheticRater, rater_panel


def test_clear_satisfaction_rates_5_clear_violation_1_and_ratings_stay_on_the_scale():
    rater = SyntheticRater(seed=1, bias=0.0, noise=0.0, attention_fail=0.0)
    assert rater.rate([5.0, -5.0, 0.0]) == [5, 1, 3]
    noisy = SyntheticRater(seed=1, bias=3.0, noise=5.0, attention_fail=0.0)
    ratings = np.array([noisy.rate([0.0, 1.0, -1.0]) for _ in range(200)])
    assert ratings.min() >= 1 and ratings.max() <= 5


def test_scales_normalize_the_robustness_per_spec():
    rater = SyntheticRater(seed=0, bias=0.0, noise=0.0, attention_fail=0.0)
    assert rater.rate([0.3, 0.3], scales=[0.1, 10.0]) == [5, 3]
    with pytest.raises(ConfigError, match="scale"):
        rater.rate([0.3, 0.3], scales=[1.0])


def test_a_lenient_rater_rates_higher_and_a_noisy_one_spreads_more():
    lenient = SyntheticRater(seed=2, bias=1.0, noise=0.2, attention_fail=0.0)
    strict = SyntheticRater(seed=2, bias=-1.0, noise=0.2, attention_fail=0.0)
    careless = SyntheticRater(seed=2, bias=0.0, noise=1.5, attention_fail=0.0)
    careful = SyntheticRater(seed=2, bias=0.0, noise=0.1, attention_fail=0.0)

    def many(rater):
        return np.array([rater.rate([0.2])[0] for _ in range(300)])

    assert many(lenient).mean() > many(strict).mean() + 1.0
    assert many(careless).std() > 2 * many(careful).std()


def test_attention_checks_fail_at_the_raters_rate_and_the_same_seed_repeats():
    panel = rater_panel(2000, seed=3, attention_fail=0.1)
    failed = sum(not rater.passes_attention_check() for rater in panel)
    assert 140 <= failed <= 260
    first = [r.rate([0.5, -0.5]) for r in rater_panel(20, seed=4)]
    again = [r.rate([0.5, -0.5]) for r in rater_panel(20, seed=4)]
    assert first == again and first != [r.rate([0.5, -0.5]) for r in rater_panel(20, seed=5)]


def test_bad_settings_name_the_problem():
    with pytest.raises(ConfigError, match="attention_fail"):
        SyntheticRater(seed=0, bias=0.0, noise=0.1, attention_fail=1.5)
    with pytest.raises(ConfigError, match="raters"):
        rater_panel(-1, seed=0)
