"""The paper's highway study, end to end from one seed: the survey analog and learning to drive.

The survey: batches of synthetic drives (one per highway demonstrator each),
rated per spec by a panel of synthetic raters (`peg_studio.learn.raters`; those
failing the attention check are replaced until the panel has its size); each
batch gets a performance graph from the mean ratings and one from the drives'
STL robustness (PeGLearn), and each spec's weight in each, times the number of
specs (so in [0, n], 1 when all weigh the same), is compared over the batches.

Learning to drive: the reward fitted to every survey drive scored under the
learned graph (the highway recipe), PPO on it and on the expert reward, and
the same seeded test episodes for both.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.learn import graph as pg
from peg_studio.learn import scoring
from peg_studio.learn.raters import SyntheticRater, rater
from peg_studio.learn.ratings import ratings_z
from peg_studio.progress import ProgressCallback, report
from peg_studio.worlds.highway import DEFAULT_TIMESTEPS, WORLD

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "HIGHWAY_TASK",
    "PAPER_RATERS",
    "TEST_SEED_OFFSET",
    "run_highway_experiment",
    "run_survey",
    "write_report",
]

HIGHWAY_TASK = "highway"
PAPER_RATERS = 146
"""The paper's survey respondents after exclusions."""
TEST_SEED_OFFSET = 10_000
"""Test episodes start at seed + TEST_SEED_OFFSET, away from the demonstrations' seeds."""
BATCH_SEED_STRIDE = 100
RATER_BIAS_STD, RATER_NOISE, ATTENTION_FAIL = 0.4, (0.3, 0.9), 0.05
"""The panel: biases ~ N(0, 0.4^2), noises uniform in [0.3, 0.9], attention checks failed
with probability 0.05 (those raters are replaced)."""
ATTENTION_ANSWER = 4


def _weights(Z: Any, task: Task) -> np.ndarray:
    hard = [spec.hard for spec in task.specs]
    learned = pg.learn_graph(Z, task.spec_names, hard=hard)
    return np.asarray(pg.node_weights(learned.graph, task.spec_names), dtype=float)


