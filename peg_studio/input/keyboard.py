"""Keyboard driving: held keys tracked from events, axes ramped smoothly per sim tick.

Held state comes from KeyPressed/KeyReleased events, never from
`pygame.key.get_pressed()` (which posted events and focus changes fool).
Presses bound to buttons, gear and grid moves are edge-triggered: each one
reaches exactly one tick, even when pressed and released between two ticks.
"""

from __future__ import annotations

from collections import deque

from peg_studio.input.control import BUTTONS, FORWARD, ControlState
from peg_studio.input.events import InputEvent, KeyPressed, KeyReleased
from peg_studio.input.keymap import KeyMap


def approach(current: float, target: float, rate_out: float, rate_back: float, dt: float) -> float:
    """Move `current` toward `target`: at `rate_out` away from zero, `rate_back` toward it."""
    away_from_zero = abs(target) > abs(current) and (current == 0 or (target > 0) == (current > 0))
    step = (rate_out if away_from_zero else rate_back) * dt
    if abs(target - current) <= step:
        return target
    return current + step if target > current else current - step


class KeyboardControls:
    """Turns key events into one ControlState per tick."""

    def __init__(self, keymap: KeyMap) -> None:
        self.keymap = keymap
        self.held: set[str] = set()
        self._pending_buttons: set[str] = set()
        self._pending_moves: deque[str] = deque()
        self._gear_toggles = 0
        self.steering = 0.0
        self.throttle = 0.0
        self.brake = 0.0
        self.gear = FORWARD

    def reset(self) -> None:
        """Forget queued presses and return the axes to rest (keys still held stay held)."""
        self._pending_buttons.clear()
        self._pending_moves.clear()
        self._gear_toggles = 0
        self.steering = self.throttle = self.brake = 0.0
        self.gear = FORWARD

    def handle(self, event: InputEvent) -> None:
        if isinstance(event, KeyPressed):
            if event.key in self.held:  # key repeat: not a new press
                return
            self.held.add(event.key)
            for action in self.keymap.actions_for(event.key):
                if action in BUTTONS:
                    self._pending_buttons.add(action)
                elif action.startswith("move_"):
                    self._pending_moves.append(action.removeprefix("move_"))
                elif action == "gear_toggle":
                    self._gear_toggles += 1
        elif isinstance(event, KeyReleased):
            self.held.discard(event.key)

    def _is_held(self, action: str) -> bool:
        return any(key in self.held for key in self.keymap.keys_for(action))

    def tick(self, dt: float) -> ControlState:
        """Advance the ramps by `dt` seconds of sim time and consume this tick's presses."""
        ramp = self.keymap.ramp
        target_steer = float(self._is_held("steer_right")) - float(self._is_held("steer_left"))
        self.steering = approach(
            self.steering, target_steer, ramp.steer_per_s, ramp.steer_return_per_s, dt
        )
        self.throttle = approach(
            self.throttle,
            float(self._is_held("throttle")),
            ramp.throttle_per_s,
            ramp.throttle_release_per_s,
            dt,
        )
        self.brake = approach(
            self.brake,
            float(self._is_held("brake")),
            ramp.brake_per_s,
            ramp.brake_release_per_s,
            dt,
        )
        if self._gear_toggles % 2:
            self.gear = -self.gear
        self._gear_toggles = 0
        buttons = frozenset(self._pending_buttons)
        self._pending_buttons.clear()
        direction = self._pending_moves.popleft() if self._pending_moves else None
        return ControlState(
            steering=self.steering,
            throttle=self.throttle,
            brake=self.brake,
            gear=self.gear,
            buttons=buttons,
            direction=direction,
        )
