"""Live monitoring of nested formulas: the cost of one step stays flat as the take grows.

Run: .venv/bin/python bench/bench_monitor.py
For each formula, a `PrefixMonitor` is fed 1e5 random samples; the table gives
the median cost of a step over the 1,000 steps ending at step 1e3, 1e4 and 1e5
(the median: other processes on the machine add spikes), and, for comparison,
what recomputing the whole prefix offline costs at 1e4 samples, once a step
(the way to get a nested formula's live value before the monitor handled it).
"""

from __future__ import annotations

import time

import numpy as np

from peg_studio.stl import PrefixMonitor, robustness

FORMULAS = (
    "G(p > 0 -> F[0,50] q > 0)",
    "G(d_obs >= 1) and F[0,400](d_goal < 1)",
    "(p > -2) U (historically(q > -3) and F[10,60] q > 1)",
)
CHECKPOINTS = (1_000, 10_000, 100_000)
WINDOW = 1_000  # steps averaged before each checkpoint


def main() -> None:
    rng = np.random.default_rng(0)
    total = CHECKPOINTS[-1]
    trace = {name: rng.normal(size=total) for name in ("p", "q", "d_obs", "d_goal")}
    steps = [{name: float(values[i]) for name, values in trace.items()} for i in range(total)]
    header = "  ".join(f"{n:>9,}" for n in CHECKPOINTS)
    print(f"{'formula':<52}  us/step at {header}   offline prefix at 1e4")
    for formula in FORMULAS:
        monitor = PrefixMonitor(formula)
        per_step = []
        timings = []
        for index, step in enumerate(steps, start=1):
            began = time.perf_counter()
            monitor.update(step)
            timings.append(time.perf_counter() - began)
            if index in CHECKPOINTS:
                per_step.append(1e6 * float(np.median(timings[-WINDOW:])))
        assert monitor.value == robustness(formula, trace)[0]  # exact on the whole take
        prefix = {name: values[:10_000] for name, values in trace.items()}
        began = time.perf_counter()
        for _ in range(20):
            robustness(formula, prefix)
        offline = 1e6 * (time.perf_counter() - began) / 20
        cells = "  ".join(f"{value:>9.1f}" for value in per_step)
        print(f"{formula:<52}  {'':>11}{cells}   {offline:>9.1f}")


if __name__ == "__main__":
    main()
