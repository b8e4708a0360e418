"""Study mode: the operator screen, then the participant view walking through the protocol.

`StudyOperatorScene` takes the participant id, the condition and the session number and
opens (or resumes) the participant's run; `StudyScene` then shows each step of their plan
in turn, fullscreen: the block's instructions, its trials (`StudyTrialScene`, with a
3-2-1 countdown), its questionnaire, its rating batches (`RatingScene`), and a last
"thank you". Everything is written to the study log as it happens
(`peg_studio.study.participant`).

The participant cannot leave: Esc and the window's close button do nothing but say so.
The operator's key combination (Ctrl+Shift+O) opens the operator panel over any of these
screens: a note on the last trial, excluding it with a reason, or stopping the run (the
participant resumes later where they were).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import pygame
import pygame_gui

from peg_studio.errors import PegError
from peg_studio.study.log import read_log
from peg_studio.study.participant import ParticipantRun, Step, participant_logs
from peg_studio.study.protocol import Study
from peg_studio.ui import theme
from peg_studio.ui.dialogs import Dialog
from peg_studio.ui.scenes import Pop, Push, Quit, Replace, Transition
from peg_studio.ui.widgets import GuiScene, button, draw_header

OPERATOR_KEY = pygame.K_o
OPERATOR_MODS = pygame.KMOD_CTRL | pygame.KMOD_SHIFT
OPERATOR_COMBO = "Ctrl+Shift+O"
LOCKED_MESSAGE = (
    f"This window stays open during the study; the operator can close it ({OPERATOR_COMBO})."
)


def is_operator_combo(event: Any) -> bool:
    """Ctrl+Shift+O, the operator's key combination (a participant does not press it by chance)."""
    mods = getattr(event, "mod", 0)
    return (
        event.type == pygame.KEYDOWN
        and event.key == OPERATOR_KEY
        and bool(mods & pygame.KMOD_CTRL)
        and bool(mods & pygame.KMOD_SHIFT)
    )


def run_study_studio(args: argparse.Namespace, study: Study, data_dir: Path) -> int:
    """Open the studio in study mode on the operator screen (a window, fullscreen later)."""
    from peg_studio.errors import DeviceError
    from peg_studio.ui.app import App, StudioContext
    from peg_studio.ui.failures import setup_logging

    context = StudioContext(
        task_name=study.blocks[0].task.name,
        sessions_dir=data_dir,
        input_spec=args.input or "keyboard",
        log_path=setup_logging(),
    )
    first = StudyOperatorScene(
        study,
        data_dir,
        input_override=args.input,
        participant=args.participant or "",
        condition=args.condition,
        session=args.session,
    )
    try:
        app = App(context, first)
    except pygame.error as error:
        raise DeviceError(
            f"cannot open the studio's window ({error}); run it in a desktop session, or pilot "
            "the study headless with --headless --participant ID --input bot:NAME"
        ) from None
    try:
        app.run()
    finally:
        app.close()
    return 0


class LockedNotice(Dialog):
    """Said when the participant tries to leave; any key or click closes it."""

    name = "study.locked"
    title = "The study is running"

    def body(self) -> list[str]:
        return [LOCKED_MESSAGE]

    def on_key(self, key: int, event: Any) -> Transition | None:
        return Pop()

    def on_event(self, event: Any) -> Transition | None:
        return Pop() if event.type == pygame.MOUSEBUTTONDOWN else None

    def close_requested(self) -> Transition | None:
        return Pop()


