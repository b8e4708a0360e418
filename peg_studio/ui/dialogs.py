"""Modal dialogs drawn over the scene below: a failure message, a question with a few answers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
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


@dataclass(frozen=True)
class Choice:
    """One answer to a question: what `Pop` carries, its button's label, the key that picks it."""

    answer: str
    label: str
    key: str
    """A pygame key name ("return", "d", "escape"), shown on the button and in the footer."""


class QuestionDialog(Dialog):
    """A question with a few answers; pops with the chosen `Choice.answer`.

    The first choice is the primary one; the last is what Esc means (Cancel),
    so Esc never picks an answer that loses work. Buttons and the footer are
    made from the same choices, so they always name the same keys.
    """

    name = "question"
    waits_for_answer = True

    def __init__(self, title: str, question: str, choices: Sequence[Choice]) -> None:
        if len(choices) < 2 or choices[-1].key != "escape":
            raise ValueError("a question needs at least two choices, the last one on Esc")
        self.title = title
        self.question = question
        self.choices = tuple(choices)
        self.hints = [(_key_label(choice.key), choice.label) for choice in self.choices]

    def body(self) -> list[str]:
        return [self.question]

    def build(self, size: tuple[int, int]) -> None:
        box = self.box(size)
        right = box.right - 20
        for index, choice in enumerate(reversed(self.choices)):
            width = 150
            self.add(
                f"question.{choice.answer}",
                button(
                    self.manager,
                    pygame.Rect(right - width, box.bottom - 52, width, 36),
                    f"{choice.label}  [{_key_label(choice.key)}]",
                    primary=index == len(self.choices) - 1,
                ),
            )
            right -= width + 12

    def on_widget(self, name: str, event: Any) -> Transition | None:
        for choice in self.choices:
            if name == f"question.{choice.answer}":
                return Pop(choice.answer)
        return None

    def on_key(self, key: int, event: Any) -> Transition | None:
        pressed = pygame.key.name(key)
        if key == pygame.K_KP_ENTER:
            pressed = "return"
        for choice in self.choices:
            if pressed == choice.key:
                return Pop(choice.answer)
        return None


def _key_label(name: str) -> str:
    """How a key is written on a button: Enter, Esc, or the letter in capitals."""
    return {"return": "Enter", "escape": "Esc"}.get(name, name.upper() if len(name) == 1 else name)


CANCEL = Choice("cancel", "Cancel", "escape")
"""The answer that leaves everything as it was."""
