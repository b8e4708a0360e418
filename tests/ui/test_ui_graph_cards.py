"""Graph: the graphs are drawn in the dark theme on framed cards, and nothing overlaps at 960 px."""

import itertools

import numpy as np
import pygame
import pytest

from peg_studio.ui import theme
from peg_studio.ui.graph import CARD_MARGIN, export_graphs

SIZES = [(960, 640), (1280, 800)]


def _open_graph(studio, size):
    driver = studio("grid-5x5", size=size)
    driver.settle()
    driver.play([{"key": "g"}, {"wait": "jobs"}], tail_frames=4)
    graph = driver.scene
    assert graph.name == "graph" and len(graph.surfaces) == 2
    driver.app.draw(0.0)
    return driver, graph


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_each_graph_is_a_card_with_a_margin_not_a_raw_white_box(studio, size):
    driver, graph = _open_graph(studio, size)
    window = driver.app.window
    for card, image in zip(graph.card_rects(2), graph.surfaces, strict=True):
        assert image.get_size() == graph.image_size()
        placed = image.get_rect(center=card.center)
        assert card.inflate(-2 * CARD_MARGIN, -2 * CARD_MARGIN).contains(placed)
        paper = tuple(image.get_at((0, 0)))[:3]
        assert paper == theme.PANEL, "the graph is drawn in the theme's colours, on a panel"
        assert window.get_at((card.x + CARD_MARGIN // 2, card.centery))[:3] == paper
        pixels = pygame.surfarray.pixels3d(window)[card.left : card.right, card.top : card.bottom]
        # white only in the labels of the heaviest nodes, as on the primary button
        white = np.all(pixels == 255, axis=-1).mean()
        assert white < 0.01, f"{white:.1%} of the card is bare white on the dark theme"


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_cards_widgets_and_ranking_do_not_overlap(studio, size):
    _, graph = _open_graph(studio, size)
    rects = {f"card {i}": rect for i, rect in enumerate(graph.card_rects(2))}
    rects["ranking"] = graph.table.rect
    rects.update({name: widget.rect for name, widget in graph.named.items()})
    window = pygame.Rect((0, 0), size)
    for name, rect in rects.items():
        assert window.contains(rect), f"{name} {rect} leaves the window"
    for (a, rect_a), (b, rect_b) in itertools.combinations(rects.items(), 2):
        assert not rect_a.colliderect(rect_b), f"{a} {rect_a} overlaps {b} {rect_b}"


def test_exported_pngs_keep_the_renderer_s_white_paper(studio, tmp_path):
    _, graph = _open_graph(studio, SIZES[0])
    written = export_graphs(graph.result["panels"], tmp_path / "graphs", "grid-5x5")
    assert len(written) == 2
    for path in written:
        assert tuple(pygame.image.load(str(path)).get_at((0, 0)))[:3] == (255, 255, 255)
