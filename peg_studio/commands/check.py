"""`peg-studio check`: validate session files and folders, one line per problem.

A folder that is an exported study dataset (`peg-studio study export`) is checked as one
too: its checksums, every file listed, every listed file present, the manifest's files.

Every file is parsed from its text (the cache is not trusted here). A damaged
file, or a cache that carries the text's digest but says something else (a read
would trust it), is a problem (exit 1); a truncated session (recovered after a crash) and a
session whose task is unknown or whose task file changed since the recording
are warnings, since they still read and score. `--recover` finishes truncated
sessions with a "recovered" footer (after the recorder died), so they get a cache.
The input's side is checked too: a raw log the header names must be there and
readable, and steps the input flagged stale (controls held neutral) are warned
about, since what happened then was not the driver's doing.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from peg_studio.errors import PegError
    from peg_studio.session import Session
    from peg_studio.tasks import Task

HELP = "validate session files and folders; one line per problem"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "paths", nargs="+", metavar="PATH", help="session files or folders (searched recursively)"
    )
    parser.add_argument("--quiet", action="store_true", help="print problems only, no warnings")
    parser.add_argument(
        "--recover",
        action="store_true",
        help="append a 'recovered' footer to sessions whose recorder died (truncated ones)",
    )


def run(args: argparse.Namespace) -> int:
    from peg_studio.errors import PegError, SessionFormatError
    from peg_studio.session import cache, iter_session_paths, read_session, recover_session
    from peg_studio.study.export import check_dataset, is_dataset

    checked = problems = warnings = broken_datasets = 0
    tasks: dict[Path, Task | PegError] = {}
    for folder in filter(is_dataset, args.paths):
        found = check_dataset(folder)
        broken_datasets += bool(found)
        for problem in found:
            print(f"error: {problem}")
        print(
            f"checked dataset {folder}: {'whole' if not found else f'{len(found)} problems'}",
            file=sys.stderr,
        )
    for path in iter_session_paths(args.paths):
        checked += 1
        try:
            session = read_session(path, use_cache=False)
        except SessionFormatError as error:
            problems += 1
            print(f"error: {error}")
            continue
        lie = cache.disagreement(session)
        if lie is not None:
            problems += 1
            print(
                f"error: {path}: its cache {cache.cache_path(path).name} disagrees with the text "
                f"({lie}); delete the cache, the text is read again"
            )
            continue
        notes = []
        if session.truncated and args.recover:
            try:
                session = recover_session(path)
                print(f"recovered: {path}: {session.steps} steps, footer appended")
            except PegError as error:
                problems += 1
                print(f"error: {error}")
                continue
        if session.truncated:
            notes.append(
                f"truncated: the recording stopped without its footer; {session.steps} steps "
                "recovered"
            )
        notes.extend(_value_notes(session))
        notes.extend(_task_notes(session, Path(path), tasks))
        notes.extend(_input_notes(session, Path(path)))
        warnings += len(notes)
        if not args.quiet:
            for note in notes:
                print(f"warning: {Path(path)}: {note}")
    print(
        f"checked {checked} session file{'s' * (checked != 1)}: {problems} unreadable or damaged, "
        f"{warnings} warning{'s' * (warnings != 1)}",
        file=sys.stderr,
    )
    return 1 if problems or broken_datasets else 0


def _value_notes(session: Session) -> list[str]:
    """Warnings about recorded values: NaN anywhere (a signal with NaN cannot be scored), and
    a wall clock that was set during the take (the recorder noted it in the footer)."""
    import numpy as np

    notes = []
    columns = {f"signal {name}": values for name, values in session.signals.items()}
    columns.update(
        (name, getattr(session, name))
        for name in ("observations", "actions", "rewards", "sim_time", "host_time")
    )
    for name, values in columns.items():
        if values.dtype.kind == "f" and values.size:
            flat = values.reshape(len(values), -1)
            bad = np.flatnonzero(np.isnan(flat).any(axis=1))
            if bad.size:
                refused = "; score refuses it" if name.startswith("signal") else ""
                notes.append(
                    f"{name} is NaN at {bad.size} sample{'s' * (bad.size != 1)} (first: sample "
                    f"{int(bad[0])}){refused}"
                )
    if session.clock_jump_s is not None:
        notes.append(
            f"the wall clock was moved by {session.clock_jump_s:+.0f} s during the take; its "
            "duration and end time come from a monotonic clock and are right"
        )
    return notes


def _task_notes(session: Session, path: Path, tasks: dict[Path, Task | PegError]) -> list[str]:
    """Warnings about the task `session` names: unknown, changed since the recording, or
    params in the header that are not the task's for the recorded map (scoring uses the
    task's). `tasks` keeps each task file loaded once per run."""
    from peg_studio.errors import PegError
    from peg_studio.tasks import load_task, session_task_file

    name = session.task_name
    try:
        task_file = session_task_file(name, path)
    except PegError as error:
        return [str(error)]
    if task_file not in tasks:
        try:
            tasks[task_file] = load_task(task_file)
        except PegError as error:
            tasks[task_file] = error
    task = tasks[task_file]
    if isinstance(task, PegError):
        return [str(task)]
    notes = []
    if task.file_hash != session.header["task"]["file_hash"]:
        notes.append(f"task {name!r} changed since this session was recorded")
    try:
        expected = task.params_for(session.header["map"])
    except PegError as error:
        return [*notes, f"task {name!r} cannot play the recorded map: {error}"]
    if dict(session.params) != expected:
        notes.append(
            f"the header's params {_listed(session.params)} are not task {name!r}'s for the "
            f"recorded map ({_listed(expected)}); scoring uses the task's"
        )
    return notes


def _input_notes(session: Session, path: Path) -> list[str]:
    """Warnings about the input: a missing or unreadable raw log, stale-neutral stretches."""
    notes = []
    name = session.header.get("raw_log")
    if name:
        problem = _raw_log_problem(path.with_name(name))
        if problem:
            notes.append(f"the raw input log {name} the header names {problem}")
    stretches = _stale_stretches(session.raw)
    if stretches:
        stale = sum(last - first + 1 for first, last in stretches)
        shown = ", ".join(f"{a}-{b}" if a != b else str(a) for a, b in stretches[:5])
        more = f" and {len(stretches) - 5} more" if len(stretches) > 5 else ""
        notes.append(
            f"stale input: {stale} of {session.steps} steps held neutral because the input's "
            f"values were stale (steps {shown}{more}); what happened then (coasting, a crash) "
            "was not the driver's doing"
        )
    return notes


def _raw_log_problem(log: Path) -> str:
    """Why the raw log cannot serve as provenance, or "" when it is there and reads."""
    import can

    if not log.is_file():
        return "is missing"
    try:
        reader = can.LogReader(str(log))
        try:
            next(iter(reader), None)
        finally:
            reader.stop()
    except Exception as error:  # python-can's readers raise several types on damage
        return f"does not read: {error}"
    return ""


def _stale_stretches(raws: Sequence[Mapping[str, Any]]) -> list[tuple[int, int]]:
    """Runs of steps (1-based, inclusive) whose raw values say the input was stale."""
    stretches: list[tuple[int, int]] = []
    for step, raw in enumerate(raws, start=1):
        if raw.get("stale") is not True:
            continue
        if stretches and stretches[-1][1] == step - 1:
            stretches[-1] = (stretches[-1][0], step)
        else:
            stretches.append((step, step))
    return stretches


def _listed(params: Mapping[str, float]) -> str:
    return ", ".join(f"{key}={value:g}" for key, value in params.items()) or "none"
