"""Independent units of work (session files, seeds, settings) run here, in a local process
pool, or as Dask tasks on a cluster, with the same results in the same order.

A command that has such units adds `peg_studio.commands.add_scaleout_arguments` to its
parser (`--workers N`, `--scheduler ADDRESS`, `--cluster local:N`), builds a `ScaleOut`
with `scaleout_from_args(args)` and hands its units to `run_units`. Without `--scheduler`
and `--cluster` nothing changes: one process, or the local pool of `--workers`. A world's
multi-seed experiment (highway, robot) does the same::

    from peg_studio.scaleout import run_units

    def one_seed(seed: int, timesteps: int) -> dict:  # module level: it is pickled
        ...

    results = run_units(one_seed, [(seed, timesteps) for seed in seeds], scaleout,
                        progress=progress, describe=lambda unit: f"seed {unit[0]}")

What goes to a worker: the unit function by reference (its module must import there) and
each unit's arguments pickled; what comes back: its pickled result. The package, its
dependencies and every file a unit reads (sessions, task files) must be on the workers'
disks at the same paths (docs/scale-out.md). A unit must be a pure function of its
arguments (seeded): then a unit retried after its worker died gives the same result, and
the results are identical to a local run's.
"""

from __future__ import annotations

import multiprocessing
import threading
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from peg_studio.compute import die_with_parent, stop_workers
from peg_studio.errors import ConfigError, DependencyError, PegError
from peg_studio.progress import ProgressCallback, report

__all__ = [
    "ASSUMED_CLUSTER_WORKERS",
    "CONNECT_TIMEOUT_S",
    "DASK_EXTRA",
    "POOL_ATTEMPTS",
    "TASK_RETRIES",
    "ScaleOut",
    "WorkerLostError",
    "pool_context",
    "run_units",
]

Result = TypeVar("Result")

DASK_EXTRA = "pip install 'peg-studio[dask]'"
"""What installs Dask distributed, the engine behind `--scheduler` and `--cluster`."""

TASK_RETRIES = 2
"""Times Dask reruns a unit that raised (a worker that died is handled by the scheduler:
its units are rerun elsewhere, up to `distributed.scheduler.allowed-failures` times)."""

CONNECT_TIMEOUT_S = 10
"""How long to try reaching a `--scheduler` before saying it cannot be reached."""

ASSUMED_CLUSTER_WORKERS = 16
"""Workers a `--scheduler` cluster is taken to have when work is cut into units."""


class WorkerLostError(PegError):
    """Units whose local worker process died in every try, with no stand-in result."""


@dataclass(frozen=True)
class ScaleOut:
    """Where units run: `workers` local processes (1: this process), or Dask: the cluster at
    `scheduler` (an address such as tcp://head:8786) or a LocalCluster of `cluster` workers."""

    workers: int = 1
    scheduler: str | None = None
    cluster: int | None = None

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ConfigError(f"workers must be at least 1, got {self.workers}")
        if self.scheduler is not None and self.cluster is not None:
            raise ConfigError("give --scheduler or --cluster, not both")
        if self.cluster is not None and self.cluster < 1:
            raise ConfigError(f"a local cluster needs at least 1 worker, got {self.cluster}")

    @property
    def on_dask(self) -> bool:
        return self.scheduler is not None or self.cluster is not None

    @property
    def parallelism(self) -> int:
        """How many units can run at once, to size them: a remote cluster's is not known
        before connecting, so `ASSUMED_CLUSTER_WORKERS`."""
        if self.scheduler is not None:
            return ASSUMED_CLUSTER_WORKERS
        return self.cluster if self.cluster is not None else self.workers

    @property
    def parallel(self) -> bool:
        """Whether units leave this process."""
        return self.on_dask or self.workers > 1


