"""The mobile robot: a MiR100-like differential drive navigating to a goal among obstacles.

Its recipe: a reward model regressed on the PeGLearn-scored demonstrations
(or the paper-style expert reward), PPO or TQC on it, seeded test episodes
(`peg_studio.worlds.robot.recipe`).
"""

from peg_studio.worlds import Budget, World

DEFAULT_TIMESTEPS = 150_000
"""Training timesteps of a robot policy unless told otherwise (the robot experiment's budget)."""

WORLD = World(
    name="robot",
    package=__name__,
    envs={"peg_studio/MobileRobot-v0": "peg_studio.worlds.robot.env:RobotEnv"},
    demonstrators=("good", "noisy", "bad", "bad-wander"),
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
    policy_glob="*_*.pt",
    agents=("ppo", "tqc"),
)
