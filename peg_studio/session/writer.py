"""Recording sessions so that nothing is lost: the append-only writer and the env-wrapping recorder.

The file is created exclusively under a generated name (never overwriting; user
text in the name is sanitized), each record is one ``os.write`` of a whole line
(flushed: a killed process loses at most the record being written), a
background thread fsyncs at least once a second while there is unsynced data,
and pause and close fsync at once. The studio and ``peg-studio record`` both
drive a `SessionRecorder` through one `peg_studio.session.take.Take`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import math
import os
import re
import stat
import threading
import time
from collections.abc import Callable, Mapping
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

import peg_studio
from peg_studio.errors import ConfigError, PegError, SessionFormatError
from peg_studio.session import cache
from peg_studio.session.format import (
    FORMAT_NAME,
    FORMAT_VERSION,
    OUTCOMES,
    SESSION_SUFFIX,
    check_value,
)
from peg_studio.session.model import Session, SessionBuilder
from peg_studio.session.reader import parse_session, read_session

if TYPE_CHECKING:
    from peg_studio.tasks import Task

log = logging.getLogger(__name__)

NAME_PART_MAX = 40
SYNC_INTERVAL_S = 1.0
CLOCK_SLACK_S = 2.0
"""How far the wall clock's span of a take may differ from its monotonic duration before the
footer notes that the wall clock was moved (``clock_jump_s``)."""


def safe_name_part(text: str, fallback: str) -> str:
    """A file-name fragment from user text: letters, digits, ``._-`` only, at most 40 long."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._-")[:NAME_PART_MAX].strip("._-")
    return cleaned or fallback


def iso_utc(moment: datetime) -> str:
    return moment.astimezone(UTC).isoformat(timespec="microseconds").replace("+00:00", "Z")


def jsonable(value: Any) -> Any:
    """Plain JSON types (numpy scalars and arrays, tuples, non-string keys converted)."""
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, Mapping):
        return {str(key): jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(item) for item in value]
    raise PegError(
        f"cannot record a value of type {type(value).__name__} ({value!r:.60}): use JSON types"
    )


