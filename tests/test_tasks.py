"""Task files: the bundled ones load, and every kind of mistake is a ConfigError naming the key."""

import textwrap
from types import MappingProxyType

import numpy as np
import pytest

from peg_studio.errors import ConfigError
from peg_studio.paths import TASKS_DIR
from peg_studio.stl import robustness
from peg_studio.tasks import DEFAULT_TASK, Spec, list_tasks, load_task
from peg_studio.worlds import world_of

TASK_FILES = sorted(TASKS_DIR.glob("*.toml"))

GOOD = """
description = "a small task"
env_id = "peg_studio/GridWorld-v0"
manual_dag = [["avoid_obstacles", "reach_goal"]]

[env_config]
desc = ["SF", "HG"]

[[specs]]
name = "avoid_obstacles"
formula = "G(d_obs >= 1)"
hard = true

[[specs]]
name = "reach_goal"
formula = "F[0,T_goal](d_goal < 1)"
scale = 2.0
"""


def write(tmp_path, text, name="mine.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_bundled_tasks_are_the_documented_ones():
    names = [task.name for task in list_tasks()]
    assert names == [
        "car-2d-paper",
        "car-2d",
        "grid-15x15",
        "grid-5x5",
        "grid-8x8",
        "highway",
        "mobile-robot",
    ]
    assert DEFAULT_TASK in names


@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.stem)
def test_bundled_task_loads_and_makes_its_env(path):
    task = load_task(path.stem)
    assert task.path == path.resolve() and len(task.file_hash) == 64
    hard = [spec.name for spec in task.specs if spec.hard]
    assert hard and all(spec.description.startswith("phi") for spec in task.specs)
    assert all(a in task.spec_names and b in task.spec_names for a, b in task.manual_dag)
    env = task.make_env(seed=0)
    _, info = env.reset()
    assert set(info["signals"]) == set(env.unwrapped.SIGNALS)
    env.close()


def test_grid_tasks_have_the_papers_specs():
    task = load_task("grid-8x8")
    assert [(s.name, s.formula, s.hard) for s in task.specs] == [
        ("avoid_obstacles", "G(d_obs >= 1)", True),
        ("reach_goal", "F(d_goal < 1)", False),
        ("reach_goal_fast", "F[0,T_goal](d_goal < 1)", False),
    ]
    assert task.manual_dag == (
        ("avoid_obstacles", "reach_goal"),
        ("avoid_obstacles", "reach_goal_fast"),
        ("reach_goal", "reach_goal_fast"),
    )
    assert world_of(task).name == "grid"
    assert task.spec("reach_goal").formula == "F(d_goal < 1)"
    with pytest.raises(ConfigError, match="no spec 'nope'; its specs: avoid_obstacles"):
        task.spec("nope")


def test_task_is_frozen_and_read_only(tmp_path):
    task = load_task(write(tmp_path, GOOD))
    assert task.name == "mine" and task.env_config["desc"] == ("SF", "HG")
    assert isinstance(task.env_config, MappingProxyType)
    with pytest.raises(TypeError):
        task.env_config["desc"] = ("SG",)
    with pytest.raises(AttributeError):
        task.name = "other"
    assert task.specs[1] == Spec("reach_goal", "F[0,T_goal](d_goal < 1)", False, 2.0, "")


def test_make_env_applies_config_and_overrides(tmp_path):
    task = load_task(write(tmp_path, GOOD))
    env = task.make_env(seed=3, slip=0.5)
    assert env.unwrapped.desc == ("SF", "HG") and env.unwrapped.slip == 0.5
    assert task.env_config.get("slip") is None


def test_same_file_same_hash(tmp_path):
    first = load_task(write(tmp_path, GOOD, "a.toml"))
    second = load_task(write(tmp_path, GOOD, "b.toml"))
    third = load_task(write(tmp_path, GOOD + "\n# changed\n", "c.toml"))
    assert first.file_hash == second.file_hash != third.file_hash


