"""Map validation and random generation: every generated map is valid and solvable."""

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.worlds.grid.maps import (
    bfs_distances,
    generate_map,
    hole_weighted_costs,
    validate_desc,
)


@pytest.mark.parametrize("nrow,ncol", [(2, 2), (3, 7), (5, 5), (8, 8), (15, 15), (4, 12)])
@pytest.mark.parametrize("density", [0.0, 0.1, 0.3])
def test_generated_maps_are_valid_over_many_seeds(nrow, ncol, density):
    for seed in range(25):
        desc = generate_map(nrow, ncol, density, np.random.default_rng(seed))
        assert validate_desc(desc) == desc
        assert desc[0][0] == "S" and desc[-1][-1] == "G"
        assert "".join(desc).count("H") == round(density * (nrow * ncol - 2))
        assert bfs_distances(desc, (nrow - 1, ncol - 1))[0, 0] >= nrow + ncol - 2


def test_generation_is_deterministic_per_seed():
    first = generate_map(8, 8, 0.2, np.random.default_rng(3))
    assert first == generate_map(8, 8, 0.2, np.random.default_rng(3))
    assert first != generate_map(8, 8, 0.2, np.random.default_rng(4))


def test_impossible_density_is_a_clear_error():
    assert generate_map(1, 9, 0.0, np.random.default_rng(0)) == ("SFFFFFFFG",)
    with pytest.raises(ConfigError, match="fewer free cells"):
        generate_map(1, 9, 0.1, np.random.default_rng(0))  # a corridor has no way around
    with pytest.raises(ConfigError, match="fewer free cells"):
        generate_map(5, 5, 0.9, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="attempts; lower the density"):
        generate_map(8, 8, 0.7, np.random.default_rng(0))
    with pytest.raises(ConfigError, match=r"\[0, 1\)"):
        generate_map(5, 5, 1.0, np.random.default_rng(0))


@pytest.mark.parametrize(
    "desc,message",
    [
        (["SF", "F"], "different lengths"),
        (["SX", "FG"], "unknown letters"),
        (["SS", "FG"], "exactly one start"),
        (["SF", "FF"], "exactly one goal"),
        (["SH", "HG"], "no obstacle-free path"),
        ("SFG", "list of row strings"),
    ],
)
def test_bad_maps_are_rejected(desc, message):
    with pytest.raises(ConfigError, match=message):
        validate_desc(desc)


def test_bfs_distances_avoid_obstacles():
    desc = ("SFF", "HHF", "GFF")
    dist = bfs_distances(desc, (0, 0))
    assert dist[2, 0] == 6  # around the wall, not the 2 steps through it
    assert dist[1, 0] == -1 and dist[1, 1] == -1


def test_bfs_from_several_sources_takes_the_nearest():
    desc = ("SFFF", "FFFF", "HFFG")
    dist = bfs_distances(desc, [(2, 0), (2, 3)])
    assert dist[2, 0] == 0 and dist[2, 3] == 0
    assert dist[0, 0] == 2 and dist[0, 3] == 2 and dist[1, 1] == 2


def test_hole_weighted_costs_charge_each_hole_beside_an_entered_cell():
    desc = ("SFF", "FHF", "FFG")
    # Entering a cell beside the hole costs 2, any other cell 1 (worked by hand).
    assert hole_weighted_costs(desc, (2, 2), 1.0).tolist() == [
        [6, 4, 3],
        [4, -1, 1],
        [3, 1, 0],
    ]
    assert hole_weighted_costs(desc, (2, 2), 0.0).tolist() == [[4, 3, 2], [3, -1, 1], [2, 1, 0]]


def test_hole_weighted_costs_without_a_hole_cost_are_the_bfs_steps():
    for seed in range(10):
        desc = generate_map(8, 8, 0.2, np.random.default_rng(seed))
        costs = hole_weighted_costs(desc, (7, 7), 0.0)
        assert np.array_equal(costs, bfs_distances(desc, (7, 7)))


def test_hole_weighted_costs_mark_walled_off_cells():
    costs = hole_weighted_costs(("SHF", "HFF", "FFG"), (2, 2), 1.0)
    assert costs[0, 0] == -1 and costs[0, 1] == -1 and costs[1, 1] > 0
