"""Record: the world drawn large, a HUD, the live specification panel, and recording controls.

The scene draws and routes events; the recording itself (stepping the env at
its rate, the take, the live spec monitors, the HUD's values) is a
`peg_studio.recording.Recording`, the same code `peg-studio record` runs.
Pygame events go through the one event adapter to the chosen `InputSource`.
The trail is drawn incrementally, so a frame costs the same after an hour of
driving as after a minute. Memory grows by a few hundred bytes per step: the
recorder keeps its columns as flat arrays of numbers, the trail layer its
points likewise, and values that change every step are rendered uncached
(bench/bench_record_memory.py measures it).

What the person sees besides the world: the bands where the task's hard
specs are broken (drawn by the env, coloured by the margin left), a flash of
the world and a standing HUD alert naming the spec and the time when one is
broken, the start hint in a strip under the world (never over it), and after
each take a summary that stays until dismissed (Enter, Esc, a click; F5 or a
move starts the next take from it) with the outcome, each spec's verdict and
the score and rank that Home shows.
"""

from __future__ import annotations

import math
from typing import Any

import pygame

from peg_studio.errors import PegError
from peg_studio.recording import Recording, TakeEnd, Violation
from peg_studio.session.take import TakeState
from peg_studio.ui import theme
from peg_studio.ui.catalog import start_loading
from peg_studio.ui.dialogs import CANCEL, Choice, FailureDialog, QuestionDialog
from peg_studio.ui.failures import describe_failure
from peg_studio.ui.scenes import Pop, Push, Quit, Transition
from peg_studio.ui.widgets import (
    GuiScene,
    button,
    draw_bar,
    draw_centred_bar,
    draw_header,
    fit_text,
)
from peg_studio.ui.world_view import (
    BAND_STYLES,
    BandOverlay,
    Margin,
    WorldView,
    hard_spec_bands,
    margin_of,
)
from peg_studio.worlds import world_of

SIDE_WIDTH = 340
HUD_HEIGHT = 46
STRIP_HEIGHT = 40
"""The strip under the world that holds the start hint and standing warnings."""
FLASH_S = 1.2
"""How long the world flashes when a hard spec is broken (two pulses: under 3 a second)."""
FLASH_PULSES = 2
FLASH_OPACITY = 150
SUMMARY_WIDTH = 600
PLATE = theme.BACKGROUND
"""Text over the world sits on a plate of this colour: every text colour of the theme
reads on it at 4.5:1 or better."""

ENDED_TEXT = {
    "episode": "the episode ended",
    "time_limit": "the episode's time limit ran out",
    "operator": "the operator stopped it (incomplete)",
    "input": "the input finished",
    "discarded": "the operator discarded it",
}

STARTING_LABEL = ("STARTING", theme.WARN)
STATE_LABELS = {
    TakeState.READY: ("READY", theme.TEXT_DIM),
    TakeState.RECORDING: ("REC", theme.BAD),
    TakeState.PAUSED: ("PAUSED", theme.WARN),
    TakeState.DEVICE_LOST: ("PAUSED", theme.WARN),
    TakeState.EPISODE_OVER: ("ENDED", theme.TEXT_DIM),
}
"""The HUD's state while a take is under way; once it ended, `outcome_label` says how."""


