"""Worlds as plug-ins: one package per world, found through one registry.

A world package (`peg_studio/worlds/<name>/`) holds the world's env(s), its
synthetic demonstrators and its learning recipe (how rewards are inferred from
scored demonstrations, which learner trains on them, how a policy is evaluated
and rolled out, what its policy files are); its `__init__.py` defines `WORLD`,
a `World` made of plain data, so that looking a world up imports nothing heavy.
The CLI, the studio, the input layer and the experiments ask `world_of(task)`
what to do instead of branching on env ids. `register_envs()` registers every
world's envs with gymnasium under their versioned ids (`import peg_studio` does it; the
string entry points import no world's env until one is made).

Adding a world: write its package and list it in `WORLD_PACKAGES`
(docs/architecture.md has the checklist).

Example:
    >>> world_of("peg_studio/GridWorld-v0").name
    'grid'
    >>> [world.name for world in all_worlds()]
    ['grid', 'car', 'highway', 'robot']
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

from peg_studio.errors import ConfigError

__all__ = [
    "WORLD_PACKAGES",
    "Budget",
    "World",
    "all_worlds",
    "env_ids",
    "register_envs",
    "world_of",
]

WORLD_PACKAGES = (
    "peg_studio.worlds.grid",
    "peg_studio.worlds.car",
    "peg_studio.worlds.highway",
    "peg_studio.worlds.robot",
)
"""Every world, by package, in the order the studio and `peg-studio tasks` list them."""


@dataclass(frozen=True)
class Budget:
    """How much a world's learner trains: the unit, its default and the studio's presets."""

    unit: str
    """The learner's unit of work, also the `peg-studio train` flag: "episodes", "timesteps"."""
    default: int | None
    """The default amount; None when the learner derives it from the env (`default_text`)."""
    default_text: str
    """The default as `--help` states it, e.g. "50 per state" or "1,200,000"."""
    presets: Mapping[str, int] = field(default_factory=dict)
    """The studio's choices (label -> amount); empty: the studio trains with the default."""


@dataclass(frozen=True)
class World:
    """A world as the rest of the program sees it; every field is plain data."""

    name: str
    """Short name shown to people and stored nowhere: "grid", "car"."""
    package: str
    """The world's package; its `recipe` module holds `RECIPE`, its `demonstrators` module
    `make_demonstrator(name, env, seed, **options)`."""
    envs: Mapping[str, str]
    """Registered env id -> gymnasium entry point ("module:Class")."""
    demonstrators: tuple[str, ...]
    """Names of its synthetic demonstrators (`bot:NAME`), the first being the best."""
    turn_based: bool
    """True: one env step per discrete input (a click); False: the env steps in real time
    at its control period (`env.unwrapped.step_seconds`)."""
    learner: str
    """The learner's name as the studio shows it: "Double-Q", "PPO"."""
    reward_sources: tuple[str, ...]
    """Where training rewards can come from: "learned" (PeGLearn), "manual" (the task's
    DAG), "expert" (a hand-written reward, if the world has one)."""
    budget: Budget
    policy_glob: str
    """The file name pattern of a trained policy in its folder ("policy.npz", "ppo_*.pt")."""
    previews_rewards: bool = False
    """Whether the recipe can show the inferred rewards before training (a heatmap)."""
    agents: tuple[str, ...] = ()
    """Learners a person chooses between (the recipe's `agent` option, the first the default);
    empty when the world has the one `learner`."""
    training_imports: tuple[str, ...] = ()
    """Modules its recipe imports to train, on first use (torch and stable-baselines3 come
    with them): the studio's worker process imports them while the person is on Train."""

    @property
    def recipe(self) -> Any:
        """The world's learning recipe (imported on first use: it pulls in the learners)."""
        return importlib.import_module(f"{self.package}.recipe").RECIPE

    def make_demonstrator(self, name: str, env: Any, seed: int, **options: Any) -> Any:
        """The synthetic demonstrator `name` for `env`; ConfigError for an unknown name."""
        if name not in self.demonstrators:
            raise ConfigError(
                f"unknown {self.name} demonstrator {name!r}; "
                f"valid names: {', '.join(self.demonstrators)}"
            )
        module = importlib.import_module(f"{self.package}.demonstrators")
        return module.make_demonstrator(name, env, seed, **options)


@cache
def all_worlds() -> tuple[World, ...]:
    """Every registered world, in `WORLD_PACKAGES` order."""
    return tuple(importlib.import_module(package).WORLD for package in WORLD_PACKAGES)


def env_ids() -> tuple[str, ...]:
    """Every registered env id, world by world."""
    return tuple(env_id for world in all_worlds() for env_id in world.envs)


def world_of(thing: Any) -> World:
    """The world of a task, an env id or an env (made with `gymnasium.make` or directly)."""
    env_id = thing if isinstance(thing, str) else getattr(thing, "env_id", None)
    if env_id is None and hasattr(thing, "unwrapped"):
        spec = getattr(thing, "spec", None) or getattr(thing.unwrapped, "spec", None)
        env_id = getattr(spec, "id", None)
        if env_id is None:
            entry_point = f"{type(thing.unwrapped).__module__}:{type(thing.unwrapped).__name__}"
            for world in all_worlds():
                if entry_point in world.envs.values():
                    return world
    for world in all_worlds():
        if env_id in world.envs:
            return world
    raise ConfigError(
        f"no world has the env {env_id or type(thing).__name__!r}; "
        f"registered env ids: {', '.join(env_ids())}"
    )


def register_envs() -> None:
    """Register every world's envs with gymnasium (string entry points: nothing is imported)."""
    import gymnasium

    for world in all_worlds():
        for env_id, entry_point in world.envs.items():
            if env_id not in gymnasium.registry:
                gymnasium.register(id=env_id, entry_point=entry_point)
