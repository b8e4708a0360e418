"""Home: pick the task, the operator and the input device; see the task's sessions; go anywhere."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pygame
import pygame_gui

from peg_studio.paths import DEVICES_DIR
from peg_studio.ui import theme
from peg_studio.ui.catalog import CATALOG_JOB, Catalog, score_title, start_loading
from peg_studio.ui.dialogs import CANCEL, Choice, FailureDialog, QuestionDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.scenes import Push, Quit, Transition
from peg_studio.ui.widgets import (
    Column,
    GuiScene,
    Table,
    button,
    draw_bar,
    draw_header,
    fit_text,
    format_number,
)
from peg_studio.worlds import world_of

if TYPE_CHECKING:
    from peg_studio.tasks import Task

LEFT_WIDTH = 380
PROGRESS_WIDTH = 260
FIELD_LABEL_WIDTH = 100
"""Room for "Operator" and "Input device" left of their fields."""
SPEC_ROW_HEIGHT = 36
OPERATOR_NEEDED = "Type a name or code to record."
OPERATOR_HINT = "Required before recording."
NAVIGATION = (
    ("record", "Record", pygame.K_r, "R"),
    ("review", "Review", pygame.K_v, "V"),
    ("graph", "Graph", pygame.K_g, "G"),
    ("train", "Train", pygame.K_t, "T"),
    ("replay", "Replay", pygame.K_y, "Y"),
)


def input_choices(task: Task) -> list[tuple[str, str]]:
    """(label, input spec) pairs: keyboard/mouse, connected wheels, CAN files, the task's bots."""
    choices = [("Keyboard & mouse", "keyboard")]
    for index in range(pygame.joystick.get_count()):
        try:
            joystick = pygame.joystick.Joystick(index)
            choices.append((f"Wheel: {joystick.get_name()}", f"wheel:{joystick.get_guid()}"))
        except pygame.error:
            continue
    for path in sorted(DEVICES_DIR.glob("*.toml")):
        if path.read_text(encoding="utf-8", errors="replace").lstrip().startswith('kind = "can"'):
            choices.append((f"CAN: {path.stem}", f"can:{path}"))
    demonstrators = world_of(task).demonstrators
    choices += [(f"Bot: {name} demonstrator", f"bot:{name}") for name in demonstrators]
    return choices


