"""Benchmark: our STL engine against rtamt 0.4 on random signals, full robustness signal.

    .venv/bin/python bench/bench_stl.py [--sizes 200 1000 ... 1000000] [--repeats 15]
        [--only rise unless ...]

Times the same formulas with both engines in one run and prints a markdown
table: best-of-`repeats` wall (and CPU) time of `robustness` (ours) and one rtamt
evaluation (parsing and list conversion excluded), their ratio, and the
largest difference between the two results. rtamt's offline loops cost
O(N W) for a window of W samples and O(N W^2) for bounded until, so it is
always run on the smallest size and beyond only where its time extrapolated
from the largest size it ran stays within `--rtamt-budget` seconds; other
cells say "skipped" with the prediction.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, as the targets say

import argparse
import time
import warnings

import numpy as np

from peg_studio.stl import parse, robustness, robustness_at_start_batch

# (formula template, exponent of N in rtamt's cost: T = N - 1 makes the window grow with N)
FORMULAS = [
    ("G[0,T](x>=1)", 2),
    ("F[0,T](y<1)", 2),
    ("(x>=1) U[0,T] (y<1)", 3),
    ("G[0,50](x>=1)", 1),
    ("F[10,100](y<1)", 1),
    ("F[0,T](G[0,20](x>=0))", 2),
    ("rise(x>=1) or fall(y<1)", 1),
    ("prev(x>=1) and next(y<1)", 1),
    ("((x>=1) iff (y<1)) or ((x>=0) xor (y<0))", 1),
    ("(x>=1) unless[0,50] (y<1)", 1),
    ("sqrt(pow(x,2) + pow(y,2)) <= exp(1)", 1),
]
TARGETS_MS = {  # at N = 1e6 on one core
    "G[0,T](x>=1)": 10,
    "F[0,T](y<1)": 10,
    "(x>=1) U[0,T] (y<1)": 20,
    "G[0,50](x>=1)": 20,
    "F[10,100](y<1)": 20,
    "F[0,T](G[0,20](x>=0))": 25,
    "rise(x>=1) or fall(y<1)": 20,
    "prev(x>=1) and next(y<1)": 20,
    "((x>=1) iff (y<1)) or ((x>=0) xor (y<0))": 30,
    "(x>=1) unless[0,50] (y<1)": 45,  # G[0,50] and U[0,50] together
    "sqrt(pow(x,2) + pow(y,2)) <= exp(1)": 30,
}


def signals(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"x": rng.normal(1.0, 1.0, n), "y": rng.normal(1.0, 1.0, n)}


def time_ours(
    text: str, data: dict[str, np.ndarray], repeats: int
) -> tuple[float, float, np.ndarray]:
    """Best wall and best CPU time of `repeats` evaluations, and the result."""
    formula = parse(text)
    best, best_cpu, result = float("inf"), float("inf"), None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = robustness(formula, data)
        best = min(best, time.perf_counter() - start)
        best_cpu = min(best_cpu, time.process_time() - start_cpu)
    return best, best_cpu, result


def time_rtamt(text: str, data: dict[str, np.ndarray]) -> tuple[float, np.ndarray]:
    import rtamt

    spec = rtamt.StlDiscreteTimeSpecification()
    for name in data:
        spec.declare_var(name, "float")
    spec.spec = text
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec.parse()
        n = len(next(iter(data.values())))
        dataset = {
            "time": list(range(n)),
            **{name: values.tolist() for name, values in data.items()},
        }
        start = time.perf_counter()
        result = spec.evaluate(dataset)
        elapsed = time.perf_counter() - start
    return elapsed, np.array([value for _, value in result], dtype=np.float64)


def max_difference(ours: np.ndarray, reference: np.ndarray) -> float:
    same_infinity = np.isinf(ours) & (ours == reference)
    if np.any(np.isinf(ours) != np.isinf(reference)) or np.any(np.isinf(ours) & ~same_infinity):
        return float("inf")
    finite = ~np.isinf(ours)
    return float(np.max(np.abs(ours[finite] - reference[finite]), initial=0.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200, 10**3, 10**4, 10**5, 10**6])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--rtamt-budget", type=float, default=20.0, metavar="SECONDS")
    parser.add_argument(
        "--only", nargs="+", metavar="TEXT", help="only the formulas containing one of these"
    )
    args = parser.parse_args()
    formulas = [
        entry for entry in FORMULAS if not args.only or any(part in entry[0] for part in args.only)
    ]

    print(
        "| formula | N | ours (ms) | ours CPU (ms) | ours per 1e6 samples (ms) | rtamt (ms) "
        "| rtamt / ours | max abs diff | target at 1e6 (ms) |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    notes = []
    for template, exponent in formulas:
        # rtamt always runs on the smallest size; beyond, its time is extrapolated from
        # the largest size it ran
        measured_n, measured = args.sizes[0], 0.0
        for n in args.sizes:
            text = template.replace("[0,T]", f"[0,{n - 1}]")
            data = signals(n)
            ours, ours_cpu, result = time_ours(text, data, args.repeats)
            predicted = measured * (n / measured_n) ** exponent
            if predicted <= args.rtamt_budget:
                reference_time, reference = time_rtamt(text, data)
                measured_n, measured = n, reference_time
                rtamt_cell = f"{reference_time * 1e3:.1f}"
                ratio = f"{reference_time / ours:.0f}x"
                difference = f"{max_difference(result, reference):.1e}"
            else:
                shown = f"{predicted:.0f}" if predicted < 1e5 else f"{predicted:.0e}"
                rtamt_cell, ratio, difference = f"skipped (~{shown} s)", "-", "-"
                notes.append((template, n, predicted))
            target = TARGETS_MS[template] if n == 10**6 else ""
            print(
                f"| `{template}` | {n:,} | {ours * 1e3:.2f} | {ours_cpu * 1e3:.2f} | "
                f"{ours * 1e9 / n:.1f} | "
                f"{rtamt_cell} | {ratio} | {difference} | {target} |",
                flush=True,
            )
    if notes:
        print(
            f"\nrtamt skipped where its time extrapolated from the largest N it ran exceeds "
            f"{args.rtamt_budget:g} s: its windows cost O(N W) and bounded until O(N W^2), "
            "with W = N for the [0,T] formulas."
        )
    if not args.only:
        batch_table(args.repeats)


BATCH_SPEC = "G(d_obs >= 3) and F[0, 400](d_goal < 1) or (v < 2 U[0, 50] d_goal < 5)"
BATCH_WORKLOADS = [(10_000, 10, 60), (1000, 300, 3000)]  # (traces, shortest, longest): grid, car


def batch_table(repeats: int, seed: int = 1) -> None:
    """Many demonstrations of different lengths, one spec: batch call vs one call per trace."""
    print(f"\nBatch scoring of `{BATCH_SPEC}` at t = 0, traces of random lengths\n")
    print("| traces | lengths | samples | one call per trace (ms) | batch (ms) | speed-up |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: |")
    formula = parse(BATCH_SPEC)
    for traces, shortest, longest in BATCH_WORKLOADS:
        rng = np.random.default_rng(seed)
        lengths = rng.integers(shortest, longest + 1, size=traces)
        names = ("d_obs", "d_goal", "v")
        demos = [{name: rng.normal(3.0, 2.0, n) for name in names} for n in lengths]
        loop, batch = float("inf"), float("inf")
        for _ in range(max(1, repeats // 2)):
            start = time.perf_counter()
            one_by_one = [robustness(formula, demo)[0] for demo in demos]
            loop = min(loop, time.perf_counter() - start)
            start = time.perf_counter()
            batched = robustness_at_start_batch(formula, demos)
            batch = min(batch, time.perf_counter() - start)
        assert np.array_equal(np.array(one_by_one), batched)
        print(
            f"| {traces} | {shortest}..{longest} | {int(lengths.sum())} | {loop * 1e3:.0f} | "
            f"{batch * 1e3:.0f} | {loop / batch:.1f}x |",
            flush=True,
        )


if __name__ == "__main__":
    main()
