"""The paper's grid-world experiment, end to end from one seed, and the sweep over sizes and slips.

One run: generate a map, record demonstrations with the synthetic clicker
through the product's own recorder and reader, score them with STL, learn the
performance graph (and build the manual one), turn scores into ramp rewards,
train modified Double-Q on each, fit the two IRL baselines on the same
demonstrations and train on their rewards, plan the optimum, and evaluate every
policy with the same greedy trials on the same map.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from peg_studio.errors import ConfigError
from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.learn.rl.double_q import DoubleQConfig, train_double_q
from peg_studio.learn.rl.evaluation import Evaluation, evaluate_policy, success_probability
from peg_studio.learn.rl.irl import IRL_TOLERANCE, maxent_irl, mce_irl
from peg_studio.learn.rl.model import TabularModel
from peg_studio.learn.rl.planning import plan_safe_reach
from peg_studio.learn.scoring import robustness_matrix
from peg_studio.progress import ProgressCallback, report
from peg_studio.scaleout import ScaleOut, run_units
from peg_studio.worlds.grid.recipe import GRID_AGGREGATE, demo_states, train_grid_policy

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = [
    "DEMONSTRATOR",
    "IRL_REWARD_SCALE",
    "METHODS",
    "GridExperimentResult",
    "MethodResult",
    "grid_task",
    "record_grid_demonstrations",
    "run_grid_experiment",
    "run_grid_sweep",
    "run_record",
    "write_sweep_report",
]

METHODS = ("peglearn", "manual", "maxent_irl", "mce_irl", "optimal")
DEMONSTRATOR = "careful"
"""The experiments' synthetic clicker: it keeps clear of obstacles as a person does.

*Ours, measured* (docs/results/grid.md, 40 maps, 8x8, slip 0.2): with the
shortest-path `good` clicker every learner copies routes that squeeze between
obstacles, and PeGLearn reaches 79.3 % against the optimum's 84.1 %; with
`careful`, 81.4 %.
"""
IRL_REWARD_SCALE = 50.0
"""The IRL rewards go through the ramp rewards' learner and payment, their best state worth this.

