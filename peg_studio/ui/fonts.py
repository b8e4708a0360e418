"""Text in every script a person may type: each run of characters in a font that has them.

SDL_ttf draws a character its font lacks as an empty box, and no one font has
Latin, Chinese, Japanese, Korean and emoji. `render` splits a text into runs,
draws each with the first of `FACES` that has its characters, and sets the
runs on one baseline. Text the first face covers alone is drawn by it exactly
as before. pygame_gui's widgets (the operator field, the drop-downs) fall back
the same way once `install` has wrapped a manager's fonts.

The faces: Noto Sans, Noto Sans SC (Chinese, kana) and Noto Sans KR (Hangul),
which pygame_gui ships, and Noto Emoji, bundled in ``assets/ui/fonts`` (OFL).
"""

from __future__ import annotations

import io
import unicodedata
from functools import cache, lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import pygame
import pygame.freetype
from pygame_gui.core.interfaces.gui_font_interface import IGUIFontInterface

from peg_studio.paths import ASSETS_DIR

EMOJI_FONT = ASSETS_DIR / "ui" / "fonts" / "NotoEmoji-Regular.ttf"
FACES: tuple[tuple[str | Path, str | Path], ...] = (
    ("NotoSans-Regular.ttf", "NotoSans-Bold.ttf"),
    ("NotoSansSC-Regular.otf", "NotoSansSC-Bold.otf"),
    ("NotoSansKR-Regular.ttf", "NotoSansKR-Bold.ttf"),
    (EMOJI_FONT, EMOJI_FONT),
)
"""(regular, bold) font of each face, in the order they are tried: file names in
pygame_gui's data, or paths; the emoji face has one weight."""
EMOJI_FACE = len(FACES) - 1
THEME_FONT = "noto_sans_"
"""How the ids of the theme's fonts begin in pygame_gui (the font `theme.json` names)."""


@cache
def _face_bytes(index: int, bold: bool) -> bytes:
    """The font file of face `index`, read once (CJK faces are megabytes: only when needed)."""
    source = FACES[index][bold]
    if isinstance(source, Path):
        return source.read_bytes()
    return (resources.files("pygame_gui.data") / source).read_bytes()


@cache
def face(index: int, size: int, bold: bool = False) -> pygame.font.Font:
    """Face `index` at `size` points."""
    return pygame.font.Font(io.BytesIO(_face_bytes(index, bold)), size)


@cache
def _glyphs(index: int, bold: bool) -> pygame.freetype.Font:
    """The face read by FreeType, which says which characters it has (SDL_ttf does not)."""
    if not pygame.freetype.get_init():
        pygame.freetype.init()
    return pygame.freetype.Font(io.BytesIO(_face_bytes(index, bold)), 12)  # any size


@lru_cache(maxsize=4096)
def face_for(character: str, bold: bool = False) -> int:
    """The first face with a glyph for `character` (the first face when none has one)."""
    for index in range(len(FACES)):
        if _glyphs(index, bold).get_metrics(character)[0] is not None:
            return index
    return 0


def _joins(character: str, face_before: int) -> bool:
    """Marks, joiners, variation selectors and skin tones stay with the run before; so do
    spaces, except after emoji (the emoji face's space is as wide as an emoji)."""
    code = ord(character)
    category = unicodedata.category(character)
    if category == "Zs":
        return face_before != EMOJI_FACE
    return category in ("Mn", "Me", "Cf") or 0xFE00 <= code <= 0xFE0F or 0x1F3FB <= code <= 0x1F3FF


def runs(text: str, bold: bool = False) -> list[tuple[int, str]]:
    """`text` cut into (face index, characters) runs, each drawn by one face.

    >>> runs("Ada 李娜 😀 Zoë")
    [(0, 'Ada '), (1, '李娜 '), (3, '😀'), (0, ' Zoë')]
    """
    parts: list[tuple[int, list[str]]] = []
    for character in text:
        if parts and _joins(character, parts[-1][0]):
            parts[-1][1].append(character)
            continue
        index = face_for(character, bold)
        if parts and parts[-1][0] == index:
            parts[-1][1].append(character)
        else:
            parts.append((index, [character]))
    return [(index, "".join(characters)) for index, characters in parts]


def _plain(text: str, bold: bool) -> bool:
    """The first face draws all of `text` (the common case: no fallback needed)."""
    return all(index == 0 for index, _ in runs(text, bold))


