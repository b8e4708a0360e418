"""Drawing performance graphs: PNG files and RGBA buffers, headless through matplotlib Agg."""

import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.learn.graph import learn_graph, manual_graph
from peg_studio.learn.graph_render import (
    HARD_COLOUR,
    GraphColours,
    layered_layout,
    render_graph,
    render_graph_rgba,
)

GRID_DAG = [("phi1", "phi2"), ("phi1", "phi3"), ("phi2", "phi3")]
DEFAULT_LOOK = Path(__file__).parent / "golden" / "graph-default.png"
"""`everything_graph()` at 480 x 360, drawn before the colours became a parameter: the look of
exported PNGs and `peg-studio learn`'s graph.png. Redraw it only to change that look on purpose."""
DEFAULT_LOOK_RENDERER = ("3.11.2", "2.14.3")
"""The matplotlib and FreeType versions that drew DEFAULT_LOOK: only they must redraw it exactly
(matplotlib is not pinned, and another version may place a glyph a pixel apart)."""
DARK = GraphColours(
    background="#21252d",
    text="#e6e9ee",
    node_fill=("#2b303a", "#3f6cb0"),
    node_text=("#e6e9ee", "#ffffff"),
    node_edge="#969daa",
    edge="#969daa",
    implied_edge="#707886",
    edge_label_box="#21252d",
    hard="#e85c5c",
)


def pixels(image):
    width, height = image.size
    return np.frombuffer(image.data, dtype=np.uint8).reshape(height, width, 4)


def count_colour(image, hex_colour, tolerance=30):
    target = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)])
    distance = np.abs(pixels(image)[:, :, :3].astype(int) - target).sum(axis=2)
    return int((distance < tolerance).sum())


def test_layers_follow_topological_generations():
    graph = manual_graph(["phi1", "phi2", "phi3", "phi4"], [*GRID_DAG, ("phi1", "phi4")])
    positions = layered_layout(graph)
    assert positions["phi1"][1] == 0.0
    assert positions["phi2"][1] == positions["phi4"][1] == -1.0
    assert positions["phi3"][1] == -2.0
    assert sorted(positions[n][0] for n in ("phi2", "phi4")) == [-0.5, 0.5]


def test_rows_are_ordered_to_avoid_crossings():
    # b sits under x and c under y; their children must keep that order.
    graph = manual_graph(["x", "y", "c_child", "b_child"], [("x", "b_child"), ("y", "c_child")])
    positions = layered_layout(graph)
    assert positions["x"][0] < positions["y"][0]
    assert positions["b_child"][0] < positions["c_child"][0]


def test_png_is_written(tmp_path):
    path = tmp_path / "out" / "graph.png"
    render_graph(manual_graph(["phi1", "phi2", "phi3"], GRID_DAG), path, size_px=(400, 300))
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width = int.from_bytes(data[16:20], "big")
    height = int.from_bytes(data[20:24], "big")
    assert (width, height) == (400, 300)


def test_rgba_buffer_size_and_hard_ring():
    soft = render_graph_rgba(manual_graph(["phi1", "phi2", "phi3"], GRID_DAG), size_px=(320, 240))
    assert soft.size == (320, 240)
    assert len(soft.data) == 320 * 240 * 4
    hard = render_graph_rgba(
        manual_graph(["phi1", "phi2", "phi3"], GRID_DAG, hard=[True, False, False]),
        size_px=(320, 240),
    )
    assert count_colour(soft, HARD_COLOUR) == 0
    assert count_colour(hard, HARD_COLOUR) > 100


def test_rendering_is_deterministic_and_shows_dropped_edges():
    Z = [[1.0, 0.5, 0.0]] * 3 + [[0.0, 1.0, 0.5]] * 2 + [[0.5, 0.0, 1.0]] * 2
    voted = learn_graph(Z, ["a", "b", "c"], aggregate="votes").graph
    first = render_graph_rgba(voted, size_px=(320, 240))
    assert first == render_graph_rgba(voted, size_px=(320, 240))
    # the dropped-edge footer is drawn in the hard colour although no spec is hard
    assert count_colour(first, HARD_COLOUR) > 0
    summed = learn_graph(Z, ["a", "b", "c"]).graph
    assert count_colour(render_graph_rgba(summed, size_px=(320, 240)), HARD_COLOUR) == 0


def everything_graph():
    """A hard node, edges imposed by hard_above_soft, implied edges and dropped edges."""
    Z = [[1.0, 0.5, 0.0, 0.2]] * 3 + [[0.0, 1.0, 0.5, 0.1]] * 2 + [[0.5, 0.0, 1.0, 0.3]] * 2
    hard = [False, False, False, True]
    return learn_graph(
        Z, ["a", "b", "c", "d"], hard=hard, aggregate="votes", hard_above_soft=True
    ).graph


def renderer_versions():
    import matplotlib
    from matplotlib import ft2font

    return matplotlib.__version__, ft2font.__freetype_version__


def look_differences(drawn, expected, *, exact):
    """Why `drawn` is not the look of `expected` (RGBA floats in [0, 1]); empty if it is.

    Exact (the renderer that drew `expected`): a colour changed anywhere moves at least 0.08% of
    the pixels by more than 8/255. Tolerant (another renderer): the average moves little and each
    of the image's colours covers about as many pixels as before.
    """
    changed = (np.abs(drawn - expected).max(axis=2) > 8 / 255).mean()
    if exact:
        return [f"{changed:.2%} of the pixels differ"] if changed >= 0.0005 else []
    problems = []
    mean = np.abs(drawn - expected)[:, :, :3].mean()
    if mean > 0.03:
        problems.append(f"differs by {mean:.4f} on average (at most 0.03)")
    for colour in np.unique(np.round(expected[:, :, :3], 1).reshape(-1, 3), axis=0):

        def area(image, colour=colour):
            return int((np.abs(image[:, :, :3] - colour).max(axis=2) < 0.05).sum())

        before, after = area(expected), area(drawn)
        if before >= 100 and abs(after - before) > 0.1 * before:
            problems.append(f"colour {colour} covers {after} pixels instead of {before}")
    return problems


