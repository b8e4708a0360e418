"""Graph: the performance graph learned from the demonstrations beside the task's manual DAG.

Both are drawn in layers by the graph layer's renderer (matplotlib Agg, RGBA)
in the theme's colours, with node weights, edge weights and hard specifications
marked; the ranking each graph gives the demonstrations sits beside them. A
ratings file (JIGSAWS meta file or CSV) gives one graph per group instead.
Export writes PNGs, dark on white.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pygame
import pygame_gui

from peg_studio.ui import theme
from peg_studio.ui.catalog import start_loading
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.scenes import Pop, Push, Transition
from peg_studio.ui.widgets import (
    Column,
    GuiScene,
    Table,
    button,
    draw_header,
    draw_job_progress,
    fit_text,
    format_number,
    image_surface,
)

if TYPE_CHECKING:
    from peg_studio.learn.graph_render import GraphColours
    from peg_studio.tasks import Task

RANKING_WIDTH = 400
TOOLBAR_HEIGHT = 46
TITLE_HEIGHT = 30
MESSAGE_HEIGHT = 28
HINTS_HEIGHT = 30
RATINGS_ENTRY_WIDTH = 360
CARD_MARGIN = 10
"""Room between a rendered graph and the rounded frame of its card, which the graph's square
corners would otherwise cover."""
IMPLIED_EDGE: theme.Colour = (112, 120, 134)
"""Edges implied by others: between the theme's border and dim text, fainter than the direct
edges yet with their weights still legible on the panel."""


def graph_colours() -> GraphColours:
    """The renderer's colours from the studio theme, so a graph is drawn straight onto a panel:
    light text and edges on PANEL, nodes from raised panel (weight 0) to the primary button's
    blue (the top weight), hard specifications framed in the theme's red."""
    from peg_studio.learn.graph_render import GraphColours

    hex_colour = theme.hex_colour
    return GraphColours(
        background=hex_colour(theme.PANEL),
        text=hex_colour(theme.TEXT),
        node_fill=(hex_colour(theme.PANEL_RAISED), hex_colour(theme.PRIMARY)),
        node_text=(hex_colour(theme.TEXT), "#ffffff"),
        node_edge=hex_colour(theme.TEXT_DIM),
        edge=hex_colour(theme.TEXT_DIM),
        implied_edge=hex_colour(IMPLIED_EDGE),
        edge_label_box=hex_colour(theme.PANEL),
        hard=hex_colour(theme.BAD),
    )


@dataclass(frozen=True)
class GraphPanel:
    """One drawn graph: its title, the graph and its pixels."""

    title: str
    graph: Any
    image: Any
    dropped: tuple = ()


def compute_session_graphs(
    task: Task,
    table: Any,
    demos: list[str],
    size_px: tuple[int, int],
    aggregate: str,
    *,
    progress: Any = None,
) -> dict:
    """Learned and manual graphs of the scored sessions (`table`: the catalog's), and the
    ranking each gives."""
    from peg_studio.learn.graph_render import render_graph_rgba
    from peg_studio.learn.scoring import graph_scores

    learned = graph_scores(table.rho, task, "learned", aggregate=aggregate)
    colours = graph_colours()
    panels = [
        GraphPanel(
            f"Learned from {len(demos)} demonstrations ({aggregate})",
            learned.graph,
            render_graph_rgba(
                learned.graph,
                title=f"PeGLearn, {len(demos)} demos ({aggregate})",
                size_px=size_px,
                colours=colours,
            ),
            learned.dropped_edges,
        )
    ]
    manual_ranks = None
    if task.manual_dag:
        manual = graph_scores(table.rho, task, "manual")
        panels.append(
            GraphPanel(
                "Manual DAG (task file)",
                manual.graph,
                render_graph_rgba(
                    manual.graph, title="Manual DAG", size_px=size_px, colours=colours
                ),
            )
        )
        manual_ranks = manual.ranks.tolist()
    scores, ranks = learned.scores.tolist(), learned.ranks.tolist()
    rows = [
        {
            "name": demo,
            "score": scores[index],
            "rank": ranks[index],
            "manual_rank": manual_ranks[index] if manual_ranks is not None else None,
        }
        for index, demo in enumerate(demos)
    ]
    return {
        "panels": panels,
        "rows": rows,
        "groups": None,
        "score_title": f"Score (learned, {aggregate})",
    }