def run_survey(
    task: Task,
    *,
    batches: int,
    per_batch: Sequence[str],
    raters: int,
    seed: int,
    out_dir: Path,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Record, rate and graph the survey's batches; returns the sessions and the comparison."""
    n = len(task.spec_names)
    scales = np.array([spec.scale for spec in task.specs])
    panel: list[SyntheticRater] = []
    excluded, draws = 0, np.random.default_rng(seed + 7919)
    while len(panel) < raters:
        candidate = rater(
            seed=int(draws.integers(2**31 - 1)),
            bias=float(draws.normal(0.0, RATER_BIAS_STD)),
            noise=float(draws.uniform(*RATER_NOISE)),
            attention_fail=ATTENTION_FAIL,
        )
        if candidate.attention(ATTENTION_ANSWER) == ATTENTION_ANSWER:
            panel.append(candidate)
        else:
            excluded += 1
    env = task.make_env()
    sessions: list[Any] = []
    rater_weights, stl_weights, batch_rows = [], [], []
    try:
        for batch in range(batches):
            recorded = record_synthetic(
                task,
                env,
                per_batch,
                seed=seed + BATCH_SEED_STRIDE * batch,
                out_dir=out_dir / "sessions" / f"batch-{batch + 1}",
            )
            sessions += recorded
            rho = scoring.robustness_matrix(recorded, task)
            ratings = np.array(
                [
                    [
                        list(
                            judge.rate(
                                dict(zip(task.spec_names, row / scales, strict=True))
                            ).values()
                        )
                        for row in rho
                    ]
                    for judge in panel
                ]
            )
            mean_ratings = ratings.mean(axis=0)  # demonstrations x specs
            rater_weights.append(_weights(ratings_z(mean_ratings), task))
            stl_weights.append(_weights(pg.z_matrix(rho, scales), task))
            batch_rows.append(
                {
                    "demonstrators": list(per_batch),
                    "robustness": rho.tolist(),
                    "mean_ratings": mean_ratings.tolist(),
                }
            )
            report(progress, batch + 1, batches, "survey batches")
    finally:
        env.close()
    raters_norm = n * np.array(rater_weights)
    stl_norm = n * np.array(stl_weights)
    agree = [
        bool(np.array_equal(np.argsort(-r), np.argsort(-s)))
        for r, s in zip(raters_norm, stl_norm, strict=True)
    ]
    return {
        "sessions": sessions,
        "summary": {
            "batches": batches,
            "per_batch": len(per_batch),
            "raters": raters,
            "excluded_raters": excluded,
            "specs": list(task.spec_names),
            "raters_weights": raters_norm.tolist(),
            "peglearn_weights": stl_norm.tolist(),
            "raters_mean": raters_norm.mean(axis=0).tolist(),
            "raters_std": raters_norm.std(axis=0).tolist(),
            "peglearn_mean": stl_norm.mean(axis=0).tolist(),
            "peglearn_std": stl_norm.std(axis=0).tolist(),
            "same_ordering": agree,
            "batch_details": batch_rows,
        },
    }


def run_highway_experiment(
    *,
    batches: int = 3,
    raters: int = PAPER_RATERS,
    seed: int = 0,
    timesteps: int = DEFAULT_TIMESTEPS,
    test_episodes: int = 100,
    learn: bool = True,
    progress: ProgressCallback | None = None,
    out_dir: str | Path | None = None,
    task: Task | None = None,
) -> dict[str, Any]:
    """Run the survey (and, with `learn`, learning to drive); returns a JSON-ready dict with
    `survey` and, when learning, `peglearn` and `expert` (each the test summary with
    `success_rate`, `mean_speed_m_s`, `train_seconds`, `train_cpu_seconds`, `timesteps`)."""
    from peg_studio.tasks import load_task
    from peg_studio.worlds.highway import recipe

    if batches < 1 or raters < 1 or timesteps < 1 or test_episodes < 1:
        raise ConfigError("batches, raters, timesteps and test episodes must be at least 1")
    task = task if task is not None else load_task(HIGHWAY_TASK)
    with tempfile.TemporaryDirectory(prefix="peg-highway-") as scratch:
        root = Path(out_dir) if out_dir is not None else Path(scratch)
        started = time.perf_counter()
        survey = run_survey(
            task,
            batches=batches,
            per_batch=WORLD.demonstrators,
            raters=raters,
            seed=seed,
            out_dir=root,
            progress=progress,
        )
        result: dict[str, Any] = {
            "survey": survey["summary"],
            "settings": {
                "seed": seed,
                "timesteps": timesteps,
                "test_episodes": test_episodes,
                "min_distance_m": recipe.MIN_DISTANCE_M,
            },
            "survey_seconds": time.perf_counter() - started,
        }
        if not learn:
            return result
        sessions = survey["sessions"]
        table = scoring.graph_scores(sessions, task, "learned")
        pg.save_graph(table.graph, root / "graph.json")
        started = time.perf_counter()
        model = recipe.fit_reward(task, sessions, table.scores, seed, None)
        result["reward_inference_seconds"] = time.perf_counter() - started
        result["graph_weights"] = dict(zip(task.spec_names, map(float, table.weights), strict=True))
        for key, reward in (("peglearn", "learned"), ("expert", "expert")):
            wall, cpu = time.perf_counter(), time.process_time()
            _, policy = recipe.train_highway_policy(
                task,
                reward,
                model=model if reward == "learned" else None,
                seed=seed,
                timesteps=timesteps,
                out_dir=root / f"policy-{reward}",
                progress=progress,
            )
            trained_wall, trained_cpu = time.perf_counter() - wall, time.process_time() - cpu
            evaluation = recipe.evaluate_policy(
                policy,
                task,
                reward,
                model if reward == "learned" else None,
                episodes=test_episodes,
                seed=seed + TEST_SEED_OFFSET,
            )
            result[key] = {
                **evaluation.summary(),
                "timesteps": timesteps,
                "train_seconds": trained_wall,
                "train_cpu_seconds": trained_cpu,
            }
        return result


def write_report(result: dict[str, Any], markdown: Path, plot: Path) -> None:
    """The survey's comparison as a bar plot with error bars, and the tables in markdown."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    survey = result["survey"]
    specs = survey["specs"]
    x = np.arange(len(specs))
    figure, axes = plt.subplots(figsize=(6, 3.5))
    axes.bar(x - 0.2, survey["raters_mean"], 0.4, yerr=survey["raters_std"], label="raters")
    axes.bar(x + 0.2, survey["peglearn_mean"], 0.4, yerr=survey["peglearn_std"], label="PeGLearn")
    axes.set_xticks(x, specs)
    axes.set_ylim(0, len(specs))
    axes.set_ylabel(f"weight x {len(specs)}")
    axes.legend()
    figure.tight_layout()
    figure.savefig(plot, dpi=120)
    plt.close(figure)
    lines = [
        "| spec | raters (mean ± sd) | PeGLearn (mean ± sd) |",
        "|---|---|---|",
    ]
    for j, name in enumerate(specs):
        lines.append(
            f"| {name} | {survey['raters_mean'][j]:.2f} ± {survey['raters_std'][j]:.2f} | "
            f"{survey['peglearn_mean'][j]:.2f} ± {survey['peglearn_std'][j]:.2f} |"
        )
    if "peglearn" in result:
        lines += [
            "",
            "| reward | success | hard violations | mean speed (mph) | train wall s "
            "| train CPU s |",
            "|---|---|---|---|---|---|",
        ]
        for key in ("peglearn", "expert"):
            row = result[key]
            lines.append(
                f"| {key} | {row['success_rate']:.0%} | {row['violation_rate']:.0%} | "
                f"{row['mean_speed_m_s'] / 0.44704:.1f} | {row['train_seconds']:.0f} | "
                f"{row['train_cpu_seconds']:.0f} |"
            )
    markdown.write_text("\n".join(lines) + "\n", encoding="utf-8")
