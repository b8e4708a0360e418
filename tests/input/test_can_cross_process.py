"""CAN as a person runs it: `can-replay` in one process driving `record` or `can-monitor` in
another over udp_multicast, `record --replay LOG` in one process, the raw frame log beside the
session (checked by `check`), stale-neutral stretches, and a dead input."""

import itertools
import subprocess
import sys
import time

import can
import pytest
from can_helpers import (
    DBC_CONFIG,
    frames,
    free_udp_port,
    rig_file,
    virtual_channel,
    write_log,
)

from peg_studio.cli import main
from peg_studio.input import can_source
from peg_studio.session import read_session

#: (steering deg, throttle %, brake %) held for 0.4 s each, frames every 10 ms.
PHASES = [(90.0, 50.0, 0.0), (-180.0, 20.0, 0.0), (0.0, 0.0, 60.0)]


def drive_log(path, phases=PHASES, phase_s=0.4, start=500.0, pause_after=None, pause_s=0.0):
    """A log of the phases (optionally silent for `pause_s` after phase `pause_after`)."""
    messages, t = [], start
    for index, phase in enumerate(phases):
        for tick in range(round(phase_s / 0.01)):
            for frame in frames(*phase, counter=tick % 256):
                frame.timestamp = t
                messages.append(frame)
            t += 0.01
        if index == pause_after:
            t += pause_s
    return write_log(path, messages)


