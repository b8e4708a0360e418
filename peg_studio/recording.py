"""Recording takes from an input source, one tick at a time: the studio's Record scene and
``peg-studio record`` both run this, so the same input writes the same session.

Each `tick` reads the source's next frame; its virtual buttons act on the take
("record" starts one, "pause" toggles, "confirm" stops and saves, "discard"
discards it) and then its action steps the take while it records. Whenever no
take is under way (before the first, after each one ends), "record" or a frame
that moves (a grid click, a pedal pressed, the wheel turned) starts one, and
the move is its first step: after a take ends, the env and the source are
reset for the next one at the next tick. After a take, the controls must have
been at rest once before a move starts the next (a pedal still held while the
take was stopped does not start another at once). Device notices pause the take until
the device is back. The take itself is the state machine of
`peg_studio.session.take`.

Opening and closing a take's file sync to disk: `background` runs them off the
caller's thread (the studio's job threads); without it they run at once. The
values a HUD shows (the state, the take's time, each spec's live robustness,
the hard specs' first violations, how the last take ended, notices) are kept
here too, so the studio only draws them. This module sits
above input and session and below ui and commands; it never imports pygame.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from peg_studio.errors import DeviceError, TakeError
from peg_studio.input.sources import tick_seconds
from peg_studio.session.take import Take, TakeState
from peg_studio.stl.ast import Always, And, Compare, Formula, Name, Number
from peg_studio.task_monitor import TaskMonitor

if TYPE_CHECKING:
    import gymnasium

    from peg_studio.input.base import InputSource
    from peg_studio.input.control import ControlFrame, ControlState
    from peg_studio.input.events import InputEvent
    from peg_studio.session.model import Session
    from peg_studio.tasks import Task

__all__ = ["Background", "Job", "Limit", "Recording", "TakeEnd", "Violation", "spec_limits"]

NOTICE_S = 4.0
"""Wall seconds a notice stays on screen."""
REST_TOLERANCE = 0.02
"""Steering, throttle or brake beyond this leaves the controls' rest: the first move."""
CLOSE_WAIT_S = 10.0
"""Wall seconds `close` waits for a take's file to be opened or closed in the background."""
MAX_IDLE_FRAMES = 100_000
"""Frames without an action in a row before a headless input is taken to be stuck."""
DEVICE_LOST_MESSAGE = "Input device lost: recording paused. Plug it back in to resume."


class Job(Protocol):
    """Work running in the background, as the studio's job runner reports it."""

    @property
    def running(self) -> bool: ...

    result: Any
    failure: Any

    def wait(self, timeout_s: float = ...) -> None: ...


Background = Callable[[str, Callable[[], Any]], Job]
"""Starts `work` off the caller's thread, `doing` saying what for (shown if it fails)."""

ENDED_BY = ("episode", "time_limit", "operator", "input", "discarded")
"""Why a take ended: the env ended the episode (goal or hard failure), its step limit,
the person stopped it ("confirm"), the input finished, the person discarded it."""


@dataclasses.dataclass(frozen=True)
class Limit:
    """One bound a spec keeps at every sample: `signal` >= `level` (`keep_above`) or <= it."""

    signal: str
    level: float
    keep_above: bool


def spec_limits(formula: Formula, params: Mapping[str, float] | None = None) -> tuple[Limit, ...]:
    """The bounds on single signals that `formula` asks to hold always, where it has them.

    Only an unbounded always over comparisons of a signal with a number or a constant
    (and conjunctions of them) has such a geometry; other conjuncts, or any other
    formula, add nothing.

    >>> from peg_studio.stl import parse
    >>> [(limit.signal, limit.level, limit.keep_above)
    ...  for limit in spec_limits(parse("G(d_obs >= 3 and x <= W)"), {"W": 30.0})]
    [('d_obs', 3.0, True), ('x', 30.0, False)]
    >>> spec_limits(parse("F(d_goal < 1)"))
    ()
    """
    constants = dict(params or {})
    if not isinstance(formula, Always) or formula.interval is not None:
        return ()

    def level(term: object) -> float | None:
        if isinstance(term, Number):
            return float(term.value)
        if isinstance(term, Name) and term.name in constants:
            return float(constants[term.name])
        return None

    def limits(node: Formula) -> list[Limit]:
        if isinstance(node, And):
            return limits(node.left) + limits(node.right)
        if not isinstance(node, Compare) or node.op not in ("<", "<=", ">", ">="):
            return []
        above = node.op in (">", ">=")
        for signal, bound, keep_above in (
            (node.left, level(node.right), above),
            (node.right, level(node.left), not above),
        ):
            if isinstance(signal, Name) and signal.name not in constants and bound is not None:
                return [Limit(signal.name, bound, keep_above)]
        return []

    return tuple(limits(formula.operand))


