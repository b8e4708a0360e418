"""A study's dataset to hand in: sessions, ratings, questionnaires, logs, a manifest, a README,
checksums; `check_dataset` validates one; `dataset_sessions` reads one back for learning.

Layout of an export folder::

    README.md          what every file and column means
    manifest.csv       one row per trial (practice, excluded and interrupted ones too)
    ratings.csv        one row per rater x demonstration (rating blocks), `learn --ratings` input
    questionnaires.csv one row per participant x questionnaire item
    sessions/<participant>/session-<n>/*.pegs   the recorded trials
    demonstrations/*.pegs                        the demonstrations that were rated
    logs/<participant>-session-<n>.jsonl         each participant's study log, as written
    study/<study file>, tasks/<task>.toml        the protocol and its tasks, as run
    SHA256SUMS         every other file's sha256 (`sha256sum -c SHA256SUMS` checks it too)

Nothing is left out: practice trials, excluded and interrupted ones are rows of the
manifest with `practice`, `excluded` and `exclusion_reason` saying so; learning from an
export (`dataset_sessions`) leaves them out unless asked.
"""

from __future__ import annotations

import csv
import io
import shutil
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from peg_studio.errors import ConfigError, PegError
from peg_studio.session import SESSION_SUFFIX, read_session
from peg_studio.session.cache import CACHE_SUFFIX
from peg_studio.study.log import read_log
from peg_studio.study.participant import EMPTY_FILE, file_sha256, participant_logs
from peg_studio.study.protocol import Study

__all__ = [
    "CHECKSUMS",
    "MANIFEST",
    "MANIFEST_COLUMNS",
    "RATINGS_COLUMNS",
    "Dataset",
    "check_dataset",
    "dataset_sessions",
    "export_study",
    "is_dataset",
    "write_csv",
]

MANIFEST = "manifest.csv"
CHECKSUMS = "SHA256SUMS"
RATINGS = "ratings.csv"
QUESTIONNAIRES = "questionnaires.csv"
MANIFEST_COLUMNS = (
    "participant",
    "condition",
    "session",
    "block",
    "block_position",
    "trial",
    "practice",
    "excluded",
    "exclusion_reason",
    "notes",
    "task",
    "file",
    "sha256",
    "outcome",
    "score",
    "start_time",
    "input_device",
    "seed",
)
RATINGS_COLUMNS = (
    "rater",
    "condition",
    "block",
    "batch",
    "demo",
    "attention",
    "overall",
    "priority",
)
"""The ratings file's columns before the specs' (one column per spec, Likert 1..5)."""
QUESTIONNAIRE_COLUMNS = ("participant", "condition", "session", "block", "item", "answer", "scale")
NOTE_SEPARATOR = " | "


@dataclass(frozen=True)
class Dataset:
    """What `export_study` wrote."""

    path: Path
    participants: int
    trials: int
    files: int