class SessionWriter:
    """Appends one session's records to its file; see the module doc for the guarantees.

    Use `create`; then `write_step`, `pause`, `resume` and finally `close`, which
    returns the recorded `Session` and writes its columnar cache.
    """

    def __init__(
        self,
        path: Path,
        fd: int,
        header: dict[str, Any],
        *,
        clock: Callable[[], float],
        sync_interval_s: float,
    ) -> None:
        self.path = path
        self._fd: int | None = fd
        self._clock = clock
        self._started = clock()
        self._digest = cache.new_digest()
        self._size = 0
        self._dirty = False
        self._fd_lock = threading.Lock()
        self._stop_syncing = threading.Event()
        self.builder = SessionBuilder(header, FORMAT_VERSION, raw_as_json=True)
        self._syncer = threading.Thread(
            target=self._sync_loop, args=(sync_interval_s,), name=f"fsync {path.name}", daemon=True
        )

    @classmethod
    def create(
        cls,
        out_dir: str | os.PathLike[str],
        *,
        task_name: str,
        task_file_hash: str,
        env_id: str,
        env_config: Mapping[str, Any],
        seed: int | None,
        map: Any,
        params: Mapping[str, float],
        operator: str,
        input_device: str,
        action_space: Mapping[str, Any],
        observation_space: Mapping[str, Any],
        dt: float | None,
        observation: Any,
        signals: Mapping[str, float],
        sim_time: float = 0.0,
        clock: Callable[[], float] = time.monotonic,
        sync_interval_s: float = SYNC_INTERVAL_S,
        raw_log_suffix: str | None = None,
    ) -> SessionWriter:
        """Create the file exclusively in `out_dir` and write the header and sample 0.

        With `raw_log_suffix` (".blf"), the header names the input's raw log beside the
        file: the session's base name with that suffix (`raw_log_path`)."""
        started = datetime.now(UTC)
        header = {
            "type": "header",
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "app_version": peg_studio.__version__,
            "task": {"name": task_name, "file_hash": task_file_hash},
            "env": {"id": env_id, "config": jsonable(env_config)},
            "seed": seed,
            "map": jsonable(map),
            "params": jsonable(params),
            "operator": operator,
            "input_device": input_device,
            "start_time": iso_utc(started),
            "action_space": jsonable(action_space),
            "observation_space": jsonable(observation_space),
            "signal_names": list(signals),
            "dt": dt,
        }
        folder = Path(out_dir)
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise PegError(f"cannot create the session folder {folder}: {error.strerror}") from None
        stem = "-".join(
            [
                safe_name_part(task_name, "task"),
                safe_name_part(operator, "anonymous"),
                started.strftime("%Y%m%dT%H%M%SZ"),
            ]
        )
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND | getattr(os, "O_CLOEXEC", 0)
        for number in range(1, 10_000):
            path = folder / f"{stem}-{number}{SESSION_SUFFIX}"
            try:
                fd = os.open(path, flags, 0o644)
                lock_file(fd)
                break
            except FileExistsError:
                continue
            except OSError as error:
                raise PegError(
                    f"cannot create a session file in {folder}: {error.strerror}"
                ) from None
        else:
            raise PegError(f"too many sessions named {stem}-N{SESSION_SUFFIX} in {folder}")
        if raw_log_suffix is not None:
            header["raw_log"] = path.name.removesuffix(SESSION_SUFFIX) + raw_log_suffix
        writer = cls(path, fd, header, clock=clock, sync_interval_s=sync_interval_s)
        reset = {
            "type": "reset",
            "sim_time": float(sim_time),
            "host_time": writer._started,
            "obs": writer._checked("obs", jsonable(observation), "the reset"),
            "signals": writer._checked_signals(signals, "the reset"),
        }
        try:
            writer._write(header, reset)
        except PegError:
            # a full disk, a quota: leave no empty file behind that would read as a damaged take
            writer._fd = None
            os.close(fd)
            with contextlib.suppress(OSError):
                path.unlink()
            raise
        writer.builder.add_sample(
            reset["sim_time"], reset["host_time"], reset["obs"], reset["signals"]
        )
        writer._sync()
        sync_folder(folder)
        writer._syncer.start()
        return writer

    @property
    def steps(self) -> int:
        return self.builder.steps

    @property
    def raw_log_path(self) -> Path | None:
        """The input's raw log the header names, beside the session (None: none kept)."""
        name = self.builder.header.get("raw_log")
        return self.path.with_name(name) if name else None

    @property
    def paused(self) -> bool:
        return self.builder.paused

    @property
    def closed(self) -> bool:
        return self._fd is None

    def write_step(
        self,
        *,
        sim_time: float,
        action: Any,
        raw: Mapping[str, Any] | None,
        reward: SupportsFloat,
        observation: Any,
        signals: Mapping[str, float],
    ) -> None:
        """Append one step (the action taken and the state it led to)."""
        self._check_open()
        if self.paused:
            raise PegError("the session is paused: resume() it before recording a step")
        index = self.steps + 1
        record = {
            "type": "step",
            "i": index,
            "sim_time": float(sim_time),
            "host_time": self._clock(),
            "action": self._checked("action", jsonable(action), f"step {index}"),
            "raw": jsonable(raw or {}),
            "reward": float(reward),
            "obs": self._checked("obs", jsonable(observation), f"step {index}"),
            "signals": self._checked_signals(signals, f"step {index}"),
        }
        self._write(record)
        self.builder.add_step_record(record)

    def pause(self) -> None:
        """Stop accepting steps until `resume`; the file is synced to disk now."""
        self._check_open()
        if not self.paused:
            now = self._clock()
            self._write({"type": "pause", "i": self.steps + 1, "host_time": now})
            self.builder.pause(now)
            self._sync()

    def resume(self) -> None:
        self._check_open()
        if self.paused:
            now = self._clock()
            self._write({"type": "resume", "i": self.steps + 1, "host_time": now})
            self.builder.resume(now)

    def close(self, outcome: str, *, episode_over: bool | None = None) -> Session:
        """Write the footer, sync and close the file, write the cache; return the session.

        `episode_over` says whether the episode had ended (None: not known, not written)."""
        self._check_open()
        if outcome not in OUTCOMES:
            raise PegError(
                f"unknown session outcome {outcome!r}; choose one of {', '.join(OUTCOMES)}"
            )
        duration = self._clock() - self._started
        # The end time is the start time plus the monotonic duration: a wall clock set back
        # during the take (NTP, a person) cannot put the end before the start; a move of
        # the wall clock is noted instead.
        started = datetime.fromisoformat(self.builder.header["start_time"].replace("Z", "+00:00"))
        clock_jump: float | None = (datetime.now(UTC) - started).total_seconds() - duration
        if clock_jump is not None and abs(clock_jump) <= CLOCK_SLACK_S:
            clock_jump = None
        footer = {
            "type": "footer",
            "outcome": outcome,
            "steps": self.steps,
            "duration_s": duration,
            "end_time": iso_utc(started + timedelta(seconds=duration)),
        }
        if episode_over is not None:
            footer["episode_over"] = episode_over
        if clock_jump is not None:
            footer["clock_jump_s"] = clock_jump
        self._write(footer)
        self._stop_syncing.set()
        with self._fd_lock:
            fd, self._fd = self._check_open(), None
            try:
                os.fsync(fd)
            except OSError as error:
                raise PegError(f"cannot sync the session {self.path}: {error.strerror}") from None
            finally:
                os.close(fd)
        if self._syncer.is_alive():
            self._syncer.join()
        session = self.builder.build(
            self.path,
            outcome=outcome,
            truncated=False,
            duration_s=duration,
            episode_over=episode_over,
            clock_jump_s=clock_jump,
        )
        try:
            cache.write(session, self._digest.hexdigest())
        except OSError as error:
            log.warning("no cache for %s: %s", self.path, error)
        return session

    def _checked(self, field: str, value: Any, where: str) -> Any:
        """Refuse a value the reader would reject, before it reaches the file."""
        space = self.builder.header["action_space" if field == "action" else "observation_space"]
        try:
            return check_value(self.path, 0, field, value, space)
        except SessionFormatError as error:
            raise PegError(f"cannot record {where}: {error.reason} (space {space})") from None

    def _checked_signals(self, signals: Mapping[str, float], where: str) -> dict[str, float]:
        names = self.builder.signal_names
        missing = [name for name in names if name not in signals]
        if missing:
            raise PegError(f"cannot record {where}: the env reported no signal {missing}")
        return {name: float(signals[name]) for name in names}

    def _check_open(self) -> int:
        """The open session file's descriptor (a PegError once it is closed)."""
        if self._fd is None:
            raise PegError(f"the session {self.path.name} is already closed; start a new one")
        return self._fd

    def _write(self, *records: Mapping[str, Any]) -> None:
        data = "".join(
            json.dumps(record, separators=(",", ":"), ensure_ascii=False) + "\n"
            for record in records
        ).encode("utf-8")
        view = memoryview(data)
        fd = self._check_open()
        try:
            while view:
                view = view[os.write(fd, view) :]
        except OSError as error:
            # never leave half a record: later records would follow a torn line
            with contextlib.suppress(OSError):
                os.ftruncate(fd, self._size)
            raise PegError(
                f"cannot write the session {self.path}: {error.strerror}; "
                f"everything recorded so far ({self.steps} steps) is saved"
            ) from None
        self._size += len(data)
        self._digest.update(data)
        self._dirty = True

    def _sync(self) -> None:
        self._dirty = False
        try:
            os.fsync(self._check_open())
        except OSError as error:
            raise PegError(f"cannot sync the session {self.path}: {error.strerror}") from None

    def _sync_loop(self, interval_s: float) -> None:
        while not self._stop_syncing.wait(interval_s):
            with self._fd_lock:
                if self._fd is None:
                    return
                if self._dirty:
                    self._sync()


