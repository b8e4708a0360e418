"""Scoring demonstrations against a task's STL specs, in memory or streamed from session files.

Per session and spec: the robustness ``rho`` at t = 0, ``z = tanh(rho / scale)``,
``satisfied = rho >= 0``; per session the weighted score ``z @ w`` and its rank
(1 = best, ties share a rank) among the sessions of the same task. The weights
``w`` are those of a performance graph: one given, PeGLearn's graph learned
from the sessions' z ("learned"), or the task's manual DAG ("manual"; without
one, every spec weighs the same). `graph_scores` is the one place where this
happens: the CLI's `score` and `learn`, the studio's scenes and the trainers
all call it.

Batch re-scoring (`score_paths`) streams: sessions are read a chunk at a time
(from their columnar cache when valid), scored with the batched STL engine, and
only the per-session robustness is kept; ``workers > 1`` spreads the chunks over
a process pool. A file that cannot be read or scored becomes an error entry and
the rest is scored. Discarded sessions (the person threw the take away) and
incomplete ones (stopped before the episode ended: a parked car scores well on
what it never attempted) are skipped unless asked for.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from peg_studio import stl
from peg_studio.errors import ConfigError, PegError, SpecError
from peg_studio.learn.graph import learn_graph, manual_graph, ranking, z_matrix
from peg_studio.progress import ProgressCallback, report
from peg_studio.scaleout import POOL_ATTEMPTS, ScaleOut, run_units
from peg_studio.session import Session, iter_session_paths, read_session
from peg_studio.session.model import thaw
from peg_studio.tasks import Spec, Task, load_task, session_task_file

__all__ = [
    "BatchScores",
    "ScoreError",
    "ScoreTable",
    "ScoredSession",
    "Skipped",
    "graph_scores",
    "robustness_matrix",
    "score_paths",
    "weighting_name",
]

MAX_CHUNK = 256
"""Sessions per unit of work at most: enough to amortize the batched STL passes (each costs
about as much as scoring a short session), small enough to stream."""
MAX_CHUNK_BYTES = 8 << 20
"""Session text per unit of work at most: long sessions come a few at a time, so that a chunk
read from its text stays small in memory and a cancel is seen soon."""


@dataclass(frozen=True, eq=False)
class ScoreTable:
    """The scores of m demonstrations against one task's n specs (rows follow the input order).

    Attributes:
        task: the task's name.
        spec_names: the column order, the task's specs.
        rho: shape (m, n), robustness at t = 0.
        z: shape (m, n), ``tanh(rho / scale)`` in [-1, 1].
        satisfied: shape (m, n), ``rho >= 0``.
        graph: the performance graph that weighs the specs (its ``dropped_edges``
            attribute lists the edges PeGLearn removed, if any).
        weights: shape (n,), the spec weights of `graph` (sum to 1).
        scores: shape (m,), ``z @ weights``.
        ranks: shape (m,), 1 = best; equal scores share a rank.
        weighting: which weights produced the scores, as people are told: "learned graph",
            "manual DAG", "uniform" (a "manual" request for a task without a DAG) or
            "given graph".
    """

    task: str
    spec_names: tuple[str, ...]
    rho: NDArray[np.float64]
    z: NDArray[np.float64]
    satisfied: NDArray[np.bool_]
    graph: nx.DiGraph
    weights: NDArray[np.float64]
    scores: NDArray[np.float64]
    ranks: NDArray[np.int64]
    weighting: str

    @property
    def dropped_edges(self) -> tuple[tuple[str, str, float], ...]:
        """The edges PeGLearn removed from `graph` (to break cycles, or to put hard specs
        above soft ones) with their weights; empty for a manual DAG."""
        return tuple((u, v, w) for u, v, w in self.graph.graph.get("dropped_edges", ()))


def graph_scores(
    sessions: Sequence[Session] | NDArray[np.float64],
    task: Task,
    graph: nx.DiGraph | str = "learned",
    *,
    aggregate: str = "sum",
    hard_above_soft: bool = False,
) -> ScoreTable:
    """Score demonstrations against `task` and weigh the specs with a performance graph.

    Args:
        sessions: the demonstrations, or their robustness matrix (rows demonstrations,
            columns the task's specs) when it is already known: a batch streamed
            from files, a sweep that scores once for several methods.
        task: whose specs score the sessions.
        graph: a performance graph used as is, "learned" (PeGLearn's graph from
            these demonstrations) or "manual" (the task's DAG; without one, every
            spec weighs the same).
        aggregate, hard_above_soft: how PeGLearn learns the graph (see `learn_graph`).

    Raises:
        ConfigError: another string, a graph without a node for some spec of the task,
            or a robustness matrix of another shape.
        SpecError: a session that cannot be scored (named).
    """
    names = task.spec_names
    if isinstance(sessions, np.ndarray):
        rho = np.asarray(sessions, dtype=np.float64)
        if rho.ndim != 2 or rho.shape[1] != len(names):
            raise ConfigError(
                f"a robustness matrix for task {task.name} has one column per spec "
                f"({len(names)}), got shape {rho.shape}"
            )
    else:
        rho = robustness_matrix(sessions, task)
    z = z_matrix(rho, [spec.scale for spec in task.specs])
    hard = [spec.hard for spec in task.specs]
    weighting = weighting_name(task, graph)
    if isinstance(graph, str):
        if graph == "learned":
            graph = learn_graph(
                z, names, hard=hard, aggregate=aggregate, hard_above_soft=hard_above_soft
            ).graph
        elif graph == "manual":
            graph = manual_graph(names, task.manual_dag, hard)
        else:
            raise ConfigError(f"graph must be a DiGraph, 'learned' or 'manual', got {graph!r}")
    missing = sorted(set(names) - set(graph.nodes))
    if missing:
        raise ConfigError(
            f"the performance graph has no node for specs {missing} of task {task.name!r}; "
            "was it learned for another task?"
        )
    weights, scores, ranks = ranking(z, graph, names)
    return ScoreTable(
        task=task.name,
        spec_names=names,
        rho=rho,
        z=z,
        satisfied=rho >= 0,
        graph=graph,
        weights=weights,
        scores=scores,
        ranks=ranks,
        weighting=weighting,
    )


def weighting_name(task: Task, graph: nx.DiGraph | str) -> str:
    """How a score weighed with `graph` is labelled: "learned graph", "manual DAG", "uniform"
    (the manual weights of a task without a DAG) or "given graph".

    >>> from peg_studio.tasks import load_task
    >>> weighting_name(load_task("grid-5x5"), "learned")
    'learned graph'
    """
    if not isinstance(graph, str):
        return "given graph"
    if graph == "manual":
        return "manual DAG" if task.manual_dag else "uniform"
    return "learned graph" if graph == "learned" else graph


def robustness_matrix(sessions: Sequence[Session], task: Task) -> NDArray[np.float64]:
    """``rho[i, j]``: session i's robustness at t = 0 for the task's spec j, all specs in one
    batched pass over the sessions (each is checked and stacked once).

    Each session's params (``T_goal``, ...) come from the task and the session's recorded
    map (`Task.params_for`), not from its header; its own step length is used.
    Raises SpecError naming the first session that cannot be scored.
    """
    rho = np.empty((len(sessions), len(task.specs)))
    all_params = task_params(sessions, task)
    formulas = [spec.parsed for spec in task.specs]
    # Only the signals the specs read: the engine checks every signal it is given.
    used = frozenset().union(*(stl.signal_names(formula) for formula in formulas))
    for group in _groups_by_dt(sessions):
        members = [sessions[i] for i in group]
        params = [all_params[i] for i in group]
        traces = [
            {name: values for name, values in session.signals.items() if name in used}
            for session in members
        ]
        try:
            rho[group, :] = stl.robustness_at_start_matrix(
                formulas, traces, params=params, dt=members[0].dt
            )
        except SpecError:
            # A session it cannot score is scored alone, with all its signals, so that the
            # error names what the session does have.
            for i, session in zip(group, members, strict=True):
                for j, spec in enumerate(task.specs):
                    rho[i, j] = _session_rho(session, spec, all_params[i])
    return rho


def task_params(sessions: Sequence[Session], task: Task) -> list[dict[str, float]]:
    """Each session's params by `Task.params_for`, computed once per distinct map.

    Raises SpecError naming a session whose recorded map the task cannot play.
    """
    by_map: dict[Any, dict[str, float]] = {}
    params = []
    for session in sessions:
        recorded_map = session.recorded_map
        # A grid's map is a tuple of rows, its own key (thawing it per session cost a tenth
        # of warm scoring); anything else (a car's layout) is keyed by its JSON. The keys
        # are such tuples and strings only, so a tuple found among them is such a map.
        key = recorded_map
        try:
            found = key in by_map
        except TypeError:  # unhashable: holds a mapping
            found = False
        if not found:
            plain = isinstance(key, tuple) and all(type(row) is str for row in key)
            if not plain:
                key = json.dumps(thaw(recorded_map))
        if key not in by_map:
            try:
                by_map[key] = task.params_for(thaw(recorded_map))
            except (ConfigError, TypeError) as error:
                raise SpecError(f"{session.path}: the recorded map: {error}") from None
        params.append(by_map[key])
    return params


def _groups_by_dt(sessions: Sequence[Session]) -> list[list[int]]:
    groups: dict[float | None, list[int]] = {}
    for index, session in enumerate(sessions):
        groups.setdefault(session.dt, []).append(index)
    return list(groups.values())


def _session_rho(session: Session, spec: Spec, params: Mapping[str, float]) -> float:
    try:
        signal = stl.robustness(spec.parsed, session.signals, params=params, dt=session.dt)
    except SpecError as error:
        raise SpecError(f"{session.path}: spec {spec.name}: {error}") from None
    return float(signal[0])


# --- batch re-scoring of files ------------------------------------------------------------------


@dataclass(frozen=True)
class ScoredSession:
    """One session's line of a batch result; `specs` maps a spec name to (rho, z, satisfied)."""

    path: str
    task: str
    steps: int
    truncated: bool
    specs: dict[str, tuple[float, float, bool]]
    score: float
    rank: int
    weighting: str
    """Which weights produced `score` (`ScoreTable.weighting`)."""
    explanations: Mapping[str, stl.Explanation] | None = None
    """Per spec, what decides its robustness (`stl.explain`), when the batch was asked to
    explain: worked out where the session was read for scoring, not read again."""

    def as_json(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "task": self.task,
            "steps": self.steps,
            "truncated": self.truncated,
            "specs": {
                name: {"rho": _json_float(rho), "z": z, "satisfied": ok}
                for name, (rho, z, ok) in self.specs.items()
            },
            "score": self.score,
            "weighting": self.weighting,
            "rank": self.rank,
        }


@dataclass(frozen=True)
class ScoreError:
    """A file that could not be read or scored, with the one-line reason."""

    path: str
    error: str


@dataclass(frozen=True)
class Skipped:
    """A readable session left out of a batch, and why ("discarded", "incomplete: ...")."""

    path: str
    reason: str


@dataclass(frozen=True)
class _Include:
    """Which sessions a batch scores that it would leave out by default."""

    discarded: bool
    incomplete: bool
    explain: bool = False
    """Also explain each spec's robustness (`ScoredSession.explanations`)."""


@dataclass(frozen=True)
class BatchScores:
    """The result of `score_paths`: scored sessions in input order, errors, skipped files."""

    sessions: tuple[ScoredSession, ...]
    errors: tuple[ScoreError, ...]
    skipped: tuple[Skipped, ...]
    """Sessions left out: discarded or incomplete (see `score_paths`)."""
    tables: dict[str, ScoreTable]
    """Per task name, the `ScoreTable` of its sessions (in the order of `sessions`): the
    graph and weights used, every rho, z, score and rank."""

    def as_json(self) -> dict[str, Any]:
        """The `score --format json` shape: ``{"sessions": [...], "errors": [...]}``."""
        return {
            "sessions": [session.as_json() for session in self.sessions],
            "errors": [{"path": error.path, "error": error.error} for error in self.errors],
        }


def _json_float(value: float) -> float | str:
    """Robustness can be +-inf (an empty window); JSON has no infinity, so it is spelt out."""
    return value if math.isfinite(value) else ("Infinity" if value > 0 else "-Infinity")


@dataclass(frozen=True)
class _Result:
    """What a worker sends back for one session: small, whatever the session's length."""

    path: str
    task: str
    task_key: str
    """The task file's path: sessions naming one task in different ways are ranked together."""
    steps: int
    truncated: bool
    rho: tuple[float, ...]
    explanations: dict[str, stl.Explanation] | None


class _BatchTasks:
    """The tasks of one batch, each read and validated once.

    Loading a task checks its env config (a grid task builds its env, ~10 ms),
    so loading it per session would cost more than reading and scoring the
    session. A task is found again by the name or path it was asked for and by
    its file's path. Kept for one batch only: a task file edited between two
    batches (the studio stays open) is read again.
    """

    def __init__(self) -> None:
        self._tasks: dict[str, Task] = {}
        self._named: dict[tuple[str, str], Task] = {}

    def __call__(self, name_or_path: str) -> Task:
        task = self._tasks.get(name_or_path)
        if task is None:
            task = load_task(name_or_path)
            task = self._tasks.setdefault(task.path.as_posix(), task)
            self._tasks[name_or_path] = task
        return task

    def of(self, session: Session, task_ref: str | None) -> Task:
        """The task given to the batch, else the one `session` names (`session_task_file`,
        looked up once per name and folder: a file system look-up per session cost more)."""
        if task_ref is not None:
            return self(task_ref)
        where = (session.task_name, os.path.dirname(session.path))
        task = self._named.get(where)
        if task is None:
            task = self(session_task_file(session.task_name, session.path).as_posix())
            self._named[where] = task
        return task

    def __reduce__(self) -> tuple[type[_BatchTasks], tuple[()]]:
        """A spawned worker starts with none (tasks hold mapping proxies, which do not pickle);
        a forked one inherits those already loaded."""
        return (_BatchTasks, ())


def _check_same_world(session: Session, task: Task) -> None:
    """A session can be scored against another task only if it was recorded in the same env."""
    recorded_env = session.env_id
    if recorded_env is not None and recorded_env != task.env_id:
        raise SpecError(
            f"{session.path}: recorded in {recorded_env} (task {session.task_name}), which task "
            f"{task.name} ({task.env_id}) cannot score; drop --task or give a task of that env"
        )


_worker_tasks = _BatchTasks()
"""A pool worker's tasks; the pool lives for one batch (see `_start_worker`)."""


def _start_worker(tasks: _BatchTasks) -> None:
    global _worker_tasks
    _worker_tasks = tasks


def _score_chunk_in_worker(
    paths: Sequence[str], task_ref: str | None, include: _Include
) -> list[_Result | ScoreError | Skipped]:
    return _score_chunk(paths, task_ref, include, _worker_tasks)


def _score_chunk(
    paths: Sequence[str], task_ref: str | None, include: _Include, tasks: _BatchTasks
) -> list[_Result | ScoreError | Skipped]:
    """Read and score one chunk of files; a str in the result is a skipped (discarded) path."""
    results: dict[int, _Result | ScoreError | Skipped] = {}
    by_task: dict[str, list[tuple[int, Session]]] = {}
    for index, path in enumerate(paths):
        try:
            session = read_session(path)
            reason = session.left_out_because(
                include_discarded=include.discarded, include_incomplete=include.incomplete
            )
            if reason is not None:
                results[index] = Skipped(path, reason)
                continue
            task = tasks.of(session, task_ref)
            _check_same_world(session, task)
        except PegError as error:
            results[index] = ScoreError(path, str(error))
            continue
        by_task.setdefault(task.path.as_posix(), []).append((index, session))
    for task_key, members in by_task.items():
        task = tasks(task_key)
        try:
            rho = robustness_matrix([session for _, session in members], task)
            rows = list(rho)
        except PegError:
            rows = []
            for _, session in members:
                try:
                    rows.append(robustness_matrix([session], task)[0])
                except PegError as error:
                    rows.append(error)
        for (index, session), row in zip(members, rows, strict=True):
            if isinstance(row, PegError):
                results[index] = ScoreError(str(session.path), str(row))
            else:
                results[index] = _Result(
                    str(session.path),
                    task.name,
                    task_key,
                    session.steps,
                    session.truncated,
                    tuple(row.tolist()),
                    _explained(session, task) if include.explain else None,
                )
    return [results[index] for index in range(len(paths))]


def _explained(session: Session, task: Task) -> dict[str, stl.Explanation]:
    """Per spec, what decides the robustness just scored (the same params and dt)."""
    (params,) = task_params([session], task)
    return {
        spec.name: stl.explain(spec.parsed, session.signals, params=params, dt=session.dt)
        for spec in task.specs
    }


def score_paths(
    paths: Iterable[str | os.PathLike[str]],
    *,
    task: Task | str | None = None,
    graph: nx.DiGraph | str = "manual",
    aggregate: str = "sum",
    hard_above_soft: bool = False,
    workers: int | ScaleOut = 1,
    include_discarded: bool = False,
    include_incomplete: bool = False,
    explain: bool = False,
    progress: ProgressCallback | None = None,
) -> BatchScores:
    """Re-score session files and folders (recursively); see the module doc.

    Args:
        paths: files and folders; folders contribute their ``*.pegs`` files.
        task: score every session against this task (object, name or path);
            by default each session against the task named in its header.
        graph: what weighs each task's specs (see `graph_scores`): a performance
            graph, "learned" (PeGLearn's, one per task from its sessions) or
            "manual" (each task's DAG, else uniform weights).
        aggregate, hard_above_soft: how PeGLearn learns a graph (see `learn_graph`).
        workers: processes to use (1 scores in this process), or a `ScaleOut` (a Dask
            cluster); the chunks of files are its units, the results the same everywhere.
        include_discarded: score discarded sessions too.
        include_incomplete: score incomplete ones too (stopped before their episode ended).
        explain: also explain every spec's robustness (`ScoredSession.explanations`), from
            the session as it was read for scoring.
        progress: ``progress(done, total, message)``; returning False cancels.

    Raises:
        ConfigError: `graph` does not match a task's specs, or `workers` < 1.
        Cancelled: `progress` asked to stop.
    """
    scaleout = workers if isinstance(workers, ScaleOut) else ScaleOut(workers=workers)
    tasks = _BatchTasks()
    task_ref = None
    if task is not None:
        task_ref = task.path.as_posix() if isinstance(task, Task) else str(task)
        tasks(task_ref)
    files = [str(path) for path in iter_session_paths(paths)]
    chunks = _chunks(files, scaleout.parallelism)
    include = _Include(include_discarded, include_incomplete, explain)
    report(progress, 0, len(files), "scoring")
    if scaleout.parallel and len(chunks) > 1:
        _load_first_task(files, task_ref, tasks)
    chunked = run_units(
        _score_chunk_in_worker,
        [(chunk, task_ref, include) for chunk in chunks],
        scaleout,
        progress=progress,
        describe=lambda unit: unit[0][-1],
        done_of=lambda unit: len(unit[0]),
        total=len(files),
        initializer=_start_worker,
        initargs=(tasks,),
        lost=_lost_chunk,
    )
    results = [result for chunk_results in chunked for result in chunk_results]
    return _rank(results, tasks, graph, aggregate=aggregate, hard_above_soft=hard_above_soft)


LOST_WORKER = (
    "the process scoring this file died (killed, or out of memory) in each of "
    f"{POOL_ATTEMPTS} tries; score it alone (--workers 1) to see why"
)


def _lost_chunk(unit: tuple[Any, ...]) -> list[_Result | ScoreError | Skipped]:
    """A chunk whose worker died in every try: each of its files is an error, the rest of
    the batch stands."""
    return [ScoreError(path, LOST_WORKER) for path in unit[0]]


def _chunks(files: Sequence[str], workers: int) -> list[list[str]]:
    """Consecutive files, at most `MAX_CHUNK` of them and `MAX_CHUNK_BYTES` of text (a larger
    file alone), and four chunks per worker or more, so progress moves and workers share."""
    most = max(1, min(MAX_CHUNK, math.ceil(len(files) / (4 * workers))))
    chunks: list[list[str]] = []
    chunk: list[str] = []
    size = 0
    for file in files:
        try:
            length = os.stat(file).st_size
        except OSError:  # reported when the chunk reads it
            length = 0
        if chunk and (len(chunk) == most or size + length > MAX_CHUNK_BYTES):
            chunks.append(chunk)
            chunk, size = [], 0
        chunk.append(file)
        size += length
    if chunk:
        chunks.append(chunk)
    return chunks


def _load_first_task(files: Sequence[str], task_ref: str | None, tasks: _BatchTasks) -> None:
    """Load the (first) task before forking: forked workers inherit it and its env module.

    A file that fails here fails again, reported, when its chunk is scored.
    """
    with contextlib.suppress(PegError):
        tasks.of(read_session(files[0]), task_ref)


def _rank(
    results: list[_Result | ScoreError | Skipped],
    tasks: _BatchTasks,
    graph: nx.DiGraph | str,
    **learning: Any,
) -> BatchScores:
    """Weigh, score and rank the workers' robustness rows per task (`graph_scores`), in
    input order."""
    scored = [r for r in results if isinstance(r, _Result)]
    rows_of: dict[str, list[int]] = {}
    for index, result in enumerate(scored):
        rows_of.setdefault(result.task_key, []).append(index)
    lines: list[ScoredSession | None] = [None] * len(scored)
    tables: dict[str, ScoreTable] = {}
    for task_key, rows in rows_of.items():
        task = tasks(task_key)
        rho = np.array([scored[i].rho for i in rows], dtype=np.float64)
        try:
            table = graph_scores(rho, task, graph, **learning)
        except ConfigError as error:
            if isinstance(graph, str):
                raise
            raise ConfigError(
                f"the graph does not fit task {task.name}: {error}; score each task's "
                "sessions separately"
            ) from None
        tables[table.task] = table
        names = table.spec_names
        # Python numbers from whole arrays at once: element by element costs more than scoring.
        for i, rho_row, z_row, ok_row, score, rank in zip(
            rows,
            table.rho.tolist(),
            table.z.tolist(),
            table.satisfied.tolist(),
            table.scores.tolist(),
            table.ranks.tolist(),
            strict=True,
        ):
            result = scored[i]
            lines[i] = ScoredSession(
                path=result.path,
                task=result.task,
                steps=result.steps,
                truncated=result.truncated,
                specs=dict(zip(names, zip(rho_row, z_row, ok_row, strict=True), strict=True)),
                score=score,
                rank=rank,
                weighting=table.weighting,
                explanations=result.explanations,
            )
    return BatchScores(
        sessions=tuple(line for line in lines if line is not None),
        errors=tuple(r for r in results if isinstance(r, ScoreError)),
        skipped=tuple(r for r in results if isinstance(r, Skipped)),
        tables=tables,
    )
