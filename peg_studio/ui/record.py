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
"""

from __future__ import annotations

import math
from typing import Any

import pygame

from peg_studio.errors import PegError
from peg_studio.session.take import TakeState
from peg_studio.ui import theme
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
from peg_studio.ui.world_view import WorldView
from peg_studio.worlds import world_of

SIDE_WIDTH = 340
HUD_HEIGHT = 46

STARTING_LABEL = ("STARTING", theme.WARN)
STATE_LABELS = {
    TakeState.READY: ("READY", theme.TEXT_DIM),
    TakeState.RECORDING: ("REC", theme.BAD),
    TakeState.PAUSED: ("PAUSED", theme.WARN),
    TakeState.DEVICE_LOST: ("PAUSED", theme.WARN),
    TakeState.EPISODE_OVER: ("ENDED", theme.TEXT_DIM),
    TakeState.SAVED: ("SAVED", theme.GOOD),
    TakeState.DISCARDED: ("DISCARDED", theme.TEXT_DIM),
}


class RecordScene(GuiScene):
    name = "record"

    def enter(self, context: Any) -> None:
        from peg_studio.input import open_source
        from peg_studio.input.keymap import load_keymap
        from peg_studio.input.pygame_events import EventAdapter
        from peg_studio.recording import Recording
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.world = world_of(self.task)
        env = self.task.make_env(seed=context.seed)
        self.keymap = load_keymap()
        source = open_source(context.input_spec, task=self.task, env=env, seed=context.seed)
        self.controller = source.controller
        self.recording = Recording(
            self.task,
            env,
            source,
            context.sessions_dir / self.task.name,
            seed=context.seed,
            operator=_operator(source.name, context.operator),
            background=self._in_background,
            on_env_change=self._env_changed,
        )
        self.view = WorldView(env)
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

    @property
    def env(self) -> Any:
        return self.recording.env

    @property
    def source(self) -> Any:
        return self.recording.source

    def _in_background(self, doing: str, work: Any) -> Any:
        return self.context.jobs.start_thread("take", doing, lambda progress: work())

    def _env_changed(self, reset: bool) -> None:
        if reset:
            self.view.trail.clear()
        self.view.snapshot(continuous=not reset)

    # --- layout ------------------------------------------------------------------------------

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        world = pygame.Rect(
            theme.PADDING,
            theme.HEADER_HEIGHT + theme.PADDING + HUD_HEIGHT,
            width - SIDE_WIDTH - 3 * theme.PADDING,
            height - theme.HEADER_HEIGHT - 2 * theme.PADDING - 30 - HUD_HEIGHT,
        )
        self.view.layout(world)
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
        for action in self.keymap.actions_for(name):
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
            if self.view.camera.viewport.collidepoint(event.pos):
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
        if failure is not None:
            return Push(FailureDialog(failure))
        return self.leaving

    # --- drawing -----------------------------------------------------------------------------

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(surface, f"Record · {self.task.name}", self.task.description)
        blend = (
            self.view.move_progress
            if self.world.turn_based
            else (alpha if self.recording.status is TakeState.RECORDING else 1.0)
        )
        self.view.draw(surface, blend)
        if self.controller.takes_clicks:
            self._draw_grid_targets(surface)
        self._draw_hud(surface)
        self._draw_side(surface)

    def _draw_grid_targets(self, surface: pygame.Surface) -> None:
        unwrapped = self.env.unwrapped
        camera = self.view.camera
        recording = self.recording
        if (
            recording.starting
            or recording.status not in (TakeState.READY, TakeState.RECORDING)
            or unwrapped.is_terminal(unwrapped.state)
        ):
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

    def _draw_hud(self, surface: pygame.Surface) -> None:
        viewport = self.view.camera.viewport
        recording = self.recording
        label, colour = STARTING_LABEL if recording.starting else STATE_LABELS[recording.status]
        box = self.hud
        pygame.draw.rect(surface, theme.PANEL, box, border_radius=6)
        pygame.draw.rect(surface, theme.BORDER, box, width=1, border_radius=6)
        dot = (box.x + 18, box.centery)
        if recording.status is TakeState.RECORDING:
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
        counts = theme.draw_text(
            surface,
            f"{recording.elapsed_s:6.1f} s   ·   {recording.steps} steps",
            (state.right + 24, box.centery),
            size=theme.FONT_BODY,
            anchor="midleft",
            cache=False,  # a new count every step
        )
        status = self.source.warning or "input ok"
        room = box.right - 12 - (counts.right + 24)  # a long device name must not cover the state
        theme.draw_text(
            surface,
            fit_text(f"{self.source.name}: {status}", room, theme.FONT_SMALL),
            (box.right - 12, box.centery),
            size=theme.FONT_SMALL,
            colour=theme.WARN if self.source.warning else theme.TEXT_DIM,
            anchor="midright",
        )
        if recording.status is TakeState.READY and not recording.starting:
            tip = (
                "Click a highlighted cell to start recording"
                if self.controller.takes_clicks
                else "Press the throttle (Up) or F5 to start recording"
            )
            theme.draw_text(
                surface,
                tip,
                (viewport.centerx, viewport.bottom - 24),
                size=theme.FONT_BODY,
                colour=theme.TEXT,
                anchor="center",
            )
        for offset, (text, tone) in enumerate(self.banners()):
            if text:
                rendered = theme.text_surface(text, theme.FONT_BODY, tone)
                banner = rendered.get_rect(
                    midbottom=(viewport.centerx, viewport.bottom - 56 - offset * 40)
                ).inflate(20, 10)
                pygame.draw.rect(surface, theme.PANEL, banner, border_radius=6)
                pygame.draw.rect(surface, tone, banner, width=1, border_radius=6)
                surface.blit(rendered, rendered.get_rect(center=banner.center))

    def banners(self) -> tuple[tuple[str, Any], tuple[str, Any]]:
        """(standing warning, passing notice) over the world, with their tones."""
        warning, message = self.recording.banners()
        return (warning, theme.WARN), (message, theme.TEXT)

    def _draw_side(self, surface: pygame.Surface) -> None:
        inner = theme.draw_panel(surface, self.side, title="Specifications")
        y = inner.y
        for spec, value in zip(self.task.specs, self.recording.monitor.values, strict=True):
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


def _operator(source_name: str, operator: str) -> str:
    """Who demonstrates: a synthetic demonstrator is always labelled as such."""
    if source_name.startswith("synthetic:"):
        return source_name
    return operator


def _format_rho(value: float) -> str:
    if math.isinf(value):
        return "+inf" if value > 0 else "-inf"
    return f"{value:+.2f}"
