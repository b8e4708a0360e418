"""Drawing a performance graph: a layered PNG, or an RGBA image the studio can blit.

matplotlib through ``Figure`` + ``FigureCanvasAgg`` only (never pyplot, which
would pick a GUI backend beside pygame); matplotlib is imported on first use.
Roots (highest priority) are at the top, one row per topological generation;
each node shows its softmax weight and ``n - |ancestors|``, each edge its
weight; edges implied by others (transitive ones, which the graph keeps)
are drawn thin and light; hard specifications have a thick red frame; edges
imposed by ``hard_above_soft`` are dashed; dropped edges are listed below.
The colours are a ``GraphColours``: by default dark on white, for PNG files;
the studio passes its dark theme's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import ConfigError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Colour = tuple[float, float, float, float]
"""An RGBA colour, each channel in [0, 1]."""

__all__ = [
    "GraphColours",
    "RGBAImage",
    "graph_figure",
    "layered_layout",
    "render_graph",
    "render_graph_rgba",
]

DEFAULT_SIZE_PX = (640, 480)
DEFAULT_DPI = 100
HARD_COLOUR = "#c62828"
EDGE_COLOUR = "#455a64"
IMPLIED_COLOUR = "#9aa8b0"
HEAVY_SHADE = 0.5
MAX_DRAWN_NODES = 64
"""Specs a drawing shows at most: beyond, labels overlap and the edges (up to n^2) take
minutes to draw (300 criteria took 506 s); such a graph is kept as JSON only."""
"""Above this shade (0.15 for no weight, 0.75 for the top weight) a node is labelled in
``GraphColours.node_text[1]``, below it in ``node_text[0]``."""


@dataclass(frozen=True)
class GraphColours:
    """The colours of a drawn graph, each any matplotlib colour (``"#21252d"``, ``"white"``).

    The defaults are the PNG export's: dark on white.

    Attributes
    ----------
    background : str
        The figure behind everything.
    text : str
        The title.
    node_fill : str or tuple of str
        A matplotlib colormap name, read from 0.15 (weight 0) to 0.75 (the top
        weight); or two or more colours, from weight 0 to the top weight.
    node_text : (str, str)
        A node's label on a light fill and on a heavy one (see ``HEAVY_SHADE``).
    node_edge : str
        The frame of a soft specification's node.
    edge : str
        Edges of the transitive reduction, and their weights.
    implied_edge : str
        Edges implied by others, and their weights.
    edge_label_box : str
        The box behind an edge's weight, hiding the line under it.
    hard : str
        The frame of a hard specification's node, and the dropped-edge footer.
    """

    background: str = "white"
    text: str = "black"
    node_fill: str | tuple[str, ...] = "Blues"
    node_text: tuple[str, str] = ("black", "white")
    node_edge: str = EDGE_COLOUR
    edge: str = EDGE_COLOUR
    implied_edge: str = IMPLIED_COLOUR
    edge_label_box: str = "white"
    hard: str = HARD_COLOUR

    def __post_init__(self) -> None:
        if not isinstance(self.node_fill, str) and len(self.node_fill) < 2:
            raise ConfigError(
                f"node_fill {self.node_fill!r} is neither a matplotlib colormap name nor two "
                "or more colours; give e.g. 'Blues' or ('#2b303a', '#3f6cb0')"
            )


@dataclass(frozen=True)
class RGBAImage:
    """A rendered graph: ``data`` is ``width * height * 4`` bytes, rows top to bottom.

    ``pygame.image.frombuffer(image.data, image.size, "RGBA")`` shows it.
    """

    data: bytes
    size: tuple[int, int]


def layered_layout(graph: nx.DiGraph) -> dict[object, NDArray[np.float64]]:
    """Positions with one row per topological generation, roots on top.

    Row ``d`` is at ``y = -d``; nodes in a row are one unit apart, centred on
    ``x = 0``, ordered by the mean ``x`` of their predecessors (one barycentre
    sweep, which removes most crossings of a small DAG); the first row keeps
    the graph's node order.

    Raises
    ------
    ConfigError
        If the graph has a cycle.
    """
    if not nx.is_directed_acyclic_graph(graph):
        raise ConfigError("only an acyclic performance graph can be drawn in layers")
    order = {node: i for i, node in enumerate(graph.nodes)}
    positions: dict[object, NDArray[np.float64]] = {}
    for depth, generation in enumerate(nx.topological_generations(graph)):
        row = sorted(
            generation,
            key=lambda node: (
                np.mean([positions[p][0] for p in graph.predecessors(node)]) if depth else 0.0,
                order[node],
            ),
        )
        for i, node in enumerate(row):
            positions[node] = np.array([i - (len(row) - 1) / 2, -float(depth)])
    return positions


def _to_box_edge(direction: NDArray[np.float64], half_size: NDArray[np.float64]) -> float:
    """Distance from a box's centre to its edge along ``direction`` (display pixels)."""
    unit = np.abs(direction) / np.linalg.norm(direction)
    with np.errstate(divide="ignore"):
        return float(np.min(np.where(unit > 0, half_size / unit, np.inf)))


