"""Conformance of every registered env: gymnasium's checker and seeded determinism."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from peg_studio.worlds import env_ids, register_envs

register_envs()
CAR_ENV_ID = "peg_studio/Car2D-v0"

ENV_IDS = list(env_ids())
# Every registered env with its defaults, plus the configurations that change its spaces.
ENV_CASES = [(env_id, {}) for env_id in ENV_IDS] + [(CAR_ENV_ID, {"sensors": True})]
CASE_IDS = [f"{env_id}{'-' + '-'.join(config) if config else ''}" for env_id, config in ENV_CASES]


@pytest.mark.parametrize("env_id,config", ENV_CASES, ids=CASE_IDS)
def test_check_env_passes_without_warnings(env_id, config):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(env_id, **config)
        check_env(env.unwrapped)
        env.close()


def _rollout(env_id, config, seed, actions):
    env = gymnasium.make(env_id, **config)
    records = [env.reset(seed=seed)]
    for action in actions:
        records.append(env.step(action))
        if records[-1][2] or records[-1][3]:
            records.append(env.reset())
    env.close()
    return records


def _same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("env_id,config", ENV_CASES, ids=CASE_IDS)
def test_two_instances_in_lock_step_are_identical(env_id, config):
    space = gymnasium.make(env_id, **config).action_space
    space.seed(7)
    actions = [space.sample() for _ in range(300)]
    first = _rollout(env_id, config, 42, actions)
    second = _rollout(env_id, config, 42, actions)
    assert _same(first, second)
    other = _rollout(env_id, config, 43, actions)
    assert not _same(first, other)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_signals_at_reset_and_every_step(env_id):
    env = gymnasium.make(env_id)
    _, info = env.reset(seed=0)
    names = set(env.unwrapped.SIGNALS)
    assert set(info["signals"]) == names
    assert set(info["params"]) == set(env.unwrapped.PARAMS)
    for _ in range(20):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        assert set(info["signals"]) == names
        assert all(isinstance(value, float) for value in info["signals"].values())
        if terminated or truncated:
            break
