"""Every world draws where a bound on one of its signals is broken, at the right place."""

from __future__ import annotations

import pytest

from peg_studio.sim.canvas import RecordingCanvas
from peg_studio.tasks import load_task


def _drawn(env, signal, level, keep_above):
    canvas = RecordingCanvas()
    text = env.unwrapped.draw_limit(canvas, signal, level, keep_above=keep_above)
    return text, canvas.calls


def test_the_car_s_clearance_band_is_the_line_at_that_distance_from_the_box():
    env = load_task("car-2d").make_env()
    text, calls = _drawn(env, "d_obs", 3.0, True)
    assert text == "within 3 m of an obstacle"
    fill, edge = calls
    assert fill.kind == edge.kind == "polygon" and dict(edge.options)["outline"]
    distances = [env.unwrapped.obstacle_distance(x, y) for x, y in edge.args[0]]
    assert distances == pytest.approx([3.0] * len(distances), abs=1e-9)


def test_a_round_obstacle_s_band_is_a_circle_grown_by_the_clearance():
    env = load_task("car-2d").make_env(layout="roundabout")
    _, calls = _drawn(env, "d_obs", 2.0, True)
    assert [(call.kind, call.args) for call in calls] == [("circle", (15.0, 12.5, 6.0))] * 2


@pytest.mark.parametrize(
    ("signal", "level", "keep_above", "text", "line"),
    [
        ("x", 0.0, True, "outside the workspace", [(0.0, 0.0), (0.0, 25.0)]),
        ("y", 25.0, False, "outside the workspace", [(0.0, 25.0), (30.0, 25.0)]),
        ("x", 5.0, True, "x < 5 m", [(5.0, 0.0), (5.0, 25.0)]),
    ],
)
def test_a_bound_on_x_or_y_is_an_edge_line_and_the_region_beyond(
    signal, level, keep_above, text, line
):
    env = load_task("car-2d").make_env()
    drawn, calls = _drawn(env, signal, level, keep_above)
    assert drawn == text and calls[-1].kind == "line" and list(calls[-1].args[0]) == line
    regions = [call for call in calls if call.kind == "rect"]
    assert len(regions) == (0 if text == "outside the workspace" else 1)  # none inside the world


def test_the_grid_s_obstacle_clearance_is_its_holes():
    env = load_task("grid-5x5").make_env()
    text, calls = _drawn(env, "d_obs", 1.0, True)
    holes = {env.unwrapped.state_to_cell(s) for s in env.unwrapped.obstacle_states}
    assert text == "the obstacle cells (holes)"
    assert {(int(call.args[1]), int(call.args[0])) for call in calls} == holes
    assert len(calls) == 2 * len(holes)  # each filled and outlined


@pytest.mark.parametrize("task", ["car-2d", "grid-5x5"])
def test_a_signal_without_geometry_draws_nothing(task):
    env = load_task(task).make_env()
    assert _drawn(env, "d_goal", 1.0, False) == (None, [])