class ParticipantScreen(GuiScene):
    """A screen of the participant view: Esc and close are locked, the operator combo opens
    the operator panel. `run` and `step` say where the participant is."""

    def __init__(self, run: ParticipantRun, step: Step | None) -> None:
        self.run = run
        self.step = step
        self.leaving: Transition | None = None

    def handle_event(self, event: Any) -> Transition | None:
        if is_operator_combo(event):
            self.hold()
            return Push(OperatorPanel(self.run))
        if event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE:
            return Push(LockedNotice())
        return super().handle_event(event)

    def close_requested(self) -> Transition | None:
        return Push(LockedNotice())

    def hold(self) -> None:
        """The operator panel opens: stop what runs (a trial pauses)."""

    def resume(self, result: object = None) -> None:
        if result == OperatorPanel.STOP:
            self.leaving = self.stop()

    def stop(self) -> Transition:
        """The operator stops the run: leave the study (it resumes later)."""
        return Quit()

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        return self.leaving

    def draw_progress(self, surface: pygame.Surface, title: str) -> None:
        progress = self.step.progress if self.step is not None else ""
        draw_header(surface, title, progress)


class StudyOperatorScene(GuiScene):
    """The operator's screen: who takes part, in which condition and session; start or resume."""

    name = "study.operator"
    hints = (("Enter", "start"), ("Esc", "quit"))

    def __init__(
        self,
        study: Study,
        data_dir: Path,
        *,
        input_override: str | None = None,
        participant: str = "",
        condition: str | None = None,
        session: int = 1,
    ) -> None:
        self.study = study
        self.data_dir = data_dir
        self.input_override = input_override
        self.participant = participant
        self.condition = condition or study.conditions[0].name
        self.session = str(session)
        self.error = ""

    def build(self, size: tuple[int, int]) -> None:
        width, _ = size
        x, y = theme.PADDING * 3, theme.HEADER_HEIGHT + 150
        field = pygame.Rect(x + 170, y, 280, 34)
        entry = self.add(
            "study.participant", pygame_gui.elements.UITextEntryLine(field, self.manager)
        )
        entry.set_text(self.participant)
        names: list[str | tuple[str, str]] = [c.name for c in self.study.conditions]
        self.add(
            "study.condition",
            pygame_gui.elements.UIDropDownMenu(
                names, self.condition, field.move(0, 50), self.manager
            ),
        )
        number = self.add(
            "study.session", pygame_gui.elements.UITextEntryLine(field.move(0, 100), self.manager)
        )
        number.set_text(self.session)
        self.add(
            "study.start",
            button(self.manager, pygame.Rect(x, y + 160, 210, 42), "Start  [Enter]", primary=True),
        )
        self.add(
            "study.resume",
            button(self.manager, pygame.Rect(x + 220, y + 160, 230, 42), "Resume participant"),
        )
        self.add("study.quit", button(self.manager, pygame.Rect(x + 460, y + 160, 120, 42), "Quit"))
        self.labels_at = (x, y)
        self.list_x = min(x + 640, width - 420)
        self.known = self.known_participants()

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "study.participant" and event.type == pygame_gui.UI_TEXT_ENTRY_CHANGED:
            self.participant = event.text.strip()
        elif name == "study.session" and event.type == pygame_gui.UI_TEXT_ENTRY_CHANGED:
            self.session = event.text.strip()
        elif name == "study.condition" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.condition = event.text
        elif name == "study.start":
            return self.begin(resume=False)
        elif name == "study.resume":
            return self.begin(resume=True)
        elif name == "study.quit":
            return Quit()
        return None

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key in (pygame.K_RETURN, pygame.K_KP_ENTER):
            return self.begin(resume=False)
        if key == pygame.K_ESCAPE:
            return Quit()
        return None

    def begin(self, *, resume: bool) -> Transition | None:
        """Open the participant's run (errors stay on this screen, one line) and hand over."""
        try:
            session = int(self.session)
        except ValueError:
            self.error = f"session {self.session!r} is not a number; write 1, 2, ..."
            return None
        try:
            run = ParticipantRun.begin(
                self.study,
                self.data_dir,
                self.participant,
                condition=None if resume else self.condition,
                session=session,
                resume=resume,
            )
        except PegError as error:
            self.error = str(error)
            return None
        self.error = ""
        if not self.context.headless:
            self.context.app.window = pygame.display.set_mode((0, 0), pygame.FULLSCREEN)
            self.context.window_size = self.context.app.window.get_size()
        return Replace(StudyScene(run, self.input_override))

    def known_participants(self) -> list[str]:
        """What the data folder holds: one line per participant session, finished or not."""
        lines = []
        for path in participant_logs(self.data_dir):
            records = read_log(path)
            header = records[0]
            if header["study"] != self.study.id:
                continue
            done = records[-1]["type"] == "finished"
            trials = sum(r["type"] == "trial_ended" for r in records)
            state = "finished" if done else "not finished: resume"
            lines.append(
                f"{header['participant']} · session {header['session']} · "
                f"{header['condition']} · {trials} trials · {state}"
            )
        return lines

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(surface, f"Study · {self.study.title}", f"operator screen · {self.study.id}")
        x, y = self.labels_at
        theme.draw_text(surface, self.study.description, (x, theme.HEADER_HEIGHT + 24))
        blocks = " → ".join(block.name for block in self.study.blocks)
        order = "Latin square over participants" if self.study.order == "latin-square" else "fixed"
        theme.draw_text(
            surface,
            f"Blocks: {blocks} (order: {order})",
            (x, theme.HEADER_HEIGHT + 56),
            colour=theme.TEXT_DIM,
        )
        theme.draw_text(
            surface,
            f"Data: {self.data_dir}",
            (x, theme.HEADER_HEIGHT + 84),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
        )
        for offset, label in ((0, "Participant id"), (50, "Condition"), (100, "Session")):
            theme.draw_text(surface, label, (x, y + 8 + offset))
        if self.error:
            for index, line in enumerate(theme.wrap_text(self.error, 900)):
                theme.draw_text(surface, line, (x, y + 220 + 22 * index), colour=theme.BAD)
        theme.draw_text(
            surface, "Participants", (self.list_x, y - 40), size=theme.FONT_HEADING, bold=True
        )
        known = self.known or ["none yet"]
        for index, line in enumerate(known[:20]):
            theme.draw_text(
                surface,
                line,
                (self.list_x, y + 22 * index),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
            )


