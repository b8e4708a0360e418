"""Modified Double Q-learning (van Hasselt 2010) on per-state rewards, as LfD-STL uses it.

Two changes to the textbook learner (docs/method.md §5.1): an episode ends on a
hard-spec violation (entering an obstacle, which costs `-penalty`), on the
goal, or at a step cap; and the reward is reshaped so that the learner cannot
farm demonstration rewards by circling. How the state rewards R are paid:

- `"progress"` (default, *ours*): `R(s') - R(s)` on every step, the progress
  in demonstration reward, as the car's PPO reward does. Circling earns
  nothing (with discounting, less than nothing), and the steps along a
  demonstration pay their ramp increments. An obstacle is worth `penalty`
  less than the worst state, so a violation also takes back the progress
  made: the return of an episode is (nearly, with gamma close to 1) the
  reward of the state it ends in, and the learner weighs the risk of an
  obstacle against the whole reward of the goal, not against one step's.
- `"first_visit"` (the paper's learner): `R(s')` on the first visit of s'
  in an episode, 0 after. The Q table cannot see which states were visited,
  so bootstrapped values around the goal inflate and the greedy policy can
  loop there; measured weaker and far less stable (docs/results/grid.md).
- `"every_visit"`: `R(s')` on every entry, the textbook use of a state reward;
  the IRL baselines' rewards are paid this way.

Potential-based shaping with the same rewards (`gamma * R(s') - R(s)`, Ng et
al. 1999) was measured too and dropped: being policy-invariant, it leaves
"never touch an obstacle" as the only objective, and the learner hovers.

Three changes to how it learns, *ours, measured* on grids up to 15x15 and
slips up to 0.4 (docs/results/grid.md): a learning rate per state-action
pair that falls with its visits, each episode's steps replayed backwards
once it ends (the reward at its end reaches its first steps in one
episode), and episodes that start from a state a demonstration visited
(`start_states`) as often as from the start.

And one change to what it returns, *ours, measured*: the tables are planned
at the end on the model the learner's own episodes estimate
(`plan_on_experience`, certainty equivalence as in Dyna, Sutton 1990). The
learner still reads nothing of the true model: it counts the transitions it
experienced and what they paid, and runs value iteration over those counts.
That removes what the learning rate's floor leaves behind, stale values in
two-cell loops that the greedy policy then follows; an episode cut off at the
step cap counts there as a violation at its last step, since the task was not
done (a policy that hovers beside the goal fails it).
"""

from __future__ import annotations

import json
import math
from array import array
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.learn.rl.model import TabularModel
from peg_studio.progress import ProgressCallback, report

__all__ = [
    "REWARD_MODES",
    "DoubleQConfig",
    "QPolicy",
    "default_episodes",
    "default_max_steps",
    "train_double_q",
]

REWARD_MODES = ("progress", "first_visit", "every_visit")
RewardMode = Literal["progress", "first_visit", "every_visit"]


def default_max_steps(n_states: int) -> int:
    """The step cap when none is given: eight times the side of a square grid, at least 50."""
    return max(50, 8 * math.isqrt(n_states))


def default_episodes(n_states: int) -> int:
    """Training episodes when none are given: 50 per state, at least 1000 (tuned on the grids)."""
    return max(1000, 50 * n_states)


