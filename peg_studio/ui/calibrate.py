"""The wheel calibration view: the input layer's state machine, drawn, with live axis bars."""

from __future__ import annotations

from typing import Any

import pygame

from peg_studio.input.calibration import PROMPTS, Step
from peg_studio.ui import theme
from peg_studio.ui.scenes import Pop, Transition
from peg_studio.ui.widgets import GuiScene, button, draw_centred_bar, draw_header

STEPS = [step for step in Step if step is not Step.DONE]


class CalibrationScene(GuiScene):
    """Walks through rest, both locks and both pedals; Enter confirms a step, R restarts."""

    name = "calibrate"
    hints = (("Enter", "confirm step"), ("R", "restart"), ("Esc", "cancel"))

    def __init__(self, source: Any, adapter: Any) -> None:
        self.source = source
        self.adapter = adapter
        self.pending: list[Any] = []
        self.saved = None

    def enter(self, context: Any) -> None:
        self.calibration = self.source.start_calibration()
        super().enter(context)

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        y = height - 130
        self.add(
            "calibrate.confirm",
            button(self.manager, pygame.Rect(width // 2 + 10, y, 160, 40), "Confirm", primary=True),
        )
        self.add(
            "calibrate.restart",
            button(self.manager, pygame.Rect(width // 2 - 170, y, 160, 40), "Restart"),
        )
        self.add(
            "calibrate.cancel",
            button(self.manager, pygame.Rect(width // 2 - 350, y, 160, 40), "Cancel"),
        )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        return self._act(name.removeprefix("calibrate."))

    def on_key(self, key: int, event: Any) -> Transition | None:
        actions = {
            pygame.K_RETURN: "confirm",
            pygame.K_KP_ENTER: "confirm",
            pygame.K_r: "restart",
            pygame.K_ESCAPE: "cancel",
        }
        if key in actions:
            return self._act(actions[key])
        return None

    def _act(self, action: str) -> Transition | None:
        if action == "confirm":
            self.calibration.confirm()
            if self.calibration.done:
                self.saved = self.source.finish_calibration(save=True)
                return Pop("calibrated")
        elif action == "restart":
            self.calibration.restart()
        elif action == "cancel":
            self.source.finish_calibration(save=False)
            return Pop("cancelled")
        return None

    def on_event(self, event: Any) -> Transition | None:
        self.pending.append(event)
        return None

    def update(self, dt: float) -> Transition | None:
        events, self.pending = self.adapter.process(self.pending), []
        self.source.handle(events)
        return None

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        width, height = surface.get_size()
        draw_header(surface, "Calibrate the wheel", self.source.name)
        panel = pygame.Rect(
            width // 2 - 360, theme.HEADER_HEIGHT + 30, 720, height - theme.HEADER_HEIGHT - 200
        )
        inner = theme.draw_panel(surface, panel, title="Steps")
        y = inner.y
        current = self.calibration.step
        for index, step in enumerate(STEPS):
            done = STEPS.index(current) > index if current in STEPS else True
            colour = theme.GOOD if done else (theme.ACCENT if step is current else theme.TEXT_DIM)
            marker = "✓" if done else str(index + 1)
            pygame.draw.circle(
                surface,
                colour,
                (inner.x + 12, y + 12),
                11,
                width=0 if step is current or done else 2,
            )
            theme.draw_text(
                surface,
                marker if marker != "✓" else "ok",
                (inner.x + 12, y + 12),
                size=theme.FONT_SMALL - 2,
                colour=theme.BACKGROUND if step is current or done else colour,
                bold=True,
                anchor="center",
            )
            theme.draw_text(
                surface,
                PROMPTS[step],
                (inner.x + 34, y + 2),
                size=theme.FONT_BODY,
                colour=theme.TEXT if step is current else theme.TEXT_DIM,
            )
            y += 34
        y += 10
        ready = self.calibration.ready
        status = self.calibration.message or (
            "Ready: confirm to go on." if ready else "Waiting for movement…"
        )
        theme.draw_text(
            surface,
            status,
            (inner.x, y),
            size=theme.FONT_BODY,
            colour=theme.GOOD if ready else theme.WARN,
            bold=True,
        )
        y += 36
        theme.draw_text(
            surface,
            "Axes (raw)",
            (inner.x, y),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
        )
        y += 22
        for axis, value in sorted(self.calibration.last_values.items()):
            theme.draw_text(surface, f"axis {axis}", (inner.x, y), size=theme.FONT_SMALL)
            draw_centred_bar(
                surface, pygame.Rect(inner.x + 70, y + 3, inner.width - 140, 12), value
            )
            theme.draw_text(
                surface, f"{value:+.2f}", (inner.right, y), size=theme.FONT_SMALL, anchor="topright"
            )
            y += 20
