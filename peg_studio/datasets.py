"""Sessions as Minari datasets, and Minari datasets as sessions (docs/datasets.md).

`export_minari` writes one Minari episode per session: observations (N + 1), actions,
rewards (the env's, or a learned reward model's), terminations and truncations, and the
STL signals as infos. Sessions do not store terminations and truncations; they are the
env's own, obtained exactly by re-simulating the session from its seed and actions
(`sim.replay`), checked against the recorded observations. A take that ended before its
episode did (stopped by the operator, or recovered after a crash) is marked truncated on
its last step, as Minari's own collector marks an aborted episode. The dataset's metadata
carries the task, its specs, the operators and the weighting; each episode's, its
session, operator, outcome, score and rank.

`import_minari` turns the episodes of a dataset recorded on a compatible env back into
sessions of a task, by stepping the task's env with each episode's seed and actions
through the recorder (so the signals are the env's); an episode whose re-simulation
departs from its observations is reported and not written.
"""

from __future__ import annotations

import importlib
import json
import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium
import numpy as np

from peg_studio.errors import ConfigError, DependencyError, PegError
from peg_studio.progress import ProgressCallback, report
from peg_studio.session import Session, iter_session_paths, read_session
from peg_studio.session.model import thaw
from peg_studio.sim.replay import Replayed, replay_actions
from peg_studio.tasks import Task, load_task, session_task_file

__all__ = [
    "MINARI_EXTRA",
    "ExportedDataset",
    "ImportedSessions",
    "export_minari",
    "import_minari",
    "minari_module",
]

MINARI_EXTRA = "pip install 'peg-studio[minari]'"
"""What installs Minari with its HDF5 writer."""

DATA_FORMAT = "hdf5"
"""The Minari storage the `minari` extra installs (h5py)."""

OBSERVATION_TOLERANCE = 1e-6
"""How far a re-simulated observation may be from the recorded one (JSON round trip)."""


def minari_module() -> ModuleType:
    """Minari, or DependencyError naming the extra to install."""
    try:
        return importlib.import_module("minari")
    except ImportError:
        raise DependencyError(f"Minari datasets need the minari extra: {MINARI_EXTRA}") from None


@dataclass(frozen=True)
class ExportedDataset:
    """What `export_minari` wrote: the dataset, its episodes' sessions (in episode order),
    and the sessions it left out."""

    dataset_id: str
    path: Path
    sessions: tuple[str, ...]
    skipped: tuple[tuple[str, str], ...] = ()
    """(session path, why) for each session left out."""


@dataclass(frozen=True)
class ImportedSessions:
    """What `import_minari` wrote: one session per importable episode."""

    sessions: tuple[Path, ...]
    refused: tuple[tuple[int, str], ...] = field(default_factory=tuple)
    """(episode id, why) for each episode not turned into a session."""


