"""Widgets the studio shares: a scene with pygame_gui widgets, a sortable table, bars.

`GuiScene` owns one pygame_gui manager, names its widgets (so scripts can
click "home.record"), rebuilds its layout on resize, keeps shortcuts out of
focused text fields and draws the bar of keyboard shortcuts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import pygame
import pygame_gui

from peg_studio.ui import fonts, theme
from peg_studio.ui.scenes import Scene, Transition


class GuiScene(Scene):
    """A scene whose widgets live in its own pygame_gui manager.

    Subclasses implement `build(size)` (create widgets with `self.add`),
    `on_widget(name, event)` for pygame_gui events, `on_key(key)` for
    shortcuts, and `draw_content(surface, alpha)`.
    """

    hints: Sequence[tuple[str, str]] = ()

    def enter(self, context: Any) -> None:
        super().enter(context)
        self.manager = pygame_gui.UIManager(context.window_size, str(theme.THEME_FILE))
        fonts.install(self.manager)  # before any widget takes a font
        self.named: dict[str, Any] = {}
        self.extra_targets: dict[str, pygame.Rect] = {}
        self.build(context.window_size)

    def build(self, size: tuple[int, int]) -> None:
        """Create the widgets for a window of `size` pixels."""

    def add(self, name: str, element: Any) -> Any:
        """Register a widget under `name` (scripts click it by this name)."""
        self.named[name] = element
        return element

    def resize(self, size: tuple[int, int]) -> None:
        self.manager.set_window_resolution(size)
        self.manager.clear_and_reset()
        self.named.clear()
        self.build(size)

    def widgets(self) -> dict[str, pygame.Rect]:
        rects = {
            name: element.get_abs_rect()
            for name, element in self.named.items()
            if element.visible and element.is_enabled
        }
        for name, element in self.named.items():
            rects.update(_dropdown_options(name, element))
        rects.update(self.extra_targets)
        return rects

    def name_of(self, element: Any) -> str | None:
        for name, candidate in self.named.items():
            if candidate is element:
                return name
        return None

    def typing(self) -> bool:
        """True while a text field has the keyboard focus (shortcuts are off then)."""
        return any(
            isinstance(element, pygame_gui.elements.UITextEntryLine) and element.is_focused
            for element in self.named.values()
        )

    def open_drop_down(self) -> Any:
        """The drop-down whose list is open, or None."""
        for element in self.named.values():
            if isinstance(
                element, pygame_gui.elements.UIDropDownMenu
            ) and element.current_state is element.menu_states.get("expanded"):
                return element
        return None

    def escape_widget(self) -> bool:
        """Esc closes an open drop-down, or leaves a text field, before it means anything else.

        True when it did (the key is used up).
        """
        drop_down = self.open_drop_down()
        if drop_down is None and not self.typing():
            return False
        if drop_down is not None:
            drop_down.unfocus()  # its list closes on the next update
        self.manager.set_focus_set(None)
        return True

    def handle_event(self, event: Any) -> Transition | None:
        if event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE and self.escape_widget():
            return None
        self.manager.process_events(event)
        if event.type in (
            pygame_gui.UI_BUTTON_PRESSED,
            pygame_gui.UI_DROP_DOWN_MENU_CHANGED,
            pygame_gui.UI_TEXT_ENTRY_CHANGED,
            pygame_gui.UI_TEXT_ENTRY_FINISHED,
            pygame_gui.UI_HORIZONTAL_SLIDER_MOVED,
            pygame_gui.UI_SELECTION_LIST_NEW_SELECTION,
        ):
            name = self.name_of(event.ui_element)
            if name is not None:
                return self.on_widget(name, event)
            return None
        if event.type == pygame.KEYDOWN and not self.typing():
            return self.on_key(event.key, event)
        return self.on_event(event)

    def cancel_jobs(self, *attributes: str) -> None:
        """Cancel the jobs held in `attributes` (the screen is left: nobody waits for them)."""
        for attribute in attributes:
            job = getattr(self, attribute)
            if job is not None and job.running:
                job.cancel()

    def ended_jobs(self, *attributes: str) -> Iterator[tuple[str, Any]]:
        """The jobs held in `attributes` that ended since the last frame (attributes cleared)."""
        for attribute in attributes:
            job = getattr(self, attribute)
            if job is not None and not job.running:
                setattr(self, attribute, None)
                yield attribute, job

    def on_widget(self, name: str, event: Any) -> Transition | None:
        return None

    def on_key(self, key: int, event: Any) -> Transition | None:
        return None

    def on_event(self, event: Any) -> Transition | None:
        return None

    def frame_update(self, elapsed: float) -> Transition | None:
        self.manager.update(elapsed)
        return None

    def draw(self, surface: pygame.Surface, alpha: float) -> None:
        self.draw_content(surface, alpha)
        self.manager.draw_ui(surface)
        if self.hints:
            theme.draw_key_hints(surface, list(self.hints))

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        """Everything below the widgets."""


def _dropdown_options(name: str, element: Any) -> dict[str, pygame.Rect]:
    """`<name>.option.<text>` for each option of an open drop-down: scripts pick by text."""
    if not isinstance(element, pygame_gui.elements.UIDropDownMenu):
        return {}
    expanded = element.menu_states.get("expanded")
    if element.current_state is not expanded or expanded.options_selection_list is None:
        return {}
    return {
        f"{name}.option.{item['text']}": item["button_element"].get_abs_rect()
        for item in expanded.options_selection_list.item_list
        if item.get("button_element") is not None
    }


def button(
    manager: Any,
    rect: pygame.Rect,
    text: str,
    *,
    primary: bool = False,
    danger: bool = False,
    tooltip: str | None = None,
) -> pygame_gui.elements.UIButton:
    """A themed button."""
    object_id = "#primary_button" if primary else ("#danger_button" if danger else None)
    return pygame_gui.elements.UIButton(
        rect, text, manager, object_id=object_id, tool_tip_text=tooltip
    )


def draw_header(surface: pygame.Surface, title: str, subtitle: str = "") -> pygame.Rect:
    """The title bar every scene has; returns the area below it."""
    width, height = surface.get_size()
    bar = pygame.Rect(0, 0, width, theme.HEADER_HEIGHT)
    pygame.draw.rect(surface, theme.PANEL, bar)
    pygame.draw.line(surface, theme.BORDER, bar.bottomleft, bar.bottomright)
    title_rect = theme.draw_text(
        surface,
        title,
        (theme.PADDING, bar.centery),
        size=theme.FONT_TITLE - 4,
        bold=True,
        anchor="midleft",
    )
    if subtitle:
        room = width - title_rect.right - 16 - theme.PADDING
        theme.draw_text(
            surface,
            fit_text(subtitle, room, theme.FONT_BODY, False),
            (title_rect.right + 16, bar.centery + 2),
            size=theme.FONT_BODY,
            colour=theme.TEXT_DIM,
            anchor="midleft",
        )
    return pygame.Rect(0, bar.bottom, width, height - bar.bottom - 30)


def draw_bar(
    surface: pygame.Surface, rect: pygame.Rect, fraction: float, colour=theme.ACCENT
) -> None:
    """A horizontal fill bar (pedals, progress)."""
    pygame.draw.rect(surface, theme.BACKGROUND, rect, border_radius=3)
    filled = rect.copy()
    filled.width = round(rect.width * min(max(fraction, 0.0), 1.0))
    if filled.width:
        pygame.draw.rect(surface, colour, filled, border_radius=3)
    pygame.draw.rect(surface, theme.BORDER, rect, width=1, border_radius=3)


def draw_job_progress(surface: pygame.Surface, centre: tuple[int, int], job: Any) -> None:
    """A running job's progress bar and message, and how to cancel it (leaving the screen)."""
    bar = pygame.Rect(0, 0, 320, 12)
    bar.center = centre
    draw_bar(surface, bar, job.fraction)
    theme.draw_text(
        surface,
        job.message,
        (bar.centerx, bar.y - 8),
        size=theme.FONT_SMALL,
        colour=theme.TEXT_DIM,
        anchor="midbottom",
    )
    theme.draw_text(
        surface,
        "Esc cancels",
        (bar.centerx, bar.bottom + 8),
        size=theme.FONT_SMALL,
        colour=theme.TEXT_DIM,
        anchor="midtop",
    )