def lock_file(fd: int) -> bool:
    """Take the advisory lock a live recorder holds on its file (released when it dies).

    Returns False when another process holds it; True where locks are not supported.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def recover_session(path: str | os.PathLike[str]) -> Session:
    """Finish a session whose recorder died: drop a torn final record, append a "recovered" footer.

    The footer's duration is the host time from the first to the last sample,
    its end time the file's last modification. Raises PegError when the session
    is complete already or its recorder is still running, SessionFormatError
    when the file is damaged beyond a torn tail.
    """
    path = Path(path)
    target = _inside_its_folder(path)
    flags = os.O_RDWR | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(target, flags)
    except OSError as error:
        raise SessionFormatError(path, f"cannot open for recovery: {error.strerror}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise SessionFormatError(path, "is not a regular file, so it is not recovered")
        if not lock_file(fd):
            raise PegError(f"{path} is being recorded right now; recover it once that stops")
        with open(fd, "rb", closefd=False) as source:
            data = source.read()
        session = parse_session(path, data)
        if not session.truncated:
            raise PegError(f"{path} is complete (outcome {session.outcome}); nothing to recover")
        keep = data.rfind(b"\n") + 1
        modified = datetime.fromtimestamp(os.fstat(fd).st_mtime, UTC)
        footer = {
            "type": "footer",
            "outcome": "recovered",
            "steps": session.steps,
            "duration_s": float(session.host_time[-1] - session.host_time[0]),
            "end_time": iso_utc(modified),
        }
        os.ftruncate(fd, keep)
        line = (json.dumps(footer, separators=(",", ":")) + "\n").encode()
        os.pwrite(fd, line, keep)
        os.fsync(fd)
    finally:
        os.close(fd)
    return read_session(path)


def _inside_its_folder(path: Path) -> str:
    """The real file that recovering `path` writes: `path` itself, or the file a link there
    points to when that lies in the link's folder (or below). A link out of its folder is
    refused: a shared folder's link must not make `check --recover` write elsewhere."""
    folder = os.path.realpath(path.parent)
    real = os.path.realpath(path)
    if os.path.commonpath([folder, real]) != folder:
        raise PegError(
            f"{path} links to {real}, outside its folder: not recovered (recover that file "
            "itself if it is yours)"
        )
    return real


