"""The mobile robot's env: the gym contract, seeded layouts, the laser against analytic
distances, the power signal, the controls' signs and the drawing."""

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.tasks import load_task
from peg_studio.worlds.car.layouts import BoxObstacle, CircleObstacle
from peg_studio.worlds.robot.env import RobotEnv, RobotLayout


def layout(*obstacles, start=(5.0, 10.0, 0.0), goal=(15.0, 10.0)):
    return RobotLayout(start=start, goal=goal, obstacles=tuple(obstacles))


def test_check_env_and_the_task_env():
    check_env(RobotEnv(render_mode="rgb_array"))
    env = load_task("mobile-robot").make_env()
    assert env.unwrapped.observation_space.shape == (20,)
    assert env.unwrapped.laser_angles.shape == (1022,)


def test_same_seed_same_layout_and_run_other_seed_other_layout():
    def run(seed):
        env = RobotEnv()
        observation, _ = env.reset(seed=seed)
        observations = [observation]
        env.action_space.seed(seed)
        for _ in range(50):
            observations.append(env.step(env.action_space.sample())[0])
        return env.layout, np.array(observations)

    first, again, other = run(7), run(7), run(8)
    assert first[0] == again[0] and np.array_equal(first[1], again[1])
    assert first[0] != other[0]


def test_every_layout_has_three_obstacles_and_a_reachable_goal_clear_of_them():
    env = RobotEnv()
    kinds = set()
    for seed in range(40):
        env.reset(seed=seed)
        drawn = env.layout
        assert len(drawn.obstacles) == 3
        kinds |= {type(o) for o in drawn.obstacles}
        assert math.dist(drawn.start[:2], drawn.goal) >= 1.0
        for x, y in (drawn.start[:2], drawn.goal):
            assert 0 < x < 20 and 0 < y < 20 and env.obstacle_distance(x, y) >= 1.0
    assert kinds == {BoxObstacle, CircleObstacle}


def test_laser_readings_match_ray_box_and_ray_circle_distances():
    env = RobotEnv()
    box = BoxObstacle(x=9.0, y=10.0, width=2.0, height=4.0)  # near face at x = 8
    disc = CircleObstacle(x=5.0, y=15.0, radius=1.5)
    env.reset(options={"layout": layout(box, disc, start=(5.0, 10.0, 0.0))})
    scan = env.laser()
    assert scan.shape == (1022,)
    assert scan[0] == pytest.approx(8.0 - 5.0, abs=1e-6)  # straight ahead: the box's face
    # reading i points i * 2 pi / 1022 counter-clockwise of the heading
    for i in range(1022):
        angle = env.laser_angles[i]
        dx, dy = math.cos(angle), math.sin(angle)
        expected = [29.0]
        # the box: slab intersection
        t_low, t_high = -math.inf, math.inf
        for origin, d, low, high in ((5.0, dx, 8.0, 10.0), (10.0, dy, 8.0, 12.0)):
            if abs(d) < 1e-12:
                if not low <= origin <= high:
                    t_low, t_high = math.inf, -math.inf
                continue
            a, b = (low - origin) / d, (high - origin) / d
            t_low, t_high = max(t_low, min(a, b)), min(t_high, max(a, b))
        if t_low <= t_high and t_low > 0:
            expected.append(t_low)
        # the disc: |o + t d - c| = r
        ox, oy = 5.0 - 5.0, 10.0 - 15.0
        b = ox * dx + oy * dy
        disc_term = b * b - (ox * ox + oy * oy - 1.5**2)
        if disc_term >= 0 and -b - math.sqrt(disc_term) > 0:
            expected.append(-b - math.sqrt(disc_term))
        # the walls of the 20 m square
        for d, origin, wall in ((dx, 5.0, 0.0), (dx, 5.0, 20.0), (dy, 10.0, 0.0), (dy, 10.0, 20.0)):
            if abs(d) > 1e-12 and (wall - origin) / d > 0:
                expected.append((wall - origin) / d)
        assert scan[i] == pytest.approx(min(expected), abs=1e-6), f"reading {i}"


