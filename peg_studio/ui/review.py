"""Review: every session scored against every specification, its robustness over time, a replay.

Selecting a row prepares, in a job thread, the robustness plot (matplotlib
Agg) and a re-simulated playback of the demonstration; the timeline slider,
the arrow keys or a click on the plot scrub through it. Each spec's deciding
moment (`peg_studio.stl.explain`) is ringed on the plot; J jumps the replay to
the next one, violated specs first, a click on a ring to its own, and the caption says
why.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pygame
import pygame_gui

from peg_studio.ui import theme
from peg_studio.ui.catalog import score_title, start_loading
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.plots import robustness_plot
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
from peg_studio.ui.world_view import DemoPlayback

if TYPE_CHECKING:
    from peg_studio.tasks import Task

GRID_STEPS_PER_S = 4.0
MARK_HIT_SIZE = 16
"""Pixels of the square around a deciding moment's ring that a click on it hits."""
CAPTION_HEIGHT = 22
"""The replay panel's caption strip (step counter, divergence note), above the world view."""


def prepare_review(task: Task, session: Any, *, progress: Any = None) -> tuple:
    """Every spec's robustness signal and explanation, and the playback of one session
    (a job thread)."""
    from peg_studio import stl

    params = task.params_for(session.header["map"])
    curves = {
        spec.name: stl.robustness(spec.parsed, session.signals, params=params, dt=session.dt)
        for spec in task.specs
    }
    explanations = {
        spec.name: stl.explain(spec.parsed, session.signals, params=session.params, dt=session.dt)
        for spec in task.specs
    }
    return curves, explanations, DemoPlayback(task, session, progress=progress)


def draw_robustness(
    task: Task,
    session: Any,
    curves: dict,
    explanations: dict,
    size_px: tuple[int, int],
    *,
    progress: Any = None,
):
    """The robustness-over-time plot at `size_px` (a job thread: matplotlib is slow)."""
    hard = {spec.name: spec.hard for spec in task.specs}
    title = f"Robustness over time · {session.path.stem}"
    moments = {
        name: explanation.sample
        for name, explanation in explanations.items()
        if explanation.sample is not None
    }
    return robustness_plot(curves, hard, size_px, dt=session.dt, title=title, moments=moments)


def deciding_order(task: Task, explanations: dict) -> list[str]:
    """The specs with a deciding moment, violated ones first, each group in the task's order."""
    names = [
        spec.name
        for spec in task.specs
        if spec.name in explanations and explanations[spec.name].sample is not None
    ]
    return sorted(names, key=lambda name: explanations[name].satisfied)


def session_columns(task: Task) -> list[Column]:
    """Session, operator, outcome, one robustness column per spec, satisfied count, score, rank."""
    columns = [
        Column("name", "Session", 2.2),
        Column("operator", "Operator", 1.0),
        Column("outcome", "Outcome", 1.2),
    ]
    for spec in task.specs:
        title = f"{spec.name}{' (H)' if spec.hard else ''}"
        columns.append(
            Column(
                f"rho:{spec.name}", title, 1.1, fmt=format_number, colour=theme.robustness_colour
            )
        )
    columns += [
        Column("satisfied", "Sat.", 0.5, fmt=lambda v: "–" if v is None else v),
        Column("score", score_title(task), 1.3, fmt=format_number),
        Column("rank", "Rank", 0.5, fmt=lambda v: "–" if v is None else str(v)),
    ]
    return columns


