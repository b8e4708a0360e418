"""Learned car reward: LfD-STL ramp rewards on demonstration states, spread by
Gaussian sampling and regressed by a small MLP (docs/method.md §4.3).

Each demonstration state gets its ramp reward `r_i * (t + 1) / L`; each state,
in features normalized to [0, 1] by the workspace, is the mean of
`N(s, sigma^2 I)` from which `k` samples are drawn with reward
`r(s) * exp(-|s' - s|^2 / (2 sigma^2))`. An MLP (2 x 200 ReLU) regresses the
reward from the features with MSE and Adam on standardized inputs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn.car_reward_model import CarRewardModel, build_network
from peg_studio.learn.rewards import ramp
from peg_studio.progress import ProgressCallback, report
from peg_studio.sim.canvas import WorldBounds, world_bounds

if TYPE_CHECKING:
    from peg_studio.session import Session
    from peg_studio.tasks import Task

    Demonstration = Session | Mapping[str, NDArray[np.float64]]
    """A recorded session, or its signals: name -> one float per step."""

__all__ = [
    "DEFAULT_FEATURES",
    "GOAL_STATE_COPIES",
    "RewardFitConfig",
    "demo_signals",
    "feature_ranges",
    "fit_car_reward",
    "gaussian_reward_samples",
    "goal_states",
    "scale_scores",
]

DEFAULT_FEATURES: tuple[str, ...] = ("x", "y")
SCORE_SCALINGS = ("minmax", "none")


@dataclass(frozen=True)
class RewardFitConfig:
    """How the reward targets are sampled and the regressor trained.

    `sigma` is in normalized feature units (the workspace is [0, 1] per axis).
    The default 0.1 is ours: with the paper's 0.03 the reward is a 2 m-wide
    corridor and PPO parked short of the goal (0 % in the measured run); with
    0.1 PPO reached the goal in 100 % of 100 test episodes on each of seeds 0-4
    (docs/results/car.md).

    `background_samples` (ours, off by default): that many uniform points
    farther than `background_clearance * sigma` from every demonstration state
    get reward 0, pinning the regressor to 0 away from the demonstrations as the
    grid rewards are (None = as many as there are demonstration states). On the
    car task this turned the reward into a narrow ridge with valleys beside it,
    and PPO stopped wherever the ridge curved; without them the regressor
    extrapolates smoothly and slopes towards the demonstrations.

    `score_scaling="minmax"` (ours, off by default) maps the scores affinely
    onto [-1, 1] before the ramps, keeping their ranking, so that the worst
    drives repel rather than attract (a graph can weigh highest a spec that
    every drive satisfies, so a drive into an obstacle can still score > 0).
    On the car task the bad drives start like the good ones and the scaled
    reward made the start region repel; "none" uses the scores as given.
    """

    features: tuple[str, ...] = DEFAULT_FEATURES
    sigma: float = 0.1
    samples_per_state: int = 20
    background_samples: int | None = 0
    background_clearance: float = 3.0
    score_scaling: str = "none"
    hidden: tuple[int, ...] = (200, 200)
    epochs: int = 10
    batch_size: int = 512
    learning_rate: float = 3e-3

    def __post_init__(self) -> None:
        if not self.features:
            raise ConfigError("reward features are empty; give at least one signal name, e.g. x")
        if not self.sigma > 0:
            raise ConfigError(f"sigma must be > 0, got {self.sigma}")
        for name in ("samples_per_state", "epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.score_scaling not in SCORE_SCALINGS:
            raise ConfigError(
                f"unknown score_scaling {self.score_scaling!r}; valid: {', '.join(SCORE_SCALINGS)}"
            )
        if not self.hidden or min(self.hidden) < 1:
            raise ConfigError(f"hidden layer sizes must be >= 1, got {self.hidden}")


def demo_signals(demo: Demonstration) -> Mapping[str, NDArray[np.float64]]:
    """The per-step signals of a demonstration: a `Session` or a mapping of arrays."""
    signals = getattr(demo, "signals", demo)
    if not isinstance(signals, Mapping):
        raise PegError(
            f"a demonstration must be a session or a mapping of signal arrays, "
            f"got {type(demo).__name__}"
        )
    return signals


def feature_ranges(
    task: Task, features: Sequence[str], demos: Sequence[Demonstration] = ()
) -> dict[str, tuple[float, float]]:
    """[low, high] per feature for normalization to [0, 1].

    x and y come from the workspace (`world_bounds` of the task's env), theta
    is an angle in [-pi, pi]; any other feature uses the range seen in the
    demonstrations (ours).
    """
    bounds = _world_bounds(task)
    ranges: dict[str, tuple[float, float]] = {}
    for name in features:
        if name == "x":
            ranges[name] = (bounds[0], bounds[2])
        elif name == "y":
            ranges[name] = (bounds[1], bounds[3])
        elif name == "theta":
            ranges[name] = (-math.pi, math.pi)
        else:
            values = np.concatenate([np.asarray(demo_signals(d)[name], dtype=float) for d in demos])
            low, high = float(values.min()), float(values.max())
            ranges[name] = (low, high if high > low else low + 1.0)
    return ranges


def _world_bounds(task: Task) -> WorldBounds:
    env = task.make_env()
    try:
        return world_bounds(env)
    finally:
        env.close()


def gaussian_reward_samples(
    states: NDArray[np.float64],
    rewards: NDArray[np.float64],
    *,
    sigma: float,
    samples_per_state: int,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """`k` samples of `N(s, sigma^2 I)` per state, each with `r(s) exp(-|s'-s|^2 / 2 sigma^2)`.

    Returns inputs of shape (n * k, d) and targets of shape (n * k,).

    >>> x, y = gaussian_reward_samples(np.zeros((2, 2)), np.array([1.0, -1.0]),
    ...     sigma=0.1, samples_per_state=3, rng=np.random.default_rng(0))
    >>> x.shape, y.shape, bool(np.all(y[:3] > 0) and np.all(y[3:] < 0))
    ((6, 2), (6,), True)
    """
    offsets = rng.normal(0.0, sigma, size=(len(states), samples_per_state, states.shape[1]))
    decay = np.exp(-np.sum(offsets**2, axis=2) / (2.0 * sigma**2))
    inputs = (states[:, None, :] + offsets).reshape(-1, states.shape[1])
    targets = (rewards[:, None] * decay).reshape(-1)
    return inputs, targets


def _background_points(
    states: NDArray[np.float64], count: int, clearance: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Uniform points in [0, 1]^d that lie farther than `clearance` from every state."""
    candidates = rng.uniform(0.0, 1.0, size=(count, states.shape[1]))
    keep = np.ones(count, dtype=bool)
    for start in range(0, count, 512):
        chunk = candidates[start : start + 512]
        squared = np.sum((chunk[:, None, :] - states[None, :, :]) ** 2, axis=2)
        keep[start : start + 512] = squared.min(axis=1) > clearance**2
    return candidates[keep]


def scale_scores(scores: NDArray[np.float64], scaling: str) -> NDArray[np.float64]:
    """The scores the ramps use (see `RewardFitConfig.score_scaling`); equal scores stay.

    >>> scale_scores(np.array([0.9, 0.8, 0.3]), "minmax").round(3).tolist()
    [1.0, 0.667, -1.0]
    """
    spread = float(np.max(scores) - np.min(scores)) if len(scores) else 0.0
    if scaling == "none" or spread <= 1e-12:
        return scores
    return 2.0 * (scores - np.min(scores)) / spread - 1.0


GOAL_STATE_COPIES = 20
"""How many times the car's fit (`goal_states`) adds each goal-reaching drive's final state
at the best score: without them the fitted reward peaked 2-3 m short of the goal, where
PPO's policy on the rolling car came to a stop (docs/results/car.md)."""


def goal_states(
    sessions: Sequence[Session],
    features: Sequence[str] = DEFAULT_FEATURES,
    copies: int = GOAL_STATE_COPIES,
) -> dict[str, NDArray[np.float64]] | None:
    """`fit_car_reward`'s `top_states` from the drives: the final state of every drive that
    reached its goal, `copies` times each; None when none did."""
    finals = [session for session in sessions if session.outcome == "goal_reached"]
    if not finals:
        return None
    return {
        name: np.repeat([float(session.signals[name][-1]) for session in finals], copies)
        for name in features
    }


def fit_car_reward(
    demos: Sequence[Demonstration],
    scores: Sequence[float] | NDArray[np.float64],
    task: Task,
    *,
    seed: int,
    progress: ProgressCallback | None = None,
    config: RewardFitConfig | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    top_states: Mapping[str, NDArray[np.float64]] | None = None,
) -> CarRewardModel:
    """Fit the car reward model to ranked demonstrations.

    Parameters
    ----------
    demos : sessions or mappings from signal name to a 1-D array (one per step).
    scores : one score per demonstration (`demo_scores` of the performance graph).
    task : the `Task`; its workspace normalizes x and y.
    seed : seeds the sampling, the network's initialization and the batch order.
    progress : `progress(done, total, message)`, one call per epoch; False cancels.
    config : sampling and training settings (`RewardFitConfig`).
    ranges : overrides `feature_ranges` for normalization.
    top_states : extra states (signal name -> one float per state) whose reward is the
        highest ramp reward (the best score), sampled like the demonstrations' states
        (ours; None adds none). The robot passes its goal-reaching drives' final states:
        the ramps alone rated the goal below a ridge 0.5-1 m short of it, where the
        Gaussian samples of the goal's few states thin out (docs/results/robot.md); the
        car's recipe and experiment pass `goal_states` (docs/results/car.md).

    Raises
    ------
    PegError : no demonstrations, scores not one per demonstration, a missing feature.
    Cancelled : the progress callback returned False.
    """
    import torch

    config = config or RewardFitConfig()
    scores = np.asarray(scores, dtype=float).reshape(-1)
    if len(demos) == 0:
        raise PegError("no demonstrations to fit a car reward to; record or pass at least one")
    if len(scores) != len(demos):
        raise PegError(f"got {len(scores)} scores for {len(demos)} demonstrations; give one each")
    signal_sets = [demo_signals(d) for d in demos]
    for index, signals in enumerate(signal_sets):
        missing = [name for name in config.features if name not in signals]
        if missing:
            raise PegError(
                f"demonstration {index} has no signal {missing[0]!r} (reward feature); "
                f"its signals are {', '.join(sorted(signals))}"
            )
    started = time.perf_counter()
    rng = np.random.default_rng(seed)
    feature_range = dict(ranges) if ranges else feature_ranges(task, config.features, signal_sets)
    low = np.array([feature_range[n][0] for n in config.features], dtype=float)
    high = np.array([feature_range[n][1] for n in config.features], dtype=float)

    raw_states = [
        np.column_stack([np.asarray(s[n], dtype=float) for n in config.features])
        for s in signal_sets
    ]
    states = (np.concatenate(raw_states) - low) / (high - low)
    ramp_scores = scale_scores(scores, config.score_scaling)
    state_rewards = np.concatenate(
        [ramp(float(score), len(raw)) for score, raw in zip(ramp_scores, raw_states, strict=True)]
    )
    top_count = 0
    if top_states is not None:
        missing = [name for name in config.features if name not in top_states]
        if missing:
            raise PegError(
                f"top_states has no signal {missing[0]!r}; give one array per reward feature"
            )
        top = np.column_stack([np.asarray(top_states[n], dtype=float) for n in config.features])
        top_count = len(top)
        states = np.concatenate([states, (top - low) / (high - low)])
        state_rewards = np.concatenate([state_rewards, np.full(top_count, np.max(ramp_scores))])
    inputs, targets = gaussian_reward_samples(
        states,
        state_rewards,
        sigma=config.sigma,
        samples_per_state=config.samples_per_state,
        rng=rng,
    )
    background_count = (
        len(states) if config.background_samples is None else config.background_samples
    )
    if background_count:
        background = _background_points(
            states, background_count, config.background_clearance * config.sigma, rng
        )
        inputs = np.concatenate([inputs, background])
        targets = np.concatenate([targets, np.zeros(len(background))])

    mean = inputs.mean(axis=0)
    std = inputs.std(axis=0)
    std[std < 1e-12] = 1.0
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        network = build_network(len(config.features), config.hidden)
    x = torch.as_tensor((inputs - mean) / std, dtype=torch.float32)
    y = torch.as_tensor(targets, dtype=torch.float32).unsqueeze(1)
    optimizer = torch.optim.Adam(network.parameters(), lr=config.learning_rate)
    loss_fn = torch.nn.MSELoss()
    loss_value = float("nan")
    for epoch in range(config.epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        total = 0.0
        for start in range(0, len(x), config.batch_size):
            batch = order[start : start + config.batch_size]
            optimizer.zero_grad()
            loss = loss_fn(network(x[batch]), y[batch])
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(batch)
        loss_value = total / len(x)
        report(progress, epoch + 1, config.epochs, f"reward fit, mse {loss_value:.2e}")
    network.eval()
    fit_info = {
        "seed": int(seed),
        "demos": len(demos),
        "states": len(states),
        "samples": len(inputs),
        "scores": [float(s) for s in scores],
        "score_scaling": config.score_scaling,
        "ramp_scores": [float(s) for s in ramp_scores],
        "sigma": config.sigma,
        "samples_per_state": config.samples_per_state,
        "background_samples": int(len(inputs) - len(states) * config.samples_per_state),
        "epochs": config.epochs,
        "batch_size": config.batch_size,
        "learning_rate": config.learning_rate,
        "final_mse": loss_value,
        "seconds": time.perf_counter() - started,
    }
    if top_states is not None:
        fit_info["top_states"] = top_count
    return CarRewardModel(
        features=tuple(config.features),
        low=low,
        high=high,
        input_mean=mean,
        input_std=std,
        hidden=tuple(config.hidden),
        network=network,
        fit_info=fit_info,
    )