@dataclasses.dataclass(frozen=True)
class Violation:
    """The first sample at which a hard spec's live robustness fell below 0."""

    spec: str
    step: int
    seconds: float
    """The take's time then (`Recording.elapsed_s`)."""


@dataclasses.dataclass(frozen=True)
class TakeEnd:
    """How a take ended, for the summary shown after it: its saved `session`, why it ended
    (one of `ENDED_BY`), the hard specs it broke (first moments, in order) and the final
    live robustness of every spec (the task's order)."""

    session: Session
    ended_by: str
    violations: tuple[Violation, ...]
    values: tuple[float | None, ...]


def _moves(frame: ControlFrame) -> bool:
    """Does this frame start a take? An action away from rest: a grid move, a pedal, the wheel."""
    if not frame.has_action:
        return False
    control: ControlState = frame.control
    return (
        control.clicked_cell is not None
        or control.direction is not None
        or control.throttle > REST_TOLERANCE
        or control.brake > REST_TOLERANCE
        or abs(control.steering) > REST_TOLERANCE
    )


class Recording:
    """Takes of `task` on `env` from `source`, saved in `folder`, one after another.

    The env and the source are reset with `seed` at once, so the first take
    starts from what is shown and the move that starts it is its first step;
    each later take resets both again. Each take that ends moves `seed` on by
    one for the next. `take` is
    the current or last take. `on_env_change(reset)` is called after the env
    was reset for a take or for the next one (True) or stepped (False), for a view that
    draws it.
    `close` releases the source and the env.
    """

    def __init__(
        self,
        task: Task,
        env: gymnasium.Env,
        source: InputSource,
        folder: str | os.PathLike[str],
        *,
        seed: int,
        operator: str,
        background: Background | None = None,
        on_env_change: Callable[[bool], None] | None = None,
    ) -> None:
        self.task = task
        self.env = env
        self.source = source
        self.folder = Path(folder)
        self.seed = seed
        self.operator = operator
        self.background = background
        self.on_env_change = on_env_change
        self.step_seconds: float | None = tick_seconds(env)
        """Sim seconds per step (the car's control period); None for turn-based worlds."""
        self.monitor = TaskMonitor(task, dt=self.step_seconds)
        self.take: Take | None = None
        self.control: ControlState | None = None
        self.notice = ""
        self.notice_left = 0.0
        self.take_seconds = 0.0
        """Wall seconds the current take has been recording (the person's time)."""
        self._jobs: list[tuple[Job, Callable[[Any], None], Callable[[], None]]] = []
        self._starting = False
        self._ending: TakeState | None = None
        self._first: ControlFrame | None = None
        self.violations: list[Violation] = []
        """The current (or last) take's hard-spec violations, as the live monitor saw them."""
        self.last_end: TakeEnd | None = None
        """How the last take ended, once its file is closed (None before)."""
        self._ended_by = ""
        self._armed = True
        """The controls were at rest since the last take ended: a move starts the next one."""
        self.observation: Any
        self.info: Mapping[str, Any]
        self.observation, self.info = env.reset(seed=seed)
        source.reset(self.observation, self.info)
        self._watch(self.info)
        self._fresh = True
        """The env and the source are where the next take starts: no reset needed."""

    # --- what a HUD shows ---------------------------------------------------------------------

    @property
    def starting(self) -> bool:
        """A take's file is being opened; the ticks wait for it."""
        return self._starting

    @property
    def status(self) -> TakeState:
        """The take's state as shown: READY until one has started, its end as soon as asked."""
        if self.take is None or self._starting:
            return TakeState.READY
        return self._ending or self.take.state

    @property
    def active(self) -> bool:
        """A take is recording, paused or waiting for its device (not opening or closing)."""
        return self.status in (TakeState.RECORDING, TakeState.PAUSED, TakeState.DEVICE_LOST)

    @property
    def saving(self) -> bool:
        """A take's file is being closed (saved or discarded)."""
        return self._ending is not None

    @property
    def ready(self) -> bool:
        """No take is under way: "record" or a move starts the next one."""
        return not self.active and not self._starting and self._ending is None

    @property
    def steps(self) -> int:
        return self.take.steps if self.take is not None else 0

    @property
    def elapsed_s(self) -> float:
        """The take's time: sim time where steps have a period, else the person's time."""
        if self.step_seconds:
            return self.steps * self.step_seconds
        return self.take_seconds

    def banners(self) -> tuple[str, str]:
        """(standing warning, passing notice) to show over the world; "" where there is none.

        A device lost mid-take keeps saying so after its notice fades, once: the
        source's own warning says it when it has one.
        """
        warning = self.source.warning
        message = self.notice if self.notice_left > 0 else ""
        if self.status is TakeState.DEVICE_LOST and not message and not warning:
            message = DEVICE_LOST_MESSAGE
        return warning, message

    def show(self, message: str) -> None:
        self.notice = message
        self.notice_left = NOTICE_S

    # --- the loop -----------------------------------------------------------------------------

    def handle(self, events: Iterable[InputEvent]) -> None:
        """Device events for the source; its notices are shown, and lost devices pause the take."""
        for notice in self.source.handle(events):
            self.show(notice.message)
            if self.take is not None and self.active:
                if notice.pause:
                    self.take.device_lost()
                elif notice.resume:
                    self.take.device_back()

    def tick(self, buttons: Collection[str] = ()) -> frozenset[str]:
        """One tick of input: the frame's buttons (and `buttons`) act, then its action steps.

        Returns every button pressed. On "back" nothing else happens that tick:
        the caller decides where to go.
        """
        if self._starting:
            return frozenset()
        if self.ready and not self._fresh:
            self._prepare()
        frame = self.source.next_frame(self.observation, self.info)
        pressed = frozenset(buttons) | (frame.buttons if frame is not None else frozenset())
        if frame is not None:
            self.control = frame.control
        if "back" not in pressed and not self._press(pressed, frame) and not self._starting:
            self._play(frame)
        return pressed

    def _press(self, pressed: frozenset[str], frame: ControlFrame | None) -> bool:
        """Let the buttons act on the take; True when one started a take (it took the frame)."""
        take = self.take
        if "record" in pressed and not self.active:
            self.start(first=frame)
            return True
        if take is not None and self.active:
            if "pause" in pressed:
                take.toggle_pause()
            elif "confirm" in pressed:
                self.stop("stopped")
            elif "discard" in pressed:
                self.discard()
        return False

    def _play(self, frame: ControlFrame | None) -> None:
        """The frame's action: it starts a take when none is under way, or steps a recording one."""
        if frame is None:
            if self.active:
                self._ended_by = "input"
                self.stop("the input finished")
        elif self.ready:
            if not _moves(frame):
                self._armed = True
            elif self._armed:
                self.start(first=frame)
        elif self.take is not None and frame.has_action and self.status is TakeState.RECORDING:
            self._step(self.take, frame)

    def advance(self, elapsed: float) -> None:
        """Move the take's time and the notice on by `elapsed` wall seconds."""
        if self.status is TakeState.RECORDING:
            self.take_seconds += elapsed
        self.notice_left = max(self.notice_left - elapsed, 0.0)

    def poll(self) -> Any:
        """Finish the background work that ended; the first failure (to show), else None."""
        for job, done, cleanup in list(self._jobs):
            if job.running:
                continue
            self._jobs.remove((job, done, cleanup))
            cleanup()
            if job.failure is not None:
                return job.failure
            done(job.result)
        return None

    def drive(
        self,
        max_steps: int | None = None,
        seconds_per_step: float | None = None,
        *,
        require_input: bool = False,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        """Headless: tick until the take ends, `max_steps` are recorded or the input is stuck;
        `seconds_per_step` paces the steps in real time (None: as fast as they come).

        A dead input (a CAN log whose frames do not decode) is said once through `warn`;
        with `require_input` it is a DeviceError, the take kept and marked discarded."""
        started = time.monotonic()
        idle = 0
        warned = False
        while self.active and (max_steps is None or self.steps < max_steps):
            steps = self.steps
            self.tick()
            dead = self.source.dead_input
            if dead and require_input:
                if self.active:
                    self.discard()
                raise DeviceError(f"{dead} (--require-input: the take is kept, marked discarded)")
            if dead and not warned:
                warned = True
                if warn is not None:
                    warn(f"{dead}; the take records neutral controls")
            if self.steps == steps:
                idle += 1
                if idle > MAX_IDLE_FRAMES:
                    return
                continue
            idle = 0
            if seconds_per_step is not None:
                time.sleep(max(0.0, started + self.steps * seconds_per_step - time.monotonic()))

    # --- takes --------------------------------------------------------------------------------

    def start(self, first: ControlFrame | None = None) -> Take:
        """Start a new take (its file opened, maybe in the background); `first` is its first step.

        `first` counts only when it was read where the take starts (before any take).
        Returns the new take.
        """
        take = Take(
            self.folder,
            task=self.task,
            env=self.env,
            seed=self.seed,
            operator=self.operator,
            input_device=self.source.name,
            raw_log_suffix=self.source.raw_log_suffix,
        )
        self.take = take
        self._ending = None
        self._ended_by = "operator"
        self._armed = False
        self.violations = []
        self._first = first if first is not None and self._fresh and _moves(first) else None
        self._starting = True

        def cleanup() -> None:
            self._starting = False

        self._run("starting the recording", take.start, lambda _: self._started(take), cleanup)
        return take

    def _prepare(self) -> None:
        """Reset the env, the source and the monitors for the next take, so that its first move
        is its first step (`Take.start` resets the env with the same seed again: the same
        state). The last take's end stays in `last_end`."""
        self.observation, self.info = self.env.reset(seed=self.seed)
        self.source.reset(self.observation, self.info)
        self._watch(self.info)
        self.violations = []
        self._fresh = True
        if self.on_env_change is not None:
            self.on_env_change(True)

    def _started(self, take: Take) -> None:
        self.observation, self.info = take.observation, take.info
        if not self._fresh:  # the env was reset again: the source starts over too
            self.source.reset(self.observation, self.info)
        self._fresh = False
        self._watch(self.info)
        if take.raw_log_path is not None:
            self.source.log_raw(take.raw_log_path)
        self.take_seconds = 0.0
        self.show(f"Recording to {self.folder}")
        if self.on_env_change is not None:
            self.on_env_change(True)
        first, self._first = self._first, None
        if first is not None:
            self._step(take, first)

    def _step(self, take: Take, frame: ControlFrame) -> None:
        self.observation, _, terminated, _, self.info = take.step(frame.action, raw=frame.raw)
        self.monitor.update(self.info["signals"])
        broken = {violation.spec for violation in self.violations}
        for spec, value in zip(self.task.specs, self.monitor.values, strict=True):
            if spec.hard and value is not None and value < 0 and spec.name not in broken:
                self.violations.append(Violation(spec.name, take.steps, self.elapsed_s))
        if self.on_env_change is not None:
            self.on_env_change(False)
        if take.state is TakeState.EPISODE_OVER:
            self._ended_by = "episode" if terminated else "time_limit"
            self.stop("the episode ended")

    def _watch(self, info: Mapping[str, Any]) -> None:
        """A new episode for the spec monitors, from the env's reset info."""
        self.monitor.reset(info.get("params"))
        self.monitor.update(info["signals"])

    def stop(self, why: str = "stopped") -> None:
        """Save the take (outcome derived from the recording); `why` is said when it is saved."""
        self._end(TakeState.SAVED, why)

    def discard(self) -> None:
        """End the take marked discarded (the file is kept)."""
        self._ended_by = "discarded"
        self._end(TakeState.DISCARDED, "discarded")

    def _end(self, state: TakeState, why: str) -> None:
        take = self.take
        if take is None or self._starting or self._ending is not None or not take.endable:
            raise TakeError(
                f"no take to {'save' if state is TakeState.SAVED else 'discard'}: "
                "start one (F5 or the record button) first"
            )
        self._ending = state
        self.source.log_raw(None)
        self.seed += 1
        self.show(f"Saving {take.path.name}…")
        work = take.stop if state is TakeState.SAVED else take.discard
        ended_by, violations = self._ended_by, tuple(self.violations)
        values = tuple(self.monitor.values)

        def done(session: Session) -> None:
            if take is self.take:
                self.last_end = TakeEnd(session, ended_by, violations, values)
            if state is TakeState.DISCARDED:
                self.show(f"Discarded: {session.path.name} (kept, marked discarded)")
            else:
                outcome = session.outcome.replace("_", " ")
                said = outcome if why == session.outcome else f"{outcome} ({why})"
                self.show(f"Saved {session.path.name}: {said}")

        def cleanup() -> None:
            if take is self.take:
                self._ending = None

        self._run("saving the recording", work, done, cleanup)

    def hold(self) -> None:
        """Pause a recording take while the person is elsewhere (a dialog, calibration)."""
        if self.take is not None and self.status is TakeState.RECORDING:
            self.take.pause()

    def close(self) -> None:
        """Let background work finish, save a take still recording, release the source and env.

        A take whose file was still being opened never began: it is discarded.
        """
        try:
            for job, _, _ in self._jobs:
                job.wait(CLOSE_WAIT_S)
            take = self.take
            if take is not None and take.active:
                if self._starting:
                    take.discard()
                elif self._ending is None:
                    take.stop()
        finally:
            self._jobs.clear()
            self.source.close()
            self.env.close()

    def _run(
        self,
        doing: str,
        work: Callable[[], Any],
        done: Callable[[Any], None],
        cleanup: Callable[[], None],
    ) -> None:
        """`work` in the background (then `done` with its result) or now; `cleanup` either way."""
        if self.background is None:
            try:
                result = work()
            finally:
                cleanup()
            done(result)
            return
        self._jobs.append((self.background(doing, work), done, cleanup))
