"""Replay without a trained policy: the demonstration beside it still plays."""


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