def sync_folder(folder: Path) -> None:
    """Make the new file's directory entry durable too (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def space_spec(space: gymnasium.Space[Any], role: str) -> dict[str, Any]:
    """The dtype and shape a session records for an action or observation space."""
    if isinstance(space, spaces.Discrete):
        return {"dtype": "int64", "shape": []}
    if isinstance(space, spaces.MultiDiscrete | spaces.MultiBinary | spaces.Box):
        floating = isinstance(space, spaces.Box) and np.issubdtype(space.dtype, np.floating)
        return {"dtype": "float64" if floating else "int64", "shape": list(space.shape)}
    raise ConfigError(
        f"cannot record a {type(space).__name__} {role} space; sessions support Discrete, "
        "MultiDiscrete, MultiBinary and Box"
    )


def _signals_of(info: Mapping[str, Any], when: str) -> Mapping[str, float]:
    signals = info.get("signals")
    if not isinstance(signals, Mapping) or not signals:
        raise ConfigError(f"the env reported no info['signals'] at {when}; a session needs them")
    return signals


class SessionRecorder(gymnasium.Wrapper):
    """Records one episode of `env` to a session file while it is stepped.

    `create` resets the env with the seed and writes the header and sample 0;
    then `step(action, raw=...)` (or `record_step` when the caller steps the env
    itself), `pause`/`resume`, and `close(outcome)` or `discard()`. One
    recorder records one episode; `reset` is refused. Closing the session
    leaves the wrapped env open: it belongs to the caller.

    The outcome, when `close` is not told one: "hard_violation" if any hard spec
    of the task has negative robustness on the recording, else "goal_reached" if
    the env terminated the episode (its terminal states are the goal and hard
    failures), else "stopped".
    """

    def __init__(
        self, env: gymnasium.Env, writer: SessionWriter, task: Task, info: Mapping[str, Any]
    ) -> None:
        super().__init__(env)
        self.writer = writer
        self.task = task
        self.last_info = info
        self.episode_over = False
        self._terminated = False

    @classmethod
    def create(
        cls,
        out_dir: str | os.PathLike[str],
        *,
        task: Task,
        env: gymnasium.Env,
        seed: int | None,
        operator: str,
        input_device: str,
        sync_interval_s: float = SYNC_INTERVAL_S,
        raw_log_suffix: str | None = None,
    ) -> SessionRecorder:
        observation, info = env.reset(seed=seed)
        signals = _signals_of(info, "reset")
        unwrapped = env.unwrapped
        dt = _step_seconds(unwrapped)
        writer = SessionWriter.create(
            out_dir,
            task_name=task.name,
            task_file_hash=task.file_hash,
            env_id=env.spec.id if env.spec is not None else task.env_id,
            env_config=task.env_config,
            seed=seed,
            map=_map_of(unwrapped),
            params=info.get("params", {}),
            operator=operator,
            input_device=input_device,
            action_space=space_spec(env.action_space, "action"),
            observation_space=space_spec(env.observation_space, "observation"),
            dt=dt,
            observation=observation,
            signals=signals,
            sim_time=_sim_time(signals, 0, dt),
            sync_interval_s=sync_interval_s,
            raw_log_suffix=raw_log_suffix,
        )
        recorder = cls(env, writer, task, info)
        recorder.last_observation = observation
        return recorder

    @property
    def path(self) -> Path:
        return self.writer.path

    @property
    def steps(self) -> int:
        return self.writer.steps

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        raise PegError("a session records one episode: close it and create a new SessionRecorder")

    def step(
        self, action: Any, raw: Mapping[str, Any] | None = None
    ) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        """Step the env with `action` and record it with the device's `raw` values."""
        self._check_can_step()
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.record_step(action, observation, reward, terminated, truncated, info, raw=raw)
        return observation, reward, terminated, truncated, info

    def record_step(
        self,
        action: Any,
        observation: Any,
        reward: SupportsFloat,
        terminated: bool,
        truncated: bool,
        info: Mapping[str, Any],
        *,
        raw: Mapping[str, Any] | None = None,
    ) -> None:
        """Record a step the caller took on the env itself."""
        self._check_can_step()
        signals = _signals_of(info, "a step")
        dt = self.writer.builder.header["dt"]
        self.writer.write_step(
            sim_time=_sim_time(signals, self.steps + 1, dt),
            action=action,
            raw=raw,
            reward=reward,
            observation=observation,
            signals=signals,
        )
        self.last_observation, self.last_info = observation, info
        self._terminated = bool(terminated)
        self.episode_over = bool(terminated or truncated)

    def pause(self) -> None:
        self.writer.pause()

    def resume(self) -> None:
        self.writer.resume()

    @property
    def paused(self) -> bool:
        return self.writer.paused

    def discard(self) -> Session:
        """Close the session marked "discarded": the file stays, scoring and learning skip it."""
        return self.writer.close("discarded", episode_over=self.episode_over)

    def close(self, outcome: str | None = None) -> Session:  # type: ignore[override]
        """Finish the session (outcome derived when None, see the class doc) and return it."""
        if self.writer.closed:
            raise PegError(f"the session {self.path.name} is already closed; start a new one")
        return self.writer.close(
            outcome if outcome is not None else self.derived_outcome(),
            episode_over=self.episode_over,
        )

    def derived_outcome(self) -> str:
        if self._hard_spec_violated():
            return "hard_violation"
        return "goal_reached" if self._terminated else "stopped"

    def _hard_spec_violated(self) -> bool:
        from peg_studio import stl

        builder = self.writer.builder
        signals = {name: builder.signal(name) for name in builder.signal_names}
        for spec in self.task.specs:
            if not spec.hard:
                continue
            try:
                rho = stl.robustness(spec.parsed, signals, params=builder.header["params"])[0]
            except PegError as error:
                log.warning("cannot check hard spec %s on %s: %s", spec.name, self.path, error)
                continue
            if rho < 0:
                return True
        return False

    def _check_can_step(self) -> None:
        if self.writer.closed:
            raise PegError(f"the session {self.path.name} is closed; start a new one")
        if self.writer.paused:
            raise PegError("the session is paused: resume() it before stepping")
        if self.episode_over:
            raise PegError("the episode is over: close() this session and create a new one")