class HomeScene(GuiScene):
    name = "home"
    still = True
    hints = (
        ("R", "record"),
        ("V", "review"),
        ("G", "graph"),
        ("T", "train"),
        ("Y", "replay"),
        ("[ ]", "task"),
        ("F5", "refresh"),
        ("Esc", "cancel / quit"),
    )

    def enter(self, context: Any) -> None:
        from peg_studio.tasks import list_tasks, load_task

        self.tasks = {task.name: task for task in list_tasks()}
        if context.task_name not in self.tasks:
            task = load_task(context.task_name)
            self.tasks[task.name] = task
            context.task_name = task.name
        self.operator_needed = False
        self.swallow = ""
        """The character of the shortcut that put the cursor in the operator field: SDL sends
        it as text right after the key, and it must not become the name's first letter."""
        self.leaving: Transition | None = None
        self.asking = False
        self.table = Table(self._columns(self.tasks[context.task_name]), sort_key="rank")
        self.catalog: Catalog | None = None
        self.job: Job | None = None
        self.status = ""
        super().enter(context)
        self.refresh()

    @property
    def task(self):
        return self.tasks[self.context.task_name]

    def _columns(self, task: Task) -> list[Column]:
        columns = [
            Column("name", "Session", 2.6),
            Column("operator", "Operator", 1.1),
            Column("steps", "Steps", 0.7, fmt=lambda v: "–" if v is None else str(v)),
            Column("outcome", "Outcome", 1.5),
        ]
        columns.append(Column("score", score_title(task), 1.2, fmt=format_number))
        columns.append(Column("rank", "Rank", 0.6, fmt=lambda v: "–" if v is None else str(v)))
        return columns

    def refresh(self) -> None:
        """Read and score the task's sessions again, in the background."""
        if self.job is not None and self.job.running:
            self.job.cancel()
        context = self.context
        self.job = start_loading(context, self.task)
        self.status = ""
        self._show_cancel()

    def cancel(self) -> None:
        """Stop reading and scoring (a big folder takes long); the last table stays."""
        if self.job is not None and self.job.running:
            self.job.cancel()
            self.status = "Cancelling…"

    def _show_cancel(self) -> None:
        """The Cancel button is there only while the sessions are read and scored."""
        cancel = self.named.get("home.cancel")
        if cancel is not None:
            cancel.show() if self.job is not None and self.job.running else cancel.hide()

    def resume(self, result: object = None) -> None:
        if self.asking:  # back from the quit question
            self.asking = False
            self.leaving = Quit() if result == "quit" else None
            return
        self.refresh()

    def close_requested(self) -> Transition | None:
        """Quitting asks only when work would be lost: a job other than reading sessions (the
        Home list's, or another screen's, e.g. the Record summary's rank)."""
        running = [job for job in self.context.jobs.jobs if job.running and job.name != CATALOG_JOB]
        if not running:
            return None
        self.asking = True
        doing = "; ".join(job.doing for job in running)
        return Push(
            QuestionDialog(
                "Quit PeG Studio?",
                f"Still running: {doing}. Quitting stops it, and what it has done so far is lost.",
                (Choice("quit", "Quit", "return"), CANCEL),
            )
        )

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        x = theme.PADDING + 12
        y = theme.HEADER_HEIGHT + 20
        inner = LEFT_WIDTH - 24
        names = list(self.tasks)
        self.add(
            "home.task",
            pygame_gui.elements.UIDropDownMenu(
                names, self.context.task_name, pygame.Rect(x, y + 24, inner, 34), self.manager
            ),
        )
        # the fields and buttons sit at the bottom of the left panel, so they fit at the
        # smallest window; the specification list above takes the room that is left
        field_x = x + FIELD_LABEL_WIDTH
        field_width = inner - FIELD_LABEL_WIDTH
        nav_height = 44 + 2 * 50
        self.operator_y = self.left_panel(size).bottom - theme.PADDING - nav_height - 122
        operator = self.add(
            "home.operator",
            pygame_gui.elements.UITextEntryLine(
                pygame.Rect(field_x, self.operator_y, field_width, 34),
                self.manager,
            ),
        )
        operator.set_text(self.context.operator)
        self.choices = input_choices(self.task)
        labels = [label for label, _ in self.choices]
        current = next(
            (label for label, spec in self.choices if spec == self.context.input_spec), None
        )
        if current is None:
            labels.append(self.context.input_spec)
            self.choices.append((self.context.input_spec, self.context.input_spec))
            current = self.context.input_spec
        self.input_y = self.operator_y + 62
        self.add(
            "home.input",
            pygame_gui.elements.UIDropDownMenu(
                labels, current, pygame.Rect(field_x, self.input_y, field_width, 34), self.manager
            ),
        )
        nav_y = self.input_y + 34 + 26
        half = (inner - 10) // 2
        for index, (key, label, _, shortcut) in enumerate(NAVIGATION):
            rect = (
                pygame.Rect(x, nav_y, inner, 44)
                if index == 0
                else pygame.Rect(
                    x + ((index - 1) % 2) * (half + 10),
                    nav_y + 54 + ((index - 1) // 2) * 50,
                    half,
                    40,
                )
            )
            self.add(
                f"home.{key}",
                button(self.manager, rect, f"{label}   [{shortcut}]", primary=index == 0),
            )
        table_x = LEFT_WIDTH + 2 * theme.PADDING
        self.add(
            "home.refresh",
            button(
                self.manager,
                pygame.Rect(width - theme.PADDING - 130, theme.HEADER_HEIGHT + 14, 130, 32),
                "Refresh  [F5]",
            ),
        )
        self.table.rect = pygame.Rect(
            table_x,
            theme.HEADER_HEIGHT + 60,
            width - table_x - theme.PADDING,
            height - theme.HEADER_HEIGHT - 110,
        )
        self.extra_targets = self.table.targets("home.sessions")
        self.add(
            "home.cancel",
            button(
                self.manager,
                pygame.Rect(table_x + PROGRESS_WIDTH + 10, self.table.rect.bottom + 1, 110, 18),
                "Cancel  [Esc]",
                danger=True,
            ),
        )
        self._show_cancel()

    @staticmethod
    def left_panel(size: tuple[int, int]) -> pygame.Rect:
        """The panel of task, specifications, operator, input and navigation."""
        return pygame.Rect(
            theme.PADDING, theme.HEADER_HEIGHT + 10, LEFT_WIDTH, size[1] - theme.HEADER_HEIGHT - 52
        )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "home.task" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.select_task(event.text)
        elif name == "home.input" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.context.input_spec = dict(self.choices).get(event.text, self.context.input_spec)
        elif name == "home.operator":
            self.context.operator = event.text.strip()
            if self.context.operator:
                self.operator_needed = False
            if event.type == pygame_gui.UI_TEXT_ENTRY_FINISHED:  # Enter confirms the name
                self.manager.set_focus_set(None)
        elif name == "home.refresh":
            self.refresh()
        elif name == "home.cancel":
            self.cancel()
        elif name.removeprefix("home.") in (target for target, *_ in NAVIGATION):
            return self.open(name.removeprefix("home."))
        return None

    def needs_operator(self) -> bool:
        """A person records under a name (a bot's takes are labelled with the bot)."""
        return not self.context.operator and not self.context.input_spec.startswith("bot:")

    def select_task(self, name: str) -> None:
        if name == self.context.task_name or name not in self.tasks:
            return
        self.context.task_name = name
        self.table = Table(self._columns(self.task), sort_key="rank")
        self.catalog = None
        self.resize(self.context.window_size)
        self.refresh()

    def handle_event(self, event: Any) -> Transition | None:
        if event.type == pygame.TEXTINPUT and self.swallow and event.text == self.swallow:
            self.swallow = ""
            return None
        return super().handle_event(event)

    def on_key(self, key: int, event: Any) -> Transition | None:
        for target, _, shortcut_key, _ in NAVIGATION:
            if key == shortcut_key:
                transition = self.open(target)
                if self.typing():  # the field asks for a name now: not this key's letter
                    self.swallow = getattr(event, "unicode", "")
                return transition
        if key in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            names = list(self.tasks)
            step = 1 if key == pygame.K_RIGHTBRACKET else -1
            self.select_task(names[(names.index(self.context.task_name) + step) % len(names)])
        elif key == pygame.K_F5:
            self.refresh()
        elif key == pygame.K_ESCAPE:
            if self.job is not None and self.job.running:
                self.cancel()
                return None
            return self.close_requested() or Quit()
        elif key in (pygame.K_UP, pygame.K_DOWN):
            self.table.move_selection(1 if key == pygame.K_DOWN else -1)
        return None

    def on_event(self, event: Any) -> Transition | None:
        if self.table.handle_event(event) or event.type == pygame.MOUSEWHEEL:
            self.extra_targets = self.table.targets("home.sessions")
        if event.type in (pygame.JOYDEVICEADDED, pygame.JOYDEVICEREMOVED):
            self.resize(self.context.window_size)  # the wheel list changed
        return None

    def open(self, target: str) -> Transition | None:
        """The scene behind a navigation button."""
        from peg_studio.ui import scene_registry

        if target == "record" and self.needs_operator():
            self.operator_needed = True  # said under the field, where the cursor now waits
            self.manager.set_focus_set(self.named["home.operator"])
            return None
        return Push(scene_registry.make(target, self.context, self.catalog))

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        self.swallow = ""  # its text came with the key, in the same frame, or never
        if self.leaving is not None:
            return self.leaving
        job = self.job
        if job is None or job.running:
            return None
        self.job = None
        self._show_cancel()
        if job.state is JobState.CANCELLED:
            self.status = "Scoring cancelled (F5 reads the sessions again)."
        if job.state is JobState.DONE:
            self.catalog = job.result
            self.table.set_rows([entry.row() for entry in self.catalog.entries])
            self.extra_targets = self.table.targets("home.sessions")
        return Push(FailureDialog(job.failure)) if job.failure is not None else None

    def _draw_specs(self, surface: pygame.Surface, x: int, top: int, bottom: int) -> None:
        """As many specifications as fit between `top` and `bottom`, and how many did not."""
        specs = self.task.specs
        room = max((bottom - top) // SPEC_ROW_HEIGHT, 1)
        shown = specs if len(specs) <= room else specs[: room - 1]
        y = top
        for spec in shown:
            theme.draw_text(
                surface,
                "HARD" if spec.hard else "soft",
                (x, y),
                size=theme.FONT_SMALL - 2,
                colour=theme.BAD if spec.hard else theme.TEXT_DIM,
                bold=True,
            )
            theme.draw_text(surface, spec.name, (x + 44, y - 2), size=theme.FONT_SMALL, bold=True)
            theme.draw_text(
                surface,
                fit_text(spec.formula, LEFT_WIDTH - 2 * theme.PADDING - 44, theme.FONT_SMALL - 1),
                (x + 44, y + 15),
                size=theme.FONT_SMALL - 1,
                colour=theme.TEXT_DIM,
            )
            y += SPEC_ROW_HEIGHT
        if len(shown) < len(specs):
            theme.draw_text(
                surface,
                f"+{len(specs) - len(shown)} more (Review shows every one)",
                (x, y),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
            )

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(surface, "PeG Studio", "learning performance graphs from demonstrations")
        inner = theme.draw_panel(surface, self.left_panel(surface.get_size()))
        theme.draw_text(
            surface, "Task", inner.topleft, size=theme.FONT_SMALL, colour=theme.TEXT_DIM, bold=True
        )
        task = self.task
        y = inner.y + 64
        lines = theme.wrap_text(task.description, inner.width, theme.FONT_SMALL)
        needed = 3 * 19 + 28 + len(task.specs) * SPEC_ROW_HEIGHT + 8
        fit = 3 if self.operator_y - y >= needed else 2  # the specifications come first
        if len(lines) > fit:  # the last line shown ends with an ellipsis
            lines[fit - 1] = fit_text(" ".join(lines[fit - 1 :]), inner.width, theme.FONT_SMALL)
        for line in lines[:fit]:
            theme.draw_text(
                surface, line, (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM
            )
            y += 19
        y += 6
        theme.draw_text(
            surface,
            "Specifications",
            (inner.x, y),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
        )
        y += 22
        self._draw_specs(surface, inner.x, y, self.operator_y - 8)
        for label, top in (("Operator", self.operator_y), ("Input device", self.input_y)):
            theme.draw_text(
                surface,
                label,
                (inner.x, top + 17),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
                bold=True,
                anchor="midleft",
            )
        theme.draw_text(
            surface,
            OPERATOR_NEEDED if self.operator_needed else OPERATOR_HINT,
            (inner.x + FIELD_LABEL_WIDTH, self.operator_y + 38),
            size=theme.FONT_SMALL,
            colour=theme.BAD if self.operator_needed else theme.TEXT_DIM,
            bold=self.operator_needed,
        )
        table = self.table.rect
        count = len(self.catalog.usable) if self.catalog is not None else 0
        title = f"Sessions of {task.name}"
        theme.draw_text(
            surface, title, (table.x, theme.HEADER_HEIGHT + 12), size=theme.FONT_HEADING, bold=True
        )
        folder = self.context.sessions_dir / task.name
        theme.draw_text(
            surface,
            f"{count} usable · scores weighted by the "
            f"{self.catalog.weighting if self.catalog is not None else '…'} · saved to {folder}",
            (table.x, theme.HEADER_HEIGHT + 38),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
        )
        self.table.draw(surface)
        if self.job is not None and self.job.running:
            bar = pygame.Rect(table.x, table.bottom + 4, PROGRESS_WIDTH, 12)
            draw_bar(surface, bar, self.job.fraction)
            theme.draw_text(
                surface,
                self.status or self.job.message,
                (self.named["home.cancel"].get_abs_rect().right + 10, bar.centery),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
                anchor="midleft",
            )
        elif self.status:
            theme.draw_text(
                surface,
                self.status,
                (table.x, table.bottom + 10),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
                anchor="midleft",
            )
