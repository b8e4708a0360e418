"""At the smallest window every scene still shows all of its widgets, above the key-hint bar."""

import pygame
import pytest

from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.ui.app import MIN_WINDOW

HINT_BAR = 30
"""Height of the bar of keyboard shortcuts along the bottom (theme.draw_key_hints)."""

FLOWS = {
    "home": ("grid-5x5", "keyboard", []),
    "home with the task list open": ("grid-5x5", "keyboard", [{"click": "home.task"}]),
    "home with the input list open": ("car-2d", "keyboard", [{"click": "home.input"}]),
    "record": ("grid-5x5", "keyboard", [{"key": "r"}]),
    "record with a wheel": ("car-2d", "wheel", [{"key": "r"}, {"device": "added", "after": 2}]),
    "calibrate": (
        "car-2d",
        "wheel",
        [{"key": "r"}, {"device": "added", "after": 2}, {"key": "c", "after": 8}],
    ),
    "question": ("grid-5x5", "keyboard", [{"key": "r"}, {"key": "f5"}, {"wait": "jobs"}]),
    "review": ("grid-5x5", "keyboard", [{"key": "v"}, {"wait": "jobs"}]),
    "graph": ("grid-5x5", "keyboard", [{"key": "g"}, {"wait": "jobs"}]),
    "train": ("grid-5x5", "keyboard", [{"key": "t"}, {"wait": "jobs"}]),
    "replay": ("grid-5x5", "keyboard", [{"key": "y"}, {"wait": "jobs"}]),
}


def _escaping(window, rect, hints):
    """What part of `rect` is not where the person can see and click it."""
    room = pygame.Rect(0, 0, *window)
    if hints:
        room.height -= HINT_BAR
    return None if room.contains(rect) else f"{tuple(rect)} is outside {tuple(room)}"


@pytest.mark.parametrize("flow", list(FLOWS))
def test_every_widget_fits_the_smallest_window(studio, tmp_path, monkeypatch, flow):
    monkeypatch.setenv("PEG_STUDIO_CONFIG", str(tmp_path / "config"))
    task, device, steps = FLOWS[flow]
    backend = FakeBackend(FakeJoystick()) if device == "wheel" else None
    driver = studio(task, size=MIN_WINDOW, input_spec=device, backend=backend)
    driver.settle()
    if flow == "question":  # a take, then Esc: the question asked before leaving it
        steps = [*steps, {"key": "escape", "after": 2}]
    driver.play(steps, tail_frames=4)
    scene = driver.scene
    assert scene.name.startswith(flow.split(" ")[0])
    assert driver.app.window.get_size() == MIN_WINDOW
    elements = {name: element for name, element in scene.named.items() if element.visible}
    assert elements, "the scene shows no widget"
    rects = {name: element.get_abs_rect() for name, element in elements.items()}
    rects.update(scene.widgets())  # with the options of an open drop-down
    if "open" in flow:
        assert any(".option." in name for name in rects)
    problems = {
        name: problem
        for name, rect in rects.items()
        if (problem := _escaping(MIN_WINDOW, rect, scene.hints))
    }
    assert not problems, problems
