"""The paper's mobile-robot experiment, end to end from one seed.

Record 30 synthetic drives (good, noisy and bad ones) through the product's own
recorder and reader, score them with STL, learn the performance graph, infer the
reward (timed: the paper's took under 30 s), train PPO and TQC each on the
PeGLearn reward and on the paper-style expert reward, and test the four policies
on the same 100 seeded episodes (layouts the demonstrations never saw).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import ConfigError
from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.learn import graph as pg
from peg_studio.learn import scoring
from peg_studio.learn.rl.ppo import read_metadata
from peg_studio.progress import ProgressCallback, report
from peg_studio.worlds.robot import AGENT_TIMESTEPS
from peg_studio.worlds.robot.learning import (
    AGENTS,
    REWARD_FILE,
    RobotTrainingConfig,
    fit_robot_reward,
    rollout_robot_policy,
    train_robot_policy,
)

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "DEMONSTRATIONS",
    "ROBOT_TASK",
    "TEST_SEED_OFFSET",
    "run_robot_experiment",
    "summarize",
]

ROBOT_TASK = "mobile-robot"
TEST_SEED_OFFSET = 10_000
"""Test episodes start at seed + TEST_SEED_OFFSET, away from the demonstrations' seeds."""
DEMONSTRATIONS: Mapping[str, int] = {"good": 18, "noisy": 6, "bad": 3, "bad-wander": 3}
"""The 30 demonstrations (the paper's number) by demonstrator."""
RUNS = tuple((agent, reward) for agent in AGENTS for reward in ("learned", "expert"))


