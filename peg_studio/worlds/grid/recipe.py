"""The grid world's learning recipe: a performance graph, ramp rewards, Double-Q, greedy trials.

The path behind `peg-studio train`, the studio's Train scene and the grid
experiment's PeGLearn and manual-DAG methods: score the sessions with the
task's STL specs, weigh the specs with a performance graph, turn each
demonstration's score into ramp rewards on its states, train modified Double
Q-learning on the map the sessions were recorded on, and evaluate the greedy
policy in seeded trials.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import networkx as nx
import numpy as np

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn import graph as pg
from peg_studio.learn.curve import EpisodeCallback
from peg_studio.learn.rewards import ramp_rewards
from peg_studio.learn.rl.double_q import DoubleQConfig, QPolicy, default_episodes, train_double_q
from peg_studio.learn.rl.evaluation import evaluate_policy
from peg_studio.learn.rl.model import TabularModel
from peg_studio.learn.scoring import graph_scores, robustness_matrix
from peg_studio.progress import PhaseProgress, ProgressCallback
from peg_studio.sim.canvas import RecordingCanvas, world_bounds
from peg_studio.worlds.training import CurveFactory, Rollouts, TrainedPolicy, TrainRequest

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "GRID_AGGREGATE",
    "GRID_TRIALS",
    "RECIPE",
    "SCORE_TIE",
    "GridRecipe",
    "GridRewards",
    "GridTraining",
    "demo_states",
    "grid_env_for_sessions",
    "grid_rewards",
    "relative_scores",
    "save_grid_policy",
    "spread_to_unvisited",
    "train_grid_policy",
]

GRID_AGGREGATE = "max"
"""How grid training combines the demonstrations through a state (`ramp_rewards`' aggregate).

The best demonstration's ramp, *ours, measured* (docs/results/grid.md):
the mean (docs/method.md §4.2) lets a weaker demonstration through the goal pull the
goal's reward below the cells before it. Everything that trains or previews
grid rewards (train, the experiment, the studio) defaults to this one value.
"""


GRID_TRIALS = 100
"""Greedy evaluation trials after training (trial i from seed + i)."""

SCORE_TIE = 1e-6
"""Demonstration scores (in [-1, 1]) closer than this are the same score."""


def demo_states(sessions: Sequence[Any]) -> list[np.ndarray]:
    """The visited grid states of each session, start state first."""
    return [np.asarray(session.observations, dtype=np.int64).reshape(-1) for session in sessions]


def grid_env_for_sessions(task: Task, sessions: Sequence[Any]) -> Any:
    """A new env on the map the sessions were recorded on (they must share one map)."""
    check_one_map(sessions)
    config = dict(sessions[0].header.get("env_config", {}))
    config["desc"] = list(sessions[0].header["map"])
    return task.make_env(**config)


def check_one_map(sessions: Sequence[Any]) -> None:
    """ConfigError naming the maps when the sessions were recorded on more than one.

    A grid policy is a table over one map's cells: training on the sessions of
    several maps has no meaning, and picking some of them silently would train
    on demonstrations the person did not choose.
    """
    if not sessions:
        raise ConfigError("no sessions to train on; record some with peg-studio record")
    maps: dict[tuple[str, ...], list[Any]] = {}
    for session in sessions:
        maps.setdefault(tuple(session.header["map"]), []).append(session)
    if len(maps) == 1:
        return
    described = "; ".join(
        f"map {_map_name(rows)} ({len(group)}: {', '.join(Path(s.path).name for s in group)})"
        for rows, group in sorted(maps.items(), key=lambda item: -len(item[1]))
    )
    raise ConfigError(
        f"the {len(sessions)} sessions were recorded on {len(maps)} different maps: {described}; "
        "a grid policy is for one map: train on the sessions of one map (give only their "
        "files, or move the others out of the task's sessions folder)"
    )


def _map_name(rows: Sequence[str]) -> str:
    """A short, stable name for a map: its size and a digest of its rows."""
    digest = hashlib.sha256("/".join(rows).encode()).hexdigest()[:6]
    return f"{len(rows)}x{len(rows[0]) if rows else 0}-{digest}"


@dataclass(frozen=True, eq=False)
class GridTraining:
    """A trained policy and everything that went into it.

    `demos_at_goal`: how many of the demonstrations ended on the goal.
    """

    policy: QPolicy
    graph: nx.DiGraph
    scores: np.ndarray
    rewards: np.ndarray
    phases: dict[str, float]
    demos_at_goal: int

    @property
    def warning(self) -> str | None:
        """What the policy could not learn from, when no demonstration reached the goal.

        The cells then carry only the failures' ramps and the goal its perfect
        score: Double-Q learns how the failures rank and that the goal is
        wanted, not a way there anyone showed (docs/results/grid.md).
        """
        if self.demos_at_goal:
            return None
        return (
            "no demonstration reaches the goal, so the policy learns only from how the "
            "failed ones rank and that the goal is wanted; record a demonstration that "
            "reaches it"
        )


def _timed(phases: dict[str, float], name: str, work: Callable[[], Any]) -> Any:
    start = time.perf_counter()
    value = work()
    phases[name] = phases.get(name, 0.0) + time.perf_counter() - start
    return value


class GridRewards(NamedTuple):
    """The performance graph, the demonstrations' scores and the ramp reward of every state.

    `scores` are the graph's; the ramps are built on `relative_scores(scores)`.
    """

    graph: nx.DiGraph
    scores: np.ndarray
    rewards: np.ndarray


def relative_scores(scores: Sequence[float] | np.ndarray) -> np.ndarray:
    """The scores shifted so that the worst is 0 when some are negative; unchanged otherwise.

    *Ours, measured* (docs/results/grid.md): a demonstration that slipped into
    an obstacle scores below 0, and its ramp then falls along the whole way
    it went (rescaled against a weaker success, down to -3360 where the goal
    is worth 400), so the learner flees cells that every demonstration had to
    cross. Shifted, the ranking is the same and a failure's ramp is merely
    lower than a success's; a failure's obstacle ends the episode anyway.
    Scores within `SCORE_TIE` of the worst are the worst: five failures that
    score the same up to rounding would otherwise be ranked by the rounding,
    rescaled to hundreds.
    """
    values = np.asarray(scores, dtype=np.float64)
    if not values.size:
        return values
    worst = float(values.min())
    values = np.where(values - worst < SCORE_TIE, worst, values)
    return values - min(0.0, worst)


def spread_to_unvisited(
    rewards: np.ndarray, visited: Sequence[int] | np.ndarray, nrow: int, ncol: int
) -> np.ndarray:
    """Every cell no demonstration visited takes the reward of the nearest visited cell.

    Nearest in steps between 4-neighbours (obstacles included: theirs is never
    paid), the best of several equally near. *Ours, measured*
    (docs/results/grid.md): at 0, a slip off the demonstrated cells costs the
    whole reward made so far, and a goal no demonstration reached lies beyond
    a valley of unvisited cells that the learner seldom crosses.
    """
    value = np.asarray(rewards, dtype=np.float64).reshape(nrow, ncol).copy()
    known = np.zeros((nrow, ncol), dtype=bool)
    known.flat[np.asarray(visited, dtype=np.int64)] = True
    if not known.any():
        return value.ravel()
    while not known.all():
        reach = np.full((nrow, ncol), -np.inf)
        known_value = np.where(known, value, -np.inf)
        reach[1:] = np.maximum(reach[1:], known_value[:-1])
        reach[:-1] = np.maximum(reach[:-1], known_value[1:])
        reach[:, 1:] = np.maximum(reach[:, 1:], known_value[:, :-1])
        reach[:, :-1] = np.maximum(reach[:, :-1], known_value[:, 1:])
        new = ~known & np.isfinite(reach)
        value[new] = reach[new]
        known |= new
    return value.ravel()


def grid_rewards(
    task: Task,
    sessions: Sequence[Any],
    grid: Any,
    *,
    graph: nx.DiGraph | str = "learned",
    rho: np.ndarray | None = None,
    aggregate: str = GRID_AGGREGATE,
    graph_learning: Mapping[str, Any] | None = None,
    phases: dict[str, float] | None = None,
) -> GridRewards:
    """Score, weigh and reward the cells of `grid` (the unwrapped env the sessions are on).

    The other parameters are those of `train_grid_policy`. The ramps are
    built on `relative_scores`; the goal is worth a perfect score *(ours,
    measured)*, above every cell; then `spread_to_unvisited` gives the other
    cells their reward. `phases`, when given, collects the wall time of each step.
    """
    phases = {} if phases is None else phases
    if rho is None:
        rho = _timed(phases, "score", lambda: robustness_matrix(sessions, task))
    table = _timed(
        phases, "graph", lambda: graph_scores(rho, task, graph, **(graph_learning or {}))
    )
    rewards = _timed(
        phases, "rewards", lambda: _cell_rewards(grid, sessions, table.scores, aggregate)
    )
    return GridRewards(table.graph, table.scores, rewards)


def _cell_rewards(
    grid: Any, sessions: Sequence[Any], scores: np.ndarray, aggregate: str
) -> np.ndarray:
    """The ramps on the relative scores, the goal worth a perfect score, spread to the rest.

    The goal is worth what a perfect demonstration would score (1 on the
    scores' scale, shifted as they are; scores are at most 1, so no cell is
    worth more) *(ours, measured, docs/results/grid.md)*. Where no
    demonstration ends on the goal it would otherwise be worth the best
    failure's end, and where the failures score the same, nothing. Where one
    does, its score also counts everything its route did badly (slow, beside
    an obstacle): on a 15x15 map at slip 0.4 a success scored 0.10 against
    the failures' -0.84, the cells before the goal were worth 93-98 % of it,
    and so, spread, were safe cells far from it, where the learner stayed.
    """
    states = demo_states(sessions)
    goal = grid.goal_state
    shifted = relative_scores(scores).tolist()
    rewards = ramp_rewards(states, shifted, grid.n_states, aggregate=aggregate)
    rewards[goal] = 1.0 - min(0.0, float(np.min(scores)))
    visited = np.union1d(np.concatenate(states), [goal])
    return spread_to_unvisited(rewards, visited, grid.nrow, grid.ncol)


def train_grid_policy(
    task: Task,
    sessions: Sequence[Any],
    *,
    env: Any,
    graph: nx.DiGraph | str = "learned",
    seed: int | np.random.Generator = 0,
    config: DoubleQConfig | None = None,
    rho: np.ndarray | None = None,
    aggregate: str = GRID_AGGREGATE,
    graph_learning: Mapping[str, Any] | None = None,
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
        `GRID_AGGREGATE` ("max"); "mean" is the alternative of docs/method.md §4.2.
    graph_learning : mapping, optional
        How PeGLearn learns a "learned" graph (`graph_scores`' aggregate, hard_above_soft).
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
        task,
        sessions,
        grid,
        graph=graph,
        rho=rho,
        aggregate=aggregate,
        graph_learning=graph_learning,
        phases=phases,
    )
    policy = _timed(
        phases,
        "training",
        lambda: train_double_q(
            model,
            rewards,
            rng=rng,
            config=config,
            progress=progress,
            on_episode=on_episode,
            start_states=np.concatenate(demo_states(sessions)).tolist(),
        ),
    )
    at_goal = sum(int(states[-1]) == model.goal_state for states in demo_states(sessions))
    return GridTraining(policy, graph, scores, rewards, phases, at_goal)


def save_grid_policy(
    training: GridTraining,
    folder: str | Path,
    *,
    task: Task,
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
        "sessions": [str(Path(session.path).resolve()) for session in sessions],
        "scores": [float(score) for score in training.scores],
        **details,
    }
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = replace(training.policy, metadata=metadata).save(folder / "policy")
    pg.save_graph(training.graph, folder / "graph.json")
    return path


@dataclass(frozen=True)
class RewardPreview:
    """The ramp reward of every cell (rows x cols), the cells to mark, the demonstrations used."""

    rewards: np.ndarray
    marks: dict[tuple[int, int], str]
    demos: int


class GridRecipe:
    """The grid world's recipe, as `peg_studio.worlds.training` calls it."""

    options: tuple[str, ...] = ("reward_mode", "aggregate")

    def check_sessions(self, task: Task, sessions: Sequence[Any]) -> None:
        check_one_map(sessions)

    def train(
        self,
        task: Task,
        sessions: Sequence[Any],
        request: TrainRequest,
        out_dir: Path,
        *,
        progress: ProgressCallback | None = None,
        curve: CurveFactory | None = None,
    ) -> TrainedPolicy:
        """Double-Q on the ramp rewards, then `GRID_TRIALS` greedy trials; saves the policy."""
        env = grid_env_for_sessions(task, sessions)
        config = DoubleQConfig(
            episodes=request.budget, reward_mode=request.options.get("reward_mode", "progress")
        )
        aggregate = request.options.get("aggregate") or GRID_AGGREGATE
        episodes = config.episodes or default_episodes(env.unwrapped.n_states)
        on_episode = curve(episodes) if curve is not None else None
        training = train_grid_policy(
            task,
            sessions,
            env=env,
            graph=request.graph,
            seed=request.seed,
            config=config,
            aggregate=aggregate,
            graph_learning=request.graph_learning,
            progress=PhaseProgress(progress, 0.0, 0.9, "Double-Q"),
            on_episode=on_episode,
        )
        if on_episode is not None and hasattr(on_episode, "flush"):
            on_episode.flush()
        evaluation = evaluate_policy(
            env,
            training.policy.actions,
            trials=GRID_TRIALS,
            seed=request.seed,
            progress=PhaseProgress(progress, 0.9, 1.0, "evaluation"),
        ).summary()
        path = save_grid_policy(
            training,
            out_dir,
            task=task,
            env=env,
            sessions=sessions,
            graph=request.graph_name,
            seed=request.seed,
            aggregate=aggregate,
            evaluation=evaluation,
        )
        env.close()
        return TrainedPolicy(
            path=path,
            written=(path.name, path.with_suffix(".json").name, "graph.json"),
            evaluation=evaluation,
            graph_edges=tuple(training.graph.edges),
            warning=training.warning,
        )

    def trained_task_hash(self, policy_path: str | Path) -> str | None:
        """The task file hash a saved policy was trained on (None if it records none)."""
        trained: str | None = QPolicy.load(policy_path).metadata.get("task_file_hash")
        return trained

    def rollouts(
        self,
        task: Task,
        policy_path: str | Path,
        *,
        episodes: int,
        seed: int,
        frames: bool = False,
        progress: ProgressCallback | None = None,
        trust: bool = False,
    ) -> Rollouts:
        """Greedy episodes of a saved policy on the map it was trained on; trial i from seed + i.
        A grid policy is arrays read without unpickling, so `trust` changes nothing."""
        policy = QPolicy.load(policy_path)
        trained_for = policy.metadata.get("task")
        if trained_for not in (None, task.name):
            raise PegError(
                f"{policy_path} was trained for task {trained_for!r}, not {task.name!r}; "
                f"replay it with --task {trained_for}"
            )
        env = task.make_env()  # the task's own map: a policy file cannot choose its test
        grid: Any = env.unwrapped
        trained_on = policy.metadata.get("env_config", {}).get("desc")
        if trained_on is not None and list(trained_on) != list(grid.desc):
            env.close()
            raise PegError(
                f"{policy_path} was trained on another map than task {task.name!r} has "
                f"({len(trained_on)} rows, not {grid.nrow}); it is evaluated on the "
                "task's own map: retrain it on sessions of this task"
            )
        if policy.q.shape != (grid.n_states, grid.n_actions):
            env.close()
            raise PegError(
                f"{policy_path} holds values for {policy.q.shape[0]} states, but task "
                f"{task.name!r} has {grid.n_states}: retrain it on sessions of this task"
            )
        drawings: list[list[tuple[Any, ...]]] = []

        def keep(env_: Any, trial: int, step: int) -> None:
            if step == 0:
                drawings.append([])
            canvas = RecordingCanvas()
            env_.unwrapped.draw(canvas)
            drawings[trial].append(tuple(canvas.calls))

        evaluation = evaluate_policy(
            env,
            policy.actions,
            trials=episodes,
            seed=seed,
            frame_hook=keep if frames else None,
            progress=progress,
        )
        bounds = world_bounds(env)
        env.close()
        return Rollouts(
            success=evaluation.successes,
            violations=evaluation.violations,
            steps=evaluation.steps,
            returns=evaluation.returns,
            frames=drawings if frames else None,
            bounds=bounds,
            y_up=False,
            step_seconds=None,
        )

    def reward_preview(
        self, task: Task, sessions: Sequence[Any], request: TrainRequest
    ) -> RewardPreview:
        """The ramp reward of every cell for `request`: exactly what `train` will train on."""
        env = grid_env_for_sessions(task, sessions)
        grid = env.unwrapped
        rewards = grid_rewards(
            task,
            sessions,
            grid,
            graph=request.graph,
            aggregate=request.options.get("aggregate") or GRID_AGGREGATE,
            graph_learning=request.graph_learning,
        ).rewards
        marks = {
            grid.state_to_cell(grid.start_state): "S",
            grid.state_to_cell(grid.goal_state): "G",
        }
        marks.update({grid.state_to_cell(s): "X" for s in grid.obstacle_states})
        env.close()
        return RewardPreview(
            np.asarray(rewards).reshape(grid.nrow, grid.ncol), marks, len(sessions)
        )

    def trained_reward_map(self, task: Task, policy_path: Path) -> None:
        """Nothing new after training: `reward_preview` showed the rewards it trained on."""
        return None


RECIPE = GridRecipe()
