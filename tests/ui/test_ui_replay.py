"""Replay without a trained policy (the demonstration beside it still plays), and with one
trained on an earlier version of the task file (one line says so)."""

import json

from peg_studio.ui import replay as replay_module
from peg_studio.ui import theme


def test_the_demonstration_plays_while_there_is_no_policy(studio):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "y"}, {"wait": "jobs"}], tail_frames=30)
    replay = driver.scene
    assert replay.name == "replay" and replay.policy_path is None and replay.rollouts is None
    assert replay.demo is not None and replay.demo.steps > 1
    assert 0 < replay.position <= replay.demo.steps
    driver.play([{"key": "space"}], tail_frames=10)  # Space pauses it
    paused_at = replay.position
    driver.play([], tail_frames=10)
    assert replay.position == paused_at


def test_a_policy_trained_before_the_task_changed_is_shown_with_a_warning(
    studio, train_grid_policy, tmp_path, monkeypatch
):
    described_path = train_grid_policy(tmp_path / "sessions") / "policy.json"
    described = json.loads(described_path.read_text())
    described["metadata"]["task_file_hash"] = "0" * 64  # an earlier grid-5x5.toml
    described_path.write_text(json.dumps(described))
    drawn = []
    draw_text = theme.draw_text

    def record(surface, text, position, **style):
        drawn.append((text, style.get("colour")))
        return draw_text(surface, text, position, **style)

    monkeypatch.setattr(replay_module.theme, "draw_text", record)
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "y"}, {"wait": "jobs"}], tail_frames=5)
    assert driver.scene.name == "replay" and driver.scene.policy_path is not None
    warning = (
        "task grid-5x5 changed since this policy was trained on it; "
        "retrain it (it still follows the old task)"
    )
    assert (warning, theme.WARN) in drawn
    assert driver.scene.rollouts is not None  # the policy still runs