def run_robot_experiment(
    *,
    seed: int = 0,
    demonstrations: Mapping[str, int] | None = None,
    timesteps: Mapping[str, int] = AGENT_TIMESTEPS,
    test_episodes: int = 100,
    progress: ProgressCallback | None = None,
    out_dir: str | Path | None = None,
    task: Task | None = None,
    training: RobotTrainingConfig | None = None,
) -> dict[str, Any]:
    """Run the robot experiment; returns a JSON-ready dict.

    `demonstrations`: demonstrator name -> count (None: DEMONSTRATIONS). `out_dir` keeps
    the sessions, graph, reward model and policies (a temporary
    folder otherwise). Keys: one per run, `"<agent>-<reward>"` (each `success_rate`,
    `violation_rate`, `mean_steps`, `mean_return`, `train_seconds`,
    `train_cpu_seconds`, `timesteps`), `reward_inference_seconds` (and `_cpu_`),
    `weights`, `scores`, `demonstrations`, `settings`.
    """
    from peg_studio.tasks import load_task

    demonstrations = DEMONSTRATIONS if demonstrations is None else demonstrations
    if sum(demonstrations.values()) < 1 or min(demonstrations.values()) < 0:
        raise ConfigError("need at least one demonstration and no negative counts")
    if min(timesteps[agent] for agent in AGENTS) < 1 or test_episodes < 1:
        raise ConfigError("timesteps and test_episodes must be at least 1")
    task = task if task is not None else load_task(ROBOT_TASK)
    training = training or RobotTrainingConfig()
    names = [name for name, count in demonstrations.items() for _ in range(count)]
    total = len(names) + 1 + sum(timesteps[a] + test_episodes for a, _ in RUNS)
    done = 0
    with tempfile.TemporaryDirectory(prefix="peg-robot-") as scratch:
        root = Path(out_dir) if out_dir is not None else Path(scratch)
        env = task.make_env()
        started = time.perf_counter()
        try:
            sessions = record_synthetic(task, env, names, seed=seed, out_dir=root / "sessions")
        finally:
            env.close()
        recording_seconds = time.perf_counter() - started
        done += len(names)
        report(progress, done, total, "demonstrations recorded")

        started, cpu = time.perf_counter(), time.process_time()
        table = scoring.graph_scores(sessions, task, "learned")
        reward_model = fit_robot_reward(sessions, table.scores, task, seed=seed)
        inference_seconds = time.perf_counter() - started
        inference_cpu_seconds = time.process_time() - cpu
        pg.save_graph(table.graph, root / "graph.json")
        reward_model.save(root / REWARD_FILE)
        done += 1
        report(progress, done, total, "reward inferred")

        provenance = {
            "demonstrations": [str(s.path) for s in sessions],
            "operators": [s.operator for s in sessions],
            "scores": [float(x) for x in table.scores],
            "graph_weights": dict(zip(task.spec_names, map(float, table.weights), strict=True)),
            "graph_edges": [[u, v] for u, v in table.graph.edges],
        }
        results: dict[str, Any] = {}
        for agent, reward in RUNS:
            steps = timesteps[agent]
            label = f"{agent.upper()} on the {reward} reward"

            def forward(
                part: int,
                whole: int,
                message: str,
                offset: int = done,
                steps: int = steps,
                label: str = label,
            ) -> bool:
                share = int(steps * part / whole) if whole else steps
                report(progress, offset + share, total, label)
                return True

            policy = train_robot_policy(
                task,
                agent,
                reward,
                reward_model=reward_model if reward == "learned" else None,
                seed=seed,
                total_timesteps=steps,
                out_dir=root / f"policy-{agent}-{reward}",
                progress=forward if progress is not None else None,
                config=training,
                provenance=provenance,
            )
            done += steps
            trained = read_metadata(policy)
            started = time.perf_counter()
            rollouts = rollout_robot_policy(
                policy, task, episodes=test_episodes, seed=seed + TEST_SEED_OFFSET
            )
            done += test_episodes
            report(progress, done, total, f"tested {agent} on the {reward} reward")
            results[f"{agent}-{reward}"] = {
                **rollouts.summary(),
                "timesteps": steps,
                "train_seconds": trained["train_seconds"],
                "train_cpu_seconds": trained["train_cpu_seconds"],
                "test_seconds": time.perf_counter() - started,
                "policy": str(policy) if out_dir is not None else None,
            }
    return {
        "runs": results,
        "reward_inference_seconds": inference_seconds,
        "reward_inference_cpu_seconds": inference_cpu_seconds,
        "recording_seconds": recording_seconds,
        "weights": provenance["graph_weights"],
        "graph_edges": provenance["graph_edges"],
        "scores": provenance["scores"],
        "demonstrations": {
            **dict(demonstrations),
            "steps": [int(s.steps) for s in sessions],
            "outcomes": [s.outcome for s in sessions],
        },
        "settings": {
            "task": task.name,
            "seed": seed,
            "timesteps": dict(timesteps),
            "test_episodes": test_episodes,
            "test_seeds": [seed + TEST_SEED_OFFSET, seed + TEST_SEED_OFFSET + test_episodes - 1],
            "training": training.to_json(),
            "reward_fit": reward_model.fit_info,
        },
    }


def summarize(result: Mapping[str, Any]) -> str:
    """The experiment as a small markdown table (docs/results/robot.md and the CLI)."""
    rows = [
        "| agent | reward | success | hard violations | mean steps | training wall (s) "
        "| training CPU (s) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key, r in result["runs"].items():
        agent, reward = key.split("-", 1)
        label = "PeGLearn" if reward == "learned" else "expert"
        rows.append(
            f"| {agent.upper()} | {label} | {r['success_rate']:.0%} | {r['violation_rate']:.0%} | "
            f"{r['mean_steps']:.1f} | {r['train_seconds']:.0f} | {r['train_cpu_seconds']:.0f} |"
        )
    rows.append("")
    rows.append(
        f"Reward inference from {len(result['scores'])} demonstrations: "
        f"{result['reward_inference_seconds']:.2f} s wall, "
        f"{result['reward_inference_cpu_seconds']:.2f} s CPU."
    )
    return "\n".join(rows)