def draw_centred_bar(
    surface: pygame.Surface, rect: pygame.Rect, value: float, colour=theme.ACCENT
) -> None:
    """A bar filled from the centre to the left (value < 0) or right (value > 0): steering."""
    pygame.draw.rect(surface, theme.BACKGROUND, rect, border_radius=3)
    value = min(max(value, -1.0), 1.0)
    half = rect.width / 2
    left = rect.centerx + min(value, 0.0) * half
    fill = pygame.Rect(round(left), rect.y, max(round(abs(value) * half), 1), rect.height)
    pygame.draw.rect(surface, colour, fill)
    pygame.draw.line(
        surface, theme.TEXT_DIM, (rect.centerx, rect.top), (rect.centerx, rect.bottom - 1)
    )
    pygame.draw.rect(surface, theme.BORDER, rect, width=1, border_radius=3)


@dataclass
class Column:
    """A table column: `key` into each row, `title`, relative `width`, and how to show a value."""

    key: str
    title: str
    width: float = 1.0
    fmt: Callable[[Any], str] = str
    colour: Callable[[Any], tuple[int, int, int]] | None = None


def format_number(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        if math.isinf(value):
            return "+inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "–"
        return f"{value:+.3f}"
    return str(value)


@dataclass
class Table:
    """A sortable, scrollable, selectable table drawn with pygame (pygame_gui has none).

    Click a header to sort by it (again to reverse); click a row to select it;
    the wheel scrolls; `move_selection` follows arrow keys. A value too long for
    its column loses its middle, not its end (names differ at the end: a take's
    time and number), and is shown whole under the pointer or when selected.
    """

    columns: list[Column]
    rows: list[dict[str, Any]] = field(default_factory=list)
    rect: pygame.Rect = field(default_factory=lambda: pygame.Rect(0, 0, 100, 100))
    sort_key: str | None = None
    descending: bool = False
    selected: int | None = None
    scroll: int = 0
    pointer: tuple[int, int] | None = None
    """Where the mouse is, while it is over the table."""
    telling: dict[str, dict[str, tuple[int, ...]]] = field(default_factory=dict, repr=False)
    """Per column, per shown value: where it differs from the others (kept when it is cut)."""

    def set_rows(self, rows: list[dict[str, Any]]) -> None:
        keep = self.selected_row
        self.rows = list(rows)
        self.telling = {
            column.key: telling_positions([column.fmt(row.get(column.key)) for row in self.rows])
            for column in self.columns
        }
        self._sort()
        self.selected = next((i for i, row in enumerate(self.rows) if row is keep), None)

    @property
    def selected_row(self) -> dict[str, Any] | None:
        if self.selected is None or not 0 <= self.selected < len(self.rows):
            return None
        return self.rows[self.selected]

    def sort_by(self, key: str) -> None:
        """Sort by `key`; choosing the current key again reverses the order."""
        keep = self.selected_row
        self.descending = not self.descending if key == self.sort_key else False
        self.sort_key = key
        self._sort()
        self.selected = next((i for i, row in enumerate(self.rows) if row is keep), None)

    def _sort(self) -> None:
        if self.sort_key is None:
            return
        key = self.sort_key

        def order(row: dict[str, Any]) -> tuple:
            value = row.get(key)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                return (1, 0)
            return (0, value)

        present = [row for row in self.rows if order(row)[0] == 0]
        missing = [row for row in self.rows if order(row)[0] == 1]
        present.sort(key=lambda row: row[key], reverse=self.descending)
        self.rows = present + missing

    def _widths(self) -> list[int]:
        total = sum(column.width for column in self.columns)
        widths = [int(self.rect.width * column.width / total) for column in self.columns]
        widths[-1] += self.rect.width - sum(widths)
        return widths

    @property
    def visible_rows(self) -> int:
        return max((self.rect.height - theme.ROW_HEIGHT) // theme.ROW_HEIGHT, 1)

    def header_rects(self) -> dict[str, pygame.Rect]:
        x = self.rect.x
        rects = {}
        for column, width in zip(self.columns, self._widths(), strict=True):
            rects[column.key] = pygame.Rect(x, self.rect.y, width, theme.ROW_HEIGHT)
            x += width
        return rects

    def row_rect(self, index: int) -> pygame.Rect | None:
        """Pixel rect of row `index`, or None when scrolled out of view."""
        slot = index - self.scroll
        if not 0 <= slot < self.visible_rows:
            return None
        top = self.rect.y + theme.ROW_HEIGHT * (slot + 1)
        return pygame.Rect(self.rect.x, top, self.rect.width, theme.ROW_HEIGHT)

    def targets(self, prefix: str) -> dict[str, pygame.Rect]:
        """Named click targets: `<prefix>.sort.<key>` and `<prefix>.row.<index>`."""
        named = {f"{prefix}.sort.{key}": rect for key, rect in self.header_rects().items()}
        for index in range(self.scroll, min(len(self.rows), self.scroll + self.visible_rows)):
            rect = self.row_rect(index)
            if rect is not None:
                named[f"{prefix}.row.{index}"] = rect
        return named

    def handle_event(self, event: Any) -> bool:
        """Sorting, selection and scrolling; True when the selection changed."""
        if event.type == pygame.MOUSEMOTION:
            self.pointer = event.pos if self.rect.collidepoint(event.pos) else None
        if event.type == pygame.MOUSEWHEEL and self.rect.collidepoint(pygame.mouse.get_pos()):
            self.scroll_by(-event.y)
        if event.type != pygame.MOUSEBUTTONDOWN or event.button != 1:
            return False
        if not self.rect.collidepoint(event.pos):
            return False
        for key, rect in self.header_rects().items():
            if rect.collidepoint(event.pos):
                self.sort_by(key)
                return False
        for index in range(self.scroll, min(len(self.rows), self.scroll + self.visible_rows)):
            rect = self.row_rect(index)
            if rect is not None and rect.collidepoint(event.pos):
                changed = self.selected != index
                self.selected = index
                return changed
        return False

    def scroll_by(self, rows: int) -> None:
        self.scroll = min(max(self.scroll + rows, 0), max(len(self.rows) - self.visible_rows, 0))

    def move_selection(self, delta: int) -> bool:
        if not self.rows:
            return False
        before = self.selected
        self.selected = min(
            max((self.selected if self.selected is not None else -1) + delta, 0), len(self.rows) - 1
        )
        if self.selected < self.scroll:
            self.scroll = self.selected
        elif self.selected >= self.scroll + self.visible_rows:
            self.scroll = self.selected - self.visible_rows + 1
        return before != self.selected

    def shown_text(self, index: int, column: Column, width: int) -> str:
        """Row `index`'s value in `column` as it fits a column `width` pixels wide."""
        text = column.fmt(self.rows[index].get(column.key))
        telling = self.telling.get(column.key, {}).get(text, ())
        return fit_text(text, width - 10, theme.FONT_SMALL, middle=True, telling=telling)

    def _colour(self, index: int, column: Column) -> theme.Colour:
        value = self.rows[index].get(column.key)
        return (
            column.colour(value) if column.colour is not None and value is not None else theme.TEXT
        )

    def _cells(self, index: int) -> Iterator[tuple[Column, pygame.Rect]]:
        row = self.row_rect(index)
        if row is None:
            return
        x = row.x
        for column, width in zip(self.columns, self._widths(), strict=True):
            yield column, pygame.Rect(x, row.y, width, row.height)
            x += width

    def _cut(self, index: int, column: Column, rect: pygame.Rect) -> bool:
        return self.shown_text(index, column, rect.width) != column.fmt(
            self.rows[index].get(column.key)
        )

    def expanded_cell(self) -> tuple[int, Column, pygame.Rect] | None:
        """The cut cell shown whole: the one under the pointer, else the selected row's first."""
        visible = range(self.scroll, min(len(self.rows), self.scroll + self.visible_rows))
        if self.pointer is not None:
            for index in visible:
                for column, rect in self._cells(index):
                    if rect.collidepoint(self.pointer):
                        return (index, column, rect) if self._cut(index, column, rect) else None
        if self.selected is not None and self.selected in visible:
            for column, rect in self._cells(self.selected):
                if self._cut(self.selected, column, rect):
                    return self.selected, column, rect
        return None

    def _draw_whole(
        self, surface: pygame.Surface, index: int, column: Column, cell: pygame.Rect
    ) -> None:
        """The whole value over its cell, widened to the right (left near the window's edge)."""
        text = column.fmt(self.rows[index].get(column.key))
        width = theme.text_size(text, theme.FONT_SMALL)[0] + 12
        box = pygame.Rect(cell.x, cell.y, max(width, cell.width), cell.height)
        box.right = min(box.right, surface.get_width() - 2)
        box.x = max(box.x, 2)
        pygame.draw.rect(surface, theme.PANEL_RAISED, box)
        pygame.draw.rect(surface, theme.ACCENT, box, width=1)
        theme.draw_text(
            surface,
            fit_text(text, box.width - 12, theme.FONT_SMALL, middle=True),
            (box.x + 6, box.centery),
            size=theme.FONT_SMALL,
            colour=self._colour(index, column),
            anchor="midleft",
        )

    def draw(self, surface: pygame.Surface) -> None:
        pygame.draw.rect(surface, theme.PANEL, self.rect)
        widths = self._widths()
        header = pygame.Rect(self.rect.x, self.rect.y, self.rect.width, theme.ROW_HEIGHT)
        pygame.draw.rect(surface, theme.PANEL_RAISED, header)
        x = self.rect.x
        for column, width in zip(self.columns, widths, strict=True):
            label = theme.draw_text(
                surface,
                fit_text(column.title, width - 24, theme.FONT_SMALL, True),
                (x + 6, header.centery),
                size=theme.FONT_SMALL,
                bold=True,
                anchor="midleft",
            )
            if column.key == self.sort_key:
                _draw_sort_arrow(surface, (label.right + 8, header.centery), self.descending)
            x += width
        for index in range(self.scroll, min(len(self.rows), self.scroll + self.visible_rows)):
            rect = self.row_rect(index)
            if rect is None:
                continue
            if index == self.selected:
                pygame.draw.rect(surface, theme.SELECTION, rect)
            elif index % 2:
                pygame.draw.rect(surface, theme.BACKGROUND, rect)
            x = rect.x
            for column, width in zip(self.columns, widths, strict=True):
                theme.draw_text(
                    surface,
                    self.shown_text(index, column, width),
                    (x + 6, rect.centery),
                    size=theme.FONT_SMALL,
                    colour=self._colour(index, column),
                    anchor="midleft",
                )
                x += width
        expanded = self.expanded_cell()
        if expanded is not None:
            self._draw_whole(surface, *expanded)
        if not self.rows:
            theme.draw_placeholder(
                surface, "nothing here yet", (self.rect.centerx, self.rect.y + 2 * theme.ROW_HEIGHT)
            )
        pygame.draw.rect(surface, theme.BORDER, self.rect, width=1)


def _draw_sort_arrow(surface: pygame.Surface, centre: tuple[int, int], descending: bool) -> None:
    x, y = centre
    points = (
        [(x - 4, y - 2), (x + 4, y - 2), (x, y + 3)]
        if descending
        else [(x - 4, y + 2), (x + 4, y + 2), (x, y - 3)]
    )
    pygame.draw.polygon(surface, theme.ACCENT, points)


def telling_positions(texts: Sequence[str]) -> dict[str, tuple[int, ...]]:
    """For each text, the characters that tell it apart from the others.

    Where it first differs from its neighbours in sorted order, and from all
    of them (their common prefix): session names share long prefixes and
    differ in an operator and a number. Sorting makes this O(n log n).

    >>> telling_positions(["run-a-1", "run-a-2", "run-b-1"])["run-a-2"]
    (4, 6)
    """
    ordered = sorted(set(texts))
    if not ordered:
        return {}
    common = _common_prefix(ordered[0], ordered[-1])
    telling = {}
    for index, text in enumerate(ordered):
        positions = {common}
        for other in ordered[max(index - 1, 0) : index + 2]:
            if other != text:
                positions.add(_common_prefix(text, other))
        telling[text] = tuple(sorted(p for p in positions if p < len(text)))
    return telling


def _common_prefix(first: str, second: str) -> int:
    """How many characters two texts share at their start."""
    for index, (a, b) in enumerate(zip(first, second, strict=False)):
        if a != b:
            return index
    return min(len(first), len(second))


@lru_cache(maxsize=theme.TEXT_CACHE_SIZE)
def fit_text(
    text: str,
    width: int,
    size: int,
    bold: bool = False,
    *,
    middle: bool = False,
    telling: tuple[int, ...] = (),
) -> str:
    """`text`, shortened with an ellipsis to fit `width` pixels.

    The ellipsis replaces the end, or with `middle` a part in between, chosen
    so that the `telling` characters (see `telling_positions`) stay in sight:
    names that differ only in an operator and a number still look different.
    """
    if theme.text_size(text, size, bold=bold)[0] <= width:
        return text
    low, high = 0, len(text) - 1  # characters kept: the most that fit, by bisection
    while low < high:
        keep = (low + high + 1) // 2
        if theme.text_size(_shortened(text, keep, middle, telling), size, bold=bold)[0] <= width:
            low = keep
        else:
            high = keep - 1
    return _shortened(text, low, middle, telling)


SEPARATORS = frozenset("-_ .:/")
"""Where a word of a name ends: a telling character is shown with the whole word around it."""


def _shortened(text: str, keep: int, middle: bool, telling: tuple[int, ...]) -> str:
    """`text` with `keep` of its characters and an ellipsis for each run of the rest.

    With `middle`, the words holding the `telling` characters are kept first, then the
    budget left goes to both ends, so that "…good…Z-1" and "…bad…Z-1" still differ where
    one cut in the middle would show the same start and end of both.
    """
    if not middle:
        return text[:keep] + "…"
    words = [_word_around(text, position) for position in telling]
    shown = [False] * len(text)
    for start, end in words:
        shown[start:end] = [True] * (end - start)
    if sum(shown) > keep:  # too narrow for the words: one cut, keeping the most telling ones
        return _one_cut(text, keep, telling)
    spare = keep - sum(shown)
    head = spare // 2
    for index in range(len(text)):  # the start, then the end, up to the spare characters
        if spare and index < head and not shown[index]:
            shown[index], spare = True, spare - 1
    for index in range(len(text) - 1, -1, -1):
        if spare and not shown[index]:
            shown[index], spare = True, spare - 1
    parts, hidden = [], False
    for character, visible in zip(text, shown, strict=True):
        if visible:
            parts.append(character)
        elif not hidden:
            parts.append("…")
        hidden = not visible
    return "".join(parts)


def _word_around(text: str, position: int) -> tuple[int, int]:
    """The [start, end) of the word (between separators) that holds `position`."""
    start = position
    while start > 0 and text[start - 1] not in SEPARATORS:
        start -= 1
    end = position + 1
    while end < len(text) and text[end] not in SEPARATORS:
        end += 1
    return start, end


def _one_cut(text: str, keep: int, telling: tuple[int, ...]) -> str:
    """`text` cut once: the split showing the most telling characters, the most even of those."""

    def shown(head: int) -> int:
        tail_start = len(text) - (keep - head)
        return sum(1 for position in telling if position < head or position >= tail_start)

    head = max(range(keep + 1), key=lambda head: (shown(head), -abs(head - keep // 2)))
    return text[:head] + "…" + text[len(text) - (keep - head) :]


def image_surface(data: bytes, size: tuple[int, int]) -> pygame.Surface:
    """An RGBA buffer (a matplotlib Agg canvas, a rendered graph) as a pygame Surface."""
    return (
        pygame.image.frombuffer(data, size, "RGBA").convert_alpha()
        if pygame.display.get_surface()
        else pygame.image.frombuffer(data, size, "RGBA")
    )