@pytest.mark.parametrize(
    "old,new,message",
    [
        (
            'description = "a small task"',
            'descripton = "x"',
            r"mine.toml: unknown key 'descripton'; valid keys: description, env_id",
        ),
        (
            '"peg_studio/GridWorld-v0"',
            '"peg_studio/Nope-v0"',
            r"mine.toml: env_id: unknown env 'peg_studio/Nope-v0'; valid env ids: peg_studio/Grid",
        ),
        (
            'desc = ["SF", "HG"]',
            'dsc = ["SF", "HG"]',
            r"mine.toml: env_config: unknown key 'dsc'; valid keys: desc",
        ),
        ('desc = ["SF", "HG"]', 'desc = ["SF", "HH"]', r"exactly one goal"),
        ("hard = true", 'hard = "yes"', r"mine.toml: specs\[0\]: hard must be a bool"),
        (
            "hard = true",
            "hard = true\nweight = 3",
            r"mine.toml: specs\[0\]: unknown key 'weight'; valid keys: name, formula",
        ),
        ("scale = 2.0", "scale = 0", r"specs\[1\]: scale must be a number > 0"),
        (
            'formula = "G(d_obs >= 1)"',
            'formula = "G((F d_obs >= 1) iff d_goal < 1)"',
            r"specs\[0\]: formula: live monitoring is not supported .* iff and xor measure",
        ),
        (
            'name = "reach_goal"',
            'name = "avoid_obstacles"',
            r"duplicate spec name 'avoid_obstacles'",
        ),
        (
            '[["avoid_obstacles", "reach_goal"]]',
            '[["avoid_obstacles", "reach"]]',
            r"mine.toml: manual_dag\[0\]: unknown spec 'reach'; specs: avoid_obstacles, reach_goal",
        ),
        (
            '[["avoid_obstacles", "reach_goal"]]',
            '[["avoid_obstacles", "reach_goal"], ["reach_goal", "avoid_obstacles"]]',
            r"manual_dag has a cycle",
        ),
        ('[["avoid_obstacles", "reach_goal"]]', '[["reach_goal", "reach_goal"]]', r"to itself"),
        (
            '[["avoid_obstacles", "reach_goal"]]',
            '[["reach_goal"]]',
            r"manual_dag\[0\]: expected a pair",
        ),
    ],
)
def test_mistakes_name_the_file_and_key(tmp_path, old, new, message):
    assert old in GOOD
    with pytest.raises(ConfigError, match=message):
        load_task(write(tmp_path, GOOD.replace(old, new, 1)))


@pytest.mark.parametrize(
    "formula,message",
    [
        ("G(d_obs >= ", r"mine.toml: specs\[0\]: formula: "),
        ("G(speed >= 1)", r"unknown signal 'speed'.*provides signals d_obs, d_goal, t, x, y"),
        ("F[0,T_max](d_goal < 1)", r"unknown (constant|signal) 'T_max'"),
    ],
)
def test_bad_formulas_are_config_errors(tmp_path, formula, message):
    with pytest.raises(ConfigError, match=message):
        load_task(write(tmp_path, GOOD.replace("G(d_obs >= 1)", formula)))


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown task 'grid-9x9'; bundled tasks: .*grid-8x8"):
        load_task("grid-9x9")
    with pytest.raises(ConfigError, match="cannot read task file"):
        load_task(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        load_task(write(tmp_path, "env_id = ", "bad.toml"))
    with pytest.raises(ConfigError, match="missing key 'specs'"):
        load_task(write(tmp_path, 'env_id = "peg_studio/GridWorld-v0"'))


@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.stem)
def test_every_spec_evaluates_on_a_real_rollout(path):
    task = load_task(path)
    env = task.make_env()
    env.action_space.seed(0)
    _, info = env.reset(seed=0)
    samples, params = [info["signals"]], info["params"]
    for _ in range(200):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        samples.append(info["signals"])
        if terminated or truncated:
            break
    signals = {name: np.array([s[name] for s in samples]) for name in samples[0]}
    for spec in task.specs:
        rho = robustness(spec.formula, signals, params=params)
        assert rho.shape == (len(samples),) and np.isfinite(rho[0]), spec.name
    hard = min(robustness(s.formula, signals, params=params)[0] for s in task.specs if s.hard)
    violated = (world_of(task).name == "grid" and signals["d_obs"][-1] == 0) or info.get(
        "event"
    ) in (
        "collision",
        "left_workspace",
    )
    assert (hard < 0) >= violated  # a physical violation always violates a hard spec


def test_make_env_with_a_seed_is_reproducible():
    task = load_task("car-2d")
    first, second, other = (task.make_env(seed=s) for s in (5, 5, 6))
    observations = [env.reset()[0] for env in (first, second, other)]
    assert np.array_equal(observations[0], observations[1])
    assert not np.array_equal(observations[0], observations[2])
    assert first.action_space.sample().tolist() == second.action_space.sample().tolist()


CAR = (TASKS_DIR / "car-2d.toml").read_text()


@pytest.mark.parametrize(
    "formula,message",
    [
        (
            "F[0,20](d_goal < 1)",
            r"car\.toml: specs\[2\]: formula: bounds \[0, 20\] have no unit but the signals are "
            r"sampled every 0\.1 s: 20 samples = 2 s here, or 20 s = 200 samples as rtamt reads "
            r"it: write \[0, 20 samples\] or \[0, 20s\]",
        ),
        ("F[0, 0.25s](d_goal < 1)", r"specs\[2\]: formula: bound 0.25 s is 2.5 samples"),
    ],
)
def test_bounds_of_a_task_with_a_control_period_carry_units(tmp_path, formula, message):
    with pytest.raises(ConfigError, match=message):
        load_task(write(tmp_path, CAR.replace("F(d_goal < 1)", formula), "car.toml"))
    for good in ("F[0, 20s](d_goal < 1)", "F[0, 20 samples](d_goal < 1)"):
        task = load_task(write(tmp_path, CAR.replace("F(d_goal < 1)", good), "car.toml"))
        assert task.spec("reach_goal").formula == good