@dataclass(frozen=True)
class DoubleQConfig:
    """Hyperparameters; the defaults are the paper's (epsilon) and ours, measured.

    `episodes` (None: `default_episodes`) and `max_steps` (None:
    `default_max_steps`; the experiments pass the env's own cap) were tuned on the
    8x8 grid at slip 0.2 (see docs/results/grid.md). The learning rate of a
    state-action pair updated n times is `max(alpha, n ** -alpha_power)`
    (`alpha_power=0`: the constant `alpha`, the paper's 0.1). `gamma` 0.99
    (the paper's 0.8), that learning rate, a `step_cost` per step and
    `demo_start_fraction` of the episodes starting from a demonstrated state
    were measured on 5x5-15x15 grids at slips 0.1-0.4 (docs/results/grid.md):
    with gamma 0.8 the risk of an obstacle is weighed against a few steps'
    progress only. `reward_scale` rescales
    the state rewards so that the largest one is that value (the largest
    magnitude when none is positive; None: use them as given): demonstration
    scores lie in [-1, 1], and against a penalty of 50 such small rewards make
    hovering far from every obstacle the best policy. 400 was measured best on
    the 15x15 grid and as good as 50..200 on the 8x8 one *(ours, measured)*.
    It also puts every reward source (ramp, IRL) on one scale.
    `plan_min_visits`: after training, plan on the experienced model, trusting
    the pairs tried at least that often (None: return the Double-Q tables as
    learned; never for `"first_visit"`, whose reward depends on the episode's
    past). `cap_fails`: in that model an episode cut off at the step cap ends
    as a violation would, at its last step. Both measured on 5x5-15x15 grids at slips
    0.1-0.4 (docs/results/grid.md).
    """

    episodes: int | None = None
    max_steps: int | None = None
    gamma: float = 0.99
    alpha: float = 0.01
    alpha_power: float = 0.8
    epsilon_start: float = 1.0
    epsilon_end: float = 0.05
    epsilon_decay_fraction: float = 0.8
    penalty: float = 50.0
    reward_scale: float | None = 400.0
    reward_mode: RewardMode = "progress"
    step_cost: float = 1.0
    demo_start_fraction: float = 0.5
    plan_min_visits: int | None = 30
    cap_fails: bool = True

    def __post_init__(self) -> None:
        if self.reward_mode not in REWARD_MODES:
            raise ConfigError(
                f"unknown reward mode {self.reward_mode!r}; choose one of {', '.join(REWARD_MODES)}"
            )
        if self.episodes is not None and self.episodes < 1:
            raise ConfigError(f"episodes must be at least 1, got {self.episodes}")
        if self.max_steps is not None and self.max_steps < 1:
            raise ConfigError(f"max_steps must be at least 1, got {self.max_steps}")
        unit_fields = (
            "gamma",
            "alpha",
            "epsilon_start",
            "epsilon_end",
            "epsilon_decay_fraction",
            "demo_start_fraction",
        )
        for name in unit_fields:
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"{name} must lie in [0, 1], got {value}")
        if self.reward_scale is not None and self.reward_scale <= 0:
            raise ConfigError(f"reward_scale must be positive or None, got {self.reward_scale}")
        for name in ("penalty", "step_cost"):
            if getattr(self, name) < 0:
                raise ConfigError(
                    f"{name} is subtracted, give it as a positive number, got {getattr(self, name)}"
                )
        if self.alpha_power < 0:
            raise ConfigError(f"alpha_power must be at least 0, got {self.alpha_power}")
        if self.plan_min_visits is not None and self.plan_min_visits < 1:
            raise ConfigError(
                "plan_min_visits must be at least 1 (None: no planning), "
                f"got {self.plan_min_visits}"
            )

    def resolved(self, n_states: int) -> DoubleQConfig:
        """This config with `episodes` and `max_steps` filled in for a model of `n_states`."""
        return replace(
            self,
            episodes=self.episodes or default_episodes(n_states),
            max_steps=self.max_steps or default_max_steps(n_states),
        )

    def epsilon(self, episode: int) -> float:
        """Linear decay from `epsilon_start` to `epsilon_end` over the decay fraction."""
        if self.episodes is None:
            raise ConfigError("epsilon needs a resolved config: call resolved(n_states) first")
        decay_episodes = max(1, round(self.epsilon_decay_fraction * self.episodes))
        progress = min(1.0, episode / decay_episodes)
        return self.epsilon_start + (self.epsilon_end - self.epsilon_start) * progress


