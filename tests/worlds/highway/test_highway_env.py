"""The highway env: gymnasium's checks, seeds, signals against highway-env's geometry, controls,
drawing, and the pygame-free import of highway-env."""

import math
import subprocess
import sys

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.tasks import load_task
from peg_studio.worlds.highway.env import EGO_LENGTH_M, MPH, HighwayEnv
from peg_studio.worlds.highway.road import ROADS, build_network, node

CRUISE = [0.1, 0.0]


def drive(env, steps, action=CRUISE):
    infos = []
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated:
            break
    return infos


def test_passes_gymnasiums_env_checker():
    check_env(HighwayEnv(), skip_render_check=True)


def test_the_same_seed_gives_the_same_traffic_and_signals_another_seed_other_ones():
    def run(seed):
        env = HighwayEnv()
        _, info = env.reset(seed=seed)
        signals = [info["signals"]] + [i["signals"] for i in drive(env, 60)]
        traffic = [tuple(np.round(v.position, 9)) for v in env.road.vehicles]
        return signals, traffic

    assert run(3) == run(3)
    assert run(3)[1] != run(4)[1]


def test_lanes_are_366_wide_and_the_road_has_straight_and_curved_sections():
    env = HighwayEnv()
    lanes = env.network.lanes_list()
    assert {lane.width for lane in lanes} == {3.66}
    kinds = {type(lane).__name__ for lane in lanes}
    assert kinds == {"StraightLane", "CircularLane"}
    network = build_network(ROADS["curvy"], 3.66, 30.0)
    # sections join: each lane ends where the same lane of the next section begins
    for index in range(len(ROADS["curvy"].sections) - 1):
        for lane_id in range(3):
            here = network.get_lane((node(index), node(index + 1), lane_id))
            after = network.get_lane((node(index + 1), node(index + 2), lane_id))
            assert np.allclose(here.position(here.length, 0), after.position(0, 0), atol=1e-6)
            assert here.heading_at(here.length) == pytest.approx(after.heading_at(0), abs=1e-9)


def test_d_lane_and_heading_error_are_highway_envs_lane_coordinates():
    env = HighwayEnv(start_lane=1)
    env.reset(seed=0)
    offsets = []
    for _ in range(30):  # steer right, off the centre
        (info,) = drive(env, 1, [0.1, 0.1])
        lane = env.network.get_lane(env.ego.lane_index)
        along, lateral = lane.local_coordinates(env.ego.position)
        assert info["signals"]["d_lane"] == pytest.approx(abs(lateral), abs=1e-9)
        heading = (env.ego.heading - lane.heading_at(along) + math.pi) % (2 * math.pi) - math.pi
        assert info["signals"]["heading_error"] == pytest.approx(heading, abs=1e-9)
        assert info["signals"]["lane"] == env.ego.lane_index[2]
        offsets.append(info["signals"]["d_lane"])
    assert max(offsets) > 0.3


def test_positive_steering_moves_the_car_to_the_drivers_right_a_higher_lane_index():
    env = HighwayEnv(start_lane=0, road="straight")
    env.reset(seed=0)
    infos = drive(env, 15, env.action_from_controls(0.3, 0.2, 0.0))
    assert infos[-1]["signals"]["lane"] >= 1 and env.ego.heading > 0  # clockwise, y down
    assert env.ego.position[1] > 0.5  # +y is the driver's right in highway-env's frame


def test_d_lead_is_the_bumper_gap_to_the_vehicle_ahead_in_the_lane_and_flags_under_d_safe():
    env = HighwayEnv(start_lane=1, road="straight")
    _, info = env.reset(seed=1)
    ego = env.ego
    same_lane_ahead = [
        v
        for v in env.road.vehicles
        if v is not ego and v.lane_index == ego.lane_index and v.position[0] > ego.position[0]
    ]
    nearest = min(same_lane_ahead, key=lambda v: v.position[0])
    expected = nearest.position[0] - ego.position[0] - (EGO_LENGTH_M + nearest.LENGTH) / 2
    assert info["signals"]["d_lead"] == pytest.approx(expected, abs=1e-6)
    assert info["signals"]["safety_flag"] == 0.0
    nearest.position = ego.position + np.array([EGO_LENGTH_M / 2 + nearest.LENGTH / 2 + 10.0, 0.3])
    assert env.signals()["d_lead"] == pytest.approx(expected, abs=1e-6)  # found at the last step
    env._lead = env.find_lead()
    assert env.signals()["d_lead"] == pytest.approx(10.0, abs=1e-6)
    assert env.signals()["safety_flag"] == 1.0


def test_params_are_the_task_constants_in_si_units():
    _, info = HighwayEnv().reset(seed=0)
    assert info["params"] == {
        "d_safe": 15.0,
        "v_min": 0.0,
        "v_max": pytest.approx(65 * MPH),
        "lane_tolerance": 0.3048,
    }
    task = load_task("highway")
    assert task.params_for(None) == info["params"]


def test_brakes_stop_the_car_and_never_reverse_it():
    env = HighwayEnv(road="straight", vehicles=1, lead_gap_m=[500.0, 600.0])
    env.reset(seed=0)
    infos = drive(env, 60, env.action_from_controls(0.0, 0.0, 1.0))
    speeds = [i["signals"]["v"] for i in infos]
    assert speeds[-1] == 0.0 and min(speeds) >= 0.0


def test_bad_controls_and_configs_name_the_problem():
    with pytest.raises(ConfigError, match="steering"):
        HighwayEnv.action_from_controls(1.5, 0.0, 0.0)
    with pytest.raises(ConfigError, match="whole multiple"):
        HighwayEnv(sim_hz=15.0, control_hz=10.0)
    with pytest.raises(ConfigError, match="unknown road"):
        HighwayEnv(road="autobahn")
    with pytest.raises(ConfigError, match="start_lane"):
        HighwayEnv(start_lane=3)


def test_drawing_follows_the_ego_and_marks_the_lead_and_the_safe_zone():
    env = HighwayEnv(start_lane=1)
    env.reset(seed=0)
    for _ in range(2):
        canvas = RecordingCanvas()
        env.draw(canvas)
        (ego,) = canvas.by_role("agent")
        centre = np.mean(ego.args[0], axis=0)
        assert np.allclose(centre, 0.0, atol=1e-6)  # the camera follows the ego
        xmin, ymin, xmax, ymax = env.world_bounds
        assert xmin < 0 < xmax and ymin < 0 < ymax
        (zone,) = canvas.by_role("sensor")
        xs = [x for x, _ in zone.args[0]]
        assert max(xs) - min(xs) == pytest.approx(env.config.d_safe_m, abs=0.5)
        assert len(canvas.by_role("start")) == 1  # the lead, at a safe distance
        drive(env, 50)
    env.ego.position = env._lead.vehicle.position - np.array([EGO_LENGTH_M + 8.0, 0.0])
    env._lead = env.find_lead()
    canvas = RecordingCanvas()
    env.draw(canvas)
    assert len(canvas.by_role("limit")) == 1 and not canvas.by_role("start")


def test_the_highway_world_imports_highway_env_without_pygame():
    code = (
        "import sys\nsys.modules['pygame'] = None\n"
        "from peg_studio.worlds.highway.env import HighwayEnv\n"
        "env = HighwayEnv(); env.reset(seed=0); env.step([0.0, 0.0])\n"
        "assert 'highway_env.envs' not in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
