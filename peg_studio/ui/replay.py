"""Replay: a trained policy's rollouts animated, beside the best human demonstration of the task.

Pick a training run (the newest by default); its test episodes run in a worker
process (a learner such as PPO loads its model there, not in the window's
process) and each one plays as soon as it is done. After the last episode the
totals stay on screen; Loop plays the episodes again, on request. Seed controls
run the episodes again from another seed.
"""

from __future__ import annotations

from typing import Any

import pygame
import pygame_gui

from peg_studio.ui import theme
from peg_studio.ui.canvas import Camera
from peg_studio.ui.catalog import start_loading
from peg_studio.ui.dialogs import FailureDialog
from peg_studio.ui.jobs import Job, JobState
from peg_studio.ui.scenes import Pop, Push, Transition
from peg_studio.ui.training import TrainingRun, list_runs, policy_rollouts
from peg_studio.ui.widgets import GuiScene, button, draw_header, fit_text
from peg_studio.ui.world_view import DemoPlayback, WorldDrawing
from peg_studio.worlds.training import retrain_warning

EPISODES = 10
TURN_STEPS_PER_S = 6.0
END_PAUSE_S = 0.8
TOP_ROW_HEIGHT = 34
TALLY_HEIGHT = 34


def best_human_demo(catalog: Any) -> Any:
    """The best-ranked complete demonstration by a person (a synthetic one only if there is
    no other); incomplete takes are not demonstrations (`Catalog.usable`)."""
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
        ("Home", "from the start"),
        ("L", "loop"),
        ("[ ]", "seed -/+"),
        ("R", "run again"),
        ("Esc", "back"),
    )

    def __init__(
        self, catalog: Any = None, *, run: Any = None, tested: tuple[int, list] | None = None
    ) -> None:
        self.catalog = catalog
        self.wanted_run = run
        """The folder of the run to show first (Train's last one); None: the newest."""
        self.tested = tested
        """(seed, episodes) that training already ran for `run`, shown without a new worker."""

    def enter(self, context: Any) -> None:
        from peg_studio.tasks import load_task

        self.task = load_task(context.task_name)
        self.seed = context.seed
        self.runs: list[TrainingRun] = list_runs(context.sessions_dir, self.task)
        self.run_index = next(
            (i for i, run in enumerate(self.runs) if run.folder == self.wanted_run), 0
        )
        self.episodes: list[dict] = []
        self.retrain: str | None = None
        self.episode = 0
        self.position = 0.0
        self.paused = False
        self.loop = False
        self.finished = False
        self.hold = 0.0
        self.demo_entry = None
        self.demo: DemoPlayback | None = None
        self.demo_position = 0.0
        self.demo_hold = 0.0
        self.jobs: dict[str, Job] = {}
        self.drawing = WorldDrawing()
        super().enter(context)
        if self.catalog is None:
            self.jobs["catalog"] = start_loading(context, self.task)
        else:
            self._load_demo()
        self.run()

    @property
    def current_run(self) -> TrainingRun | None:
        return self.runs[self.run_index] if self.runs else None

    @property
    def policy_path(self) -> Any:
        run = self.current_run
        return run.policy if run is not None else None

    # --- the rollouts ------------------------------------------------------------------------

    def run(self) -> None:
        """Run the test episodes of the chosen run's policy from the current seed."""
        old = self.jobs.pop("rollouts", None)
        if old is not None and old.running:
            old.cancel()
        self.episodes = []
        self.episode = 0
        self.position = self.hold = 0.0
        self.finished = False
        self.retrain = None
        if self.policy_path is None:
            return
        self.retrain = retrain_warning(self.task, self.policy_path)
        run = self.current_run
        if (
            self.tested is not None
            and run is not None
            and run.folder == self.wanted_run
            and self.tested[0] == self.seed
            and len(self.tested[1]) == EPISODES
        ):
            self.episodes = list(self.tested[1])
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

    @property
    def shown(self) -> int:
        """Episodes played to their end (all of them once finished)."""
        return len(self.episodes) if self.finished else min(self.episode, len(self.episodes))

    def tally(self) -> tuple[int, int, int]:
        """(episodes, successes, hard violations) over the episodes shown."""
        seen = self.episodes[: self.shown]
        return (
            len(seen),
            sum(bool(e["success"]) for e in seen),
            sum(bool(e["violation"]) for e in seen),
        )

    def _next_episode(self) -> None:
        """On to the next episode once it has arrived; after the last, stop (or loop)."""
        if not self.episodes or self.episode >= len(self.episodes):
            return
        if self.episode + 1 < EPISODES:
            if self.episode + 1 < len(self.episodes) or "rollouts" in self.jobs:
                self.episode += 1
                self.position = self.hold = 0.0
            return
        self.finished = True
        if self.loop:
            self.episode = 0
            self.position = self.hold = 0.0
        else:  # the last episode stays on its last step, under the totals
            self.position = float(len(self.episodes[self.episode]["frames"]) - 1)

    def _waiting(self) -> bool:
        """The current episode has not arrived yet (the worker is still running it)."""
        return self.episode >= len(self.episodes)

    # --- layout and input --------------------------------------------------------------------

    def build(self, size: tuple[int, int]) -> None:
        width, height = size
        y = theme.HEADER_HEIGHT + 10
        top = y + TOP_ROW_HEIGHT + TALLY_HEIGHT + 40
        half = (width - 3 * theme.PADDING) // 2
        self.policy_rect = pygame.Rect(theme.PADDING, top, half, height - top - 100)
        self.demo_rect = pygame.Rect(
            self.policy_rect.right + theme.PADDING, top, half, self.policy_rect.height
        )
        self.tally_y = y + TOP_ROW_HEIGHT + 8
        x = theme.PADDING
        self.add("replay.seed_down", button(self.manager, pygame.Rect(x, y, 40, 34), "-"))
        self.add("replay.seed_up", button(self.manager, pygame.Rect(x + 150, y, 40, 34), "+"))
        self.add(
            "replay.run",
            button(self.manager, pygame.Rect(x + 200, y, 130, 34), "Run again  [R]", primary=True),
        )
        self.add(
            "replay.next",
            button(self.manager, pygame.Rect(x + 340, y, 150, 34), "Next episode  [N]"),
        )
        self.add(
            "replay.loop",
            button(
                self.manager,
                pygame.Rect(x + 500, y, 120, 34),
                f"Loop: {'on' if self.loop else 'off'}  [L]",
            ),
        )
        if self.runs:
            labels = [run.label for run in self.runs]
            self.add(
                "replay.runs",
                pygame_gui.elements.UIDropDownMenu(
                    labels,
                    labels[self.run_index],
                    pygame.Rect(x + 630, y, width - x - 630 - theme.PADDING, 34),
                    self.manager,
                ),
            )

    def on_widget(self, name: str, event: Any) -> Transition | None:
        if name == "replay.runs" and event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            labels = [run.label for run in self.runs]
            if event.text in labels:
                self.run_index = labels.index(event.text)
                self.run()
            return None
        actions = {
            "replay.seed_down": pygame.K_LEFTBRACKET,
            "replay.seed_up": pygame.K_RIGHTBRACKET,
            "replay.run": pygame.K_r,
            "replay.next": pygame.K_n,
            "replay.loop": pygame.K_l,
        }
        return self.on_key(actions[name], event) if name in actions else None

    def on_key(self, key: int, event: Any) -> Transition | None:
        if key == pygame.K_ESCAPE:
            return Pop()
        if key in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            self.seed = max(self.seed + (1 if key == pygame.K_RIGHTBRACKET else -1), 0)
            self.run()
        elif key == pygame.K_r:
            self.run()
        elif key == pygame.K_n:
            self._next_episode()
        elif key == pygame.K_l:
            self.loop = not self.loop
            if self.loop and self.finished:
                self.episode = 0
                self.position = self.hold = 0.0
            loop = self.named.get("replay.loop")
            if loop is not None:
                loop.set_text(f"Loop: {'on' if self.loop else 'off'}  [L]")
        elif key == pygame.K_SPACE:
            self.paused = not self.paused
        elif key == pygame.K_HOME:  # the episode and the demonstration side by side again
            self.position = self.hold = 0.0
            self.demo_position = self.demo_hold = 0.0
        return None

    def exit(self) -> None:
        for job in self.jobs.values():
            if job.running:
                job.cancel()

    # --- time --------------------------------------------------------------------------------

    def update(self, dt: float) -> Transition | None:
        if self.paused:
            return None
        self._play_demo(dt)
        if self._waiting() or (self.finished and not self.loop):
            return None
        current = self.episodes[self.episode]
        rate = _steps_per_second(current["step_seconds"])
        last = len(current["frames"]) - 1
        if self.position >= last:
            self.hold += dt
            if self.hold >= END_PAUSE_S:
                self._next_episode()
            return None
        self.position = min(self.position + dt * rate, float(last))
        return None

    def _play_demo(self, dt: float) -> None:
        """The demonstration plays on a loop of its own, beside the policy."""
        if self.demo is None:
            return
        if self.demo_position >= self.demo.steps:
            self.demo_hold += dt
            if self.demo_hold >= END_PAUSE_S:
                self.demo_position = self.demo_hold = 0.0
            return
        rate = _steps_per_second(self.demo_entry.session.dt)
        self.demo_position = min(self.demo_position + dt * rate, float(self.demo.steps))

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

    def frame_update(self, elapsed: float) -> Transition | None:
        super().frame_update(elapsed)
        rollouts = self.jobs.get("rollouts")
        if rollouts is not None and len(rollouts.partials) > len(self.episodes):
            self.episodes.extend(rollouts.partials[len(self.episodes) :])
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
            elif name == "rollouts":
                self.episodes = list(job.result["episodes"])
        return None

    # --- drawing -----------------------------------------------------------------------------

    def draw_content(self, surface: pygame.Surface, alpha: float) -> None:
        run = self.current_run
        subtitle = (
            f"run {run.name}: policy trained on the "
            f"{run.record.get('configuration', {}).get('source', '?')} reward"
            if run is not None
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
        if run is not None:
            theme.draw_text(
                surface,
                self.tally_text(),
                (theme.PADDING, self.tally_y + TALLY_HEIGHT // 2),
                size=theme.FONT_HEADING,
                colour=theme.TEXT,
                bold=True,
                anchor="midleft",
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
            self.demo.draw(surface, camera, min(self.demo_position, float(self.demo.steps)))
            theme.draw_text(
                surface,
                fit_text(
                    f"{self.demo_entry.name}  (rank {self.demo_entry.rank})",
                    self.demo_rect.width,
                    theme.FONT_SMALL,
                ),
                (self.demo_rect.x, self.demo_rect.bottom + 8),
                size=theme.FONT_SMALL,
                colour=theme.TEXT_DIM,
            )
        else:
            theme.draw_placeholder(
                surface, "no demonstration of this task yet", self.demo_rect.center
            )

    def tally_text(self) -> str:
        """The counters while episodes play; the totals once they all have."""
        count, successes, violations = self.tally()
        if self.finished:
            return (
                f"Done: {count} episodes · success {successes} ({successes / count:.0%}) · "
                f"hard violations {violations}" + ("  (looping)" if self.loop else "")
            )
        return f"episodes {count}/{EPISODES} · success {successes} · hard violations {violations}"

    def _draw_policy(self, surface: pygame.Surface) -> None:
        rect = self.policy_rect
        if self.policy_path is None:
            theme.draw_placeholder(
                surface,
                "No trained policy for this task yet: train one on the Train screen (T).",
                rect.center,
            )
            return
        if not self.episodes:
            job = self.jobs.get("rollouts")
            text = (
                f"Running episode 1 of {EPISODES}: {job.message}…"
                if job is not None
                else "Running the policy…"
            )
            theme.draw_placeholder(surface, text, rect.center)
            return
        index = min(self.episode, len(self.episodes) - 1)
        current = self.episodes[index]
        frames = current["frames"]
        camera = Camera(tuple(current["bounds"]), rect, current["y_up"])
        position = self.position if index == self.episode else float(len(frames) - 1)
        whole = min(int(position), len(frames) - 1)
        following = frames[min(whole + 1, len(frames) - 1)]
        self.drawing.draw(surface, camera, frames[whole], following, position - whole)
        if position >= len(frames) - 1:
            if current["success"]:
                verdict, colour = "goal reached", theme.GOOD
            elif current["violation"]:
                verdict, colour = "hard violation", theme.BAD
            else:
                verdict, colour = "step cap", theme.WARN
            if self._waiting():
                verdict, colour = f"running episode {self.episode + 1}…", theme.TEXT_DIM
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
            f"episode {index + 1}/{EPISODES} · step {whole}/{len(frames) - 1}",
            (rect.x, rect.bottom + 8),
            size=theme.FONT_SMALL,
            colour=theme.TEXT_DIM,
        )


def _steps_per_second(step_seconds: float | None) -> float:
    """Real time for a world with a control period; a steady pace for a turn-based one."""
    return 1.0 / step_seconds if step_seconds else TURN_STEPS_PER_S
