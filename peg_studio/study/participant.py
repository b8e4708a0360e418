"""One participant's run through a study: the plan of steps, what is done, resuming after a crash.

The plan is the blocks in the participant's order, each as steps: its instructions,
its practice trials, its recorded trials and its questionnaire (a recording block), or
its batches (a rating block). A step is done once the study log says so; the next step
is the first one not done, so a run that died resumes where it was. Each trial's
session is recorded into the participant's `sessions/` folder:

- the session file is created first, then `trial_started` names it; `trial_ended` is
  written once the session is closed. A trial whose `trial_ended` is missing after a
  crash is looked at: a session that was closed counts (its end is logged then); one the
  crash cut off is finished with a "recovered" footer, kept, logged as
  `trial_interrupted` (so excluded, with the reason) and the trial is run again;
- a session file in the folder that no record names (the crash came between creating it
  and logging it) belongs to the trial that was starting: it is handled the same way.

So no trial is lost or counted twice, and no file is deleted. Notes and exclusions name a
trial's session file and are records of their own; nothing is ever rewritten.

Data layout: ``DATA/participants/<id>/session-<n>/study-log.jsonl`` and ``.../sessions/``.
"""

from __future__ import annotations

import getpass
import hashlib
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import ConfigError, PegError, SessionFormatError
from peg_studio.session import SESSION_SUFFIX, read_session, recover_session
from peg_studio.study.counterbalance import block_order
from peg_studio.study.log import StudyLog, read_log
from peg_studio.study.protocol import Block, Study

if TYPE_CHECKING:
    from peg_studio.session import Session

__all__ = [
    "LOG_NAME",
    "ParticipantRun",
    "Step",
    "check_participant_id",
    "file_sha256",
    "participant_logs",
    "trial_seed",
]

LOG_NAME = "study-log.jsonl"
EMPTY_FILE = "empty"
"""The outcome logged for a trial's session file left without its header by a crash."""
STEP_KINDS = ("instructions", "trial", "questionnaire", "batch")
_PARTICIPANT = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,31}")


@dataclass(frozen=True)
class Step:
    """One step of a participant's plan; `key` names it in the study log."""

    key: str
    kind: str
    """One of STEP_KINDS."""
    block: Block
    position: int
    """The block's place in this participant's order, 1-based."""
    blocks: int
    """How many blocks the participant runs."""
    number: int = 0
    """A trial's number among the block's practice or recorded trials, a batch's: 1-based."""
    of: int = 0
    """How many trials (practice or recorded) or batches the block has."""
    practice: bool = False
    seed: int = 0

    @property
    def progress(self) -> str:
        """What the participant view shows: "Block 2 of 4 · Trial 3 of 10"."""
        where = f"Block {self.position} of {self.blocks}"
        if self.kind == "trial":
            what = "Practice" if self.practice else "Trial"
            return f"{where} · {what} {self.number} of {self.of}"
        if self.kind == "batch":
            return f"{where} · Batch {self.number} of {self.of}"
        return where


def check_participant_id(text: str) -> str:
    """`text` as a participant id: a pseudonym like P01, never the computer's login name."""
    if not _PARTICIPANT.fullmatch(text):
        raise ConfigError(
            f"participant id {text[:40]!r} is not valid; use letters, digits, - and _ "
            "(at most 32, starting with a letter or digit), such as P01"
        )
    try:
        login = getpass.getuser()
    except (KeyError, OSError):  # no login name where the process runs: nothing to refuse
        login = ""
    if login and text.lower() == login.lower():
        raise ConfigError(
            f"participant id {text!r} is this computer's login name; give a pseudonym such as P01"
        )
    return text


def trial_seed(study: Study, block: Block, practice: bool, number: int) -> int:
    """The env seed of a trial: the same for every participant (they meet the same episodes),
    fixed by the study's seed, the block and the trial."""
    text = f"{study.seed}/{block.name}/{'practice' if practice else 'trial'}/{number}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "big")


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def participant_logs(data_dir: Path) -> Iterator[Path]:
    """Every participant session's study log under `data_dir`, sorted."""
    yield from sorted((data_dir / "participants").glob(f"*/session-*/{LOG_NAME}"))


