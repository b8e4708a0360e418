"""The process's compute threads, set by whoever owns the process, never by library code.

Training runs on one thread: its results do not depend on the core count, and on a
two-core machine the other core stays free for the UI or a second job. The CLI's training
commands and the studio's worker processes call `use_one_compute_thread` first; the library
functions they call (`fit_car_reward`, `train_ppo`, ...) leave the thread count alone.
"""

from __future__ import annotations

import os
import sys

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
