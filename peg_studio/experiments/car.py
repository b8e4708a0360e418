"""The paper's 2D-car experiment, end to end from one seed.

Record good and bad synthetic drives through the product's own recorder and
reader, score them with STL, learn the performance graph, infer the car reward
(timed: the paper's took under 30 s), train PPO on the learned reward and on
the hand-written expert reward, and test both policies on the same seeded
episodes.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import ConfigError
from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.learn import graph as pg
from peg_studio.learn import scoring
from peg_studio.learn.car_reward import RewardFitConfig, fit_car_reward, goal_states
from peg_studio.learn.rl.ppo import (
    CarTrainingConfig,
    demonstration_starts,
    rollout_policy,
    train_car_policy,
)
from peg_studio.progress import ProgressCallback, report
from peg_studio.worlds.car import DEFAULT_TIMESTEPS

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "CAR_TASK",
    "TEST_SEED_OFFSET",
    "record_car_demonstrations",
    "run_car_experiment",
    "summarize",
]

CAR_TASK = "car-2d-paper"
"""The paper's kinematics (no rolling resistance): the results in docs/results/car.md are its."""
TEST_SEED_OFFSET = 10_000
"""Test episodes start at seed + TEST_SEED_OFFSET, away from the demonstrations' seeds."""


def record_car_demonstrations(
    task: Task, names: Sequence[str], *, seed: int, out_dir: str | Path
) -> list[Any]:
    """Record one drive per demonstrator name and read them back (drive i: seed `seed + i`)."""
    env = task.make_env()
    try:
        return record_synthetic(task, env, names, seed=seed, out_dir=out_dir)
    finally:
        env.close()