class ReviewScene(GuiScene):
    name = "review"
    hints = (
        ("Up/Down", "select"),
        ("Space", "play/pause"),
        ("Left/Right", "step"),
        ("Click header", "sort"),
        ("G", "graph"),
        ("Esc", "back"),
    )

    def __init__(self, catalog: Any = None) -> None:
        self.catalog = catalog

    def enter(self, context: Any) -> None:
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.table = Table(session_columns(self.task), sort_key="rank")
        self.catalog_job: Job | None = None
        self.detail_job: Job | None = None
        self.selected_entry = None
        self.plot = None
        self.plot_surface: pygame.Surface | None = None
        self.plot_job: Job | None = None
        self.curves: dict | None = None
        self.explanations: dict | None = None
        self.explained: str | None = None
        """The spec whose deciding moment J jumped to last (the caption says why)."""
        self.playback: DemoPlayback | None = None
        self.position = 0.0
        self.playing = False
        super().enter(context)
        if self.catalog is None:
            self.catalog_job = start_loading(context, self.task)
        else:
            self._show_catalog()

    def _show_catalog(self) -> None:
        rows = []
        for entry in [*self.catalog.usable, *self.catalog.incomplete]:
            row = entry.row()
            satisfied = sum(1 for value in entry.robustness.values() if value >= 0)
            row["satisfied"] = f"{satisfied}/{len(self.task.specs)}" if entry.robustness else None
            rows.append(row)
        self.table.set_rows(rows)
        if rows and self.table.selected is None:
            self.table.selected = 0
            self._select()
        self.extra_targets = self._targets()

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        top = theme.HEADER_HEIGHT + theme.PADDING
        table_height = max(int((height - top - 30) * 0.36), 3 * theme.ROW_HEIGHT)
        self.table.rect = pygame.Rect(theme.PADDING, top, width - 2 * theme.PADDING, table_height)
        lower = top + table_height + theme.PADDING
        lower_height = height - lower - 30 - theme.PADDING
        half = (width - 3 * theme.PADDING) // 2
        self.plot_rect = pygame.Rect(theme.PADDING, lower, half, lower_height)
        self.replay_rect = pygame.Rect(
            self.plot_rect.right + theme.PADDING, lower, half, lower_height - 52
        )
        # The caption has a strip of its own: drawn over the world it would hide the car or cells.
        self.caption_rect = pygame.Rect(
            self.replay_rect.x + 10,
            self.replay_rect.y + 6,
            self.replay_rect.width - 20,
            CAPTION_HEIGHT,
        )
        self.world_rect = pygame.Rect(
            self.replay_rect.x + 4,
            self.caption_rect.bottom,
            self.replay_rect.width - 8,
            self.replay_rect.bottom - 4 - self.caption_rect.bottom,
        )
        controls_y = self.replay_rect.bottom + 10
        self.add(
            "review.play",
            button(
                self.manager,
                pygame.Rect(self.replay_rect.x, controls_y, 90, 34),
                "Pause" if self.playing else "Play",
            ),
        )
        steps = self.playback.steps if self.playback is not None else 1
        self.add(
            "review.timeline",
            pygame_gui.elements.UIHorizontalSlider(
                pygame.Rect(
                    self.replay_rect.x + 100, controls_y + 2, self.replay_rect.width - 100, 30
                ),
                min(self.position, steps),
                (0, max(steps, 1)),
                self.manager,
            ),
        )
        self.add(
            "review.graph",
            button(
                self.manager, pygame.Rect(width - theme.PADDING - 150, 8, 150, 32), "Graph  [G]"
            ),
        )
        self.extra_targets = self._targets()
        self._replot()

    def _replot(self) -> None:
        """Draw the robustness plot again when the data or the plot's size changed."""
        if self.curves is None or self.selected_entry is None:
            return
        if self.plot is not None and tuple(self.plot.size) == tuple(self.plot_rect.size):
            return
        if self.plot_job is not None and self.plot_job.running:
            self.plot_job.cancel()
        self.plot_job = self.context.jobs.start_thread(
            "plot",
            "drawing the robustness plot",
            draw_robustness,
            self.task,
            self.selected_entry.session,
            self.curves,
            self.explanations,
            self.plot_rect.size,
        )

    def _targets(self) -> dict[str, pygame.Rect]:
        targets = self.table.targets("review.sessions")
        if self.plot is not None and self.plot.size == tuple(self.plot_rect.size):
            x, y, w, h = self.plot.axes
            targets["review.plot"] = pygame.Rect(self.plot_rect.x + x, self.plot_rect.y + y, w, h)
            for name, (mark_x, mark_y) in self.plot.marks.items():
                ring = pygame.Rect(0, 0, MARK_HIT_SIZE, MARK_HIT_SIZE)
                ring.center = (self.plot_rect.x + mark_x, self.plot_rect.y + mark_y)
                targets[f"review.moment.{name}"] = ring
        return targets

    # --- input -------------------------------------------------------------------------------

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "review.play":
            self._toggle_play()
        elif name == "review.timeline" and event.type == pygame_gui.UI_HORIZONTAL_SLIDER_MOVED:
            self.position = float(event.value)
            self._set_playing(False)
        elif name == "review.graph":
            return self._open_graph()
        return None

    def exit(self) -> None:
        self.cancel_jobs("catalog_job", "detail_job", "plot_job")

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key == pygame.K_ESCAPE:
            return Pop()
        if key in (pygame.K_UP, pygame.K_DOWN) and self.table.move_selection(
            1 if key == pygame.K_DOWN else -1
        ):
            self._select()
        elif key == pygame.K_SPACE:
            self._toggle_play()
        elif key in (pygame.K_LEFT, pygame.K_RIGHT) and self.playback is not None:
            self._set_playing(False)
            self.position = min(
                max(round(self.position) + (1 if key == pygame.K_RIGHT else -1), 0),
                self.playback.steps,
            )
        elif key == pygame.K_HOME:
            self.position = 0.0
        elif key == pygame.K_END and self.playback is not None:
            self.position = float(self.playback.steps)
        elif key == pygame.K_g:
            return self._open_graph()
        elif key == pygame.K_j:
            self.jump_to_next_deciding_moment()
        return None

    def jump_to_next_deciding_moment(self) -> None:
        """Put the replay at the sample that decides the next spec's score (violated first)."""
        if self.playback is None or self.explanations is None:
            return
        order = deciding_order(self.task, self.explanations)
        if not order:
            return
        following = order.index(self.explained) + 1 if self.explained in order else 0
        self._jump_to_deciding_moment(order[following % len(order)])

    def _jump_to_deciding_moment(self, name: str) -> None:
        """Stop the replay at the sample that decides spec `name`; the caption says why."""
        assert self.playback is not None and self.explanations is not None
        self.explained = name
        self._set_playing(False)
        sample = self.explanations[name].sample
        self.position = float(min(sample, self.playback.steps))

    def on_event(self, event: Any) -> Transition | None:
        if self.table.handle_event(event):
            self._select()
        if (
            event.type == pygame.MOUSEBUTTONDOWN
            and event.button == 1
            and self.plot is not None
            and self.playback is not None
        ):
            targets = self._targets()
            area = targets.get("review.plot")
            ringed = [
                name
                for name in (self.plot.marks if self.explanations is not None else ())
                if targets[f"review.moment.{name}"].collidepoint(event.pos)
            ]
            if ringed:  # a deciding moment's ring: the replay goes there, the caption says why
                self._jump_to_deciding_moment(ringed[0])
            elif area is not None and area.collidepoint(event.pos):
                fraction = (event.pos[0] - area.x) / max(area.width, 1)
                self.position = round(fraction * self.playback.steps)
                self._set_playing(False)
        self.extra_targets = self._targets()
        return None

    def _toggle_play(self) -> None:
        if self.playback is None:
            return
        if not self.playing and self.position >= self.playback.steps:
            self.position = 0.0
        self._set_playing(not self.playing)

    def _set_playing(self, playing: bool) -> None:
        """Play or stop, and the button says what pressing it will do next."""
        self.playing = playing
        play = self.named.get("review.play")
        if play is not None:
            play.set_text("Pause" if playing else "Play")

    def _open_graph(self) -> Transition | None:
        from peg_studio.ui.graph import GraphScene

        return Push(GraphScene(self.catalog, highlight=self.selected_entry))

    def _select(self) -> None:
        row = self.table.selected_row
        entry = row["entry"] if row is not None else None
        if entry is None or entry is self.selected_entry:
            return
        self.selected_entry = entry
        if self.detail_job is not None and self.detail_job.running:
            self.detail_job.cancel()
        self._set_playing(False)
        self.detail_job = self.context.jobs.start_thread(
            "review",
            "preparing the replay",
            prepare_review,
            self.task,
            entry.session,
        )
        self.curves = self.plot = self.plot_surface = self.playback = None
        self.explanations = self.explained = None

    # --- simulation --------------------------------------------------------------------------

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        for job_name, job in self.ended_jobs("catalog_job", "detail_job", "plot_job"):
            if job.failure is not None:
                return Push(FailureDialog(job.failure))
            if job.state is not JobState.DONE:
                continue
            if job_name == "catalog_job":
                self.catalog = job.result
                self._show_catalog()
            elif job_name == "plot_job":
                self.plot = job.result
                self.plot_surface = image_surface(self.plot.data, self.plot.size)
                self.extra_targets = self._targets()
            elif self.selected_entry is not None:
                self.curves, self.explanations, self.playback = job.result
                self.position = 0.0
                self.resize(self.context.window_size)
        return None

    def update(self, dt: float) -> Transition | None:
        if self.playing and self.playback is not None:
            rate = (
                1.0 / self.selected_entry.session.dt
                if self.selected_entry.session.dt
                else GRID_STEPS_PER_S
            )
            self.position = min(self.position + dt * rate, float(self.playback.steps))
            if self.position >= self.playback.steps:
                self._toggle_play()
        self._sync_timeline()
        return None

    def _sync_timeline(self) -> None:
        """The slider shows the position however it moved: playing, keys, a click on the plot."""
        slider = self.named.get("review.timeline")
        playing_back = slider is not None and self.playback is not None
        if playing_back and slider.get_current_value() != self.position:
            slider.set_current_value(self.position)

    # --- drawing -----------------------------------------------------------------------------

    def caption(self) -> list[tuple[str, tuple[int, int, int], pygame.Rect]]:
        """The replay caption as (text, colour, rect): the step counter at the left and, when
        the re-simulation departs from the recording, a note at the right shortened to fit."""
        if self.playback is None:
            return []
        area = self.caption_rect
        measure = theme.font(theme.FONT_SMALL)
        step = f"step {self.position:.0f} / {self.playback.steps}"
        step_rect = pygame.Rect((0, 0), measure.size(step))
        step_rect.midleft = area.midleft
        items = [(step, theme.TEXT, step_rect)]
        if self.explained is not None and self.explanations is not None:
            explanation = self.explanations[self.explained]
            room = area.right - step_rect.right - theme.PADDING
            note = fit_text(explanation.text(self.explained), room, theme.FONT_SMALL)
            note_rect = pygame.Rect((0, 0), measure.size(note))
            note_rect.midright = area.midright
            tone = theme.robustness_colour(explanation.robustness)
            items.append((note, tone, note_rect))
        elif self.playback.diverges_at is not None:
            room = area.right - step_rect.right - theme.PADDING
            note = f"replay differs from the recording from step {self.playback.diverges_at}"
            note = fit_text(note, room, theme.FONT_SMALL)
            note_rect = pygame.Rect((0, 0), measure.size(note))
            note_rect.midright = area.midright
            items.append((note, theme.WARN, note_rect))
        return items

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        count = len(self.catalog.usable) if self.catalog is not None else 0
        draw_header(
            surface,
            f"Review · {self.task.name}",
            f"{count} sessions scored against {len(self.task.specs)} specifications"
            + (f", weighted by the {self.catalog.weighting}" if self.catalog is not None else ""),
        )
        self.table.draw(surface)
        pygame.draw.rect(surface, theme.PANEL, self.plot_rect, border_radius=6)
        if self.plot_surface is not None and self.plot.size == tuple(self.plot_rect.size):
            surface.blit(self.plot_surface, self.plot_rect.topleft)
            if self.playback is not None:
                x, y, w, h = self.plot.axes
                cursor_x = self.plot_rect.x + x + w * self.position / max(self.playback.steps, 1)
                pygame.draw.line(
                    surface,
                    theme.WARN,
                    (cursor_x, self.plot_rect.y + y),
                    (cursor_x, self.plot_rect.y + y + h),
                    2,
                )
        pygame.draw.rect(surface, theme.BORDER, self.plot_rect, width=1, border_radius=6)
        pygame.draw.rect(surface, theme.PANEL, self.replay_rect, border_radius=6)
        if self.playback is not None:
            camera = self.playback.camera(self.world_rect)
            self.playback.draw(surface, camera, self.position)
            for text, colour, rect in self.caption():
                theme.draw_text(surface, text, rect.topleft, size=theme.FONT_SMALL, colour=colour)
        else:
            job = self.catalog_job or self.detail_job
            if job is not None:
                draw_job_progress(surface, self.replay_rect.center, job)
            else:
                theme.draw_placeholder(surface, "Select a session", self.replay_rect.center)
        pygame.draw.rect(surface, theme.BORDER, self.replay_rect, width=1, border_radius=6)
