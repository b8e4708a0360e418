"""Every registered env in everyday gymnasium and SB3 use: `utils.play`, `RecordVideo`,
`make_vec_env` and `PPO` by id, and registration by `import peg_studio` alone."""

import subprocess
import sys
import warnings

import gymnasium
import matplotlib
import numpy as np
import pygame
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

from peg_studio.worlds import env_ids, world_of

ENV_IDS = list(env_ids())


@pytest.fixture
def play(monkeypatch):
    """gymnasium's `play`, leaving the process as it was: importing it selects matplotlib's
    TkAgg backend (put back; it warns where Tk is missing), and it ends with `pygame.quit()`,
    which would invalidate the fonts other tests have loaded (only the display is closed)."""
    backend = matplotlib.get_backend()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        from gymnasium.utils.play import play

    matplotlib.use(backend)
    monkeypatch.setattr(pygame, "quit", pygame.display.quit)
    return play


def no_controls(env):
    """The action when no key is held: a driving world's idle controls, else action 0."""
    controls = getattr(env.unwrapped, "action_from_controls", None)
    return controls(0.0, 0.0, 0.0) if controls else 0


def scripted_keys(monkeypatch, frames):
    """Post each frame's key events into SDL's queue as `play` reads it, then close its window."""
    script = iter(frames)
    read = pygame.event.get

    def get(*args, **kwargs):
        for kind, key in next(script, [(pygame.QUIT, None)]):
            event = pygame.event.Event(pygame.QUIT) if key is None else None
            pygame.event.post(event or pygame.event.Event(kind, key=key))
        return read(*args, **kwargs)

    monkeypatch.setattr(pygame.event, "get", get)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_play_runs_the_env_from_scripted_keys(env_id, play, monkeypatch):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    keys = env.unwrapped.get_keys_to_action()
    key, expected = next((k, a) for k, a in keys.items() if len(k) == 1)
    held = [[(pygame.KEYDOWN, ord(key))], [], [], [(pygame.KEYUP, ord(key))], [], []]
    scripted_keys(monkeypatch, held)
    steps = []
    play(
        env,
        fps=120,
        noop=no_controls(env),
        wait_on_player=world_of(env_id).turn_based,
        callback=lambda obs, next_obs, action, *rest: steps.append(action),
    )
    assert steps, "play stepped the env"
    pressed = [a for a in steps if np.array_equal(a, expected)]
    assert len(pressed) >= 2  # the key was held over several frames
    if world_of(env_id).turn_based:
        assert len(pressed) == len(steps)  # nothing moves while no key is held


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_video_writes_an_mp4(env_id, tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gymnasium.make(env_id, render_mode="rgb_array")
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda episode: True)
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(15):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 1000


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_env_by_id_renders_frames(env_id):
    vec_env = make_vec_env(env_id, n_envs=2, seed=0)
    observations = vec_env.reset()
    assert len(observations) == 2
    assert vec_env.render_mode == "rgb_array"  # SB3 asked for it and got it
    frames = vec_env.get_images()
    assert len(frames) == 2 and all(frame.ndim == 3 for frame in frames)
    vec_env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_ppo_trains_on_the_env_by_id(env_id):
    model = PPO("MlpPolicy", env_id, n_steps=32, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=32)
    observation = model.get_env().reset()
    action, _ = model.predict(observation, deterministic=True)
    assert model.get_env().action_space.contains(action[0])


def test_import_peg_studio_registers_the_ids_without_importing_an_env():
    code = (
        "import sys, gymnasium, peg_studio\n"
        "assert {'peg_studio/GridWorld-v0', 'peg_studio/Car2D-v0'} <= set(gymnasium.registry)\n"
        "loaded = [m for m in sys.modules if m.startswith('peg_studio.worlds.') and 'env' in m]\n"
        "assert loaded == [] and 'torch' not in sys.modules, loaded\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("module", ["peg_studio", "peg_studio.sim"])
def test_the_module_prefix_form_registers_in_a_fresh_interpreter(module):
    code = (
        "import gymnasium\n"
        f"env = gymnasium.make('{module}:peg_studio/GridWorld-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "assert env.render().ndim == 3\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
