"""End to end: CAN frames on a virtual bus -> CanSource -> car controller -> env -> session file.

The session's actions must be exactly the env actions of the controls that were sent.
"""

import threading
import time
import uuid

import can
import cantools
import numpy as np
from can_helpers import rig_file

from peg_studio.cli import main
from peg_studio.input import open_source
from peg_studio.paths import DEVICES_DIR
from peg_studio.session import SESSION_SUFFIX, SessionRecorder, read_session
from peg_studio.tasks import load_task
from peg_studio.worlds.car.env import CarEnv

DATABASE = cantools.database.load_file(str(DEVICES_DIR / "example-vehicle.dbc"))
#: (steering angle deg, throttle %, brake %, DBC gear: 3 D, 1 R) held for PHASE_S each.
PHASES = [(0.0, 50.0, 0.0, 3), (-90.0, 80.0, 0.0, 3), (135.0, 20.0, 0.0, 3), (45.0, 10.0, 60.0, 1)]
PHASE_S = 0.3


def controls_of(angle, throttle, brake, gear):
    """The ControlState fields the example DBC config maps these physical values to."""
    return (angle / 450.0, throttle / 100.0, brake / 100.0, -1 if gear == 1 else 1)


def phase_frames(angle, throttle, brake, gear):
    return [
        can.Message(arbitration_id=m.frame_id, data=m.encode(values), is_extended_id=False)
        for m, values in (
            (
                DATABASE.get_message_by_name("STEERING"),
                {"SteeringAngle": angle, "SteeringRate": 0, "SteeringCounter": 0},
            ),
            (
                DATABASE.get_message_by_name("PEDALS"),
                {"Throttle": throttle, "Brake": brake, "PedalsCounter": 0},
            ),
            (DATABASE.get_message_by_name("GEAR"), {"Gear": gear}),
        )
    ]


def can_config(tmp_path, channel):
    """The bundled DBC example on a virtual channel of our own, ending 250 ms after the bus
    falls silent."""
    return rig_file(tmp_path, channel=channel, extra="finish_after_ms = 250")


def send_phases(channel, finished, delay_s=0.0):
    time.sleep(delay_s)
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        for phase in PHASES:
            frames = phase_frames(*phase)
            deadline = time.monotonic() + PHASE_S
            while time.monotonic() < deadline:
                for frame in frames:
                    bus.send(frame)
                time.sleep(0.01)
        finished.set()
    finally:
        bus.shutdown()


def test_recording_from_the_can_source_matches_what_was_sent(tmp_path):
    channel = f"peg-rec-{uuid.uuid4().hex[:8]}"
    task = load_task("car-2d")
    env = task.make_env(seed=1)
    source = open_source(f"can:{can_config(tmp_path, channel)}", task=task, env=env)
    recorder = SessionRecorder.create(
        tmp_path / "sessions", task=task, env=env, seed=1, operator="rig", input_device=source.name
    )
    source.reset(recorder.last_observation, recorder.last_info)
    done = threading.Event()
    sender = threading.Thread(target=send_phases, args=(channel, done), daemon=True)
    sender.start()
    try:
        while (
            frame := source.next_frame(recorder.last_observation, recorder.last_info)
        ) is not None:
            _, _, terminated, truncated, _ = recorder.step(frame.action, raw=frame.raw)
            assert not (terminated or truncated)
            assert recorder.steps < 100, "the source never finished"
        session = recorder.close()
    finally:
        source.close()
        sender.join(timeout=5)
    assert done.is_set()
    session = read_session(session.path)
    assert session.input_device == "can:rig.toml"
    # paced at the car's 10 Hz control rate: 1.2 s of frames + 0.25 s of silence; a tick
    # never comes before its time (the first step may be written a little after its tick)
    assert 8 <= session.steps <= 20
    assert session.host_time[-1] - session.host_time[0] >= (session.steps - 2) * source.seconds
    assert recorded_phases(session) == [controls_of(*phase) for phase in PHASES]
    assert all(raw["bus_timestamp"] for raw in session.raw if not raw["stale"])
    host = [raw["host_monotonic_ns"] for raw in session.raw]
    assert host == sorted(host)


def recorded_phases(session):
    """The sent phases in the order the session recorded them, checking every step's action."""
    expected = [controls_of(*phase) for phase in PHASES]
    seen = []
    for action, raw in zip(session.actions, session.raw, strict=True):
        if raw["stale"]:
            controls = (0.0, 0.0, 0.0, 1)  # neutral before the first frames / after silence
        else:
            decoded = raw["can"]
            gear = -1 if decoded["gear"] == 1 else 1  # raw 1 is the DBC's "R"
            steering = decoded["steering"] / 450  # degrees; the locks are at +-450
            controls = (steering, decoded["throttle"], decoded["brake"], gear)
            match = [c for c in expected if np.allclose(c, controls)]
            assert match, f"recorded controls {controls} were never sent"
            if not seen or seen[-1] != match[0]:
                seen.append(match[0])
        np.testing.assert_allclose(action, CarEnv.action_from_controls(*controls), atol=1e-6)
    return seen


def write_phase_log(path):
    """The phases as a rig would have logged them: frames every 10 ms, written by can.Logger."""
    with can.Logger(str(path)) as logger:
        t = 100.0
        for phase in PHASES:
            for _ in range(round(PHASE_S / 0.01)):
                for frame in phase_frames(*phase):
                    frame.timestamp = t
                    logger.on_message_received(frame)
                t += 0.01
    return path


def test_record_command_driven_by_a_replayed_can_log(tmp_path, capsys):
    channel = f"peg-cli-{uuid.uuid4().hex[:8]}"
    config = can_config(tmp_path, channel)
    log = write_phase_log(tmp_path / "drive.asc")
    replay_codes = []

    def replay():
        time.sleep(0.3)  # the record command opens the bus itself: let it start listening
        replay_codes.append(
            main(["can-replay", str(log), "--interface", "virtual", "--channel", channel])
        )

    replayer = threading.Thread(target=replay, daemon=True)
    replayer.start()
    code = main(
        ["record", "--task", "car-2d", "--input", f"can:{config}", "--out", str(tmp_path / "out")]
    )
    replayer.join(timeout=5)
    assert code == 0 and replay_codes == [0]
    out = capsys.readouterr().out.splitlines()
    session = read_session(next(line for line in out if line.endswith(SESSION_SUFFIX)))
    assert session.input_device == "can:rig.toml" and session.outcome == "stopped"
    phases = recorded_phases(session)
    expected = [controls_of(*phase) for phase in PHASES]
    # a slow start-up may miss the first phase; all later ones are recorded in order
    assert len(phases) >= len(PHASES) - 1 and phases == expected[len(expected) - len(phases) :]
