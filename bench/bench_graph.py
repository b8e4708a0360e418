"""How much PeGLearn adds over the manual DAG, and what votes with cycle removal cost.

Run: .venv/bin/python bench/bench_graph.py
The grid pipeline scores a few demonstrations on three specs; the budget for
learning the graph instead of taking the task's manual DAG is 10 ms.
"""

from __future__ import annotations

import time

import numpy as np

from peg_studio.learn.graph import demo_scores, learn_graph, manual_graph, node_weights, z_matrix

GRID_SPECS = ("avoid_obstacles", "reach_goal", "reach_goal_fast")
GRID_DAG = (
    ("avoid_obstacles", "reach_goal"),
    ("avoid_obstacles", "reach_goal_fast"),
    ("reach_goal", "reach_goal_fast"),
)
HARD = (True, False, False)


def median_ms(function, repeats: int = 2000) -> float:
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        timings.append(time.perf_counter() - start)
    return 1000 * float(np.median(timings))


def main() -> None:
    rng = np.random.default_rng(0)
    for demos in (5, 20, 100):
        rho = rng.normal(size=(demos, len(GRID_SPECS)))

        def learned(rho=rho):
            Z = z_matrix(rho)
            graph = learn_graph(Z, GRID_SPECS, hard=HARD, hard_above_soft=True).graph
            return demo_scores(Z, node_weights(graph, GRID_SPECS))

        def manual(rho=rho):
            Z = z_matrix(rho)
            graph = manual_graph(GRID_SPECS, GRID_DAG, hard=HARD)
            return demo_scores(Z, node_weights(graph, GRID_SPECS))

        peg, base = median_ms(learned), median_ms(manual)
        print(
            f"{demos:4d} demos x 3 specs: PeGLearn {peg:.3f} ms, manual DAG {base:.3f} ms, "
            f"added {peg - base:.3f} ms"
        )
    for n in (6, 8, 12):
        names = [f"s{i}" for i in range(n)]
        Z = rng.uniform(size=(7, n))
        cost = median_ms(lambda Z=Z, names=names: learn_graph(Z, names, aggregate="votes"), 50)
        dropped = len(learn_graph(Z, names, aggregate="votes").dropped_edges)
        method = "exact" if n <= 8 else "greedy"
        print(f"votes, 7 demos x {n} specs ({method}): {cost:.2f} ms, {dropped} edges dropped")


if __name__ == "__main__":
    main()
