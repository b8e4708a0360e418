"""Record: the world drawn large, a HUD, the live specification panel, and recording controls.

The scene steps the env at its own rate (grid: one step per click; car: the
env's control period) through the input layer: pygame events go through the
one event adapter to the chosen `InputSource`, whose frames are recorded by
the session layer's `SessionRecorder`. Each specification has a
`PrefixMonitor` updated once per step, and the trail is drawn incrementally,
so a frame costs the same after an hour of driving as after a minute. Memory
grows by a few hundred bytes per step: the recorder keeps its columns as flat
arrays of numbers, the trail layer its points likewise, and values that change
every step are rendered uncached (bench/bench_record_memory.py measures it).
"""

from __future__ import annotations

import enum
import logging
import math
from typing import Any

import pygame

from peg_studio.errors import PegError
from peg_studio.ui import theme
from peg_studio.ui.dialogs import ConfirmDialog, FailureDialog
from peg_studio.ui.failures import describe_failure
from peg_studio.ui.scenes import Pop, Push, Transition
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

_log = logging.getLogger(__name__)

SIDE_WIDTH = 340
HUD_HEIGHT = 46
NOTICE_S = 4.0


class TakeState(enum.Enum):
    READY = "ready"
    STARTING = "starting"
    RECORDING = "recording"
    PAUSED = "paused"
    SAVED = "saved"
    DISCARDED = "discarded"


STATE_LABELS = {
    TakeState.READY: ("READY", theme.TEXT_DIM),
    TakeState.STARTING: ("STARTING", theme.WARN),
    TakeState.RECORDING: ("REC", theme.BAD),
    TakeState.PAUSED: ("PAUSED", theme.WARN),
    TakeState.SAVED: ("SAVED", theme.GOOD),
    TakeState.DISCARDED: ("DISCARDED", theme.TEXT_DIM),
}


class SpecMonitors:
    """One live prefix monitor per specification of the task; O(1) per step each."""

    def __init__(self, task: Any, params: Any, dt: float | None = None) -> None:
        from peg_studio.stl import PrefixMonitor

        self.dt = dt
        self.specs = task.specs
        self.formulas = [spec.parsed for spec in task.specs]  # parsed once, not per take
        self.params = dict(params or {})
        self._monitor_class = PrefixMonitor
        self.reset(self.params)

    def reset(self, params: Any) -> None:
        self.params = dict(params or {})
        self.monitors = [
            self._monitor_class(formula, params=self.params, dt=self.dt)
            for formula in self.formulas
        ]
        self.values: list[float | None] = [None] * len(self.specs)

    def update(self, signals: Any) -> None:
        self.values = [monitor.update(signals) for monitor in self.monitors]


def open_take(
    folder: Any, task: Any, env: Any, seed: int, operator: str, device: str, *, progress: Any = None
) -> Any:
    """Create a take's session file and reset the env with its seed (run in a job thread)."""
    from peg_studio.session import SessionRecorder

    return SessionRecorder.create(
        folder, task=task, env=env, seed=seed, operator=operator, input_device=device
    )


def close_take(recorder: Any, discard: bool, why: str, *, progress: Any = None) -> str:
    """Close a finished take's file (run in a job thread); returns the message to show."""
    if discard:
        session = recorder.discard()
        return f"Discarded: {session.path.name} (kept, marked discarded)"
    if recorder.paused:
        recorder.resume()
    session = recorder.close()
    return f"Saved {session.path.name}: {session.outcome.replace('_', ' ')} ({why})"


