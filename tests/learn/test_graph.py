"""PeGLearn performance graph: golden hand-worked matrices, properties, JSON round trips."""

import itertools
import json
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from peg_studio.errors import ConfigError, PegError
from peg_studio.learn.graph import (
    GraphFormatError,
    demo_scores,
    learn_graph,
    load_graph,
    local_graphs,
    manual_graph,
    minimum_feedback_arc_set,
    node_weights,
    rank,
    save_graph,
    z_matrix,
)

E1, E2, E3 = math.e, math.e**2, math.e**3
SOFTMAX_321 = (E3 / (E1 + E2 + E3), E2 / (E1 + E2 + E3), E1 / (E1 + E2 + E3))


def edges_of(graph):
    return {(u, v): w for u, v, w in graph.edges(data="weight")}


# --- golden matrices, worked out by hand -----------------------------------------------------


def test_golden_sum_three_specs():
    # demo 1: a 0.9, b 0.1, c 0.5 -> local a->b 0.8, a->c 0.4, c->b 0.4
    # demo 2: a 0.3, b 0.7, c 0.5 -> local b->a 0.4, b->c 0.2, c->a 0.2
    # totals: a->b 0.8 vs 0.4, a->c 0.4 vs 0.2, c->b 0.4 vs 0.2
    Z = [[0.9, 0.1, 0.5], [0.3, 0.7, 0.5]]
    learned = learn_graph(Z, ["a", "b", "c"])
    assert edges_of(learned.graph) == pytest.approx(
        {("a", "b"): 0.4, ("a", "c"): 0.2, ("c", "b"): 0.2}
    )
    assert learned.dropped_edges == ()
    # ancestors: a none, c {a}, b {a, c} -> raw 3, 1, 2
    assert [learned.graph.nodes[n]["raw_weight"] for n in "abc"] == [3, 1, 2]
    w = node_weights(learned.graph, ["a", "b", "c"])
    assert w == pytest.approx([SOFTMAX_321[0], SOFTMAX_321[2], SOFTMAX_321[1]])
    scores = demo_scores(Z, w)
    expected_1 = 0.9 * SOFTMAX_321[0] + 0.1 * SOFTMAX_321[2] + 0.5 * SOFTMAX_321[1]
    expected_2 = 0.3 * SOFTMAX_321[0] + 0.7 * SOFTMAX_321[2] + 0.5 * SOFTMAX_321[1]
    assert scores == pytest.approx([expected_1, expected_2])
    assert rank(scores).tolist() == [1, 2]


def test_golden_local_graphs():
    (first, second) = local_graphs([[0.9, 0.1, 0.5], [0.3, 0.7, 0.5]], ["a", "b", "c"])
    assert edges_of(first) == pytest.approx({("a", "b"): 0.8, ("a", "c"): 0.4, ("c", "b"): 0.4})
    assert edges_of(second) == pytest.approx({("b", "a"): 0.4, ("b", "c"): 0.2, ("c", "a"): 0.2})


def test_golden_votes_condorcet_cycle_drops_the_weakest_edge():
    # 3 x (a > b > c), 2 x (b > c > a), 2 x (c > a > b)
    # votes a>b 5:2 -> a->b 3; b>c 5:2 -> b->c 3; c>a 4:3 -> c->a 1: a cycle, drop c->a.
    Z = [[1.0, 0.5, 0.0]] * 3 + [[0.0, 1.0, 0.5]] * 2 + [[0.5, 0.0, 1.0]] * 2
    learned = learn_graph(Z, ["a", "b", "c"], aggregate="votes")
    assert edges_of(learned.graph) == {("a", "b"): 3.0, ("b", "c"): 3.0}
    assert learned.dropped_edges == (("c", "a", 1.0),)
    assert learned.graph.graph["dropped_edges"] == [["c", "a", 1.0]]
    assert [learned.graph.nodes[n]["raw_weight"] for n in "abc"] == [3, 2, 1]
    # summing differences instead (no local ties, so net = difference of column sums):
    # sums a 3*1 + 2*0 + 2*0.5 = 4.0, b 3*0.5 + 2*1 + 0 = 3.5, c 0 + 2*0.5 + 2*1 = 3.0.
    summed = learn_graph(Z, ["a", "b", "c"])
    assert edges_of(summed.graph) == pytest.approx(
        {("a", "b"): 0.5, ("a", "c"): 1.0, ("b", "c"): 0.5}
    )
    assert summed.dropped_edges == ()


