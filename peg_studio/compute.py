"""The process's compute resources: its threads, and the lifetime of its worker processes.

Training runs on one thread: its results do not depend on the core count, and on a
two-core machine the other core stays free for the UI or a second job. The CLI's training
commands and the studio's worker processes call `use_one_compute_thread` first; the library
functions they call (`fit_car_reward`, `train_ppo`, ...) leave the thread count alone.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor

THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def use_one_compute_thread() -> None:
    """One thread for OpenMP, MKL, OpenBLAS and torch, in this process and its children.

    The environment variables reach libraries loaded later (torch reads them on import), so
    torch is not imported here for a process that never needs it; one already loaded is set.
    """
    for variable in THREAD_VARIABLES:
        os.environ[variable] = "1"
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


PARENT_WATCH_S = 0.5
"""How often a worker checks that its parent is alive where the kernel cannot tell it."""
_PR_SET_PDEATHSIG = 1
"""prctl(2)'s option: the signal the kernel sends this process when its parent dies."""


def die_with_parent() -> None:
    """Make this pool worker end when the process that started it ends, however it ends.

    A worker's parent may be killed (SIGKILL, a closed terminal's SIGHUP): its workers must
    not run on, holding a pipe open. On Linux the kernel kills the worker (prctl
    PR_SET_PDEATHSIG, SIGKILL: immediate, even when the worker is busy in numpy); elsewhere
    a daemon thread checks every `PARENT_WATCH_S` that the parent is still there. The
    signals that stop the parent stop a worker outright (it inherits the parent's
    handlers when forked, which would raise inside the task and keep it running), and
    Ctrl+C is left to the parent, which stops its workers itself.
    """
    parent = os.getppid()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "SIGHUP"):
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if not _kernel_kills_on_parent_death():
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the parent died before the kernel was told
        os._exit(1)


def _kernel_kills_on_parent_death() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0)
    except (OSError, AttributeError):
        return False


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_WATCH_S)
    os._exit(1)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """End a process pool now: queued work cancelled, running workers terminated (a worker
    busy with a long file would otherwise keep the interrupted parent waiting for it)."""
    processes = list((pool._processes or {}).values())  # the executor's own record of them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join()
