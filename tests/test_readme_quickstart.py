"""The README's Quickstart and CI run the same test command, so CI proves what the README says."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _quickstart_commands() -> list[str]:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return [block.strip() for block in re.findall(r"```sh\n(.*?)```", section, re.DOTALL)]


def test_quickstart_is_two_commands_install_and_launch_then_test():
    launch, test = _quickstart_commands()
    assert launch.endswith(".venv/bin/peg-studio") and "pip install" in launch
    assert "SDL_VIDEODRIVER=dummy" in test and test.endswith("-m pytest -q")


def test_ci_runs_the_readmes_test_command():
    ci_lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert _quickstart_commands()[1] in ci_lines