def peg_studio(*args, **kwargs):
    return subprocess.Popen(
        [sys.executable, "-m", "peg_studio", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def steered(session):
    """The distinct steering controls (in [-1, 1]) the session's fresh steps recorded."""
    seen = []
    for action, raw in zip(session.actions, session.raw, strict=True):
        if not raw["stale"] and (not seen or seen[-1] != round(float(action[1]), 3)):
            seen.append(round(float(action[1]), 3))
    return seen


def test_can_replay_in_another_process_drives_record(tmp_path):
    port = free_udp_port()
    rig = rig_file(tmp_path, interface="udp_multicast", port=port, extra="finish_after_ms = 600")
    log = drive_log(tmp_path / "drive.blf")
    recorder = peg_studio(
        "record", "--task", "car-2d", "--input", f"can:{rig}", "--out", tmp_path / "out"
    )
    time.sleep(2.5)  # the recorder imports and opens its bus; then the other terminal replays
    replay = subprocess.run(
        [sys.executable, "-m", "peg_studio", "can-replay", str(log), "--map", str(rig)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    out, err = recorder.communicate(timeout=60)
    assert replay.returncode == 0, replay.stderr
    assert "replayed 360 frames from drive.blf onto udp_multicast 239.74.163.2" in replay.stdout
    assert recorder.returncode == 0, err
    session = read_session(out.strip().splitlines()[-1])
    # the locks are at +-450 deg; the first phase may start before the recorder listens
    assert steered(session)[-2:] == [pytest.approx(round(a / 450, 3)) for a, _, _ in PHASES[1:]]
    raw_log = session.path.with_name(session.header["raw_log"])
    assert raw_log.suffix == ".blf" and raw_log.stem == session.path.stem
    logged = list(can.LogReader(str(raw_log)))
    assert len(logged) == 360  # every frame that reached the recorder, none lost
    assert {m.arbitration_id for m in logged} == {0x100, 0x101, 0x102}


def test_can_monitor_in_another_process_sees_the_replay(tmp_path):
    port = free_udp_port()
    rig = rig_file(tmp_path, interface="udp_multicast", port=port)
    log = drive_log(tmp_path / "drive.asc", phases=[(135.0, 30.0, 0.0)], phase_s=3.0)
    monitor = peg_studio("can-monitor", "--map", rig, "--duration", "4", "--interval", "0.2")
    time.sleep(1.0)
    assert main(["can-replay", str(log), "--map", str(rig)]) == 0
    out, err = monitor.communicate(timeout=60)
    assert monitor.returncode == 0, err
    blocks = [block.splitlines() for block in out.split("\n\n") if "steering" in block]
    live = [b for b in blocks if b[0].split()[1] == "+0.300"]
    assert live, out
    assert live[-1][1].split()[:2] == ["throttle", "0.300"]


def test_record_with_replay_in_one_process_names_the_raw_log_and_check_verifies_it(
    tmp_path, capsys
):
    rig = rig_file(tmp_path, channel="ignored-with-replay")
    log = drive_log(tmp_path / "drive.asc")
    out = tmp_path / "out"
    code = main(
        [
            "record",
            "--task",
            "car-2d",
            "--input",
            f"can:{rig}",
            "--replay",
            str(log),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    session = read_session(capsys.readouterr().out.strip().splitlines()[-1])
    assert session.outcome == "stopped" and session.steps >= 10
    assert steered(session) == [pytest.approx(round(a / 450, 3)) for a, _, _ in PHASES]
    raw_log = session.path.with_name(session.header["raw_log"])
    assert len(list(can.LogReader(str(raw_log)))) == 360
    assert main(["check", str(out)]) == 0
    assert "warning" not in capsys.readouterr().out
    raw_log.unlink()
    assert main(["check", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"the raw input log {raw_log.name} the header names is missing" in said
    raw_log.write_bytes(b"LOGG" + bytes(20))
    main(["check", str(out)])
    assert "does not read" in capsys.readouterr().out


def test_a_silent_stretch_is_flagged_and_check_says_it_was_not_the_driver(tmp_path, capsys):
    rig = rig_file(tmp_path, channel="x")
    log = drive_log(tmp_path / "gap.asc", pause_after=0, pause_s=1.0)  # the bus drops for 1 s
    out = str(tmp_path / "out")
    code = main(
        ["record", "--task", "car-2d", "--input", f"can:{rig}", "--replay", str(log), "--out", out]
    )
    assert code == 0
    session = read_session(capsys.readouterr().out.strip().splitlines()[-1])
    stale = [index + 1 for index, raw in enumerate(session.raw) if raw["stale"]]
    assert 6 <= len(stale) <= 12  # 1 s of silence minus the 200 ms timeout, at 10 Hz
    assert stale == list(range(stale[0], stale[-1] + 1))
    main(["check", str(tmp_path / "out")])
    said = capsys.readouterr().out
    assert f"stale input: {len(stale)} of {session.steps} steps held neutral" in said
    assert f"(steps {stale[0]}-{stale[-1]})" in said and "not the driver's doing" in said


def test_backwards_timestamps_are_re_based_not_sent_as_a_burst(tmp_path, capsys):
    channel = virtual_channel()
    # a candump log as joined from two files, then a logger restart much later
    times = (10.0, 10.1, 10.2, 3.0, 3.1, 3.2, 900.0, 900.1)
    log = tmp_path / "joined.log"
    log.write_text("".join(f"({t:.6f}) can0 100#01\n" for t in times))
    received = []
    bus = can.Bus(interface="virtual", channel=channel)
    notifier = can.Notifier(bus, [lambda m: received.append(time.monotonic())], timeout=0.01)
    try:
        args = ["can-replay", str(log), "--interface", "virtual", "--channel", channel]
        assert main([*args, "--skip", "0.5"]) == 0
        time.sleep(0.05)
    finally:
        notifier.stop()
        bus.shutdown()
    err = capsys.readouterr().err
    assert "joined.log: the timestamp goes back 7.200 s at frame 4; re-based" in err
    assert "joined.log: the timestamp jumps ahead 896.8 s at frame 7; re-based: sent 0.5 s" in err
    assert "re-based 1 backward and 1 forward timestamp jump(s)" in err
    gaps = [b - a for a, b in itertools.pairwise(received)]
    assert len(received) == 8
    # 0.1 s apart as logged; the backward step sent at once, the jump shortened to 0.5 s
    assert all(0.07 < gaps[i] < 0.2 for i in (0, 1, 3, 4, 6)), gaps
    assert gaps[2] < 0.05 and 0.45 < gaps[5] < 0.65, gaps


def test_a_dead_input_is_warned_about_and_require_input_refuses_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(can_source, "DEAD_INPUT_S", 0.3)
    rig = rig_file(tmp_path, channel=virtual_channel())
    base = ["record", "--task", "car-2d", "--input", f"can:{rig}", "--out", str(tmp_path / "out")]
    assert main([*base, "--max-steps", "6"]) == 0
    err = capsys.readouterr().err
    assert err.count("warning: CAN virtual") == 1
    assert "no frames in 0.3 s; python-can's 'virtual' interface reaches only buses in this " in err
    assert "udp_multicast" in err and "--replay LOG" in err
    assert main([*base, "--require-input"]) == 1
    err = capsys.readouterr().err
    assert "no frames in 0.3 s" in err and "--require-input" in err and "Traceback" not in err


def test_frames_of_other_ids_say_the_input_file_is_wrong(monkeypatch):
    monkeypatch.setattr(can_source, "DEAD_INPUT_S", 0.0)
    receiver = can_source.CanReceiver(can_source.load_can_config(DBC_CONFIG))
    for can_id in (0x3E9, 0x3E9, 0x1A0):
        receiver.on_message(can_id, bytes(8), 0.0)
    assert receiver.dead_input() == (
        "CAN udp_multicast 239.74.163.2: 3 frames in 0 s but none with a mapped id "
        "(mapped: 0x100, 0x101, 0x102; seen: 0x3e9 ×2, 0x1a0 ×1); wrong input file or bus?"
    )


def test_the_dead_input_warning_clears_once_frames_come(tmp_path, monkeypatch):
    """In the studio the person may start the replay late: the warning must not stay."""
    from peg_studio.input import open_source
    from peg_studio.tasks import load_task

    monkeypatch.setattr(can_source, "DEAD_INPUT_S", 0.05)
    channel = virtual_channel()
    task = load_task("car-2d")
    source = open_source(
        f"can:{rig_file(tmp_path, channel=channel)}", task=task, env=task.make_env(), pace=False
    )
    try:
        time.sleep(0.1)
        source.next_frame(None, {})
        assert source.dead_input.startswith("CAN virtual") and source.warning == source.dead_input
        bus = can.Bus(interface="virtual", channel=channel)
        for frame in frames(45.0, 10.0, 0.0):
            bus.send(frame)
        bus.shutdown()
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline and source.input.snapshot().decoded < 3:
            time.sleep(0.005)
        frame = source.next_frame(None, {})
    finally:
        source.close()
    assert source.dead_input == "" and source.warning == ""
    assert frame.control.steering == pytest.approx(0.1)
