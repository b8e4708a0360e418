"""The highway: a multi-lane road with IDM/MOBIL traffic on highway-env, driven by keys,
a wheel or CAN (the paper's CARLA driving study).

Its recipe: a reward regressed from the demonstrations scored under the
performance graph (the car's recipe; or the hand-written expert reward), PPO
on it, seeded test episodes (`peg_studio.worlds.highway.recipe`).
"""

from peg_studio.worlds import Budget, World

DEFAULT_TIMESTEPS = 150_000
"""PPO timesteps of a highway policy unless told otherwise (the highway experiment's budget)."""

WORLD = World(
    name="highway",
    package=__name__,
    envs={"peg_studio/Highway-v0": "peg_studio.worlds.highway.env:HighwayEnv"},
    demonstrators=("good", "noisy", "tailgater", "weaver", "speeder"),
    turn_based=False,
    learner="PPO",
    reward_sources=("learned", "manual", "expert"),
    budget=Budget(
        unit="timesteps",
        default=DEFAULT_TIMESTEPS,
        default_text=f"{DEFAULT_TIMESTEPS:,}",
        presets={
            "quick (10k steps)": 10_000,
            "standard (50k steps)": 50_000,
            "long (150k steps)": 150_000,
        },
    ),
    policy_glob="ppo_*.pt",
)
