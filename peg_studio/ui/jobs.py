"""Long work off the UI thread, reported through the learn layer's progress callbacks.

`JobRunner.start_thread` runs scoring and learning in a thread; `start_process`
runs training in a spawned worker process (torch and stable-baselines3 stay out
of the UI process and off its core), one process per job; `keep_worker_warm`
has the next job's process started and its imports done before the job is
asked for (Train: while the person chooses). Either way the job function receives a
`progress(done, total, message)` callable; it returns False once Cancel was
pressed, so the learn layer raises `Cancelled` and the job ends cleanly. The
scene reads `job.fraction`, `job.message`, `job.points` (a live curve),
`job.partials` (pieces of the result sent as they are done) and `job.state`
every frame; nothing ever blocks the loop.
"""

from __future__ import annotations

import enum
import importlib
import logging
import multiprocessing
import queue
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

from peg_studio.compute import die_with_parent, use_one_compute_thread
from peg_studio.errors import Cancelled, PegError
from peg_studio.ui.failures import Failure, describe_failure

_log = logging.getLogger(__name__)
CANCEL_GRACE_S = 5.0
THREAD_JOIN_S = 5.0


class JobState(enum.Enum):
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


class JobProgress:
    """The progress callback handed to a job; `.point(x, y)` adds to its live curve."""

    def __init__(self, send: Callable[[tuple], None], cancelled: Callable[[], bool]) -> None:
        self._send = send
        self._cancelled = cancelled

    def __call__(self, done: int, total: int, message: str = "") -> bool:
        self._send(("progress", int(done), int(total), str(message)))
        return not self._cancelled()

    def point(self, x: float, y: float) -> None:
        """One point of the job's live curve (e.g. episode, mean return)."""
        self._send(("point", float(x), float(y)))

    def partial(self, item: Any) -> None:
        """One finished piece of the result (e.g. an episode), for the scene to show now."""
        self._send(("partial", item))


class Job:
    """One long operation as the UI sees it."""

    def __init__(self, name: str, doing: str) -> None:
        self.name = name
        self.doing = doing
        self.state = JobState.RUNNING
        self.done = 0
        self.total = 0
        self.message = "starting…"
        self.points: list[tuple[float, float]] = []
        self.partials: list[Any] = []
        self.result: Any = None
        self.failure: Failure | None = None
        self.started = time.monotonic()
        self._cancel = threading.Event()
        self._inbox: queue.SimpleQueue[tuple] = queue.SimpleQueue()

    @property
    def running(self) -> bool:
        return self.state is JobState.RUNNING

    @property
    def fraction(self) -> float:
        """Progress in [0, 1]; 0 while the total is not known yet."""
        return min(max(self.done / self.total, 0.0), 1.0) if self.total > 0 else 0.0

    def cancel(self) -> None:
        """Ask the job to stop at its next progress report."""
        self._cancel.set()

    def poll(self) -> None:
        """Apply every message the job sent since the last poll (called once a frame)."""
        while True:
            try:
                message = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._apply(message)

    def _apply(self, message: tuple) -> None:
        kind = message[0]
        if kind == "progress":
            _, self.done, self.total, text = message
            self.message = text or self.message
        elif kind == "point":
            self.points.append((message[1], message[2]))
        elif kind == "partial":
            self.partials.append(message[1])
        elif kind == "result":
            self.result = message[1]
            self.state = JobState.DONE
            self.message = "done"
        elif kind == "cancelled":
            self.state = JobState.CANCELLED
            self.message = "cancelled"
        elif kind == "error":
            _, error, details = message
            self.failure = describe_failure(error, self.doing, details)
            self.state = JobState.FAILED
            self.message = "failed"

    def stop(self) -> None:
        """End the job's thread or process (the studio is closing)."""

    def wait(self, timeout_s: float = 60.0) -> None:
        """Block until the job ends (tests and the headless runner only)."""
        deadline = time.monotonic() + timeout_s
        while self.running and time.monotonic() < deadline:
            self.poll()
            time.sleep(0.01)
        self.poll()