LABEL_SPOTS = (0.5, 0.35, 0.65, 0.25, 0.75)
"""Where along an edge (0 at the tail) its weight may go, in order of preference."""


def _label_spot(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    bulge: NDArray[np.float64],
    centres_px: dict[object, NDArray[np.float64]],
    half_size_px: dict[object, NDArray[np.float64]],
    margin_px: float,
) -> NDArray[np.float64]:
    """The first point of `LABEL_SPOTS` on the edge's curve clear of every node box (display px).

    An edge that skips a row bends past the node in between, and its middle can sit under that
    node, hiding the weight; the curve is arc3's quadratic Bezier with control point
    `(a + b) / 2 + bulge`. Falls back to the middle when every spot is covered.
    """
    control = (a + b) / 2 + bulge
    spots = [(1 - t) ** 2 * a + 2 * t * (1 - t) * control + t**2 * b for t in LABEL_SPOTS]
    for spot in spots:
        if all(
            np.any(np.abs(spot - centres_px[node]) > half_size_px[node] + margin_px)
            for node in centres_px
        ):
            return spot
    return spots[0]


def _node_fill(colours: GraphColours, fraction: float) -> tuple[Colour, bool]:
    """The fill of a node of ``fraction`` of the top weight, and whether it counts as heavy."""
    from matplotlib import colormaps
    from matplotlib.colors import LinearSegmentedColormap

    shade = 0.15 + 0.6 * fraction
    if isinstance(colours.node_fill, str):
        fill = colormaps[colours.node_fill](shade)
    else:
        fill = LinearSegmentedColormap.from_list("node_fill", list(colours.node_fill))(fraction)
    return fill, shade > HEAVY_SHADE


def _default_title(graph: nx.DiGraph) -> str:
    if graph.graph.get("method") == "manual":
        return "Manual DAG"
    demos = graph.graph.get("demonstrations")
    aggregate = graph.graph.get("aggregate", "sum")
    return f"PeGLearn ({aggregate}" + (f", {demos} demonstrations)" if demos else ")")


