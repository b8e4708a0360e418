"""Jobs off the UI thread: progress, live points, results, cancel, failures (thread and process)."""

import threading
import time

from peg_studio.errors import ConfigError
from peg_studio.progress import report
from peg_studio.ui.jobs import JobRunner, JobState


def counting(n, *, progress, gate=None):
    for i in range(n):
        if gate is not None:
            gate.wait(5)
        report(progress, i + 1, n, f"item {i + 1}")
        progress.point(i, i * i)
    return n * 10


def failing(*, progress):
    raise ConfigError("the task file has no specs; add a [[specs]] table")


def crashing(*, progress):
    return 1 / 0


def test_thread_job_reports_progress_points_and_result():
    runner = JobRunner()
    job = runner.start_thread("count", "counting", counting, 5)
    job.wait(10)
    assert job.state is JobState.DONE
    assert job.result == 50
    assert (job.done, job.total, job.message) == (5, 5, "done")
    assert job.points[-1] == (4.0, 16.0)
    runner.poll()
    assert not runner.busy


def test_cancel_stops_a_thread_job_at_its_next_report():
    runner = JobRunner()
    gate = threading.Event()
    job = runner.start_thread("count", "counting", counting, 1000, gate=gate)
    job.cancel()
    gate.set()
    job.wait(10)
    assert job.state is JobState.CANCELLED
    assert job.done <= 1


def test_failures_become_messages_with_the_log_path(tmp_path):
    runner = JobRunner()
    known = runner.start_thread("bad", "learning the graph", failing)
    unknown = runner.start_thread("crash", "scoring", crashing)
    known.wait(10)
    unknown.wait(10)
    assert known.state is JobState.FAILED
    assert "no specs" in known.failure.what
    assert known.failure.title == "Could not finish learning the graph"
    assert "ZeroDivisionError" in unknown.failure.what
    assert "while scoring" in unknown.failure.title


def test_process_job_runs_in_a_worker_and_can_be_cancelled():
    runner = JobRunner()
    job = runner.start_process("count", "counting", counting, 3)
    job.wait(60)
    assert job.state is JobState.DONE, job.failure
    assert job.result == 30
    assert job.points == [(0.0, 0.0), (1.0, 1.0), (2.0, 4.0)]
    slow = runner.start_process("count", "counting", counting, 10**9)
    while slow.running and slow.done == 0:
        slow.wait(0.05)
    slow.cancel()
    slow.wait(30)
    assert slow.state is JobState.CANCELLED
    runner.shutdown()


def thread_id(gate=None, *, progress):
    if gate is not None:
        gate.wait(5)
    return threading.get_ident()


def test_a_finished_jobs_thread_runs_the_next_job_and_busy_ones_are_not_waited_for():
    """Starting a thread costs the UI thread milliseconds; an idle one is reused."""
    runner = JobRunner()
    first = runner.start_thread("first", "testing", thread_id)
    first.wait(10)
    time.sleep(0.2)  # the thread goes back to the idle ones after posting its result
    existing = {thread.ident for thread in threading.enumerate()}
    assert first.result in existing
    second = runner.start_thread("second", "testing", thread_id)
    second.wait(10)
    assert second.result in existing
    gate = threading.Event()
    blocked = runner.start_thread("blocked", "testing", thread_id, gate)
    free = runner.start_thread("free", "testing", thread_id)
    free.wait(10)
    assert free.state is JobState.DONE and blocked.running  # a new thread, not a queue
    gate.set()
    blocked.wait(10)
    assert blocked.result != free.result
    runner.shutdown()


def worker_pid(*, progress):
    import os

    return os.getpid()


def _until(condition, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def test_a_warm_worker_takes_the_next_process_job_and_another_is_warmed_after_it():
    runner = JobRunner()
    runner.keep_worker_warm(("json",))
    spare = runner.spare
    _until(lambda: spare.warm)
    job = runner.start_process("pid", "testing", worker_pid)
    assert job.worker is spare and runner.spare is None
    runner.poll()
    assert runner.spare is None  # no second process beside a running job
    job.wait(60)
    assert job.state is JobState.DONE and job.result == spare.process.pid
    runner.poll()
    assert runner.spare is not None and runner.spare is not spare
    _until(lambda: not spare.alive)  # one job per process
    slow = runner.start_process("count", "counting", counting, 10**9)
    second = slow.worker
    while slow.running and slow.done == 0:
        slow.wait(0.05)
    slow.cancel()
    slow.wait(30)
    assert slow.state is JobState.CANCELLED
    _until(lambda: not second.alive)  # Cancel ends the worker
    runner.poll()
    third = runner.spare
    assert third is not None and third is not second
    _until(lambda: third.warm)
    runner.keep_worker_warm(None)  # the screen that trains was left
    assert runner.spare is None and not third.alive
    runner.poll()
    assert runner.spare is None


def test_shutdown_ends_the_spare_worker():
    runner = JobRunner()
    runner.keep_worker_warm(())
    spare = runner.spare
    runner.shutdown()
    assert not spare.alive and runner.spare is None
