"""Long names keep the part that tells them apart and are shown whole under the pointer."""

import numpy as np
import pygame

from peg_studio.ui import theme
from peg_studio.ui.app import MIN_WINDOW
from peg_studio.ui.widgets import fit_text


def test_a_middle_ellipsis_keeps_both_ends_and_fits():
    pygame.font.init()
    name = "grid-5x5-participant_0042-20261216T230512Z-17"
    fitted = fit_text(name, 150, theme.FONT_SMALL, middle=True)
    head, tail = fitted.split("…")
    assert name.startswith(head) and name.endswith(tail) and len(head) >= 3 and len(tail) >= 3
    assert theme.font(theme.FONT_SMALL).size(fitted)[0] <= 150
    other = fit_text(name.replace("-17", "-18"), 150, theme.FONT_SMALL, middle=True)
    assert other != fitted  # the take's number still shows
    assert fit_text("short", 150, theme.FONT_SMALL, middle=True) == "short"


def test_names_that_differ_in_two_places_keep_both_in_sight():
    """One cut in the middle shows the same start and end of 'good-…-1' and 'bad-…-1'."""
    from peg_studio.ui.widgets import telling_positions

    pygame.font.init()
    stem = "example: grid-5x5-synthetic_{}-20261212T072824Z-{}"
    names = [stem.format(*pair) for pair in (("good", 1), ("good", 2), ("noisy", 1), ("bad", 1))]
    telling = telling_positions(names)
    for width in (120, 150, 200):
        shown = [
            fit_text(n, width, theme.FONT_SMALL, middle=True, telling=telling[n]) for n in names
        ]
        assert len(set(shown)) == len(shown), shown
        assert all(theme.font(theme.FONT_SMALL).size(text)[0] <= width for text in shown)
        assert all(
            word in text for word, text in zip(("good", "good", "noisy", "bad"), shown, strict=True)
        )


def _name_cells(home):
    table = home.table
    column = next(c for c in table.columns if c.key == "name")
    width = table.header_rects()["name"].width
    shown = [table.shown_text(i, column, width) for i in range(len(table.rows))]
    return table, column, shown


def test_home_rows_with_long_names_look_different_and_show_whole_on_hover(studio):
    driver = studio("grid-5x5", size=MIN_WINDOW)
    driver.settle()
    home = driver.scene
    table, column, shown = _name_cells(home)
    names = [column.fmt(row["name"]) for row in table.rows]
    assert len(set(names)) == len(names) >= 3
    assert any("…" in text for text in shown)  # the column is too narrow for them
    assert len(set(shown)) == len(shown)  # and still no two rows look alike

    cut = next(i for i, text in enumerate(shown) if "…" in text)
    cell = home.table.header_rects()["name"].copy()
    cell.y = table.row_rect(cut).y
    beside = pygame.Rect(cell.right + 2, cell.y + 2, 60, cell.height - 4)
    driver.app.draw(0.0)
    before = pygame.surfarray.array3d(driver.app.window.subsurface(beside)).copy()
    driver.play([{"mouse": list(cell.center)}], tail_frames=2)
    index, expanded, _ = table.expanded_cell()
    assert (index, expanded.key) == (cut, "name")
    driver.app.draw(0.0)
    after = pygame.surfarray.array3d(driver.app.window.subsurface(beside))
    assert np.abs(after.astype(int) - before).sum() > 0  # the whole name reaches past its cell

    driver.play([{"mouse": [2, 2]}, {"key": "down"}], tail_frames=2)  # the keyboard selects
    assert table.pointer is None and table.selected == 0
    if "…" in shown[0]:
        index, expanded, _ = table.expanded_cell()
        assert (index, expanded.key) == (0, "name")
