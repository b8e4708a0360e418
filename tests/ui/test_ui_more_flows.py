"""Calibrating a (fake) wheel, ratings graphs per group, and a window that changes size."""

import json

import pygame

from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.tasks import load_task
from peg_studio.ui.calibrate import CalibrationScene
from peg_studio.ui.graph import GraphScene
from peg_studio.ui.home import input_choices


def test_calibration_view_walks_the_state_machine_and_saves_the_mapping(
    studio, tmp_path, monkeypatch
):
    monkeypatch.setenv("PEG_STUDIO_CONFIG", str(tmp_path / "config"))
    driver = studio("car-2d", input_spec="wheel", backend=FakeBackend(FakeJoystick()))
    driver.play(
        [{"key": "r", "after": 2}, {"device": "added", "after": 2}, {"key": "c", "after": 8}]
    )
    calibrate = driver.scene
    assert isinstance(calibrate, CalibrationScene)
    steps = [
        {"axis": 0, "value": 0.0}, {"axis": 2, "value": 1.0}, {"axis": 3, "value": 1.0},
        {"key": "return", "after": 8},  # at rest: wheel centred, pedals released (+1)
        {"axis": 0, "value": -0.5}, {"axis": 0, "value": -1.0}, {"key": "return", "after": 8},
        {"axis": 0, "value": 0.0}, {"axis": 0, "value": 1.0}, {"key": "return", "after": 8},
        {"axis": 2, "value": 1.0}, {"axis": 2, "value": -1.0}, {"axis": 2, "value": 1.0},
        {"key": "return", "after": 8},
        {"axis": 3, "value": 1.0}, {"axis": 3, "value": -1.0}, {"axis": 3, "value": 1.0},
        {"key": "return", "after": 8},
    ]  # fmt: skip
    driver.play(steps)
    assert calibrate.calibration.done, (calibrate.calibration.step, calibrate.calibration.message)
    assert driver.scene.name == "record"
    assert calibrate.saved is not None
    assert calibrate.saved.axes["throttle"].axis == 2 and calibrate.saved.axes["throttle"].inverted
    saved = list((tmp_path / "config").rglob("*.json"))
    assert len(saved) == 1 and json.loads(saved[0].read_text())


def test_ratings_file_gives_one_graph_per_group(studio, tmp_path):
    ratings = tmp_path / "ratings.csv"
    rows = [
        "demo,group,speed,care,finish",
        "a,novice,2,5,3",
        "b,novice,1,4,2",
        "c,expert,5,3,4",
        "d,expert,4,2,5",
    ]
    ratings.write_text("\n".join(rows) + "\n")
    driver = studio("grid-5x5")
    driver.settle()
    driver.play(
        [{"key": "g"}, {"wait": "jobs"}, {"click": "graph.ratings_path"}, {"text": str(ratings)}]
    )
    driver.play([{"click": "graph.ratings"}, {"wait": "jobs"}])
    graph = driver.scene
    assert isinstance(graph, GraphScene)
    assert graph.ratings_path == str(ratings), graph.message
    assert graph.result["groups"] == ["all", "novice", "expert"]
    assert sorted(row["rank"] for row in graph.result["rows"]) == [1, 2, 3, 4]
    driver.play([{"key": "right"}, {"key": "e"}, {"wait": "jobs"}])
    assert graph.group_index == 1
    assert len(list((tmp_path / "sessions" / "grid-5x5" / "graphs").glob("*.png"))) == 3


def test_every_scene_lays_out_again_for_a_new_window_size(studio):
    driver = studio("grid-5x5")
    driver.settle()
    for key in ("r", "v", "g", "t", "y"):
        driver.play([{"key": key}, {"wait": "jobs"}])
        scene = driver.scene
        for size in ((960, 640), (1600, 1000)):
            driver.app.resize(size)
            driver.app.frame(1 / 60)
            assert driver.scene is scene, f"{scene.name} failed to lay out at {size}"
            window = pygame.Rect((0, 0), size)
            outside = [name for name, rect in scene.widgets().items() if not window.contains(rect)]
            assert not outside, f"{scene.name} at {size}: {outside}"
        driver.play([{"key": "escape"}, {"wait": "jobs"}])
        assert driver.scene.name == "home"


def test_home_switches_task_and_lists_its_sessions(studio):
    driver = studio("grid-5x5")
    driver.settle()
    home = driver.scene
    before = {row["entry"].session.task_name for row in home.table.rows}
    driver.play([{"key": "]"}, {"wait": "jobs"}])
    after = {row["entry"].session.task_name for row in home.table.rows}
    assert before == {"grid-5x5"} and after == {home.context.task_name} != before
    assert home.named["home.task"].selected_option[0] == home.context.task_name


def test_drop_down_options_are_clickable_by_name(studio):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"click": "home.input"}])
    assert "home.input.option.Bot: good demonstrator" in driver.scene.widgets()
    driver.play([{"click": "home.input.option.Bot: good demonstrator"}])
    assert driver.scene.context.input_spec == "bot:good"
    bots = [spec for _, spec in input_choices(load_task("grid-5x5")) if spec.startswith("bot:")]
    assert bots == ["bot:good", "bot:careful", "bot:noisy", "bot:bad"]
    assert "bot:bad-close" in [spec for _, spec in input_choices(load_task("car-2d"))]