class StudyScene(ParticipantScreen):
    """The participant view: each step of the plan in turn, then a thank-you."""

    name = "study.participant"

    def __init__(self, run: ParticipantRun, input_override: str | None = None) -> None:
        super().__init__(run, run.next_step())
        self.input_override = input_override
        self.opened: str | None = None
        """The key of the step whose screen is open (none while this one shows)."""

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        if self.leaving is not None:
            return self.leaving
        step = self.run.next_step()
        self.step = step
        if step is None or step.key == self.opened:
            return None
        self.opened = step.key
        return Push(self.screen_for(step))

    def screen_for(self, step: Step) -> GuiScene:
        if step.kind == "instructions":
            return InstructionsScene(self.run, step)
        if step.kind == "questionnaire":
            return QuestionnaireScene(self.run, step)
        if step.kind == "batch":
            from peg_studio.ui.study_rating import RatingScene

            return RatingScene(self.run, step)
        from peg_studio.ui.study_trial import StudyTrialScene

        return StudyTrialScene(self.run, step, self.run.input_for(step.block, self.input_override))

    def resume(self, result: object = None) -> None:
        super().resume(result)
        self.opened = None  # the step's screen closed: open the next (or the same, again)

    def exit(self) -> None:
        self.run.close()

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(surface, self.run.study.title, f"participant {self.run.participant}")
        if self.run.finished:
            centre = (surface.get_width() // 2, surface.get_height() // 2)
            theme.draw_text(
                surface,
                "Thank you — the study is complete.",
                centre,
                size=theme.FONT_TITLE,
                bold=True,
                anchor="center",
            )
            theme.draw_text(
                surface,
                f"Please tell the operator. (Operator: {OPERATOR_COMBO} to close.)",
                (centre[0], centre[1] + 40),
                colour=theme.TEXT_DIM,
                anchor="center",
            )


def draw_instructions(surface: pygame.Surface, text: str, rect: pygame.Rect) -> int:
    """The block's instructions: paragraphs wrapped to `rect`, a ``**line**`` in bold; returns
    the y below them."""
    y = rect.y
    for paragraph in text.strip().split("\n\n"):
        paragraph = " ".join(paragraph.split())
        bold = paragraph.startswith("**") and paragraph.endswith("**")
        paragraph = paragraph.strip("*") if bold else paragraph
        size = theme.FONT_HEADING if bold else theme.FONT_BODY
        for line in theme.wrap_text(paragraph, rect.width, size):
            theme.draw_text(surface, line, (rect.x, y), size=size, bold=bold)
            y += size + 8
        y += 14
    return y


class InstructionsScene(ParticipantScreen):
    """The block's instructions (and image) before its first step; Continue goes on."""

    name = "study.instructions"
    hints = (("Enter", "continue"),)

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        self.add(
            "study.continue",
            button(
                self.manager,
                pygame.Rect(width // 2 - 110, height - 110, 220, 46),
                "Continue  [Enter]",
                primary=True,
            ),
        )
        self.image: pygame.Surface | None = None
        if self.step is not None and self.step.block.image is not None:
            self.image = pygame.image.load(str(self.step.block.image))

    def on_widget(self, name: str, event: Any) -> Transition | None:
        return self.done() if name == "study.continue" else None

    def on_key(self, key: int, event: Any) -> Transition | None:
        return self.done() if key in (pygame.K_RETURN, pygame.K_KP_ENTER, pygame.K_SPACE) else None

    def done(self) -> Transition:
        assert self.step is not None
        self.run.instructions_shown(self.step)
        return Pop()

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        assert self.step is not None
        block = self.step.block
        self.draw_progress(surface, f"{block.name}")
        width = min(900, surface.get_width() - 80)
        rect = pygame.Rect((surface.get_width() - width) // 2, theme.HEADER_HEIGHT + 60, width, 0)
        y = draw_instructions(surface, block.instructions or block.task.description, rect)
        if block.rating:
            y = draw_instructions(
                surface,
                f"You will rate {len(block.demonstrations)} recorded demonstrations in "
                f"batches of up to {block.batch_size}.",
                pygame.Rect(rect.x, y, rect.width, 0),
            )
        elif block.practice:
            theme.draw_text(
                surface,
                f"{block.practice} practice trial{'s' * (block.practice != 1)}, then "
                f"{block.trials} recorded.",
                (rect.x, y),
                colour=theme.WARN,
            )
            y += 30
        if self.image is not None:
            room = pygame.Rect(rect.x, y + 10, rect.width, surface.get_height() - y - 140)
            scale = min(
                room.width / self.image.get_width(), room.height / self.image.get_height(), 1
            )
            shown = pygame.transform.smoothscale(
                self.image,
                (round(self.image.get_width() * scale), round(self.image.get_height() * scale)),
            )
            surface.blit(shown, shown.get_rect(midtop=room.midtop))


class QuestionnaireScene(ParticipantScreen):
    """The block's Likert items; Submit once every item has an answer."""

    name = "study.questionnaire"

    def __init__(self, run: ParticipantRun, step: Step) -> None:
        super().__init__(run, step)
        self.answers: dict[str, int] = {}

    def build(self, size: tuple[int, int]) -> None:
        assert self.step is not None
        width, height = size
        x = (width - min(900, width - 80)) // 2
        y = theme.HEADER_HEIGHT + 90
        self.rows: list[tuple[Any, int]] = []
        for item in self.step.block.questionnaire:
            for value in range(1, item.scale + 1):
                self.add(
                    f"study.q.{item.id}.{value}",
                    button(
                        self.manager, pygame.Rect(x + (value - 1) * 56, y + 30, 48, 36), str(value)
                    ),
                )
            self.rows.append((item, y))
            y += 100
        self.submit_at = pygame.Rect(width // 2 - 110, min(y + 10, height - 110), 220, 46)
        self.add("study.submit", button(self.manager, self.submit_at, "Submit", primary=True))
        self.x = x
        self._enable()

    def _enable(self) -> None:
        assert self.step is not None
        submit = self.named.get("study.submit")
        complete = len(self.answers) == len(self.step.block.questionnaire)
        if submit is not None:
            submit.enable() if complete else submit.disable()

    def on_widget(self, name: str, event: Any) -> Transition | None:
        assert self.step is not None
        if name == "study.submit":
            self.run.answered(self.step, self.answers)
            return Pop()
        if name.startswith("study.q."):
            item, value = name.removeprefix("study.q.").rsplit(".", 1)
            self.answers[item] = int(value)
            self._enable()
        return None

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        self.draw_progress(surface, "A few questions")
        for item, y in self.rows:
            theme.draw_text(surface, item.text, (self.x, y), size=theme.FONT_HEADING)
            right = self.x + item.scale * 56 + 12
            low, high = item.labels
            theme.draw_text(
                surface, f"1 = {low}, {item.scale} = {high}", (right, y + 40), colour=theme.TEXT_DIM
            )
            chosen = self.answers.get(item.id)
            if chosen is not None:
                mark = pygame.Rect(self.x + (chosen - 1) * 56 - 3, y + 27, 54, 42)
                pygame.draw.rect(surface, theme.ACCENT, mark, width=3, border_radius=6)


class OperatorPanel(Dialog):
    """The operator's panel: a note on the last trial, exclude it (with the reason), stop."""

    name = "study.operator_panel"
    title = "Operator"
    STOP = "stop"
    hints = (("Esc", "back to the participant"),)

    def __init__(self, run: ParticipantRun) -> None:
        self.run = run
        self.text = ""
        self.said = ""

    def box(self, size: tuple[int, int]) -> pygame.Rect:
        rect = pygame.Rect(0, 0, 760, 340)
        rect.center = (size[0] // 2, size[1] // 2)
        return rect

    @property
    def last_trial(self) -> str | None:
        files = self.run.trial_files()
        return files[-1] if files else None

    def body(self) -> list[str]:
        step = self.run.next_step()
        where = step.progress if step is not None else "finished"
        last = self.last_trial or "none yet"
        lines = [f"Participant {self.run.participant} · {where}", f"Last trial: {last}"]
        return [*lines, self.said] if self.said else lines

    def build(self, size: tuple[int, int]) -> None:
        box = self.box(size)
        inner = box.inflate(-40, -40)
        self.add(
            "operator.text",
            pygame_gui.elements.UITextEntryLine(
                pygame.Rect(inner.x, box.y + 160, inner.width, 34), self.manager
            ),
        )
        y = box.bottom - 60
        for index, (name, label) in enumerate(
            (
                ("operator.note", "Add note"),
                ("operator.exclude", "Exclude trial"),
                ("operator.stop", "Stop (resume later)"),
                ("operator.back", "Back  [Esc]"),
            )
        ):
            self.add(
                name,
                button(
                    self.manager,
                    pygame.Rect(inner.x + index * 180, y, 170, 38),
                    label,
                    danger=name == "operator.stop",
                    primary=name == "operator.back",
                ),
            )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "operator.text" and event.type == pygame_gui.UI_TEXT_ENTRY_CHANGED:
            self.text = event.text
        elif name in ("operator.note", "operator.exclude"):
            last = self.last_trial
            try:
                if last is None:
                    raise PegError("no trial yet to note or exclude")
                if name == "operator.note":
                    self.run.note(last, self.text)
                    self.said = f"Noted on {last}."
                else:
                    self.run.exclude(last, self.text)
                    self.said = f"Excluded {last}: {self.text}"
            except PegError as error:
                self.said = str(error)
        elif name == "operator.stop":
            return Pop(self.STOP)
        elif name == "operator.back":
            return Pop()
        return None

    def on_key(self, key: int, event: Any) -> Transition | None:
        return Pop() if key == pygame.K_ESCAPE else None

    def close_requested(self) -> Transition | None:
        return Pop(self.STOP)
