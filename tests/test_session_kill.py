"""SIGKILL the recorder at random moments: every committed step is read back, none lost."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time

import numpy as np

from peg_studio.session import iter_session_paths, read_session, recover_session

RUNS = 20

CHILD = r"""
import sys
from peg_studio.session import SessionWriter

def values(step):
    return {"x": step * 0.5, "y": -float(step), "z": 1.0 / (step + 1)}

writer = SessionWriter.create(
    sys.argv[1], task_name="kill", task_file_hash="", env_id="test", env_config={}, seed=0,
    map=None, params={}, operator="tester", input_device="script", dt=0.1,
    action_space={"dtype": "float64", "shape": [2]},
    observation_space={"dtype": "int64", "shape": []},
    observation=0, signals=values(0),
)
print("ready", flush=True)
step = 1
while True:
    if step % 37 == 0:
        writer.pause()
        writer.resume()
    writer.write_step(sim_time=step * 0.1, action=[step * 0.25, -1.0], raw={"axis": step},
                      reward=1.0, observation=step, signals=values(step))
    print(step, flush=True)
    step += 1
"""


def _run_and_kill(folder, rng) -> int:
    """Start a recorder, kill it after a random number of committed steps or delay; return it."""
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(folder)], stdout=subprocess.PIPE, text=True
    )
    assert child.stdout.readline() == "ready\n"
    committed = 0
    by_steps = rng.random() < 0.5
    target, deadline = int(rng.integers(0, 150)), time.monotonic() + rng.uniform(0.0, 0.05)
    while (committed < target) if by_steps else (time.monotonic() < deadline):
        if select.select([child.stdout], [], [], 1.0)[0]:
            committed = int(child.stdout.readline())
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    child.stdout.close()
    return committed


def test_every_committed_step_survives_sigkill(tmp_path):
    rng = np.random.default_rng(20261212)
    for run in range(RUNS):
        folder = tmp_path / str(run)
        committed = _run_and_kill(folder, rng)
        (path,) = list(iter_session_paths([folder]))
        session = read_session(path)
        assert session.truncated and session.outcome == "recovered"
        assert session.steps >= committed
        steps = np.arange(session.steps + 1)
        assert np.array_equal(session.signals["x"], steps * 0.5)
        assert np.array_equal(session.signals["y"], -steps.astype(float))
        assert np.array_equal(session.signals["z"], 1.0 / (steps + 1))
        assert np.array_equal(session.observations, steps)
        assert np.array_equal(session.actions[:, 0], steps[1:] * 0.25)
        assert [raw["axis"] for raw in session.raw] == list(steps[1:])
        recovered = recover_session(path)
        assert recovered.steps == session.steps and recovered.outcome == "recovered"
        assert not recovered.truncated
        assert [pause.step for pause in session.pauses] == [
            n for n in range(37, session.steps + 2, 37)
        ][: len(session.pauses)]