@dataclass(frozen=True, eq=False)
class QPolicy:
    """A trained tabular policy: both Q tables, the greedy actions and what it was trained on."""

    q_a: NDArray[np.float64]
    q_b: NDArray[np.float64]
    config: DoubleQConfig
    episode_returns: NDArray[np.float64]
    episode_lengths: NDArray[np.int64]
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def q(self) -> NDArray[np.float64]:
        return self.q_a + self.q_b

    @property
    def actions(self) -> NDArray[np.intp]:
        """The greedy action of every state (lowest index on ties)."""
        greedy: NDArray[np.intp] = np.argmax(self.q, axis=1)
        return greedy

    def save(self, path: str | Path) -> Path:
        """Write `<path>.npz` (tables) and `<path>.json` (config and metadata); return the npz."""
        npz = Path(path).with_suffix(".npz")
        npz.parent.mkdir(parents=True, exist_ok=True)
        np.savez(
            npz,
            q_a=self.q_a,
            q_b=self.q_b,
            episode_returns=self.episode_returns,
            episode_lengths=self.episode_lengths,
        )
        about = {"kind": "double_q", "config": asdict(self.config), "metadata": self.metadata}
        npz.with_suffix(".json").write_text(json.dumps(about, indent=2, sort_keys=True) + "\n")
        return npz

    @classmethod
    def load(cls, path: str | Path) -> QPolicy:
        npz = Path(path).with_suffix(".npz")
        about_path = npz.with_suffix(".json")
        if not npz.is_file() or not about_path.is_file():
            raise PegError(
                f"{npz} or {about_path.name} beside it not found; train one with peg-studio train"
            )
        try:
            about = json.loads(about_path.read_text())
            with np.load(npz, allow_pickle=False) as tables:
                arrays = {k: tables[k] for k in tables.files}
            return cls(
                q_a=arrays["q_a"],
                q_b=arrays["q_b"],
                config=DoubleQConfig(**about["config"]),
                episode_returns=arrays["episode_returns"],
                episode_lengths=arrays["episode_lengths"],
                metadata=dict(about.get("metadata", {})),
            )
        except (KeyError, TypeError, ValueError, OSError) as error:
            raise PegError(f"{npz} is not a Double-Q policy file: {error}") from error


