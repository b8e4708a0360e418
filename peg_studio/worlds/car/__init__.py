"""The 2D car: a kinematic car driven to a goal past obstacles, by keys, a wheel or CAN.

Its recipe: a reward model regressed on the PeGLearn-scored demonstrations
(or the hand-written expert reward), PPO on it, deterministic test episodes
(`peg_studio.worlds.car.recipe`).
"""

from peg_studio.worlds import Budget, World

DEFAULT_TIMESTEPS = 614_400
"""PPO timesteps of a car policy unless told otherwise (the car experiment's budget): 300
rollouts of 32 cars x 64 steps, about 60 s of one core; the training episodes' goal rate
has reached about 90 % on every seed measured by then (docs/results/car.md)."""
QUICK_PRESET = "quick (200k steps)"
"""The studio's first budget: a policy that reaches the goal within about 30 s."""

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
            QUICK_PRESET: 204_800,
            "standard (600k steps)": DEFAULT_TIMESTEPS,
            "long (1.2M steps)": 2 * DEFAULT_TIMESTEPS,
        },
    ),
    policy_glob="ppo_*.pt",
    training_imports=(
        "stable_baselines3",
        "torch._dynamo",  # torch imports it at the first optimizer: about 2 s of CPU
        "peg_studio.learn.car_reward",
        "peg_studio.learn.rl.callbacks",
        "peg_studio.learn.rl.car_vec_env",
        "peg_studio.learn.rl.ppo",
    ),
)
