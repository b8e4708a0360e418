"""Params in a session header do not change its score; `check` reports a header that lies."""

from __future__ import annotations

import json
from pathlib import Path

from peg_studio.cli import main
from peg_studio.learn.scoring import score_paths

FIXTURE = Path(__file__).parent / "fixtures" / "session-v3.pegs"


def _with_params(path: Path, **params: float) -> Path:
    lines = FIXTURE.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header["params"] = params
    path.write_text(json.dumps(header, separators=(",", ":")) + "\n" + "".join(lines[1:]))
    return path


def test_a_forged_t_goal_scores_as_the_maps_own(tmp_path):
    honest = _with_params(tmp_path / "honest.pegs", T_goal=8.0)
    forged = _with_params(tmp_path / "forged.pegs", T_goal=1e18)
    scores = {Path(line.path).name: line.specs for line in score_paths([honest, forged]).sessions}
    assert scores["forged.pegs"] == scores["honest.pegs"]


def test_check_reports_header_params_that_are_not_the_tasks(tmp_path, capsys):
    honest = _with_params(tmp_path / "honest.pegs", T_goal=8.0)
    assert main(["check", str(honest)]) == 0
    assert "params" not in capsys.readouterr().out
    forged = _with_params(tmp_path / "forged.pegs", T_goal=1e18)
    assert main(["check", str(forged)]) == 0
    out = capsys.readouterr().out
    assert f"warning: {forged}: the header's params T_goal=1e+18 are not task 'grid-5x5'" in out
    assert "(T_goal=8); scoring uses the task's" in out