def run_car_experiment(
    *,
    demos: int = 8,
    bad: int = 2,
    seed: int = 0,
    timesteps: int = DEFAULT_TIMESTEPS,
    test_episodes: int = 100,
    progress: ProgressCallback | None = None,
    out_dir: str | Path | None = None,
    task: Task | None = None,
    reward_config: RewardFitConfig | None = None,
    training: CarTrainingConfig | None = None,
) -> dict[str, Any]:
    """Run the car experiment; returns a JSON-ready dict.

    `demos` drives, the last `bad` of them by the "bad" driver (the paper: 8
    and 2). `out_dir` keeps the sessions, graph, reward model and policies
    (a temporary folder otherwise). Keys: `peglearn` and `expert` (each
    `success_rate`, `violation_rate`, `mean_steps`, `mean_return`,
    `train_seconds`, `seconds`, `timesteps`), `reward_inference_seconds`,
    `weights`, `scores`, `demonstrations`, `settings`.
    """
    from peg_studio.tasks import load_task

    if demos < 1 or not 0 <= bad <= demos:
        raise ConfigError(f"need demos >= 1 and 0 <= bad <= demos, got demos={demos}, bad={bad}")
    if timesteps < 1 or test_episodes < 1:
        raise ConfigError("timesteps and test_episodes must be at least 1")
    task = task if task is not None else load_task(CAR_TASK)
    training = training or CarTrainingConfig()
    reward_config = reward_config or RewardFitConfig()
    steps = _PhaseProgress(progress, demos + 1 + 2 * timesteps + 2 * test_episodes)
    with tempfile.TemporaryDirectory(prefix="peg-car-") as scratch:
        root = Path(out_dir) if out_dir is not None else Path(scratch)
        names = ["good"] * (demos - bad) + ["bad"] * bad
        started = time.perf_counter()
        sessions = record_car_demonstrations(task, names, seed=seed, out_dir=root / "sessions")
        recording_seconds = time.perf_counter() - started
        steps.advance(demos, "demonstrations recorded")

        started = time.perf_counter()
        table = scoring.graph_scores(sessions, task, "learned")
        graph, weights, scores = table.graph, table.weights, table.scores
        graph_seconds = time.perf_counter() - started
        pg.save_graph(graph, root / "graph.json")

        started = time.perf_counter()
        reward_model = fit_car_reward(
            sessions,
            scores,
            task,
            seed=seed,
            config=reward_config,
            top_states=goal_states(sessions, reward_config.features),
        )
        inference_seconds = time.perf_counter() - started
        reward_model.save(root / "car_reward.pt")
        steps.advance(1, "reward inferred")

        provenance = {
            "demonstrations": [str(s.path) for s in sessions],
            "operators": [s.operator for s in sessions],
            "scores": [float(x) for x in scores],
            "graph_weights": dict(zip(task.spec_names, map(float, weights), strict=True)),
            "graph_edges": [[u, v] for u, v in graph.edges],
        }
        results = {}
        for key, reward in (("peglearn", "learned"), ("expert", "expert")):
            started = time.perf_counter()
            policy = train_car_policy(
                task,
                reward,
                reward_model=reward_model if reward == "learned" else None,
                seed=seed,
                total_timesteps=timesteps,
                out_dir=root / f"policy-{reward}",
                progress=steps.child(timesteps, f"PPO on the {reward} reward"),
                config=training,
                provenance=provenance,
                starts=demonstration_starts(sessions),
            )
            train_seconds = time.perf_counter() - started
            started = time.perf_counter()
            rollouts = rollout_policy(
                policy,
                task,
                episodes=test_episodes,
                seed=seed + TEST_SEED_OFFSET,
                progress=steps.child(test_episodes, f"testing the {reward} policy"),
            )
            test_seconds = time.perf_counter() - started
            results[key] = {
                **rollouts.summary(),
                "timesteps": timesteps,
                "train_seconds": train_seconds,
                "test_seconds": test_seconds,
                "seconds": train_seconds + test_seconds,
                "policy": str(policy) if out_dir is not None else None,
            }
    return {
        **results,
        "reward_inference_seconds": inference_seconds,
        "graph_seconds": graph_seconds,
        "recording_seconds": recording_seconds,
        "weights": provenance["graph_weights"],
        "graph_edges": provenance["graph_edges"],
        "scores": provenance["scores"],
        "demonstrations": {
            "good": demos - bad,
            "bad": bad,
            "steps": [int(s.steps) for s in sessions],
            "outcomes": [s.outcome for s in sessions],
        },
        "settings": {
            "task": task.name,
            "seed": seed,
            "timesteps": timesteps,
            "test_episodes": test_episodes,
            "test_seeds": [seed + TEST_SEED_OFFSET, seed + TEST_SEED_OFFSET + test_episodes - 1],
            "training": training.to_json(),
            "reward_fit": reward_model.fit_info,
        },
    }


class _PhaseProgress:
    """One progress bar over the phases: each phase reports into its share of the total."""

    def __init__(self, progress: ProgressCallback | None, total: int) -> None:
        self.progress = progress
        self.total = total
        self.done = 0

    def advance(self, amount: int, message: str) -> None:
        self.done += amount
        report(self.progress, self.done, self.total, message)

    def child(self, amount: int, message: str) -> ProgressCallback | None:
        if self.progress is None:
            self.done += amount
            return None
        offset = self.done
        self.done += amount

        def forward(done: int, total: int, _message: str) -> bool | None:
            share = int(amount * done / total) if total else amount
            return self.progress(offset + share, self.total, message)

        return forward


def summarize(result: dict[str, Any]) -> str:
    """The experiment as a small markdown table (docs/results/car.md and the CLI)."""
    rows = [
        "| method | success | hard violations | mean steps | training (s) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for key, label in (("peglearn", "PPO, PeGLearn reward"), ("expert", "PPO, expert reward")):
        r = result[key]
        rows.append(
            f"| {label} | {r['success_rate']:.0%} | {r['violation_rate']:.0%} | "
            f"{r['mean_steps']:.1f} | {r['train_seconds']:.0f} |"
        )
    rows.append("")
    rows.append(f"Reward inference: {result['reward_inference_seconds']:.2f} s.")
    return "\n".join(rows)
