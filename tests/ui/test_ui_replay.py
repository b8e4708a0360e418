"""Replay without a trained policy: the demonstration beside it still plays."""


def test_the_demonstration_plays_while_there_is_no_policy(studio):
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "y"}, {"wait": "jobs"}], tail_frames=30)
    replay = driver.scene
    assert replay.name == "replay" and replay.policy_path is None and not replay.episodes
    assert replay.demo is not None and replay.demo.steps > 1
    assert 0 < replay.demo_position <= replay.demo.steps
    driver.play([{"key": "space"}], tail_frames=10)  # Space pauses it
    paused_at = replay.demo_position
    driver.play([], tail_frames=10)
    assert replay.demo_position == paused_at


def _trained_grid_run(sessions_dir):
    from peg_studio.paths import EXAMPLES_DIR
    from peg_studio.session import iter_session_paths
    from peg_studio.ui.training import new_run_folder, train_job
    from peg_studio.worlds.training import TrainRequest

    paths = [str(p) for p in iter_session_paths([EXAMPLES_DIR]) if p.name.startswith("grid-5x5-")]
    folder = new_run_folder(sessions_dir, "grid-5x5")
    train_job("grid-5x5", paths, TrainRequest(budget=200), str(folder))
    return folder


def test_rollouts_are_sent_one_episode_at_a_time(tmp_path):
    from peg_studio.ui.training import policy_rollouts

    class Progress:
        def __init__(self):
            self.calls = []

        def __call__(self, done, total, message=""):
            self.calls.append("progress")
            return True

        def partial(self, episode):
            assert episode["frames"]
            self.calls.append("episode")

    run = _trained_grid_run(tmp_path)
    progress = Progress()
    result = policy_rollouts("grid-5x5", str(run / "policy.npz"), 3, 0, progress=progress)
    # each episode leaves as soon as it is done
    assert progress.calls == ["progress", *["episode", "progress"] * 3]
    assert len(result["episodes"]) == 3


def test_replay_stops_after_the_episodes_with_the_totals_and_loops_on_request(studio, tmp_path):
    run = _trained_grid_run(tmp_path / "sessions")
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "y"}, {"wait": "jobs"}], tail_frames=5)
    replay = driver.scene
    assert replay.current_run.folder == run and len(replay.episodes) == 10
    assert replay.tally_text().startswith("episodes 0/10")
    driver.play([{"key": "n", "after": 3} for _ in range(10)], tail_frames=5)
    assert replay.finished
    successes = sum(e["success"] for e in replay.episodes)
    violations = sum(e["violation"] for e in replay.episodes)
    assert replay.tally() == (10, successes, violations)
    assert replay.tally_text().startswith(f"Done: 10 episodes · success {successes}")
    last = len(replay.episodes[-1]["frames"]) - 1
    assert (replay.episode, replay.position) == (9, last)  # the last episode, at its end
    shown = (replay.episode, replay.position)
    driver.play([], tail_frames=120)  # two seconds later: still the totals, nothing restarts
    assert replay.finished and (replay.episode, replay.position) == shown
    assert replay.tally() == (10, successes, violations)
    driver.play([{"click": "replay.loop"}], tail_frames=30)  # Loop plays them again
    assert replay.loop and replay.episode == 0 and replay.position > 0
    assert replay.named["replay.loop"].text == "Loop: on  [L]"
    assert replay.tally() == (10, successes, violations)  # the totals stay
