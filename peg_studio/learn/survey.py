"""A rating survey against PeGLearn: per batch, the raters' ordering of the specifications beside
the one PeGLearn learns from the same demonstrations' STL robustness.

Raters rate batches of demonstrations (Likert 1..5 per specification) and order the
specifications by priority; a batch's graph is learned from its attentive raters' ratings.
Orderings are compared on one scale, [0, 3]: a specification placed above all others
scores 3, one below all others 0 (the rater's stated order: ``3 (n - 1 - position) / (n - 1)``;
a performance graph: ``3 |descendants| / (n - 1)``, the specifications it has priority
over). The raters' side is a mean with its standard deviation over raters, PeGLearn's one
value per batch, as in the paper's comparison of "user" and "auto" ratings [1]_.

References
----------
.. [1] A. G. Puranic, J. V. Deshmukh, S. Nikolaidis, "Learning Performance Graphs from
   Demonstrations via Task-Based Evaluations", IEEE RA-L 8(1), 2023.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError
from peg_studio.learn.graph import LearnedGraph, learn_graph
from peg_studio.learn.ratings import Ratings, ratings_z

__all__ = [
    "ORDERING_SCALE",
    "BatchComparison",
    "compare_batches",
    "graph_levels",
    "priority_levels",
    "render_orderings",
]

ORDERING_SCALE = 3.0


def priority_levels(order: Sequence[str], criteria: Sequence[str]) -> NDArray[np.float64]:
    """A stated priority order (most important first) on the [0, 3] scale, in `criteria` order.

    >>> priority_levels(["b", "a", "c"], ["a", "b", "c"]).tolist()
    [1.5, 3.0, 0.0]
    """
    n = len(criteria)
    place = {name: position for position, name in enumerate(order)}
    if sorted(place) != sorted(criteria):
        raise ConfigError(f"priority {'>'.join(order)} does not order {', '.join(criteria)} once")
    return np.array([ORDERING_SCALE * (n - 1 - place[c]) / max(n - 1, 1) for c in criteria])


def graph_levels(graph: nx.DiGraph, criteria: Sequence[str]) -> NDArray[np.float64]:
    """A performance graph's ordering on the [0, 3] scale: how many specs each is above.

    >>> graph_levels(nx.DiGraph([("a", "b"), ("b", "c")]), ["a", "b", "c"]).tolist()
    [3.0, 1.5, 0.0]
    """
    n = len(criteria)
    return np.array(
        [ORDERING_SCALE * len(nx.descendants(graph, c)) / max(n - 1, 1) for c in criteria]
    )


@dataclass(frozen=True)
class BatchComparison:
    """One batch: its demonstrations, attentive raters, both graphs and both orderings."""

    batch: str
    demos: tuple[str, ...]
    raters: tuple[str, ...]
    rater_graph: LearnedGraph
    """PeGLearn's graph from the attentive raters' Likert ratings of the batch."""
    stl_graph: nx.DiGraph | None
    """PeGLearn's graph from the demonstrations' STL robustness (None: not scored)."""
    user: NDArray[np.float64]
    """Each attentive rater's stated order on [0, 3]: shape (raters, criteria)."""
    auto: NDArray[np.float64] | None
    """`stl_graph`'s ordering on [0, 3], shape (criteria,)."""


def compare_batches(
    ratings: Ratings,
    stl_graph: Callable[[Sequence[str]], nx.DiGraph] | None = None,
    *,
    aggregate: str = "sum",
) -> list[BatchComparison]:
    """Per batch of a survey (in order of first appearance), with careless raters left out.

    `stl_graph(demos)` gives PeGLearn's graph from the named demonstrations' STL scores.
    """
    if "batch" not in ratings.survey:
        raise ConfigError(
            f"{ratings.path.name} has no batch column: not a rating survey "
            "(peg-studio study export writes one)"
        )
    attentive = ratings.attentive()
    batches = tuple(dict.fromkeys(str(b) for b in attentive.survey["batch"]))
    raters = attentive.survey.get("rater", ("",) * len(attentive.demos))
    priorities = attentive.survey.get("priority", ())
    comparisons = []
    for batch in batches:
        rows = [i for i, b in enumerate(attentive.survey["batch"]) if b == batch]
        part = attentive.select(rows)
        z = ratings_z(part.values, part.scale)
        learned = learn_graph(z, part.criteria, aggregate=aggregate)
        demos = tuple(dict.fromkeys(part.demos))
        who = tuple(dict.fromkeys(str(raters[i]) for i in rows))
        stated = {str(raters[i]): cast(tuple[str, ...], priorities[i]) for i in rows if priorities}
        user = np.array(
            [priority_levels(stated[r], part.criteria) for r in who if r in stated]
        ).reshape(-1, len(part.criteria))
        graph = stl_graph(demos) if stl_graph is not None else None
        auto = graph_levels(graph, part.criteria) if graph is not None else None
        comparisons.append(BatchComparison(batch, demos, who, learned, graph, user, auto))
    if not comparisons:
        raise ConfigError(
            f"{ratings.path.name}: every rater failed the attention check; nothing to compare"
        )
    return comparisons


def render_orderings(
    comparisons: Sequence[BatchComparison], criteria: Sequence[str], path: str | Path
) -> Path:
    """A PNG with one panel per batch: per spec the raters' ordering (mean, error bar one
    standard deviation over raters) beside PeGLearn's from STL, both on [0, 3]."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(max(4.0, 3.2 * len(comparisons)), 3.6), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(comparisons), squeeze=False)[0]
    x = np.arange(len(criteria))
    width = 0.38
    for ax, comparison in zip(axes, comparisons, strict=True):
        if len(comparison.user):
            mean = comparison.user.mean(axis=0)
            spread = comparison.user.std(axis=0)
            ax.bar(
                x - width / 2, mean, width, yerr=spread, capsize=3, label="raters", color="#4f86c6"
            )
        if comparison.auto is not None:
            ax.bar(x + width / 2, comparison.auto, width, label="PeGLearn (STL)", color="#e0a030")
        ax.set_title(f"{comparison.batch} ({len(comparison.raters)} raters)", fontsize=9)
        ax.set_xticks(x, list(criteria), rotation=20, fontsize=8)
        ax.set_ylim(0, ORDERING_SCALE + 0.5)
        ax.set_ylabel("priority (0 lowest, 3 highest)", fontsize=8)
    axes[0].legend(fontsize=8, loc="upper right")
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path)
    return path
