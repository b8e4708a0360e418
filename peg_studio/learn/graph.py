"""PeGLearn: the performance graph over a task's specifications, learned from demonstrations.

A performance graph is a DAG whose nodes are specifications; an edge ``a -> b``
means the demonstrators did better on ``a`` than on ``b`` (``a`` has priority).
The graph turns into one weight per specification, the weights into one score
per demonstration, the scores into a ranking. The manual baseline is the same
computation on a hand-written DAG. Graphs save to and load from networkx
node-link JSON. The method, with every decision the paper leaves open, is in
``docs/method.md`` §2-3.

References
----------
.. [1] A. G. Puranic, J. V. Deshmukh, S. Nikolaidis, "Learning Performance
   Graphs from Demonstrations via Task-Based Evaluations", IEEE Robotics and
   Automation Letters 8(1), 2023, doi:10.1109/LRA.2022.3226072.
.. [2] P. Eades, X. Lin, W. F. Smyth, "A fast and effective heuristic for the
   feedback arc set problem", Information Processing Letters 47(6), 1993.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import NamedTuple

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError, PegError
from peg_studio.stl import normalize
from peg_studio.untrusted import load_json_file

__all__ = [
    "AGGREGATES",
    "EXACT_FEEDBACK_ARC_SET_LIMIT",
    "GraphFormatError",
    "LearnedGraph",
    "Ranking",
    "demo_scores",
    "learn_graph",
    "load_graph",
    "local_graphs",
    "manual_graph",
    "minimum_feedback_arc_set",
    "node_weights",
    "rank",
    "ranking",
    "save_graph",
    "z_matrix",
]

AGGREGATES = ("sum", "votes")
EXACT_FEEDBACK_ARC_SET_LIMIT = 8
"""Up to this many nodes the feedback arc set is exact (2^n subsets); beyond, greedy."""


class GraphFormatError(PegError, ValueError):
    """A performance-graph JSON file that cannot be read; names the file."""


@dataclass(frozen=True)
class LearnedGraph:
    """The outcome of :func:`learn_graph`.

    Attributes
    ----------
    graph : nx.DiGraph
        The performance graph; nodes carry ``weight`` (softmax), ``raw_weight``
        (``n - |ancestors|``) and ``hard``; edges carry ``weight``.
    dropped_edges : tuple of (str, str, float)
        Edges removed to make the graph acyclic (``aggregate="votes"``) or to
        put hard specifications above soft ones (``hard_above_soft``), with
        the weight they had; empty when nothing was removed.
    """

    graph: nx.DiGraph
    dropped_edges: tuple[tuple[str, str, float], ...] = ()


def _spec_names(spec_names: Sequence[str]) -> tuple[str, ...]:
    names = tuple(spec_names)
    if not names or not all(isinstance(name, str) and name for name in names):
        raise ConfigError(f"spec names must be non-empty strings, got {list(names)!r}")
    if len(set(names)) != len(names):
        duplicated = sorted({name for name in names if names.count(name) > 1})
        raise ConfigError(f"spec names must be unique; repeated: {', '.join(duplicated)}")
    return names


def _hard_flags(hard: Sequence[bool] | None, names: tuple[str, ...]) -> tuple[bool, ...]:
    if hard is None:
        return (False,) * len(names)
    flags = tuple(bool(flag) for flag in hard)
    if len(flags) != len(names):
        raise ConfigError(
            f"hard has {len(flags)} flags for {len(names)} specs ({', '.join(names)}); "
            "give one True/False per spec"
        )
    return flags


def _z_array(Z: object, n_specs: int) -> NDArray[np.float64]:
    matrix = np.asarray(Z, dtype=np.float64)
    if matrix.ndim == 1 and matrix.size == 0:
        matrix = matrix.reshape(0, n_specs)
    if matrix.ndim != 2 or matrix.shape[1] != n_specs:
        raise ConfigError(
            f"Z must be a demonstrations x specs matrix with {n_specs} columns, "
            f"got shape {matrix.shape}"
        )
    if not np.all(np.isfinite(matrix)):
        rows = sorted({int(i) for i in np.argwhere(~np.isfinite(matrix))[:, 0]})
        raise ConfigError(
            f"Z has NaN or infinite entries in demonstration rows {rows}; "
            "normalize robustness with z_matrix first"
        )
    return matrix


def _margins(Z: NDArray[np.float64], eps: float) -> NDArray[np.float64]:
    """``D[i, a, b] = Z[i, a] - Z[i, b]`` where that exceeds eps, else 0 (local edge weights)."""
    differences = Z[:, :, None] - Z[:, None, :]
    return np.where(differences > eps, differences, 0.0)


def local_graphs(Z: object, spec_names: Sequence[str], *, eps: float = 1e-9) -> list[nx.DiGraph]:
    """The local performance graph of every demonstration (step 1 of PeGLearn).

    Parameters
    ----------
    Z : array_like, shape (m, n)
        Normalized scores, demonstration ``i`` on specification ``j``.
    spec_names : sequence of str
        The ``n`` node names, in the column order of ``Z``.
    eps : float
        Differences of at most ``eps`` are ties and give no edge.

    Returns
    -------
    list of nx.DiGraph
        One graph per row of ``Z``: an edge ``a -> b`` with weight
        ``Z[i, a] - Z[i, b]`` wherever that exceeds ``eps``.

    Raises
    ------
    ConfigError
        If ``Z`` is not an ``(m, n)`` finite matrix or the names are not unique.

    Examples
    --------
    >>> [sorted(g.edges(data="weight")) for g in local_graphs([[1.0, 0.5, 0.5]], ["a", "b", "c"])]
    [[('a', 'b', 0.5), ('a', 'c', 0.5)]]

    Notes
    -----
    ``O(m n^2)`` time and memory. Each local graph is a DAG: it orders the
    specifications by that demonstration's scores.
    """
    names = _spec_names(spec_names)
    margins = _margins(_z_array(Z, len(names)), eps)
    graphs = []
    for demo_margins in margins:
        graph = nx.DiGraph()
        graph.add_nodes_from(names)
        sources, targets = np.nonzero(demo_margins)
        graph.add_weighted_edges_from(
            (names[a], names[b], float(demo_margins[a, b]))
            for a, b in zip(sources, targets, strict=True)
        )
        graphs.append(graph)
    return graphs


def _ordering_exact(weights: NDArray[np.float64]) -> list[int]:
    """The node ordering with the least total weight on backward edges, by DP over subsets."""
    n = len(weights)
    full = (1 << n) - 1
    # into[v][mask]: weight of the edges from v to the nodes in mask (backward if v comes later).
    into = np.zeros((n, 1 << n))
    for mask in range(1, 1 << n):
        low = (mask & -mask).bit_length() - 1
        into[:, mask] = into[:, mask & (mask - 1)] + weights[:, low]
    best = np.full(1 << n, math.inf)
    best[0] = 0.0
    last = np.zeros(1 << n, dtype=np.int64)
    for mask in range(1, 1 << n):
        for v in range(n):
            if mask >> v & 1:
                rest = mask & ~(1 << v)
                cost = best[rest] + into[v, rest]
                if cost < best[mask]:
                    best[mask], last[mask] = cost, v
    order = []
    mask = full
    while mask:
        order.append(int(last[mask]))
        mask &= ~(1 << int(last[mask]))
    return order[::-1]


def _ordering_greedy(weights: NDArray[np.float64]) -> list[int]:
    """Eades-Lin-Smyth (sinks back, sources front, else the largest surplus), then local moves."""
    remaining = list(range(len(weights)))
    front: list[int] = []
    back: list[int] = []
    while remaining:
        changed = True
        while changed:
            changed = False
            for v in list(remaining):
                if not weights[v, remaining].any():
                    back.insert(0, v)
                    remaining.remove(v)
                    changed = True
                elif not weights[remaining, v].any():
                    front.append(v)
                    remaining.remove(v)
                    changed = True
        if remaining:
            surplus = [weights[v, remaining].sum() - weights[remaining, v].sum() for v in remaining]
            chosen = remaining[int(np.argmax(surplus))]
            front.append(chosen)
            remaining.remove(chosen)
    return _improved_by_moves(weights, front + back)


def _improved_by_moves(weights: NDArray[np.float64], order: list[int]) -> list[int]:
    """Local search: move single nodes to their best position while that lowers the cost.

    With v taken out, putting it at position p of the rest makes backward the edges
    from v to the p nodes before it and from the nodes after it to v; the rest's own
    backward edges do not depend on p, so prefix sums price every position at once.
    """
    improved = True
    while improved:
        improved = False
        for v in list(order):
            current = order.index(v)
            rest = order[:current] + order[current + 1 :]
            to_earlier = np.concatenate(([0.0], np.cumsum(weights[v, rest])))
            from_later = np.concatenate((np.cumsum(weights[rest, v][::-1])[::-1], [0.0]))
            costs = to_earlier + from_later
            chosen = int(np.argmin(costs))
            if costs[chosen] < costs[current] - 1e-12:
                order = [*rest[:chosen], v, *rest[chosen:]]
                improved = True
    return order


def minimum_feedback_arc_set(
    graph: nx.DiGraph, *, weight: str = "weight", exact_limit: int = EXACT_FEEDBACK_ARC_SET_LIMIT
) -> list[tuple[object, object]]:
    """Edges of least total weight whose removal leaves ``graph`` acyclic.

    Parameters
    ----------
    graph : nx.DiGraph
        Any directed graph without self-loops; edge weights must be positive.
    weight : str
        Edge attribute holding the weight (missing means 1).
    exact_limit : int
        Strongly connected components of up to this many nodes get a true
        minimum (an arc set splits over the components); larger ones the greedy
        ordering of Eades, Lin and Smyth [2]_ improved by moving single nodes
        to their best position while that helps (an upper bound).

    Returns
    -------
    list of (u, v)
        The edges to drop, in the order of ``graph.edges``; empty for a DAG.

    Raises
    ------
    ConfigError
        If the graph has a self-loop (no ordering can satisfy it).

    Examples
    --------
    >>> G = nx.DiGraph([("a", "b", {"weight": 3}), ("b", "c", {"weight": 2}),
    ...                 ("c", "a", {"weight": 1})])
    >>> minimum_feedback_arc_set(G)
    [('c', 'a')]

    Notes
    -----
    The problem is NP-hard. Only edges inside a strongly connected component
    can lie on a cycle, so each component is solved on its own, and edges
    between components are never dropped. Every acyclic subgraph is the set
    of forward edges of some node ordering, so the exact search is over
    orderings, by dynamic programming over subsets: ``O(2^k k)`` time for a
    component of k nodes. The greedy ordering costs ``O(k^3)`` (dense
    matrices: k is at most the number of specifications) and each pass of the
    local search ``O(k^2)``.
    """
    if any(u == v for u, v in graph.edges):
        loops = [u for u, v in graph.edges if u == v]
        raise ConfigError(f"the graph has self-loops at {loops!r}; remove them first")
    backward: set[tuple[object, object]] = set()
    for component in nx.strongly_connected_components(graph):
        if len(component) < 2:
            continue
        nodes = [node for node in graph.nodes if node in component]
        index = {node: i for i, node in enumerate(nodes)}
        weights = np.zeros((len(nodes), len(nodes)))
        for u, v, w in graph.subgraph(nodes).edges(data=weight, default=1.0):
            weights[index[u], index[v]] = float(w)
        search = _ordering_exact if len(nodes) <= exact_limit else _ordering_greedy
        position = {nodes[v]: p for p, v in enumerate(search(weights))}
        backward.update((u, v) for u, v in graph.subgraph(nodes).edges if position[u] > position[v])
    return [edge for edge in graph.edges if edge in backward]


def _softmax(values: NDArray[np.float64]) -> NDArray[np.float64]:
    shifted = np.exp(values - values.max()) if values.size else values
    return shifted / shifted.sum() if values.size else shifted


def _raw_weights(graph: nx.DiGraph, names: Sequence[str]) -> NDArray[np.float64]:
    n = graph.number_of_nodes()
    return np.array([n - len(nx.ancestors(graph, name)) for name in names], dtype=np.float64)


def node_weights(graph: nx.DiGraph, spec_names: Sequence[str] | None = None) -> NDArray[np.float64]:
    """The softmax-normalized weight of every specification (step 5 of PeGLearn).

    Parameters
    ----------
    graph : nx.DiGraph
        A performance graph (a DAG over the specifications).
    spec_names : sequence of str, optional
        The order of the result; the graph's node order when omitted. Must
        name exactly the graph's nodes.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``softmax(n - |ancestors(phi)|)``: positive, summing to 1, uniform for
        a graph without edges, larger for specifications higher in the graph.

    Raises
    ------
    ConfigError
        If the graph has a cycle or ``spec_names`` differs from its nodes.

    Examples
    --------
    >>> node_weights(nx.DiGraph([("a", "b")]), ["a", "b"]).round(4)
    array([0.7311, 0.2689])

    Notes
    -----
    ``O(n (n + e))`` for n nodes and e edges (one ancestor search per node).
    The weights come from the structure alone, so a graph read from a file
    always gets the weights its edges imply [1]_.
    """
    names = tuple(graph.nodes) if spec_names is None else _spec_names(spec_names)
    if set(names) != set(graph.nodes) or len(names) != graph.number_of_nodes():
        raise ConfigError(
            f"the graph's nodes ({', '.join(map(str, graph.nodes))}) are not the specs "
            f"({', '.join(names)}); learn the graph for this task's specs"
        )
    if not nx.is_directed_acyclic_graph(graph):
        cycle = " -> ".join(str(u) for u, _ in nx.find_cycle(graph))
        raise ConfigError(f"a performance graph must be acyclic; it has the cycle {cycle}")
    return _softmax(_raw_weights(graph, names))


def _annotate(graph: nx.DiGraph, names: tuple[str, ...]) -> None:
    """Store ``raw_weight`` and ``weight`` on every node as Python floats."""
    raw = _raw_weights(graph, names)
    for name, raw_weight, weight in zip(names, raw, _softmax(raw), strict=True):
        graph.nodes[name]["raw_weight"] = int(raw_weight)
        graph.nodes[name]["weight"] = float(weight)


def learn_graph(
    Z: object,
    spec_names: Sequence[str],
    *,
    hard: Sequence[bool] | None = None,
    aggregate: str = "sum",
    hard_above_soft: bool = False,
    eps: float = 1e-9,
) -> LearnedGraph:
    """Learn the global performance graph from a demonstrations x specs matrix.

    Parameters
    ----------
    Z : array_like, shape (m, n)
        Normalized scores: ``tanh(rho / scale)`` for STL specifications
        (:func:`z_matrix`) or ratings mapped to [0, 1]. ``m`` may be 0.
    spec_names : sequence of str
        The ``n`` specification names, in the column order of ``Z``.
    hard : sequence of bool, optional
        Which specifications are hard (stored on the nodes; all soft if omitted).
    aggregate : {"sum", "votes"}
        ``"sum"`` adds the local edge weights over demonstrations;
        ``"votes"`` counts one vote per demonstration. For each pair the
        direction with the larger total wins, with the difference as weight;
        equal totals (within ``eps``) give no edge.
    hard_above_soft : bool
        Add an edge from every hard to every soft specification (dropping any
        soft -> hard edge) before the weights are computed.
    eps : float
        Tolerance for ties, locally and in the totals.

    Returns
    -------
    LearnedGraph
        The DAG and the edges dropped on the way.

    Raises
    ------
    ConfigError
        For a malformed ``Z``, repeated names, a wrong number of hard flags,
        an unknown ``aggregate`` or a negative ``eps``.

    Examples
    --------
    >>> learned = learn_graph([[1.0, 0.0], [0.5, 0.5]], ["reach", "fast"])
    >>> list(learned.graph.edges(data="weight"))
    [('reach', 'fast', 1.0)]
    >>> round(learned.graph.nodes["reach"]["weight"], 4)
    0.7311

    Notes
    -----
    ``O(m n^2)`` numpy work for the totals, then ``O(n^3)`` on the small
    graph. With ``"sum"`` the net total of a pair is (up to local ties) the
    difference of the column sums, so the graph orders the specifications by
    mean score and is acyclic; an eps-level degeneracy that still closes a
    cycle goes through the same feedback-arc-set removal as votes, which is
    exact for ``n <= 8`` and greedy beyond. Weights ``n - |ancestors|``
    through softmax are positive, so a demonstration at least as good as
    another on every specification scores at least as high ([1]_, Theorem 1).
    """
    if aggregate not in AGGREGATES:
        raise ConfigError(f"unknown aggregate {aggregate!r}; choose one of {', '.join(AGGREGATES)}")
    if not eps >= 0:
        raise ConfigError(f"eps must be a non-negative tolerance, got {eps!r}")
    names = _spec_names(spec_names)
    flags = _hard_flags(hard, names)
    matrix = _z_array(Z, len(names))
    margins = _margins(matrix, eps)
    totals = margins.sum(axis=0) if aggregate == "sum" else (margins > 0).sum(axis=0) * 1.0
    net = totals - totals.T

    graph = nx.DiGraph(
        method="peglearn",
        aggregate=aggregate,
        hard_above_soft=bool(hard_above_soft),
        eps=float(eps),
        demonstrations=int(matrix.shape[0]),
    )
    for name, flag in zip(names, flags, strict=True):
        graph.add_node(name, hard=flag)
    sources, targets = np.nonzero(net > eps)
    graph.add_weighted_edges_from(
        (names[a], names[b], float(net[a, b])) for a, b in zip(sources, targets, strict=True)
    )

    dropped: list[tuple[str, str, float]] = []
    if hard_above_soft:
        for (a, flag_a), (b, flag_b) in combinations(zip(names, flags, strict=True), 2):
            if flag_a != flag_b:
                high, low = (a, b) if flag_a else (b, a)
                if graph.has_edge(low, high):
                    dropped.append((low, high, graph.edges[low, high]["weight"]))
                    graph.remove_edge(low, high)
                if not graph.has_edge(high, low):
                    graph.add_edge(high, low, weight=0.0, imposed=True)
    # Cycles now lie inside the hard or inside the soft specs (nothing leads from soft back
    # to hard), so the component-wise arc set below never touches a hard -> soft edge.
    cycle_breakers = minimum_feedback_arc_set(graph)
    dropped.extend((str(u), str(v), graph.edges[u, v]["weight"]) for u, v in cycle_breakers)
    graph.remove_edges_from(cycle_breakers)
    graph.graph["dropped_edges"] = [[u, v, w] for u, v, w in dropped]
    _annotate(graph, names)
    return LearnedGraph(graph=graph, dropped_edges=tuple(dropped))


def manual_graph(
    spec_names: Sequence[str],
    edges: Iterable[tuple[str, str]],
    hard: Sequence[bool] | None = None,
) -> nx.DiGraph:
    """The manual baseline: a hand-written DAG weighted exactly like a learned one.

    Parameters
    ----------
    spec_names : sequence of str
        Every specification of the task (nodes without edges are kept).
    edges : iterable of (str, str)
        ``(a, b)`` means ``a`` has priority over ``b`` (a task's ``manual_dag``).
    hard : sequence of bool, optional
        Which specifications are hard.

    Returns
    -------
    nx.DiGraph
        Nodes with ``weight``, ``raw_weight`` and ``hard``; edges with weight 1.

    Raises
    ------
    ConfigError
        If an edge names an unknown specification, is a self-loop, or the
        edges form a cycle.

    Examples
    --------
    >>> G = manual_graph(["phi1", "phi2", "phi3"],
    ...                  [("phi1", "phi2"), ("phi1", "phi3"), ("phi2", "phi3")])
    >>> [G.nodes[n]["raw_weight"] for n in G]
    [3, 2, 1]

    Notes
    -----
    ``O(n (n + e))``, the cost of the weights.
    """
    names = _spec_names(spec_names)
    flags = _hard_flags(hard, names)
    graph = nx.DiGraph(method="manual", dropped_edges=[])
    for name, flag in zip(names, flags, strict=True):
        graph.add_node(name, hard=flag)
    for a, b in edges:
        unknown = [name for name in (a, b) if name not in graph]
        if unknown:
            raise ConfigError(
                f"manual DAG edge {a} -> {b} names unknown spec {unknown[0]!r}; "
                f"the specs are {', '.join(names)}"
            )
        if a == b:
            raise ConfigError(f"manual DAG edge {a} -> {b} is a self-loop; remove it")
        graph.add_edge(a, b, weight=1.0)
    if not nx.is_directed_acyclic_graph(graph):
        cycle = " -> ".join(u for u, _ in nx.find_cycle(graph))
        raise ConfigError(f"the manual DAG has the cycle {cycle}; remove one of its edges")
    _annotate(graph, names)
    return graph


def demo_scores(Z: object, weights: object) -> NDArray[np.float64]:
    """Each demonstration's score ``r = Z @ w`` (step 5 of PeGLearn).

    Parameters
    ----------
    Z : array_like, shape (m, n)
        Normalized scores.
    weights : array_like, shape (n,)
        Specification weights, e.g. from :func:`node_weights`.

    Returns
    -------
    numpy.ndarray, shape (m,)

    Raises
    ------
    ConfigError
        If the shapes do not match.

    Examples
    --------
    >>> demo_scores([[1.0, 0.0], [0.0, 1.0]], [0.75, 0.25])
    array([0.75, 0.25])

    Notes
    -----
    ``O(m n)``. Exactly monotone in floating point: with non-negative
    weights, a row at least as large as another everywhere scores at least
    as high ([1]_, Theorem 1).
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1:
        raise ConfigError(f"weights must be one number per spec, got shape {w.shape}")
    # Row by row with one summation order for every row (not BLAS, whose kernels may treat
    # rows differently), so that a row >= another everywhere never scores lower, even by an ulp.
    scores: NDArray[np.float64] = np.ascontiguousarray(_z_array(Z, w.size) * w).sum(axis=1)
    return scores


def rank(scores: object) -> NDArray[np.int64]:
    """Rank demonstrations by descending score: 1 is the best; equal scores share a rank.

    Parameters
    ----------
    scores : array_like, shape (m,)

    Returns
    -------
    numpy.ndarray of int, shape (m,)
        ``1 + (number of strictly higher scores)`` ("1224" competition ranking).

    Raises
    ------
    ConfigError
        If a score is NaN.

    Examples
    --------
    >>> rank([0.2, 0.9, 0.2, 0.5])
    array([3, 1, 3, 2])

    Notes
    -----
    ``O(m log m)``.
    """
    values = np.asarray(scores, dtype=np.float64).reshape(-1)
    if np.isnan(values).any():
        raise ConfigError("scores contain NaN; every demonstration needs a finite score")
    ascending = np.sort(values)
    higher = values.size - np.searchsorted(ascending, values, side="right")
    return (higher + 1).astype(np.int64)


class Ranking(NamedTuple):
    """Demonstrations weighed by a performance graph (see :func:`ranking`)."""

    weights: NDArray[np.float64]
    """shape (n,): the specifications' weights, in the order asked for."""
    scores: NDArray[np.float64]
    """shape (m,): ``Z @ weights``."""
    ranks: NDArray[np.int64]
    """shape (m,): 1 is the best; equal scores share a rank."""


def ranking(Z: object, graph: nx.DiGraph, spec_names: Sequence[str]) -> Ranking:
    """The weights of `graph`, and the scores and ranks they give the demonstrations of `Z`.

    Parameters
    ----------
    Z : array_like, shape (m, n)
        Normalized scores, columns in the order of `spec_names`.
    graph : nx.DiGraph
        A performance graph over the specifications.
    spec_names : sequence of str
        The columns of `Z`.

    Returns
    -------
    Ranking
        ``(weights, scores, ranks)``, from :func:`node_weights`, :func:`demo_scores`
        and :func:`rank`.

    Raises
    ------
    ConfigError
        If the graph's nodes are not the specifications, or the shapes do not match.

    Examples
    --------
    >>> G = manual_graph(["a", "b"], [("a", "b")])
    >>> weights, scores, ranks = ranking([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]], G, ["a", "b"])
    >>> scores.round(4), ranks
    (array([0.2689, 0.7311, 0.2689]), array([2, 1, 2]))

    Notes
    -----
    ``O(n (n + e) + m n + m log m)``.
    """
    weights = node_weights(graph, spec_names)
    scores = demo_scores(Z, weights)
    return Ranking(weights, scores, rank(scores))


def z_matrix(rho: object, scales: Sequence[float] | None = None) -> NDArray[np.float64]:
    """Bound robustness with ``Z[i, j] = tanh(rho[i, j] / scale_j)`` (docs/method.md §2).

    Parameters
    ----------
    rho : array_like, shape (m, n)
        Robustness of demonstration ``i`` for specification ``j``; ``+-inf``
        is allowed and maps to ``+-1``.
    scales : sequence of float, optional
        One positive scale per specification (a task's ``Spec.scale``); 1 if omitted.

    Returns
    -------
    numpy.ndarray, shape (m, n), values in [-1, 1]

    Raises
    ------
    ConfigError
        If ``rho`` is not 2-D, contains NaN, or a scale is not positive.

    Examples
    --------
    >>> z_matrix([[0.0, float("inf")], [2.0, -1.0]], [1.0, 2.0]).round(4)
    array([[ 0.    ,  1.    ],
           [ 0.964 , -0.4621]])

    Notes
    -----
    ``O(m n)``, through :func:`peg_studio.stl.normalize`.
    """
    values = np.asarray(rho, dtype=np.float64)
    if values.ndim != 2:
        raise ConfigError(f"rho must be a demonstrations x specs matrix, got shape {values.shape}")
    if np.isnan(values).any():
        raise ConfigError("rho contains NaN; rescore the demonstrations")
    spec_scales = np.ones(values.shape[1]) if scales is None else np.asarray(scales, float)
    if spec_scales.shape != (values.shape[1],) or not np.all(spec_scales > 0):
        raise ConfigError(
            f"scales must be {values.shape[1]} positive numbers, got {list(spec_scales)}"
        )
    columns = [normalize(values[:, j], float(spec_scales[j])) for j in range(values.shape[1])]
    return np.column_stack(columns) if columns else values.copy()


def save_graph(graph: nx.DiGraph, path: str | Path) -> Path:
    """Write a performance graph as networkx node-link JSON (key ``edges``).

    Parameters
    ----------
    graph : nx.DiGraph
        A graph from :func:`learn_graph` or :func:`manual_graph`.
    path : str or Path
        The file to write (parent folders are created).

    Returns
    -------
    Path
        The file written.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "graph.json")
    >>> path = save_graph(manual_graph(["a", "b"], [("a", "b")]), path)
    >>> list(load_graph(path).edges)
    [('a', 'b')]

    Notes
    -----
    The node ids are the specification names; node and edge attributes are
    Python scalars, so the file reads back with any node-link reader.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    data = nx.node_link_data(graph, edges="edges")
    target.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return target


def load_graph(path: str | Path) -> nx.DiGraph:
    """Read a performance graph written by :func:`save_graph` (also the older ``links`` key).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    nx.DiGraph
        With ``weight`` and ``raw_weight`` recomputed from the edges and
        ``hard`` defaulting to False.

    Raises
    ------
    GraphFormatError
        If the file is missing, not JSON, not a directed node-link graph, or
        not acyclic.

    Examples
    --------
    See :func:`save_graph`.

    Notes
    -----
    ``O(n (n + e))``, the cost of recomputing the weights.
    """
    source = Path(path)
    data = load_json_file(source, "graph file", GraphFormatError)
    if not isinstance(data, Mapping) or "nodes" not in data:
        raise GraphFormatError(f"{source}: not a node-link graph (no 'nodes' list)")
    edges_key = "edges" if "edges" in data or "links" not in data else "links"
    if not data.get("directed", False) or data.get("multigraph", False):
        raise GraphFormatError(f"{source}: a performance graph must be a directed simple graph")
    try:
        graph = nx.node_link_graph(data, directed=True, multigraph=False, edges=edges_key)
    except (KeyError, TypeError, nx.NetworkXError) as error:
        raise GraphFormatError(f"{source}: malformed node-link data ({error!r})") from None
    names = tuple(graph.nodes)
    if not names or not all(isinstance(name, str) for name in names):
        raise GraphFormatError(f"{source}: node ids must be specification names (strings)")
    if not nx.is_directed_acyclic_graph(graph):
        cycle = " -> ".join(u for u, _ in nx.find_cycle(graph))
        raise GraphFormatError(f"{source}: a performance graph must be acyclic; found {cycle}")
    for name in names:
        graph.nodes[name]["hard"] = bool(graph.nodes[name].get("hard", False))
    for u, v in graph.edges:
        graph.edges[u, v]["weight"] = float(graph.edges[u, v].get("weight", 1.0))
    _annotate(graph, names)
    return graph
