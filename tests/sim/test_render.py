"""Gymnasium rendering through the canvas: every registered env, rgb_array and human."""

import subprocess
import sys

import gymnasium
import numpy as np
import pygame
import pytest

from peg_studio.errors import RenderModeError
from peg_studio.sim.render import RENDER_MODES, ImageCanvas, draw_image, render_frame
from peg_studio.worlds import env_ids
from peg_studio.worlds.grid.env import GridWorldEnv

ENV_IDS = list(env_ids())


def test_image_canvas_draws_roles_in_their_colours():
    env = GridWorldEnv(desc=("SH", "FG"), slip=0.0)
    env.reset(seed=0)
    canvas = ImageCanvas(env.world_bounds, pixels_per_unit=10)
    env.draw(canvas)
    image = canvas.image
    assert image.size == (20, 20)
    assert image.getpixel((15, 2)) == (52, 58, 64)  # the obstacle cell, top right
    assert image.getpixel((15, 15)) == (76, 175, 80)  # the goal, bottom right
    assert image.getpixel((5, 5)) == (229, 57, 53)  # the agent at the start


def test_a_y_up_world_is_drawn_with_its_top_at_the_top():
    canvas = ImageCanvas((0, 0, 4, 2), pixels_per_unit=10, y_up=True)
    canvas.rect(0, 1, 4, 1, "goal")  # the upper half of the world
    assert canvas.image.getpixel((20, 5)) == (76, 175, 80)
    assert canvas.image.getpixel((20, 15)) != (76, 175, 80)


def test_every_role_has_a_colour_including_the_hard_spec_limits():
    canvas = ImageCanvas((0, 0, 2, 1), pixels_per_unit=10)
    canvas.rect(0, 0, 1, 1, "limit")
    assert canvas.image.getpixel((5, 5)) != canvas.image.getpixel((15, 5))


def test_frames_have_even_sides_for_video_encoders():
    env = GridWorldEnv(desc=("SFG",), slip=0.0)  # 3 x 1 cells: 144 x 48 pixels
    env.reset(seed=0)
    assert render_frame(env).shape == (48, 144, 3)
    odd = GridWorldEnv(desc=("S" + "F" * 13 + "G",), slip=0.0)  # 15 cells: 640 x 43 pixels
    odd.reset(seed=0)
    image = draw_image(odd)
    assert image.size == (640, 43)
    frame = render_frame(odd)
    assert frame.shape == (44, 640, 3)
    assert np.array_equal(frame[: image.height, : image.width], np.asarray(image))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_metadata_states_the_modes_and_an_integer_frame_rate(env_id):
    env = gymnasium.make(env_id)
    assert env.metadata["render_modes"] == list(RENDER_MODES)
    fps = env.metadata["render_fps"]
    assert isinstance(fps, int) and fps > 0  # gymnasium's play() insists on an int
    env.reset(seed=0)
    assert env.render_mode is None and env.render() is None
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_frames_follow_the_episode_and_repeat_with_the_seed(env_id):
    def frames(seed):
        env = gymnasium.make(env_id, render_mode="rgb_array")
        env.reset(seed=seed)
        env.action_space.seed(seed)
        shown = [env.render()]
        for _ in range(20):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            shown.append(env.render())
            if terminated or truncated:
                break
        env.close()
        return shown

    first = frames(3)
    assert all(f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3 for f in first)
    assert all(f.shape[0] % 2 == 0 and f.shape[1] % 2 == 0 for f in first)
    assert any(not np.array_equal(first[0], f) for f in first[1:])  # the agent moved
    assert all(np.array_equal(a, b) for a, b in zip(first, frames(3), strict=True))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_an_unknown_mode_is_a_one_line_type_error_as_sb3_expects(env_id):
    expected = r"no render mode 'ansi'; valid modes: rgb_array"
    with (
        pytest.warns(UserWarning, match="not in the possible render_modes"),
        pytest.raises(RenderModeError, match=expected) as e,
    ):
        gymnasium.make(env_id, render_mode="ansi")
    assert isinstance(e.value, TypeError) and "\n" not in str(e.value)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_human_mode_shows_the_rgb_array_frame_after_reset_and_step(env_id):
    env = gymnasium.make(env_id, render_mode="human")
    twin = gymnasium.make(env_id, render_mode="rgb_array")
    env.reset(seed=5)
    twin.reset(seed=5)
    action = twin.action_space.sample()
    env.step(action)
    twin.step(action)
    shown = pygame.surfarray.array3d(pygame.display.get_surface()).swapaxes(0, 1)
    assert np.array_equal(shown, twin.render())
    assert env.render() is None
    env.close()
    twin.close()
    assert not pygame.display.get_init()


def test_rgb_array_needs_no_pygame():
    code = (
        "import sys\nsys.modules['pygame'] = None\n"
        "import gymnasium, peg_studio\n"
        "for env_id in peg_studio.worlds.env_ids():\n"
        "    env = gymnasium.make(env_id, render_mode='rgb_array')\n"
        "    env.reset(seed=0)\n"
        "    assert env.render().shape[2] == 3\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
