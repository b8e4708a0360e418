"""Latin-square orders for participants 1..n: each block in each place, carry-over balanced."""

from __future__ import annotations

import itertools

import pytest

from peg_studio.study.counterbalance import balanced_latin_square, block_order
from peg_studio.study.participant import ParticipantRun
from peg_studio.study.protocol import load_study


@pytest.mark.parametrize("n", range(1, 9))
def test_each_item_once_per_row_and_per_position_and_each_pair_equally_often(n):
    rows = balanced_latin_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for position in range(n):
        counts = [sum(row[position] == item for row in rows) for item in range(n)]
        assert len(set(counts)) == 1
    follows = {pair: 0 for pair in itertools.permutations(range(n), 2)}
    for row in rows:
        for a, b in itertools.pairwise(row):
            follows[a, b] += 1
    assert len(set(follows.values())) <= 1


def test_participants_one_to_n_get_the_rows_in_turn_and_uncounterbalanced_blocks_stay(tmp_path):
    study = load_study("grid")
    orders = [tuple(b.name for b in block_order(study, k)) for k in range(1, 7)]
    assert len(set(orders)) == 6  # 3 blocks: the square and its mirror, six orders
    assert orders == [tuple(orders[k % 6]) for k in range(6)]
    assert [tuple(b.name for b in block_order(study, k + 6)) for k in range(1, 7)] == orders
    fixed = load_study("car")
    assert [b.name for b in block_order(fixed, 2)] == ["practice-drive", "paper-drive"]
    text = (study.path.read_text()).replace(
        'name = "grid-5x5"', 'name = "grid-5x5"\ncounterbalance = false'
    )
    path = tmp_path / "grid.toml"
    path.write_text(text)
    pinned = load_study(path)
    assert {block_order(pinned, k)[0].name for k in range(1, 5)} == {"grid-5x5"}
    assert {block_order(pinned, k)[1].name for k in range(1, 5)} == {"grid-8x8", "grid-15x15"}


def test_the_order_given_to_each_participant_is_recorded_in_their_log(tmp_path):
    study = load_study("grid")
    for k, participant in enumerate(["P01", "P02", "P03"], start=1):
        run = ParticipantRun.begin(study, tmp_path, participant)
        assert run.number == k
        assert run.log.header["order"] == [b.name for b in block_order(study, k)]
        assert run.log.header["order_rule"] == "latin-square"
        run.close()