def test_the_observation_min_pools_16_sectors_and_has_the_goal_in_the_robots_frame():
    env = RobotEnv()
    box = BoxObstacle(x=9.0, y=10.0, width=2.0, height=4.0)  # its face 3 m to the right
    observation, info = env.reset(
        options={"layout": layout(box, start=(5.0, 10.0, math.pi / 2), goal=(5.0, 5.0))}
    )
    d_goal, bearing, v, omega = observation[:4]
    assert d_goal == pytest.approx(5.0) and abs(bearing) == pytest.approx(math.pi)
    assert (v, omega) == (0.0, 0.0)
    laser = observation[4:]
    assert len(laser) == 16 and info["signals"]["d_obs"] == pytest.approx(min(3.0, 5.0))
    # sector k is centred k x 22.5 degrees counter-clockwise of the heading (north here)
    assert laser[12] == pytest.approx(3.0)  # east: the box's face, its nearest point
    assert laser[0] == pytest.approx(10.0)  # north: the wall straight ahead
    assert laser[4] == pytest.approx(5.0)  # west: the wall
    # sectors without a shape's nearest point: the least is on an edge ray, 11.25 degrees
    # from the east (sector 13's, on the box's face) or from the north-east (sector 14's,
    # on the wall at y = 20; its other edge passes just above the box's corner at (8, 12))
    assert laser[13] == pytest.approx(3.0 / math.cos(math.radians(11.25)), rel=1e-5)
    assert laser[14] == pytest.approx(10.0 / math.cos(math.radians(33.75)), rel=1e-5)


def test_each_pooled_reading_is_the_least_laser_reading_of_its_sector():
    env = RobotEnv()
    rng = np.random.default_rng(3)
    sector = np.floor((env.laser_angles + env.sector_width / 2) / env.sector_width) % 16
    for seed in range(20):
        env.reset(seed=seed)
        for _ in range(int(rng.integers(0, 40))):
            env.step(rng.uniform(-1, 1, size=2).astype(np.float32))
        scan, (pooled, _) = env.laser(), env.pooled_laser()
        least = np.array([scan[sector == k].min() for k in range(16)])
        # the exact minimum: never above the discrete readings', the nearest obstacle's too
        assert np.all(pooled <= least + 1e-9)
        assert pooled.min() == pytest.approx(env.signals()["d_obs"])
        # and close to the readings' where the sector's minimum is near (a thin gap)
        near = least < 3.0
        assert np.all(least[near] - pooled[near] < 0.05)


def test_power_is_drawn_for_the_linear_and_the_angular_velocity():
    env = RobotEnv()
    env.reset(options={"layout": layout()})
    readings = []
    for action in ([0.0, 0.0], [1.0, 0.0], [-0.5, 0.0], [0.0, 1.0], [1.0, -1.0]):
        readings.append(env.step(np.array(action, dtype=np.float32))[4]["signals"]["power"])
    assert readings == pytest.approx([0.0, 30.0, 15.0, 3.0, 33.0])
    s = env.signals()
    assert (s["v"], s["omega"]) == pytest.approx((0.5, -0.7))


def test_mir100_limits_and_an_exact_arc():
    env = RobotEnv()
    env.reset(options={"layout": layout(start=(10.0, 10.0, 0.0), goal=(15.0, 15.0))})
    for _ in range(5):  # one second at full speed, straight
        env.step(np.array([2.0, 0.0], dtype=np.float32))  # clipped to the MiR100's 0.5 m/s
    assert (env.state.x, env.state.y) == pytest.approx((10.5, 10.0))
    steps = round(2 * math.pi / 0.7 * 5)  # about one full circle at 0.7 rad/s
    for _ in range(steps):
        env.step(np.array([1.0, 1.0], dtype=np.float32))
    radius = 0.5 / 0.7
    angle = steps * 0.2 * 0.7
    centre = (10.5, 10.0 + radius)
    assert env.state.x == pytest.approx(centre[0] + radius * math.sin(angle))
    assert env.state.y == pytest.approx(centre[1] - radius * math.cos(angle))


