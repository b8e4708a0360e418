"""A study run without people: synthetic demonstrators record the trials, synthetic raters
rate, seeded answers fill the questionnaires, so a protocol can be checked before anyone comes.

The trials are recorded by the same `peg_studio.recording.Recording` as the studio's study
screens and `peg-studio record`, into the same study log, so a pilot's data export and
checks like a real study's.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from peg_studio.errors import PegError
from peg_studio.learn.raters import SyntheticRater, rater
from peg_studio.learn.scoring import robustness_matrix
from peg_studio.recording import Recording
from peg_studio.session import read_session
from peg_studio.study.participant import ParticipantRun, Step

__all__ = ["open_trial", "run_pilot"]


def open_trial(run: ParticipantRun, step: Step, input_spec: str, **recording: object) -> Recording:
    """A `Recording` for one trial step: the block's task, a new env, the input, the trial's
    seed, the participant as the operator, into the participant's sessions folder."""
    from peg_studio.input import open_source

    task = step.block.task
    env = task.make_env()
    try:
        source = open_source(input_spec, task=task, env=env, seed=step.seed, pace=False)
    except BaseException:
        env.close()
        raise
    return Recording(
        task,
        env,
        source,
        run.sessions_dir,
        seed=step.seed,
        operator=run.participant,
        **recording,  # type: ignore[arg-type]
    )


def run_pilot(
    run: ParticipantRun,
    input_spec: str,
    *,
    rater_for: Callable[[int], SyntheticRater] | None = None,
    say: Callable[[str], None] = print,
) -> None:
    """Run every step left of `run` with the synthetic `input_spec` (bot:NAME) and raters.

    The participant's number seeds their rater and their questionnaire answers.
    """
    if not input_spec.startswith("bot:"):
        raise PegError(
            f"a headless pilot needs a synthetic demonstrator (bot:NAME), not {input_spec!r}"
        )
    make_rater = rater_for or (lambda number: rater(seed=number, noise=0.5, attention_fail=0.1))
    synthetic = make_rater(run.number)
    answers = np.random.default_rng(run.number)
    while (step := run.next_step()) is not None:
        if step.kind == "instructions":
            run.instructions_shown(step)
        elif step.kind == "trial":
            _pilot_trial(run, step, input_spec, say)
        elif step.kind == "questionnaire":
            run.answered(
                step,
                {
                    item.id: int(answers.integers(1, item.scale + 1))
                    for item in step.block.questionnaire
                },
            )
        else:
            _pilot_batch(run, step, synthetic)
        say(f"{run.participant}: {step.progress}: {step.kind} done")


def _pilot_trial(
    run: ParticipantRun, step: Step, input_spec: str, say: Callable[[str], None]
) -> None:
    recording = open_trial(run, step, input_spec)
    try:
        take = recording.start()
        run.trial_started(step, take.path)
        recording.drive()
    finally:
        recording.close()  # saves a take still recording (the input stuck, Ctrl+C)
    session = read_session(take.path)
    ended = recording.last_end.ended_by if recording.last_end is not None else "input"
    run.trial_ended(step, session, ended_by=ended)
    say(f"{run.participant}: {take.path.name}: {session.outcome}, {session.steps} steps")


def _pilot_batch(run: ParticipantRun, step: Step, synthetic: SyntheticRater) -> None:
    block = step.block
    batch = list(block.batches()[step.number - 1])
    shown = [batch[i] for i in synthetic.rng.permutation(len(batch))]
    sessions = [read_session(path) for path in shown]
    rho = robustness_matrix(sessions, block.task)
    names = block.task.spec_names
    ratings = [
        synthetic.rate(
            {
                name: float(rho[i, j] / spec.scale)
                for j, (name, spec) in enumerate(zip(names, block.task.specs, strict=True))
            }
        )
        for i in range(len(sessions))
    ]
    check = block.attention_check
    run.rated(
        step,
        list(zip(shown, ratings, strict=True)),
        overall=synthetic.overall(ratings),
        priority=synthetic.priority(ratings),
        attention=synthetic.attention(check.answer) if check is not None else None,
    )
