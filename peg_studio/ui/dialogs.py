"""Modal dialogs drawn over the scene below: a failure message, a yes/no question."""

from __future__ import annotations

from typing import Any

import pygame

from peg_studio.ui import theme
from peg_studio.ui.failures import Failure
from peg_studio.ui.scenes import Pop, Transition
from peg_studio.ui.widgets import GuiScene, button

DIALOG_SIZE = (640, 260)


class Dialog(GuiScene):
    """A centred box over a dimmed copy of the scene below."""

    opaque = False
    title = ""

    def box(self, size: tuple[int, int]) -> pygame.Rect:
        rect = pygame.Rect((0, 0), DIALOG_SIZE)
        rect.center = (size[0] // 2, size[1] // 2)
        return rect

    def body(self) -> list[str]:
        return []

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        shade = pygame.Surface(surface.get_size(), pygame.SRCALPHA)
        shade.fill((0, 0, 0, 150))
        surface.blit(shade, (0, 0))
        box = self.box(surface.get_size())
        inner = theme.draw_panel(surface, box, title=self.title)
        y = inner.y
        for line in self.body():
            for wrapped in theme.wrap_text(line, inner.width, theme.FONT_BODY):
                theme.draw_text(
                    surface, wrapped, (inner.x, y), size=theme.FONT_BODY, colour=theme.TEXT
                )
                y += 22


class FailureDialog(Dialog):
    """What went wrong, what to do, where the details are; OK (Enter/Esc) closes it."""

    name = "failure"
    hints = (("Enter", "OK"),)

    def __init__(self, failure: Failure, *, opaque: bool = False) -> None:
        self.failure = failure
        self.opaque = opaque
        self.title = failure.title

    def body(self) -> list[str]:
        return self.failure.lines()

    def build(self, size: tuple[int, int]) -> None:
        box = self.box(size)
        self.add(
            "failure.ok",
            button(
                self.manager,
                pygame.Rect(box.right - 132, box.bottom - 52, 112, 36),
                "OK",
                primary=True,
            ),
        )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        return Pop() if name == "failure.ok" else None

    def on_key(self, key: int, event: Any) -> Transition | None:
        return Pop() if key in (pygame.K_RETURN, pygame.K_KP_ENTER, pygame.K_ESCAPE) else None


class ConfirmDialog(Dialog):
    """A yes/no question; pops with True (Enter/Y) or False (Esc/N)."""

    name = "confirm"
    hints = (("Y", "yes"), ("N", "no"))

    def __init__(self, title: str, question: str, yes: str = "Yes", no: str = "Cancel") -> None:
        self.title = title
        self.question = question
        self.yes, self.no = yes, no

    def body(self) -> list[str]:
        return [self.question]

    def build(self, size: tuple[int, int]) -> None:
        box = self.box(size)
        self.add(
            "confirm.yes",
            button(
                self.manager,
                pygame.Rect(box.right - 132, box.bottom - 52, 112, 36),
                self.yes,
                primary=True,
            ),
        )
        self.add(
            "confirm.no",
            button(self.manager, pygame.Rect(box.right - 256, box.bottom - 52, 112, 36), self.no),
        )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        return Pop(name == "confirm.yes") if name in ("confirm.yes", "confirm.no") else None

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key in (pygame.K_RETURN, pygame.K_KP_ENTER, pygame.K_y):
            return Pop(True)
        if key in (pygame.K_ESCAPE, pygame.K_n):
            return Pop(False)
        return None
