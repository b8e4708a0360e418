"""From grid demonstrations to a trained policy: a performance graph, ramp rewards, Double-Q.

The product path behind `peg-studio train` and the grid experiment's PeGLearn
and manual-DAG methods: score the sessions with the task's STL specs, weigh
the specs with a performance graph, turn each demonstration's score into ramp
rewards on its states, and train modified Double Q-learning on the map the
sessions were recorded on.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

import networkx as nx
import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.learn import graph as pg
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.learn.rewards import ramp_rewards
from peg_studio.learn.rl.double_q import DoubleQConfig, QPolicy, train_double_q
from peg_studio.learn.rl.model import TabularModel
from peg_studio.learn.scoring import graph_scores, robustness_matrix
from peg_studio.progress import ProgressCallback

__all__ = [
    "GRID_AGGREGATE",
    "GridRewards",
    "GridTraining",
    "demo_states",
    "grid_env_for_sessions",
    "grid_rewards",
    "save_grid_policy",
    "train_grid_policy",
]

GRID_AGGREGATE = "max"
"""How grid training combines the demonstrations through a state (`ramp_rewards`' aggregate).

The best demonstration's ramp, *ours, measured* (docs/results/grid.md):
ALGORITHMS §4's mean lets a weaker demonstration through the goal pull the
goal's reward below the cells before it. Everything that trains or previews
grid rewards (train, the experiment, the studio) defaults to this one value.
"""


def demo_states(sessions: Sequence[Any]) -> list[np.ndarray]:
    """The visited grid states of each session, start state first."""
    return [np.asarray(session.observations, dtype=np.int64).reshape(-1) for session in sessions]


def grid_env_for_sessions(task: Any, sessions: Sequence[Any]) -> Any:
    """A new env on the map the sessions were recorded on (they must share one map)."""
    if task.kind != "grid":
        raise ConfigError(f"task {task.name!r} is a {task.kind} task, not a grid one")
    if not sessions:
        raise ConfigError("no sessions to train on; record some with peg-studio record")
    maps = {tuple(session.header["map"]) for session in sessions}
    if len(maps) != 1:
        raise ConfigError(
            f"the sessions were recorded on {len(maps)} different maps; "
            "train on the sessions of one map at a time"
        )
    config = dict(sessions[0].header.get("env_config", {}))
    config["desc"] = list(maps.pop())
    return task.make_env(**config)


@dataclass(frozen=True, eq=False)
class GridTraining:
    """A trained policy and everything that went into it."""

    policy: QPolicy
    graph: nx.DiGraph
    scores: np.ndarray
    rewards: np.ndarray
    phases: dict[str, float]

    @property
    def warning(self) -> str | None:
        """Why this policy cannot have learned to reach the goal, when the rewards say so.

        Ramp rewards end at each demonstration's score; when no score is above 0
        (e.g. every demonstration hit an obstacle) no state is worth going to, and
        Double-Q learns only to stay clear of obstacles (docs/results/grid.md).
        """
        if self.rewards.size and float(np.max(self.rewards)) > 0:
            return None
        return (
            "no demonstration scores above 0, so no state is rewarded and the policy will not "
            "seek the goal; record a demonstration that reaches it"
        )


def _timed(phases: dict[str, float], name: str, work: Callable[[], Any]) -> Any:
    start = time.perf_counter()
    value = work()
    phases[name] = phases.get(name, 0.0) + time.perf_counter() - start
    return value


class GridRewards(NamedTuple):
    """The performance graph, the demonstrations' scores and the ramp reward of every state."""

    graph: nx.DiGraph
    scores: np.ndarray
    rewards: np.ndarray


def grid_rewards(
    task: Any,
    sessions: Sequence[Any],
    n_states: int,
    *,
    graph: nx.DiGraph | str = "learned",
    rho: np.ndarray | None = None,
    aggregate: str = GRID_AGGREGATE,
    phases: dict[str, float] | None = None,
) -> GridRewards:
    """Score, weigh and reward; the parameters are those of `train_grid_policy`.

    `phases`, when given, collects the wall time of each step.
    """
    phases = {} if phases is None else phases
    if rho is None:
        rho = _timed(phases, "score", lambda: robustness_matrix(sessions, task))
    table = _timed(phases, "graph", lambda: graph_scores(rho, task, graph))
    states = demo_states(sessions)
    rewards = _timed(
        phases, "rewards", lambda: ramp_rewards(states, table.scores, n_states, aggregate=aggregate)
    )
    return GridRewards(table.graph, table.scores, rewards)


def train_grid_policy(
    task: Any,
    sessions: Sequence[Any],
    *,
    env: Any,
    graph: nx.DiGraph | str = "learned",
    seed: int | np.random.Generator = 0,
    config: DoubleQConfig | None = None,
    rho: np.ndarray | None = None,
    aggregate: str = GRID_AGGREGATE,
    progress: ProgressCallback | None = None,
    on_episode: EpisodeCallback | None = None,
) -> GridTraining:
    """Score, weigh, reward and train; `phases` holds the wall time of each step.

    Parameters
    ----------
    task : Task
        A grid task; its specs score the sessions.
    sessions : sequence of Session
        The demonstrations (all on `env`'s map).
    env : gymnasium.Env
        The grid env the policy is for (see `grid_env_for_sessions`).
    graph : nx.DiGraph, "learned" or "manual"
        A performance graph to use as is, PeGLearn's graph learned from these
        sessions, or the task's manual DAG.
    seed : int or numpy Generator
        Training randomness.
    config : DoubleQConfig, optional
        `max_steps` defaults to the env's own step cap.
    rho : ndarray, optional
        The sessions' robustness matrix when the caller already has it.
    aggregate : {"max", "mean"}
        How `ramp_rewards` combines demonstrations through one state; default
        `GRID_AGGREGATE` ("max"), "mean" is ALGORITHMS §4's.
    progress, on_episode : callable, optional
        Passed to `train_double_q`: progress and cancel, each episode's return.
    """
    phases: dict[str, float] = {}
    grid = env.unwrapped
    model = TabularModel.from_env(grid)
    config = config or DoubleQConfig()
    if config.max_steps is None:
        config = replace(config, max_steps=grid.max_steps)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    graph, scores, rewards = grid_rewards(
        task, sessions, model.n_states, graph=graph, rho=rho, aggregate=aggregate, phases=phases
    )
    policy = _timed(
        phases,
        "training",
        lambda: train_double_q(
            model, rewards, rng=rng, config=config, progress=progress, on_episode=on_episode
        ),
    )
    return GridTraining(policy, graph, scores, rewards, phases)


def save_grid_policy(
    training: GridTraining,
    folder: str | Path,
    *,
    task: Any,
    env: Any,
    sessions: Sequence[Any],
    graph: str,
    seed: int,
    **details: Any,
) -> Path:
    """Write ``policy.npz``/``policy.json`` and ``graph.json`` into `folder`; return the npz.

    The JSON records what the policy was trained on (task, map, graph, seed,
    sessions and their scores) so that replay can rebuild the env; `graph`
    names the graph's source ("learned", "manual" or a file) and `details`
    adds entries (evaluation, timings, ...).
    """
    grid = env.unwrapped
    metadata = {
        "task": task.name,
        "task_file_hash": task.file_hash,
        "env_id": task.env_id,
        "env_config": {**dict(grid.config.__dict__), "desc": list(grid.desc)},
        "graph": graph,
        "graph_edges": [list(edge) for edge in training.graph.edges],
        "seed": seed,
        "sessions": [str(session.path) for session in sessions],
        "scores": [float(score) for score in training.scores],
        **details,
    }
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = replace(training.policy, metadata=metadata).save(folder / "policy")
    pg.save_graph(training.graph, folder / "graph.json")
    return path
