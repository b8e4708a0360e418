"""Text rendering: the caches stay bounded however long a recording runs; long names are cut."""

import pygame
import pytest

from peg_studio.ui import theme
from peg_studio.ui.widgets import fit_text


@pytest.fixture
def display():
    pygame.display.init()
    pygame.font.init()
    yield pygame.display.set_mode((200, 100))
    pygame.display.quit()


def test_changing_values_do_not_grow_the_text_cache(display):
    """The HUD draws a new step count every step: one cached surface per step would leak."""
    theme.text_surface.cache_clear()
    label = theme.text_surface("Specifications", theme.FONT_BODY, theme.TEXT)
    for step in range(2 * theme.TEXT_CACHE_SIZE):
        theme.draw_text(display, f"{step} steps", (0, 0))
        theme.text_surface("Specifications", theme.FONT_BODY, theme.TEXT)  # drawn every frame
    info = theme.text_surface.cache_info()
    assert info.currsize <= theme.TEXT_CACHE_SIZE
    assert theme.text_surface("Specifications", theme.FONT_BODY, theme.TEXT) is label


def test_fit_text_cuts_long_names_to_the_room_there_is():
    pygame.font.init()
    name = "wheel:Logitech G29 Driving Force Racing Wheel (030000006d0400004fc2000011010000)"
    fitted = fit_text(name, 200, theme.FONT_SMALL)
    assert fitted.endswith("…") and name.startswith(fitted[:-1])
    assert theme.font(theme.FONT_SMALL).size(fitted)[0] <= 200
    assert fit_text("keyboard: input ok", 400, theme.FONT_SMALL) == "keyboard: input ok"
    fit_text.cache_clear()
    for step in range(2 * theme.TEXT_CACHE_SIZE):
        fit_text(f"CAN: no frame for {step} ms", 300, theme.FONT_SMALL)
    assert fit_text.cache_info().currsize <= theme.TEXT_CACHE_SIZE
