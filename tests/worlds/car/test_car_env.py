"""The 2D car: closed-form kinematics, noise, events, sensors, controls and drawing."""

import math

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.tasks import load_task
from peg_studio.worlds.car.env import CarConfig, CarControls, CarEnv, CarState

EXACT = {"noise_std_m_s": 0.0, "start_jitter_m": 0.0, "start_jitter_rad": 0.0}
COAST = [0.0, 0.0, 1.0]


def exact_env(**config):
    env = CarEnv(**{**EXACT, "layout": "open", **config})
    env.reset(seed=0)
    return env


def test_straight_line_at_constant_speed():
    env = exact_env()
    env.state = CarState(x=5.0, y=4.0, theta=0.3, v=4.0)
    for step in range(1, 31):
        _, _, terminated, _, info = env.step(COAST)
        t = step * env.step_seconds
        assert info["signals"]["x"] == pytest.approx(5.0 + 4.0 * math.cos(0.3) * t, abs=1e-9)
        assert info["signals"]["y"] == pytest.approx(4.0 + 4.0 * math.sin(0.3) * t, abs=1e-9)
        assert info["signals"]["v"] == 4.0 and info["signals"]["theta"] == pytest.approx(0.3)
        assert not terminated
    assert info["signals"]["t"] == pytest.approx(3.0)


@pytest.mark.parametrize("wheelbase,psi", [(1.0, 0.3), (2.5, -0.45)])
def test_fixed_steering_angle_drives_a_circle_of_radius_l_over_tan_psi(wheelbase, psi):
    env = exact_env(wheelbase_m=wheelbase, sim_hz=50.0, control_hz=10.0)
    start = CarState(x=15.0, y=12.5, theta=0.0, v=2.0, psi=psi)
    env.state = start
    radius = wheelbase / math.tan(psi)  # > 0: a right turn, the centre on the car's right
    centre = (start.x + radius * math.sin(start.theta), start.y - radius * math.cos(start.theta))
    steering = psi / env.config.max_steer_rad
    for _ in range(40):
        env.step([0.0, steering, 1.0])
        s = env.state
        assert math.hypot(s.x - centre[0], s.y - centre[1]) == pytest.approx(abs(radius), abs=1e-9)
        assert s.psi == pytest.approx(psi) and s.dtheta == pytest.approx(
            -2.0 * math.tan(psi) / wheelbase
        )
    travelled = 40 * env.step_seconds * 2.0
    expected_heading = (-travelled / radius + math.pi) % (2 * math.pi) - math.pi
    assert env.state.theta == pytest.approx(expected_heading, abs=1e-9)


@pytest.mark.parametrize("gear", [1, -1])
def test_positive_steering_is_the_drivers_right(gear):
    """Forward, steering right turns clockwise (y up); in reverse the nose swings left."""
    env = exact_env()
    env.state = CarState(x=15.0, y=12.5, theta=0.0, v=0.0)
    for _ in range(10):
        env.step(env.action_from_controls(1.0, 0.5, 0.0, gear))
    s = env.state
    assert s.psi > 0
    if gear == 1:
        assert s.theta < -0.1 and s.y < 12.5  # clockwise: heading east, it bends south
    else:
        assert s.theta > 0.1 and s.y < 12.5  # backing up to the right, the nose turns left


def test_full_throttle_from_rest_and_the_speed_limit():
    env = exact_env()
    env.state = CarState(x=5.0, y=5.0, theta=0.0, v=0.0)
    for _ in range(10):  # 1 s at 3 m/s^2
        env.step([1.0, 0.0, 1.0])
    assert env.state.v == pytest.approx(3.0)
    assert env.state.x == pytest.approx(5.0 + 0.5 * 3.0 * 1.0**2)
    assert env.state.dv == pytest.approx(3.0)
    for _ in range(30):
        env.step([1.0, 0.0, 1.0])
    assert env.state.v == env.config.max_speed_m_s


def test_brake_stops_without_reversing_and_reverse_gear_backs_up():
    env = exact_env()
    env.state = CarState(x=10.0, y=10.0, theta=0.0, v=3.0)
    for _ in range(10):
        env.step([-1.0, 0.0, 1.0])
    assert env.state.v == 0.0
    stopped_x = env.state.x
    for _ in range(10):
        env.step(env.action_from_controls(0.0, 1.0, 0.0, -1))
    assert env.state.v == -env.config.max_reverse_speed_m_s
    assert env.state.x < stopped_x


def test_steering_rate_is_limited():
    env = exact_env()
    env.state = CarState(x=10.0, y=10.0, theta=0.0, v=1.0)
    env.step([0.0, 1.0, 1.0])
    rate = env.config.max_steer_rate_rad_s
    assert env.state.psi == pytest.approx(min(rate * env.step_seconds, env.config.max_steer_rad))