def _outcome(fn: Callable[..., Any], args: tuple, kwargs: dict, progress: JobProgress) -> tuple:
    """Run the job function and turn how it ended into one message."""
    try:
        return ("result", fn(*args, progress=progress, **kwargs))
    except Cancelled:
        return ("cancelled",)
    except Exception as error:  # every failure is reported to the user, never raised in the UI
        details = "".join(traceback.format_exception(error))
        if isinstance(error, PegError):
            return ("error", PegError(str(error)), details)
        return ("error", RuntimeError(f"{type(error).__name__}: {error}"), details)


class _JobThreads:
    """Daemon threads kept for the next job once theirs ends.

    `Thread.start` waits until the new thread runs, which on a busy machine
    costs the UI thread milliseconds (a take saved, the next one started);
    handing a job to an idle thread is one queue put.
    """

    def __init__(self) -> None:
        self._idle: queue.SimpleQueue[queue.SimpleQueue] = queue.SimpleQueue()

    def run(self, work: Callable[[], None]) -> None:
        try:
            inbox = self._idle.get_nowait()
        except queue.Empty:
            inbox = queue.SimpleQueue()
            threading.Thread(target=self._serve, args=(inbox,), name="job", daemon=True).start()
        inbox.put(work)

    def _serve(self, inbox: queue.SimpleQueue) -> None:
        while True:
            inbox.get()()
            self._idle.put(inbox)


_JOB_THREADS = _JobThreads()


class _ThreadJob(Job):
    def __init__(self, name: str, doing: str, fn: Callable[..., Any], args: tuple, kwargs: dict):
        super().__init__(name, doing)
        progress = JobProgress(self._inbox.put, self._cancel.is_set)
        self._ended = threading.Event()

        def work() -> None:
            try:
                self._inbox.put(_outcome(fn, args, kwargs, progress))
            finally:
                self._ended.set()

        _JOB_THREADS.run(work)

    def stop(self) -> None:
        """Wait briefly for the job: native code (matplotlib) must not be cut off at exit."""
        self._ended.wait(THREAD_JOIN_S)


def _worker_main(imports, inbox, outbox, cancel_event, ready) -> None:
    """Entry point of a worker process: one compute thread (the UI needs the other core),
    `imports` loaded, then the one job it is sent run; it ends with the studio."""
    die_with_parent()
    use_one_compute_thread()  # before torch is imported: it reads the variables then
    for module in imports:
        try:
            importlib.import_module(module)
        except Exception:  # the job imports it again and reports what is missing
            _log.debug("worker: could not import %s ahead of its job", module, exc_info=True)
    ready.set()
    fn, args, kwargs = inbox.get()
    progress = JobProgress(outbox.put, cancel_event.is_set)
    outbox.put(_outcome(fn, args, kwargs, progress))