def test_golden_equal_means_give_no_edge_and_uniform_weights():
    # a > b > c once and c > b > a once: every pair's totals tie.
    learned = learn_graph([[1.0, 0.5, 0.0], [0.0, 0.5, 1.0]], ["a", "b", "c"])
    assert learned.graph.number_of_edges() == 0
    assert node_weights(learned.graph) == pytest.approx([1 / 3] * 3)


def test_golden_hard_above_soft_replaces_soft_to_hard_edge():
    # the first golden graph with c hard: a->c is dropped, c->a imposed, c->b kept.
    learned = learn_graph(
        [[0.9, 0.1, 0.5], [0.3, 0.7, 0.5]],
        ["a", "b", "c"],
        hard=[False, False, True],
        hard_above_soft=True,
    )
    assert edges_of(learned.graph) == pytest.approx(
        {("a", "b"): 0.4, ("c", "b"): 0.2, ("c", "a"): 0.0}
    )
    assert learned.graph.edges["c", "a"]["imposed"] is True
    assert "imposed" not in learned.graph.edges["c", "b"]
    assert learned.dropped_edges == (("a", "c", pytest.approx(0.2)),)
    assert [learned.graph.nodes[n]["raw_weight"] for n in "abc"] == [2, 1, 3]
    assert [learned.graph.nodes[n]["hard"] for n in "abc"] == [False, False, True]


def test_manual_grid_dag_through_the_same_weights():
    graph = manual_graph(
        ["phi1", "phi2", "phi3"],
        [("phi1", "phi2"), ("phi1", "phi3"), ("phi2", "phi3")],
        hard=[True, False, False],
    )
    assert [graph.nodes[n]["raw_weight"] for n in graph] == [3, 2, 1]
    assert node_weights(graph, ["phi1", "phi2", "phi3"]) == pytest.approx(SOFTMAX_321)
    assert graph.nodes["phi1"]["hard"] is True
    assert all(w == 1.0 for _, _, w in graph.edges(data="weight"))


def test_z_matrix_bounds_robustness_per_spec_scale():
    rho = [[0.0, float("inf"), -float("inf")], [2.0, -1.0, 3.0]]
    Z = z_matrix(rho, [1.0, 2.0, 3.0])
    expected = [[0.0, 1.0, -1.0], [math.tanh(2.0), math.tanh(-0.5), math.tanh(1.0)]]
    np.testing.assert_allclose(Z, expected)
    np.testing.assert_allclose(z_matrix([[4.0]]), [[math.tanh(4.0)]])
    with pytest.raises(ConfigError, match="positive"):
        z_matrix(rho, [1.0, 0.0, 1.0])
    with pytest.raises(ConfigError, match="NaN"):
        z_matrix([[float("nan")]])


def test_rank_ties_share_the_best_rank():
    assert rank([0.5, 0.5, 0.7, -1.0]).tolist() == [2, 2, 1, 4]
    assert rank([]).tolist() == []


# --- feedback arc set --------------------------------------------------------------------------


def brute_force_fas_weight(graph):
    best = math.inf
    for order in itertools.permutations(graph.nodes):
        position = {node: p for p, node in enumerate(order)}
        cost = sum(w for u, v, w in graph.edges(data="weight") if position[u] > position[v])
        best = min(best, cost)
    return best


weighted_digraphs = st.integers(2, 6).flatmap(
    lambda n: st.lists(
        st.tuples(st.integers(0, n - 1), st.integers(0, n - 1), st.integers(1, 5)),
        max_size=n * (n - 1),
    ).map(lambda edges, n=n: (n, edges))
)


def build_digraph(n, edges):
    graph = nx.DiGraph()
    graph.add_nodes_from(f"s{i}" for i in range(n))
    for u, v, w in edges:
        if u != v:
            graph.add_edge(f"s{u}", f"s{v}", weight=float(w))
    return graph


@settings(max_examples=60, deadline=None)
@given(weighted_digraphs)
def test_exact_feedback_arc_set_is_minimum(case):
    graph = build_digraph(*case)
    dropped = minimum_feedback_arc_set(graph)
    rest = graph.copy()
    rest.remove_edges_from(dropped)
    assert nx.is_directed_acyclic_graph(rest)
    assert sum(graph.edges[e]["weight"] for e in dropped) == brute_force_fas_weight(graph)


