"""Names in any script are drawn as glyphs, not empty boxes, measured on the pixels drawn.

A face without a character draws the same empty box for all of them, so two
different texts of missing characters come out pixel for pixel alike: every
test here checks that different characters look different and have ink.
"""

import numpy as np
import pygame
import pytest

from peg_studio.ui import fonts, theme

NAMES = {"Chinese": "李娜", "Japanese": "さくら", "Korean": "김민준", "emoji": "😀🚗"}
SWAPPED = {"Chinese": "娜李", "Japanese": "らくさ", "Korean": "준민김", "emoji": "🚗😀"}


@pytest.fixture
def display():
    pygame.display.init()
    pygame.font.init()
    yield pygame.display.set_mode((320, 120))
    pygame.display.quit()


def _ink(surface):
    """The alpha of every pixel of a rendered text (0 where nothing is drawn)."""
    return pygame.surfarray.array_alpha(surface).astype(int)


@pytest.mark.parametrize("script", list(NAMES))
def test_each_character_is_a_glyph_of_its_own(display, script):
    name = NAMES[script]
    glyphs = [_ink(theme.text_surface(glyph, theme.FONT_BODY, theme.TEXT)) for glyph in name]
    assert all((glyph > 128).sum() >= 10 for glyph in glyphs)  # ink, not a hairline
    first, second = glyphs[0], glyphs[1]
    width = min(first.shape[0], second.shape[0])
    assert np.abs(first[:width] - second[:width]).sum() > 0  # two characters, two shapes
    boxes = _ink(theme.font(theme.FONT_BODY).render(name, True, theme.TEXT))  # the Latin face alone
    drawn = _ink(theme.text_surface(name, theme.FONT_BODY, theme.TEXT))
    assert drawn.shape != boxes.shape or np.abs(drawn - boxes).sum() > 0


def test_mixed_scripts_share_one_baseline_and_latin_text_is_drawn_as_before(display):
    latin = theme.font(theme.FONT_BODY).render("Zoe", True, theme.TEXT)
    assert np.array_equal(_ink(fonts.render("Zoe", theme.FONT_BODY, theme.TEXT)), _ink(latin))
    mixed = fonts.render("Zoe 李娜 😀", theme.FONT_BODY, theme.TEXT)
    assert mixed.get_width() > latin.get_width()
    assert theme.text_size("Zoe 李娜 😀", theme.FONT_BODY) == mixed.get_size()
    # the Latin run sits lower by the taller face's extra ascent: on the shared baseline
    drop = max(fonts.face(i, theme.FONT_BODY).get_ascent() for i in (0, 1, fonts.EMOJI_FACE))
    drop -= fonts.face(0, theme.FONT_BODY).get_ascent()
    width, height = latin.get_width() - 2, latin.get_height()
    assert np.array_equal(_ink(mixed)[:width, drop : drop + height], _ink(latin)[:width])


def _field_pixels(driver, home):
    driver.app.draw(0.0)
    field = home.named["home.operator"].get_abs_rect().inflate(-8, -8)
    return pygame.surfarray.array3d(driver.app.window.subsurface(field)).astype(int)


@pytest.mark.parametrize("script", list(NAMES))
def test_a_name_typed_in_the_operator_field_shows_its_glyphs(studio, script):
    driver = studio("grid-5x5", operator="")
    home = driver.scene
    empty = _field_pixels(driver, home)
    shown = {}
    for text in (NAMES[script], SWAPPED[script]):
        driver.play([{"click": "home.operator"}, {"text": text}, {"key": "return"}], tail_frames=3)
        assert driver.app.context.operator == text
        shown[text] = _field_pixels(driver, home)
        assert np.abs(shown[text] - empty).sum() > 0  # something is drawn
        driver.play([{"click": "home.operator"}] + [{"key": "backspace"}] * 8, tail_frames=3)
    assert np.abs(shown[NAMES[script]] - shown[SWAPPED[script]]).sum() > 0  # not two rows of boxes


def test_the_widgets_fonts_fall_back(studio):
    driver = studio("grid-5x5")
    font = driver.scene.named["home.operator"].font
    assert isinstance(font, fonts.FallbackGUIFont)
    assert font.size("李娜")[0] > 0 and font.get_rect("Ada 😀").width > font.get_rect("Ada").width
