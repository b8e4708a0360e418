"""Replay: the trained policy's rollouts animated, beside a human demonstration of the task.

Seed controls re-run the rollouts; counters add up successes and hard
violations over the episodes shown. Rollouts are computed by the world's recipe
in a worker process (a learner such as PPO loads its model there, not in the
window's process) and drawn frame by frame.
"""

from __future__ import annotations

from typing import Any

import pygame

from peg_studio.ui import theme
from peg_studio.ui.canvas import Camera
from peg_studio.ui.catalog import start_loading
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.scenes import Pop, Push, Transition
from peg_studio.ui.training import find_policy, policy_rollouts
from peg_studio.ui.widgets import GuiScene, button, draw_header
from peg_studio.ui.world_view import DemoPlayback, WorldDrawing
from peg_studio.worlds.training import retrain_warning

EPISODES = 10
TURN_STEPS_PER_S = 6.0
END_PAUSE_S = 0.8


def best_human_demo(catalog: Any) -> Any:
    """The best-ranked demonstration by a person (synthetic ones only if there is no other)."""
    if catalog is None or not catalog.usable:
        return None
    ranked = sorted(catalog.usable, key=lambda entry: entry.rank or 10**9)
    human = [entry for entry in ranked if not entry.session.operator.startswith("synthetic")]
    return (human or ranked)[0]