NAMED = GOOD.replace(
    "[[specs]]",
    '[signals]\nd_obs = { unit = "cells" }\nd_goal = { unit = "cells", type = "integer" }\n\n'
    '[formulas]\nat_goal = "d_goal < 1"\nsafe_at_goal = "at_goal and d_obs >= 1"\n\n[[specs]]',
    1,
).replace(
    'formula = "F[0,T_goal](d_goal < 1)"', 'formula = "F[0,T_goal](safe_at_goal) or F at_goal"'
)


def test_named_formulas_are_written_out_in_the_specs(tmp_path):
    task = load_task(write(tmp_path, NAMED))
    assert task.spec("reach_goal").formula == (
        "F[0,T_goal]((d_goal < 1) and d_obs >= 1) or F (d_goal < 1)"
    )
    signals = {"d_obs": [1.0, 2.0], "d_goal": [3.0, 0.0]}
    written_out = "F[0,T_goal](d_goal < 1 and d_obs >= 1) or F(d_goal < 1)"
    assert robustness(task.spec("reach_goal").parsed, signals, params={"T_goal": 1}).tolist() == (
        robustness(written_out, signals, params={"T_goal": 1}).tolist()
    )


@pytest.mark.parametrize(
    "old,new,message",
    [
        (
            'unit = "cells" }',
            'unit = "m" }',
            r"signals\.d_obs: unit 'm', but the env measures "
            r'd_obs in \'cells\'; write d_obs = \{ unit = "cells", type = "integer" \}',
        ),
        (
            'type = "integer"',
            'type = "real"',
            r"signals\.d_goal: type 'real', but the env's d_goal "
            r"is 'integer'",
        ),
        (
            'type = "integer"',
            'type = "bool"',
            r"signals\.d_goal: type 'bool' is not one of real, "
            r"integer",
        ),
        (
            'd_obs = { unit = "cells" }',
            'speed = { unit = "cells" }',
            r"signals\.speed: unknown "
            r"signal 'speed'; the env provides d_obs \(cells\), d_goal \(cells\), t \(steps\)",
        ),
        (
            'd_obs = { unit = "cells" }',
            'd_obs = { units = "cells" }',
            r"signals\.d_obs: unknown "
            r"key 'units'; valid keys: unit, type",
        ),
        ('d_obs = { unit = "cells" }', 'd_obs = "cells"', r"signals\.d_obs: expected a table"),
        (
            'd_obs = { unit = "cells" }\n',
            "",
            r"formulas\.safe_at_goal: signal 'd_obs' in 'at_goal and d_obs >= 1' is not "
            r"declared in \[signals\]: add d_obs = \{ unit = \"cells\" \}",
        ),
        (
            'at_goal = "d_goal < 1"',
            'at_goal = "d_goal - 1"',
            r"formulas\.at_goal: expected a "
            r"comparison",
        ),
        (
            'at_goal = "d_goal < 1"',
            'at_goal = "safe_at_goal"',
            r"formulas: (at_goal -> safe_at_goal "
            r"-> at_goal|safe_at_goal -> at_goal -> safe_at_goal) uses itself",
        ),
        (
            'at_goal = "d_goal < 1"',
            'd_goal = "d_goal < 1"',
            r"formulas\.d_goal: 'd_goal' is a "
            r"signal or param of the env",
        ),
        (
            'at_goal = "d_goal < 1"',
            'at_goal = "d_goal < 1"\nspare = "d_obs > 2"',
            r"formulas\.spare:"
            r" no spec uses it",
        ),
        ('at_goal = "d_goal < 1"', "at_goal = 1", r"formulas\.at_goal: expected STL text"),
        ('at_goal = "d_goal < 1"', 'G = "d_goal < 1"', r"formulas\.G: 'G' is not usable as a name"),
    ],
)
def test_declarations_and_named_formulas_are_checked(tmp_path, old, new, message):
    assert old in NAMED
    with pytest.raises(ConfigError, match=rf"mine\.toml: {message}"):
        load_task(write(tmp_path, NAMED.replace(old, new, 1)))


def test_the_highway_specs_ask_raters_plain_questions(tmp_path):
    assert all(spec.question.endswith("?") for spec in load_task("highway").specs)
    with pytest.raises(ConfigError, match="question"):
        load_task(write(tmp_path, GOOD.replace("hard = true\n", "hard = true\nquestion = 3\n", 1)))
