"""The grid world: a slippery FrozenLake-like map a person crosses by clicking cells.

Its recipe: ramp rewards per cell from the PeGLearn-scored demonstrations,
modified Double Q-learning on them, greedy trials for evaluation
(`peg_studio.worlds.grid.recipe`).
"""

from peg_studio.worlds import Budget, World

WORLD = World(
    name="grid",
    package=__name__,
    envs={"peg_studio/GridWorld-v0": "peg_studio.worlds.grid.env:GridWorldEnv"},
    demonstrators=("good", "careful", "noisy", "bad"),
    turn_based=True,
    learner="Double-Q",
    reward_sources=("learned", "manual"),
    budget=Budget(unit="episodes", default=None, default_text="50 per state"),
    policy_glob="policy.npz",
    previews_rewards=True,
)
