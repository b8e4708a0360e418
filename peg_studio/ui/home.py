"""Home: pick the task, the operator and the input device; see the task's sessions; go anywhere."""

from __future__ import annotations

import getpass
from typing import TYPE_CHECKING, Any

import pygame
import pygame_gui

from peg_studio.paths import DEVICES_DIR
from peg_studio.ui import theme
from peg_studio.ui.catalog import Catalog, score_title, start_loading
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.scenes import Push, Quit, Transition
from peg_studio.ui.widgets import (
    Column,
    GuiScene,
    Table,
    button,
    draw_bar,
    draw_header,
    format_number,
)
from peg_studio.worlds import world_of

if TYPE_CHECKING:
    from peg_studio.tasks import Task

LEFT_WIDTH = 380
PROGRESS_WIDTH = 260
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
        if not context.operator:
            context.operator = _default_operator()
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
        self.refresh()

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
        self.operator_y = y + 300
        self.add(
            "home.operator",
            pygame_gui.elements.UITextEntryLine(
                pygame.Rect(x, self.operator_y + 24, inner, 34), self.manager
            ),
        ).set_text(self.context.operator)
        self.choices = input_choices(self.task)
        labels = [label for label, _ in self.choices]
        current = next(
            (label for label, spec in self.choices if spec == self.context.input_spec), None
        )
        if current is None:
            labels.append(self.context.input_spec)
            self.choices.append((self.context.input_spec, self.context.input_spec))
            current = self.context.input_spec
        self.input_y = self.operator_y + 72
        self.add(
            "home.input",
            pygame_gui.elements.UIDropDownMenu(
                labels, current, pygame.Rect(x, self.input_y + 24, inner, 34), self.manager
            ),
        )
        nav_y = self.input_y + 84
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

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "home.task" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.select_task(event.text)
        elif name == "home.input" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.context.input_spec = dict(self.choices).get(event.text, self.context.input_spec)
        elif name == "home.operator" and event.type == pygame_gui.UI_TEXT_ENTRY_CHANGED:
            self.context.operator = event.text
        elif name == "home.refresh":
            self.refresh()
        elif name == "home.cancel":
            self.cancel()
        elif name.startswith("home."):
            return self.open(name.removeprefix("home."))
        return None

    def select_task(self, name: str) -> None:
        if name == self.context.task_name or name not in self.tasks:
            return
        self.context.task_name = name
        self.table = Table(self._columns(self.task), sort_key="rank")
        self.catalog = None
        self.resize(self.context.window_size)
        self.refresh()

    def on_key(self, key: int, event: Any) -> Transition | None:
        for target, _, shortcut_key, _ in NAVIGATION:
            if key == shortcut_key:
                return self.open(target)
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
            return Quit()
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

        return Push(scene_registry.make(target, self.context, self.catalog))

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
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

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        height = surface.get_height()
        draw_header(surface, "PeG Studio", "learning performance graphs from demonstrations")
        left = pygame.Rect(
            theme.PADDING, theme.HEADER_HEIGHT + 10, LEFT_WIDTH, height - theme.HEADER_HEIGHT - 52
        )
        inner = theme.draw_panel(surface, left)
        theme.draw_text(
            surface, "Task", inner.topleft, size=theme.FONT_SMALL, colour=theme.TEXT_DIM, bold=True
        )
        task = self.task
        y = inner.y + 74
        for line in theme.wrap_text(task.description, inner.width, theme.FONT_SMALL)[:3]:
            theme.draw_text(
                surface, line, (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM
            )
            y += 19
        y += 8
        theme.draw_text(
            surface,
            "Specifications",
            (inner.x, y),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
        )
        y += 24
        for spec in task.specs[:6]:
            badge = "HARD" if spec.hard else "soft"
            colour = theme.BAD if spec.hard else theme.TEXT_DIM
            tag = theme.draw_text(
                surface, badge, (inner.x, y), size=theme.FONT_SMALL - 2, colour=colour, bold=True
            )
            theme.draw_text(
                surface, spec.name, (inner.x + 44, y - 2), size=theme.FONT_SMALL, bold=True
            )
            theme.draw_text(
                surface,
                spec.formula,
                (inner.x + 44, y + 16),
                size=theme.FONT_SMALL - 1,
                colour=theme.TEXT_DIM,
            )
            y += max(tag.height, 40)
        theme.draw_text(
            surface,
            "Operator",
            (inner.x, self.operator_y),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
        )
        theme.draw_text(
            surface,
            "Input device",
            (inner.x, self.input_y),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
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


def _default_operator() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "operator"
