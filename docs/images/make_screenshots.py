"""Take the README's screenshots of every scene, in a real window (run under Xvfb).

Run: Xvfb :99 -screen 0 1280x800x24 & DISPLAY=:99 .venv/bin/python docs/images/make_screenshots.py

Each flow is a headless-style script (see peg_studio/ui/headless.py) played in
a real window; the sessions are the bundled examples plus takes recorded by
the flows themselves in a temporary folder. The script works inside that
folder and passes the studio the relative folder `sessions` (as
`peg-studio studio --sessions sessions` would), so the screenshots show
`sessions/<task>` instead of a random temporary path.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.ui.app import App, StudioContext
from peg_studio.ui.headless import ScriptPlayer, load_script
from peg_studio.ui.home import HomeScene

OUT = Path(__file__).resolve().parent
MAX_FRAMES = 20000


def play(
    task: str,
    sessions: Path,
    steps: list,
    *,
    input_spec: str = "keyboard",
    backend=None,
    first_scene=None,
) -> None:
    context = StudioContext(
        task_name=task, sessions_dir=sessions, input_spec=input_spec, operator="alice"
    )
    context.joystick_backend = backend
    app = App(context, first_scene or HomeScene(), headless=False)
    player = ScriptPlayer(load_script(steps))
    app.frame_before.append(player)
    try:
        for _ in range(MAX_FRAMES):
            if player.finished or not len(app.stack):
                break
            app.frame(1 / 60)
    finally:
        app.close()


def shot(name: str, after: int = 20) -> dict:
    return {"screenshot": str(OUT / f"{name}.png"), "after": after}


def main() -> int:
    if not os.environ.get("DISPLAY"):
        print("run under Xvfb: DISPLAY=:99 (see the module docstring)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        previous = Path.cwd()
        os.chdir(tmp)
        try:
            take_screenshots(Path("sessions"))
        finally:
            os.chdir(previous)
    for name in (
        "home",
        "record-grid",
        "record-car",
        "record-highway",
        "record-robot",
        "review",
        "graph",
        "train",
        "replay",
        "calibrate",
        "study-operator",
        "study-trial",
        "study-rating",
    ):
        print(OUT / f"{name}.png")
    return 0


def take_screenshots(sessions: Path) -> None:
    """Every flow, in order: the grid flows record the takes the later scenes show."""
    # Two takes by the synthetic demonstrator so the grid task has fresh sessions too.
    bot_take = [
        {"key": "r", "after": 5},
        {"wait": "jobs"},
        {"key": "escape", "after": 150},  # closes the take's summary
        {"key": "escape", "after": 5},
        {"wait": "jobs"},
    ]
    play("grid-8x8", sessions, bot_take * 2, input_spec="bot:good")
    grid = [
        {"wait": "jobs", "after": 5},
        {"mouse": [900, 300], "after": 2},
        shot("home", 10),
        {"key": "r"},
        {"cell": [0, 1], "after": 10},
        {"wait": "jobs"},
        {"cell": [1, 1], "after": 20},
        {"mouse": [0, 0], "after": 1},
        {"cell": [2, 1], "after": 20},
        {"after": 15, "key": "p"},
        {"after": 8, "key": "p"},
        shot("record-grid", 30),
        {"key": "return", "after": 2},
        {"wait": "jobs"},
        {"key": "escape", "after": 20},  # closes the take's summary
        {"key": "escape", "after": 5},
        {"wait": "jobs"},
        {"key": "g", "after": 5},
        {"wait": "jobs"},
        shot("graph", 20),
        {"key": "escape"},
        {"key": "t", "after": 5},
        {"wait": "jobs"},
        {"key": "s", "after": 10},
        {"wait": "jobs"},
        {"mouse": [1000, 760], "after": 2},  # away from the buttons, so no tooltip covers the map
        shot("train", 60),
        {"key": "p", "after": 5},
        {"wait": "jobs"},
        shot("replay", 90),
    ]
    play("grid-8x8", sessions, grid)
    car = [
        {"wait": "jobs", "after": 5},
        {"key": "r"},
        {"key": "f5", "after": 5},
        {"wait": "jobs"},
        {"hold": "up", "frames": 200, "after": 2},
        {"hold": "right", "frames": 40, "after": 60},
        {"hold": "left", "frames": 30, "after": 90},
        shot("record-car", 60),
        {"key": "return"},
        {"wait": "jobs"},
        shot("record-summary", 30),
        {"key": "escape", "after": 20},  # closes the take's summary
        {"key": "escape", "after": 5},
        {"wait": "jobs"},
        {"key": "v", "after": 5},
        {"wait": "jobs"},
        {"after": 20, "key": "space"},
        shot("review", 150),
    ]
    play("car-2d", sessions, car)
    highway = [
        {"wait": "jobs", "after": 5},
        {"key": "r", "after": 5},
        {"hold": "up", "frames": 12, "after": 2},
        {"wait": "jobs"},
        {"hold": "up", "frames": 90, "after": 2},
        {"hold": "right", "frames": 8, "after": 40},
        shot("record-highway", 30),
        {"key": "return"},
        {"wait": "jobs"},
    ]
    play("highway", sessions, highway)
    wheel = [
        {"key": "r", "after": 5},
        {"device": "added", "after": 5},
        {"after": 10, "key": "c"},
        {"key": "return", "after": 10},
        {"axis": 0, "value": -0.2, "after": 2},
        {"axis": 0, "value": -0.7, "after": 2},
        {"axis": 0, "value": -1.0, "after": 2},
        {"axis": 2, "value": 0.4, "after": 2},
        {"axis": 3, "value": 0.9, "after": 2},
        shot("calibrate", 20),
    ]
    play("car-2d", sessions, wheel, input_spec="wheel", backend=FakeBackend(FakeJoystick()))
    robot = [
        {"wait": "jobs", "after": 5},
        {"key": "r"},
        {"wait": "jobs"},
        shot("record-robot", 400),  # the planner's drive, its laser and the clearance band
    ]
    play("mobile-robot", sessions, robot, input_spec="bot:good")
    take_study_screenshots(sessions)


def take_study_screenshots(sessions: Path) -> None:
    """Study mode: the operator screen, a trial of the grid study (the synthetic demonstrator
    plays it) and a rating batch of the bundled survey."""
    from peg_studio.study.protocol import load_study
    from peg_studio.ui.study import StudyOperatorScene

    grid = load_study("grid")
    operator = StudyOperatorScene(grid, sessions / "studies" / grid.id, input_override="bot:good")
    steps = [
        {"click": "study.participant", "after": 10},
        {"text": "P01", "after": 2},
        shot("study-operator", 10),
        {"click": "study.start"},
        {"click": "study.continue", "after": 30},
        shot("study-trial", 120),  # the countdown before the first practice trial
    ]
    play("grid-5x5", sessions, steps, first_scene=operator)
    survey = load_study("survey")
    operator = StudyOperatorScene(survey, sessions / "studies" / survey.id)
    steps = [
        {"click": "study.participant", "after": 10},
        {"text": "R01", "after": 2},
        {"click": "study.start"},
        {"click": "study.continue", "after": 30},
        {"click": "rating.avoid_obstacles.4", "after": 60},
        {"click": "rating.stay_in_workspace.5", "after": 2},
        shot("study-rating", 90),
    ]
    play("car-2d-paper", sessions, steps, first_scene=operator)


if __name__ == "__main__":
    sys.exit(main())
