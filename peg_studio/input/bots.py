"""`bot:NAME`: a world's synthetic demonstrators (`World.make_demonstrator`) as an input source."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from peg_studio.input.base import InputSource
from peg_studio.input.control import ControlFrame
from peg_studio.input.controllers import Controller


class BotSource(InputSource):
    """Asks a demonstrator for its intent each tick; the intent goes through the controller."""

    def __init__(self, demonstrator: Any, controller: Controller) -> None:
        super().__init__(demonstrator.label, controller)
        self.demonstrator = demonstrator

    def reset(self, observation: Any, info: Mapping[str, Any]) -> None:
        self.demonstrator.reset(observation, info)

    def next_frame(self, observation: Any, info: Mapping[str, Any]) -> ControlFrame | None:
        control = self.controller.control_for(self.demonstrator.act(observation, info))
        return self.frame(control, control.to_raw())


def make_bot(name: str, env: Any, controller: Controller, seed: int) -> BotSource:
    from peg_studio.worlds import world_of

    return BotSource(world_of(env).make_demonstrator(name, env, seed), controller)