def plan(study: Study, order: Sequence[Block]) -> tuple[Step, ...]:
    """Every step of a participant who runs `order`'s blocks."""
    steps: list[Step] = []
    total = len(order)
    for position, block in enumerate(order, start=1):
        base = f"{position}:{block.name}"
        steps.append(Step(f"{base}/instructions", "instructions", block, position, total))
        if block.rating:
            batches = len(block.batches())
            steps += [
                Step(f"{base}/batch/{n}", "batch", block, position, total, n, batches)
                for n in range(1, batches + 1)
            ]
            continue
        for practice, count in ((True, block.practice), (False, block.trials)):
            kind = "practice" if practice else "trial"
            steps += [
                Step(
                    f"{base}/{kind}/{n}",
                    "trial",
                    block,
                    position,
                    total,
                    n,
                    count,
                    practice,
                    trial_seed(study, block, practice, n),
                )
                for n in range(1, count + 1)
            ]
        if block.questionnaire:
            steps.append(Step(f"{base}/questionnaire", "questionnaire", block, position, total))
    return tuple(steps)


class ParticipantRun:
    """A participant's session of a study, open for recording; see the module doc.

    Use `begin` (a new participant, or `resume=True` for one who was here before).
    """

    def __init__(self, study: Study, folder: Path, log: StudyLog) -> None:
        self.study = study
        self.folder = folder
        self.log = log
        header = log.header
        self.participant: str = header["participant"]
        self.number: int = header["participant_number"]
        self.condition = study.condition(header["condition"])
        self.session: int = header["session"]
        names = header["order"]
        self.order = tuple(study.block(name) for name in names)
        self.steps = plan(study, self.order)
        self._done = {record["step"] for record in log.records if record.get("done")}

    @classmethod
    def begin(
        cls,
        study: Study,
        data_dir: str | Path,
        participant: str,
        *,
        condition: str | None = None,
        session: int = 1,
        resume: bool = False,
    ) -> ParticipantRun:
        """Open the participant's session of `study` under `data_dir`.

        A participant id already in the study (this session) is refused unless `resume`;
        `resume` of one who is not there is refused too.
        """
        check_participant_id(participant)
        if session < 1:
            raise ConfigError(f"session numbers start at 1, got {session}")
        data_dir = Path(data_dir)
        folder = data_dir / "participants" / participant / f"session-{session}"
        path = folder / LOG_NAME
        if path.exists():
            if not resume:
                started = read_log(path)[0].get("time", "?")
                raise ConfigError(
                    f"participant {participant} (session {session}) is already in study "
                    f"{study.id!r} (started {started}); resume them (--resume), or give "
                    "another id or session"
                )
            run = cls._reopen(study, folder, path, condition)
            run.reconcile()
            return run
        if resume:
            raise ConfigError(
                f"participant {participant} (session {session}) has not started study "
                f"{study.id!r} in {data_dir}; leave out --resume to start them"
            )
        chosen = study.condition(condition or study.conditions[0].name)
        number = _participant_number(data_dir, participant)
        order = block_order(study, number)
        log = StudyLog.create(
            path,
            {
                "study": study.id,
                "study_file": study.path.name,
                "study_hash": study.file_hash,
                "participant": participant,
                "participant_number": number,
                "condition": chosen.name,
                "session": session,
                "order_rule": study.order,
                "order": [block.name for block in order],
            },
        )
        return cls(study, folder, log)

    @classmethod
    def _reopen(
        cls, study: Study, folder: Path, path: Path, condition: str | None
    ) -> ParticipantRun:
        log = StudyLog.reopen(path)
        try:
            header = log.header
            if header.get("study") != study.id or header.get("study_hash") != study.file_hash:
                raise ConfigError(
                    f"{path} was recorded with another version of study {header.get('study')!r}"
                    f" ({header.get('study_file')}); resume with the study file it was run with"
                )
            if condition is not None and condition != header["condition"]:
                raise ConfigError(
                    f"participant {header['participant']} ran condition "
                    f"{header['condition']!r}, not {condition!r}; resume without --condition"
                )
            run = cls(study, folder, log)
            log.append("resumed")
            return run
        except BaseException:
            log.close()
            raise

    # --- where the participant is -------------------------------------------------------------

    @property
    def sessions_dir(self) -> Path:
        return self.folder / "sessions"

    @property
    def finished(self) -> bool:
        return self.next_step() is None

    def done(self, step: Step) -> bool:
        return step.key in self._done

    def next_step(self) -> Step | None:
        return next((step for step in self.steps if step.key not in self._done), None)

    def input_for(self, block: Block, override: str | None = None) -> str:
        """The device a recording block uses: `override`, else the condition's, else its own."""
        return override or self.condition.input or block.input

    def close(self) -> None:
        self.log.close()

    # --- events -------------------------------------------------------------------------------

    def _complete(self, step: Step, kind: str, **fields: Any) -> dict[str, Any]:
        if step.key in self._done:
            raise PegError(f"step {step.key} is done already; nothing is recorded twice")
        record = self.log.append(kind, step=step.key, block=step.block.name, done=True, **fields)
        self._done.add(step.key)
        if self.finished:
            self.log.append("finished")
        return record

    def instructions_shown(self, step: Step) -> None:
        self._complete(step, "instructions")

    def trial_started(self, step: Step, session_path: Path) -> None:
        """The trial's session file exists: name it in the log before anything is recorded."""
        self.log.append(
            "trial_started",
            step=step.key,
            block=step.block.name,
            practice=step.practice,
            trial=step.number,
            seed=step.seed,
            file=self._relative(session_path),
        )

    def trial_ended(self, step: Step, session: Session, ended_by: str = "") -> None:
        self._complete(
            step,
            "trial_ended",
            **self._session_fields(step, Path(session.path), session.outcome, session.steps),
            ended_by=ended_by,
        )

    def _session_fields(self, step: Step, path: Path, outcome: str, steps: int) -> dict[str, Any]:
        """What the log keeps of a trial's session: where, its digest, how it came out."""
        return {
            "practice": step.practice,
            "trial": step.number,
            "file": self._relative(path),
            "sha256": file_sha256(path),
            "outcome": outcome,
            "steps": steps,
        }

    def answered(self, step: Step, answers: Mapping[str, int]) -> None:
        """The block's questionnaire, answered (item id -> rating)."""
        items = {item.id: item for item in step.block.questionnaire}
        for name, value in answers.items():
            if name not in items or not 1 <= value <= items[name].scale:
                raise PegError(f"answer {name}={value} is not on the questionnaire's scale")
        missing = sorted(set(items) - set(answers))
        if missing:
            raise PegError(f"the questionnaire's item {missing[0]!r} has no answer yet")
        self._complete(step, "questionnaire", answers=dict(answers))

    def rated(
        self,
        step: Step,
        ratings: Sequence[tuple[Path, Mapping[str, int]]],
        *,
        overall: int,
        priority: Sequence[str],
        attention: int | None,
    ) -> None:
        """A batch rated: per demonstration (in the order shown) a 1-5 rating per spec; the
        batch's overall rating 1-3; the specs in priority order; the attention-check answer."""
        specs = step.block.task.spec_names
        for path, given in ratings:
            if set(given) != set(specs) or not all(1 <= v <= 5 for v in given.values()):
                raise PegError(f"{path.name}: rate every spec ({', '.join(specs)}) from 1 to 5")
        if not 1 <= overall <= 3:
            raise PegError(f"the batch's overall rating is 1 to 3, got {overall}")
        if sorted(priority) != sorted(specs):
            raise PegError(f"order every spec once by priority: {', '.join(specs)}")
        check = step.block.attention_check
        self._complete(
            step,
            "batch_rated",
            batch=step.number,
            demos=[
                {
                    "file": str(path),
                    "name": path.name,
                    "sha256": file_sha256(path),
                    "ratings": dict(r),
                }
                for path, r in ratings
            ],
            overall=overall,
            priority=list(priority),
            attention=None
            if check is None
            else {
                "answer": attention,
                "expected": check.answer,
                "passed": attention == check.answer,
            },
        )

    def note(self, file: str, text: str) -> None:
        """The operator's note on a trial (named by its session file)."""
        self._trial_file(file)
        self.log.append("note", file=file, text=text)

    def exclude(self, file: str, reason: str) -> None:
        """Exclude a trial from analysis; the file and its records stay."""
        if not reason.strip():
            raise PegError("say why the trial is excluded: the reason is kept with it")
        self._trial_file(file)
        self.log.append("exclude", file=file, reason=reason)

    def trial_files(self) -> list[str]:
        return [r["file"] for r in self.log.of_type("trial_ended", "trial_interrupted")]

    def _trial_file(self, file: str) -> None:
        if file not in self.trial_files():
            raise PegError(
                f"{file} is no trial of participant {self.participant}; trials: "
                f"{', '.join(self.trial_files()) or 'none yet'}"
            )

    def _relative(self, path: Path) -> str:
        return Path(path).resolve().relative_to(self.folder.resolve()).as_posix()

    # --- resuming -----------------------------------------------------------------------------

    def reconcile(self) -> None:
        """Settle what a crash left: trials started but not ended, session files not logged."""
        named = {r["file"] for r in self.log.records if "file" in r}
        pending = self.next_step()
        started = [r for r in self.log.of_type("trial_started") if r["step"] not in self._done]
        ended_files = {r["file"] for r in self.log.of_type("trial_interrupted", "trial_ended")}
        for record in started:
            if record["file"] not in ended_files:
                self.settle(self._step(record["step"]), self.folder / record["file"])
        if self.sessions_dir.is_dir() and pending is not None and pending.kind == "trial":
            for path in sorted(self.sessions_dir.glob(f"*{SESSION_SUFFIX}")):
                if self._relative(path) not in named:
                    self.trial_started(pending, path)
                    self.settle(pending, path)
        if self.finished and not self.log.of_type("finished"):  # the crash came just before
            self.log.append("finished")

    def _step(self, key: str) -> Step:
        return next(step for step in self.steps if step.key == key)

    def settle(self, step: Step, path: Path) -> None:
        """Log how a trial's session that has no end in the log came out: a whole episode
        counts (once); one cut off by a crash, discarded or stopped early is kept as
        interrupted, and the trial is run again. A file the crash left without even its
        header line (it came as the file was being created) is kept and logged likewise."""
        try:
            session = read_session(path, use_cache=False)
        except SessionFormatError:
            if b"\n" in path.read_bytes():
                raise  # damaged otherwise: `peg-studio check` says how
            reason = "the study stopped as the trial's file was created (it is empty)"
            self._interrupted(step, path, EMPTY_FILE, 0, reason)
            return
        if session.truncated:
            session = recover_session(path)
            reason = "the study stopped during this trial (crash or power loss)"
        elif session.outcome == "discarded":
            reason = "the take was discarded"
        elif session.incomplete:
            reason = "the take was stopped before its episode ended"
        elif step.key in self._done:
            reason = "a second take of a trial already recorded"
        else:
            self.trial_ended(step, session, ended_by="recovered after a crash")
            return
        self._interrupted(step, Path(session.path), session.outcome, session.steps, reason)

    def _interrupted(self, step: Step, path: Path, outcome: str, steps: int, reason: str) -> None:
        """A trial's session that does not count: kept, logged as interrupted with `reason`;
        the trial is run again."""
        self.log.append(
            "trial_interrupted",
            step=step.key,
            block=step.block.name,
            **self._session_fields(step, path, outcome, steps),
            reason=f"{reason}; it was run again",
        )


def _participant_number(data_dir: Path, participant: str) -> int:
    """The participant's number: theirs from an earlier session, else one more than the
    participants registered so far."""
    numbers: dict[str, int] = {}
    for path in participant_logs(data_dir):
        header = read_log(path)[0]
        numbers.setdefault(header["participant"], int(header["participant_number"]))
    if participant in numbers:
        return numbers[participant]
    return max(numbers.values(), default=0) + 1
