"""Camera round trips, interpolation of captures, and the pygame canvas drawing by role."""

import tracemalloc

import pygame
import pytest

from peg_studio.sim.canvas import DrawCall, RecordingCanvas
from peg_studio.ui import theme
from peg_studio.ui.canvas import Camera, PygameCanvas, StaticLayer, TrailLayer, interpolate


def test_camera_keeps_aspect_centres_and_round_trips():
    camera = Camera((0.0, 0.0, 8.0, 4.0), pygame.Rect(100, 50, 416, 416), margin_px=8)
    assert camera.scale == pytest.approx(50.0)  # 400 px across 8 units
    assert camera.to_screen(0, 0) == pytest.approx((108.0, 158.0))
    assert camera.to_world(*camera.to_screen(3.25, 1.5)) == pytest.approx((3.25, 1.5))
    assert camera.cell_at(*camera.cell_center(2, 5)) == (2, 5)
    assert camera.cell_at(0, 0) is None


def test_camera_with_y_up_puts_the_world_origin_bottom_left():
    camera = Camera((0.0, 0.0, 30.0, 25.0), pygame.Rect(0, 0, 300, 250), y_up=True, margin_px=0)
    assert camera.to_screen(0, 0) == pytest.approx((0.0, 250.0))
    assert camera.to_screen(30, 25) == pytest.approx((300.0, 0.0))
    assert camera.to_world(150, 125) == pytest.approx((15.0, 12.5))


def test_interpolate_blends_matching_calls_and_grows_trails_smoothly():
    before = [
        DrawCall("circle", "agent", (0.0, 0.0, 1.0)),
        DrawCall("line", "trail", (((0.0, 0.0), (1.0, 0.0)),)),
    ]
    after = [
        DrawCall("circle", "agent", (2.0, 4.0, 1.0)),
        DrawCall("line", "trail", (((0.0, 0.0), (1.0, 0.0), (3.0, 0.0)),)),
    ]
    halfway = interpolate(before, after, 0.5)
    assert halfway[0].args == (1.0, 2.0, 1.0)
    assert halfway[1].args[0] == ((0.0, 0.0), (1.0, 0.0), (2.0, 0.0))
    appeared = interpolate(before[:1], after, 0.5)  # the trail is new: drawn as it is
    assert appeared[0].args == (1.0, 2.0, 1.0)
    assert appeared[1] is after[1]


def test_pygame_canvas_draws_each_role_in_its_theme_colour():
    pygame.font.init()  # the text call; do not rely on an earlier test having done it
    surface = pygame.Surface((100, 100))
    surface.fill((0, 0, 0))
    canvas = PygameCanvas(surface, Camera((0.0, 0.0, 10.0, 10.0), surface.get_rect(), margin_px=0))
    recording = RecordingCanvas()
    for target in (canvas, recording):
        target.rect(0, 0, 5, 5, "obstacle")
        target.circle(7.5, 7.5, 1.5, "goal")
        target.line([(0, 9), (4, 9)], "trail", width=0.5)
        target.polygon([(6, 1), (9, 1), (9, 4)], "agent")
        target.text(0.2, 6, "hi", size=1.5)
    assert surface.get_at((20, 20))[:3] == theme.world_colour("obstacle")
    assert surface.get_at((75, 75))[:3] == theme.world_colour("goal")
    assert surface.get_at((20, 90))[:3] == theme.world_colour("trail")
    assert surface.get_at((85, 20))[:3] == theme.world_colour("agent")
    replayed = pygame.Surface((100, 100))
    replayed.fill((0, 0, 0))
    PygameCanvas(replayed, canvas.camera).replay(recording.calls)
    assert pygame.image.tobytes(replayed, "RGB") == pygame.image.tobytes(surface, "RGB")


def test_static_layer_starts_a_new_trail_on_the_clean_background_without_a_new_surface():
    """A new take clears the trail: the cached layer is wiped in place, not reallocated."""
    target = pygame.Surface((100, 100))
    camera = Camera((0.0, 0.0, 10.0, 10.0), target.get_rect(), margin_px=0)
    background = (DrawCall("rect", "obstacle", (0.0, 0.0, 5.0, 5.0), (("outline", False),)),)
    trail, layer = TrailLayer(), StaticLayer()
    trail.update([(1.0, 8.0), (9.0, 8.0), (9.0, 9.0)], 0.5)
    layer.draw(target, camera, background, trail)
    assert target.get_at((50, 80))[:3] == theme.world_colour("trail")
    cached = layer._surface
    trail.clear()
    layer.draw(target, camera, background, trail)
    assert layer._surface is cached
    assert target.get_at((50, 80))[:3] == theme.world_colour("background")
    assert target.get_at((20, 20))[:3] == theme.world_colour("obstacle")


def test_trail_layer_keeps_a_long_trail_as_flat_numbers():
    """An hour of driving is 36k trail points: 16 bytes each, not a tuple of two floats each."""
    trail = TrailLayer()
    points = [(step * 0.01, 2.0 + step * 0.001) for step in range(5000)]
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for end in range(100, len(points) + 1, 100):
            trail.update(points[:end], 0.15)  # the env's whole trail, a little longer each time
        kept = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert kept / len(points) < 24
    assert trail.points == points and trail.settled == len(points) - 1