@settings(max_examples=60, deadline=None)
@given(weighted_digraphs)
def test_greedy_feedback_arc_set_leaves_a_dag(case):
    graph = build_digraph(*case)
    dropped = minimum_feedback_arc_set(graph, exact_limit=0)
    rest = graph.copy()
    rest.remove_edges_from(dropped)
    assert nx.is_directed_acyclic_graph(rest)
    assert set(dropped) <= set(graph.edges)


def test_greedy_beyond_the_exact_limit_breaks_a_long_cycle_once():
    names = [f"s{i}" for i in range(10)]
    cycle = nx.DiGraph((names[i], names[(i + 1) % 10], {"weight": 2.0}) for i in range(10))
    cycle.add_edge("s3", "s4", weight=2.0)
    cycle["s9"]["s0"]["weight"] = 1.0
    assert minimum_feedback_arc_set(cycle) == [("s9", "s0")]


def test_arc_set_is_found_per_component_and_never_cuts_between_components():
    graph = nx.DiGraph()
    graph.add_weighted_edges_from([("a", "b", 3.0), ("b", "c", 3.0), ("c", "a", 1.0)])
    graph.add_weighted_edges_from([("d", "e", 2.0), ("e", "f", 2.0), ("f", "d", 1.0)])
    graph.add_edge("c", "d", weight=0.0)  # free to cut, but on no cycle
    assert minimum_feedback_arc_set(graph) == [("c", "a"), ("f", "d")]


def test_self_loop_is_rejected():
    with pytest.raises(ConfigError, match="self-loop"):
        minimum_feedback_arc_set(nx.DiGraph([("a", "a")]))


# --- properties (the paper's guarantees) -------------------------------------------------------

z_values = st.floats(-1.0, 1.0, allow_nan=False, width=64)
z_matrices = st.tuples(st.integers(0, 7), st.integers(1, 7)).flatmap(
    lambda shape: arrays(np.float64, shape, elements=z_values)
)
aggregates = st.sampled_from(["sum", "votes"])


@settings(max_examples=150, deadline=None)
@given(z_matrices, aggregates, st.booleans(), st.data())
def test_learned_graph_is_a_dag_with_positive_weights_summing_to_one(Z, aggregate, imposed, data):
    n = Z.shape[1]
    names = [f"phi{j}" for j in range(n)]
    hard = data.draw(st.lists(st.booleans(), min_size=n, max_size=n))
    learned = learn_graph(Z, names, hard=hard, aggregate=aggregate, hard_above_soft=imposed)
    graph = learned.graph
    assert nx.is_directed_acyclic_graph(graph)
    assert list(graph.nodes) == names
    weights = node_weights(graph, names)
    assert np.all(weights > 0)
    assert weights.sum() == pytest.approx(1.0)
    assert [graph.nodes[n]["weight"] for n in names] == pytest.approx(weights.tolist())
    if imposed:
        for a, b in itertools.product(range(n), repeat=2):
            if hard[a] and not hard[b]:
                assert graph.has_edge(names[a], names[b])
    if graph.number_of_edges() == 0:
        assert weights == pytest.approx(np.full(n, 1 / n))
    json.dumps(nx.node_link_data(graph, edges="edges"))  # Python scalars only


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 9))
def test_edgeless_graph_gives_uniform_weights(n):
    names = [f"s{i}" for i in range(n)]
    assert node_weights(manual_graph(names, []), names) == pytest.approx(np.full(n, 1 / n))
    same_everywhere = np.tile(np.linspace(-1, 1, 4)[:, None], (1, n))
    assert learn_graph(same_everywhere, names).graph.number_of_edges() == 0


@settings(max_examples=150, deadline=None)
@given(z_matrices.filter(lambda Z: Z.shape[0] > 0), aggregates, st.data())
def test_dominance_is_preserved(Z, aggregate, data):
    # the paper's theorem: if demo k is at least as good as demo i on every spec, r_k >= r_i.
    i = data.draw(st.integers(0, Z.shape[0] - 1))
    gain = data.draw(arrays(np.float64, Z.shape[1], elements=st.floats(0.0, 2.0)))
    dominating = np.minimum(Z[i] + gain, 1.0)
    augmented = np.vstack([Z, dominating])
    names = [f"phi{j}" for j in range(Z.shape[1])]
    hard = data.draw(st.lists(st.booleans(), min_size=Z.shape[1], max_size=Z.shape[1]))
    learned = learn_graph(
        augmented, names, hard=hard, aggregate=aggregate, hard_above_soft=data.draw(st.booleans())
    )
    scores = demo_scores(augmented, node_weights(learned.graph, names))
    assert scores[-1] >= scores[i]
    ranks = rank(scores)
    assert ranks[-1] <= ranks[i]