def test_steering_right_turns_clockwise_and_the_pedals_drive_forward_and_back():
    act = RobotEnv.action_from_controls
    assert act(0.0, 1.0, 0.0, 1).tolist() == [1.0, 0.0]
    assert act(0.0, 0.0, 1.0, 1).tolist() == [-1.0, 0.0]  # Down backs up
    assert act(0.0, 1.0, 0.0, -1).tolist() == [-1.0, 0.0]  # throttle in reverse
    assert act(1.0, 0.0, 0.0, 1).tolist() == [0.0, -1.0]  # right: omega < 0, clockwise
    with pytest.raises(ConfigError, match="steering"):
        act(1.5, 0.0, 0.0, 1)


def test_collision_and_goal_end_the_episode():
    env = RobotEnv()
    box = BoxObstacle(x=7.0, y=10.0, width=1.0, height=1.0)  # face at x = 6.5
    env.reset(options={"layout": layout(box, start=(5.0, 10.0, 0.0))})
    events = [env.step(np.array([1.0, 0.0], dtype=np.float32)) for _ in range(12)]
    ended = next(i for i, e in enumerate(events) if e[2])
    assert events[ended][4]["event"] == "collision"
    assert events[ended][4]["signals"]["d_obs"] < 0.4
    env.reset(options={"layout": layout(start=(5.0, 10.0, 0.0), goal=(6.0, 10.0))})
    results = [env.step(np.array([1.0, 0.0], dtype=np.float32)) for _ in range(9)]
    assert results[-1][2] and results[-1][4]["event"] == "goal"
    env.reset(seed=1)
    ends = [env.step(np.zeros(2, dtype=np.float32))[2:4] for _ in range(500)]
    assert ends[-1] == (False, True) and not any(any(end) for end in ends[:-1])


def test_draws_the_area_obstacles_goal_laser_and_robot_and_the_clearance_band():
    env = gymnasium.make("peg_studio/MobileRobot-v0")
    env.reset(seed=2)
    canvas = RecordingCanvas()
    env.unwrapped.draw(canvas)
    roles = [call.role for call in canvas.calls]
    assert roles.count("obstacle") == 3 and roles.count("sensor") == 16
    assert {"free", "goal", "agent", "start"} <= set(roles)
    band = RecordingCanvas()
    text = env.unwrapped.draw_limit(band, "d_obs", 0.7, keep_above=True)
    assert text == "within 0.7 m of an obstacle or wall"
    assert len(band.by_role("limit")) == 2 * 3 + 4 + 1
    assert env.unwrapped.draw_limit(band, "x", 20.0, keep_above=False) == "outside the area"
    assert env.unwrapped.draw_limit(band, "v", 1.0, keep_above=False) is None


def test_bad_config_and_layout_are_one_line_errors():
    with pytest.raises(ConfigError, match="max_linear_m_s must be > 0"):
        RobotEnv(max_linear_m_s=0.0)
    with pytest.raises(ConfigError, match="no free place"):
        RobotEnv(area_m=4.0, box_side_m=(3.0, 3.5), cylinder_radius_m=(1.5, 1.9)).reset(seed=0)
    with pytest.raises(ConfigError, match="RobotLayout"):
        RobotEnv().reset(options={"layout": "paper"})


def test_rgb_array_frames_show_the_robot_moving():
    env = gymnasium.make("peg_studio/MobileRobot-v0", render_mode="rgb_array")
    env.reset(seed=4)
    first = env.render()
    for _ in range(10):
        env.step(np.array([1.0, 0.5], dtype=np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert not np.array_equal(first, frame)