def graph_figure(
    graph: nx.DiGraph,
    *,
    title: str | None = None,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
    dpi: int = DEFAULT_DPI,
    colours: GraphColours | None = None,
) -> Figure:
    """Draw ``graph`` on a new matplotlib ``Figure`` with an Agg canvas attached.

    Parameters
    ----------
    graph : nx.DiGraph
        A performance graph whose nodes carry ``weight``, ``raw_weight`` and
        ``hard`` (every graph from ``learn_graph``, ``manual_graph`` or
        ``load_graph`` does).
    title : str, optional
        Defaults to the method and number of demonstrations.
    size_px : (int, int)
        Width and height in pixels.
    dpi : int
    colours : GraphColours, optional
        Defaults to ``GraphColours()``, dark on white.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ConfigError
        If a node lacks its weights, the graph has a cycle or more than
        ``MAX_DRAWN_NODES`` nodes.
    """
    if graph.number_of_nodes() > MAX_DRAWN_NODES:
        raise ConfigError(
            f"a graph of {graph.number_of_nodes()} specs is too large to draw legibly (at most "
            f"{MAX_DRAWN_NODES}); its JSON file holds it"
        )
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch

    missing = [node for node, data in graph.nodes(data=True) if "weight" not in data]
    if missing:
        raise ConfigError(
            f"nodes {missing!r} have no weight; build the graph with learn_graph, "
            "manual_graph or load_graph"
        )
    colours = colours if colours is not None else GraphColours()
    figure = Figure(
        figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi, facecolor=colours.background
    )
    canvas = FigureCanvasAgg(figure)
    axes = figure.add_axes((0.02, 0.08, 0.96, 0.82))
    axes.set_axis_off()
    figure.suptitle(
        title if title is not None else _default_title(graph), fontsize=12, color=colours.text
    )

    positions = layered_layout(graph)
    rows = list(nx.topological_generations(graph))
    depth = {node: d for d, row in enumerate(rows) for node in row}
    widest = max(len(row) for row in rows)
    axes.set_xlim(-widest / 2, widest / 2)
    axes.set_ylim(-len(rows) + 0.5, 0.5)
    row_spacing_pt = 0.82 * size_px[1] / dpi * 72 / len(rows)
    font_size = max(6.0, min(10.0, row_spacing_pt / 5))

    # Nodes are their labels in rounded boxes; the boxes are laid out first so that
    # the arrows can be clipped to them.
    top = max(data["weight"] for _, data in graph.nodes(data=True))
    boxes = {}
    for node, data in graph.nodes(data=True):
        hard = bool(data.get("hard", False))
        fill, heavy = _node_fill(colours, data["weight"] / top)
        label = f"{node}\nw={data['weight']:.2f} ({data['raw_weight']})" + (
            "\nhard" if hard else ""
        )
        x, y = positions[node]
        boxes[node] = axes.text(
            x,
            y,
            label,
            fontsize=font_size,
            ha="center",
            va="center",
            multialignment="center",
            color=colours.node_text[1] if heavy else colours.node_text[0],
            zorder=3,
            bbox={
                "boxstyle": "round,pad=0.45",
                "facecolor": fill,
                "edgecolor": colours.hard if hard else colours.node_edge,
                "linewidth": 3.0 if hard else 1.2,
            },
        )
    renderer = canvas.get_renderer()  # type: ignore[no-untyped-call]  # unannotated in matplotlib
    half_size_px = {}
    for node, box in boxes.items():
        box.update_bbox_position_size(renderer)
        patch = box.get_bbox_patch()
        assert patch is not None  # every node's text was given a bbox above
        extent = patch.get_window_extent(renderer)
        half_size_px[node] = np.array([extent.width / 2, extent.height / 2])
    points_per_px = 72 / dpi

    to_display, to_data = axes.transData.transform, axes.transData.inverted().transform
    centres_px = {node: to_display(positions[node]) for node in graph}
    reduction = nx.transitive_reduction(graph)
    skipping = 0
    for u, v, data in graph.edges(data=True):
        direct = reduction.has_edge(u, v)
        bend = 0.0
        if depth[v] - depth[u] > 1 or not direct:
            # Alternate sides so that transitive edges out of one node do not coincide.
            bend = 0.25 if skipping % 2 == 0 else -0.25
            skipping += 1
        colour = colours.edge if direct else colours.implied_edge
        # arc3 bends in display space: control point = midpoint + rad * (dy, -dx). The curve
        # leaves towards the control point and passes halfway between it and the midpoint;
        # each end is shortened to the edge of its node's box (cheaper than patch clipping).
        a, b = to_display(positions[u]), to_display(positions[v])
        chord = b - a
        bulge = bend * np.array([chord[1], -chord[0]])
        axes.add_patch(
            FancyArrowPatch(
                tuple(positions[u]),
                tuple(positions[v]),
                arrowstyle="-|>",
                mutation_scale=12 if direct else 9,
                shrinkA=_to_box_edge(chord / 2 + bulge, half_size_px[u]) * points_per_px + 2,
                shrinkB=_to_box_edge(chord / 2 - bulge, half_size_px[v]) * points_per_px + 3,
                color=colour,
                linewidth=1.5 if direct else 0.8,
                linestyle="--" if data.get("imposed") else "-",
                connectionstyle=f"arc3,rad={bend}",
                zorder=1,
            )
        )
        spot = _label_spot(a, b, bulge, centres_px, half_size_px, font_size / points_per_px)
        label = "hard>soft" if data.get("imposed") else f"{data.get('weight', 1.0):.2f}"
        x, y = to_data(spot)
        axes.text(
            x,
            y,
            label,
            fontsize=font_size * (0.8 if direct else 0.65),
            ha="center",
            va="center",
            color=colour,
            zorder=2,
            bbox={
                "boxstyle": "round,pad=0.1",
                "facecolor": colours.edge_label_box,
                "edgecolor": "none",
            },
        )

    dropped = graph.graph.get("dropped_edges") or []
    if dropped:
        listed = ", ".join(f"{u}->{v} ({w:.2f})" for u, v, w in dropped)
        figure.text(0.5, 0.02, f"dropped: {listed}", ha="center", fontsize=8, color=colours.hard)
    return figure