def render(text: str, size: int, colour: Any, bold: bool = False) -> pygame.Surface:
    """`text` drawn antialiased on a transparent surface, every character in a face that has it."""
    parts = runs(text, bold)
    if len(parts) <= 1:
        return face(parts[0][0] if parts else 0, size, bold).render(text, True, colour)
    pieces = [(face(index, size, bold), part) for index, part in parts]
    drawn = [(font, font.render(part, True, colour)) for font, part in pieces]
    ascent = max(font.get_ascent() for font, _ in drawn)
    height = max(ascent - font.get_ascent() + surface.get_height() for font, surface in drawn)
    result = pygame.Surface((sum(s.get_width() for _, s in drawn), height), pygame.SRCALPHA)
    x = 0
    for font, surface in drawn:  # MAX copies the glyphs' alpha as it is (no double blending)
        result.blit(surface, (x, ascent - font.get_ascent()), special_flags=pygame.BLEND_RGBA_MAX)
        x += surface.get_width()
    return result


def text_size(text: str, size: int, bold: bool = False) -> tuple[int, int]:
    """Width and height in pixels of `text` as `render` draws it."""
    if _plain(text, bold):
        return face(0, size, bold).size(text)
    return render(text, size, (255, 255, 255), bold).get_size()


def _ascent(text: str, size: int, bold: bool) -> int:
    return max(face(index, size, bold).get_ascent() for index, _ in runs(text, bold) or [(0, "")])


class FallbackGUIFont(IGUIFontInterface):
    """A pygame_gui font that draws what its own face lacks with the other faces.

    Text the theme's face covers goes to the wrapped font unchanged.
    """

    def __init__(self, inner: IGUIFontInterface, size: int, bold: bool) -> None:
        self.inner = inner
        self.point_size = size
        self.bold = bold

    def size(self, text: str) -> tuple[int, int]:
        return self.inner.size(text) if _plain(text, self.bold) else self.get_rect(text).size

    def get_rect(self, text: str) -> pygame.Rect:
        if _plain(text, self.bold):
            return self.inner.get_rect(text)
        return pygame.Rect(
            (0, _ascent(text, self.point_size, self.bold)),
            text_size(text, self.point_size, self.bold),
        )

    def get_metrics(self, text: str):
        if _plain(text, self.bold):
            return self.inner.get_metrics(text)
        return [
            metric
            for index, part in runs(text, self.bold)
            for metric in face(index, self.point_size, self.bold).metrics(part)
        ]

    def render_premul(self, text: str, text_color: pygame.Color) -> pygame.Surface:
        if _plain(text, self.bold):
            return self.inner.render_premul(text, text_color)
        surface = render(text, self.point_size, text_color, self.bold).convert_alpha()
        return surface.premul_alpha() if surface.get_width() and surface.get_height() else surface

    def render_premul_to(
        self,
        text: str,
        text_colour: pygame.Color,
        surf_size: tuple[int, int],
        surf_position: tuple[int, int],
    ) -> pygame.Surface:
        if _plain(text, self.bold):
            return self.inner.render_premul_to(text, text_colour, surf_size, surf_position)
        result = pygame.Surface(surf_size, pygame.SRCALPHA, 32)
        drawn = self.render_premul(text, text_colour)
        baseline = surf_position[1] - _ascent(text, self.point_size, self.bold)
        result.blit(drawn, (surf_position[0], baseline), special_flags=pygame.BLEND_PREMULTIPLIED)
        return result

    def get_point_size(self) -> int:
        return self.inner.get_point_size()

    def get_padding_height(self) -> int:
        return self.inner.get_padding_height()

    @property
    def underline(self) -> bool:
        return self.inner.underline

    @underline.setter
    def underline(self, value: bool) -> None:
        self.inner.underline = value

    @property
    def underline_adjustment(self) -> float:
        return self.inner.underline_adjustment

    @underline_adjustment.setter
    def underline_adjustment(self, value: float) -> None:
        self.inner.underline_adjustment = value

    def get_direction(self) -> int:
        return self.inner.get_direction()


def install(manager: Any) -> None:
    """Make the theme's fonts of a pygame_gui manager fall back (before widgets are made)."""
    for resource in manager.get_theme().get_font_dictionary().loaded_fonts.values():
        font = resource.loaded_font
        if (
            resource.font_id.startswith(THEME_FONT)
            and font is not None
            and not isinstance(font, FallbackGUIFont)
            and not resource.style.get("italic")
        ):
            bold = bool(resource.style["bold"])
            resource.loaded_font = FallbackGUIFont(font, resource.size, bold)