def _sim_time(signals: Mapping[str, float], step: int, dt: float | None) -> float:
    """The env's own clock: its `t` signal when it has one, else steps times dt (or steps)."""
    if "t" in signals and math.isfinite(float(signals["t"])):
        return float(signals["t"])
    return step * (dt if dt is not None else 1.0)


def _map_of(unwrapped: gymnasium.Env) -> Any:
    """The map a session records: a grid's `desc` rows, or a layout dataclass as an object."""
    layout = getattr(unwrapped, "layout", None)
    if dataclasses.is_dataclass(layout):
        return _describe(layout)
    desc = getattr(unwrapped, "desc", None)
    if desc is None:
        return None
    return [
        row
        if isinstance(row, str)
        else "".join(c.decode() if isinstance(c, bytes) else str(c) for c in row)
        for row in desc
    ]


def _describe(value: Any) -> Any:
    """Dataclasses (a car layout and its obstacles) as JSON objects naming their kind."""
    if dataclasses.is_dataclass(value):
        fields = {f.name: _describe(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"kind": type(value).__name__, **fields}
    if isinstance(value, list | tuple):
        return [_describe(item) for item in value]
    return jsonable(value)


def _step_seconds(unwrapped: gymnasium.Env) -> float | None:
    """Simulated seconds per env step: the env's `step_seconds`, else its `dt`, else None."""
    for name in ("step_seconds", "dt"):
        value = getattr(unwrapped, name, None)
        if isinstance(value, int | float) and value > 0:
            return float(value)
    return None
