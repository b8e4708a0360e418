"""Gymnasium environments people demonstrate in; numpy and pymunk only, never pygame.

Importing this package registers the envs under versioned ids with string
entry points, so `gymnasium.make("peg_studio/GridWorld-v0")` works and the
env modules load only when used.
"""

from __future__ import annotations

import gymnasium

__all__ = ["CAR_ENV_ID", "ENV_KINDS", "GRID_ENV_ID"]

GRID_ENV_ID = "peg_studio/GridWorld-v0"
CAR_ENV_ID = "peg_studio/Car2D-v0"

_ENTRY_POINTS = {
    GRID_ENV_ID: "peg_studio.sim.grid_world:GridWorldEnv",
    CAR_ENV_ID: "peg_studio.sim.car:CarEnv",
}
ENV_KINDS = {GRID_ENV_ID: "grid", CAR_ENV_ID: "car"}
"""The kind of each registered env: which demonstrators, learners and views apply."""

for _env_id, _entry_point in _ENTRY_POINTS.items():
    if _env_id not in gymnasium.registry:
        gymnasium.register(id=_env_id, entry_point=_entry_point)