def compute_rating_graphs(path: Path, size_px: tuple[int, int], *, progress: Any = None) -> dict:
    """One graph per group of a ratings file and one for all of them."""
    from peg_studio.learn.graph import ranking
    from peg_studio.learn.graph_render import render_graph_rgba
    from peg_studio.learn.ratings import learn_rating_graphs, ratings_z, read_ratings

    ratings = read_ratings(path)
    graphs = learn_rating_graphs(ratings)
    groups = {"all": graphs.overall, **graphs.groups}
    colours = graph_colours()
    panels = {
        name: GraphPanel(
            f"Ratings · {name}",
            learned.graph,
            render_graph_rgba(
                learned.graph,
                title=f"{Path(path).name}: {name}",
                size_px=size_px,
                colours=colours,
            ),
            learned.dropped_edges,
        )
        for name, learned in groups.items()
    }
    z = ratings_z(ratings.values, ratings.scale)
    _, scores, ranks = ranking(z, graphs.overall.graph, ratings.criteria)
    rows = [
        {"name": demo, "score": float(scores[i]), "rank": int(ranks[i]), "manual_rank": None}
        for i, demo in enumerate(ratings.demos)
    ]
    return {
        "panels": list(panels.values()),
        "rows": rows,
        "groups": list(panels),
        "score_title": "Score (ratings)",
    }


def export_graphs(
    panels: list[GraphPanel], folder: Path, stem: str, *, progress: Any = None
) -> list[Path]:
    """Write each panel's graph as a PNG in `folder`; return the paths.

    The files keep the renderer's default colours, dark on white, for papers and slides."""
    from peg_studio.learn.graph_render import render_graph

    written = []
    for index, panel in enumerate(panels):
        slug = "".join(ch if ch.isalnum() else "-" for ch in panel.title.lower()).strip("-")
        path = folder / f"{stem}-{index + 1}-{slug[:40]}.png"
        render_graph(panel.graph, path, title=panel.title)
        written.append(path)
    return written


