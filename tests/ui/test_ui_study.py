"""Study mode driven headless with posted events: the operator screen, instructions, trials
after a countdown, a questionnaire, a rating batch; leaving locked; the operator's panel."""

from __future__ import annotations

import pygame
import pytest

from peg_studio.study.log import read_log
from peg_studio.study.participant import ParticipantRun
from peg_studio.study.protocol import load_study
from peg_studio.ui.app import App, StudioContext
from peg_studio.ui.study import OperatorPanel, StudyOperatorScene

STUDY = """\
id = "ui-study"
title = "A small study"
description = "One grid block, one rating block."
order = "fixed"
sound = true

[[blocks]]
name = "grid"
task = "grid-5x5"
input = "mouse"
practice = 1
trials = 1
instructions = \"\"\"
**Reach the goal.**

Click a neighbour cell.
\"\"\"

[blocks.questionnaire]
[[blocks.questionnaire.items]]
id = "easy"
text = "It was easy."

[[blocks]]
kind = "rating"
name = "rate"
task = "grid-5x5"
demonstrations = ["EXAMPLES/grid-5x5-*.pegs"]
batch_size = 2
[blocks.attention_check]
question = "Answer 2 here."
answer = 2
"""
MAX_FRAMES = 4000


@pytest.fixture
def study(tmp_path):
    from peg_studio.paths import EXAMPLES_DIR

    path = tmp_path / "ui-study.toml"
    path.write_text(STUDY.replace("EXAMPLES", str(EXAMPLES_DIR)))
    return load_study(path)


class Driver:
    def __init__(self, study, data):
        context = StudioContext(task_name="grid-5x5", sessions_dir=data)
        self.app = App(
            context, StudyOperatorScene(study, data, input_override="bot:good"), headless=True
        )

    @property
    def top(self):
        return self.app.stack.top

    def frames(self, count=1):
        for _ in range(count):
            self.app.frame(1 / 60)

    def until(self, name):
        for _ in range(MAX_FRAMES):
            if self.top is not None and self.top.name == name:
                return self.top
            self.frames()
        raise AssertionError(f"{name} never came; on {self.top and self.top.name}")

    def click(self, widget):
        position = self.top.widgets()[widget].center
        pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=position, button=1))
        self.frames()
        pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=position, button=1))
        self.frames(2)

    def type(self, text):
        for character in text:
            pygame.event.post(pygame.event.Event(pygame.TEXTINPUT, text=character))
        self.frames(2)

    def key(self, key, mod=0):
        pygame.event.post(
            pygame.event.Event(pygame.KEYDOWN, key=key, mod=mod, unicode="", scancode=0)
        )
        pygame.event.post(
            pygame.event.Event(pygame.KEYUP, key=key, mod=mod, unicode="", scancode=0)
        )
        self.frames(2)

    def operator(self):
        self.key(pygame.K_o, pygame.KMOD_CTRL | pygame.KMOD_SHIFT)
        assert isinstance(self.top, OperatorPanel)
        return self.top


def _start(driver, participant="P07", resume=False):
    driver.until("study.operator")
    driver.click("study.participant")
    driver.type(participant)
    driver.click("study.resume" if resume else "study.start")


def test_a_participant_walks_through_the_whole_study(study, tmp_path):
    data = tmp_path / "data"
    driver = Driver(study, data)
    try:
        _start(driver)
        driver.until("study.instructions")
        driver.key(pygame.K_ESCAPE)  # the participant cannot leave
        assert driver.top.name == "study.locked"
        driver.key(pygame.K_SPACE)
        pygame.event.post(pygame.event.Event(pygame.QUIT))
        driver.frames(2)
        assert driver.top.name == "study.locked" and len(driver.app.stack)
        driver.key(pygame.K_SPACE)
        driver.click("study.continue")
        trial = driver.until("study.trial")
        assert trial.step.practice and trial.step.progress == "Block 1 of 2 · Practice 1 of 1"
        driver.frames(60)
        assert trial.countdown > 0 and trial.recording.take is None  # nothing before GO
        driver.until("study.questionnaire")
        assert set(trial.tones) == {"start", "end", "violation"}  # the study asks for sound
        driver.click("study.q.easy.4")
        driver.click("study.submit")
        driver.until("study.instructions")
        driver.click("study.continue")
        for _batch in range(2):
            rating = driver.until("study.rating")
            for _demo in range(2):
                for spec in rating.specs:
                    driver.click(f"rating.{spec.name}.3")
                driver.click("rating.next")
            driver.click("rating.overall.2")
            for spec in reversed(rating.specs):
                driver.click(f"rating.priority.{spec.name}")
            driver.click("rating.attention.2")
            driver.click("rating.submit")
        driver.until("study.participant")
        driver.frames(5)
    finally:
        driver.app.close()
    records = read_log(data / "participants" / "P07" / "session-1" / "study-log.jsonl")
    kinds = [r["type"] for r in records]
    assert kinds.count("trial_ended") == 2 and kinds.count("batch_rated") == 2
    assert kinds[-1] == "finished"
    (answers,) = [r for r in records if r["type"] == "questionnaire"]
    assert answers["answers"] == {"easy": 4}
    batch = next(r for r in records if r["type"] == "batch_rated")
    assert batch["overall"] == 2 and batch["attention"]["passed"]
    assert batch["priority"] == [spec.name for spec in reversed(study.blocks[1].task.specs)]
    assert all(set(d["ratings"].values()) == {3} for d in batch["demos"])


def test_the_operator_notes_excludes_stops_and_the_participant_resumes(study, tmp_path):
    data = tmp_path / "data"
    driver = Driver(study, data)
    try:
        _start(driver)
        driver.until("study.instructions")
        driver.click("study.continue")
        driver.until("study.trial")
        trial = driver.until("study.trial")
        driver.until("study.trial")
        while trial is driver.top:
            driver.frames()
        panel = driver.operator()  # on the next trial: the practice one just ended
        driver.click("operator.text")
        driver.type("slipped twice")
        driver.click("operator.note")
        driver.click("operator.exclude")
        assert "Excluded" in panel.said
        driver.click("operator.stop")
        driver.frames(3)
        assert not len(driver.app.stack)  # the studio closed; the participant resumes later
    finally:
        driver.app.close()
    run_log = data / "participants" / "P07" / "session-1" / "study-log.jsonl"
    records = read_log(run_log)
    (excluded,) = [r for r in records if r["type"] == "exclude"]
    assert excluded["reason"] == "slipped twice"
    assert [r["text"] for r in records if r["type"] == "note"] == ["slipped twice"]
    driver = Driver(study, data)
    try:
        _start(driver)
        assert "already in study" in driver.top.error  # a used id is refused...
        driver.click("study.resume")  # ...unless the operator resumes them
        trial = driver.until("study.trial")
        assert trial.step.progress == "Block 1 of 2 · Trial 1 of 1"
    finally:
        driver.app.close()
    resumed = ParticipantRun.begin(study, data, "P07", resume=True)
    assert resumed.next_step().key == "1:grid/trial/1"
    resumed.close()
