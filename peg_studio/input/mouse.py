"""Grid clicks: a point in grid world coordinates -> the cell under it.

Grid world coordinates (peg_studio.sim): cell (row, col) occupies x in
[col, col + 1] and y in [row, row + 1], y growing downward like the screen.
The studio turns pixels into world coordinates with its camera and passes
that transform to the event adapter, so clicks arrive here in world units.
"""

from __future__ import annotations

import math


def cell_at(x: float, y: float, nrow: int, ncol: int) -> tuple[int, int] | None:
    """The (row, col) under world point (x, y), or None outside the grid."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    row, col = math.floor(y), math.floor(x)
    if 0 <= row < nrow and 0 <= col < ncol:
        return (row, col)
    return None