class RecordScene(GuiScene):
    name = "record"

    def enter(self, context: Any) -> None:
        from peg_studio.input.keymap import load_keymap
        from peg_studio.input.pygame_events import EventAdapter

        self.keymap = load_keymap()
        self.recording = self.open_recording(context)
        self.task = self.recording.task
        self.world = world_of(self.task)
        env = self.recording.env
        self.controller = self.recording.source.controller
        self.view = WorldView(env)
        self.bands = hard_spec_bands(env, self.task, self.recording.info.get("params"))
        self.band_scales = {spec.name: spec.scale for spec in self.task.specs}
        self.view.overlay = BandOverlay(self.bands, tuple(Margin.CLEAR for _ in self.bands))
        self.flash_left = 0.0
        self.flashed = 0
        """Violations of the current take already flashed."""
        self.dismissed: TakeEnd | None = None
        self._explained: tuple[TakeEnd, dict[str, Any]] | None = None
        """The last take's end once the person closed its summary."""
        self.stale_view = False
        """The env was reset for the next take while the summary showed the last one's end."""
        self.scored: TakeEnd | None = None
        self.summary_job: Any = None
        self.summary_entry: Any = None
        """The Home catalog's entry of the summary's session (score, rank), once read."""
        self.summary_count = 0
        self.step_dt = self.recording.step_seconds or 1 / 60
        backend = getattr(context, "joystick_backend", None)
        self.adapter = EventAdapter(
            backend, screen_to_world=lambda pos: self.view.camera.to_world(*pos)
        )
        self.pending: list[Any] = [  # devices plugged in before this screen opened
            pygame.event.Event(pygame.JOYDEVICEADDED, device_index=index)
            for index in range(pygame.joystick.get_count())
        ]
        self.scene_buttons: set[str] = set()
        self.pointer = (-1, -1)
        self.after_dialog: str | None = None
        self.leaving: Transition | None = None
        self.shown: tuple[TakeState, bool] | None = None
        super().enter(context)

    def open_recording(self, context: Any) -> Recording:
        """The recording this screen runs: the context's task, input, seed and folder."""
        from peg_studio.input import open_source
        from peg_studio.tasks import load_task

        task = load_task(context.task_name)
        env = task.make_env(seed=context.seed)
        replay = context.can_replay if context.input_spec.startswith("can:") else None
        source = open_source(  # the app's loop paces the steps: a source must never sleep
            context.input_spec,
            task=task,
            env=env,
            seed=context.seed,
            pace=False,
            replay=replay,
        )
        return Recording(
            task,
            env,
            source,
            context.sessions_dir / task.name,
            seed=context.seed,
            operator=_operator(source.name, context.operator),
            background=self._in_background,
            on_env_change=self._env_changed,
        )

    @property
    def env(self) -> Any:
        return self.recording.env

    @property
    def source(self) -> Any:
        return self.recording.source

    def _in_background(self, doing: str, work: Any) -> Any:
        return self.context.jobs.start_thread("take", doing, lambda progress: work())

    def _env_changed(self, reset: bool) -> None:
        if reset and self.recording.ready and self.recording.last_end is not self.dismissed:
            self.stale_view = True  # reset for the next take: the summary keeps the last end
            return
        if reset:
            self.view.trail.clear()
            self.bands = hard_spec_bands(self.env, self.task, self.recording.info.get("params"))
        self.view.snapshot(continuous=not reset)

    @property
    def summary(self) -> TakeEnd | None:
        """The end of the last take, while its summary is shown (until dismissed or a new take)."""
        end = self.recording.last_end
        if end is None or end is self.dismissed or not self.recording.ready:
            return None
        return end

    def dismiss_summary(self) -> None:
        """Close the summary: the world shows where the next take starts."""
        self.dismissed = self.recording.last_end
        if self.stale_view:
            self.stale_view = False
            self._env_changed(True)

    # --- layout ------------------------------------------------------------------------------

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        world = pygame.Rect(
            theme.PADDING,
            theme.HEADER_HEIGHT + theme.PADDING + HUD_HEIGHT,
            width - SIDE_WIDTH - 3 * theme.PADDING,
            height - theme.HEADER_HEIGHT - 2 * theme.PADDING - 30 - HUD_HEIGHT,
        )
        self.view.layout(pygame.Rect(world.x, world.y, world.width, world.height - STRIP_HEIGHT))
        self.strip = pygame.Rect(
            world.x, world.bottom - STRIP_HEIGHT + 4, world.width, STRIP_HEIGHT - 4
        )
        self.hud = pygame.Rect(world.x, world.y - HUD_HEIGHT, world.width, HUD_HEIGHT - 6)
        self.side = pygame.Rect(
            world.right + theme.PADDING, self.hud.y, SIDE_WIDTH, world.bottom - self.hud.y
        )
        x, y = self.side.x + theme.PADDING, self.side.bottom - 96
        third = (SIDE_WIDTH - 2 * theme.PADDING - 16) // 3
        self.add(
            "record.start",
            button(self.manager, pygame.Rect(x, y, third, 38), "Record", primary=True),
        )
        self.add(
            "record.pause", button(self.manager, pygame.Rect(x + third + 8, y, third, 38), "Pause")
        )
        self.add(
            "record.save",
            button(self.manager, pygame.Rect(x + 2 * (third + 8), y, third, 38), "Save"),
        )
        self.add(
            "record.discard",
            button(self.manager, pygame.Rect(x, y + 46, third, 38), "Discard", danger=True),
        )
        self.add(
            "record.back",
            button(self.manager, pygame.Rect(x + 2 * (third + 8), y + 46, third, 38), "Back"),
        )
        if self.source.name.startswith("wheel"):
            self.add(
                "record.calibrate",
                button(self.manager, pygame.Rect(x + third + 8, y + 46, third, 38), "Calibrate"),
            )
        self.shown = None  # new widgets: enable them for the current state
        self._update_buttons()

    def _update_buttons(self) -> None:
        """Enable the buttons that apply now (only when the take's state changed)."""
        recording = self.recording
        shown = (recording.status, recording.starting)
        if shown == self.shown:
            return
        self.shown = shown
        active = recording.active
        for name, enabled in (
            ("record.start", not active and not recording.starting),
            ("record.pause", active),
            ("record.save", active),
            ("record.discard", active),
        ):
            element = self.named.get(name)
            if element is not None:
                element.enable() if enabled else element.disable()
        pause = self.named.get("record.pause")
        if pause is not None:
            pause.set_text("Resume" if recording.status is TakeState.PAUSED else "Pause")

    @property
    def hints(self):  # type: ignore[override]
        keys = {
            action: self.keymap.keys_for(action)
            for action in ("record", "pause", "confirm", "discard", "back")
        }

        def key(action: str) -> str:
            names = keys[action]
            return (
                names[0].upper()
                if names and len(names[0]) <= 2
                else (names[0].title() if names else "?")
            )

        drive = (
            [("Click", "move to a neighbour cell")]
            if self.controller.takes_clicks
            else [("Arrows", "steer / throttle / brake"), ("G", "gear")]
        )
        return [
            *drive,
            (key("record"), "record"),
            (key("pause"), "pause"),
            (key("confirm"), "stop & save"),
            (key("discard"), "discard"),
            (key("back"), "back"),
        ]

    def cell_position(self, row: int, col: int) -> tuple[int, int] | None:
        """Pixel centre of a grid cell (for scripted clicks)."""
        if not self.controller.takes_clicks:
            return None
        return self.view.camera.cell_center(row, col)

    # --- input -------------------------------------------------------------------------------

    def on_widget(self, name: str, event: Any) -> Transition | None:
        button_for = {
            "record.start": "record",
            "record.pause": "pause",
            "record.save": "confirm",
            "record.discard": "discard",
            "record.back": "back",
        }
        if name in button_for:
            self.scene_buttons.add(button_for[name])
        elif name == "record.calibrate":
            return self._calibrate()
        return None

    def on_key(self, key: int, event: Any) -> Transition | None:
        name = pygame.key.name(key)
        actions = self.keymap.actions_for(name)
        if self.summary is not None and ("confirm" in actions or "back" in actions):
            self.dismiss_summary()  # Enter and Esc close the summary, and do nothing else
            return None
        for action in actions:
            if action in ("record", "pause", "confirm", "discard", "back"):
                self.scene_buttons.add(action)
        if key == pygame.K_c and self.source.name.startswith("wheel"):
            return self._calibrate()
        self.pending.append(event)
        return None

    def on_event(self, event: Any) -> Transition | None:
        if event.type == pygame.MOUSEMOTION:
            self.pointer = event.pos
        if event.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP):
            if not self.view.camera.viewport.collidepoint(event.pos):
                return None
            if self.summary is not None:
                if event.type == pygame.MOUSEBUTTONDOWN:
                    self.dismiss_summary()  # a click closes it; it is no move
                return None
            self.pending.append(event)
            return None
        self.pending.append(event)
        return None

    def _calibrate(self) -> Transition | None:
        from peg_studio.ui.calibrate import CalibrationScene

        self.recording.hold()
        return Push(CalibrationScene(self.source, self.adapter))

    # --- the recording -----------------------------------------------------------------------

    def update(self, dt: float) -> Transition | None:
        recording = self.recording
        if recording.starting:
            return None  # events wait in `pending` until the take's file is open
        events, self.pending = self.adapter.process(self.pending), []
        recording.handle(events)
        buttons, self.scene_buttons = self.scene_buttons, set()
        pressed = recording.tick(buttons)
        self.context.seed = recording.seed
        self._update_buttons()
        if "back" in pressed:
            return self._back()
        return None

    def _back(self) -> Transition:
        return self._ask_before_leaving("back") or Pop()

    def close_requested(self) -> Transition | None:
        return self._ask_before_leaving("quit")

    def _ask_before_leaving(self, then: str) -> Transition | None:
        """A take still recording is paused and the person asked: Save, Discard or Cancel."""
        if not self.recording.active:
            return None
        self.recording.hold()
        self.after_dialog = then
        return Push(
            QuestionDialog(
                "Save before leaving?",
                "This take is not saved yet; it is paused while you choose. Save it, "
                "discard it, or Cancel to stay with it (it stays paused until you resume).",
                (Choice("save", "Save", "return"), Choice("discard", "Discard", "d"), CANCEL),
            )
        )

    def resume(self, result: object = None) -> None:
        then, self.after_dialog = self.after_dialog, None
        if then is None or result == CANCEL.answer:
            return
        if self.recording.active:
            (self.recording.stop if result == "save" else self.recording.discard)()
        self.leaving = Pop() if then == "back" else Quit()

    def pause(self) -> None:
        self.recording.hold()

    def exit(self) -> None:
        self.cancel_jobs("summary_job")  # nobody waits for the summary's score any more
        try:
            self.recording.close()  # the files must be complete before Home reads them
        except PegError as error:
            describe_failure(error, "closing the recording")

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        self.view.advance(elapsed)
        self.recording.advance(elapsed)
        failure = self.recording.poll()
        self.context.seed = self.recording.seed
        self._update_buttons()
        self._watch_margins(elapsed)
        self._score_summary()
        if failure is not None:
            return Push(FailureDialog(failure))
        return self.leaving

    def _watch_margins(self, elapsed: float) -> None:
        """Colour the bands by the margin left; flash the world when a hard spec breaks."""
        margins = tuple(
            margin_of(
                self.recording.monitor.values[self.task.spec_names.index(band.spec)],
                self.band_scales[band.spec],
            )
            for band in self.bands
        )
        overlay = self.view.overlay
        changed = overlay is None or overlay.bands is not self.bands or overlay.margins != margins
        if changed and not self.stale_view:  # the summary keeps the last take's colours
            self.view.overlay = BandOverlay(self.bands, margins)
        broken = len(self.recording.violations)
        if broken < self.flashed:
            self.flashed = 0  # a new take
        if broken > self.flashed:
            self.flashed = broken
            self.flash_left = FLASH_S
        self.flash_left = max(self.flash_left - elapsed, 0.0)

    def _score_summary(self) -> None:
        """Read the task's sessions as Home does once a take ended, for its score and rank."""
        end = self.recording.last_end
        if end is not None and end is not self.scored:
            self.scored, self.summary_entry = end, None
            if end.session.outcome != "discarded":
                self.summary_job = start_loading(self.context, self.task)
        for _, job in self.ended_jobs("summary_job"):
            if job.failure is not None or self.scored is None:
                continue
            target = self.scored.session.path.resolve()
            catalog = job.result
            self.summary_entry = next(
                (entry for entry in catalog.entries if entry.path.resolve() == target), None
            )
            self.summary_count = sum(entry.rank is not None for entry in catalog.entries)

    # --- drawing -----------------------------------------------------------------------------

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(surface, f"Record · {self.task.name}", self.task.description)
        blend = (
            self.view.move_progress
            if self.world.turn_based
            else (alpha if self.recording.status is TakeState.RECORDING else 1.0)
        )
        self.view.draw(surface, blend)
        summary = self.summary
        if self.controller.takes_clicks and summary is None:
            self._draw_grid_targets(surface)
        self._draw_alarm(surface)
        self._draw_hud(surface)
        self._draw_strip(surface)
        if summary is not None:
            self._draw_summary(surface, summary)
        self._draw_side(surface)

    def _draw_grid_targets(self, surface: pygame.Surface) -> None:
        unwrapped = self.env.unwrapped
        camera = self.view.camera
        if not self._awaiting_moves() or unwrapped.is_terminal(unwrapped.state):
            return
        row, col = unwrapped.state_to_cell(unwrapped.state)
        hovered = camera.cell_at(*self.pointer)
        size = max(round(camera.scale), 1)
        for d_row, d_col in ((0, -1), (1, 0), (0, 1), (-1, 0)):
            cell = (row + d_row, col + d_col)
            if not (0 <= cell[0] < unwrapped.nrow and 0 <= cell[1] < unwrapped.ncol):
                continue
            x, y = camera.to_screen(cell[1], cell[0])
            rect = pygame.Rect(round(x), round(y), size, size).inflate(-4, -4)
            width = 4 if cell == hovered else 2
            pygame.draw.rect(surface, theme.ACCENT, rect, width=width, border_radius=4)

    def _awaiting_moves(self) -> bool:
        """A move now starts a take or steps the one recording."""
        recording = self.recording
        return recording.ready or recording.status is TakeState.RECORDING

    def _state_label(self) -> tuple[str, theme.Colour]:
        """The HUD's state: the take's, or how the last one ended (a crash is not green)."""
        recording = self.recording
        if recording.starting:
            return STARTING_LABEL
        if recording.saving:
            return ("SAVING", theme.TEXT_DIM)
        if recording.ready:
            summary = self.summary
            return outcome_label(summary) if summary is not None else STATE_LABELS[TakeState.READY]
        return STATE_LABELS[recording.status]

    def _draw_alarm(self, surface: pygame.Surface) -> None:
        """The world flashes when a hard spec breaks and stays framed in red until the take ends."""
        viewport = self.view.camera.viewport
        if self.flash_left > 0:
            phase = (1 - self.flash_left / FLASH_S) * FLASH_PULSES
            strength = 0.5 * (1 + math.cos(2 * math.pi * phase)) * self.flash_left / FLASH_S
            veil = pygame.Surface(viewport.size, pygame.SRCALPHA)
            veil.fill((*theme.BAD, round(FLASH_OPACITY * strength)))
            surface.blit(veil, viewport)
        if self._shown_violations():
            pygame.draw.rect(surface, theme.BAD, viewport, width=4)

    def _shown_violations(self) -> tuple[Any, ...]:
        """The hard specs broken by the take on screen (recording, or ended and summarised)."""
        summary = self.summary
        if summary is not None:
            return summary.violations
        return tuple(self.recording.violations)

    def _draw_hud(self, surface: pygame.Surface) -> None:
        recording = self.recording
        label, colour = self._state_label()
        box = self.hud
        pygame.draw.rect(surface, theme.PANEL, box, border_radius=6)
        pygame.draw.rect(surface, theme.BORDER, box, width=1, border_radius=6)
        dot = (box.x + 18, box.centery)
        if recording.status is TakeState.RECORDING and not recording.saving:
            pygame.draw.circle(surface, colour, dot, 7)
        else:
            pygame.draw.circle(surface, colour, dot, 7, width=2)
        state = theme.draw_text(
            surface,
            label,
            (box.x + 32, box.centery),
            size=theme.FONT_HEADING,
            colour=colour,
            bold=True,
            anchor="midleft",
        )
        shown = not recording.ready or self.summary is not None  # else the next take's zero
        seconds, steps = (recording.elapsed_s, recording.steps) if shown else (0.0, 0)
        right = theme.draw_text(
            surface,
            f"{seconds:6.1f} s   ·   {steps} steps",
            (state.right + 24, box.centery),
            size=theme.FONT_BODY,
            anchor="midleft",
            cache=False,  # a new count every step
        ).right
        alert = self._alert()
        if alert is not None:
            text, tone = alert
            right = draw_chip(surface, text, (right + 16, box.centery), tone).right
        _, message = recording.banners()
        status = message or f"{self.source.name}: {self.source.warning or 'input ok'}"
        room = box.right - 12 - (right + 24)  # a long device name must not cover the state
        theme.draw_text(
            surface,
            fit_text(status, room, theme.FONT_SMALL),
            (box.right - 12, box.centery),
            size=theme.FONT_SMALL,
            colour=theme.WARN if self.source.warning and not message else theme.TEXT_DIM,
            anchor="midright",
        )

    def _alert(self) -> tuple[str, theme.Colour] | None:
        """The HUD's alert: the first broken hard spec and when, else one close to breaking."""
        violations = self._shown_violations()
        if violations:
            first = violations[0]
            more = f" (+{len(violations) - 1} more)" if len(violations) > 1 else ""
            return f"BROKEN: {first.spec} at {_moment(first)}{more}", theme.BAD
        if not self.recording.active:
            return None
        for band in self.bands:
            value = self.recording.monitor.values[self.task.spec_names.index(band.spec)]
            if margin_of(value, self.band_scales[band.spec]) is Margin.WARNING:
                return f"CLOSE: {band.spec} {_format_rho(value or 0.0)}", theme.WARN
        return None

    def start_hint(self) -> str:
        """What starts a take, as the strip under the world says before each one."""
        record = self.keymap.keys_for("record")
        key = record[0].upper() if record else "the record button"
        if self.controller.takes_clicks:
            return f"Click a highlighted cell, press an arrow key or {key} to start recording"
        throttle = self.keymap.keys_for("throttle")
        pedal = f" ({throttle[0].title()})" if throttle else ""
        return f"Press the throttle{pedal} or {key} to start recording"

    def strip_message(self) -> tuple[str, theme.Colour] | None:
        """The strip under the world: a standing warning, else the start hint while ready."""
        warning, _ = self.banners()[0]
        if warning:
            return warning, theme.WARN
        if self.recording.ready and self.summary is None:
            return self.start_hint(), theme.TEXT
        return None

    def strip_layout(self) -> tuple[pygame.Rect, pygame.Rect, str, theme.Colour] | None:
        """(plate, text rect, text, tone) of the strip's message, or None when it has none."""
        shown = self.strip_message()
        if shown is None:
            return None
        text, tone = shown
        text = fit_text(text, self.strip.width - 24, theme.FONT_BODY)
        area = pygame.Rect((0, 0), theme.font(theme.FONT_BODY).size(text))
        area.center = self.strip.center
        return area.inflate(24, 12), area, text, tone

    def _draw_strip(self, surface: pygame.Surface) -> None:
        layout = self.strip_layout()
        if layout is None:
            return
        plate, area, text, tone = layout
        pygame.draw.rect(surface, PLATE, plate, border_radius=6)
        pygame.draw.rect(surface, tone, plate, width=1, border_radius=6)
        surface.blit(theme.text_surface(text, theme.FONT_BODY, tone), area)

    def banners(self) -> tuple[tuple[str, Any], tuple[str, Any]]:
        """(standing warning, passing notice) with their tones: the first in the strip under
        the world, the second in the HUD."""
        warning, message = self.recording.banners()
        return (warning, theme.WARN), (message, theme.TEXT)

    def summary_lines(self, end: TakeEnd) -> list[tuple[str, theme.Colour, bool]]:
        """The summary's lines (text, colour, bold) under its title, top to bottom."""
        session = end.session
        lines: list[tuple[str, theme.Colour, bool]] = []
        for violation in end.violations:
            lines.append((f"{violation.spec} broken at {_moment(violation)}", theme.BAD, True))
        ended = f"Ended after {session.steps} steps: {ENDED_TEXT[end.ended_by]}"
        lines.append((ended, theme.TEXT, False))
        entry = self.summary_entry
        robustness = entry.robustness if entry is not None else {}
        for spec, live in zip(self.task.specs, end.values, strict=True):
            value = robustness.get(spec.name, live)
            if value is None:
                verdict, tone = "not seen", theme.TEXT_DIM
            else:
                verdict = "satisfied" if value >= 0 else "violated"
                tone = theme.robustness_colour(value)
            hard = " (hard)" if spec.hard else ""
            shown = "–" if value is None else _format_rho(value)
            lines.append((f"{spec.name}{hard}: {verdict}, robustness {shown}", tone, False))
            explanation = self.explanations(end).get(spec.name)
            if value is not None and value < 0 and explanation is not None:
                why = f"    {explanation.when()}: {explanation.reason()}"
                lines.append((why, theme.TEXT_DIM, False))
        weights = "the task's manual DAG" if self.task.manual_dag else "uniform weights"
        if session.outcome == "discarded":
            lines.append(("Not scored: discarded takes do not count", theme.TEXT_DIM, False))
        elif self.summary_job is not None:
            lines.append(("Score: reading the task's sessions…", theme.TEXT_DIM, False))
        elif entry is None or entry.score is None:
            lines.append(("Not scored with the task's sessions", theme.TEXT_DIM, False))
        else:
            lines.append((f"Score {entry.score:+.3f} (weights: {weights})", theme.TEXT, True))
            rank = (
                f"Rank {entry.rank} of {self.summary_count} sessions of {self.task.name}"
                if entry.rank is not None
                else "Not ranked"
            )
            lines.append((rank, theme.TEXT, False))
        lines.append((f"File: {session.path.name}", theme.TEXT_DIM, False))
        return lines

    def explanations(self, end: TakeEnd) -> dict[str, Any]:
        """Each spec's deciding comparison and moment over the take (`stl.explain`), worked
        out once per take: the summary is drawn every frame."""
        if self._explained is None or self._explained[0] is not end:
            from peg_studio import stl

            session = end.session
            explained = {}
            for spec in self.task.specs:
                try:
                    explained[spec.name] = stl.explain(
                        spec.parsed, session.signals, params=session.params, dt=session.dt
                    )
                except PegError:  # a missing or undefined signal: the line shows the value only
                    continue
            self._explained = (end, explained)
        return self._explained[1]

    def summary_layout(
        self, end: TakeEnd
    ) -> tuple[pygame.Rect, list[tuple[pygame.Rect, str, theme.Colour, bool]]]:
        """The summary's plate, centred on the world, and each line's rect, text and look."""
        viewport = self.view.camera.viewport
        lines = self.summary_lines(end)
        width = min(SUMMARY_WIDTH, viewport.width - 24)
        plate = pygame.Rect(0, 0, width, 56 + 24 * len(lines) + 40)
        plate.center = viewport.center
        placed = []
        for index, (text, colour, bold) in enumerate(lines):
            text = fit_text(text, width - 36, theme.FONT_BODY, bold)
            area = pygame.Rect(
                (plate.x + 18, plate.y + 52 + 24 * index),
                theme.font(theme.FONT_BODY, bold=bold).size(text),
            )
            placed.append((area, text, colour, bold))
        return plate, placed

    def _draw_summary(self, surface: pygame.Surface, end: TakeEnd) -> None:
        title, tone = outcome_label(end)
        plate, lines = self.summary_layout(end)
        pygame.draw.rect(surface, PLATE, plate, border_radius=8)
        pygame.draw.rect(surface, tone, plate, width=2, border_radius=8)
        theme.draw_text(
            surface,
            title,
            (plate.x + 18, plate.y + 14),
            size=theme.FONT_HEADING,
            colour=tone,
            bold=True,
        )
        for area, text, colour, bold in lines:
            surface.blit(theme.text_surface(text, theme.FONT_BODY, colour, bold), area)
        y = plate.bottom - 40
        pygame.draw.line(surface, theme.BORDER, (plate.x + 12, y + 6), (plate.right - 12, y + 6))
        theme.draw_text(
            surface,
            fit_text(self.summary_footer(), plate.width - 36, theme.FONT_SMALL),
            (plate.centerx, y + 22),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            anchor="center",
        )

    def summary_footer(self) -> str:
        record = self.keymap.keys_for("record")
        key = record[0].upper() if record else "Record"
        move = "an arrow key" if self.controller.takes_clicks else "the throttle"
        return f"Enter, Esc or a click: close  ·  {key} or {move}: next take"

    def _draw_side(self, surface: pygame.Surface) -> None:
        inner = theme.draw_panel(surface, self.side, title="Specifications")
        y = inner.y
        summary = self.summary  # its take's last values, not the next take's start
        values = summary.values if summary is not None else self.recording.monitor.values
        for spec, value in zip(self.task.specs, values, strict=True):
            colour = theme.TEXT_DIM if value is None else theme.robustness_colour(value)
            pygame.draw.circle(surface, colour, (inner.x + 7, y + 11), 6)
            theme.draw_text(surface, spec.name, (inner.x + 20, y), size=theme.FONT_BODY, bold=True)
            if spec.hard:
                theme.draw_text(
                    surface,
                    "HARD",
                    (inner.right, y + 2),
                    size=theme.FONT_SMALL - 2,
                    colour=theme.BAD,
                    bold=True,
                    anchor="topright",
                )
            text = "–" if value is None else _format_rho(value)
            theme.draw_text(
                surface,
                text,
                (inner.right - 44, y + 2),
                size=theme.FONT_SMALL,
                colour=colour,
                anchor="topright",
                cache=False,  # a live value
            )
            bar = pygame.Rect(inner.x + 20, y + 26, inner.width - 20, 6)
            normalised = (
                0.0
                if value is None
                else math.tanh(value / spec.scale)
                if math.isfinite(value)
                else math.copysign(1.0, value)
            )
            draw_centred_bar(surface, bar, normalised, colour)
            theme.draw_text(
                surface,
                spec.formula,
                (inner.x + 20, y + 36),
                size=theme.FONT_SMALL - 1,
                colour=theme.TEXT_DIM,
            )
            band = next((band for band in self.bands if band.spec == spec.name), None)
            if band is not None:
                margin = (
                    self.view.overlay.margins[self.bands.index(band)]
                    if (self.view.overlay is not None and self.view.overlay.bands is self.bands)
                    else Margin.CLEAR
                )
                swatch = pygame.Rect(inner.x + 20, y + 58, 12, 10)
                pygame.draw.rect(surface, BAND_STYLES[margin][0], swatch, border_radius=2)
                theme.draw_text(
                    surface,
                    fit_text(f"shown: {band.description}", inner.width - 40, theme.FONT_SMALL - 1),
                    (inner.x + 38, y + 55),
                    size=theme.FONT_SMALL - 1,
                    colour=theme.TEXT_DIM,
                )
                y += 18
            y += 62
        y += 4
        theme.draw_text(
            surface, "Device", (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM, bold=True
        )
        theme.draw_text(
            surface,
            fit_text(self.source.name, inner.right - (inner.x + 80), theme.FONT_SMALL),
            (inner.x + 80, y),
            size=theme.FONT_SMALL,
        )
        y += 22
        theme.draw_text(
            surface,
            "Operator",
            (inner.x, y),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
        )
        theme.draw_text(
            surface,
            fit_text(self.recording.operator, inner.right - (inner.x + 80), theme.FONT_SMALL),
            (inner.x + 80, y),
            size=theme.FONT_SMALL,
        )
        y += 30
        if self.controller.steers:
            self._draw_controls(surface, inner, y)

    def _draw_controls(self, surface: pygame.Surface, inner: pygame.Rect, y: int) -> None:
        control = self.recording.control
        steering = control.steering if control is not None else 0.0
        throttle = control.throttle if control is not None else 0.0
        brake = control.brake if control is not None else 0.0
        gear = control.gear if control is not None else 1
        rows = (("Steering", None), ("Throttle", throttle), ("Brake", brake))
        for label, value in rows:
            theme.draw_text(
                surface, label, (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM
            )
            bar = pygame.Rect(inner.x + 76, y + 4, inner.width - 120, 12)
            if value is None:
                draw_centred_bar(surface, bar, steering)
            else:
                draw_bar(surface, bar, value, theme.GOOD if label == "Throttle" else theme.BAD)
            y += 22
        theme.draw_text(surface, "Gear", (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM)
        theme.draw_text(
            surface,
            "D (forward)" if gear > 0 else "R (reverse)",
            (inner.x + 76, y),
            size=theme.FONT_SMALL,
            bold=True,
        )
        readings = getattr(self.env.unwrapped, "hud_readings", None)
        if readings is not None:  # the world says what its driver should see, in its units
            for label, text in readings():
                y += 22
                theme.draw_text(
                    surface, label, (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM
                )
                theme.draw_text(
                    surface, text, (inner.x + 76, y), size=theme.FONT_SMALL, bold=True, cache=False
                )
            return
        speed = self.recording.info.get("signals", {}).get("v")
        if speed is not None:
            theme.draw_text(
                surface,
                f"{speed:5.2f} m/s",
                (inner.right, y),
                size=theme.FONT_SMALL,
                anchor="topright",
                cache=False,
            )


def outcome_label(end: TakeEnd) -> tuple[str, theme.Colour]:
    """How a take ended, in a word or two and the colour that says it."""
    outcome = end.session.outcome
    if outcome == "discarded":
        return "DISCARDED", theme.TEXT_DIM
    if outcome == "hard_violation":
        return "HARD VIOLATION", theme.BAD
    if outcome == "goal_reached":
        return "GOAL REACHED", theme.GOOD
    if end.ended_by == "operator":
        return "STOPPED · INCOMPLETE", theme.WARN
    if end.ended_by == "time_limit":
        return "TIME LIMIT", theme.WARN
    return "ENDED", theme.WARN


def draw_chip(
    surface: pygame.Surface, text: str, midleft: tuple[int, int], tone: theme.Colour
) -> pygame.Rect:
    """Bold dark text on a plate of `tone`: an alert that reads at 4.5:1 on any background."""
    rendered = theme.text_surface(text, theme.FONT_BODY, PLATE, True)
    chip = rendered.get_rect(midleft=midleft).inflate(14, 8)
    chip.midleft = midleft
    pygame.draw.rect(surface, tone, chip, border_radius=5)
    surface.blit(rendered, rendered.get_rect(center=chip.center))
    return chip


def _moment(violation: Violation) -> str:
    """When a violation happened: the take's seconds and its step."""
    return f"{violation.seconds:.1f} s (step {violation.step})"


def _operator(source_name: str, operator: str) -> str:
    """Who demonstrates: a synthetic demonstrator is always labelled as such."""
    if source_name.startswith("synthetic:"):
        return source_name
    return operator


def _format_rho(value: float) -> str:
    if math.isinf(value):
        return "+inf" if value > 0 else "-inf"
    return f"{value:+.2f}"