*Measured* (docs/results/grid.md, 8x8, slip 0.2, seeds 0-19, converged fits): at their own
scale (best state worth 7-13 for MaxEnt, 20-80 for MCE) the learner mostly hovers (exact
success MaxEnt 14.8 %, MCE 34.7 %); best state worth 50: 41.9 % and 46.6 %; 100 or 200: 35-36 %
and 43-46 %; 400 (the ramp's): 36 % and 37 % (seeds 0-9).
"""
SUMMARY_KEYS = ("success_rate", "violation_rate", "mean_steps", "seconds")


def grid_task(size: int):
    """The bundled `grid-NxN` task, or the 8x8 one resized when no file of that size exists."""
    from peg_studio.paths import TASKS_DIR
    from peg_studio.tasks import load_task

    if size < 2:
        raise ConfigError(f"a grid needs a size of at least 2, got {size}")
    name = f"grid-{size}x{size}"
    return load_task(name if (TASKS_DIR / f"{name}.toml").is_file() else "grid-8x8")


def record_grid_demonstrations(
    task: Task,
    env: Any,
    count: int,
    *,
    seed: int,
    out_dir: str | Path,
    demonstrator: str = DEMONSTRATOR,
) -> list[Any]:
    """Record `count` demonstrations by one synthetic clicker (seeds `seed`, `seed + 1`, ...)."""
    return record_synthetic(task, env, [demonstrator] * count, seed=seed, out_dir=out_dir)


@dataclass(frozen=True)
class MethodResult:
    """One method's greedy evaluation, its exact success probability, and phase wall times (s).

    `fit_steps`: the optimizer steps an IRL baseline took to converge (None for the others).
    """

    name: str
    evaluation: Evaluation
    phases: dict[str, float]
    exact_success: float
    fit_steps: int | None = None

    @property
    def seconds(self) -> float:
        return float(sum(self.phases.values()))

    def summary(self) -> dict[str, float]:
        return {
            "success_rate": self.evaluation.success_rate,
            "violation_rate": self.evaluation.violation_rate,
            "mean_steps": self.evaluation.mean_steps,
            "seconds": self.seconds,
        }


@dataclass(frozen=True)
class GridExperimentResult:
    """Everything one run measured; `to_json` gives the documented summary."""

    size: int
    slip: float
    demos: int
    trials: int
    seed: int
    demonstrator: str
    desc: tuple[str, ...]
    methods: dict[str, MethodResult]
    shared_phases: dict[str, float]
    demo_scores: tuple[float, ...]
    demo_outcomes: tuple[str, ...]
    learned_edges: tuple[tuple[str, str], ...]
    optimal_probability: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, dict[str, float]]:
        """`{method: {success_rate, violation_rate, mean_steps, seconds}}` for every method run."""
        return {name: result.summary() for name, result in self.methods.items()}

    def table(self) -> str:
        """The printed table: one row per method, phase times in milliseconds."""
        phase_names = list(dict.fromkeys(p for r in self.methods.values() for p in r.phases))
        header = ["method", "success", "exact P", "violations", "mean steps", "total s"]
        header += phase_names
        rows = [header]
        for name, result in self.methods.items():
            summary = result.summary()
            rows.append(
                [
                    name,
                    f"{summary['success_rate']:.0%}",
                    f"{result.exact_success:.1%}",
                    f"{summary['violation_rate']:.0%}",
                    f"{summary['mean_steps']:.1f}",
                    f"{result.seconds:.3f}",
                    *(
                        f"{result.phases[p] * 1000:.1f} ms" if p in result.phases else "-"
                        for p in phase_names
                    ),
                ]
            )
        widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
        lines = [
            "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)) for row in rows
        ]
        lines.insert(1, "  ".join("-" * w for w in widths))
        shared = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in self.shared_phases.items())
        shared += "".join(
            f"; {name} converged in {m.fit_steps} L-BFGS steps"
            for name, m in self.methods.items()
            if m.fit_steps is not None
        )
        outcomes = ", ".join(self.demo_outcomes)
        return "\n".join(
            [
                f"grid {self.size}x{self.size}, slip {self.slip}, {self.demos} demonstrations "
                f"by {self.demonstrator} ({outcomes}), {self.trials} trials, seed {self.seed}",
                f"shared: {shared}; optimum's success probability {self.optimal_probability:.3f}",
                *lines,
            ]
        )


class _Clock:
    """Accumulates wall time per phase name."""

    def __init__(self) -> None:
        self.phases: dict[str, float] = {}

    def run(self, phase: str, work: Callable[[], Any]) -> Any:
        start = time.perf_counter()
        value = work()
        self.phases[phase] = self.phases.get(phase, 0.0) + time.perf_counter() - start
        return value


def run_grid_experiment(
    *,
    size: int = 8,
    slip: float = 0.2,
    demos: int = 5,
    trials: int = 100,
    seed: int = 0,
    methods: Iterable[str] = METHODS,
    demonstrator: str = DEMONSTRATOR,
    config: DoubleQConfig | None = None,
    aggregate: str = GRID_AGGREGATE,
    sessions_dir: str | Path | None = None,
    progress: ProgressCallback | None = None,
) -> GridExperimentResult:
    """Run the grid experiment once; every method sees the same map and demonstrations.

    Parameters
    ----------
    size, slip : the map (generated from `seed`, obstacle density from the task).
    demos : number of synthetic demonstrations.
    trials : greedy evaluation episodes per method.
    seed : one seed for everything (map, demonstrations, training, evaluation).
    methods : a subset of `METHODS`, in any order.
    demonstrator : the synthetic grid clicker that records the demonstrations.
    config : Double-Q settings shared by all learners (episodes default to the map size).
    aggregate : how ramp rewards combine demonstrations through a state ("max" or "mean").
    sessions_dir : keep the recorded sessions there (default: a temporary folder).
    progress : `progress(done, total, message)` per phase; False cancels.
    """

    methods = tuple(methods)
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        raise ConfigError(f"unknown methods {unknown}; choose from {', '.join(METHODS)}")
    if demos < 1:
        raise ConfigError(f"the experiment needs at least one demonstration, got {demos}")
    if not 0.0 <= slip < 1.0:
        raise ConfigError(f"slip must be in [0, 1), got {slip}")
    task = grid_task(size)
    env = task.make_env(nrow=size, ncol=size, slip=slip, map_seed=seed)
    grid = env.unwrapped
    model = TabularModel.from_env(grid)
    base_config = config or DoubleQConfig()
    if base_config.max_steps is None:
        base_config = replace(base_config, max_steps=grid.max_steps)
    irl_config = replace(base_config, reward_scale=IRL_REWARD_SCALE)
    evaluation_seed = 1_000_000 + 1000 * seed
    shared = _Clock()
    total_steps = 2 + len(methods)
    report(progress, 0, total_steps, "recording demonstrations")

    with tempfile.TemporaryDirectory(prefix="peg-grid-") as scratch:
        folder = Path(sessions_dir) if sessions_dir is not None else Path(scratch)
        sessions = shared.run(
            "record",
            lambda: record_grid_demonstrations(
                task, env, demos, seed=1000 * seed, out_dir=folder, demonstrator=demonstrator
            ),
        )
    report(progress, 1, total_steps, "scoring")
    states = demo_states(sessions)
    rho = shared.run("score", lambda: robustness_matrix(sessions, task))
    report(progress, 2, total_steps, "learning")

    results: dict[str, MethodResult] = {}
    learned_edges: tuple[tuple[str, str], ...] = ()
    peglearn_scores = np.zeros(len(sessions))
    for index, method in enumerate(methods):
        clock = _Clock()
        fit_steps = None
        rng = np.random.default_rng([seed, index])
        if method in ("peglearn", "manual"):
            training = train_grid_policy(
                task,
                sessions,
                env=env,
                graph="learned" if method == "peglearn" else "manual",
                seed=rng,
                config=base_config,
                rho=rho,
                aggregate=aggregate,
            )
            clock.phases.update(training.phases)
            if method == "peglearn":
                learned_edges = tuple((str(a), str(b)) for a, b in training.graph.edges)
                peglearn_scores = training.scores
            actions = training.policy.actions
        elif method in ("maxent_irl", "mce_irl"):
            fit = maxent_irl if method == "maxent_irl" else mce_irl
            fitted = clock.run("rewards", lambda f=fit: f(model, states))
            fit_steps = fitted.iterations
            policy = clock.run(
                "training",
                lambda r=fitted.rewards, g=rng: train_double_q(
                    model,
                    r,
                    rng=g,
                    config=irl_config,
                    start_states=np.concatenate(states).tolist(),
                ),
            )
            actions = policy.actions
        else:
            plan = clock.run("planning", lambda: plan_safe_reach(model))
            actions = plan.actions
        evaluation = clock.run(
            "evaluation",
            lambda a=actions: evaluate_policy(env, a, trials=trials, seed=evaluation_seed),
        )
        exact = success_probability(model, actions, grid.max_steps)
        results[method] = MethodResult(method, evaluation, clock.phases, exact, fit_steps)
        report(progress, 3 + index, total_steps, method)

    optimum = plan_safe_reach(model).success_probability[model.start_state]
    env.close()
    return GridExperimentResult(
        size=size,
        slip=slip,
        demos=demos,
        trials=trials,
        seed=seed,
        demonstrator=demonstrator,
        desc=tuple(grid.desc),
        methods=results,
        shared_phases=shared.phases,
        demo_scores=tuple(float(s) for s in peglearn_scores),
        demo_outcomes=tuple(str(s.outcome) for s in sessions),
        learned_edges=learned_edges,
        optimal_probability=float(optimum),
    )


def _sweep_run(options: dict[str, Any]) -> GridExperimentResult:
    """One run of the sweep; module level so that a process pool can pickle it."""
    return run_grid_experiment(**options)


def run_grid_sweep(
    *,
    sizes: Sequence[int] = (5, 8, 15),
    slips: Sequence[float] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8),
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    demos: int | Sequence[int] = 5,
    trials: int = 100,
    methods: Iterable[str] = METHODS,
    demonstrator: str = DEMONSTRATOR,
    workers: int | ScaleOut = 1,
    progress: ProgressCallback | None = None,
) -> list[GridExperimentResult]:
    """`run_grid_experiment` for every size x slip x demonstrations count x seed, in that order.

    `workers > 1` runs them in a process pool, a `ScaleOut` as Dask tasks on a cluster;
    every run is seeded on its own, so the results do not depend on where they ran.
    """
    methods = tuple(methods)
    counts = (demos,) if isinstance(demos, int) else tuple(demos)
    shared = {"trials": trials, "methods": methods, "demonstrator": demonstrator}
    runs = [
        {"size": size, "slip": slip, "seed": seed, "demos": count, **shared}
        for size in sizes
        for slip in slips
        for count in counts
        for seed in seeds
    ]
    scaleout = workers if isinstance(workers, ScaleOut) else ScaleOut(workers=workers)
    report(progress, 0, len(runs), "grid sweep")
    return run_units(
        _sweep_run,
        [(options,) for options in runs],
        scaleout,
        progress=progress,
        describe=lambda unit: f"{unit[0]['size']}x{unit[0]['size']} slip {unit[0]['slip']}",
    )


def run_record(result: GridExperimentResult) -> dict[str, Any]:
    """One run as a JSON-ready dict: a row of the sweep's `.json`, which can be redrawn."""
    return {
        "size": result.size,
        "slip": result.slip,
        "seed": result.seed,
        "demos": result.demos,
        "trials": result.trials,
        "demonstrator": result.demonstrator,
        "optimal_probability": result.optimal_probability,
        "demo_outcomes": list(result.demo_outcomes),
        "methods": result.to_json(),
        "exact_success": {name: m.exact_success for name, m in result.methods.items()},
        "fit_steps": {
            name: m.fit_steps for name, m in result.methods.items() if m.fit_steps is not None
        },
    }


def _sweep_means(runs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (size, slip, demos): mean over seeds of every method's numbers."""
    groups: dict[tuple[int, float, int], list[dict[str, Any]]] = {}
    for run in runs:
        groups.setdefault((run["size"], run["slip"], run["demos"]), []).append(run)
    rows = []
    for (size, slip, demos), members in sorted(groups.items()):
        methods = [m for m in METHODS if m in members[0]["methods"]]
        rows.append(
            {
                "size": size,
                "slip": slip,
                "demos": demos,
                "seeds": len(members),
                "optimal_probability": float(np.mean([r["optimal_probability"] for r in members])),
                "methods": {
                    m: {
                        key: float(np.mean([r["methods"][m][key] for r in members]))
                        for key in SUMMARY_KEYS
                    }
                    for m in methods
                },
                "exact_success": {
                    m: float(np.mean([r["exact_success"][m] for r in members]))
                    for m in methods
                    if all(m in r.get("exact_success", {}) for r in members)
                },
            }
        )
    return rows


def write_sweep_report(
    results: Sequence[GridExperimentResult | dict[str, Any]],
    out_dir: str | Path,
    *,
    name: str = "grid-sweep",
) -> list[Path]:
    """Write `NAME.md` (means over seeds), `NAME.png` (success rates) and `NAME.json` (each run).

    `results` are runs or their `run_record` dicts (a sweep's `.json`, to redraw it). The plot
    has one panel per size, success against slip; against the number of demonstrations when
    only that varies; per seed when neither does.
    """
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not results:
        raise ConfigError("the sweep produced no results to report")
    runs = [r if isinstance(r, dict) else run_record(r) for r in results]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    means = _sweep_means(runs)
    methods = list(means[0]["methods"])
    clickers = ", ".join(sorted({run.get("demonstrator", "good") for run in runs}))

    lines = [
        f"# {name}: success rate by size, slip and demonstrations",
        "",
        f"Mean over {means[0]['seeds']} seeds per row, {runs[0]['trials']} greedy trials per run, "
        f"demonstrations by the {clickers} clicker. Cells: success % / hard-violation %. "
        "`optimum P` is value iteration's exact success probability on the same maps.",
        "",
        "| size | slip | demos | optimum P | " + " | ".join(methods) + " |",
        "|---|---|---|---|" + "---|" * len(methods),
    ]
    for row in means:
        cells = [
            f"{row['methods'][m]['success_rate']:.0%} / {row['methods'][m]['violation_rate']:.0%}"
            for m in methods
        ]
        lines.append(
            f"| {row['size']} | {row['slip']:g} | {row['demos']} | "
            f"{row['optimal_probability']:.2f} | " + " | ".join(cells) + " |"
        )
    exact_rows = [row for row in means if row["exact_success"]]
    if exact_rows:
        lines += [
            "",
            "Exact success probability of the same policies on the true model (within the "
            "env's step cap), mean over the seeds: the trials above without their sampling noise.",
            "",
            "| size | slip | demos | " + " | ".join(methods) + " |",
            "|---|---|---|" + "---|" * len(methods),
        ]
        for row in exact_rows:
            cells = [f"{row['exact_success'].get(m, float('nan')):.1%}" for m in methods]
            lines.append(
                f"| {row['size']} | {row['slip']:g} | {row['demos']} | " + " | ".join(cells) + " |"
            )
    fitted = [m for m in methods if all(m in run.get("fit_steps", {}) for run in runs)]
    if fitted:
        steps = ", ".join(
            f"{m} {np.median([run['fit_steps'][m] for run in runs]):g} / "
            f"{max(run['fit_steps'][m] for run in runs)}"
            for m in fitted
        )
        lines += [
            "",
            f"L-BFGS steps to converge (gradient max-norm <= {IRL_TOLERANCE:g}), median / max "
            f"over the {len(runs)} runs: {steps}.",
        ]
    markdown = out / f"{name}.md"
    markdown.write_text("\n".join(lines) + "\n", encoding="utf-8")

    slips = {row["slip"] for row in means}
    counts = {row["demos"] for row in means}
    x_key = "slip" if len(slips) > 1 else "demos" if len(counts) > 1 else "seed"
    labels = {"slip": "slip", "demos": "demonstrations", "seed": "seed"}
    sizes = sorted({row["size"] for row in means})
    figure, axes = plt.subplots(1, len(sizes), figsize=(4.5 * len(sizes), 3.8), squeeze=False)
    for axis, size in zip(axes[0], sizes, strict=True):
        rows = [row for row in (runs if x_key == "seed" else means) if row["size"] == size]
        rows.sort(key=lambda row: row[x_key])
        xs = [row[x_key] for row in rows]
        for method in methods:
            ys = [row["methods"][method]["success_rate"] for row in rows]
            axis.plot(xs, ys, marker="o", label=method, linestyle="-" if x_key != "seed" else ":")
        title = f"{size}x{size}"
        if x_key != "slip":
            title += f", slip {rows[0]['slip']:g}"
        if x_key == "seed":
            title += f", {rows[0]['demos']} demonstrations"
        axis.set_title(title)
        axis.set_xlabel(labels[x_key])
        axis.set_ylim(-0.02, 1.02)
        axis.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate")
    axes[0][-1].legend(loc="lower left", fontsize=8)
    figure.tight_layout()
    plot = out / f"{name}.png"
    figure.savefig(plot, dpi=110)
    plt.close(figure)

    raw = out / f"{name}.json"
    raw.write_text(json.dumps(runs, indent=1) + "\n", encoding="utf-8")
    return [markdown, plot, raw]