def export_minari(
    paths: Iterable[str | Path],
    dataset_id: str,
    *,
    task: Task | str | None = None,
    graph: Any = "manual",
    reward: Callable[[dict[str, float]], float] | None = None,
    include_discarded: bool = False,
    include_incomplete: bool = False,
    progress: ProgressCallback | None = None,
) -> ExportedDataset:
    """Write the sessions under `paths` as the Minari dataset `dataset_id` (module doc).

    Args:
        paths: session files and folders, all of one task.
        dataset_id: Minari's `(namespace/)name-vN`, e.g. "peg_studio/grid-8x8/human-v0".
        task: the task to score them against (default: the one their headers name).
        graph: the weighting of scores and ranks, as `score_paths` takes it.
        reward: the reward of a step from its signals after the step (a learned reward
            model's `predict_signals`); None keeps the env's rewards.
        include_discarded, include_incomplete: as in scoring.
        progress: ``progress(done, total, message)``.

    Raises:
        DependencyError: Minari is not installed.
        ConfigError: the sessions are of several tasks or envs, or none can be exported,
            or the dataset exists.
        PegError: a session does not re-simulate as recorded.
    """
    minari = minari_module()
    from peg_studio.learn.scoring import score_paths

    files = [str(path) for path in iter_session_paths(paths)]
    scored = score_paths(
        files,
        task=task,
        graph=graph,
        include_discarded=include_discarded,
        include_incomplete=include_incomplete,
    )
    if scored.errors:
        first = scored.errors[0]
        raise PegError(f"cannot export {first.path}: {first.error}")
    if not scored.sessions:
        raise ConfigError("no session to export: every one was left out (see --include-*)")
    if len(scored.tables) > 1:
        raise ConfigError(
            f"the sessions belong to several tasks ({', '.join(sorted(scored.tables))}); a "
            "dataset holds one task's: export each task's sessions separately"
        )
    ((task_name, table),) = scored.tables.items()
    sessions = [read_session(line.path) for line in scored.sessions]
    the_task = _task_of(sessions[0], task)
    env_id, config = _one_env(sessions)
    env = gymnasium.make(env_id, **config)
    buffers = []
    for index, (line, session) in enumerate(zip(scored.sessions, sessions, strict=True)):
        replayed = _replay_as_recorded(env, session)
        buffers.append(_episode_buffer(minari, index, session, replayed, reward, env))
        report(progress, index + 1, len(sessions), Path(line.path).name)
    operators = sorted({session.operator or "anonymous" for session in sessions})
    try:
        with warnings.catch_warnings():
            # Minari asks for a code link, an e-mail and an evaluation env: sessions have none
            warnings.simplefilter("ignore", UserWarning)
            dataset = minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=env.spec,
                algorithm_name="human and synthetic demonstrations recorded with PeG Studio",
                author=set(operators),
                description=the_task.description or f"demonstrations of the task {task_name}",
                data_format=DATA_FORMAT,
                jpeg_encoding=False,
            )
    except ValueError as error:  # a malformed id, or a dataset that already exists
        raise ConfigError(f"cannot create the Minari dataset {dataset_id!r}: {error}") from None
    finally:
        env.close()
    dataset.storage.update_metadata(
        {
            "peg_studio": {
                "task": task_name,
                "task_file_hash": the_task.file_hash,
                "specs": [
                    {"name": s.name, "formula": s.formula, "hard": s.hard, "scale": s.scale}
                    for s in the_task.specs
                ],
                "weighting": table.weighting,
                "weights": dict(zip(table.spec_names, table.weights.tolist(), strict=True)),
                "operators": operators,
                "rewards": "learned" if reward is not None else "env",
            }
        }
    )
    dataset.storage.update_episode_metadata(
        [
            _episode_metadata(line, session)
            for line, session in zip(scored.sessions, sessions, strict=True)
        ]
    )
    skipped = tuple((item.path, item.reason) for item in scored.skipped)
    exported = tuple(line.path for line in scored.sessions)
    return ExportedDataset(dataset_id, Path(dataset.storage.data_path).parent, exported, skipped)


def import_minari(
    dataset_id: str,
    task: Task | str,
    out_dir: str | Path,
    *,
    operator: str | None = None,
    progress: ProgressCallback | None = None,
) -> ImportedSessions:
    """Write one session of `task` per episode of the local Minari dataset `dataset_id`.

    The dataset's env must be the task's (the same observation and action spaces);
    each episode is stepped again from its seed with its actions, through the recorder,
    and must give back its observations. The operator is the episode's own (a dataset
    exported by PeG Studio), else `operator`, else the dataset's id.
    """
    minari = minari_module()
    from peg_studio.session.writer import SessionRecorder

    the_task = task if isinstance(task, Task) else load_task(task)
    try:
        dataset = minari.load_dataset(dataset_id)
    except FileNotFoundError:
        raise ConfigError(
            f"no Minari dataset {dataset_id!r} here (minari list local shows those there are): "
            f"download it first (minari download {dataset_id}), or set MINARI_DATASETS_PATH "
            "to the folder that holds it"
        ) from None
    except ValueError as error:
        raise ConfigError(f"cannot load the Minari dataset {dataset_id!r}: {error}") from None
    env = the_task.make_env()
    for what, theirs, ours in (
        ("observation", dataset.observation_space, env.observation_space),
        ("action", dataset.action_space, env.action_space),
    ):
        if theirs != ours:
            env.close()
            raise ConfigError(
                f"the dataset's {what} space {_space_text(theirs)} is not task "
                f"{the_task.name}'s {_space_text(ours)}; "
                "import it into a task of the env it was recorded on"
            )
    written: list[Path] = []
    refused: list[tuple[int, str]] = []
    metadata = list(dataset.storage.get_episode_metadata(dataset.episode_indices))
    episodes = zip(dataset.iterate_episodes(), metadata, strict=True)
    for done, (episode, about) in enumerate(episodes, start=1):
        seed = None if about.get("seed") is None else int(about["seed"])
        actions = [_native(action, env) for action in episode.actions]
        replayed = replay_actions(env, seed, actions)
        departs = _first_difference(replayed.observations, episode.observations)
        if departs is None and len(replayed.rewards) < len(actions):
            departs = len(replayed.rewards)  # the env ended the episode before the dataset
        if departs is not None:
            refused.append(
                (int(episode.id), f"the task's env departs from the episode at step {departs}")
            )
        else:
            recorder = SessionRecorder.create(
                out_dir,
                task=the_task,
                env=env,
                seed=seed,
                operator=str(about.get("operator", operator or f"minari:{dataset_id}")),
                input_device=f"minari:{dataset_id}#{episode.id}",
            )
            for action in actions:
                recorder.step(action)
            written.append(recorder.close().path)
        report(progress, done, dataset.total_episodes, f"episode {episode.id}")
    env.close()
    return ImportedSessions(tuple(written), tuple(refused))


