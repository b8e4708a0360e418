"""Synthetic raters: how people might rate a demonstration per specification on a Likert scale.

A rater maps each spec's normalized robustness `z = tanh(rho / scale)` in
[-1, 1] to a rating `round(3 + 2 z + bias + noise * N(0, 1))` clipped to 1..5:
a demonstration that clearly satisfies a spec gets 5, one that clearly breaks
it 1. Its bias (a lenient or strict rater) and noise (an attentive or careless
one) are its own; it fails an attention check with probability
`attention_fail`, as some survey respondents do, and is then excluded (ours:
the model behind the highway survey analog, docs/results/highway.md).

>>> rater = SyntheticRater(seed=0, bias=0.0, noise=0.0, attention_fail=0.0)
>>> rater.rate([10.0, 0.0, -10.0])
[5, 3, 1]
>>> rater.passes_attention_check()
True
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.learn.ratings import LIKERT_RANGE

__all__ = ["SyntheticRater", "rater_panel"]


class SyntheticRater:
    """One rater: `rate(robustness)` gives a Likert rating per spec; seeded, so reproducible."""

    def __init__(self, seed: int, bias: float, noise: float, attention_fail: float) -> None:
        if noise < 0 or not 0 <= attention_fail <= 1:
            raise ConfigError(
                f"a rater needs noise >= 0 and attention_fail in [0, 1], got {noise}, "
                f"{attention_fail}"
            )
        self.seed = seed
        self.bias = float(bias)
        self.noise = float(noise)
        self.attention_fail = float(attention_fail)
        self._rng = np.random.default_rng(seed)

    def rate(self, robustness: Sequence[float], scales: Sequence[float] | None = None) -> list[int]:
        """Likert ratings (1..5) of one demonstration, one per spec, from its robustness."""
        rho = np.asarray(robustness, dtype=float)
        scale = np.ones_like(rho) if scales is None else np.asarray(scales, dtype=float)
        if rho.shape != scale.shape or np.any(scale <= 0):
            raise ConfigError("give one positive scale per spec's robustness")
        z = np.tanh(rho / scale)
        low, high = LIKERT_RANGE
        middle, half = (low + high) / 2, (high - low) / 2
        raw = middle + half * z + self.bias + self.noise * self._rng.standard_normal(len(z))
        return [int(v) for v in np.clip(np.rint(raw), low, high)]

    def passes_attention_check(self) -> bool:
        """Whether the rater answers the survey's attention check correctly."""
        return bool(self._rng.random() >= self.attention_fail)


def rater_panel(
    count: int,
    seed: int,
    *,
    bias_std: float = 0.4,
    noise_range: tuple[float, float] = (0.3, 0.9),
    attention_fail: float = 0.05,
) -> list[SyntheticRater]:
    """`count` raters with biases ~ N(0, bias_std^2) and noises uniform in `noise_range`;
    rater i is seeded from `seed` and i."""
    if count < 0:
        raise ConfigError(f"the number of raters must be >= 0, got {count}")
    rng = np.random.default_rng(seed)
    return [
        SyntheticRater(
            seed=int(rng.integers(2**31 - 1)),
            bias=float(rng.normal(0.0, bias_std)),
            noise=float(rng.uniform(*noise_range)),
            attention_fail=attention_fail,
        )
        for _ in range(count)
    ]
