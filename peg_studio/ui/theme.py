"""The studio's look in one place: colours, fonts, spacing and the pygame_gui theme.

Every scene takes its colours from here, so the whole application stays
consistent; the sim layer names colours by *role* ("obstacle", "goal", ...) and
`world_colour` maps a role to a colour of this palette.
"""

from __future__ import annotations

import logging
from functools import cache, lru_cache
from pathlib import Path

import pygame

from peg_studio.paths import ASSETS_DIR
from peg_studio.ui import fonts

Colour = tuple[int, int, int]

BACKGROUND: Colour = (22, 25, 31)
PANEL: Colour = (33, 37, 45)
PANEL_RAISED: Colour = (43, 48, 58)
BORDER: Colour = (62, 68, 80)
TEXT: Colour = (230, 233, 238)
TEXT_DIM: Colour = (160, 167, 180)
ACCENT: Colour = (104, 168, 250)
GOOD: Colour = (92, 204, 132)
BAD: Colour = (250, 130, 130)
WARN: Colour = (238, 186, 74)
SELECTION: Colour = (38, 58, 88)
PRIMARY: Colour = (63, 108, 176)
"""The primary button's fill (theme.json's `active_bg`): the strongest accent a label sits on."""

WORLD_ROLES: dict[str, Colour] = {
    "background": (28, 32, 39),
    "free": (214, 219, 226),
    "obstacle": (58, 64, 76),
    "goal": (84, 196, 122),
    "start": (110, 160, 235),
    "agent": (245, 166, 35),
    "trail": (232, 128, 36),
    "sensor": (150, 120, 220),
    "grid": (168, 176, 188),
    "limit": (232, 92, 92),
    "text": (30, 33, 40),
}
UNKNOWN_ROLE: Colour = (200, 80, 200)

PADDING = 12
ROW_HEIGHT = 26
HEADER_HEIGHT = 48

FONT_SMALL = 14
FONT_BODY = 16
FONT_HEADING = 20
FONT_TITLE = 28

THEME_FILE: Path = ASSETS_DIR / "ui" / "theme.json"

_log = logging.getLogger(__name__)


def hex_colour(colour: Colour) -> str:
    """`colour` as matplotlib and CSS write it, `#rrggbb`."""
    return "#{:02x}{:02x}{:02x}".format(*colour)


def world_colour(role: str) -> Colour:
    """Colour of a sim drawing role; an unknown role is drawn magenta and logged once."""
    colour = WORLD_ROLES.get(role)
    if colour is None:
        _warn_unknown_role(role)
        return UNKNOWN_ROLE
    return colour


@cache
def _warn_unknown_role(role: str) -> None:
    _log.warning("no theme colour for drawing role %r; add it to theme.WORLD_ROLES", role)


def contrast_ratio(first: Colour, second: Colour) -> float:
    """WCAG 2 contrast ratio of two sRGB colours, from 1 (none) to 21 (black on white).

    Text needs at least 4.5 against its background (WCAG 1.4.3, level AA).

    >>> round(contrast_ratio((0, 0, 0), (255, 255, 255)), 1)
    21.0
    >>> contrast_ratio(TEXT, BACKGROUND) >= 4.5
    True
    """

    def luminance(colour: Colour) -> float:
        linear = [
            channel / 12.92 if channel <= 0.04045 else ((channel + 0.055) / 1.055) ** 2.4
            for channel in (value / 255 for value in colour[:3])
        ]
        return 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]

    lighter, darker = sorted((luminance(first), luminance(second)), reverse=True)
    return (lighter + 0.05) / (darker + 0.05)


def robustness_colour(value: float) -> Colour:
    """Green for a satisfied specification (robustness >= 0), red otherwise."""
    return GOOD if value >= 0 else BAD


def font(size: int = FONT_BODY, *, bold: bool = False) -> pygame.font.Font:
    """The studio's Latin font (pygame_gui's Noto Sans, so text matches the widgets).

    It measures and draws text of its own characters; `draw_text` and
    `text_size` take other faces where a text needs them (see `fonts`).
    """
    return fonts.face(0, size, bold)


