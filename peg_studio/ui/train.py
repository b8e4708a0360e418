"""Train: choose what to train on and how, see the inferred rewards, train with progress and Cancel.

The choices: the reward source, the budget, which sessions (own, the bundled
examples, one operator's; complete takes only unless included), the seed, and
how PeGLearn learns the graph (aggregate, hard specifications above soft ones).
Every run is kept in a folder of its own with its configuration and result.
Training runs the one training pipeline (the world's recipe: Double-Q for the
grid, PPO for the car) in a worker process, so the window keeps drawing at full
rate; the progress bar, the learning curve and the result come back through the job.
The worker is started, and has imported the learners, while the person is still choosing.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pygame
import pygame_gui

from peg_studio.ui import theme
from peg_studio.ui.catalog import start_loading
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.plots import heatmap_plot, learning_curve_plot
from peg_studio.ui.scenes import Pop, Push, Transition
from peg_studio.ui.training import new_run_folder, reward_preview, train_job
from peg_studio.ui.widgets import (
    GuiScene,
    button,
    draw_bar,
    draw_header,
    fit_text,
    image_surface,
)
from peg_studio.worlds import World, world_of
from peg_studio.worlds.training import GRAPH_AGGREGATES, TrainRequest

if TYPE_CHECKING:
    from peg_studio.tasks import Task

LEFT_WIDTH = 320
SOURCES = {
    "learned": "Learned graph (PeGLearn)",
    "manual": "Manual DAG (task file)",
    "expert": "Expert reward (hand-written)",
}
CURVE_REDRAW_S = 0.5
CURVE_DRAW_SHARE = 0.1
"""The learning curve is redrawn at most every CURVE_REDRAW_S, and no more often than keeps
its drawing (matplotlib, on a thread of the studio's process) within this share of a core:
redrawn every 0.5 s it took 40 % of a core during a car training, beside the worker."""
SESSION_CHOICES = {
    "all": "Own sessions and examples",
    "own": "Own sessions only",
    "examples": "Bundled examples only",
}
"""Which sessions to train on; each operator of the own sessions is a choice too."""
CONTROL_GAP = 44
JOB_IMPORTS = (
    "peg_studio.tasks",
    "peg_studio.learn.scoring",
    "peg_studio.worlds.training",
    "peg_studio.ui.training",
)
"""What every training job imports, before its world's recipe and learners."""


def worker_imports(world: World) -> tuple[str, ...]:
    """What the training worker imports before S is pressed: the job's modules, the world's
    recipe and its learners (torch and stable-baselines3 for PPO)."""
    return (*JOB_IMPORTS, f"{world.package}.recipe", *world.training_imports)


def draw_curve(points: list, size_px: tuple[int, int], x_label: str, *, progress: Any = None):
    """The learning curve plot (a job: matplotlib takes tens of milliseconds)."""
    return learning_curve_plot(points, size_px, x_label=x_label, y_label="return")


def reward_heatmap(
    task: Task,
    paths: list[str],
    request: TrainRequest,
    include_incomplete: bool,
    size_px: tuple[int, int],
    *,
    progress: Any = None,
):
    """The inferred rewards training will use, plotted (a job)."""
    data = reward_preview(task, paths, request, include_incomplete)
    title = f"Inferred rewards ({request.source}, {data.demos} demos)"
    return heatmap_plot(data.rewards, size_px, title=title, marks=data.marks)


def trained_reward_heatmap(
    task: Task, policy_path: str, size_px: tuple[int, int], *, progress: Any = None
):
    """The reward a policy was trained on, plotted, when its world can map it (else None)."""
    values = world_of(task).recipe.trained_reward_map(task, Path(policy_path))
    if values is None:
        return None
    return heatmap_plot(values, size_px, title="Learned reward over the workspace (x, y)")


class TrainScene(GuiScene):
    name = "train"
    still = True
    hints = (
        ("S", "start"),
        ("Tab", "reward source"),
        ("[ ]", "seed"),
        ("Esc", "cancel / back"),
        ("P", "replay"),
    )

    def __init__(self, catalog: Any = None) -> None:
        self.catalog = catalog

    def enter(self, context: Any) -> None:
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.world = world_of(self.task)
        self.sources = [key for key in SOURCES if key in self.world.reward_sources]
        self.source = "learned"
        self.budgets = self.world.budget.presets
        self.budget = next(iter(self.budgets), None)
        self.agent = self.world.agents[0] if self.world.agents else None
        self.which = "all"
        self.complete_only = True
        self.seed = context.seed
        self.graph_aggregate = GRAPH_AGGREGATES[0]
        self.hard_above_soft = False
        self.last_run: Any = None
        self.catalog_job: Job | None = None
        self.preview_job: Job | None = None
        self.train_job: Job | None = None
        self.heatmap: pygame.Surface | None = None
        self.curve: pygame.Surface | None = None
        self.curve_job: Job | None = None
        self.curve_source: Job | None = None
        self.curve_points = 0
        self.since_curve = 0.0
        self.curve_wait = CURVE_REDRAW_S
        self.result: dict | None = None
        self.status = ""
        # The worker starts and imports the learners while the person chooses: S trains at once.
        context.jobs.keep_worker_warm(worker_imports(self.world))
        super().enter(context)
        if self.catalog is None:
            self.catalog_job = start_loading(context, self.task)
        else:
            self.preview()

    def exit(self) -> None:
        self.context.jobs.keep_worker_warm(None)  # its memory back once Train is left
        super().exit()

    @property
    def session_paths(self) -> list[str]:
        """The chosen sessions' files."""
        if self.catalog is None:
            return []
        chosen = self.catalog.chosen(self.which, include_incomplete=not self.complete_only)
        return [str(entry.path) for entry in chosen]

    @property
    def session_choices(self) -> dict[str, str]:
        """Choice key -> label: the fixed ones and one per operator of the own sessions."""
        operators = self.catalog.operators if self.catalog is not None else []
        return {
            **SESSION_CHOICES,
            **{f"operator:{name}": f"Operator: {name}" for name in operators},
        }

    @property
    def learner(self) -> str:
        """The learner as the screen names it: the chosen agent, else the world's one."""
        return self.agent.upper() if self.agent is not None else self.world.learner

    @property
    def request(self) -> TrainRequest:
        """The choices as the training pipeline takes them."""
        return TrainRequest(
            source=self.source,
            seed=self.seed,
            budget=self.budgets.get(self.budget),
            options={"agent": self.agent} if self.agent is not None else {},
            graph_aggregate=self.graph_aggregate,
            hard_above_soft=self.hard_above_soft,
        )

    def preview(self) -> None:
        """The inferred rewards for the chosen source, in a world that can show them first."""
        if not self.world.previews_rewards or not self.session_paths:
            self.heatmap = None
            return
        self.preview_job = self.context.jobs.start_thread(
            "preview",
            "inferring rewards",
            reward_heatmap,
            self.task,
            self.session_paths,
            self.request,
            not self.complete_only,
            self.heatmap_rect.size,
        )

    def resize(self, size: tuple[int, int]) -> None:
        super().resize(size)
        if self.heatmap is not None and self.heatmap.get_size() != self.heatmap_rect.size:
            self.preview()
        if self.curve is not None and self.curve.get_size() != self.curve_rect.size:
            self.curve_points = -1  # drawn again at the new size on the next frame
            self.since_curve = math.inf

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        x, y = theme.PADDING + 12, theme.HEADER_HEIGHT + 44
        inner = LEFT_WIDTH - 24
        self.add(
            "train.source",
            pygame_gui.elements.UIDropDownMenu(
                [SOURCES[key] for key in self.sources],
                SOURCES[self.source],
                pygame.Rect(x, y, inner, 34),
                self.manager,
            ),
        )
        self.labels_at: list[tuple[str, int]] = [("Reward source", y - 22)]
        y += 62
        if self.budgets:
            self.add(
                "train.budget",
                pygame_gui.elements.UIDropDownMenu(
                    list(self.budgets), self.budget, pygame.Rect(x, y, inner, 34), self.manager
                ),
            )
            self.labels_at.append(("Training budget", y - 22))
            y += 62
        if self.agent is not None:
            self.add(
                "train.agent",
                pygame_gui.elements.UIDropDownMenu(
                    [agent.upper() for agent in self.world.agents],
                    self.agent.upper(),
                    pygame.Rect(x, y, inner, 34),
                    self.manager,
                ),
            )
            self.labels_at.append(("Agent", y - 22))
            y += 62
        choices = self.session_choices
        if self.which not in choices:
            self.which = "all"
        self.add(
            "train.sessions",
            pygame_gui.elements.UIDropDownMenu(
                list(choices.values()),
                choices[self.which],
                pygame.Rect(x, y, inner, 34),
                self.manager,
            ),
        )
        self.labels_at.append(("Sessions", y - 22))
        y += CONTROL_GAP
        self.add(
            "train.complete",
            button(
                self.manager,
                pygame.Rect(x, y, inner, 34),
                "Complete takes only" if self.complete_only else "Incomplete takes included",
                tooltip="Takes stopped before the episode ended are left out unless included",
            ),
        )
        y += CONTROL_GAP
        self.add("train.seed_down", button(self.manager, pygame.Rect(x, y, 40, 34), "-"))
        self.add("train.seed_up", button(self.manager, pygame.Rect(x + inner - 40, y, 40, 34), "+"))
        self.seed_centre = (x + inner // 2, y + 17)
        y += CONTROL_GAP
        half = (inner - 8) // 2
        learned = self.source == "learned"
        self.add(
            "train.aggregate",
            button(
                self.manager,
                pygame.Rect(x, y, half, 34),
                f"Aggregate: {self.graph_aggregate}",
                tooltip="How PeGLearn combines the demonstrations' graphs (learned graph)",
            ),
        )
        self.add(
            "train.hard_above_soft",
            button(
                self.manager,
                pygame.Rect(x + half + 8, y, half, 34),
                f"Hard > soft: {'on' if self.hard_above_soft else 'off'}",
                tooltip="Put every hard specification above every soft one (learned graph)",
            ),
        )
        for name in ("train.aggregate", "train.hard_above_soft"):
            self.named[name].enable() if learned else self.named[name].disable()
        self.controls_y = y
        running = self.train_job is not None and self.train_job.running
        self.add(
            "train.start",
            button(
                self.manager,
                pygame.Rect(x, height - 190, inner, 44),
                "Start training  [S]",
                primary=True,
            ),
        )
        self.add(
            "train.cancel",
            button(
                self.manager, pygame.Rect(x, height - 136, inner, 36), "Cancel  [Esc]", danger=True
            ),
        )
        self.add(
            "train.replay",
            button(self.manager, pygame.Rect(x, height - 92, inner, 36), "Replay the policy  [P]"),
        )
        self.named["train.start"].disable() if running else self.named["train.start"].enable()
        self.named["train.cancel"].enable() if running else self.named["train.cancel"].disable()
        right = LEFT_WIDTH + 2 * theme.PADDING
        half = (width - right - 2 * theme.PADDING) // 2
        self.heatmap_rect = pygame.Rect(
            right, theme.HEADER_HEIGHT + 40, half, height - theme.HEADER_HEIGHT - 170
        )
        self.curve_rect = pygame.Rect(
            self.heatmap_rect.right + theme.PADDING,
            self.heatmap_rect.y,
            half,
            self.heatmap_rect.height,
        )
        self.progress_rect = pygame.Rect(
            right, self.heatmap_rect.bottom + 40, width - right - theme.PADDING, 22
        )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "train.source" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.source = next(key for key, label in SOURCES.items() if label == event.text)
            self._changed()  # the graph's buttons apply to the learned graph only
        elif name == "train.budget" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.budget = event.text
        elif name == "train.agent" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.agent = event.text.lower()
        elif name == "train.sessions" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            self.which = next(k for k, label in self.session_choices.items() if label == event.text)
            self.preview()
        elif name == "train.complete":
            self.complete_only = not self.complete_only
            self._changed()
        elif name in ("train.seed_down", "train.seed_up"):
            self.seed = max(self.seed + (1 if name == "train.seed_up" else -1), 0)
        elif name == "train.aggregate":
            index = GRAPH_AGGREGATES.index(self.graph_aggregate)
            self.graph_aggregate = GRAPH_AGGREGATES[(index + 1) % len(GRAPH_AGGREGATES)]
            self._changed()
        elif name == "train.hard_above_soft":
            self.hard_above_soft = not self.hard_above_soft
            self._changed()
        elif name == "train.start":
            self.start()
        elif name == "train.cancel":
            self.cancel()
        elif name == "train.replay":
            return self._replay()
        return None

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key == pygame.K_ESCAPE:
            if self.train_job is not None and self.train_job.running:
                self.cancel()
                return None
            return Pop()
        if key == pygame.K_s:
            self.start()
        elif key == pygame.K_TAB:
            self.source = self.sources[(self.sources.index(self.source) + 1) % len(self.sources)]
            self._changed()
        elif key in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            self.seed = max(self.seed + (1 if key == pygame.K_RIGHTBRACKET else -1), 0)
        elif key == pygame.K_p:
            return self._replay()
        return None

    def _changed(self) -> None:
        """A choice that changes the rewards: the buttons say it, the preview follows."""
        self.resize(self.context.window_size)
        self.preview()

    def _replay(self) -> Transition:
        from peg_studio.ui.replay import ReplayScene

        tested = self.result.get("replay") if self.result else None
        return Push(ReplayScene(self.catalog, run=self.last_run, tested=tested))

    def start(self) -> None:
        if self.train_job is not None and self.train_job.running:
            return
        if not self.session_paths:
            self.status = "No demonstrations of this task yet: record some first."
            return
        folder = new_run_folder(self.context.sessions_dir, self.task.name)
        self.last_run = folder
        self.train_job = self.context.jobs.start_process(
            "train",
            f"training {self.learner}",
            train_job,
            self.task.name,
            self.session_paths,
            self.request,
            str(folder),
            not self.complete_only,
        )
        self.curve_source = self.train_job
        self.result = None
        self.curve = None
        self.curve_points = 0
        self.status = "Training in a worker process…"
        self.resize(self.context.window_size)

    def cancel(self) -> None:
        if self.train_job is not None and self.train_job.running:
            self.train_job.cancel()
            self.status = "Cancelling…"

    @property
    def frame_rate(self) -> int:
        """A still screen's, and 10 while a training runs (a progress bar and a curve): at 60
        the studio's redraws took most of a core beside the worker and slowed its training
        (docs/results/car.md)."""
        return 10 if self.train_job is not None else super().frame_rate

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        self.since_curve += elapsed
        job = self.curve_source  # kept after the job ends: its last points are drawn too
        if (
            job is not None
            and len(job.points) != self.curve_points
            and self.since_curve >= self.curve_wait
            and self.curve_job is None
        ):
            self.since_curve = 0.0
            self.curve_points = len(job.points)
            self.curve_job = self.context.jobs.start_thread(
                "curve",
                "drawing the learning curve",
                draw_curve,
                list(job.points),
                self.curve_rect.size,
                "training episode",
            )
        for attribute, finished in self.ended_jobs(
            "catalog_job", "preview_job", "train_job", "curve_job"
        ):
            if finished.state is JobState.CANCELLED:
                self.status = "Training cancelled."
                self.since_curve = math.inf  # the points that came before the cancel
                self.resize(self.context.window_size)
                continue
            if finished.state is JobState.FAILED:
                self.resize(self.context.window_size)
                return Push(FailureDialog(finished.failure))
            if attribute == "catalog_job":
                self.catalog = finished.result
                self._changed()
            elif attribute == "preview_job":
                if finished.result is not None:  # None: the world cannot map its reward
                    self.heatmap = image_surface(finished.result.data, finished.result.size)
            elif attribute == "curve_job":
                self.curve = image_surface(finished.result.data, finished.result.size)
                drawing_s = time.monotonic() - finished.started
                self.curve_wait = max(CURVE_REDRAW_S, drawing_s / CURVE_DRAW_SHARE)
            else:
                self.result = finished.result
                summary = self.result["evaluation"]
                self.status = (
                    f"Done: success {summary['success_rate']:.0%}, "
                    f"violations {summary['violation_rate']:.0%}. Run kept in {self.last_run}"
                )
                self.since_curve = math.inf
                if not self.world.previews_rewards and self.source != "expert":
                    self.preview_job = self.context.jobs.start_thread(
                        "preview",
                        "drawing the learned reward",
                        trained_reward_heatmap,
                        self.task,
                        self.result["policy"],
                        self.heatmap_rect.size,
                    )
                self.resize(self.context.window_size)
        return None

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        draw_header(
            surface,
            f"Train · {self.task.name}",
            f"{self.learner} on rewards inferred from the ranked demonstrations",
        )
        height = surface.get_height()
        left = pygame.Rect(
            theme.PADDING, theme.HEADER_HEIGHT + 10, LEFT_WIDTH, height - theme.HEADER_HEIGHT - 52
        )
        inner = theme.draw_panel(surface, left)
        for label, label_y in self.labels_at:
            theme.draw_text(
                surface,
                label,
                (inner.x, label_y),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
                bold=True,
            )
        theme.draw_text(
            surface,
            f"seed {self.seed}",
            self.seed_centre,
            size=theme.FONT_BODY,
            bold=True,
            anchor="center",
        )
        count = len(self.session_paths)
        lines = [f"{count} demonstrations"]
        y = self.controls_y + CONTROL_GAP
        for line in lines:
            theme.draw_text(
                surface, line, (inner.x, y), size=theme.FONT_SMALL, colour=theme.TEXT_DIM
            )
            y += 20
        warning = self.result.get("warning") if self.result is not None else None
        if warning:
            for line in theme.wrap_text(
                f"{warning[0].upper()}{warning[1:]}.", inner.width, theme.FONT_SMALL
            ):
                theme.draw_text(
                    surface, line, (inner.x, y + 8), size=theme.FONT_SMALL, colour=theme.WARN
                )
                y += 18
        for rect, image, empty in (
            (
                self.heatmap_rect,
                self.heatmap,
                "Reward heatmap"
                if self.world.previews_rewards
                else "The reward is fitted during training",
            ),
            (self.curve_rect, self.curve, "The learning curve appears here"),
        ):
            pygame.draw.rect(surface, theme.PANEL, rect, border_radius=6)
            if image is not None:
                surface.blit(image, rect.topleft, pygame.Rect((0, 0), rect.size))
            else:
                theme.draw_placeholder(surface, empty, rect.center)
            pygame.draw.rect(surface, theme.BORDER, rect, width=1, border_radius=6)
        job = self.train_job
        theme.draw_text(
            surface,
            "Progress",
            (self.progress_rect.x, self.progress_rect.y - 24),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
            bold=True,
        )
        fraction = job.fraction if job is not None else (1.0 if self.result is not None else 0.0)
        draw_bar(surface, self.progress_rect, fraction)
        message = f"{job.message}  ({fraction:.0%})" if job is not None else self.status
        theme.draw_text(
            surface,
            fit_text(message, self.progress_rect.width, theme.FONT_BODY),
            (self.progress_rect.x, self.progress_rect.bottom + 10),
            size=theme.FONT_BODY,
            colour=theme.TEXT,
        )