class WorkerProcess:
    """A spawned process that runs one job, started before the job when the studio can.

    Started ahead (`JobRunner.keep_worker_warm`), it spawns and imports what the job will
    need (torch and stable-baselines3 for PPO, seconds of CPU) while the person is still
    choosing; the job sent to it then starts at once. Each job gets a fresh process, so
    nothing one job leaves behind (memory, threads, module state) reaches the next.
    """

    def __init__(self, imports: tuple[str, ...] = ()) -> None:
        context = multiprocessing.get_context("spawn")
        self.imports = imports
        self._inbox = context.Queue()
        self.outbox = context.Queue()
        self.cancel_event = context.Event()
        self._ready = context.Event()
        self.process = context.Process(
            target=_worker_main,
            args=(imports, self._inbox, self.outbox, self.cancel_event, self._ready),
            name="peg-studio-worker",
            daemon=True,
        )
        self.process.start()

    @property
    def alive(self) -> bool:
        return self.process.is_alive()

    @property
    def warm(self) -> bool:
        """Started and its imports done: a job sent now starts at once."""
        return self._ready.is_set() and self.alive

    def run(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        """Send the worker its job (picklable: a module-level function, paths, numbers)."""
        self._inbox.put((fn, args, kwargs))

    def stop(self) -> None:
        """End the worker now."""
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(1.0)


class _ProcessJob(Job):
    def __init__(
        self,
        name: str,
        doing: str,
        worker: WorkerProcess,
        fn: Callable[..., Any],
        args: tuple,
        kwargs: dict,
    ):
        super().__init__(name, doing)
        self.worker = worker
        self._cancelled_at: float | None = None
        worker.run(fn, args, kwargs)

    def cancel(self) -> None:
        super().cancel()
        self.worker.cancel_event.set()
        self._cancelled_at = time.monotonic()

    def poll(self) -> None:
        outbox, process = self.worker.outbox, self.worker.process
        while True:
            try:
                self._inbox.put(outbox.get_nowait())
            except queue.Empty:
                break
        super().poll()
        if self.running and not process.is_alive():
            process.join(0.1)
            try:  # a message may still be in the pipe after the process ended
                self._inbox.put(outbox.get(timeout=0.5))
                super().poll()
            except queue.Empty:
                self._apply(
                    (
                        "error",
                        RuntimeError(f"the worker process stopped (exit code {process.exitcode})"),
                        "",
                    )
                )
        elif (
            self.running
            and self._cancelled_at is not None
            and time.monotonic() - self._cancelled_at > CANCEL_GRACE_S
        ):
            _log.warning(
                "job %s ignored Cancel for %.0f s; terminating it", self.name, CANCEL_GRACE_S
            )
            self.worker.stop()
            self._apply(("cancelled",))

    def stop(self) -> None:
        """End the worker now (the studio is closing)."""
        self.worker.stop()


class JobRunner:
    """Starts jobs and polls them; the app owns one and polls it every frame."""

    def __init__(self) -> None:
        self.jobs: list[Job] = []
        self.spare: WorkerProcess | None = None
        """The worker started ahead for the next process job (`keep_worker_warm`)."""
        self._warm_imports: tuple[str, ...] | None = None

    def start_thread(self, name: str, doing: str, fn: Callable[..., Any], *args, **kwargs) -> Job:
        """Run `fn(*args, progress=..., **kwargs)` in a daemon thread."""
        return self._track(_ThreadJob(name, doing, fn, args, kwargs))

    def start_process(self, name: str, doing: str, fn: Callable[..., Any], *args, **kwargs) -> Job:
        """Run `fn(*args, progress=..., **kwargs)` in a worker process: the spare one if
        there is one (`keep_worker_warm`), else one spawned now.

        `fn` and its arguments must be picklable (a module-level function, paths, numbers).
        """
        worker, self.spare = self.spare, None
        if worker is None or not worker.alive:
            worker = WorkerProcess()
        return self._track(_ProcessJob(name, doing, worker, fn, args, kwargs))

    def keep_worker_warm(self, imports: tuple[str, ...] | None) -> None:
        """Keep one worker process started, with `imports` imported, for the next process
        job, and start another once that job has ended; None: no more (the spare ends).

        A spare is started only while no process job runs (the job keeps its core)."""
        if self.spare is not None and imports != self.spare.imports:
            self.spare.stop()
            self.spare = None
        self._warm_imports = imports
        self._start_spare()

    def _start_spare(self) -> None:
        if self.spare is not None and not self.spare.alive:
            _log.warning(
                "the spare worker process ended (exit code %s)", self.spare.process.exitcode
            )
            self.spare = None
            self._warm_imports = None  # jobs spawn their own workers, which report why
        if (
            self._warm_imports is None
            or self.spare is not None
            or any(isinstance(job, _ProcessJob) and job.running for job in self.jobs)
        ):
            return
        self.spare = WorkerProcess(self._warm_imports)

    def _track(self, job: Job) -> Job:
        self.jobs.append(job)
        return job

    @property
    def busy(self) -> bool:
        return any(job.running for job in self.jobs)

    def poll(self) -> None:
        for job in self.jobs:
            job.poll()
        self.jobs = [job for job in self.jobs if job.running]
        self._start_spare()

    def shutdown(self) -> None:
        """Cancel everything still running; stop worker processes, the spare one too."""
        for job in self.jobs:
            job.cancel()
        for job in self.jobs:
            job.stop()
        self.jobs.clear()
        self.keep_worker_warm(None)