def text_size(text: str, size: int = FONT_BODY, *, bold: bool = False) -> tuple[int, int]:
    """Width and height in pixels of `text` as `draw_text` draws it, in any script."""
    return fonts.text_size(text, size, bold)


TEXT_CACHE_SIZE = 1024
"""Rendered texts kept: every label on screen at once, not every value ever shown.

The HUD's step count and the live robustness values change every step; an
unbounded cache would keep one surface per step and grow with the recording.
Such values are drawn with ``draw_text(..., cache=False)``: a bounded cache
full of counts never shown again would still hold megabytes of surfaces.
"""


@lru_cache(maxsize=TEXT_CACHE_SIZE)
def text_surface(text: str, size: int, colour: Colour, bold: bool = False) -> pygame.Surface:
    """Rendered text, cached: labels that do not change cost one blit per frame."""
    return fonts.render(text, size, colour, bold)


def draw_text(
    surface: pygame.Surface,
    text: str,
    position: tuple[int, int],
    *,
    size: int = FONT_BODY,
    colour: Colour = TEXT,
    bold: bool = False,
    anchor: str = "topleft",
    cache: bool = True,
) -> pygame.Rect:
    """Blit one line of text anchored at `position`; returns the rect it covers.

    `cache=False` for a value that changes every step (a counter, a live
    reading): it is rendered each time instead of filling the text cache.
    """
    rendered = (
        text_surface(text, size, colour, bold) if cache else fonts.render(text, size, colour, bold)
    )
    rect = rendered.get_rect(**{anchor: position})
    surface.blit(rendered, rect)
    return rect


def draw_placeholder(surface: pygame.Surface, text: str, centre: tuple[int, int]) -> pygame.Rect:
    """The dim line centred on an empty panel that says what will appear there, or why not."""
    return draw_text(surface, text, centre, size=FONT_BODY, colour=TEXT_DIM, anchor="center")


def wrap_text(text: str, width: int, size: int = FONT_BODY) -> list[str]:
    """`text` broken into lines of at most `width` pixels (a word longer than that stays whole)."""
    lines: list[str] = []
    for paragraph in text.splitlines() or [""]:
        line = ""
        for word in paragraph.split(" "):
            candidate = f"{line} {word}".strip()
            if text_size(candidate, size)[0] <= width or not line:
                line = candidate
            else:
                lines.append(line)
                line = word
        lines.append(line)
    return lines


def draw_panel(
    surface: pygame.Surface, rect: pygame.Rect, *, title: str | None = None
) -> pygame.Rect:
    """A framed panel; returns the inner rect below its title."""
    pygame.draw.rect(surface, PANEL, rect, border_radius=6)
    pygame.draw.rect(surface, BORDER, rect, width=1, border_radius=6)
    inner = rect.inflate(-2 * PADDING, -2 * PADDING)
    if title:
        draw_text(surface, title, inner.topleft, size=FONT_HEADING, bold=True)
        inner = pygame.Rect(inner.x, inner.y + 32, inner.width, inner.height - 32)
    return inner


def draw_key_hints(surface: pygame.Surface, hints: list[tuple[str, str]]) -> None:
    """The bar of keyboard shortcuts along the bottom of the window."""
    width, height = surface.get_size()
    bar = pygame.Rect(0, height - 30, width, 30)
    pygame.draw.rect(surface, PANEL, bar)
    pygame.draw.line(surface, BORDER, bar.topleft, bar.topright)
    x = PADDING
    for key, action in hints:
        key_surface = text_surface(key, FONT_SMALL, BACKGROUND, True)
        box = key_surface.get_rect(topleft=(x, bar.y + 6)).inflate(10, 4)
        box.topleft = (x, bar.y + 5)
        pygame.draw.rect(surface, TEXT_DIM, box, border_radius=4)
        surface.blit(key_surface, key_surface.get_rect(center=box.center))
        label = draw_text(
            surface,
            action,
            (box.right + 6, bar.centery),
            size=FONT_SMALL,
            colour=TEXT,
            anchor="midleft",
        )
        x = label.right + 18
