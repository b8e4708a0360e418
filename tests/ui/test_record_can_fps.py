"""The Record scene keeps its frame rate with a CAN source: the source never sleeps in the UI
thread, and a bus flooded with frames does not slow the window; `--replay LOG` in the studio."""

import threading
import time

import can
import pytest
from can_helpers import frames, rig_file, virtual_channel, write_log

from peg_studio.ui.app import App, StudioContext
from peg_studio.ui.record import RecordScene

MIN_FPS = 58
FLOOD_FPS = 3000


class Flood(threading.Thread):
    """The example rig's frames at FLOOD_FPS on a virtual channel, steering moving."""

    def __init__(self, channel):
        super().__init__(daemon=True)
        self.channel, self.halt, self.sent = channel, threading.Event(), 0

    def run(self):
        bus = can.Bus(interface="virtual", channel=self.channel)
        started = time.monotonic()
        while not self.halt.is_set():
            for frame in frames(90.0 * ((self.sent // 3000) % 3 - 1), 40.0, 0.0):
                bus.send(frame)
                self.sent += 1
            wait = started + self.sent / FLOOD_FPS - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        bus.shutdown()


def record_app(tmp_path, input_spec, **context):
    studio = StudioContext(
        task_name="car-2d",
        sessions_dir=tmp_path / "sessions",
        input_spec=input_spec,
        operator="rig",
        **context,
    )
    return App(studio, RecordScene(), headless=False)  # the real clock, paced at 60 fps


class Hiccup:
    """One frame held up for 0.3 s (another program had the CPU): the loop then runs the
    steps it owes, several in one frame; a source that waited for its tick slept there."""

    def __init__(self, frame):
        self.frames_left = frame

    def __call__(self, app):
        self.frames_left -= 1
        if self.frames_left == 0:
            until = time.perf_counter() + 0.3
            while time.perf_counter() < until:
                pass


def timed_frames(app):
    """The UI thread's CPU seconds in each `app.frame` from now on: its work, which another
    process on a loaded machine cannot inflate (the wall clock it can)."""
    spent = []
    frame = app.frame

    def timed(elapsed):
        started = time.thread_time()
        frame(elapsed)
        spent.append(time.thread_time() - started)

    app.frame = timed
    return spent


def test_record_keeps_its_frame_rate_with_a_flooded_can_bus(tmp_path, monkeypatch):
    """With a CAN bus at FLOOD_FPS frames/s, a frame's work (events, steps, drawing) fits in
    1/58 s and the UI thread never sleeps (the 60 fps cap is the loop's only wait)."""
    channel = virtual_channel()
    rig = rig_file(tmp_path, channel=channel)
    flood = Flood(channel)
    flood.start()
    app = record_app(tmp_path, f"can:{rig}")
    ui_thread, sleeps, sleep = threading.current_thread(), [], time.sleep

    def watched_sleep(seconds):
        if threading.current_thread() is ui_thread:
            sleeps.append(seconds)
        sleep(seconds)

    try:
        app.run(max_frames=30)  # warm up: fonts, the first take's file
        spent = timed_frames(app)
        app.frame_before.append(Hiccup(frame=10))
        monkeypatch.setattr(time, "sleep", watched_sleep)
        started, cpu = time.perf_counter(), time.process_time()
        app.run(max_frames=120)
        elapsed = time.perf_counter() - started
        monkeypatch.undo()
        steps = app.stack.top.recording.steps
    finally:
        monkeypatch.undo()
        app.close()
        flood.halt.set()
        flood.join(timeout=2)
    capacity = len(spent) / sum(spent)
    print(
        f"Record, CAN bus at {FLOOD_FPS} frames/s: {120 / elapsed:.1f} fps shown (capped at "
        f"60; the machine's load sets the rest), {capacity:.0f} fps of UI-thread work; "
        f"process CPU {time.process_time() - cpu:.2f} s in {elapsed:.2f} s"
    )
    assert sleeps == []
    assert capacity >= MIN_FPS
    assert flood.sent > FLOOD_FPS * elapsed * 0.5  # the bus was busy all along
    assert steps >= 12  # 2 s at the car's 10 Hz: the take recorded the whole time


def test_the_studio_replays_a_can_log_into_record(tmp_path):
    messages = []
    for tick in range(300):  # 3 s of driving
        for frame in frames(180.0, 60.0, 0.0, counter=tick % 256):
            frame.timestamp = 50.0 + tick * 0.01
            messages.append(frame)
    log = write_log(tmp_path / "drive.blf", messages)
    rig = rig_file(tmp_path, channel="not-used")
    # The replay's frames must map to the take's steps even when a loaded machine delays the
    # replay thread past the 200 ms staleness (the stale-neutral rule has tests of its own).
    rig.write_text(rig.read_text().replace("staleness_ms = 200 ", "staleness_ms = 5000 "))
    app = record_app(tmp_path, f"can:{rig}", can_replay=log)
    try:
        scene = app.stack.top
        assert scene.source.player is not None
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and scene.recording.last_end is None:
            app.run(max_frames=6)
        end = scene.recording.last_end
    finally:
        app.close()
    assert end is not None and end.ended_by == "input"  # the take ended with the log
    session = end.session
    assert session.steps >= 5
    steering = [float(action[1]) for action in session.actions]
    assert steering[:-3] == pytest.approx([0.4] * (len(steering) - 3))  # 180 of 450 deg
    assert session.path.with_name(session.header["raw_log"]).is_file()