def export_study(study: Study, data_dir: str | Path, out: str | Path) -> Dataset:
    """Write the dataset of `study` (its participants' data under `data_dir`) into `out`.

    `out` must be new or empty: an export is never mixed with other files.
    """
    data_dir, out = Path(data_dir), Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"{out} exists and is not an empty folder; export into a new folder")
    logs = [path for path in participant_logs(data_dir) if read_log(path)[0]["study"] == study.id]
    if not logs:
        raise ConfigError(
            f"no participant of study {study.id!r} in {data_dir}; run some first "
            "(peg-studio study run), or give the study's --data folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    rating_rows: list[dict[str, Any]] = []
    answers: list[dict[str, Any]] = []
    rated: dict[str, str] = {}
    for log_path in logs:
        records = read_log(log_path)
        header = records[0]
        if header["study_hash"] != study.file_hash:
            raise ConfigError(
                f"{log_path} was run with another version of {study.path.name}; export each "
                "version of the study separately, with the file it was run with"
            )
        who = f"{header['participant']}-session-{header['session']}"
        _copy(log_path, out / "logs" / f"{who}.jsonl")
        rows += _trial_rows(study, log_path.parent, records, out)
        rating_rows += _rating_rows(study, records, out, rated)
        answers += _answer_rows(study, records)
    _score(study, rows, out)
    write_csv(out / MANIFEST, MANIFEST_COLUMNS, rows)
    if rating_rows:
        specs = _rating_specs(study)
        write_csv(out / RATINGS, (*RATINGS_COLUMNS, *specs), rating_rows)
    if answers:
        write_csv(out / QUESTIONNAIRES, QUESTIONNAIRE_COLUMNS, answers)
    _copy(study.path, out / "study" / study.path.name)
    for task in study.tasks:
        _copy(task.path, out / "tasks" / f"{task.name}.toml")
    (out / "README.md").write_text(_readme(study, bool(rating_rows), bool(answers)), "utf-8")
    files = _write_checksums(out)
    participants = len({row["participant"] for row in rows} | {r["rater"] for r in rating_rows})
    return Dataset(out, participants, len(rows), files)


def _copy(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source, target)


def _trial_rows(
    study: Study, folder: Path, records: Sequence[Mapping[str, Any]], out: Path
) -> list[dict[str, Any]]:
    header = records[0]
    excluded: dict[str, list[str]] = {}
    notes: dict[str, list[str]] = {}
    for record in records:
        if record["type"] == "exclude":
            excluded.setdefault(record["file"], []).append(record["reason"])
        elif record["type"] == "note":
            notes.setdefault(record["file"], []).append(record["text"])
    positions = {name: index for index, name in enumerate(header["order"], start=1)}
    starts = {r["file"]: r for r in records if r["type"] == "trial_started"}
    rows = []
    for record in records:
        if record["type"] not in ("trial_ended", "trial_interrupted"):
            continue
        target = Path("sessions") / header["participant"] / f"session-{header['session']}"
        target = target / Path(record["file"]).name
        recorded = record["outcome"] != EMPTY_FILE  # a crash as the file was created: nothing in it
        if recorded:
            _copy(folder / record["file"], out / target)
        started = read_session(out / target, use_cache=False).header if recorded else {}
        reasons = list(excluded.get(record["file"], []))
        if record["type"] == "trial_interrupted":
            reasons.insert(0, record["reason"])
        block = study.block(record["block"])
        rows.append(
            {
                "participant": header["participant"],
                "condition": header["condition"],
                "session": header["session"],
                "block": block.name,
                "block_position": positions[block.name],
                "trial": record["trial"],
                "practice": _flag(record["practice"]),
                "excluded": _flag(bool(reasons)),
                "exclusion_reason": NOTE_SEPARATOR.join(reasons),
                "notes": NOTE_SEPARATOR.join(notes.get(record["file"], [])),
                "task": block.task.name,
                "file": target.as_posix() if recorded else "",
                "sha256": record["sha256"] if recorded else "",
                "outcome": record["outcome"],
                "score": "",
                "start_time": started.get("start_time", ""),
                "input_device": started.get("input_device", ""),
                "seed": starts.get(record["file"], {}).get("seed", started.get("seed", "")),
            }
        )
    return rows


def _flag(value: bool) -> str:
    return "true" if value else "false"


def _score(study: Study, rows: list[dict[str, Any]], out: Path) -> None:
    """The PeGLearn score of each counted trial (not practice, not excluded), per task, with
    the graph learned from that task's counted trials; the others keep an empty score."""
    from peg_studio.learn.scoring import graph_scores

    for task in study.tasks:
        counted = [
            row
            for row in rows
            if row["task"] == task.name
            and row["practice"] == "false"
            and row["excluded"] == "false"
        ]
        sessions = [read_session(out / row["file"], use_cache=False) for row in counted]
        usable = [(row, s) for row, s in zip(counted, sessions, strict=True) if s.steps > 0]
        if not usable:
            continue
        table = graph_scores([s for _, s in usable], task, "learned")
        for (row, _), score in zip(usable, table.scores, strict=True):
            row["score"] = f"{float(score):.6g}"


def _rating_specs(study: Study) -> tuple[str, ...]:
    specs: list[str] = []
    for block in study.blocks:
        if block.rating:
            specs += [name for name in block.task.spec_names if name not in specs]
    return tuple(specs)


def _rating_rows(
    study: Study, records: Sequence[Mapping[str, Any]], out: Path, rated: dict[str, str]
) -> list[dict[str, Any]]:
    """One row per demonstration of every rated batch; each rated file copied once into
    demonstrations/ (`rated`: sha256 -> its name there)."""
    header = records[0]
    rows = []
    for record in records:
        if record["type"] != "batch_rated":
            continue
        attention = record["attention"]
        passed = "" if attention is None else ("pass" if attention["passed"] else "fail")
        for demo in record["demos"]:
            name = rated.get(demo["sha256"])
            if name is None:
                name = demo["name"]
                if name in rated.values():
                    name = f"{demo['sha256'][:12]}-{name}"
                _copy(Path(demo["file"]), out / "demonstrations" / name)
                if file_sha256(out / "demonstrations" / name) != demo["sha256"]:
                    raise PegError(
                        f"{demo['file']} changed since {header['participant']} rated it; "
                        "restore the rated version before exporting"
                    )
                rated[demo["sha256"]] = name
            rows.append(
                {
                    "rater": header["participant"],
                    "condition": header["condition"],
                    "block": record["block"],
                    "batch": f"{record['block']}-{record['batch']}",
                    "demo": f"demonstrations/{name}",
                    "attention": passed,
                    "overall": record["overall"],
                    "priority": ">".join(record["priority"]),
                    **demo["ratings"],
                }
            )
    return rows


def _answer_rows(study: Study, records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    header = records[0]
    rows = []
    for record in records:
        if record["type"] != "questionnaire":
            continue
        scales = {item.id: item.scale for item in study.block(record["block"]).questionnaire}
        for item, answer in record["answers"].items():
            rows.append(
                {
                    "participant": header["participant"],
                    "condition": header["condition"],
                    "session": header["session"],
                    "block": record["block"],
                    "item": item,
                    "answer": answer,
                    "scale": scales[item],
                }
            )
    return rows


def write_csv(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([row.get(column, "") for column in columns])


def _files(folder: Path) -> Iterator[Path]:
    """Every file of the dataset but the checksums and score caches (rebuilt when read)."""
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.name != CHECKSUMS and path.suffix != CACHE_SUFFIX:
            yield path


def _write_checksums(folder: Path) -> int:
    lines = [
        f"{file_sha256(path)}  {path.relative_to(folder).as_posix()}\n" for path in _files(folder)
    ]
    (folder / CHECKSUMS).write_text("".join(lines), "utf-8")
    return len(lines) + 1


def is_dataset(path: str | Path) -> bool:
    """Is `path` an exported study dataset (a folder with a manifest and checksums)?"""
    path = Path(path)
    return (path / MANIFEST).is_file() and (path / CHECKSUMS).is_file()


def check_dataset(folder: str | Path) -> list[str]:
    """Every problem of an exported dataset, one line each (none: it is whole).

    Checks that every file is listed in SHA256SUMS, every listed file is there with its
    checksum, the manifest has its columns and every trial's file is listed with the
    manifest's sha256, and the README, study and task files are there.
    """
    folder = Path(folder)
    problems: list[str] = []
    listed: dict[str, str] = {}
    for number, line in enumerate(_text(folder / CHECKSUMS).splitlines(), start=1):
        digest, _, name = line.partition("  ")
        if len(digest) != 64 or not name:
            problems.append(f"{folder / CHECKSUMS}:{number}: not 'SHA256  PATH'; re-export")
            continue
        listed[name] = digest
    for name, digest in listed.items():
        path = folder / name
        if not path.is_file():
            problems.append(f"{path}: listed in {CHECKSUMS} but missing; restore it")
        elif file_sha256(path) != digest:
            problems.append(f"{path}: its sha256 is not the one listed; the file changed")
    for path in _files(folder):
        name = path.relative_to(folder).as_posix()
        if name not in listed:
            problems.append(f"{path}: not listed in {CHECKSUMS}; remove it or re-export")
    reader = csv.DictReader(io.StringIO(_text(folder / MANIFEST)))
    missing = [c for c in MANIFEST_COLUMNS if c not in (reader.fieldnames or ())]
    if missing:
        problems.append(f"{folder / MANIFEST}:1: missing columns {', '.join(missing)}")
        return problems
    for row in reader:
        where = f"{folder / MANIFEST}:{reader.line_num}"
        if row["outcome"] == EMPTY_FILE and not row["file"]:
            continue  # a trial whose file the crash left empty: its row says so
        if row["file"] not in listed:
            problems.append(f"{where}: {row['file']} is not in {CHECKSUMS}")
        elif listed[row["file"]] != row["sha256"]:
            problems.append(f"{where}: {row['file']}'s sha256 differs from {CHECKSUMS}'")
        if not row["file"].endswith(SESSION_SUFFIX):
            problems.append(f"{where}: {row['file']} is not a session file")
    for required in ("README.md", "study", "tasks"):
        if not (folder / required).exists():
            problems.append(f"{folder / required}: missing; re-export the study")
    return problems


def _text(path: Path) -> str:
    try:
        return path.read_text("utf-8")
    except OSError as error:
        raise PegError(f"{path}: cannot read ({error.strerror}); is this a study export?") from None


def dataset_sessions(
    paths: Iterable[str | Path], *, include_practice: bool = False, include_excluded: bool = False
) -> list[str]:
    """`paths` with every exported dataset among them replaced by its manifest's session files,
    practice and excluded trials left out unless included; other paths as given."""
    expanded: list[str] = []
    for given in paths:
        if not is_dataset(given):
            expanded.append(str(given))
            continue
        folder = Path(given)
        with open(folder / MANIFEST, newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                if row["practice"] == "true" and not include_practice:
                    continue
                if row["excluded"] == "true" and not include_excluded:
                    continue
                if not row["file"]:
                    continue  # nothing was recorded (the file was left empty by a crash)
                expanded.append(str(folder / row["file"]))
    return expanded


def _readme(study: Study, ratings: bool, answers: bool) -> str:
    lines = [
        f"# {study.title}",
        "",
        f"Dataset of the study `{study.id}` ({study.path.name}), exported by peg-studio.",
        study.description,
        "",
        "Check it with `peg-studio check .` (or `sha256sum -c SHA256SUMS`).",
        "",
        "## Files",
        "",
        "- `manifest.csv`: one row per trial, practice and excluded ones included.",
        "- `sessions/PARTICIPANT/session-N/*.pegs`: the recorded trials (PeG Studio session"
        " files: one JSON record a line, header first).",
        "- `logs/PARTICIPANT-session-N.jsonl`: each participant's study log, every event"
        " in order, as written during the study.",
        "- `study/`, `tasks/`: the study protocol and its task files as run.",
        "- `SHA256SUMS`: the sha256 of every other file.",
    ]
    if ratings:
        lines += [
            "- `ratings.csv`: one row per rater and rated demonstration;"
            " `peg-studio learn --ratings ratings.csv` learns from it.",
            "- `demonstrations/`: the rated demonstrations.",
        ]
    if answers:
        lines.append("- `questionnaires.csv`: one row per participant and questionnaire item.")
    lines += [
        "",
        "## manifest.csv",
        "",
        "| column | meaning |",
        "| --- | --- |",
        "| participant | the participant's pseudonym |",
        "| condition | the study condition they ran |",
        "| session | their session number (1, 2, ...) |",
        "| block | the block's name in the study file |",
        "| block_position | where the block came in their order (1-based, counterbalanced) |",
        "| trial | the trial's number among the block's practice or recorded trials |",
        "| practice | true for a practice trial (left out of learning unless asked) |",
        "| excluded | true when the trial does not count (left out unless asked) |",
        "| exclusion_reason | why: the operator's reason, or an interruption by a crash |",
        "| notes | the operator's notes on the trial |",
        "| task | the task file's name (tasks/TASK.toml) |",
        "| file | the session file, relative to this folder |",
        "| sha256 | the session file's sha256 |",
        "| outcome | how the take ended (goal_reached, hard_violation, time_limit, ...) |",
        "| score | the PeGLearn score, graph learned from the task's counted trials"
        " (empty for practice and excluded trials) |",
        "| start_time | when the trial started (UTC) |",
        "| input_device | the device it was recorded with |",
        "| seed | the env seed of the trial (the same for every participant) |",
    ]
    if ratings:
        lines += [
            "",
            "## ratings.csv",
            "",
            "| column | meaning |",
            "| --- | --- |",
            "| rater | the rater's pseudonym |",
            "| condition | the rater's study condition |",
            "| block | the rating block |",
            "| batch | the batch of demonstrations shown together (BLOCK-N) |",
            "| demo | the rated demonstration, relative to this folder |",
            "| attention | pass or fail: the batch's attention check (failed raters are left"
            " out of the analysis, kept here) |",
            "| overall | the batch's overall rating, 1 (poor) to 3 (good) |",
            "| priority | the specifications by the rater's priority, most important first |",
            "| one column per specification | how well the demonstration kept it, 1 to 5 |",
        ]
    if answers:
        lines += [
            "",
            "## questionnaires.csv",
            "",
            "participant, condition, session, block, item (the item's id in the study"
            " file), answer (1..scale), scale.",
        ]
    return "\n".join(lines) + "\n"
