"""The mobile robot: a MiR100-like differential drive navigating to a goal among obstacles.

Its recipe: a reward model regressed on the PeGLearn-scored demonstrations
(or the paper-style expert reward), PPO or TQC on it, seeded test episodes
(`peg_studio.worlds.robot.recipe`).
"""

from collections.abc import Mapping

from peg_studio.worlds import Budget, World

AGENT_TIMESTEPS: Mapping[str, int] = {"ppo": 300_000, "tqc": 20_000}
"""Training timesteps per agent unless told otherwise: the robot experiment's budgets, chosen
on validation seeds (PPO still gained at 250,000; TQC did worse past 20,000), each within
15 minutes of one core's CPU. The studio trains with these (no presets): one amount for
both agents would be too short for PPO or too long for TQC."""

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
        default=None,
        default_text=", ".join(
            f"{steps:,} for {agent.upper()}" for agent, steps in AGENT_TIMESTEPS.items()
        ),
    ),
    policy_glob="*_*.pt",
    agents=tuple(AGENT_TIMESTEPS),
)
