"""The sessions of one task, found in the user's folders and the bundled examples, with scores.

Pure data (no pygame): `load_catalog` runs in a background job and the scenes
show its `CatalogEntry` rows. A damaged file becomes an entry with its error,
never a failure of the whole listing.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.errors import PegError
from peg_studio.progress import ProgressCallback, report

if TYPE_CHECKING:
    from peg_studio.tasks import Task

_log = logging.getLogger(__name__)

CATALOG_WEIGHTS = "manual"
"""What weighs the specs in the studio's tables: the task's DAG, else uniform (as `score`)."""


@dataclass
class CatalogEntry:
    """One session file as the studio lists it."""

    path: Path
    example: bool
    session: Any = None
    """The `peg_studio.session.Session`, or None when the file could not be read."""
    error: str = ""
    robustness: dict[str, float] = field(default_factory=dict)
    score: float | None = None
    rank: int | None = None

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def incomplete(self) -> bool:
        """Stopped before its episode ended: shown and scored, but not ranked or learned from."""
        return self.session is not None and self.session.incomplete

    @property
    def outcome(self) -> str:
        """How the take ended, as the tables say it."""
        if self.session is None:
            return f"unreadable: {self.error}"
        return "incomplete (stopped)" if self.incomplete else self.session.outcome

    def row(self) -> dict[str, Any]:
        """The table row: file, operator, input, steps, outcome, robustness per spec, score."""
        session = self.session
        row: dict[str, Any] = {
            "entry": self,
            "name": ("example: " if self.example else "") + self.name,
            "operator": session.operator if session is not None else "",
            "input": session.input_device if session is not None else "",
            "steps": session.steps if session is not None else None,
            "outcome": self.outcome,
            "score": self.score,
            "rank": self.rank,
        }
        row.update({f"rho:{name}": value for name, value in self.robustness.items()})
        return row


@dataclass
class Catalog:
    """Every entry found for a task, scored ones first by rank."""

    task_name: str
    entries: list[CatalogEntry]
    folders: tuple[Path, ...]
    weighting: str
    """Which weights the scores of every entry come from (`ScoreTable.weighting`)."""
    table: Any = None
    """The scoring layer's `ScoreTable` of `usable`, in that order (None: nothing to score)."""

    @property
    def usable(self) -> list[CatalogEntry]:
        """Sessions that count as demonstrations: readable, with steps, not discarded, not
        incomplete (`Session.left_out_because`). They are ranked and learned from."""
        return self._with_steps(include_incomplete=False)

    @property
    def incomplete(self) -> list[CatalogEntry]:
        """Takes stopped before their episode ended: scored with the same weights, not ranked."""
        return [entry for entry in self._with_steps(include_incomplete=True) if entry.incomplete]

    @property
    def operators(self) -> list[str]:
        """Who recorded the user's own demonstrations (not the bundled examples), sorted."""
        own = self._with_steps(include_incomplete=True)
        return sorted({entry.session.operator for entry in own if not entry.example})

    def chosen(self, which: str, *, include_incomplete: bool = False) -> list[CatalogEntry]:
        """The demonstrations Train uses: `which` is "all", "own" (the user's folders),
        "examples" (the bundled ones) or "operator:NAME"; incomplete takes only if included."""
        entries = self._with_steps(include_incomplete=include_incomplete)
        if which == "all":
            return entries
        if which in ("own", "examples"):
            return [entry for entry in entries if entry.example == (which == "examples")]
        if which.startswith("operator:"):
            name = which.removeprefix("operator:")
            return [e for e in entries if not e.example and e.session.operator == name]
        raise ValueError(f"unknown choice of sessions {which!r}")

    def _with_steps(self, *, include_incomplete: bool) -> list[CatalogEntry]:
        return [
            entry
            for entry in self.entries
            if entry.session is not None
            and entry.session.steps > 0
            and entry.session.left_out_because(include_incomplete=include_incomplete) is None
        ]