@pytest.mark.parametrize("v0", [4.5, -1.8])
def test_rolling_resistance_slows_a_coasting_car_at_a_constant_rate(v0):
    """v(t) = v0 - r t until rest at v0 / r, x(t) = v0 t - r t^2 / 2; then it stays put."""
    r, sign = 1.5, math.copysign(1.0, v0)
    env = exact_env(rolling_resistance_m_s2=r)
    env.state = CarState(x=15.0, y=12.5, theta=0.0, v=v0)
    steps_to_rest = round(abs(v0) / r / env.step_seconds)  # 30 and 12 steps of 0.1 s
    for step in range(1, steps_to_rest):
        env.step(COAST)
        t = step * env.step_seconds
        assert env.state.v == pytest.approx(v0 - sign * r * t, abs=1e-9)
        assert env.state.x == pytest.approx(15.0 + v0 * t - sign * r * t * t / 2, abs=1e-9)
        assert env.state.dv == pytest.approx(-sign * r)
    env.step(COAST)
    assert env.state.v == pytest.approx(0.0, abs=1e-9)
    assert env.state.x == pytest.approx(15.0 + sign * v0**2 / (2 * r), abs=1e-9)
    for _ in range(10):
        env.step(COAST)
    assert env.state.v == 0.0
    assert env.state.x == pytest.approx(15.0 + sign * v0**2 / (2 * r), abs=1e-9)


def test_rolling_resistance_takes_its_share_of_the_throttle():
    env = exact_env(rolling_resistance_m_s2=1.0)
    env.state = CarState(x=5.0, y=5.0, theta=0.0, v=0.0)
    for _ in range(10):  # 1 s at 3 - 1 m/s^2
        env.step([1.0, 0.0, 1.0])
    assert env.state.v == pytest.approx(2.0)
    env.state = CarState(x=5.0, y=5.0, theta=0.0, v=0.0)
    env.step([0.3, 0.0, 1.0])  # 0.9 m/s^2 of throttle does not overcome 1 m/s^2 of resistance
    assert env.state.v == 0.0 and env.state.x == 5.0


def test_process_noise_has_the_configured_spread():
    env = CarEnv(layout="open", noise_std_m_s=0.2, start_jitter_m=0.0, start_jitter_rad=0.0)
    env.reset(seed=5)
    errors = []
    for _ in range(400):
        env.state = CarState(x=15.0, y=12.5, theta=0.0, v=0.0)
        env.step(COAST)
        errors += [env.state.dx, env.state.dy]
    errors = np.array(errors)
    assert abs(errors.mean()) < 0.02 and errors.std() == pytest.approx(0.2, rel=0.1)


def test_collision_terminates_with_a_penalty():
    env = exact_env(layout="paper")
    env.state = CarState(x=8.0, y=12.5, theta=0.0, v=4.0)
    for _ in range(50):
        _, reward, terminated, _, info = env.step(COAST)
        if terminated:
            break
    assert info["event"] == "collision" and reward < -5
    assert info["signals"]["d_obs"] < env.config.car_radius_m
    assert env.state.x < 12.0


def test_leaving_the_workspace_terminates():
    env = exact_env()
    env.state = CarState(x=28.0, y=12.0, theta=0.0, v=5.0)
    for _ in range(20):
        *_, terminated, _, info = env.step(COAST)
        if terminated:
            break
    assert info["event"] == "left_workspace" and info["signals"]["x"] > 30.0


def test_reaching_the_goal_terminates_with_a_bonus():
    env = exact_env()
    gx, gy = env.goal
    env.state = CarState(x=gx - 3.0, y=gy, theta=0.0, v=3.0)
    for _ in range(20):
        _, reward, terminated, _, info = env.step(COAST)
        if terminated:
            break
    assert info["event"] == "goal" and reward > 10 and info["signals"]["d_goal"] < 1.0


def test_truncation_at_max_steps():
    env = exact_env(max_steps=5)
    flags = [env.step(COAST)[2:4] for _ in range(5)]
    assert flags[-1] == (False, True) and not any(any(f) for f in flags[:-1])


def test_obstacle_distance_is_signed_and_finite_without_obstacles():
    env = exact_env(layout="paper")  # one 6 x 6 box centred at (15, 12.5)
    assert env.obstacle_distance(15.0, 8.5) == pytest.approx(1.0)
    assert env.obstacle_distance(15.0, 12.5) == pytest.approx(-3.0)
    assert env.obstacle_distance(8.0, 12.5) == pytest.approx(4.0)
    assert exact_env().obstacle_distance(15.0, 12.5) == pytest.approx(math.hypot(30.0, 25.0))
    roundabout = exact_env(layout="roundabout")  # a disc of radius 4 at (15, 12.5)
    assert roundabout.obstacle_distance(15.0, 20.0) == pytest.approx(3.5)


