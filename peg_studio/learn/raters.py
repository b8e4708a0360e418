"""Synthetic raters: Likert ratings of demonstrations from their STL robustness (pilots, tests).

A rater sees how well a demonstration kept each specification (its robustness ``rho``)
and answers on the 1..5 scale: ``3 + 2 tanh(rho) + bias + noise * N(0, 1)``, rounded and
clipped. A careless rater (with probability `attention_fail` per question) answers an
attention check at random instead of reading it. Everything comes from the rater's own
seeded generator: the same seed, the same answers.

Example:
    >>> r = rater(seed=0, bias=0.0, noise=0.0)
    >>> r.rate({"reach_goal": 5.0, "avoid_obstacles": -5.0})
    {'reach_goal': 5, 'avoid_obstacles': 1}
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from peg_studio.errors import ConfigError

__all__ = ["SyntheticRater", "rater"]

LIKERT = (1, 5)
OVERALL = (1, 3)


@dataclass
class SyntheticRater:
    """See the module doc; make one with `rater`."""

    seed: int
    bias: float = 0.0
    """Added to every rating: a lenient (> 0) or a strict (< 0) rater."""
    noise: float = 0.5
    """Standard deviation of the rating's noise, in Likert points."""
    attention_fail: float = 0.0
    """Probability of answering an attention check without reading it."""
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not 0.0 <= self.attention_fail <= 1.0:
            raise ConfigError(
                f"attention_fail is a probability in [0, 1], got {self.attention_fail}"
            )
        if self.noise < 0:
            raise ConfigError(f"noise is a standard deviation >= 0, got {self.noise}")
        self.rng = np.random.default_rng(self.seed)

    def rate(self, robustness: Mapping[str, float]) -> dict[str, int]:
        """A 1..5 rating per spec of one demonstration from its per-spec robustness."""
        return {name: self._likert(3 + 2 * math.tanh(rho)) for name, rho in robustness.items()}

    def overall(self, ratings: Sequence[Mapping[str, int]]) -> int:
        """The batch's overall rating 1..3 from the ratings the rater gave its demonstrations."""
        mean = float(np.mean([value for given in ratings for value in given.values()]))
        low, high = OVERALL
        return int(np.clip(round(1 + (mean - 1) / 2 + self.noise * self.rng.normal()), low, high))

    def priority(self, ratings: Sequence[Mapping[str, int]]) -> list[str]:
        """The specs, most important first: the rater puts first what the batch did worst
        on (what most needs care), ties broken by noise."""
        names = list(ratings[0])
        mean = {n: float(np.mean([given[n] for given in ratings])) for n in names}
        jitter = {n: self.noise * self.rng.normal() * 0.1 for n in names}
        return sorted(names, key=lambda n: mean[n] + jitter[n])

    def attention(self, answer: int) -> int:
        """The answer to an attention check whose right answer is `answer`."""
        if self.rng.random() < self.attention_fail:
            choices = [value for value in range(LIKERT[0], LIKERT[1] + 1) if value != answer]
            return int(self.rng.choice(choices))
        return answer

    def _likert(self, mean: float) -> int:
        low, high = LIKERT
        return int(np.clip(round(mean + self.bias + self.noise * self.rng.normal()), low, high))


def rater(
    seed: int, bias: float = 0.0, noise: float = 0.5, attention_fail: float = 0.0
) -> SyntheticRater:
    """A synthetic rater (see the module doc)."""
    return SyntheticRater(seed=seed, bias=bias, noise=noise, attention_fail=attention_fail)
