"""One trial of a study, in the participant view: the Record screen's world, HUD and input,
after a 3-2-1 countdown, with the study's progress in the title and practice marked.

The take starts when the countdown ends ("GO"), not on a move; the scores and the spec
panel show only where the block says so; the participant has no buttons (the operator's
panel has them). When the take ends, the trial is written to the study log and the
screen closes (after its summary is dismissed, where the block shows scores). A take
the operator stops is kept and logged as interrupted: the trial is run again.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pygame

from peg_studio.recording import Recording
from peg_studio.session.take import TakeState
from peg_studio.study.participant import ParticipantRun, Step
from peg_studio.study.pilot import open_trial
from peg_studio.ui import theme
from peg_studio.ui.record import RecordScene, draw_chip
from peg_studio.ui.scenes import Pop, Quit, Transition
from peg_studio.ui.study import OPERATOR_COMBO, ParticipantScreen
from peg_studio.ui.widgets import draw_header

TONES_HZ = {"start": 880.0, "end": 660.0, "violation": 220.0}
TONE_S = 0.18
SAMPLE_RATE = 22050
COUNTDOWN_S = 3.0
CUE_S = 0.9
"""How long the "GO" and "Done" cues stay."""
DEVICE_EVENTS = frozenset({pygame.JOYDEVICEADDED, pygame.JOYDEVICEREMOVED})
"""Events kept through the countdown: a device plugged in; moves before GO are dropped."""
PARTICIPANT_ACTIONS = frozenset({"record", "pause", "confirm", "discard", "back"})
"""Take controls a participant does not have in a study (the study starts and ends takes)."""


class StudyTrialScene(ParticipantScreen, RecordScene):
    name = "study.trial"

    def __init__(self, run: ParticipantRun, step: Step, input_spec: str) -> None:
        super().__init__(run, step)
        self.input_spec = input_spec
        self.countdown = COUNTDOWN_S
        self.cue = ("", theme.TEXT, 0.0)
        self.logged_start = False
        self.logged_end = False
        self.stopping = False
        self.tones: dict[str, Any] | None = None
        """The cue sounds, made on first use where the study asks for sound."""
        self.violations_heard = 0

    @property
    def block(self) -> Any:
        assert self.step is not None
        return self.step.block

    def open_recording(self, context: Any) -> Recording:
        assert self.step is not None
        return open_trial(
            self.run,
            self.step,
            self.input_spec,
            background=self._in_background,
            on_env_change=self._env_changed,
        )

    def build(self, size: tuple[int, int]) -> None:
        super().build(size)
        for name in list(self.named):
            if name.startswith("record."):
                self.named.pop(name).hide()
        if not self.block.show_specs:  # the world takes the side panel's room
            world = self.view.camera.viewport.union(self.side)
            world.height = self.view.camera.viewport.height
            self.view.layout(world)
            self.strip.width = self.hud.width = world.width

    @property
    def hints(self):
        drive = (
            [("Click", "move to a neighbour cell")]
            if self.controller.takes_clicks
            else [("Arrows", "steer / throttle / brake"), ("G", "gear")]
        )
        return drive

    # --- input: the participant drives; the study starts and ends takes ------------------------

    def on_key(self, key: int, event: Any) -> Transition | None:
        if self.summary is not None and key in (pygame.K_RETURN, pygame.K_KP_ENTER, pygame.K_SPACE):
            self.dismiss_summary()
            return None
        if PARTICIPANT_ACTIONS & set(self.keymap.actions_for(pygame.key.name(key))):
            return None
        self.pending.append(event)
        return None

    def on_widget(self, name: str, event: Any) -> Transition | None:
        return None

    def hold(self) -> None:
        self.recording.hold()

    def stop(self) -> Transition:
        """The operator stops the run: a take under way is kept, logged as interrupted."""
        self.stopping = True
        if self.recording.active:
            self.recording.discard()
        return Quit()

    def exit(self) -> None:
        """Close the take's file; one that ended unlogged (the run stopped) is logged now."""
        super().exit()
        take = self.recording.take
        if self.logged_start and not self.logged_end and take is not None and take.session:
            assert self.step is not None
            self.run.settle(self.step, take.path)

    # --- the trial ------------------------------------------------------------------------------

    def update(self, dt: float) -> Transition | None:
        if self.countdown > 0:
            self.countdown = max(self.countdown - dt, 0.0)
            self.pending = [e for e in self.pending if e.type in DEVICE_EVENTS]  # no move yet
            if self.countdown == 0:
                self.recording.start()
                self.cue = ("GO", theme.GOOD, CUE_S)
                self.sound("start")
            return None
        if self.logged_end:
            return None
        return super().update(dt)

    def frame_update(self, elapsed: float) -> Transition | None:
        transition = super().frame_update(elapsed)
        text, colour, left = self.cue
        self.cue = (text, colour, max(left - elapsed, 0.0))
        recording = self.recording
        take = recording.take
        if not self.logged_start and take is not None and not recording.starting:
            self.run.trial_started(self.step, take.path)  # type: ignore[arg-type]
            self.logged_start = True
        if len(recording.violations) > self.violations_heard:
            self.violations_heard = len(recording.violations)
            self.sound("violation")
        end = recording.last_end
        if end is not None and not self.logged_end:
            self.logged_end = True
            assert self.step is not None
            if end.session.outcome == "discarded":
                self.run.settle(self.step, end.session.path)
            else:
                self.run.trial_ended(self.step, end.session, ended_by=end.ended_by)
            self.cue = ("Done", theme.ACCENT, CUE_S)
            self.sound("end")
            if not self.block.show_scores:
                self.dismiss_summary()
        if transition is not None:
            return transition
        if self.logged_end and self.summary is None and self.cue[2] == 0 and not self.stopping:
            return Pop()
        return None

    def sound(self, cue: str) -> None:
        """Play the cue's tone where the study asks for sound; without a sound device the
        cues stay visual (and the HUD says so once)."""
        if not self.run.study.sound:
            return
        if self.tones is None:
            self.tones = {}
            try:
                if not pygame.mixer.get_init():
                    pygame.mixer.init(frequency=SAMPLE_RATE, size=-16, channels=1)
                rate, _, channels = pygame.mixer.get_init() or (SAMPLE_RATE, -16, 1)
                t = np.arange(int(rate * TONE_S)) / rate
                for name, hz in TONES_HZ.items():
                    wave = (0.3 * 32767 * np.sin(2 * np.pi * hz * t)).astype(np.int16)
                    data = np.repeat(wave[:, None], channels, axis=1) if channels > 1 else wave
                    self.tones[name] = pygame.mixer.Sound(buffer=data.tobytes())
            except pygame.error as error:
                self.recording.show(f"No sound ({error}): the cues are visual only")
        tone = self.tones.get(cue)
        if tone is not None:
            tone.play()

    def _score_summary(self) -> None:
        """A study shows no rank among other people's takes."""

    def _draw_side(self, surface: pygame.Surface) -> None:
        if self.block.show_specs:
            super()._draw_side(surface)

    def _alert(self) -> tuple[str, theme.Colour] | None:
        alert = super()._alert()
        if alert is not None and alert[1] == theme.WARN and not self.block.show_scores:
            return None  # "CLOSE: spec 0.12" is a score; a broken hard spec is a cue
        return alert

    def strip_message(self) -> tuple[str, theme.Colour] | None:
        if self.countdown > 0:
            return "Get ready: the trial starts when the countdown ends", theme.TEXT
        if self.recording.ready and self.summary is None:
            return None
        return super().strip_message()

    def summary_footer(self) -> str:
        return "Enter or a click: continue"

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        super().draw_content(surface, alpha)
        assert self.step is not None
        title = draw_header(surface, self.block.name, self.step.progress)
        if self.step.practice:
            draw_chip(surface, "PRACTICE", (surface.get_width() - 120, title.y - 24), theme.WARN)
        viewport = self.view.camera.viewport
        if self.countdown > 0:
            shade = pygame.Surface(viewport.size, pygame.SRCALPHA)
            shade.fill((0, 0, 0, 120))
            surface.blit(shade, viewport)
            number = str(int(self.countdown) + 1) if self.countdown < COUNTDOWN_S else "3"
            theme.draw_text(
                surface, number, viewport.center, size=120, bold=True, anchor="center", cache=False
            )
        text, colour, left = self.cue
        if left > 0:
            theme.draw_text(
                surface, text, viewport.center, size=96, colour=colour, bold=True, anchor="center"
            )
        if self.recording.status is TakeState.PAUSED:
            theme.draw_text(
                surface,
                f"Paused by the operator ({OPERATOR_COMBO})",
                (viewport.centerx, viewport.y + 40),
                colour=theme.WARN,
                anchor="center",
            )
