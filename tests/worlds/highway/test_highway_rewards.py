"""The highway's training rewards: the learned one fitted on the specs' signals and the time,
both ending a tailgating drive with the penalty at the step it comes too close."""

import pytest

from peg_studio.experiments.demonstrations import record_synthetic
from peg_studio.learn.scoring import graph_scores
from peg_studio.tasks import load_task
from peg_studio.worlds import world_of
from peg_studio.worlds.highway.recipe import fit_reward, make_training_env
from peg_studio.worlds.highway.rewards import REWARD_FEATURES


@pytest.fixture(scope="module")
def task():
    return load_task("highway")


@pytest.fixture(scope="module")
def model(task, tmp_path_factory):
    out = tmp_path_factory.mktemp("drives")
    sessions = record_synthetic(task, task.make_env(), ["good", "tailgater"], seed=3, out_dir=out)
    return fit_reward(task, sessions, graph_scores(sessions, task, "learned").scores, 0, None)


def test_the_learned_reward_reads_the_specs_signals_and_the_time(task, model):
    spec_signals = {"d_lane", "v", "safety_flag"}  # lane_centre, speed_limit, safe_distance
    assert model.features == REWARD_FEATURES and set(REWARD_FEATURES) == spec_signals | {"t"}
    assert "d_lead" not in model.features  # the margin no spec reads


@pytest.mark.parametrize("reward", ["learned", "expert"])
def test_coming_closer_than_d_safe_ends_the_episode_with_the_penalty(task, model, reward):
    env = make_training_env(task, reward, model)
    driver = world_of(task).make_demonstrator("tailgater", env, 4)
    observation, info = env.reset(seed=4)
    driver.reset(observation, info)
    while True:
        action = driver.to_action(driver.act(observation, info))
        observation, value, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert terminated and info["hard_violation"] and not info["all_satisfied"]
    assert info["signals"]["safety_flag"] == 1.0 and value < -env.penalty / 2
    env.close()
