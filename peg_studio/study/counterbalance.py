"""Block orders over participants: a balanced Latin square (Williams design) or a fixed order.

In a balanced Latin square every block appears once in every position, and every block
follows every other equally often (first-order carry-over balanced), over a full cycle
of rows: n rows for an even number n of blocks, 2n (each row and its reverse) for odd n.
Participant k (1-based, in the order they were first registered) gets row (k - 1) mod
the number of rows.

References
----------
.. [1] E. J. Williams, "Experimental designs balanced for the estimation of residual
   effects of treatments", Australian Journal of Scientific Research A 2(2), 1949.
"""

from __future__ import annotations

from peg_studio.errors import ConfigError
from peg_studio.study.protocol import Block, Study

__all__ = ["balanced_latin_square", "block_order"]


def balanced_latin_square(n: int) -> list[list[int]]:
    """The rows of a balanced Latin square over `n` items (0..n-1).

    Examples
    --------
    >>> balanced_latin_square(4)
    [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    >>> len(balanced_latin_square(3))
    6
    """
    if n < 1:
        raise ConfigError(f"a Latin square needs at least one item, got {n}")
    first = _williams_first_row(n)
    rows = [[(item + shift) % n for item in first] for shift in range(n)]
    if n % 2 == 1:
        rows += [list(reversed(row)) for row in rows]
    return rows


def _williams_first_row(n: int) -> list[int]:
    """0, 1, n-1, 2, n-2, 3, ...: the first row whose successive differences are all distinct."""
    row, up, down = [0], 1, n - 1
    for position in range(1, n):
        if position % 2 == 1:
            row.append(up)
            up += 1
        else:
            row.append(down)
            down -= 1
    return row


def block_order(study: Study, participant_number: int) -> tuple[Block, ...]:
    """The blocks in the order participant number `participant_number` (1-based) runs them.

    With ``order = "latin-square"`` the counterbalanced blocks take the participant's row
    of the square among their own positions; the other blocks keep their places.

    >>> from peg_studio.study.protocol import load_study
    >>> study = load_study("grid")
    >>> [[b.name for b in block_order(study, k)] for k in (1, 2)]
    [['grid-5x5', 'grid-8x8', 'grid-15x15'], ['grid-8x8', 'grid-15x15', 'grid-5x5']]
    """
    if participant_number < 1:
        raise ConfigError(f"participant numbers start at 1, got {participant_number}")
    blocks = list(study.blocks)
    if study.order == "fixed":
        return tuple(blocks)
    places = [index for index, block in enumerate(blocks) if block.counterbalance]
    if len(places) < 2:
        return tuple(blocks)
    rows = balanced_latin_square(len(places))
    row = rows[(participant_number - 1) % len(rows)]
    moved = [blocks[places[item]] for item in row]
    for place, block in zip(places, moved, strict=True):
        blocks[place] = block
    return tuple(blocks)
