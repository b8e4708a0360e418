"""The robot from the command line: record bots, train the chosen agent, replay it."""

from peg_studio.cli import main


def test_record_train_tqc_and_replay_from_the_cli(tmp_path, capsys):
    sessions, out = tmp_path / "sessions", tmp_path / "run"
    for name, seed in (("good", 1), ("bad-wander", 2)):
        command = ["record", "--task", "mobile-robot", "--input", f"bot:{name}"]
        assert main([*command, "--seed", str(seed), "--out", str(sessions)]) == 0
    command = ["train", str(sessions), "--agent", "tqc", "--timesteps", "200", "--out", str(out)]
    assert main(command) == 0
    printed = capsys.readouterr().out
    assert "trained TQC on 2 sessions" in printed and "tqc_learned.pt" in printed
    replay = ["replay", str(out / "tqc_learned.pt"), "--task", "mobile-robot", "--episodes", "1"]
    assert main(replay) == 0


def test_an_agent_for_a_world_without_a_choice_is_one_line(tmp_path, capsys):
    sessions = tmp_path / "sessions"
    record = ["record", "--task", "car-2d", "--input", "bot:good", "--max-steps", "5"]
    assert main([*record, "--out", str(sessions)]) == 0
    command = [
        "train",
        str(sessions),
        "--agent",
        "tqc",
        "--timesteps",
        "10",
        "--include-incomplete",
    ]
    assert main([*command, "--out", str(tmp_path / "run")]) == 1
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "agent" in error[0]