def test_default_colours_draw_exactly_what_they_drew_before(tmp_path):
    from matplotlib.image import imread

    graph = everything_graph()
    path = tmp_path / "graph.png"
    render_graph(graph, path, size_px=(480, 360))
    drawn, expected = imread(path), imread(DEFAULT_LOOK)
    assert drawn.shape == expected.shape == (360, 480, 4)
    exact = renderer_versions() == DEFAULT_LOOK_RENDERER
    assert look_differences(drawn, expected, exact=exact) == [], DEFAULT_LOOK.name
    assert (drawn[0, 0] == 1.0).all()  # white paper
    explicit = render_graph_rgba(graph, size_px=(480, 360), colours=GraphColours())
    assert explicit == render_graph_rgba(graph, size_px=(480, 360))


@pytest.mark.parametrize("exact", [True, False])
def test_the_look_comparison_catches_a_changed_colour(exact):
    from matplotlib.image import imread

    expected = imread(DEFAULT_LOOK)
    assert look_differences(expected.copy(), expected, exact=exact) == []
    recoloured = expected.copy()
    hard = np.array([int(HARD_COLOUR[i : i + 2], 16) / 255 for i in (1, 3, 5)])
    ring = np.abs(expected[:, :, :3] - hard).max(axis=2) < 0.1
    assert ring.sum() > 100  # the hard node's ring is drawn in the golden image
    recoloured[ring, :3] = (0.0, 0.6, 0.0)
    assert look_differences(recoloured, expected, exact=exact)


def test_another_renderer_may_place_the_drawing_a_pixel_apart():
    from matplotlib.image import imread

    expected = imread(DEFAULT_LOOK)
    shifted = np.roll(expected, 1, axis=1)
    assert look_differences(shifted, expected, exact=True)
    assert look_differences(shifted, expected, exact=False) == []


def test_a_colour_scheme_changes_the_background_and_the_hard_frames():
    graph = everything_graph()
    default = pixels(render_graph_rgba(graph, size_px=(480, 360)))
    dark_image = render_graph_rgba(graph, size_px=(480, 360), colours=DARK)
    dark = pixels(dark_image)
    background = np.array([0x21, 0x25, 0x2D, 255])
    for corner in (dark[0, 0], dark[0, -1], dark[-1, 0], dark[-1, -1]):
        assert (corner == background).all()
    assert (dark == background).all(axis=2).mean() > 0.6
    assert (default[:, :, :3] == 255).all(axis=2).mean() > 0.6
    assert (dark[:, :, :3] == 255).all(axis=2).mean() < 0.01  # only the heavy node's label
    assert count_colour(dark_image, "#e85c5c") > 100 and count_colour(dark_image, HARD_COLOUR) == 0


def test_node_fill_needs_a_colormap_or_two_colours():
    GraphColours(node_fill="viridis")
    with pytest.raises(ConfigError, match="two or more colours"):
        GraphColours(node_fill=("#000000",))


def test_edgeless_and_single_node_graphs_render():
    six = manual_graph(["TR", "SNH", "TM", "FO", "P", "Q"], [])
    positions = layered_layout(six)
    assert [positions[n][1] for n in six] == [0.0] * 6  # one row, one unit apart
    assert sorted(positions[n][0] for n in six) == [-2.5, -1.5, -0.5, 0.5, 1.5, 2.5]
    drawn = {
        count: pixels(render_graph_rgba(graph, colours=DARK, size_px=(480, 360)))
        for count, graph in ((6, six), (1, manual_graph(["only"], [])))
    }
    background = np.array([0x21, 0x25, 0x2D])
    ink = {
        count: int((image[:, :, :3] != background).any(axis=2).sum())
        for count, image in drawn.items()
    }
    assert 0 < ink[1] < ink[6]  # every node is drawn, not only the first


def test_graph_without_weights_is_rejected():
    with pytest.raises(ConfigError, match="no weight"):
        render_graph_rgba(nx.DiGraph([("a", "b")]))


def test_rendering_never_imports_pyplot():
    code = (
        "import sys\n"
        "from peg_studio.learn.graph import manual_graph\n"
        "from peg_studio.learn.graph_render import render_graph_rgba\n"
        "render_graph_rgba(manual_graph(['a', 'b'], [('a', 'b')]))\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("size", [(420, 560), (480, 360), (300, 420)])
def test_no_edge_weight_hides_under_a_node(size):
    from peg_studio.learn.graph_render import graph_figure

    # The grid tasks' manual DAG: the skip edge bends past the middle node.
    graph = manual_graph(["phi1", "phi2", "phi3"], GRID_DAG)
    figure = graph_figure(graph, size_px=size)
    renderer = figure.canvas.get_renderer()
    texts = figure.axes[0].texts
    nodes = [t.get_bbox_patch().get_window_extent(renderer) for t in texts if "w=" in t.get_text()]
    weights = [t.get_window_extent(renderer) for t in texts if "w=" not in t.get_text()]
    assert len(nodes) == 3 and len(weights) == 3
    for weight in weights:
        assert not any(weight.overlaps(node) for node in nodes), weight
