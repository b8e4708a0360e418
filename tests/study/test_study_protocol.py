"""The study loader: bundled studies load; every mistake names the file, the line, the fix."""

from __future__ import annotations

import re

import pytest

from peg_studio.errors import ConfigError
from peg_studio.study.protocol import DEFAULT_BATCH, STUDIES_DIR, list_studies, load_study

GOOD = """\
id = "pilot"
title = "A pilot"

[[blocks]]
name = "first"
task = "grid-5x5"
input = "mouse"
practice = 1
trials = 2

[blocks.questionnaire]
[[blocks.questionnaire.items]]
id = "easy"
text = "It was easy."

[[blocks]]
name = "second"
task = "grid-8x8"
input = "keyboard"
trials = 1
"""


def test_every_bundled_study_loads_with_its_tasks():
    studies = {study.id: study for study in list_studies()}
    assert set(studies) == {"grid-paper", "car-paper", "car-survey"}
    grid = studies["grid-paper"]
    assert [b.task.name for b in grid.blocks] == ["grid-5x5", "grid-8x8", "grid-15x15"]
    assert all(b.practice == 2 and b.trials == 8 and b.input == "mouse" for b in grid.blocks)
    car = studies["car-paper"]
    assert [b.task.name for b in car.blocks] == ["car-2d", "car-2d-paper"]
    assert car.blocks[1].trials == 8 and car.condition("wheel").input == "wheel"
    (rating,) = studies["car-survey"].blocks
    assert rating.rating and rating.batch_size == DEFAULT_BATCH
    assert len(rating.demonstrations) == len(
        list((STUDIES_DIR.parent / "examples").glob("car-2d-paper-*.pegs"))
    )
    assert rating.attention_check is not None and rating.attention_check.answer == 2


def test_a_good_study_reads_as_written(tmp_path):
    path = tmp_path / "pilot.toml"
    path.write_text(GOOD)
    study = load_study(path)
    first, second = study.blocks
    assert (first.practice, first.trials, first.questionnaire[0].id) == (1, 2, "easy")
    assert (second.practice, second.show_scores, second.counterbalance) == (0, False, True)
    assert [c.name for c in study.conditions] == ["default"] and study.order == "latin-square"


@pytest.mark.parametrize(
    ("old", "new", "line_fragment", "problem"),
    [
        (
            "trials = 2",
            "trials = -2",
            "trials = -2",
            r"blocks\[0\]\.trials: -2 is out of range; write a whole number",
        ),
        (
            'input = "keyboard"',
            'input = "joystick"',
            'input = "joystick"',
            r"unknown input 'joystick'; write one of keyboard",
        ),
        (
            'task = "grid-8x8"',
            'task = "grid-9x9"',
            'task = "grid-9x9"',
            r"blocks\[1\]\.task: unknown task 'grid-9x9'",
        ),
        (
            "practice = 1",
            "practise = 1",
            "practise = 1",
            r"unknown key 'practise'; valid keys: .* \(rename or remove it\)",
        ),
        (
            'id = "easy"',
            'id = "easy"\nscale = 1',
            "scale = 1",
            r"items\[0\]\.scale: 1 is out of range",
        ),
        (
            'name = "second"',
            'name = "first"',
            'name = "first"',
            r"a second block named 'first'; give every block its own name",
        ),
        (
            'title = "A pilot"',
            "title = 3",
            "title = 3",
            r"title: must be a str, got 3; write title = ",
        ),
        (
            'id = "pilot"',
            'id = "pilot"\norder = "random"',
            'order = "random"',
            r"order: unknown order 'random'; write one of",
        ),
    ],
)
def test_each_mistake_names_the_file_the_line_and_the_fix(
    tmp_path, old, new, line_fragment, problem
):
    text = GOOD.replace(old, new, 1)
    path = tmp_path / "pilot.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_study(path)
    message = str(caught.value)
    lines = [n for n, line in enumerate(text.splitlines(), start=1) if line == line_fragment]
    line = lines[-1]  # a repeated name is reported where it is repeated
    assert message.startswith(f"{path}:{line}: "), message
    assert re.search(problem, message), message
    assert "\n" not in message


def test_missing_keys_and_bad_toml_say_what_to_add(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('id = "x"\ntitle = "t"\n[[blocks]]\nname = "b"\ninput = "mouse"\ntrials = 1\n')
    with pytest.raises(
        ConfigError, match=r"broken.toml:3: blocks\[0\]: missing key 'task'; add task = "
    ):
        load_study(path)
    path.write_text('id = "x"\ntitle = \n')
    with pytest.raises(ConfigError, match=r"not valid TOML .*line 2.*; fix the syntax"):
        load_study(path)
    with pytest.raises(
        ConfigError, match="unknown study 'nope'; bundled studies: car, grid, survey"
    ):
        load_study("nope")


def test_a_rating_block_needs_demonstrations_that_exist(tmp_path):
    path = tmp_path / "rate.toml"
    path.write_text(
        'id = "r"\ntitle = "t"\n[[blocks]]\nkind = "rating"\nname = "rate"\ntask = "grid-5x5"\n'
        'demonstrations = ["missing/*.pegs"]\n'
    )
    with pytest.raises(
        ConfigError,
        match=r"rate.toml:7: blocks\[0\]\.demonstrations: 'missing/\*.pegs' names no file",
    ):
        load_study(path)
