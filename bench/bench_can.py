"""CAN input: DBC decoding throughput on one core, and the recorder on a busy bus.

Run: .venv/bin/python bench/bench_can.py [--seconds 10] [--skip-udp]

1. Decoding: `CanReceiver.on_message` (what the Notifier thread runs per frame: lock,
   decode the mapped signals, bookkeeping) over a stream of the example rig's frames and
   other ids, in CPU seconds of this one thread (target: at least 20,000 frames/s). The
   peer is decoding every frame's whole message with cantools (the way the input decoded
   before it read only the mapped signals), in the same run.
2. Recording: `peg-studio record --input can:FILE` for `--seconds` while a sender puts
   10,000 frames/s on the bus (the rig's three ids at 100, 100 and 10 Hz, the rest other
   ids, as a car's bus carries), on python-can's `virtual` bus (sender thread, same
   process) and on `udp_multicast` (sender in another process). Reported: the step
   interval (median, worst, steps later than half a period), and every mapped frame sent
   against those in the take's raw log (lost = sent - logged, per id).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import can  # noqa: E402
import cantools  # noqa: E402

from peg_studio.cli import main as peg_studio  # noqa: E402
from peg_studio.input.can_source import CanReceiver, load_can_config  # noqa: E402
from peg_studio.paths import DEVICES_DIR  # noqa: E402
from peg_studio.session import SESSION_SUFFIX, read_session  # noqa: E402

BUS_FPS = 10_000
MAPPED_HZ = {0x100: 100, 0x101: 100, 0x102: 10}
OTHER_IDS = tuple(range(0x200, 0x240))
TARGET_DECODE_FPS = 20_000

SENDER = r"""
import json, sys, time
import can
sys.path.insert(0, {root!r})
from bench_can import bus_frames, send_for
bus = can.Bus(interface="udp_multicast", channel="239.74.163.2", port={port})
print("sending", flush=True)
print(json.dumps(send_for(bus, {seconds})), flush=True)
bus.shutdown()
"""


def bus_frames():
    """One second of the bus: (offset_s, message) at BUS_FPS, the rig's ids at MAPPED_HZ; the
    steering and pedal frames count 0..99 in their DBC counters, so a lost one shows."""
    database = cantools.database.load_file(str(DEVICES_DIR / "example-vehicle.dbc"))
    steering, pedals, gear = (
        database.get_message_by_name(n) for n in ("STEERING", "PEDALS", "GEAR")
    )
    encode = {
        0x100: lambda n: steering.encode(
            {"SteeringAngle": 45.0, "SteeringRate": 0, "SteeringCounter": n}
        ),
        0x101: lambda n: pedals.encode({"Throttle": 30.0, "Brake": 0, "PedalsCounter": n}),
        0x102: lambda n: gear.encode({"Gear": 3}),
    }
    schedule = []
    for can_id, hz in MAPPED_HZ.items():
        schedule += [(i / hz, can_id, encode[can_id](i)) for i in range(hz)]
    others = BUS_FPS - sum(MAPPED_HZ.values())
    cycle = itertools.cycle(OTHER_IDS)
    schedule += [(i / others, next(cycle), bytes([i % 256]) * 8) for i in range(others)]
    schedule.sort(key=lambda item: item[0])
    return [
        (at, can.Message(arbitration_id=i, data=d, is_extended_id=False)) for at, i, d in schedule
    ]


def counter_gaps(messages, can_id):
    """Frames of `can_id` missing between consecutive logged ones, by its counter (byte 4)."""
    counters = [m.data[4] for m in messages if m.arbitration_id == can_id]
    return sum((b - a) % MAPPED_HZ[can_id] - 1 for a, b in itertools.pairwise(counters))


def send_for(bus, seconds, halt=None):
    """Send bus_frames() for `seconds` in real time (1 ms batches); frames sent per id."""
    second = bus_frames()
    sent: dict[int, int] = {}
    started = time.perf_counter()
    for lap in range(int(seconds)):
        for at, message in second:
            due = started + lap + at
            wait = due - time.perf_counter()
            if wait > 0.001:
                time.sleep(wait)
            bus.send(message)
            sent[message.arbitration_id] = sent.get(message.arbitration_id, 0) + 1
        if halt is not None and halt.is_set():
            break
    return {str(k): v for k, v in sent.items()}


def bench_decoding(frames: int = 200_000) -> None:
    config = load_can_config(DEVICES_DIR / "can-example-dbc.toml")
    stream = [m for _, m in bus_frames()]
    mapped = [m for m in stream if m.arbitration_id in MAPPED_HZ]
    database = cantools.database.load_file(str(DEVICES_DIR / "example-vehicle.dbc"))
    print("1. Decoding on one core (CPU time of this thread)")
    for label, messages in (("rig ids only", mapped), ("bus mix (2 % rig ids)", stream)):
        receiver = CanReceiver(config)
        batch = list(itertools.islice(itertools.cycle(messages), frames))
        cpu, wall = time.thread_time(), time.perf_counter()
        for message in batch:
            receiver(message)
        cpu, wall = time.thread_time() - cpu, time.perf_counter() - wall
        assert receiver.undecodable == 0
        rate = frames / cpu
        print(
            f"   {label:<24} {rate:>9,.0f} frames/s CPU ({frames / wall:>9,.0f} wall)  "
            f"target {TARGET_DECODE_FPS:,}: x{rate / TARGET_DECODE_FPS:.1f}"
        )
    batch = list(itertools.islice(itertools.cycle(mapped), frames))
    cpu = time.thread_time()
    for message in batch:
        database.get_message_by_frame_id(message.arbitration_id).decode(bytes(message.data))
    peer = frames / (time.thread_time() - cpu)
    print(f"   peer: whole-message cantools decode, rig ids  {peer:>9,.0f} frames/s CPU")


def rig_file(folder: Path, interface: str, channel: str, port: int | None = None) -> Path:
    text = (DEVICES_DIR / "can-example-dbc.toml").read_text()
    bus = f'interface = "{interface}"\nchannel = "{channel}"\n' + (
        f"port = {port}\n" if port else ""
    )
    text = text.replace('interface = "udp_multicast"\nchannel = "239.74.163.2"\n', bus)
    text = text.replace(
        'file = "example-vehicle.dbc"', f'file = "{DEVICES_DIR.as_posix()}/example-vehicle.dbc"'
    )
    path = folder / f"rig-{interface}.toml"
    path.write_text(text)
    return path


def record(rig: Path, out: Path, seconds: float) -> Path:
    steps = round(seconds * 10)
    code = peg_studio(
        [
            "record",
            "--task",
            "car-2d",
            "--input",
            f"can:{rig}",
            "--out",
            str(out),
            "--max-steps",
            str(steps),
        ]
    )
    assert code == 0
    return next(out.glob(f"*{SESSION_SUFFIX}"))


def report(label: str, session_path: Path, sent: int, cpu: float, wall: float) -> None:
    session = read_session(session_path)
    gaps = [b - a for a, b in itertools.pairwise(session.host_time[1:])]
    late = sum(gap > 0.15 for gap in gaps)
    logged = list(can.LogReader(str(session_path.with_name(session.header["raw_log"]))))
    span = logged[-1].timestamp - logged[0].timestamp
    stale = sum(bool(raw["stale"]) for raw in session.raw)
    print(f"   {label}: {session.steps} steps, process CPU {cpu:.1f} s in {wall:.1f} s")
    print(
        f"     step interval: median {1000 * statistics.median(gaps):.1f} ms, worst "
        f"{1000 * max(gaps):.1f} ms, {late} of {len(gaps)} later than 150 ms (period 100 ms); "
        f"{stale} stale steps"
    )
    print(
        f"     bus: {sent:,} frames sent in all; the take's raw log holds {len(logged):,} "
        f"over {span:.1f} s ({len(logged) / span:,.0f} frames/s)"
    )
    for can_id in (0x100, 0x101):
        count = sum(m.arbitration_id == can_id for m in logged)
        lost = counter_gaps(logged, can_id)
        print(f"     id {can_id:#05x}: {count:,} frames in the take, {lost} lost (counter gaps)")
    gears = sum(m.arbitration_id == 0x102 for m in logged)
    print(f"     id 0x102: {gears} frames in the take ({span * 10:.0f} expected at 10 Hz)")


def bench_recording(seconds: float, udp: bool) -> None:
    print(f"2. Recording {seconds:g} s with {BUS_FPS:,} frames/s on the bus")
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        rig = rig_file(folder, "virtual", "bench-can")
        bus = can.Bus(interface="virtual", channel="bench-can")
        sent: dict[str, int] = {}
        halt = threading.Event()

        def sender():
            sent.update(send_for(bus, seconds + 3, halt))

        thread = threading.Thread(target=sender, daemon=True)
        cpu, wall = time.process_time(), time.perf_counter()
        thread.start()
        session = record(rig, folder / "virtual", seconds)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        halt.set()
        thread.join()
        bus.shutdown()
        report("virtual (sender thread in this process)", session, sum(sent.values()), cpu, wall)
        if not udp:
            return
        port = 43500 + int(time.time()) % 400
        rig = rig_file(folder, "udp_multicast", "239.74.163.2", port)
        script = SENDER.format(root=str(ROOT / "bench"), port=port, seconds=int(seconds + 3))
        process = subprocess.Popen(
            [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=ROOT
        )
        assert process.stdout is not None and process.stdout.readline().strip() == "sending"
        cpu, wall = time.process_time(), time.perf_counter()
        session = record(rig, folder / "udp", seconds)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        out, _ = process.communicate(timeout=120)
        sent = sum(json.loads(out.strip().splitlines()[-1]).values())
        report("udp_multicast (sender in another process)", session, sent, cpu, wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--skip-udp", action="store_true")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    bench_decoding()
    bench_recording(args.seconds, udp=not args.skip_udp)


if __name__ == "__main__":
    main()
