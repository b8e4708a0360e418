"""One batch of a rating block: each demonstration replayed like a video (play, pause, replay)
and rated 1-5 per specification; then the batch's overall rating 1-3, the specifications in
priority order and the attention check; Submit writes the batch to the study log.

The demonstrations are shown in an order drawn for the participant (seeded by their
number and the batch), and the log keeps that order.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pygame

from peg_studio.session import read_session
from peg_studio.study.participant import ParticipantRun, Step
from peg_studio.ui import theme
from peg_studio.ui.scenes import Pop, Transition
from peg_studio.ui.study import ParticipantScreen
from peg_studio.ui.widgets import button
from peg_studio.ui.world_view import DemoPlayback

LIKERT = range(1, 6)
OVERALL = range(1, 4)
TURN_STEPS_PER_S = 4.0
"""How fast a turn-based demonstration plays (steps per second)."""
PANEL_WIDTH = 520


class RatingScene(ParticipantScreen):
    name = "study.rating"

    def __init__(self, run: ParticipantRun, step: Step) -> None:
        super().__init__(run, step)
        block = step.block
        batch = list(block.batches()[step.number - 1])
        order = np.random.default_rng([run.number, step.number]).permutation(len(batch))
        self.demos: list[Path] = [batch[i] for i in order]
        self.specs = block.task.specs
        self.ratings: list[dict[str, int]] = [{} for _ in self.demos]
        self.index = 0
        """The demonstration shown; len(demos) is the batch's own page."""
        self.overall: int | None = None
        self.priority: list[str] = []
        self.attention: int | None = None
        self.position = 0.0
        self.playing = True

    def enter(self, context: Any) -> None:
        assert self.step is not None
        sessions = [read_session(path) for path in self.demos]
        self.playbacks = [DemoPlayback(self.step.block.task, session) for session in sessions]
        self.rates = [1.0 / s.dt if s.dt else TURN_STEPS_PER_S for s in sessions]
        super().enter(context)

    @property
    def on_batch_page(self) -> bool:
        return self.index >= len(self.demos)

    # --- layout -------------------------------------------------------------------------------

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        self.world = pygame.Rect(
            theme.PADDING,
            theme.HEADER_HEIGHT + theme.PADDING,
            width - PANEL_WIDTH - 3 * theme.PADDING,
            height - theme.HEADER_HEIGHT - 110,
        )
        self.panel = pygame.Rect(
            self.world.right + theme.PADDING, self.world.y, PANEL_WIDTH, self.world.height + 50
        )
        below = self.world.bottom + 10
        x = self.world.x
        self.add("rating.play", button(self.manager, pygame.Rect(x, below, 110, 38), "Pause"))
        self.add(
            "rating.replay", button(self.manager, pygame.Rect(x + 120, below, 110, 38), "Replay")
        )
        px = self.panel.x + theme.PADDING
        if self.on_batch_page:
            self._build_batch_page(px)
        else:
            y = self.panel.y + 70
            for spec in self.specs:
                for value in LIKERT:
                    self.add(
                        f"rating.{spec.name}.{value}",
                        button(
                            self.manager,
                            pygame.Rect(px + (value - 1) * 52, y + 46, 44, 34),
                            str(value),
                        ),
                    )
                y += 100
            last = self.index == len(self.demos) - 1
            self.add(
                "rating.next",
                button(
                    self.manager,
                    pygame.Rect(px, self.panel.bottom - 56, 260, 42),
                    "On to the batch" if last else "Next demonstration",
                    primary=True,
                ),
            )
        self._enable()

    def _build_batch_page(self, px: int) -> None:
        y = self.panel.y + 70
        for value in OVERALL:
            self.add(
                f"rating.overall.{value}",
                button(self.manager, pygame.Rect(px + (value - 1) * 52, y, 44, 34), str(value)),
            )
        y += 90
        for index, spec in enumerate(self.specs):
            self.add(
                f"rating.priority.{spec.name}",
                button(self.manager, pygame.Rect(px, y + index * 42, 300, 36), spec.name),
            )
        self.add(
            "rating.priority.clear",
            button(self.manager, pygame.Rect(px + 310, y, 120, 36), "Start over"),
        )
        y += 42 * len(self.specs) + 50
        self.attention_y = y - 28
        if self.step is not None and self.step.block.attention_check is not None:
            for value in LIKERT:
                self.add(
                    f"rating.attention.{value}",
                    button(
                        self.manager, pygame.Rect(px + (value - 1) * 52, y + 10, 44, 34), str(value)
                    ),
                )
        self.add(
            "rating.submit",
            button(
                self.manager,
                pygame.Rect(px, self.panel.bottom - 56, 260, 42),
                "Submit",
                primary=True,
            ),
        )

    def _enable(self) -> None:
        if self.on_batch_page:
            check = self.step is not None and self.step.block.attention_check is not None
            ready = (
                self.overall is not None
                and len(self.priority) == len(self.specs)
                and (self.attention is not None or not check)
            )
            name, enabled = "rating.submit", ready
        else:
            name, enabled = "rating.next", len(self.ratings[self.index]) == len(self.specs)
        element = self.named.get(name)
        if element is not None:
            element.enable() if enabled else element.disable()

    # --- input --------------------------------------------------------------------------------

    def on_widget(self, name: str, event: Any) -> Transition | None:
        parts = name.split(".")
        if name == "rating.play":
            self._play(not self.playing)
        elif name == "rating.replay":
            self.position = 0.0
            self._play(True)
        elif name == "rating.next":
            self.index += 1
            self.position = 0.0
            self.playing = True
            self.resize(self.context.window_size)
        elif name == "rating.submit":
            return self.submit()
        elif parts[1] == "overall":
            self.overall = int(parts[2])
        elif parts[1] == "attention":
            self.attention = int(parts[2])
        elif name == "rating.priority.clear":
            self.priority = []
        elif parts[1] == "priority" and parts[2] not in self.priority:
            self.priority.append(parts[2])
        elif len(parts) == 3 and not self.on_batch_page:
            self.ratings[self.index][parts[1]] = int(parts[2])
        self._enable()
        return None

    def _play(self, playing: bool) -> None:
        self.playing = playing
        element = self.named.get("rating.play")
        if element is not None:
            element.set_text("Pause" if playing else "Play")

    def submit(self) -> Transition:
        assert self.step is not None
        self.run.rated(
            self.step,
            list(zip(self.demos, self.ratings, strict=True)),
            overall=self.overall or 0,
            priority=self.priority,
            attention=self.attention,
        )
        return Pop()

    def frame_update(self, elapsed: float) -> Transition | None:
        transition = super().frame_update(elapsed)
        shown = min(self.index, len(self.demos) - 1)
        if self.playing:
            self.position += elapsed * self.rates[shown]
            if self.position >= self.playbacks[shown].steps:
                self.position = float(self.playbacks[shown].steps)
                self._play(False)
        return transition

    # --- drawing ------------------------------------------------------------------------------

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        assert self.step is not None
        shown = min(self.index, len(self.demos) - 1)
        what = (
            "the batch as a whole"
            if self.on_batch_page
            else f"demonstration {self.index + 1} of {len(self.demos)}"
        )
        self.draw_progress(surface, f"Rate {what}")
        playback = self.playbacks[shown]
        pygame.draw.rect(surface, theme.PANEL, self.world, border_radius=6)
        playback.draw(surface, playback.camera(self.world.inflate(-8, -8)), self.position)
        theme.draw_text(
            surface,
            f"step {int(self.position)} of {playback.steps}",
            (self.world.x + 250, self.world.bottom + 29),
            colour=theme.TEXT_DIM,
            anchor="midleft",
            cache=False,
        )
        inner = theme.draw_panel(surface, self.panel)
        if self.on_batch_page:
            self._draw_batch_page(surface, inner)
            return
        theme.draw_text(
            surface,
            "How well did this demonstration do? 1 = not at all, 5 = fully",
            (inner.x, inner.y),
            size=theme.FONT_BODY,
            bold=True,
        )
        y = self.panel.y + 70
        for spec in self.specs:
            question = spec.question or spec.description or spec.name
            for index, line in enumerate(theme.wrap_text(question, inner.width)[:2]):
                theme.draw_text(surface, line, (inner.x, y + index * 20))
            self._mark(surface, self.ratings[self.index].get(spec.name), inner.x, y + 46)
            y += 100

    def _draw_batch_page(self, surface: pygame.Surface, inner: pygame.Rect) -> None:
        theme.draw_text(
            surface,
            "Overall, how good were these demonstrations? 1 = poor, 3 = good",
            (inner.x, inner.y),
            bold=True,
        )
        self._mark(surface, self.overall, inner.x, self.panel.y + 70)
        y = self.panel.y + 135
        theme.draw_text(
            surface,
            "Which rule mattered most? Click them in order of priority:",
            (inner.x, y),
            bold=True,
        )
        for place, name in enumerate(self.priority, start=1):
            index = [spec.name for spec in self.specs].index(name)
            theme.draw_text(
                surface,
                f"#{place}",
                (inner.x + 440, y + 42 + index * 42),
                colour=theme.ACCENT,
                bold=True,
            )
        check = self.step.block.attention_check if self.step is not None else None
        if check is not None:
            theme.draw_text(surface, check.question, (inner.x, self.attention_y), bold=True)
            self._mark(surface, self.attention, inner.x, self.attention_y + 38)

    def _mark(self, surface: pygame.Surface, value: int | None, x: int, y: int) -> None:
        if value is not None:
            rect = pygame.Rect(x + (value - 1) * 52 - 3, y - 3, 50, 40)
            pygame.draw.rect(surface, theme.ACCENT, rect, width=3, border_radius=6)