def test_range_sensors_see_obstacles_and_walls():
    env = exact_env(layout="paper", sensors=True, n_rays=4, sensor_range_m=10.0)
    env.state = CarState(x=8.0, y=12.5, theta=0.0, v=0.0)
    ahead, left, behind, right = env.ranges()
    assert ahead == pytest.approx(4.0)  # the box face at x = 12
    assert behind == pytest.approx(8.0)  # the wall at x = 0
    assert left == 10.0 and right == 10.0  # nothing within range
    observation, *_ = env.step(COAST)
    assert observation.shape == (13,) and env.observation_space.contains(observation)


def test_observation_layout():
    env = exact_env()
    env.state = CarState(x=5.0, y=6.0, theta=0.5, v=2.0, psi=0.1)
    observation, *_ = env.step([0.0, 0.1 / env.config.max_steer_rad, 1.0])
    s = env.state
    assert observation == pytest.approx(
        np.array([s.x, s.y, s.theta, s.v, s.dx, s.dy, s.dtheta, s.dv, s.psi], np.float32)
    )
    assert s.dx == pytest.approx(2.0 * math.cos(0.5), rel=0.05)


def test_action_from_controls():
    assert CarEnv.action_from_controls(0.5, 1.0, 0.0, 1).tolist() == [1.0, 0.5, 1.0]
    assert CarEnv.action_from_controls(-1.0, 0.25, 0.75, -1).tolist() == [-0.5, -1.0, -1.0]
    controls = CarControls(steering=0.2, throttle=0.5, brake=0.0, gear=-1)
    assert CarEnv.action_from_controls(*controls).tolist() == pytest.approx([0.5, 0.2, -1.0])
    with pytest.raises(ConfigError, match=r"steering must be in \[-1, 1\]"):
        CarEnv.action_from_controls(1.5, 0.0, 0.0, 1)
    with pytest.raises(ConfigError, match="brake must be in"):
        CarEnv.action_from_controls(0.0, 0.0, 2.0, 1)
    with pytest.raises(ConfigError, match="gear must be"):
        CarEnv.action_from_controls(0.0, 0.0, 0.0, 0)


@pytest.mark.parametrize(
    "config,message",
    [
        ({"layout": "maze"}, "unknown car layout 'maze'; valid layouts: paper"),
        ({"sim_hz": 25.0}, "whole multiple of control_hz"),
        ({"max_speed_m_s": 0}, "max_speed_m_s must be > 0"),
        ({"noise_std_m_s": -1.0}, "noise_std_m_s must be >= 0"),
        ({"rolling_resistance_m_s2": -0.5}, "rolling_resistance_m_s2 must be >= 0"),
        ({"max_steer_rad": 2.0}, "below pi/2"),
        ({"sensor": True}, "unknown key 'sensor'; valid keys: layout"),
    ],
)
def test_bad_config_is_a_clear_error(config, message):
    with pytest.raises(ConfigError, match=message):
        CarEnv(**config)


def test_bad_action_is_a_clear_error():
    env = exact_env()
    with pytest.raises(ConfigError, match="3 finite numbers"):
        env.step([0.0, 1.0])


def test_start_jitter_comes_from_the_seed():
    env = CarEnv()
    first, _ = env.reset(seed=1)
    second, _ = env.reset(seed=1)
    third, _ = env.reset(seed=2)
    assert np.array_equal(first, second) and not np.array_equal(first, third)
    assert abs(first[0] - 3.0) < 2.0


def test_draw_describes_the_scene():
    env = exact_env(layout="paper", sensors=True)
    env.step([1.0, 0.0, 1.0])
    canvas = RecordingCanvas()
    env.draw(canvas)
    assert env.world_bounds == (0.0, 0.0, 30.0, 25.0) and env.world_y_up
    (obstacle,) = canvas.by_role("obstacle")
    assert obstacle.kind == "polygon" and obstacle.args[0][0] == (12.0, 9.5)
    (goal,) = canvas.by_role("goal")
    assert goal.args == (27.0, 22.0, 1.0)
    assert len(canvas.by_role("sensor")) == env.config.n_rays
    (car,) = canvas.by_role("agent")
    xs = [x for x, _ in car.args[0]]
    assert max(xs) - min(xs) == pytest.approx(2.0, abs=0.2)
    assert canvas.by_role("trail")


def test_car_2d_paper_is_car_2d_with_the_papers_frictionless_car():
    studio, paper = load_task("car-2d"), load_task("car-2d-paper")
    assert studio.env_config["rolling_resistance_m_s2"] > 0
    assert CarConfig().rolling_resistance_m_s2 == 0.0  # the env's own default is the paper's
    without = {k: v for k, v in studio.env_config.items() if k != "rolling_resistance_m_s2"}
    assert dict(paper.env_config) == without
    assert paper.specs == studio.specs and paper.manual_dag == studio.manual_dag
    coasting = paper.make_env(noise_std_m_s=0.0).unwrapped
    coasting.reset(seed=0)
    coasting.state = CarState(x=5.0, y=5.0, theta=0.0, v=3.0)
    for _ in range(20):
        coasting.step(COAST)
    assert coasting.state.v == 3.0
