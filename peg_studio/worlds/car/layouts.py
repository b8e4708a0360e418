"""Workspaces of the 2D car: where it starts, where the goal is, and the obstacles between.

Units are metres (the paper's "units"); x to the right, y up; the workspace
is the rectangle [0, width] x [0, height]. `paper` is the PeGLearn layout
(start near one corner, goal near the opposite one, an obstacle between).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from peg_studio.errors import ConfigError
from peg_studio.sim.canvas import Canvas

__all__ = [
    "LAYOUTS",
    "BoxObstacle",
    "CarLayout",
    "CircleObstacle",
    "Obstacle",
    "draw_clearance",
    "draw_obstacles",
    "get_layout",
    "rounded_box",
]


@dataclass(frozen=True)
class BoxObstacle:
    """An axis-aligned rectangle centred at (x, y) with the given width and height (m)."""

    x: float
    y: float
    width: float
    height: float

    @property
    def vertices(self) -> tuple[tuple[float, float], ...]:
        hw, hh = self.width / 2, self.height / 2
        return (
            (self.x - hw, self.y - hh),
            (self.x + hw, self.y - hh),
            (self.x + hw, self.y + hh),
            (self.x - hw, self.y + hh),
        )


@dataclass(frozen=True)
class CircleObstacle:
    """A disc centred at (x, y) with radius (m)."""

    x: float
    y: float
    radius: float


Obstacle = BoxObstacle | CircleObstacle


def rounded_box(box: BoxObstacle, margin: float, arc_points: int = 8) -> list[tuple[float, float]]:
    """The points within `margin` of `box`: its rectangle grown by `margin`, corners rounded."""
    if margin <= 0:
        return list(box.vertices)
    hw, hh = box.width / 2, box.height / 2
    outline = []
    for corner, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        start = corner * math.pi / 2
        for k in range(arc_points + 1):
            angle = start + k * (math.pi / 2) / arc_points
            outline.append(
                (
                    box.x + sx * hw + margin * math.cos(angle),
                    box.y + sy * hh + margin * math.sin(angle),
                )
            )
    return outline


def draw_obstacles(canvas: Canvas, obstacles: tuple[Obstacle, ...]) -> None:
    """The obstacles, role "obstacle" (the car and the mobile robot draw them alike)."""
    for obstacle in obstacles:
        if isinstance(obstacle, BoxObstacle):
            canvas.polygon(obstacle.vertices, "obstacle")
        else:
            canvas.circle(obstacle.x, obstacle.y, obstacle.radius, "obstacle")


def draw_clearance(canvas: Canvas, obstacles: tuple[Obstacle, ...], margin: float) -> None:
    """The band within `margin` of every obstacle, filled and edged, role "limit"."""
    for obstacle in obstacles:
        for outline in (False, True):
            if isinstance(obstacle, BoxObstacle):
                canvas.polygon(rounded_box(obstacle, margin), "limit", outline=outline)
            else:
                canvas.circle(
                    obstacle.x, obstacle.y, obstacle.radius + margin, "limit", outline=outline
                )


@dataclass(frozen=True)
class CarLayout:
    """Start pose (x, y in m, heading in rad from +x), goal centre, and obstacles."""

    name: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    obstacles: tuple[Obstacle, ...]
    width: float = 30.0
    height: float = 25.0


def _towards(start: tuple[float, float], goal: tuple[float, float]) -> float:
    return math.atan2(goal[1] - start[1], goal[0] - start[0])


LAYOUTS: dict[str, CarLayout] = {
    layout.name: layout
    for layout in (
        CarLayout(
            name="paper",
            start=(3.0, 3.0, _towards((3.0, 3.0), (27.0, 22.0))),
            goal=(27.0, 22.0),
            obstacles=(BoxObstacle(15.0, 12.5, 6.0, 6.0),),
        ),
        CarLayout(
            name="two-blocks",
            start=(3.0, 3.0, math.pi / 2),
            goal=(27.0, 22.0),
            obstacles=(BoxObstacle(9.0, 8.0, 3.0, 6.0), BoxObstacle(21.0, 17.0, 3.0, 6.0)),
        ),
        CarLayout(
            name="roundabout",
            start=(3.0, 12.5, 0.0),
            goal=(27.0, 12.5),
            obstacles=(CircleObstacle(15.0, 12.5, 4.0),),
        ),
        CarLayout(name="open", start=(3.0, 3.0, 0.0), goal=(27.0, 22.0), obstacles=()),
    )
}


def get_layout(name: str) -> CarLayout:
    """The layout called `name`; ConfigError listing the valid names otherwise."""
    if name not in LAYOUTS:
        raise ConfigError(f"unknown car layout {name!r}; valid layouts: {', '.join(LAYOUTS)}")
    return LAYOUTS[name]
