"""`peg-studio video`: sessions re-simulated and drawn to MP4, or GIF without imageio-ffmpeg."""

from __future__ import annotations

import sys

import imageio_ffmpeg
import numpy as np
from PIL import Image

from peg_studio.cli import main
from peg_studio.paths import EXAMPLES_DIR
from peg_studio.session import read_session

CAR = EXAMPLES_DIR / "car-2d-paper-synthetic_good-20261216T225746Z-1.pegs"
GRID = EXAMPLES_DIR / "grid-5x5-synthetic_good-20261212T072824Z-1.pegs"


def test_each_session_becomes_an_mp4_with_a_frame_per_state(tmp_path, capsys):
    assert main(["video", str(CAR), str(GRID), "--out", str(tmp_path)]) == 0
    for path, fps in ((CAR, 10), (GRID, 4)):
        video = tmp_path / f"{path.stem}.mp4"
        reader = imageio_ffmpeg.read_frames(str(video))
        meta = reader.__next__()
        frames = [np.frombuffer(frame, np.uint8) for frame in reader]
        assert len(frames) == read_session(path).steps + 1
        assert meta["fps"] == fps and meta["size"][0] % 16 == 0
        assert not np.array_equal(frames[0], frames[-1])  # the agent moved
    assert (
        f"{CAR.stem}.mp4: {read_session(CAR).steps + 1} frames at 10 fps" in capsys.readouterr().out
    )


def test_without_imageio_ffmpeg_it_writes_gifs_and_says_so(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if missing
    assert main(["video", str(GRID), "--out", str(tmp_path), "--fps", "5"]) == 0
    assert "imageio-ffmpeg is not installed: writing GIFs instead" in capsys.readouterr().err
    gif = Image.open(tmp_path / f"{GRID.stem}.gif")
    assert gif.n_frames > 1 and gif.info["duration"] == 200
    assert not (tmp_path / f"{GRID.stem}.mp4").exists()


def test_no_session_is_one_clear_error(tmp_path, capsys):
    assert main(["video", str(tmp_path), "--out", str(tmp_path / "out")]) == 1
    assert "no session files in the given paths" in capsys.readouterr().err
