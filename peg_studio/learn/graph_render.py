"""Drawing a performance graph: a layered PNG, or an RGBA image the studio can blit.

matplotlib through ``Figure`` + ``FigureCanvasAgg`` only (never pyplot, which
would pick a GUI backend beside pygame); matplotlib is imported on first use.
Roots (highest priority) are at the top, one row per topological generation;
each node shows its softmax weight and ``n - |ancestors|``, each edge its
weight; edges implied by others (transitive ones, which the graph keeps)
are drawn thin and light; hard specifications have a thick red ring; edges
imposed by ``hard_above_soft`` are dashed; dropped edges are listed below.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np

from peg_studio.errors import ConfigError

__all__ = ["RGBAImage", "graph_figure", "layered_layout", "render_graph", "render_graph_rgba"]

DEFAULT_SIZE_PX = (640, 480)
DEFAULT_DPI = 100
HARD_COLOUR = "#c62828"
EDGE_COLOUR = "#455a64"
IMPLIED_COLOUR = "#9aa8b0"


@dataclass(frozen=True)
class RGBAImage:
    """A rendered graph: ``data`` is ``width * height * 4`` bytes, rows top to bottom.

    ``pygame.image.frombuffer(image.data, image.size, "RGBA")`` shows it.
    """

    data: bytes
    size: tuple[int, int]


def layered_layout(graph: nx.DiGraph) -> dict[object, np.ndarray]:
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
    positions: dict[object, np.ndarray] = {}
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
):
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

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ConfigError
        If a node lacks its weights or the graph has a cycle.
    """
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch

    missing = [node for node, data in graph.nodes(data=True) if "weight" not in data]
    if missing:
        raise ConfigError(
            f"nodes {missing!r} have no weight; build the graph with learn_graph, "
            "manual_graph or load_graph"
        )
    figure = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    axes = figure.add_axes((0.02, 0.08, 0.96, 0.82))
    axes.set_axis_off()
    figure.suptitle(title if title is not None else _default_title(graph), fontsize=12)

    positions = layered_layout(graph)
    rows = list(nx.topological_generations(graph))
    depth = {node: d for d, row in enumerate(rows) for node in row}
    widest = max(len(row) for row in rows)
    axes.set_xlim(-widest / 2, widest / 2)
    axes.set_ylim(-len(rows) + 0.5, 0.5)
    # Node size in points: a third of the spacing between rows and between nodes in a row.
    row_spacing_pt = 0.82 * size_px[1] / dpi * 72 / len(rows)
    column_spacing_pt = 0.96 * size_px[0] / dpi * 72 / widest
    radius_pt = min(0.3 * row_spacing_pt, 0.3 * column_spacing_pt, 30.0)
    to_display, to_data = axes.transData.transform, axes.transData.inverted().transform

    reduction = nx.transitive_reduction(graph)
    skipping = 0
    for u, v, data in graph.edges(data=True):
        direct = reduction.has_edge(u, v)
        bend = 0.0
        if depth[v] - depth[u] > 1 or not direct:
            # Alternate sides so that transitive edges out of one node do not coincide.
            bend = 0.25 if skipping % 2 == 0 else -0.25
            skipping += 1
        colour = EDGE_COLOUR if direct else IMPLIED_COLOUR
        axes.add_patch(
            FancyArrowPatch(
                tuple(positions[u]),
                tuple(positions[v]),
                arrowstyle="-|>",
                mutation_scale=12 if direct else 9,
                shrinkA=radius_pt,
                shrinkB=radius_pt + 1,
                color=colour,
                linewidth=1.5 if direct else 0.8,
                linestyle="--" if data.get("imposed") else "-",
                connectionstyle=f"arc3,rad={bend}",
                zorder=1,
            )
        )
        # arc3 bends in display space: control point = midpoint + rad * (dy, -dx); the curve
        # passes halfway between the midpoint and the control point.
        a, b = to_display(positions[u]), to_display(positions[v])
        chord = b - a
        middle = to_data((a + b) / 2 + bend / 2 * np.array([chord[1], -chord[0]]))
        label = "hard>soft" if data.get("imposed") else f"{data.get('weight', 1.0):.2f}"
        axes.text(
            *middle,
            label,
            fontsize=8 if direct else 6,
            ha="center",
            va="center",
            color=colour,
            zorder=3,
            bbox={"boxstyle": "round,pad=0.1", "facecolor": "white", "edgecolor": "none"},
        )

    colour_map = colormaps["Blues"]
    top = max(data["weight"] for _, data in graph.nodes(data=True))
    for node, data in graph.nodes(data=True):
        hard = bool(data.get("hard", False))
        shade = 0.15 + 0.6 * data["weight"] / top
        x, y = positions[node]
        axes.scatter(
            [x],
            [y],
            s=(2 * radius_pt) ** 2,
            color=colour_map(shade),
            edgecolors=HARD_COLOUR if hard else EDGE_COLOUR,
            linewidths=3.5 if hard else 1.2,
            zorder=2,
        )
        text_colour = "white" if shade > 0.5 else "black"
        name_size = max(6.0, min(11.0, radius_pt / 2.2))
        axes.annotate(
            str(node),
            (x, y),
            xytext=(0, radius_pt * 0.25),
            textcoords="offset points",
            fontsize=name_size,
            ha="center",
            va="center",
            weight="bold",
            color=text_colour,
            zorder=4,
        )
        axes.annotate(
            f"w={data['weight']:.2f} ({data['raw_weight']})",
            (x, y),
            xytext=(0, -radius_pt * 0.4),
            textcoords="offset points",
            fontsize=name_size * 0.65,
            ha="center",
            va="center",
            color=text_colour,
            zorder=4,
        )
        if hard:
            axes.annotate(
                "hard",
                (x, y),
                xytext=(radius_pt * 0.8, radius_pt * 0.8),
                textcoords="offset points",
                fontsize=7,
                color=HARD_COLOUR,
                ha="left",
                va="bottom",
                zorder=4,
            )

    dropped = graph.graph.get("dropped_edges") or []
    if dropped:
        listed = ", ".join(f"{u}->{v} ({w:.2f})" for u, v, w in dropped)
        figure.text(0.5, 0.02, f"dropped: {listed}", ha="center", fontsize=8, color=HARD_COLOUR)
    return figure


def render_graph(
    graph: nx.DiGraph,
    path: str | Path | None = None,
    *,
    title: str | None = None,
    size_px: tuple[int, int] = DEFAULT_SIZE_PX,
    dpi: int = DEFAULT_DPI,
):
    """Draw ``graph`` and, when ``path`` is given, write it as a PNG there.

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
    figure = graph_figure(graph, title=title, size_px=size_px, dpi=dpi)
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
) -> RGBAImage:
    """Draw ``graph`` into an RGBA pixel buffer (no file), for the studio to blit.

    Examples
    --------
    >>> from peg_studio.learn.graph import manual_graph
    >>> image = render_graph_rgba(manual_graph(["a", "b"], []), size_px=(320, 200))
    >>> image.size, len(image.data) == 320 * 200 * 4
    ((320, 200), True)
    """
    figure = graph_figure(graph, title=title, size_px=size_px, dpi=dpi)
    canvas = figure.canvas
    canvas.draw()
    return RGBAImage(data=bytes(canvas.buffer_rgba()), size=canvas.get_width_height())
