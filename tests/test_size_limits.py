"""Inputs too large to handle are refused up front with one line that says the limit: grid
sizes, formulas, spec counts, task, graph and script files, JSON nesting; an error quotes a
short excerpt of the input, never all of it. Each hostile file is built here."""

from __future__ import annotations

import json
import os

import pytest
from session_helpers import record_grid_session

from peg_studio.cli import main
from peg_studio.errors import ConfigError, SpecSyntaxError
from peg_studio.learn.graph import GraphFormatError, load_graph, manual_graph
from peg_studio.learn.graph_render import MAX_DRAWN_NODES, render_graph
from peg_studio.paths import TASKS_DIR
from peg_studio.stl import parse
from peg_studio.tasks import MAX_FORMULA_CHARS, MAX_SPECS, load_task
from peg_studio.ui.headless import load_script

GRID = (TASKS_DIR / "grid-5x5.toml").read_text(encoding="utf-8")
FIRST_FORMULA = 'formula = "G(d_obs >= 1)"'


def _task(tmp_path, text: str):
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_huge_grid_is_refused_before_anything_is_built(tmp_path):
    path = _task(tmp_path, GRID.replace("nrow = 5\nncol = 5", "nrow = 3000\nncol = 3000"))
    with pytest.raises(ConfigError, match="a 3000x3000 grid is larger than 64x64"):
        load_task(path)  # it used to run 39 s, then crash


def test_a_thousand_conjunctions_are_refused_by_tasks_not_crashing_score(tmp_path, capsys):
    conjunctions = " & ".join(["(d_obs >= 1)"] * 1000)
    path = _task(tmp_path, GRID.replace(FIRST_FORMULA, f'formula = "G({conjunctions})"'))
    assert main(["tasks", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"more than {MAX_FORMULA_CHARS:,}" in err and "split it into several specs" in err
    assert len(err) < 400  # the formula is not quoted whole


def test_the_longest_formula_allowed_is_scored(tmp_path, capsys):
    conjunctions = "&".join(["x>0"] * ((MAX_FORMULA_CHARS - 3) // 4))
    path = _task(tmp_path, GRID.replace(FIRST_FORMULA, f'formula = "G({conjunctions})"'))
    task = load_task(path)
    assert len(task.specs[0].formula) <= MAX_FORMULA_CHARS
    session = record_grid_session(tmp_path / "s", seed=1)
    assert main(["score", "--task", str(path), str(session.path)]) == 0


def test_too_many_specs_are_refused(tmp_path):
    spec = '\n[[specs]]\nname = "s{0}"\nformula = "G(d_obs >= {0})"\n'
    text = GRID.split("[[specs]]")[0] + "".join(spec.format(i) for i in range(MAX_SPECS + 1))
    text = text.replace(text[text.index("manual_dag") : text.index("[env_config]")], "")
    with pytest.raises(ConfigError, match=f"{MAX_SPECS + 1} specs, more than the {MAX_SPECS}"):
        load_task(_task(tmp_path, text))


def test_a_huge_task_file_is_refused_unread(tmp_path):
    path = _task(tmp_path, GRID + "#" * (2 << 20))
    with pytest.raises(ConfigError, match="more than the 1,048,576 a task file may have"):
        load_task(path)


def test_a_formula_syntax_error_quotes_a_short_excerpt():
    text = "G(" + " & ".join(["(x > 1)"] * 300) + " & (x >> 1))"
    with pytest.raises(SpecSyntaxError) as caught:
        parse(text)
    excerpt, caret = str(caught.value).splitlines()[1:]
    assert len(excerpt) < 80 and ">>" in excerpt
    assert excerpt[len(caret) - 1] == ">"  # the caret still points at the problem


def test_a_deeply_nested_graph_file_is_one_error(tmp_path):
    path = tmp_path / "graph.json"
    path.write_text('{"directed": true, "nodes": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(GraphFormatError, match="graph file nests too deeply"):
        load_graph(path)


def test_a_graph_file_that_is_a_fifo_or_huge_is_refused(tmp_path):
    os.mkfifo(tmp_path / "fifo.json")
    with pytest.raises(GraphFormatError, match="not a regular file"):
        load_graph(tmp_path / "fifo.json")
    (tmp_path / "huge.json").write_bytes(b" " * (17 << 20))
    with pytest.raises(GraphFormatError, match="more than the"):
        load_graph(tmp_path / "huge.json")


def test_a_graph_too_large_to_draw_is_refused_at_once(tmp_path):
    names = [f"c{i}" for i in range(MAX_DRAWN_NODES + 1)]
    with pytest.raises(ConfigError, match="too large to draw legibly"):
        render_graph(manual_graph(names, []), tmp_path / "graph.png")
    assert not (tmp_path / "graph.png").exists()


def test_a_deep_or_huge_script_is_refused(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ConfigError, match="nests too deeply"):
        load_script(deep)
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps([{"key": "a"}]) + " " * (17 << 20))
    with pytest.raises(ConfigError, match="more than the"):
        load_script(huge)