class GraphScene(GuiScene):
    name = "graph"
    still = True
    hints = (("A", "sum / votes"), ("E", "export PNG"), ("Left/Right", "group"), ("Esc", "back"))

    def __init__(self, catalog: Any = None, *, highlight: Any = None) -> None:
        self.catalog = catalog
        self.highlight = highlight

    def enter(self, context: Any) -> None:
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.aggregate = "sum"
        self.result: dict | None = None
        self.surfaces: list[pygame.Surface] = []
        self.group_index = 0
        self.job: Job | None = None
        self.catalog_job: Job | None = None
        self.export_job: Job | None = None
        self.message = ""
        self.ratings_path = ""
        self.table = Table(
            [
                Column("rank", "#", 0.5, fmt=lambda v: "–" if v is None else str(v)),
                Column("name", "Demonstration", 2.6),
                Column("score", "Score (learned)", 1.4, fmt=format_number),
                Column("manual_rank", "# (DAG)", 0.9, fmt=lambda v: "–" if v is None else str(v)),
            ],
            sort_key="rank",
        )
        super().enter(context)
        if self.catalog is None:
            self.catalog_job = start_loading(context, self.task)
        else:
            self.learn()

    def panel_area(self) -> pygame.Rect:
        """Where the graph cards go: left of the ranking, between their titles and the message."""
        width, height = self.context.window_size
        top = theme.HEADER_HEIGHT + theme.PADDING + TOOLBAR_HEIGHT + TITLE_HEIGHT
        bottom = height - HINTS_HEIGHT - MESSAGE_HEIGHT - theme.PADDING
        return pygame.Rect(
            theme.PADDING, top, width - RANKING_WIDTH - 3 * theme.PADDING, bottom - top
        )

    def card_rects(self, count: int) -> list[pygame.Rect]:
        """`count` graph cards side by side in the panel area."""
        area = self.panel_area()
        card_width = (area.width - (count - 1) * theme.PADDING) // max(count, 1)
        return [
            pygame.Rect(area.x + i * (card_width + theme.PADDING), area.y, card_width, area.height)
            for i in range(count)
        ]

    def image_size(self, count: int | None = None) -> tuple[int, int]:
        """The pixels each graph is rendered at: a card less its margin (one card per group)."""
        if count is None:
            count = 1 if self.result is not None and self.result["groups"] else 2
        card = self.card_rects(count)[0]
        return (
            max(card.width - 2 * CARD_MARGIN, 200),
            max(card.height - 2 * CARD_MARGIN, 200),
        )

    def learn(self) -> None:
        """Learn and draw the graphs in the background."""
        if self.catalog is None or self.catalog.table is None:
            self.message = "No scored demonstrations of this task yet: record some first."
            return
        demos = [entry.name for entry in self.catalog.usable]
        self.job = self.context.jobs.start_thread(
            "graph",
            "learning the performance graph",
            compute_session_graphs,
            self.task,
            self.catalog.table,
            demos,
            self.image_size(),
            self.aggregate,
        )

    def load_ratings(self, path: str) -> None:
        if not path.strip():
            self.message = "Type the path of a ratings file (JIGSAWS meta file or CSV) first."
            return
        self.job = self.context.jobs.start_thread(
            "ratings",
            "learning graphs from ratings",
            compute_rating_graphs,
            Path(path).expanduser(),
            self.image_size(count=1),
        )

    def resize(self, size: tuple[int, int]) -> None:
        super().resize(size)
        drawn = self.surfaces[0].get_size() if self.surfaces else None
        if drawn is not None and drawn != self.image_size() and self.job is None:
            if self.result["groups"]:
                self.load_ratings(self.ratings_path)
            else:
                self.learn()

    def build(self, size: tuple[int, int]) -> None:
        width = size[0]
        y = theme.HEADER_HEIGHT + theme.PADDING
        self.add(
            "graph.aggregate",
            button(
                self.manager,
                pygame.Rect(theme.PADDING, y, 190, 34),
                f"Aggregate: {self.aggregate}  [A]",
            ),
        )
        self.add(
            "graph.export",
            button(
                self.manager,
                pygame.Rect(theme.PADDING + 200, y, 150, 34),
                "Export PNG  [E]",
                primary=True,
            ),
        )
        self.add(
            "graph.sessions",
            button(self.manager, pygame.Rect(theme.PADDING + 360, y, 150, 34), "From sessions"),
        )
        # The ratings entry takes what the buttons leave of the row, up to RATINGS_ENTRY_WIDTH.
        entry_x = theme.PADDING + 520
        entry_width = min(RATINGS_ENTRY_WIDTH, width - theme.PADDING - 140 - entry_x)
        entry = pygame_gui.elements.UITextEntryLine(
            pygame.Rect(entry_x, y, entry_width, 34),
            self.manager,
            placeholder_text="ratings file (.txt or .csv)",
        )
        entry.set_text(self.ratings_path)
        self.add("graph.ratings_path", entry)
        self.add(
            "graph.ratings",
            button(
                self.manager, pygame.Rect(entry_x + entry_width + 10, y, 130, 34), "Load ratings"
            ),
        )
        self.panel_top = y + TOOLBAR_HEIGHT
        area = self.panel_area()
        self.table.rect = pygame.Rect(
            width - RANKING_WIDTH - theme.PADDING, area.y, RANKING_WIDTH, area.height
        )
        self.extra_targets = self.table.targets("graph.ranking")

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "graph.aggregate":
            self._toggle_aggregate()
        elif name == "graph.export":
            self._export()
        elif name == "graph.sessions":
            self.learn()
        elif name == "graph.ratings_path" and event.type == pygame_gui.UI_TEXT_ENTRY_CHANGED:
            self.ratings_path = event.text
        elif name == "graph.ratings" or (
            name == "graph.ratings_path" and event.type == pygame_gui.UI_TEXT_ENTRY_FINISHED
        ):
            self.load_ratings(self.ratings_path)
        return None

    def exit(self) -> None:
        self.cancel_jobs("catalog_job", "job", "export_job")

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key == pygame.K_ESCAPE:
            return Pop()
        if key == pygame.K_a:
            self._toggle_aggregate()
        elif key == pygame.K_e:
            self._export()
        elif (
            key in (pygame.K_LEFT, pygame.K_RIGHT)
            and self.result is not None
            and self.result["groups"]
        ):
            step = 1 if key == pygame.K_RIGHT else -1
            self.group_index = (self.group_index + step) % len(self.result["groups"])
        return None

    def on_event(self, event: Any) -> Transition | None:
        self.table.handle_event(event)
        self.extra_targets = self.table.targets("graph.ranking")
        return None

    def _toggle_aggregate(self) -> None:
        self.aggregate = "votes" if self.aggregate == "sum" else "sum"
        aggregate = self.named.get("graph.aggregate")
        if aggregate is not None:
            aggregate.set_text(f"Aggregate: {self.aggregate}  [A]")
        self.learn()

    def _export(self) -> None:
        if self.result is None:
            self.message = "Nothing to export yet."
            return
        folder = self.context.sessions_dir / self.task.name / "graphs"
        self.export_job = self.context.jobs.start_thread(
            "export",
            "exporting the graphs",
            export_graphs,
            self.result["panels"],
            folder,
            self.task.name,
        )

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        for attribute, job in self.ended_jobs("catalog_job", "job", "export_job"):
            if job.failure is not None:
                return Push(FailureDialog(job.failure))
            if job.state is not JobState.DONE:
                continue
            if attribute == "catalog_job":
                self.catalog = job.result
                self.learn()
            elif attribute == "job":
                self.result = job.result
                self.group_index = 0
                self.surfaces = [
                    image_surface(panel.image.data, panel.image.size)
                    for panel in self.result["panels"]
                ]
                self.table.columns = [
                    replace(column, title=self.result["score_title"])
                    if column.key == "score"
                    else column
                    for column in self.table.columns
                ]
                self.table.set_rows(self.result["rows"])
                self.extra_targets = self.table.targets("graph.ranking")
                dropped = [edge for panel in self.result["panels"] for edge in panel.dropped]
                self.message = (
                    f"{len(dropped)} edge(s) dropped to keep the graph acyclic." if dropped else ""
                )
            else:
                self.message = f"Exported {len(job.result)} PNG(s) to {job.result[0].parent}"
        return None

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        height = surface.get_height()
        draw_header(
            surface,
            f"Graph · {self.task.name}",
            "performance graphs over the specifications (hard specs in red)",
        )
        top = self.panel_top
        if self.result is not None:
            if self.result["groups"]:
                shown = [(self.result["panels"][self.group_index], self.surfaces[self.group_index])]
                groups = self.result["groups"]
                theme.draw_text(
                    surface,
                    "Groups: "
                    + "  ".join(
                        f"[{g}]" if i == self.group_index else g for i, g in enumerate(groups)
                    )
                    + "   (Left/Right)",
                    (theme.PADDING, top + 4),
                    size=theme.FONT_BODY,
                )
            else:
                shown = list(zip(self.result["panels"], self.surfaces, strict=True))
            for (panel, image), card in zip(shown, self.card_rects(len(shown)), strict=True):
                draw_card(surface, card, image)
                if not self.result["groups"]:
                    title = fit_text(panel.title, card.width, theme.FONT_BODY, bold=True)
                    theme.draw_text(
                        surface, title, (card.x, top + 4), size=theme.FONT_BODY, bold=True
                    )
        elif self.catalog_job is not None or self.job is not None:
            draw_job_progress(
                surface, (theme.PADDING + 180, top + 80), self.catalog_job or self.job
            )
        else:
            theme.draw_text(
                surface,
                self.message,
                (theme.PADDING + 20, top + 60),
                size=theme.FONT_HEADING,
                colour=theme.TEXT_DIM,
            )
        theme.draw_text(
            surface,
            "Ranking of the demonstrations",
            (self.table.rect.x, top + 4),
            size=theme.FONT_BODY,
            bold=True,
        )
        self.table.draw(surface)
        if self.message and self.result is not None:
            theme.draw_text(
                surface,
                fit_text(self.message, surface.get_width() - 2 * theme.PADDING, theme.FONT_BODY),
                (theme.PADDING, height - HINTS_HEIGHT - MESSAGE_HEIGHT // 2),
                size=theme.FONT_BODY,
                colour=theme.WARN,
                anchor="midleft",
            )


def draw_card(surface: pygame.Surface, card: pygame.Rect, image: pygame.Surface) -> pygame.Rect:
    """`image` centred on a card of its own background colour (the theme's panel, as the
    renderer is given `graph_colours()`), with rounded corners and the panels' frame.
    Returns where the image went."""
    paper = image.get_at((0, 0))[:3]
    pygame.draw.rect(surface, paper, card, border_radius=6)
    pygame.draw.rect(surface, theme.BORDER, card, width=1, border_radius=6)
    placed = image.get_rect(center=card.center)
    surface.blit(image, placed)
    return placed
