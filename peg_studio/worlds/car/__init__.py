"""The 2D car: a kinematic car driven to a goal past obstacles, by keys, a wheel or CAN.

Its recipe: a reward model regressed on the PeGLearn-scored demonstrations
(or the hand-written expert reward), PPO on it, deterministic test episodes
(`peg_studio.worlds.car.recipe`).
"""

from peg_studio.worlds import Budget, World

DEFAULT_TIMESTEPS = 1_200_000
"""PPO timesteps of a car policy unless told otherwise (the car experiment's budget)."""

WORLD = World(
    name="car",
    package=__name__,
    envs={"peg_studio/Car2D-v0": "peg_studio.worlds.car.env:CarEnv"},
    demonstrators=("good", "noisy", "bad", "bad-exit", "bad-close"),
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
            "long (200k steps)": 200_000,
        },
    ),
    policy_glob="ppo_*.pt",
)
