"""`peg-studio video`: recorded demonstrations as videos, for online rating surveys.

Each session is re-simulated from its seed and actions and every state drawn through the
world's own drawing (its `draw(canvas)`, rasterized by the pygame-free renderer of
`peg_studio/sim/render.py` that `render_mode="rgb_array"` and `replay --gif` use), one
frame per step at the session's own rate (turn-based worlds: `--fps`). MP4 through
imageio-ffmpeg; where it is not installed, an animated GIF instead (said on stderr).
Files are named after the sessions: `NAME.mp4` (or `NAME.gif`) in `--out`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from peg_studio.commands import one_line, real_number

if TYPE_CHECKING:
    from peg_studio.learn.gif import GifWriter
    from peg_studio.session import Session
    from peg_studio.tasks import Task

HELP = "render recorded sessions to MP4 videos (GIF without imageio-ffmpeg), e.g. for surveys"
TURN_FPS = 4.0
"""Frames per second of a turn-based world's video (one step each), unless --fps."""
MACRO_BLOCK = 16
"""Frame sides are padded to a multiple of this, as H.264 players want."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sessions", nargs="+", metavar="SESSION", help="session files or folders")
    parser.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--fps",
        type=real_number(0, low_open=True),
        help=f"frames per second (default: the session's rate; {TURN_FPS:g} for turn-based worlds)",
    )
    parser.add_argument(
        "--gif", action="store_true", help="write animated GIFs even where MP4 is available"
    )
    parser.add_argument("--task", metavar="T", help="task name or file (default: the session's)")


def run(args: argparse.Namespace) -> int:
    from peg_studio.errors import PegError
    from peg_studio.session import iter_session_paths, read_session
    from peg_studio.tasks import load_task, session_task_file

    writer = None if args.gif else _mp4_writer()
    if writer is None and not args.gif:
        print(
            "peg-studio video: imageio-ffmpeg is not installed: writing GIFs instead "
            "(pip install imageio-ffmpeg for MP4)",
            file=sys.stderr,
        )
    paths = list(iter_session_paths(args.sessions))
    if not paths:
        raise PegError("no session files in the given paths; give .pegs files or folders")
    for path in paths:
        session = read_session(path)
        task = load_task(args.task or session_task_file(session.task_name, session.path))
        fps = args.fps or (1.0 / session.dt if session.dt else TURN_FPS)
        frames = _frames(task, session, fps)
        stem = args.out / Path(path).stem
        if writer is None:
            saved = frames.save(stem.with_suffix(".gif"))
            written, count = saved.path, saved.frames
        else:
            written, count = stem.with_suffix(".mp4"), len(frames.frames)
            _write_mp4(writer, frames.frames, written, fps)
        print(f"{one_line(str(written))}: {count} frames at {fps:g} fps")
    return 0


def _mp4_writer() -> Any:
    """imageio-ffmpeg's `write_frames`, or None where the package is missing."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    return imageio_ffmpeg.write_frames


def _frames(task: Task, session: Session, fps: float) -> GifWriter:
    """Every state of the re-simulated session, drawn (a `GifWriter` holding the frames)."""
    from peg_studio.learn.gif import GifWriter
    from peg_studio.sim.replay import resimulate

    env = task.make_env(**dict(session.header["env"]["config"]))
    frames = GifWriter(fps=fps)
    try:
        for _ in resimulate(env, session.seed, session.actions):
            frames.capture(env)
    finally:
        env.close()
    return frames


def _write_mp4(write_frames, images, path: Path, fps: float) -> None:
    from PIL import Image

    width, height = images[0].size
    padded = (-(-width // MACRO_BLOCK) * MACRO_BLOCK, -(-height // MACRO_BLOCK) * MACRO_BLOCK)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = write_frames(str(path), padded, fps=fps, macro_block_size=MACRO_BLOCK, quality=7)
    writer.send(None)
    try:
        for image in images:
            canvas = Image.new("RGB", padded, image.getpixel((0, 0)))
            canvas.paste(image.convert("RGB"), (0, 0))
            writer.send(canvas.tobytes())
    finally:
        writer.close()
