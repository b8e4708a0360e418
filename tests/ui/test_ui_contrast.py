"""Every text colour of the theme is readable on every surface it is drawn on (WCAG AA, 4.5:1)."""

import json

import pytest

from peg_studio.ui import theme

MINIMUM = 4.5
"""WCAG 2 level AA for normal-size text (success criterion 1.4.3)."""

TEXT_COLOURS = {
    "TEXT": theme.TEXT,
    "TEXT_DIM": theme.TEXT_DIM,
    "ACCENT": theme.ACCENT,
    "GOOD": theme.GOOD,
    "BAD": theme.BAD,
    "WARN": theme.WARN,
}
SURFACES = {
    "BACKGROUND": theme.BACKGROUND,  # the window, plot axes, odd table rows
    "PANEL": theme.PANEL,  # panels, the header, the key-hint bar, even rows, plots
    "PANEL_RAISED": theme.PANEL_RAISED,  # table headers, graph nodes
    "SELECTION": theme.SELECTION,  # the selected table row
}
OTHER_PAIRS = {
    "key caps in the hint bar": (theme.BACKGROUND, theme.TEXT_DIM),
    "a chosen graph node": ((255, 255, 255), theme.PRIMARY),
    "world labels on free cells": (theme.WORLD_ROLES["text"], theme.WORLD_ROLES["free"]),
    "world labels on the goal": (theme.WORLD_ROLES["text"], theme.WORLD_ROLES["goal"]),
    "world labels on the start": (theme.WORLD_ROLES["text"], theme.WORLD_ROLES["start"]),
}
STATES = ("normal", "hovered", "disabled", "selected", "active")


def _hex(text):
    return tuple(int(text[i : i + 2], 16) for i in (1, 3, 5))


def _widget_pairs():
    """(where, text, background) for every widget state of the pygame_gui theme file."""
    data = json.loads(theme.THEME_FILE.read_text(encoding="utf-8"))
    defaults = data["defaults"]["colours"]
    pairs = []
    for block, options in data.items():
        colours = {**defaults, **options.get("colours", {})}
        states = [(state, f"{state}_text", f"{state}_bg") for state in STATES]
        states.append(("field", "normal_text", "dark_bg"))  # a text field's text sits on it
        for state, text, background in states:
            if len(colours[background]) == 9 and colours[background].endswith("00"):
                continue  # transparent: drawn on a panel, covered above
            pairs.append((f"{block} {state}", _hex(colours[text]), _hex(colours[background])))
    return pairs


def test_contrast_ratio_matches_the_wcag_reference_values():
    assert theme.contrast_ratio((0, 0, 0), (255, 255, 255)) == pytest.approx(21.0)
    assert theme.contrast_ratio((255, 255, 255), (255, 255, 255)) == pytest.approx(1.0)
    # WCAG's own example: #767676 is the lightest grey that passes on white
    white = (255, 255, 255)
    assert theme.contrast_ratio((0x76, 0x76, 0x76), white) == pytest.approx(4.54, abs=0.01)
    assert theme.contrast_ratio((0x77, 0x77, 0x77), white) < 4.5


@pytest.mark.parametrize("text", list(TEXT_COLOURS))
@pytest.mark.parametrize("surface", list(SURFACES))
def test_every_text_colour_is_readable_on_every_surface(text, surface):
    ratio = theme.contrast_ratio(TEXT_COLOURS[text], SURFACES[surface])
    assert ratio >= MINIMUM, f"{text} on {surface}: {ratio:.2f}:1"


@pytest.mark.parametrize("where", list(OTHER_PAIRS))
def test_labels_on_coloured_fills_are_readable(where):
    ratio = theme.contrast_ratio(*OTHER_PAIRS[where])
    assert ratio >= MINIMUM, f"{where}: {ratio:.2f}:1"


def test_every_widget_state_of_the_theme_file_is_readable():
    pairs = _widget_pairs()
    assert len(pairs) >= 20  # buttons, drop-downs, text fields: the file was read
    low = [
        f"{where}: {theme.contrast_ratio(text, background):.2f}:1"
        for where, text, background in pairs
        if theme.contrast_ratio(text, background) < MINIMUM
    ]
    assert not low, "; ".join(low)