def _task_of(session: Session, task: Task | str | None) -> Task:
    if isinstance(task, Task):
        return task
    if task is not None:
        return load_task(task)
    return load_task(session_task_file(session.task_name, session.path))


def _one_env(sessions: Sequence[Session]) -> tuple[str, dict[str, Any]]:
    """The env id and config every session was recorded with: a dataset has one env."""
    envs = {json.dumps(thaw(s.header["env"]), sort_keys=True): s.header["env"] for s in sessions}
    if len(envs) > 1:
        raise ConfigError(
            f"the sessions were recorded with {len(envs)} env configurations (a Minari "
            "dataset has one env): export each configuration's sessions separately"
        )
    (env,) = envs.values()
    return str(env["id"]), dict(thaw(env["config"]))


def _replay_as_recorded(env: Any, session: Session) -> Replayed:
    replayed = replay_actions(env, session.seed, session.actions)
    if len(replayed.rewards) != session.steps:
        raise PegError(
            f"{session.path} does not re-simulate as recorded: its env ended the episode at "
            f"step {len(replayed.rewards)} of {session.steps}"
        )
    departs = _first_difference(replayed.observations, session.observations)
    if departs is not None:
        raise PegError(
            f"{session.path} does not re-simulate as recorded (observation {departs} differs): "
            "its terminations cannot be told; was it recorded with another env version?"
        )
    return replayed


def _first_difference(ours: Iterable[Any], theirs: Iterable[Any]) -> int | None:
    for index, (a, b) in enumerate(zip(ours, theirs, strict=False)):  # one may end first
        if not np.allclose(np.asarray(a, float), np.asarray(b, float), atol=OBSERVATION_TOLERANCE):
            return index
    return None


def _episode_buffer(
    minari: ModuleType,
    index: int,
    session: Session,
    replayed: Replayed,
    reward: Callable[[dict[str, float]], float] | None,
    env: Any,
) -> Any:
    truncations = list(replayed.truncations)
    if truncations and not (replayed.terminations[-1] or truncations[-1]):
        truncations[-1] = True  # the take ended before its episode: aborted, as Minari marks it
    signals = {name: np.asarray(values) for name, values in session.signals.items()}
    if reward is None:
        rewards = [float(r) for r in session.rewards]
    else:
        rewards = [
            float(reward({name: float(values[i]) for name, values in signals.items()}))
            for i in range(1, session.steps + 1)
        ]
    observation_dtype = env.observation_space.dtype
    return minari.data_collector.EpisodeBuffer(
        id=index,
        seed=session.seed,
        observations=np.asarray(session.observations, dtype=observation_dtype),
        actions=np.asarray(session.actions, dtype=env.action_space.dtype),
        rewards=rewards,
        terminations=list(replayed.terminations),
        truncations=truncations,
        infos={"signals": signals, "sim_time": np.asarray(session.sim_time)},
    )


def _episode_metadata(line: Any, session: Session) -> dict[str, Any]:
    """An episode's attributes (HDF5 takes numbers and strings, so no nesting)."""
    about: dict[str, Any] = {
        "session": Path(session.path).name,
        "operator": session.operator,
        "input_device": session.input_device,
        "outcome": session.outcome,
        "score": float(line.score),
        "rank": int(line.rank),
    }
    for name, (rho, _, _) in line.specs.items():
        about[f"rho/{name}"] = rho if math.isfinite(rho) else str(rho)
    return about


def _space_text(space: Any) -> str:
    """A space in a few words: a Box's bounds would fill lines."""
    if isinstance(space, gymnasium.spaces.Box):
        return f"Box(shape={space.shape}, dtype={space.dtype})"
    return str(space)


def _native(action: Any, env: Any) -> Any:
    """A dataset's action (numpy) as the env and the session writer take it."""
    array = np.asarray(action)
    return int(array) if array.ndim == 0 else array.astype(env.action_space.dtype)
