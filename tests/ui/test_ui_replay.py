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
    assert replay.name == "replay" and replay.policy_path is None and not replay.episodes
    assert replay.demo is not None and replay.demo.steps > 1
    assert 0 < replay.demo_position <= replay.demo.steps
    driver.play([{"key": "space"}], tail_frames=10)  # Space pauses it
    paused_at = replay.demo_position
    driver.play([], tail_frames=10)
    assert replay.demo_position == paused_at
    driver.play([{"key": "home"}], tail_frames=2)  # Home: back to the first step
    assert replay.demo_position == 0.0 and replay.paused


def test_rollouts_are_sent_one_episode_at_a_time(train_grid_policy, tmp_path):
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

    run = train_grid_policy(tmp_path)
    progress = Progress()
    result = policy_rollouts("grid-5x5", str(run / "policy.npz"), 3, 0, progress=progress)
    # each episode leaves as soon as it is done
    assert progress.calls == ["progress", *["episode", "progress"] * 3]
    assert len(result["episodes"]) == 3


def test_replay_stops_after_the_episodes_with_the_totals_and_loops_on_request(
    studio, train_grid_policy, tmp_path
):
    run = train_grid_policy(tmp_path / "sessions")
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
    assert driver.scene.episodes  # the policy still runs


def test_a_policy_kept_the_earlier_way_is_still_a_run_replay_offers(
    studio, train_grid_policy, tmp_path
):
    """Before each run had a folder, policies were kept in <task>/policies/<source>/."""
    run = train_grid_policy(tmp_path / "sessions")
    (run / "run.json").unlink()
    legacy = tmp_path / "sessions" / "grid-5x5" / "policies" / "learned"
    legacy.parent.mkdir(parents=True)
    run.rename(legacy)
    driver = studio("grid-5x5")
    driver.settle()
    driver.play([{"key": "y"}, {"wait": "jobs"}], tail_frames=5)
    replay = driver.scene
    assert [r.label for r in replay.runs] == ["policies/learned · learned · seed ?"]
    assert replay.policy_path == legacy / "policy.npz" and len(replay.episodes) == 10


def test_a_car_run_hands_its_test_episodes_to_replay(tmp_path):
    """The test episodes training ran are the ones Replay would run (same seed, same drawings):
    Replay shows them at once after training instead of starting a worker to run them again."""
    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.tasks import load_task
    from peg_studio.ui.training import policy_rollouts, train_job
    from peg_studio.worlds.training import TrainRequest

    task = load_task("car-2d-paper")
    recorded = record_synthetic(task, task.make_env(), ["good"], seed=0, out_dir=tmp_path)
    request = TrainRequest(source="expert", seed=4, budget=256)
    paths = [str(session.path) for session in recorded]
    result = train_job("car-2d-paper", paths, request, str(tmp_path / "run"))
    seed, episodes = result["replay"]
    assert seed == 4 and len(episodes) == replay_module.EPISODES
    again = policy_rollouts("car-2d-paper", result["policy"], 2, 4)["episodes"]
    for handed, rerun in zip(episodes, again, strict=False):
        assert handed["frames"] == rerun["frames"] and handed["success"] == rerun["success"]


def test_replay_after_a_car_training_shows_its_episodes_without_a_worker(studio, tmp_path):
    """From the user's side: Train (S), then Replay (P) the moment training ends: the first
    test episode is on screen in the frame Replay opens, with no rollouts job started."""
    import time

    from peg_studio.experiments.demonstrations import record_synthetic
    from peg_studio.tasks import load_task

    task = load_task("car-2d")
    own = tmp_path / "sessions" / "car-2d"
    record_synthetic(task, task.make_env(), ["good", "bad"], seed=0, out_dir=own)
    driver = studio("car-2d")
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}])
    train = driver.scene
    train.budgets, train.budget = {"tiny": 256}, "tiny"  # a test's budget, not a preset
    driver.play([{"key": "s"}], tail_frames=2)
    started = time.monotonic()
    while train.train_job is not None:
        assert time.monotonic() - started < 300, "training did not finish"
        time.sleep(0.1)
        driver.play([], tail_frames=1)
    assert train.result is not None and train.result["replay"] is not None
    driver.play([{"key": "p"}], tail_frames=1)
    replay = driver.scene
    assert replay.name == "replay" and replay.current_run.folder == train.last_run
    assert "rollouts" not in replay.jobs and len(replay.episodes) == replay_module.EPISODES
    driver.play([], tail_frames=5)
    assert replay.episode == 0 and replay.position > 0  # the first episode is playing