def load_catalog(
    task: Task,
    folders: Sequence[Path],
    *,
    example_folders: Sequence[Path] = (),
    progress: ProgressCallback | None = None,
) -> Catalog:
    """Read every session of `task` in `folders` (and examples) and score the usable ones."""
    from peg_studio.learn.scoring import weighting_name
    from peg_studio.session import iter_session_paths, read_session

    sources = [(Path(folder), False) for folder in folders] + [
        (Path(folder), True) for folder in example_folders
    ]
    paths: list[tuple[Path, bool]] = []
    seen: set[Path] = set()
    for folder, example in sources:
        if not folder.is_dir():
            continue
        for path in iter_session_paths([folder]):
            resolved = path.resolve()
            if resolved not in seen:
                seen.add(resolved)
                paths.append((path, example))
    entries: list[CatalogEntry] = []
    for done, (path, example) in enumerate(paths):
        report(progress, done, len(paths) + 1, f"reading {path.name}")
        try:
            session = read_session(path)
        except PegError as error:
            _log.warning("skipping %s: %s", path, error)
            entries.append(CatalogEntry(path, example, error=str(error)))
            continue
        if session.task_name == task.name:
            entries.append(CatalogEntry(path, example, session=session))
    catalog = Catalog(
        task.name,
        entries,
        tuple(folder for folder, _ in sources),
        weighting=weighting_name(task, CATALOG_WEIGHTS),
    )
    report(progress, len(paths), len(paths) + 1, "scoring")
    score_catalog(catalog, task)
    report(progress, len(paths) + 1, len(paths) + 1, f"{len(catalog.usable)} sessions")
    return catalog


SHORT_WEIGHTING = {"manual DAG": "DAG", "learned graph": "learned", "given graph": "given"}
"""Weighting names short enough for a column header ("uniform" is short already)."""


def score_title(task: Task) -> str:
    """The tables' score column says which weights produced it: "Score (DAG)"."""
    from peg_studio.learn.scoring import weighting_name

    weighting = weighting_name(task, CATALOG_WEIGHTS)
    return f"Score ({SHORT_WEIGHTING.get(weighting, weighting)})"


CATALOG_JOB = "catalog"
"""The name of a job that reads a task's sessions: it only reads, so stopping it loses nothing."""


def start_loading(context: Any, task: Task) -> Any:
    """Read `task`'s sessions (the studio's folder for it, extra folders, the examples) in a job."""
    from peg_studio.paths import EXAMPLES_DIR

    folders = [Path(context.sessions_dir) / task.name, *context.extra_session_dirs]
    return context.jobs.start_thread(
        CATALOG_JOB,
        "reading the sessions",
        load_catalog,
        task,
        folders,
        example_folders=[EXAMPLES_DIR],
    )


def score_catalog(catalog: Catalog, task: Task) -> None:
    """Fill robustness, score and rank of every usable entry: the task's manual DAG weighs the
    specs (uniform weights without one), as in `peg-studio score`. Incomplete entries get
    their robustness and a score with the same weights, and no rank."""
    usable = catalog.usable
    if not usable:
        return
    from peg_studio.learn.scoring import graph_scores

    table = graph_scores([entry.session for entry in usable], task, CATALOG_WEIGHTS)
    catalog.table = table
    _fill(usable, table, ranked=True)
    incomplete = catalog.incomplete
    if incomplete:
        unranked = graph_scores([entry.session for entry in incomplete], task, table.graph)
        _fill(incomplete, unranked, ranked=False)


def _fill(entries: list[CatalogEntry], table: Any, *, ranked: bool) -> None:
    rho, scores, ranks = table.rho.tolist(), table.scores.tolist(), table.ranks.tolist()
    for index, entry in enumerate(entries):
        entry.robustness = dict(zip(table.spec_names, rho[index], strict=True))
        entry.score = scores[index]
        entry.rank = ranks[index] if ranked else None
