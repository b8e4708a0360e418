"""The highway's road: highway-env's lanes and road network, built from a plain layout.

highway-env's package `__init__` registers its gymnasium envs and so imports
pygame; its road and vehicle modules do not. `highway_env_modules()` imports
those modules alone (the package's `__init__` is not run unless something else
imports the package), so that the core stays free of pygame.

A `RoadLayout` is a chain of sections, each straight or a circular arc; lane 0
is the leftmost in the driving direction. Coordinates are highway-env's: x
along the first section, y to the driver's right (drawn with y down), headings
growing clockwise.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
import types
from dataclasses import dataclass
from functools import cache
from typing import Any

from peg_studio.errors import ConfigError

__all__ = ["ROADS", "RoadLayout", "Section", "build_network", "get_road", "highway_env_modules"]

HIGHWAY_ENV_MODULES = (
    "highway_env.utils",
    "highway_env.road.lane",
    "highway_env.road.road",
    "highway_env.vehicle.objects",
    "highway_env.vehicle.kinematics",
    "highway_env.vehicle.controller",
    "highway_env.vehicle.behavior",
)


@cache
def highway_env_modules() -> types.SimpleNamespace:
    """highway-env's `lane`, `road`, `kinematics` and `behavior` modules, imported without the
    package's `__init__` (which imports pygame) unless the package is already loaded."""
    if "highway_env" in sys.modules:
        loaded = [importlib.import_module(name) for name in HIGHWAY_ENV_MODULES]
    else:
        spec = importlib.util.find_spec("highway_env")
        if spec is None or spec.submodule_search_locations is None:
            raise ConfigError(
                "the highway world needs highway-env: pip install 'highway-env>=1.12'"
            )
        package = types.ModuleType("highway_env")
        package.__path__ = list(spec.submodule_search_locations)
        sys.modules["highway_env"] = package
        try:
            loaded = [importlib.import_module(name) for name in HIGHWAY_ENV_MODULES]
        finally:  # a later `import highway_env` runs the real package (its modules are reused)
            del sys.modules["highway_env"]
    _, lane, road, _, kinematics, _, behavior = loaded
    return types.SimpleNamespace(lane=lane, road=road, kinematics=kinematics, behavior=behavior)


@dataclass(frozen=True)
class Section:
    """One piece of road: `length_m` of straight, or an arc of `radius_m` through `angle_deg`
    (positive turns right, negative left), measured along lane 0."""

    length_m: float = 0.0
    radius_m: float = 0.0
    angle_deg: float = 0.0

    @property
    def curved(self) -> bool:
        return self.angle_deg != 0.0


@dataclass(frozen=True)
class RoadLayout:
    """A road: its name, its sections in driving order and how many lanes it has."""

    name: str
    sections: tuple[Section, ...]
    lanes: int = 3


ROADS = {
    "curvy": RoadLayout(
        "curvy",
        (
            Section(length_m=300.0),
            Section(radius_m=900.0, angle_deg=-12.0),
            Section(length_m=1000.0),
        ),
    ),
    "straight": RoadLayout("straight", (Section(length_m=1500.0),)),
}
"""The roads a task's `road` may name: two straights joined by a gentle left curve, or one
long straight (fewer sections are fewer lanes for highway-env to search every step)."""


def get_road(name: str) -> RoadLayout:
    if name not in ROADS:
        raise ConfigError(f"unknown road {name!r}; valid roads: {', '.join(ROADS)}")
    return ROADS[name]


def node(index: int) -> str:
    """The road network's node at the start of section `index` (and the end of the one before)."""
    return f"s{index}"


def build_network(layout: RoadLayout, lane_width_m: float, speed_limit_m_s: float) -> Any:
    """highway-env's `RoadNetwork` of the layout: per section, one lane per lane index, lane 0's
    centre line following the sections, the others beside it to the right."""
    he = highway_env_modules()
    lane_module = he.lane
    line = lane_module.LineType
    network = he.road.RoadNetwork()
    x, y, heading = 0.0, 0.0, 0.0
    for index, section in enumerate(layout.sections):
        right = (-math.sin(heading), math.cos(heading))  # the driver's right, y down
        for lane_id in range(layout.lanes):
            lines = (
                line.CONTINUOUS_LINE if lane_id == 0 else line.STRIPED,
                line.CONTINUOUS_LINE if lane_id == layout.lanes - 1 else line.NONE,
            )
            offset = lane_id * lane_width_m
            if not section.curved:
                start = (x + offset * right[0], y + offset * right[1])
                end = (
                    start[0] + section.length_m * math.cos(heading),
                    start[1] + section.length_m * math.sin(heading),
                )
                lane = lane_module.StraightLane(
                    start, end, width=lane_width_m, line_types=lines, speed_limit=speed_limit_m_s
                )
            else:
                turn = math.radians(section.angle_deg)
                side = (
                    1.0 if turn > 0 else -1.0
                )  # right turns clockwise, around a centre on the right
                centre = (
                    x + side * section.radius_m * right[0],
                    y + side * section.radius_m * right[1],
                )
                start_phase = heading - side * math.pi / 2
                lane = lane_module.CircularLane(
                    centre,
                    section.radius_m - side * offset,
                    start_phase,
                    start_phase + turn,
                    clockwise=turn > 0,
                    width=lane_width_m,
                    line_types=lines,
                    speed_limit=speed_limit_m_s,
                )
            network.add_lane(node(index), node(index + 1), lane)
        if section.curved:
            turn = math.radians(section.angle_deg)
            side = 1.0 if turn > 0 else -1.0
            centre = (
                x + side * section.radius_m * right[0],
                y + side * section.radius_m * right[1],
            )
            end_phase = heading - side * math.pi / 2 + turn
            x = centre[0] + section.radius_m * math.cos(end_phase)
            y = centre[1] + section.radius_m * math.sin(end_phase)
            heading += turn
        else:
            x += section.length_m * math.cos(heading)
            y += section.length_m * math.sin(heading)
    return network
