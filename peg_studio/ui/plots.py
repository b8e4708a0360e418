"""Plots for the studio through matplotlib's Agg canvas (never pyplot), as RGBA pixels.

Each function returns a `Plot`: the pixels plus where its axes sit, so the
scene can draw cursors over the image with pygame instead of re-rendering.
Rendering takes tens of milliseconds, so scenes call these from a job thread.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from peg_studio.ui import theme

DPI = 100


_hex = theme.hex_colour


SERIES = ["#569cf5", "#f5a623", "#54c47a", "#e85c5c", "#b58cf0", "#4fd1c5", "#f0c75e"]


@dataclass(frozen=True)
class Plot:
    """RGBA bytes of `size` (rows top to bottom); `axes` is the plot area (x, y, w, h) in pixels;
    `marks` the pixel centres of named markers (a robustness plot's deciding moments)."""

    data: bytes
    size: tuple[int, int]
    axes: tuple[int, int, int, int]
    x_range: tuple[float, float]
    marks: Mapping[str, tuple[int, int]] = field(default_factory=dict)


def _figure(size_px: tuple[int, int]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(
        figsize=(size_px[0] / DPI, size_px[1] / DPI), dpi=DPI, facecolor=_hex(theme.PANEL)
    )
    FigureCanvasAgg(figure)
    return figure


def _style(axes) -> None:
    axes.set_facecolor(_hex(theme.BACKGROUND))
    for spine in axes.spines.values():
        spine.set_color(_hex(theme.BORDER))
    axes.tick_params(colors=_hex(theme.TEXT_DIM), labelsize=8)
    axes.xaxis.label.set_color(_hex(theme.TEXT_DIM))
    axes.yaxis.label.set_color(_hex(theme.TEXT_DIM))
    axes.title.set_color(_hex(theme.TEXT))
    axes.grid(True, color=_hex(theme.BORDER), linewidth=0.5, alpha=0.6)


def _set_title(figure, axes, title: str) -> None:
    """The axes' title, at its left, shortened with an ellipsis where the figure is too narrow."""
    text = axes.set_title(title, fontsize=10, loc="left", color=_hex(theme.TEXT))
    renderer = figure.canvas.get_renderer()
    room = figure.bbox.width - axes.get_window_extent(renderer).x0 - 6
    shortened = title
    while len(shortened) > 1 and text.get_window_extent(renderer).width > room:
        shortened = shortened[:-1]
        text.set_text(shortened.rstrip() + "…")


def _finish(
    figure,
    axes,
    x_range: tuple[float, float],
    points: Mapping[str, tuple[float, float]] | None = None,
) -> Plot:
    """The drawn figure, and where the data `points` landed in its pixels (top-left origin)."""
    canvas = figure.canvas
    canvas.draw()
    width, height = canvas.get_width_height()
    box = axes.get_window_extent()
    top = height - box.y1
    marks = {}
    for name, point in (points or {}).items():
        x, y = axes.transData.transform(point)
        marks[name] = (round(float(x)), round(height - float(y)))
    return Plot(
        bytes(canvas.buffer_rgba()),
        (width, height),
        (round(box.x0), round(top), round(box.width), round(box.height)),
        x_range,
        marks,
    )


def robustness_plot(
    curves: Mapping[str, np.ndarray],
    hard: Mapping[str, bool],
    size_px: tuple[int, int],
    *,
    dt: float | None = None,
    title: str = "Robustness over time",
    moments: Mapping[str, int] | None = None,
) -> Plot:
    """One line per specification: its robustness signal at each step (>= 0 is satisfied).

    `moments` gives, per specification, the sample that decides its score: marked on its
    line with a ring at the height of the score (the line's value at step 0), whose pixel
    centre is the plot's `marks[name]`."""
    figure = _figure(size_px)
    axes = figure.add_axes((0.09, 0.16, 0.88, 0.72))
    _style(axes)
    length = max((len(values) for values in curves.values()), default=1)
    scale = dt or 1.0
    times = np.arange(length) * scale
    points = {}
    for index, (name, values) in enumerate(curves.items()):
        finite = np.where(np.isfinite(values), values, np.nan)
        label = f"{name} (hard)" if hard.get(name) else name
        axes.plot(
            times[: len(values)],
            finite,
            color=SERIES[index % len(SERIES)],
            linewidth=1.6,
            label=label,
            linestyle="-" if hard.get(name) else "--",
        )
        moment = (moments or {}).get(name)
        if moment is not None and np.isfinite(values[0]):
            points[name] = (moment * scale, float(values[0]))
            axes.plot(
                [moment * scale],
                [values[0]],
                marker="o",
                markersize=8,
                markerfacecolor="none",
                markeredgewidth=2,
                color=SERIES[index % len(SERIES)],
            )
    axes.axhline(0.0, color=_hex(theme.TEXT_DIM), linewidth=0.8)
    axes.set_xlim(0, max((length - 1) * scale, scale))
    axes.set_xlabel("time (s)" if dt else "step")
    axes.set_ylabel("robustness")
    _set_title(figure, axes, title)
    legend = axes.legend(
        fontsize=8,
        loc="upper right",
        frameon=True,
        facecolor=_hex(theme.PANEL),
        edgecolor=_hex(theme.BORDER),
    )
    for text in legend.get_texts():
        text.set_color(_hex(theme.TEXT))
    return _finish(figure, axes, (0.0, max((length - 1) * scale, scale)), points)


def learning_curve_plot(
    points: Sequence[tuple[float, float]],
    size_px: tuple[int, int],
    *,
    x_label: str,
    y_label: str,
    total: float | None = None,
) -> Plot:
    """A learning curve (e.g. episode vs. mean return), with its running mean."""
    figure = _figure(size_px)
    axes = figure.add_axes((0.12, 0.18, 0.84, 0.70))
    _style(axes)
    if points:
        xs, ys = np.array(points, dtype=float).T
        axes.plot(xs, ys, color=SERIES[0], linewidth=1.0, alpha=0.5)
        window = max(len(ys) // 20, 1)
        smooth = np.convolve(ys, np.ones(window) / window, mode="valid")
        axes.plot(xs[window - 1 :], smooth, color=SERIES[1], linewidth=1.8)
    axes.set_xlim(0, total if total else (max(p[0] for p in points) if points else 1))
    axes.set_xlabel(x_label)
    axes.set_ylabel(y_label)
    _set_title(figure, axes, "Learning curve")
    return _finish(figure, axes, axes.get_xlim())


def heatmap_plot(
    values: np.ndarray,
    size_px: tuple[int, int],
    *,
    title: str,
    marks: Mapping[tuple[int, int], str] | None = None,
) -> Plot:
    """A grid of values (rows top to bottom), colour-mapped, with text marks (S, G, obstacles)."""
    figure = _figure(size_px)
    axes = figure.add_axes((0.06, 0.06, 0.78, 0.84))
    _style(axes)
    axes.grid(False)
    image = axes.imshow(values, cmap="viridis", interpolation="nearest")
    colorbar = figure.colorbar(image, ax=axes, fraction=0.05, pad=0.03)
    colorbar.ax.tick_params(colors=_hex(theme.TEXT_DIM), labelsize=8)
    for (row, col), text in (marks or {}).items():
        axes.text(
            col, row, text, ha="center", va="center", color="white", fontsize=9, fontweight="bold"
        )
    axes.set_xticks([])
    axes.set_yticks([])
    axes.set_title(title, fontsize=10, loc="left", color=_hex(theme.TEXT))
    return _finish(figure, axes, (0.0, float(values.shape[1])))