def render_graph(
    graph: nx.DiGraph,
    path: str | Path | None = None,
    *,
    title: str | None = None,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
    dpi: int = DEFAULT_DPI,
    colours: GraphColours | None = None,
) -> Figure:
    """Draw ``graph`` and, when ``path`` is given, write it as a PNG there.

    ``colours`` defaults to ``GraphColours()``, dark on white.

    Returns
    -------
    matplotlib.figure.Figure
        The drawing (already written when ``path`` was given).

    Examples
    --------
    >>> import os, tempfile
    >>> from peg_studio.learn.graph import manual_graph
    >>> path = os.path.join(tempfile.mkdtemp(), "graph.png")
    >>> figure = render_graph(manual_graph(["phi1", "phi2"], [("phi1", "phi2")]), path)
    >>> open(path, "rb").read(4) == b"\\x89PNG"
    True
    """
    figure = graph_figure(graph, title=title, size_px=size_px, dpi=dpi, colours=colours)
    if path is not None:
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(target, format="png", dpi=dpi, metadata={"Software": None})
    return figure


def render_graph_rgba(
    graph: nx.DiGraph,
    *,
    title: str | None = None,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
    dpi: int = DEFAULT_DPI,
    colours: GraphColours | None = None,
) -> RGBAImage:
    """Draw ``graph`` into an RGBA pixel buffer (no file), for the studio to blit.

    ``colours`` defaults to ``GraphColours()``, dark on white; the studio passes its theme's.

    Examples
    --------
    >>> from peg_studio.learn.graph import manual_graph
    >>> image = render_graph_rgba(manual_graph(["a", "b"], []), size_px=(320, 200))
    >>> image.size, len(image.data) == 320 * 200 * 4
    ((320, 200), True)
    >>> dark = GraphColours(background="#21252d", text="#e6e9ee")
    >>> tuple(render_graph_rgba(manual_graph(["a"], []), colours=dark).data[:4])
    (33, 37, 45, 255)
    """
    figure = graph_figure(graph, title=title, size_px=size_px, dpi=dpi, colours=colours)
    canvas = figure.canvas
    canvas.draw()
    # graph_figure attached a FigureCanvasAgg; matplotlib types `figure.canvas` as the base class
    pixels = canvas.buffer_rgba()  # type: ignore[attr-defined]
    return RGBAImage(data=bytes(pixels), size=canvas.get_width_height())
