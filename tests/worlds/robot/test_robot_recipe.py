"""The robot recipe's budget: each agent trains as long as the robot experiment measured."""

import pytest

from peg_studio.tasks import load_task
from peg_studio.worlds.robot import AGENT_TIMESTEPS, WORLD
from peg_studio.worlds.robot import learning as robot_learning
from peg_studio.worlds.training import TrainRequest


class Stopped(Exception):
    """Raised by the stand-in trainer once it has heard the budget."""


@pytest.mark.parametrize(
    ("agent", "budget", "expected"),
    [
        ("ppo", None, 300_000),
        ("tqc", None, 20_000),
        ("tqc", 5_000, 5_000),
    ],
)
def test_each_agent_trains_its_own_budget_unless_told(
    monkeypatch, tmp_path, agent, budget, expected
):
    heard = {}

    def train_robot_policy(task, agent, reward, *, total_timesteps, **options):
        heard[agent] = total_timesteps
        raise Stopped

    monkeypatch.setattr(robot_learning, "train_robot_policy", train_robot_policy)
    request = TrainRequest(source="expert", budget=budget, options={"agent": agent})
    with pytest.raises(Stopped):
        WORLD.recipe.train(load_task("mobile-robot"), [], request, tmp_path)
    assert heard == {agent: expected}


def test_the_studio_has_no_budget_presets_for_both_agents():
    assert WORLD.budget.presets == {} and WORLD.budget.default is None
    assert WORLD.agents == tuple(AGENT_TIMESTEPS)
    assert WORLD.budget.default_text == "300,000 for PPO, 20,000 for TQC"
