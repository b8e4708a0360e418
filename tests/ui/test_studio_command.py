"""`peg-studio studio`: headless runs with scripts and screenshots, and clear errors."""

import json
import os
import subprocess
import sys

import pygame

from peg_studio.cli import main


def test_headless_run_plays_a_script_and_saves_a_screenshot(tmp_path, monkeypatch):
    monkeypatch.setenv("PEG_STUDIO_LOGS", str(tmp_path / "logs"))
    script = tmp_path / "open-record.json"
    script.write_text(json.dumps([{"key": "r", "after": 2}]))
    shot = tmp_path / "record.png"
    status = main(
        ["studio", "--headless", "--task", "grid-5x5", "--sessions", str(tmp_path / "s"),
         "--script", str(script), "--screenshot", str(shot), "--size", "960x640"]
    )  # fmt: skip
    assert status == 0
    assert pygame.image.load(str(shot)).get_size() == (960, 640)


def test_bad_input_is_one_line_and_exit_status_1(tmp_path):
    script = tmp_path / "bad.json"
    script.write_text(json.dumps([{"click": "home.nowhere"}]))
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "PEG_STUDIO_LOGS": str(tmp_path / "logs")}
    env.pop("PYGAME_HIDE_SUPPORT_PROMPT", None)  # the studio hides pygame's banner itself
    result = subprocess.run(
        [sys.executable, "-m", "peg_studio", "studio", "--headless", "--script", str(script),
         "--sessions", str(tmp_path / "s")],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert result.returncode == 1
    error = [line for line in result.stderr.splitlines() if line.startswith("peg-studio: error:")]
    assert len(error) == 1 and "no widget named 'home.nowhere'" in error[0]
    assert "home.record" in error[0]  # it lists what can be clicked
    assert "Traceback" not in result.stderr
    assert result.stdout == ""  # no pygame banner either


def test_without_a_display_the_studio_says_so_instead_of_running_invisibly(tmp_path, capsys):
    # the tests run SDL's dummy driver: a window there is one nobody can see
    assert main(["studio", "--sessions", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert "no display found" in err and "--headless" in err and "Traceback" not in err