class RecordScene(GuiScene):
    name = "record"

    def enter(self, context: Any) -> None:
        from peg_studio.input import open_source
        from peg_studio.input.keymap import load_keymap
        from peg_studio.input.pygame_events import EventAdapter
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.kind = world_of(self.task).name
        self.env = self.task.make_env(seed=context.seed)
        self.observation, self.info = self.env.reset(seed=context.seed)
        self.view = WorldView(self.env)
        self.step_seconds = getattr(self.env.unwrapped, "step_seconds", None)
        self.step_dt = self.step_seconds if self.kind == "car" and self.step_seconds else 1 / 60
        self.keymap = load_keymap()
        self.source = open_source(
            context.input_spec, task=self.task, env=self.env, seed=context.seed
        )
        self.source.reset(self.observation, self.info)
        backend = getattr(context, "joystick_backend", None)
        self.adapter = EventAdapter(
            backend, screen_to_world=lambda pos: self.view.camera.to_world(*pos)
        )
        self.monitors = SpecMonitors(self.task, self.info.get("params"), self.step_seconds)
        self.monitors.update(self.info["signals"])
        self.recorder = None
        self.state = TakeState.READY
        self.pending: list[Any] = [  # devices plugged in before this screen opened
            pygame.event.Event(pygame.JOYDEVICEADDED, device_index=index)
            for index in range(pygame.joystick.get_count())
        ]
        self.scene_buttons: set[str] = set()
        self.control = None
        self.notice = ""
        self.notice_left = 0.0
        self.paused_by_device = False
        self.last_path = None
        self.last_steps = 0
        self.closing: list[Any] = []
        self.take_seconds = 0.0
        self.starting: Any = None
        self.first_frame: Any = None
        self.pointer = (-1, -1)
        self.after_dialog: str | None = None
        super().enter(context)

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
        self._update_buttons()

    def _update_buttons(self) -> None:
        active = self.state in (TakeState.RECORDING, TakeState.PAUSED)
        for name, enabled in (
            ("record.start", not active and self.state is not TakeState.STARTING),
            ("record.pause", active),
            ("record.save", active),
            ("record.discard", active),
        ):
            element = self.named.get(name)
            if element is not None:
                element.enable() if enabled else element.disable()
        pause = self.named.get("record.pause")
        if pause is not None:
            pause.set_text("Resume" if self.state is TakeState.PAUSED else "Pause")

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
            if self.kind == "grid"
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
        if self.kind != "grid":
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

        if self.state is TakeState.RECORDING:
            self._pause()
        return Push(CalibrationScene(self.source, self.adapter))

    # --- simulation --------------------------------------------------------------------------

    def update(self, dt: float) -> Transition | None:
        if self.state is TakeState.STARTING:
            return None  # events wait in `pending` until the take's file is open
        events, self.pending = self.adapter.process(self.pending), []
        for notice in self.source.handle(events):
            self._show(notice.message)
            if notice.pause and self.state is TakeState.RECORDING:
                self._pause()
                self.paused_by_device = True
            elif notice.resume and self.paused_by_device and self.state is TakeState.PAUSED:
                self._resume()
        frame = self.source.next_frame(self.observation, self.info)
        buttons = set(self.scene_buttons) | (set(frame.buttons) if frame is not None else set())
        self.scene_buttons.clear()
        if frame is not None:
            self.control = frame.control
        transition = self._apply_buttons(buttons, frame)
        if transition is not None or self.state is TakeState.STARTING:
            return transition
        if frame is None:
            if self.state in (TakeState.RECORDING, TakeState.PAUSED):
                self._save("the input finished")
            return None
        if self.state is TakeState.READY and self._wants_to_move(frame):
            self._start(first=frame)
        elif frame.has_action and self.state is TakeState.RECORDING:
            self._step(frame)
        return None

    def _wants_to_move(self, frame: Any) -> bool:
        """A first move starts the recording: a grid click, or a car control leaving rest."""
        if not frame.has_action:
            return False
        if self.kind == "grid":
            return True
        control = frame.control
        return control.throttle > 0.02 or control.brake > 0.02 or abs(control.steering) > 0.02

    def _apply_buttons(self, buttons: set[str], frame: Any = None) -> Transition | None:
        if "back" in buttons:
            if self.state in (TakeState.RECORDING, TakeState.PAUSED):
                self._pause()
                self.after_dialog = "back"
                return Push(
                    ConfirmDialog(
                        "Leave recording", "Save this recording before leaving?", "Save", "Discard"
                    )
                )
            return Pop()
        if "record" in buttons and self.state not in (TakeState.RECORDING, TakeState.PAUSED):
            self._start(first=frame if frame is not None and self._wants_to_move(frame) else None)
        elif "pause" in buttons:
            if self.state is TakeState.RECORDING:
                self._pause()
            elif self.state is TakeState.PAUSED:
                self._resume()
        elif "confirm" in buttons and self.state in (TakeState.RECORDING, TakeState.PAUSED):
            self._save("stopped")
        elif "discard" in buttons and self.state in (TakeState.RECORDING, TakeState.PAUSED):
            self._discard()
        return None

    def _start(self, first: Any = None) -> None:
        """Open a new take's file in a job thread (it syncs to disk); `first` is applied then."""
        context = self.context
        self.state = TakeState.STARTING
        self.first_frame = first if first is not None and first.has_action else None
        self.starting = context.jobs.start_thread(
            "start",
            "starting the recording",
            open_take,
            context.sessions_dir / self.task.name,
            self.task,
            self.env,
            context.seed,
            self._operator(),
            self.source.name,
        )
        self._update_buttons()

    def _operator(self) -> str:
        """Who demonstrates: a synthetic demonstrator is always labelled as such."""
        if self.source.name.startswith("synthetic:"):
            return self.source.name
        return self.context.operator or "anonymous"

    def _started(self, recorder: Any) -> None:
        self.recorder = recorder
        self.observation, self.info = recorder.last_observation, recorder.last_info
        self.source.reset(self.observation, self.info)
        self.monitors.reset(self.info.get("params"))
        self.monitors.update(self.info["signals"])
        self.view.trail.clear()
        self.view.snapshot(continuous=False)
        self.state = TakeState.RECORDING
        self.take_seconds = 0.0
        self.paused_by_device = False
        self._show(f"Recording to {recorder.path.parent}")
        self._update_buttons()
        first, self.first_frame = self.first_frame, None
        if first is not None:
            self._step(first)

    def _step(self, frame: Any) -> None:
        self.observation, _, _, _, self.info = self.recorder.step(frame.action, raw=frame.raw)
        self.monitors.update(self.info["signals"])
        self.view.snapshot()
        if self.recorder.episode_over:
            self._save("the episode ended")

    def _pause(self) -> None:
        if self.recorder is not None and self.state is TakeState.RECORDING:
            self.recorder.pause()
            self.state = TakeState.PAUSED
            self._update_buttons()

    def _resume(self) -> None:
        if self.recorder is not None and self.state is TakeState.PAUSED:
            self.recorder.resume()
            self.state = TakeState.RECORDING
            self.paused_by_device = False
            self._update_buttons()

    def _save(self, why: str) -> None:
        self._finish_take(TakeState.SAVED, why)

    def _discard(self) -> None:
        self._finish_take(TakeState.DISCARDED, "discarded")

    def _finish_take(self, state: TakeState, why: str) -> None:
        """End the take now; the file is closed (footer, fsync, cache) in a job thread."""
        recorder, self.recorder = self.recorder, None
        self.last_path = recorder.path
        self.last_steps = recorder.steps
        self.state = state
        self.context.seed += 1
        discard = state is TakeState.DISCARDED
        self.closing.append(
            self.context.jobs.start_thread(
                "save", "saving the recording", close_take, recorder, discard, why
            )
        )
        self._show(f"Saving {recorder.path.name}…")
        self._update_buttons()

    def _show(self, message: str) -> None:
        self.notice = message
        self.notice_left = NOTICE_S

    def resume(self, result: object = None) -> None:
        if self.after_dialog == "back":
            self.after_dialog = None
            if result is True:
                self._save("stopped")
            elif self.recorder is not None:
                self._discard()
            self.scene_buttons.add("back")

    def pause(self) -> None:
        self._pause()

    def exit(self) -> None:
        if self.starting is not None:
            self.starting.wait(10.0)
            if self.starting.result is not None:
                self.starting.result.discard()  # a take that never began
        for job in self.closing:  # the files must be complete before Home reads them
            job.wait(10.0)
        try:
            if self.recorder is not None:
                self.recorder.close()
        except PegError as error:
            describe_failure(error, "closing the recording")
        finally:
            self.source.close()
            self.env.close()

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        self.view.advance(elapsed)
        if self.state is TakeState.RECORDING:
            self.take_seconds += elapsed
        if self.starting is not None and not self.starting.running:
            job, self.starting = self.starting, None
            if job.failure is not None:
                self.state = TakeState.READY
                self._update_buttons()
                return Push(FailureDialog(job.failure))
            self._started(job.result)
        for job in [job for job in self.closing if not job.running]:
            self.closing.remove(job)
            if job.failure is not None:
                return Push(FailureDialog(job.failure))
            self._show(job.result)
        self.notice_left = max(self.notice_left - elapsed, 0.0)
        return None

    # --- drawing -----------------------------------------------------------------------------

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(surface, f"Record · {self.task.name}", self.task.description)
        blend = (
            self.view.move_progress
            if self.kind == "grid"
            else (alpha if self.state is TakeState.RECORDING else 1.0)
        )
        self.view.draw(surface, blend)
        if self.kind == "grid":
            self._draw_grid_targets(surface)
        self._draw_hud(surface)
        self._draw_side(surface)

    def _draw_grid_targets(self, surface: pygame.Surface) -> None:
        unwrapped = self.env.unwrapped
        camera = self.view.camera
        if self.state not in (TakeState.READY, TakeState.RECORDING) or unwrapped.is_terminal(
            unwrapped.state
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
        label, colour = STATE_LABELS[self.state]
        steps = self.recorder.steps if self.recorder is not None else self.last_steps
        if self.kind == "car" and self.step_seconds:
            elapsed = f"{steps * self.step_seconds:6.1f} s"
        else:  # turn-based: the person's time, since the take started
            elapsed = f"{self.take_seconds:6.1f} s"
        box = self.hud
        pygame.draw.rect(surface, theme.PANEL, box, border_radius=6)
        pygame.draw.rect(surface, theme.BORDER, box, width=1, border_radius=6)
        dot = (box.x + 18, box.centery)
        if self.state is TakeState.RECORDING:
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
            f"{elapsed}   ·   {steps} steps",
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
        if self.state is TakeState.READY:
            tip = (
                "Click a highlighted cell to start recording"
                if self.kind == "grid"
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
        """(standing warning, passing notice) over the world; "" where there is none.

        A device lost mid-take keeps saying so after its notice fades, once: the
        source's own warning says it when it has one.
        """
        warning = self.source.warning
        message = self.notice if self.notice_left > 0 else ""
        if self.paused_by_device and not message and not warning:
            message = "Input device lost: recording paused. Plug it back in to resume."
        return (warning, theme.WARN), (message, theme.TEXT)

    def _draw_side(self, surface: pygame.Surface) -> None:
        inner = theme.draw_panel(surface, self.side, title="Specifications")
        y = inner.y
        for spec, value in zip(self.task.specs, self.monitors.values, strict=True):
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
            fit_text(self._operator(), inner.right - (inner.x + 80), theme.FONT_SMALL),
            (inner.x + 80, y),
            size=theme.FONT_SMALL,
        )
        y += 30
        if self.kind == "car":
            self._draw_controls(surface, inner, y)

    def _draw_controls(self, surface: pygame.Surface, inner: pygame.Rect, y: int) -> None:
        control = self.control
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
        speed = self.info.get("signals", {}).get("v")
        if speed is not None:
            theme.draw_text(
                surface,
                f"{speed:5.2f} m/s",
                (inner.right, y),
                size=theme.FONT_SMALL,
                anchor="topright",
                cache=False,
            )


def _format_rho(value: float) -> str:
    if math.isinf(value):
        return "+inf" if value > 0 else "-inf"
    return f"{value:+.2f}"
