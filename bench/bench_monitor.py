"""Live monitoring: the cost of one step stays flat as the take grows, simple specs stay cheap.

    .venv/bin/python bench/bench_monitor.py [--steps 100000] [--baselines 22a0940 26d9186 155e30b]

For each formula, a `PrefixMonitor` is fed 1e5 random samples; the table gives
the median cost of a step over the 1,000 steps ending at step 1e3, 1e4 and 1e5
(the median: other processes on the machine add spikes) and the CPU time of
the whole run per step. Side by side, in the same run: the monitors of
`--baselines` (git revisions; by default the last one before nested formulas
were monitored, the one that monitored nested bounded formulas first, and the
last one before open values under open values were; "-" where it refused the
formula) at 1e4 steps, and what
recomputing the whole prefix offline costs at 1e4 samples, once a step (the
way to get a nested formula's live value without the monitor).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from peg_studio.errors import SpecError
from peg_studio.stl import PrefixMonitor, robustness

SIMPLE = (
    "G(d_obs >= 1)",
    "F[0,400](d_goal < 1)",
    "G(d_obs >= 1) and F[0,400](d_goal < 1)",
    "(v < 2) U[0,50] (d_goal < 5)",
)
NESTED_BOUNDED = (
    "G(p > 0 -> F[0,50] q > 0)",
    "(p > -2) U (historically(q > -3) and F[10,60] q > 1)",
    "G(rise(p > 0) -> F[0,20] fall(q > 0))",
)
NESTED_UNBOUNDED = (
    "G(p > 0 -> F q > 0)",
    "G(F p > 1)",
    "F(G q > -3)",
    "G(p > 0 -> F(q > 1 and next p > 0))",
    "G[0,500](p > 1 -> F[0,20] q > 0 or G q > -4)",
)
OPEN_UNDER_OPEN = (
    "once(F p > 0)",
    "p > 0 since (G q > 0)",
    "(G p > 0) U q > 0",
    "G(F(G p > 0))",
    "G(F p > 0 or F q > 0)",
    "F[0,5](G[0,2](F p > 1))",
)
CHECKPOINTS = (1_000, 10_000, 100_000)
WINDOW = 1_000  # steps before each checkpoint


def baseline_monitor(revision: str, index: int) -> type:
    """`PrefixMonitor` as it was at `revision`, loaded from git into a module of its own."""
    root = Path(__file__).resolve().parents[1]
    text = subprocess.run(
        ["git", "show", f"{revision}:peg_studio/stl/monitor.py"],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    name = f"baseline_monitor_{index}"
    path = Path(tempfile.mkdtemp()) / f"{name}.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    monitor_type: type = module.PrefixMonitor
    return monitor_type


def run(
    monitor_type: type, formula: str, steps: list[dict[str, float]]
) -> tuple[list[float], float, float]:
    """Median us per step before each checkpoint within len(steps), CPU us per step overall,
    and the last value."""
    monitor = monitor_type(formula)
    timings = []
    medians = []
    cpu = time.process_time()
    for index, step in enumerate(steps, start=1):
        began = time.perf_counter()
        monitor.update(step)
        timings.append(time.perf_counter() - began)
        if index in CHECKPOINTS:
            medians.append(1e6 * float(np.median(timings[-WINDOW:])))
    cpu_per_step = 1e6 * (time.process_time() - cpu) / len(steps)
    return medians, cpu_per_step, monitor.value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=CHECKPOINTS[-1])
    parser.add_argument(
        "--baselines", nargs="*", default=["22a0940", "26d9186", "155e30b"], metavar="REVISION"
    )
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    total = args.steps
    names = ("p", "q", "d_obs", "d_goal", "v")
    trace = {name: rng.normal(size=total) for name in names}
    steps = [{name: float(values[i]) for name, values in trace.items()} for i in range(total)]
    baselines = [baseline_monitor(revision, i) for i, revision in enumerate(args.baselines)]
    shown = [n for n in CHECKPOINTS if n <= total]
    header = " | ".join(f"{n:,}" for n in shown)
    old_columns = "".join(f" {revision} us/step at 1e4 |" for revision in args.baselines)
    print(
        f"| formula | us/step at {header} | CPU us/step |{old_columns} offline prefix at 1e4 (us) |"
    )
    columns = len(shown) + 3 + len(baselines)
    print("| --- |" + " ---: |" * columns)
    for group, formulas in (
        ("simple", SIMPLE),
        ("nested, bounded inside", NESTED_BOUNDED),
        ("nested, unbounded inside", NESTED_UNBOUNDED),
        ("open values under open values", OPEN_UNDER_OPEN),
    ):
        print(f"| *{group}* |" + " |" * columns)
        for formula in formulas:
            medians, cpu, value = run(PrefixMonitor, formula, steps)
            assert value == robustness(formula, trace)[0]  # exact on the whole take
            old = []
            for baseline in baselines:
                try:
                    old.append(f"{run(baseline, formula, steps[:10_000])[0][1]:.1f}")
                except SpecError:
                    old.append("-")
            prefix = {name: values[:10_000] for name, values in trace.items()}
            began = time.perf_counter()
            for _ in range(20):
                robustness(formula, prefix)
            offline = 1e6 * (time.perf_counter() - began) / 20
            cells = " | ".join(f"{value:.1f}" for value in medians)
            old_cells = "".join(f" {cell} |" for cell in old)
            print(f"| `{formula}` | {cells} | {cpu:.1f} |{old_cells} {offline:.0f} |", flush=True)


if __name__ == "__main__":
    main()
