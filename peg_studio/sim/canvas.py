"""What an environment asks to be drawn, in world units, without knowing how.

Each env's `draw(canvas)` describes its current state with the five calls of
`Canvas`; the studio's pygame renderer implements them on a Surface and
`RecordingCanvas` keeps them for tests (after pymunk's debug-draw options).
Colours are role names from `ROLES`; the UI maps each role to its theme.
Coordinates are the env's world coordinates (see its `world_bounds`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, cast, runtime_checkable

from peg_studio.errors import PegError

__all__ = [
    "ROLES",
    "Canvas",
    "DrawCall",
    "DrawnWorld",
    "Point",
    "RecordingCanvas",
    "WorldBounds",
    "check_role",
    "drawn_world",
    "world_bounds",
]

Point = tuple[float, float]
WorldBounds = tuple[float, float, float, float]
"""A world's extent in world units: (xmin, ymin, xmax, ymax)."""
DrawArg = float | str | tuple[Point, ...]
"""One positional value of a recorded call: a coordinate or size, a text, a point list."""

ROLES = (
    "background",  # the whole world area
    "free",  # drivable / walkable ground
    "obstacle",
    "goal",
    "start",
    "agent",  # the robot, car or cursor being demonstrated
    "trail",  # where the agent has been
    "sensor",  # range-sensor rays
    "grid",  # cell borders
    "text",
)


def check_role(role: str) -> str:
    """Return `role` if it is one of ROLES; an unknown role is a programming error worth naming."""
    if role not in ROLES:
        raise PegError(f"unknown drawing role {role!r}; valid roles: {', '.join(ROLES)}")
    return role


@runtime_checkable
class Canvas(Protocol):
    """A drawing surface in world units; `outline=True` draws only the border."""

    def rect(
        self, x: float, y: float, width: float, height: float, role: str, *, outline: bool = False
    ) -> None:
        """Axis-aligned rectangle with corner (x, y) and extent (width, height) in world units."""

    def circle(
        self, x: float, y: float, radius: float, role: str, *, outline: bool = False
    ) -> None:
        """Circle centred at (x, y)."""

    def polygon(self, points: Sequence[Point], role: str, *, outline: bool = False) -> None:
        """Closed polygon through `points`."""

    def line(self, points: Sequence[Point], role: str, *, width: float = 0.05) -> None:
        """Open polyline through `points`; `width` in world units."""

    def text(self, x: float, y: float, text: str, role: str = "text", *, size: float = 0.5) -> None:
        """Text anchored at its top-left corner (x, y); `size` is the line height in world units."""


class DrawnWorld(Protocol):
    """What drawing needs of a world's env (behind gymnasium's wrappers): extent and picture."""

    @property
    def world_bounds(self) -> WorldBounds: ...

    def draw(self, canvas: Canvas) -> None: ...


def drawn_world(env: object) -> DrawnWorld:
    """The world's own env behind `env`'s gymnasium wrappers; every world's env draws itself."""
    return cast(DrawnWorld, getattr(env, "unwrapped", env))


def world_bounds(env: object) -> WorldBounds:
    """The extent of `env`'s world, as floats (its wrappers looked through)."""
    xmin, ymin, xmax, ymax = (float(v) for v in drawn_world(env).world_bounds)
    return xmin, ymin, xmax, ymax


@dataclass(frozen=True)
class DrawCall:
    """One recorded canvas call: `kind` is the method name, `args` its positional values."""

    kind: str
    role: str
    args: tuple[DrawArg, ...]
    options: tuple[tuple[str, object], ...] = ()


@dataclass
class RecordingCanvas:
    """A Canvas that keeps every call, for tests and for golden comparisons."""

    calls: list[DrawCall] = field(default_factory=list)

    def _record(self, kind: str, role: str, args: tuple[DrawArg, ...], **options: object) -> None:
        self.calls.append(DrawCall(kind, check_role(role), args, tuple(sorted(options.items()))))

    def rect(
        self, x: float, y: float, width: float, height: float, role: str, *, outline: bool = False
    ) -> None:
        self._record(
            "rect", role, (float(x), float(y), float(width), float(height)), outline=outline
        )

    def circle(
        self, x: float, y: float, radius: float, role: str, *, outline: bool = False
    ) -> None:
        self._record("circle", role, (float(x), float(y), float(radius)), outline=outline)

    def polygon(self, points: Sequence[Point], role: str, *, outline: bool = False) -> None:
        self._record("polygon", role, (_points(points),), outline=outline)

    def line(self, points: Sequence[Point], role: str, *, width: float = 0.05) -> None:
        self._record("line", role, (_points(points),), width=float(width))

    def text(self, x: float, y: float, text: str, role: str = "text", *, size: float = 0.5) -> None:
        self._record("text", role, (float(x), float(y), str(text)), size=float(size))

    def by_role(self, role: str) -> list[DrawCall]:
        """The calls drawn with `role`, in order."""
        return [call for call in self.calls if call.role == role]

    def clear(self) -> None:
        self.calls.clear()


def _points(points: Sequence[Point]) -> tuple[Point, ...]:
    return tuple((float(x), float(y)) for x, y in points)