class ReplayScene(GuiScene):
    name = "replay"
    hints = (
        ("Space", "pause"),
        ("N", "next episode"),
        ("[ ]", "seed -/+"),
        ("R", "run again"),
        ("Esc", "back"),
    )

    def __init__(self, catalog: Any = None, *, source: str | None = None) -> None:
        self.catalog = catalog
        self.source = source

    def enter(self, context: Any) -> None:
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.seed = context.seed
        self.policy_path = find_policy(context.sessions_dir, self.task, self.source)
        self.retrain = retrain_warning(self.task, self.policy_path) if self.policy_path else None
        self.rollouts: dict | None = None
        self.episode = 0
        self.position = 0.0
        self.paused = False
        self.hold = 0.0
        self.shown = 0
        self.successes = 0
        self.violations = 0
        self.demo_entry = None
        self.demo: DemoPlayback | None = None
        self.jobs: dict[str, Job] = {}
        self.drawing = WorldDrawing()
        super().enter(context)
        if self.catalog is None:
            self.jobs["catalog"] = start_loading(context, self.task)
        else:
            self._load_demo()
        self.run()

    def run(self) -> None:
        """Compute a new set of rollouts for the current seed."""
        if self.policy_path is None:
            return
        self.jobs["rollouts"] = self.context.jobs.start_process(
            "rollouts",
            "running the policy",
            policy_rollouts,
            self.task.name,
            str(self.policy_path),
            EPISODES,
            self.seed,
        )

    def _load_demo(self) -> None:
        self.demo_entry = best_human_demo(self.catalog)
        if self.demo_entry is not None:
            self.jobs["demo"] = self.context.jobs.start_thread(
                "demo",
                "preparing the demonstration",
                DemoPlayback,
                self.task,
                self.demo_entry.session,
            )

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        top = theme.HEADER_HEIGHT + 96
        half = (width - 3 * theme.PADDING) // 2
        self.policy_rect = pygame.Rect(theme.PADDING, top, half, height - top - 100)
        self.demo_rect = pygame.Rect(
            self.policy_rect.right + theme.PADDING, top, half, self.policy_rect.height
        )
        y = theme.HEADER_HEIGHT + 10
        self.add(
            "replay.seed_down", button(self.manager, pygame.Rect(theme.PADDING, y, 40, 34), "-")
        )
        self.add(
            "replay.seed_up", button(self.manager, pygame.Rect(theme.PADDING + 150, y, 40, 34), "+")
        )
        self.add(
            "replay.run",
            button(
                self.manager,
                pygame.Rect(theme.PADDING + 200, y, 130, 34),
                "Run again  [R]",
                primary=True,
            ),
        )
        self.add(
            "replay.next",
            button(self.manager, pygame.Rect(theme.PADDING + 340, y, 150, 34), "Next episode  [N]"),
        )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        actions = {
            "replay.seed_down": pygame.K_LEFTBRACKET,
            "replay.seed_up": pygame.K_RIGHTBRACKET,
            "replay.run": pygame.K_r,
            "replay.next": pygame.K_n,
        }
        return self.on_key(actions[name], event) if name in actions else None

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key == pygame.K_ESCAPE:
            return Pop()
        if key in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            self.seed = max(self.seed + (1 if key == pygame.K_RIGHTBRACKET else -1), 0)
            self._reset_counters()
            self.run()
        elif key == pygame.K_r:
            self._reset_counters()
            self.run()
        elif key == pygame.K_n:
            self._next_episode()
        elif key == pygame.K_SPACE:
            self.paused = not self.paused
        return None

    def _reset_counters(self) -> None:
        self.rollouts = None
        self.episode = 0
        self.position = 0.0
        self.shown = self.successes = self.violations = 0

    def _count_episode(self) -> None:
        self.shown += 1
        self.successes += int(self.rollouts["success"][self.episode])
        self.violations += int(self.rollouts["violations"][self.episode])

    def _next_episode(self) -> None:
        if self.rollouts is None:
            return
        if self.shown <= self.episode:
            self._count_episode()
        self.episode = (self.episode + 1) % len(self.rollouts["frames"])
        if self.episode == 0:
            self.shown = self.successes = self.violations = 0
        self.position = 0.0
        self.hold = 0.0

    def update(self, dt: float) -> Transition | None:
        if self.paused:
            return None
        if self.rollouts is None:
            self._play_demo_alone(dt)
            return None
        rate = _steps_per_second(self.rollouts["step_seconds"])
        last = len(self.rollouts["frames"][self.episode]) - 1
        if self.position >= last:
            self.hold += dt
            if self.hold >= END_PAUSE_S:
                self._next_episode()
            return None
        self.position = min(self.position + dt * rate, float(last))
        return None

    def _play_demo_alone(self, dt: float) -> None:
        """No rollouts (yet, or no policy at all): the demonstration still plays, on a loop."""
        if self.demo is None:
            return
        if self.position >= self.demo.steps:
            self.hold += dt
            if self.hold >= END_PAUSE_S:
                self.position = self.hold = 0.0
            return
        rate = _steps_per_second(self.demo_entry.session.dt)
        self.position = min(self.position + dt * rate, float(self.demo.steps))

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        for name, job in list(self.jobs.items()):
            if job.running:
                continue
            del self.jobs[name]
            if job.state is JobState.FAILED:
                return Push(FailureDialog(job.failure))
            if job.state is not JobState.DONE:
                continue
            if name == "catalog":
                self.catalog = job.result
                self._load_demo()
            elif name == "demo":
                self.demo = job.result
            else:
                self._reset_counters()
                self.rollouts = job.result
        return None

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        subtitle = (
            f"policy trained on the {self.policy_path.parent.name} reward, beside a demonstration"
            if self.policy_path is not None
            else "no trained policy yet; a demonstration of the task"
        )
        draw_header(surface, f"Replay · {self.task.name}", subtitle)
        theme.draw_text(
            surface,
            f"seed {self.seed}",
            (theme.PADDING + 95, theme.HEADER_HEIGHT + 27),
            size=theme.FONT_BODY,
            bold=True,
            anchor="center",
        )
        counters = (
            f"episodes {self.shown}   success {self.successes}   violations {self.violations}"
        )
        theme.draw_text(
            surface,
            counters,
            (surface.get_width() - theme.PADDING, theme.HEADER_HEIGHT + 27),
            size=theme.FONT_HEADING,
            bold=True,
            anchor="midright",
        )
        for rect, title in ((self.policy_rect, "Policy"), (self.demo_rect, "Human demonstration")):
            pygame.draw.rect(
                surface, theme.PANEL, rect.inflate(8, 34).move(0, -13), border_radius=6
            )
            theme.draw_text(surface, title, (rect.x, rect.y - 26), size=theme.FONT_BODY, bold=True)
        if self.retrain:
            theme.draw_text(
                surface,
                self.retrain,
                (theme.PADDING, theme.HEADER_HEIGHT + 55),
                size=theme.FONT_SMALL,
                colour=theme.WARN,
                anchor="midleft",
            )
        self._draw_policy(surface)
        if self.demo is not None:
            camera = self.demo.camera(self.demo_rect)
            self.demo.draw(surface, camera, min(self.position, float(self.demo.steps)))
            theme.draw_text(
                surface,
                f"{self.demo_entry.name}  (rank {self.demo_entry.rank})",
                (self.demo_rect.x, self.demo_rect.bottom + 8),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
            )
        else:
            theme.draw_placeholder(
                surface, "no demonstration of this task yet", self.demo_rect.center
            )

    def _draw_policy(self, surface: pygame.Surface) -> None:
        rect = self.policy_rect
        if self.rollouts is None:
            if self.policy_path is None:
                text = "No trained policy for this task yet: train one on the Train screen (T)."
            else:
                text = "Running the policy…"
            theme.draw_placeholder(surface, text, rect.center)
            return
        frames = self.rollouts["frames"][self.episode]
        camera = Camera(tuple(self.rollouts["bounds"]), rect, self.rollouts["y_up"])
        whole = min(int(self.position), len(frames) - 1)
        following = frames[min(whole + 1, len(frames) - 1)]
        self.drawing.draw(surface, camera, frames[whole], following, self.position - whole)
        if self.position >= len(frames) - 1:
            success = self.rollouts["success"][self.episode]
            violated = self.rollouts["violations"][self.episode]
            verdict, colour = (
                ("goal reached", theme.GOOD)
                if success
                else (("hard violation", theme.BAD) if violated else ("step cap", theme.WARN))
            )
            theme.draw_text(
                surface,
                verdict,
                (rect.centerx, rect.y + 20),
                size=theme.FONT_HEADING,
                colour=colour,
                bold=True,
                anchor="center",
            )
        theme.draw_text(
            surface,
            f"episode {self.episode + 1}/{len(self.rollouts['frames'])} · "
            f"step {whole}/{len(frames) - 1}",
            (rect.x, rect.bottom + 8),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
        )


def _steps_per_second(step_seconds: float | None) -> float:
    """Real time for a world with a control period; a steady pace for a turn-based one."""
    return 1.0 / step_seconds if step_seconds else TURN_STEPS_PER_S