def pool_context() -> multiprocessing.context.BaseContext:
    """fork starts workers fastest, but is unsafe once threads exist (the studio): spawn then."""
    if "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def run_units(
    function: Callable[..., Result],
    units: Sequence[tuple[Any, ...]],
    scaleout: ScaleOut = ScaleOut(),
    *,
    progress: ProgressCallback | None = None,
    describe: Callable[[tuple[Any, ...]], str] = lambda unit: "",
    done_of: Callable[[tuple[Any, ...]], int] = lambda unit: 1,
    total: int | None = None,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
    lost: Callable[[tuple[Any, ...]], Result] | None = None,
) -> list[Result]:
    """`[function(*unit) for unit in units]`, run where `scaleout` says; results in unit order.

    Progress is reported as units finish (in any order): `done_of(unit)` is how much of
    `total` (default: the number of units) a unit is, `describe(unit)` the message.
    `initializer(*initargs)` runs once in every worker process first (and once here when
    the units run in this process), for state the units share (loaded task files).
    An exception from a unit is raised here once the other units are stopped. A single
    unit of a local pool runs here; on Dask every unit goes to the cluster (it was asked
    for: its workers may be where the data and the cores are).

    A local worker that dies (killed, out of memory) breaks its pool: the units it had not
    finished run again in a new pool, and a unit still unfinished after `POOL_ATTEMPTS`
    pools gets `lost(unit)` as its result (WorkerLostError without `lost`); the other
    units' results stand. Local workers die with this process, and an interrupt stops
    them (`compute.die_with_parent`, `compute.stop_workers`).
    """
    total = len(units) if total is None else total
    finished: list[Any] = [None] * len(units)
    done = 0

    def settle(index: int, result: Any) -> None:
        nonlocal done
        finished[index] = result
        done += done_of(units[index])
        report(progress, done, total, describe(units[index]))

    if not units:
        return finished
    if not scaleout.parallel or (len(units) == 1 and not scaleout.on_dask):
        if initializer is not None:
            initializer(*initargs)
        for index, unit in enumerate(units):
            settle(index, function(*unit))
        return finished
    remaining = list(range(len(units)))
    for _ in range(POOL_ATTEMPTS):
        broken = _run_in_executor(
            function, units, remaining, scaleout, initializer, initargs, settle
        )
        if not broken:
            return finished
        remaining = broken
    if lost is None:
        raise WorkerLostError(
            f"{len(remaining)} unit(s) lost their worker process in each of {POOL_ATTEMPTS} "
            "tries (killed, or out of memory); run with --workers 1 to see why"
        )
    for index in remaining:
        settle(index, lost(units[index]))
    return finished


POOL_ATTEMPTS = 3
"""Local pools a run may lose to a dead worker before its unfinished units count as lost."""


def _run_in_executor(
    function: Callable[..., Any],
    units: Sequence[tuple[Any, ...]],
    indices: list[int],
    scaleout: ScaleOut,
    initializer: Callable[..., None] | None,
    initargs: tuple[Any, ...],
    settle: Callable[[int, Any], None],
) -> list[int]:
    """Run the units at `indices`, settling each as it finishes; the indices whose local
    worker died (its pool broke) are returned unsettled."""
    broken: list[int] = []
    with _executor(scaleout, initializer, initargs) as submit:
        pending = {submit(function, units[index]): index for index in indices}
        try:
            while pending:
                complete, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for future in complete:
                    index = pending.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken.append(index)
                        continue
                    settle(index, result)
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    return sorted(broken)


Submit = Callable[[Callable[..., Any], tuple[Any, ...]], "Future[Any]"]


@contextmanager
def _executor(
    scaleout: ScaleOut, initializer: Callable[..., None] | None, initargs: tuple[Any, ...]
) -> Iterator[Submit]:
    if not scaleout.on_dask:
        with ProcessPoolExecutor(
            max_workers=scaleout.workers,
            mp_context=pool_context(),
            initializer=_start_local_worker,
            initargs=(initializer, initargs),
        ) as pool:
            try:
                yield lambda function, unit: pool.submit(function, *unit)
            except BaseException:
                stop_workers(pool)
                raise
        return
    token = uuid.uuid4().hex
    with _dask_client(scaleout) as client:

        def submit(function: Callable[..., Any], unit: tuple[Any, ...]) -> Future[Any]:
            task = client.submit(
                _initialized_call,
                token,
                initializer,
                initargs,
                function,
                unit,
                pure=False,
                retries=TASK_RETRIES,
            )
            return _as_concurrent_future(task)

        yield submit


def _start_local_worker(initializer: Callable[..., None] | None, initargs: tuple[Any, ...]) -> None:
    """A local pool worker: bound to this process's lifetime, then the run's initializer."""
    die_with_parent()
    if initializer is not None:
        initializer(*initargs)


_initialized: set[str] = set()
"""The runs whose initializer has run in this (worker) process."""


def _initialized_call(
    token: str,
    initializer: Callable[..., None] | None,
    initargs: tuple[Any, ...],
    function: Callable[..., Any],
    unit: tuple[Any, ...],
) -> Any:
    """A unit on a Dask worker, after its run's initializer (once per worker process, also
    in a worker started to replace one that died)."""
    if initializer is not None and token not in _initialized:
        initializer(*initargs)
        _initialized.add(token)
    return function(*unit)


@contextmanager
def _dask_client(scaleout: ScaleOut) -> Iterator[Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise DependencyError(
            f"--scheduler and --cluster need Dask distributed: {DASK_EXTRA}"
        ) from None
    if scaleout.scheduler is not None:
        try:
            client = Client(scaleout.scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as error:
            raise ConfigError(
                f"cannot reach the Dask scheduler at {scaleout.scheduler}: {error}; "
                "check the address (tcp://HOST:8786) and that the scheduler runs"
            ) from None
        with client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=scaleout.cluster,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _as_concurrent_future(dask_future: Any) -> Future[Any]:
    """A Dask future as a `concurrent.futures.Future`, so both executors are waited on alike."""
    future: Future[Any] = Future()

    def settle(finished: Any) -> None:
        if future.cancelled():
            return
        try:
            future.set_result(finished.result())
        except BaseException as error:
            future.set_exception(error)

    dask_future.add_done_callback(settle)
    return future