def train_double_q(
    model: TabularModel,
    state_rewards: NDArray[np.float64],
    *,
    rng: np.random.Generator,
    config: DoubleQConfig | None = None,
    progress: ProgressCallback | None = None,
    on_episode: EpisodeCallback | None = None,
    start_states: Sequence[int] | None = None,
) -> QPolicy:
    """Learn a policy for `model` from per-state rewards with modified Double Q-learning.

    Parameters
    ----------
    model : TabularModel
        Sampled for transitions only, as a simulator; the end of training plans on
        counts of what was sampled (`plan_on_experience`), never on its probabilities.
    state_rewards : ndarray, shape (n_states,)
        The reward of entering a state, e.g. `ramp_rewards(...)` or an IRL reward.
    rng : numpy.random.Generator
        All randomness (exploration, slips, which table to update).
    config : DoubleQConfig, optional
    progress : callable, optional
        `progress(done, total, message)`; returning False cancels (raises Cancelled).
    on_episode : callable, optional
        `on_episode(episode, episode_return)` after every episode, for a live
        learning curve (e.g. a `peg_studio.learn.curve.LearningCurve`); the
        values are those kept in `QPolicy.episode_returns`.
    start_states : sequence of int, optional
        States the demonstrations visited: `config.demo_start_fraction` of the
        episodes start from one of them (uniformly; terminal ones are skipped),
        the others from the model's start state.

    Notes
    -----
    O(episodes * max_steps) time; memory O(n_states ** 2 * n_actions) for the
    planning's counts and two numbers per step trained. Rewards are
    paid on entering a state; the start state's own reward is never paid. A
    violation costs `-penalty` instead of the obstacle's reward in the visit
    modes; in `"progress"` the obstacle is worth `min(0, min R) - penalty`.
    Every step costs `step_cost` more.

    References
    ----------
    H. van Hasselt, "Double Q-learning", NeurIPS 2010; A. G. Puranic et al.,
    "Learning from demonstrations using signal temporal logic", CoRL 2020;
    R. S. Sutton, "Integrated architectures for learning, planning, and reacting
    based on approximating dynamic programming" (Dyna), ICML 1990.
    """
    config = (config or DoubleQConfig()).resolved(model.n_states)
    state_rewards = np.asarray(state_rewards, dtype=np.float64)
    if state_rewards.shape != (model.n_states,):
        raise ConfigError(
            f"state_rewards has shape {state_rewards.shape}, expected ({model.n_states},)"
        )
    if not np.all(np.isfinite(state_rewards)):
        raise ConfigError("state_rewards contains NaN or infinite values")
    if config.reward_scale is not None:
        best = float(np.max(state_rewards))
        largest = best if best > 0 else float(np.max(np.abs(state_rewards)))
        if largest > 0:
            state_rewards = state_rewards * (config.reward_scale / largest)
    episodes, max_steps = config.episodes, config.max_steps
    assert episodes is not None and max_steps is not None  # filled in by resolved()
    starts = sorted({int(s) for s in start_states or ()} - set(np.flatnonzero(model.terminal)))
    if starts and not 0 <= min(starts) <= max(starts) < model.n_states:
        raise ConfigError(f"start_states must lie in 0..{model.n_states - 1}, got {starts}")
    obstacle_worth = min(0.0, float(np.min(state_rewards))) - config.penalty
    n_actions = model.n_actions
    outcomes = model.outcomes()
    rewards = state_rewards.tolist()
    obstacles = model.obstacle_states
    goal = model.goal_state
    gamma, penalty, step_cost = config.gamma, config.penalty, config.step_cost
    alpha_floor, alpha_power = config.alpha, config.alpha_power
    mode = config.reward_mode
    q_a = [[0.0] * n_actions for _ in range(model.n_states)]
    q_b = [[0.0] * n_actions for _ in range(model.n_states)]
    n_a = [[0] * n_actions for _ in range(model.n_states)]
    n_b = [[0] * n_actions for _ in range(model.n_states)]

    def learn(
        state: int, action: int, reward: float, nxt: int, done: bool, first: bool, *, count: bool
    ) -> None:
        """One Double-Q update of table A (`first`) or B at the pair's learning rate; `count`
        the update as a visit (the backward replay of an episode's steps does not)."""
        if first:
            update, select, evaluate, counts = q_a[state], q_a[nxt], q_b[nxt], n_a[state]
        else:
            update, select, evaluate, counts = q_b[state], q_b[nxt], q_a[nxt], n_b[state]
        if count:
            counts[action] += 1
        rate = max(alpha_floor, counts[action] ** -alpha_power)
        if done:
            target = reward
        else:
            best_next = max(range(n_actions), key=select.__getitem__)
            target = reward + gamma * evaluate[best_next]
        update[action] += rate * (target - update[action])

    # Every experienced transition (s * n_actions + a) * (n_states + 1) + s' and its reward;
    # s' = n_states: the step cap ended the episode there.
    outcomes_per_pair = model.n_states + 1
    experienced: array[int] = array("q")
    experienced_rewards: array[float] = array("d")
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, dtype=np.int64)
    report_every = max(1, episodes // 100)

    for episode in range(episodes):
        epsilon = config.epsilon(episode)
        # Four uniforms per step: explore?, which action/tie, slip outcome, which table.
        uniforms = rng.random((max_steps, 4)).tolist()
        state = model.start_state
        if starts and rng.random() < config.demo_start_fraction:
            state = starts[int(rng.integers(len(starts)))]
        visited = {state}
        total = 0.0
        steps = 0
        trace: list[tuple[int, int, float, int, bool, bool]] = []
        for u_explore, u_action, u_next, u_table in uniforms:
            qa, qb = q_a[state], q_b[state]
            if u_explore < epsilon:
                action = int(u_action * n_actions)
            else:
                summed = [x + y for x, y in zip(qa, qb, strict=True)]
                best = max(summed)
                ties = [a for a in range(n_actions) if summed[a] == best]
                action = ties[int(u_action * len(ties))]
            next_states, cumulative = outcomes[state][action]
            nxt = next_states[-1]
            for candidate, bound in zip(next_states, cumulative, strict=True):
                if u_next < bound:
                    nxt = candidate
                    break
            steps += 1
            violated = nxt in obstacles
            done = violated or nxt == goal
            if violated:
                reward = obstacle_worth - rewards[state] if mode == "progress" else -penalty
            elif mode == "progress":
                reward = rewards[nxt] - rewards[state]
            elif mode == "first_visit":
                reward = 0.0 if nxt in visited else rewards[nxt]
            else:
                reward = rewards[nxt]
            reward -= step_cost
            visited.add(nxt)
            total += reward
            step = (state, action, reward, nxt, done, u_table < 0.5)
            learn(*step, count=True)
            experienced.append((state * n_actions + action) * outcomes_per_pair + nxt)
            experienced_rewards.append(reward)
            trace.append(step)
            state = nxt
            if done:
                break
        for step in reversed(trace):
            learn(*step, count=False)
        if config.cap_fails and trace and not trace[-1][4]:
            last_state, last_action = trace[-1][0], trace[-1][1]
            experienced[-1] = (
                last_state * n_actions + last_action
            ) * outcomes_per_pair + model.n_states
            experienced_rewards[-1] = (
                obstacle_worth - rewards[last_state] if mode == "progress" else -penalty
            ) - step_cost
        returns[episode] = total
        lengths[episode] = steps
        if on_episode is not None:
            on_episode(episode, total)
        if episode % report_every == 0 or episode == episodes - 1:
            report(progress, episode + 1, episodes, "Double-Q episodes")

    tables = np.array(q_a), np.array(q_b)
    if config.plan_min_visits is not None and mode != "first_visit":
        planned = plan_on_experience(
            np.frombuffer(experienced, dtype=np.int64),
            np.frombuffer(experienced_rewards, dtype=np.float64),
            (tables[0] + tables[1]) / 2,
            model.terminal,
            gamma,
            min_visits=config.plan_min_visits,
        )
        tables = planned, planned.copy()
    return QPolicy(
        q_a=tables[0],
        q_b=tables[1],
        config=config,
        episode_returns=returns,
        episode_lengths=lengths,
    )


def plan_on_experience(
    transitions: NDArray[np.int64],
    rewards: NDArray[np.float64],
    q: NDArray[np.float64],
    terminal: NDArray[np.bool_],
    gamma: float,
    *,
    min_visits: int = 1,
    tolerance: float = 1e-6,
    max_iterations: int = 100_000,
) -> NDArray[np.float64]:
    """Value iteration on the model the learner's own episodes estimate (certainty equivalence).

    `transitions` are the experienced `(s * n_actions + a) * (n_states + 1) + s'`
    (s' = n_states: the episode ended at the step cap, a terminal outcome) and
    `rewards` what each paid; `q` (n_states, n_actions) the learned values.
    Every pair tried at least `min_visits` times gets `mean reward + gamma *
    sum_s' P^(s' | s, a) max Q(s')` over its observed next states (terminal
    ones count 0), iterated to a fixed point; the other pairs keep their
    learned value: a pair seen a few times whose slips happened to land well
    looks safer than it is, and the planner would route through it. *Ours, measured*
    (docs/results/grid.md): at the learning rate's floor Double-Q leaves
    stale values in two-cell loops that its greedy policy then follows; the
    estimated model has no memory of how the values were reached, so planning
    on it removes them. It uses nothing the learner did not see: not the true
    model, only counts of what happened in training.
    """
    n_states, n_actions = q.shape
    pairs = n_states * n_actions
    outcomes = n_states + 1
    counts = np.bincount(transitions, minlength=pairs * outcomes).reshape(pairs, outcomes)
    tried_counts = counts.sum(axis=1)
    tried = tried_counts >= max(1, min_visits)
    model = counts[tried] / tried_counts[tried, None]
    mean_reward = np.bincount(transitions // outcomes, weights=rewards, minlength=pairs)[tried]
    mean_reward /= tried_counts[tried]
    alive = np.append(~terminal, False)
    values = q.reshape(pairs).copy()
    best = np.zeros(outcomes)
    for _ in range(max_iterations):
        best[:n_states] = values.reshape(n_states, n_actions).max(axis=1)
        best *= alive
        new = mean_reward + gamma * (model @ best)
        change = float(np.max(np.abs(new - values[tried]))) if new.size else 0.0
        values[tried] = new
        if change < tolerance:
            break
    planned: NDArray[np.float64] = values.reshape(n_states, n_actions)
    return planned
