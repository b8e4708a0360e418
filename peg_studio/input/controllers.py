"""Per-env controllers: a ControlState becomes the env action, checked against its action space.

Grid: a clicked neighbouring cell, or an arrow-key direction from the agent's
cell, becomes the move through `env.unwrapped.action_towards(cell)`. Car:
steering, throttle, brake and gear become the action box through
`env.unwrapped.action_from_controls(...)`. Both are validated when built, so
a mismatched env fails at start-up rather than mid-recording.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from peg_studio.errors import ConfigError
from peg_studio.input.control import DIRECTIONS, FORWARD, REVERSE, ControlState
from peg_studio.input.mouse import cell_at


def _env_name(env: Any) -> str:
    spec = getattr(env, "spec", None)
    return getattr(spec, "id", None) or type(env.unwrapped).__name__


class GridController:
    """Clicks and arrow keys -> Discrete move actions (None: no move this tick)."""

    takes_clicks = True
    """A click on a cell is an input (the keyboard source queues them)."""
    steers = False
    """Wheels, pedals and CAN cannot drive it."""

    def __init__(self, env: Any) -> None:
        self.env = env
        unwrapped = env.unwrapped
        if not isinstance(env.action_space, spaces.Discrete):
            raise ConfigError(
                f"{_env_name(env)}: a grid controller needs a Discrete action space, "
                f"got {env.action_space}"
            )
        for name in ("action_towards", "state_to_cell", "state"):
            if not hasattr(unwrapped, name):
                raise ConfigError(f"{_env_name(env)}: a grid env must provide {name!r}")

    def control_for(self, intent: Any) -> ControlState:
        """The control state of a demonstrator's intent: the clicked cell."""
        return ControlState(clicked_cell=(int(intent[0]), int(intent[1])))

    def cell_at(self, world: tuple[float, float]) -> tuple[int, int] | None:
        """The cell under a point in world units (None: outside the grid)."""
        unwrapped = self.env.unwrapped
        return cell_at(*world, unwrapped.nrow, unwrapped.ncol)

    def target_cell(self, control: ControlState) -> tuple[int, int] | None:
        if control.clicked_cell is not None:
            return control.clicked_cell
        if control.direction is None:
            return None
        row, col = self.env.unwrapped.state_to_cell(self.env.unwrapped.state)
        d_row, d_col = DIRECTIONS[control.direction]
        return (row + d_row, col + d_col)

    def action(self, control: ControlState) -> int | None:
        cell = self.target_cell(control)
        if cell is None:
            return None
        action = self.env.unwrapped.action_towards(cell)
        if action is None:
            return None  # not a neighbour of the agent: the click is ignored
        if not self.env.action_space.contains(action):
            raise ConfigError(
                f"{_env_name(self.env)}: action_towards({cell}) gave {action!r}, "
                f"outside the action space {self.env.action_space}"
            )
        return int(action)


class CarController:
    """Steering, throttle, brake and gear -> the car's continuous action box."""

    takes_clicks = False
    steers = True

    def __init__(self, env: Any) -> None:
        self.env = env
        if not isinstance(env.action_space, spaces.Box):
            raise ConfigError(
                f"{_env_name(env)}: a car controller needs a Box action space, "
                f"got {env.action_space}"
            )
        if not hasattr(env.unwrapped, "action_from_controls"):
            raise ConfigError(f"{_env_name(env)}: a car env must provide 'action_from_controls'")
        for steering, throttle, brake, gear in (
            (0.0, 0.0, 0.0, FORWARD),
            (-1.0, 1.0, 1.0, REVERSE),
            (1.0, 1.0, 0.0, FORWARD),
        ):
            self.action(ControlState(steering, throttle, brake, gear))

    def control_for(self, intent: Any) -> ControlState:
        """The control state of a demonstrator's intent: (steering, throttle, brake, gear)."""
        steering, throttle, brake, gear = intent
        return ControlState(steering, throttle, brake, int(gear))

    def cell_at(self, world: tuple[float, float]) -> None:
        """Clicks do not drive a car."""
        return None

    def action(self, control: ControlState) -> np.ndarray:
        action = np.asarray(
            self.env.unwrapped.action_from_controls(
                control.steering, control.throttle, control.brake, control.gear
            ),
            dtype=self.env.action_space.dtype,
        )
        if not self.env.action_space.contains(action):
            raise ConfigError(
                f"{_env_name(self.env)}: action_from_controls({control.steering}, "
                f"{control.throttle}, {control.brake}, {control.gear}) gave {action.tolist()}, "
                f"outside the action space {self.env.action_space}"
            )
        return action


Controller = GridController | CarController


def make_controller(env: Any) -> Controller:
    """The controller for an env, chosen by what its unwrapped env offers."""
    unwrapped = env.unwrapped
    if hasattr(unwrapped, "action_towards"):
        return GridController(env)
    if hasattr(unwrapped, "action_from_controls"):
        return CarController(env)
    raise ConfigError(
        f"{_env_name(env)} has neither action_towards (grid) nor action_from_controls (car); "
        "no input controller can drive it"
    )