@settings(max_examples=60, deadline=None)
@given(z_matrices, aggregates)
def test_votes_keep_or_report_every_majority_edge(Z, aggregate):
    names = [f"phi{j}" for j in range(Z.shape[1])]
    learned = learn_graph(Z, names, aggregate=aggregate)
    kept = set(learned.graph.edges)
    dropped = {(u, v) for u, v, _ in learned.dropped_edges}
    assert not kept & dropped
    again = learn_graph(Z, names, aggregate=aggregate)
    assert edges_of(again.graph) == edges_of(learned.graph)  # deterministic


# --- JSON -----------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(z_matrices, aggregates, st.booleans())
def test_json_round_trip(tmp_path_factory, Z, aggregate, imposed):
    names = [f"phi{j}" for j in range(Z.shape[1])]
    hard = [j % 2 == 0 for j in range(Z.shape[1])]
    learned = learn_graph(Z, names, hard=hard, aggregate=aggregate, hard_above_soft=imposed)
    path = save_graph(learned.graph, tmp_path_factory.mktemp("g") / "graph.json")
    loaded = load_graph(path)
    assert list(loaded.nodes(data=True)) == list(learned.graph.nodes(data=True))
    assert list(loaded.edges(data=True)) == list(learned.graph.edges(data=True))
    assert loaded.graph == learned.graph.graph
    assert "edges" in json.loads(path.read_text())


def test_load_accepts_the_older_links_key(tmp_path):
    graph = manual_graph(["TR", "SNH"], [("TR", "SNH")])
    data = nx.node_link_data(graph, edges="links")
    for node in data["nodes"]:
        del node["weight"], node["raw_weight"]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    loaded = load_graph(path)
    assert list(loaded.edges) == [("TR", "SNH")]
    assert loaded.nodes["TR"]["raw_weight"] == 2


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "not a JSON graph file"),
        ('{"directed": true}', "no 'nodes' list"),
        ('{"directed": false, "multigraph": false, "nodes": [], "edges": []}', "directed simple"),
        (
            '{"directed": true, "multigraph": false, "graph": {}, '
            '"nodes": [{"id": "a"}, {"id": "b"}], '
            '"edges": [{"source": "a", "target": "b"}, {"source": "b", "target": "a"}]}',
            "acyclic",
        ),
    ],
)
def test_load_rejects_bad_files(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(GraphFormatError, match=message) as caught:
        load_graph(path)
    assert str(path) in str(caught.value)
    assert isinstance(caught.value, PegError)


def test_load_missing_file(tmp_path):
    with pytest.raises(GraphFormatError, match="cannot read"):
        load_graph(tmp_path / "absent.json")


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"Z": [[0.1, 0.2]], "spec_names": ["a", "b"], "aggregate": "mean"}, "unknown aggregate"),
        ({"Z": [[0.1, 0.2, 0.3]], "spec_names": ["a", "b"]}, "2 columns"),
        ({"Z": [[0.1, float("nan")]], "spec_names": ["a", "b"]}, "NaN"),
        ({"Z": [[0.1, 0.2]], "spec_names": ["a", "a"]}, "repeated: a"),
        ({"Z": [[0.1, 0.2]], "spec_names": ["a", "b"], "hard": [True]}, "1 flags for 2 specs"),
        ({"Z": [[0.1, 0.2]], "spec_names": ["a", "b"], "eps": -1.0}, "non-negative"),
    ],
)
def test_learn_graph_rejects_bad_input(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        learn_graph(**kwargs)


def test_manual_graph_rejects_unknown_spec_and_cycles():
    with pytest.raises(ConfigError, match="unknown spec 'phi9'"):
        manual_graph(["phi1", "phi2"], [("phi1", "phi9")])
    with pytest.raises(ConfigError, match="cycle"):
        manual_graph(["a", "b"], [("a", "b"), ("b", "a")])
    with pytest.raises(ConfigError, match="self-loop"):
        manual_graph(["a", "b"], [("a", "a")])


def test_node_weights_rejects_other_specs():
    with pytest.raises(ConfigError, match="not the specs"):
        node_weights(manual_graph(["a", "b"], []), ["a", "c"])
