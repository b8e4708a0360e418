"""Wheel and pedal calibration as a pure state machine; the studio only draws it.

Steps: let go (rest jitter -> dead-zones), turn to the left lock, to the right
lock, press the throttle fully and release, the same for the brake. Each
step finds its axis by the largest travel, so a G29 in any axis layout
calibrates the same way; pedal inversion (+1 released, -1 pressed) is
detected from which end the pedal started at. Only axis-motion values are
used, so an axis that never moved is never read (SDL's 0.0 before the first
motion would look half pressed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

from peg_studio.input.hid import BRAKE, STEERING, THROTTLE, AxisMapping, DeviceMapping


class Step(Enum):
    REST = "rest"
    STEER_LEFT = "steer_left"
    STEER_RIGHT = "steer_right"
    THROTTLE = "throttle"
    BRAKE = "brake"
    DONE = "done"


PROMPTS = {
    Step.REST: "Let go of the wheel and the pedals, then confirm.",
    Step.STEER_LEFT: "Turn the wheel all the way to the left, then confirm.",
    Step.STEER_RIGHT: "Turn the wheel all the way to the right, then confirm.",
    Step.THROTTLE: "Press the throttle pedal fully and release it, then confirm.",
    Step.BRAKE: "Press the brake pedal fully and release it, then confirm.",
    Step.DONE: "Calibration done.",
}
_ORDER = list(Step)


@dataclass
class _Travel:
    """Values one axis took during the current step."""

    first: float
    low: float
    high: float
    last: float

    def add(self, value: float) -> None:
        self.low, self.high, self.last = min(self.low, value), max(self.high, value), value

    def farthest_from(self, origin: float) -> float:
        return self.low if abs(self.low - origin) > abs(self.high - origin) else self.high


@dataclass
class Calibration:
    """Feed axis values and confirmations; read `step`, `prompt`, `ready`, `result`.

    `min_travel` is how far (in raw SDL units, full range 2.0) an axis must
    move for a step to count; `min_deadzone` is the smallest dead-zone set;
    `base` supplies the buttons (and any axis not calibrated here).
    """

    base: DeviceMapping | None = None
    min_travel: float = 0.8
    min_deadzone: float = 0.02
    step: Step = Step.REST
    message: str = ""
    last_values: dict[int, float] = field(default_factory=dict)
    _travel: dict[int, _Travel] = field(default_factory=dict)
    _rest_jitter: dict[int, float] = field(default_factory=dict)
    _axes: dict[str, AxisMapping] = field(default_factory=dict)
    _left: float = 0.0
    _steering_axis: int | None = None

    @property
    def prompt(self) -> str:
        return PROMPTS[self.step]

    @property
    def done(self) -> bool:
        return self.step is Step.DONE

    def feed(self, axis: int, value: float) -> None:
        """One axis-motion value from the device being calibrated."""
        value = float(value)
        travel = self._travel.get(axis)
        if travel is None:
            start = self.last_values.get(axis, value)
            travel = self._travel[axis] = _Travel(
                start, min(start, value), max(start, value), start
            )
        travel.add(value)
        self.last_values[axis] = value

    def _candidates(self) -> dict[int, _Travel]:
        if self.step is Step.STEER_RIGHT:
            return {a: t for a, t in self._travel.items() if a == self._steering_axis}
        taken = {mapping.axis for mapping in self._axes.values()}
        return {a: t for a, t in self._travel.items() if a not in taken}

    def _best_axis(self) -> tuple[int, _Travel] | None:
        candidates = self._candidates()
        if not candidates:
            return None
        axis = max(candidates, key=lambda a: candidates[a].high - candidates[a].low)
        return axis, candidates[axis]

    @property
    def ready(self) -> bool:
        """Whether confirming now would complete the step."""
        return self._is_ready(self._best_axis())

    def _is_ready(self, best: tuple[int, _Travel] | None) -> bool:
        if self.step in (Step.REST, Step.DONE):
            return True
        if best is None:
            return False
        travel = best[1]
        if self.step is Step.STEER_RIGHT:
            return abs(travel.farthest_from(self._left) - self._left) >= 2 * self.min_travel
        return travel.high - travel.low >= self.min_travel

    def _deadzone(self, axis: int, span: float) -> float:
        jitter = self._rest_jitter.get(axis, 0.0)
        return min(0.5, max(self.min_deadzone, 2.0 * jitter / abs(span)))

    def confirm(self) -> bool:
        """Finish the current step if it is ready; return whether it advanced."""
        if self.step is Step.DONE:
            return False
        best = self._best_axis()
        if not self._is_ready(best):
            self.message = "Not enough movement yet. " + self.prompt
            return False
        if self.step is Step.REST:
            self._rest_jitter = {a: t.high - t.low for a, t in self._travel.items()}
        elif best is not None:
            self._finish_axis_step(*best)
        self.step = _ORDER[_ORDER.index(self.step) + 1]
        self._travel.clear()
        self.message = ""
        return True

    def _finish_axis_step(self, axis: int, travel: _Travel) -> None:
        if self.step is Step.STEER_LEFT:
            self._left = travel.farthest_from(travel.first)
            self._steering_axis = axis
        elif self.step is Step.STEER_RIGHT:
            right = travel.farthest_from(self._left)
            deadzone = self._deadzone(axis, (right - self._left) / 2)
            self._axes[STEERING] = AxisMapping(axis, self._left, right, deadzone)
        else:
            # The pedal starts released: its released end is the extreme nearest the start.
            pressed = travel.farthest_from(travel.first)
            released = travel.high if pressed == travel.low else travel.low
            role = THROTTLE if self.step is Step.THROTTLE else BRAKE
            deadzone = self._deadzone(axis, pressed - released)
            self._axes[role] = AxisMapping(axis, released, pressed, deadzone)

    def restart(self) -> None:
        """Start over from the first step (the studio's "back" on a botched step)."""
        self.step = Step.REST
        self._travel.clear()
        self._rest_jitter.clear()
        self._axes.clear()
        self._left = 0.0
        self._steering_axis = None
        self.message = ""

    def result(self) -> DeviceMapping:
        """The calibrated mapping (only once `done`); buttons and other axes from `base`."""
        if not self.done:
            raise ValueError(f"calibration not finished: at step {self.step.value}")
        axes = dict(self.base.axes) if self.base is not None else {}
        calibrated_axes = {m.axis for m in self._axes.values()}
        axes = {role: m for role, m in axes.items() if m.axis not in calibrated_axes}
        axes.update(self._axes)
        buttons = self.base.buttons if self.base is not None else {}
        return DeviceMapping("calibration", MappingProxyType(axes), MappingProxyType(dict(buttons)))
