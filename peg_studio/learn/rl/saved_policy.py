"""A saved policy rebuilt: the network built from its JSON for the task's env, the weights
loaded as tensors (never unpickled), and the reward model saved beside it.

Every world's recipe saves its policies the same way (`ppo_<reward>.pt` or
`tqc_<reward>.pt` with a JSON beside it), so one loader serves them all and a
file that does not fit its env gets the same one-line error everywhere.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import PegError
from peg_studio.learn.car_reward_model import CarRewardModel
from peg_studio.learn.tensors import load_tensors

if TYPE_CHECKING:
    from peg_studio.tasks import Task

__all__ = ["check_policy_task", "policy_spaces", "rebuild_policy", "saved_reward_model"]


def policy_spaces(observation_space: Any, action_space: Any) -> dict[str, Any]:
    """The shapes a policy's network was built for (JSON), checked when it is rebuilt."""
    return {
        "observation_shape": list(observation_space.shape),
        "action_shape": list(action_space.shape),
    }


def check_policy_task(path: Path, metadata: Mapping[str, Any], task: Task) -> None:
    """A policy replays only on the task it was trained on."""
    if metadata.get("task") != task.name:
        raise PegError(
            f"{path} was trained on task {metadata.get('task')!r}, not {task.name!r}; "
            f"pass --task {metadata.get('task')}"
        )


def saved_reward_model(path: Path, metadata: Mapping[str, Any]) -> CarRewardModel | None:
    """The learned reward model saved beside the policy (None for a hand-written reward)."""
    name = metadata.get("reward_model")
    return CarRewardModel.load(path.parent / name) if name else None


def rebuild_policy(
    path: Path,
    metadata: Mapping[str, Any],
    env: Any,
    algorithm: type,
    sb3_kwargs: Mapping[str, Any],
) -> Any:
    """An SB3 `algorithm` built for `env` with the saved settings, holding the saved weights.

    Only the network is needed, so the rollout or replay buffer is the smallest SB3 allows.
    """
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    built = policy_spaces(env.observation_space, env.action_space)
    if metadata.get("spaces") != built:
        raise PegError(
            f"{path.with_suffix('.json')}: the policy was built for spaces "
            f"{metadata.get('spaces')}, but the task's env has {built}; train it again"
        )
    kwargs = dict(sb3_kwargs)
    if issubclass(algorithm, OffPolicyAlgorithm):
        kwargs["buffer_size"] = 1
    else:
        kwargs["n_steps"], kwargs["batch_size"] = 2, 2
    model = algorithm("MlpPolicy", env, device="cpu", verbose=0, **kwargs)
    try:
        model.policy.load_state_dict(load_tensors(path, "policy's weights"))
    except (RuntimeError, TypeError, AttributeError) as error:
        raise PegError(
            f"{path}: not the weights of the policy its JSON describes; train it again"
        ) from error
    return model
