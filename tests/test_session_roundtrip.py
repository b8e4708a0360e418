"""Hypothesis round trip: any session written is read back identical, from text and cache."""

from __future__ import annotations

import itertools
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from session_helpers import assert_same_session

from peg_studio.session import OUTCOMES, SessionWriter, read_session
from peg_studio.session.model import thaw

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
int64s = st.integers(-(2**63), 2**63 - 1)
json_values = st.recursive(
    st.none() | st.booleans() | int64s | finite | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)
spaces = st.one_of(
    st.just({"dtype": "int64", "shape": []}),
    st.lists(st.integers(1, 3), min_size=1, max_size=2).flatmap(
        lambda shape: st.sampled_from(
            [{"dtype": "float64", "shape": shape}, {"dtype": "int64", "shape": shape}]
        )
    ),
)


def value_of(space):
    element = int64s if space["dtype"] == "int64" else floats
    strategy = element
    for size in reversed(space["shape"]):
        strategy = st.lists(strategy, min_size=size, max_size=size)
    return strategy


@st.composite
def sessions(draw):
    action_space, observation_space = draw(spaces), draw(spaces)
    names = draw(st.lists(st.text(min_size=1, max_size=6), min_size=1, max_size=4, unique=True))
    signals = st.fixed_dictionaries({name: floats for name in names})
    steps = draw(
        st.lists(
            st.fixed_dictionaries(
                {
                    "action": value_of(action_space),
                    "raw": st.dictionaries(st.text(max_size=5), json_values, max_size=3),
                    "reward": floats,
                    "observation": value_of(observation_space),
                    "signals": signals,
                    "sim_time": finite,
                    "pause_before": st.booleans(),
                }
            ),
            max_size=12,
        )
    )
    return {
        "header": {
            "task_name": draw(st.text(max_size=12)),
            "task_file_hash": draw(st.text(max_size=8)),
            "env_id": draw(st.text(max_size=12)),
            "env_config": draw(st.dictionaries(st.text(max_size=5), json_values, max_size=3)),
            "seed": draw(st.none() | int64s),
            "map": draw(json_values),
            "params": draw(st.dictionaries(st.text(min_size=1, max_size=5), finite, max_size=3)),
            "operator": draw(st.text(max_size=20)),
            "input_device": draw(st.text(max_size=12)),
            "action_space": action_space,
            "observation_space": observation_space,
            "dt": draw(st.none() | st.floats(1e-6, 10.0)),
            "observation": draw(value_of(observation_space)),
            "signals": draw(signals),
        },
        "steps": steps,
        "outcome": draw(st.sampled_from(OUTCOMES[:4]) | st.none()),
    }


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sessions())
def test_random_sessions_round_trip(drawn):
    clock = itertools.count(1000.0, 0.25)
    with tempfile.TemporaryDirectory() as folder:
        writer = SessionWriter.create(folder, **drawn["header"], clock=lambda: next(clock))
        for step in drawn["steps"]:
            if step["pause_before"]:
                writer.pause()
                writer.resume()
            writer.write_step(
                sim_time=step["sim_time"],
                action=step["action"],
                raw=step["raw"],
                reward=step["reward"],
                observation=step["observation"],
                signals=step["signals"],
            )
        if drawn["outcome"] is None:
            path = writer.path
            written = None
        else:
            written = writer.close(drawn["outcome"])
            path = written.path
        from_text = read_session(path, use_cache=False)
        from_cache = read_session(path)
        if written is not None:
            assert_same_session(written, from_text)
            assert Path(path).with_suffix(".pegc").exists()
        assert_same_session(from_text, from_cache)
        assert from_text.truncated == (drawn["outcome"] is None)
        header = drawn["header"]
        assert from_text.task_name == header["task_name"] and from_text.seed == header["seed"]
        assert thaw(from_text.header["map"]) == header["map"]
        assert from_text.steps == len(drawn["steps"])
        for index, step in enumerate(drawn["steps"]):
            assert thaw(from_text.raw[index]) == step["raw"]
            assert np.array_equal(from_text.actions[index], step["action"], equal_nan=True)
            for name, value in step["signals"].items():
                assert np.array_equal(from_text.signals[name][index + 1], value, equal_nan=True)
        assert len(from_text.pauses) == sum(step["pause_before"] for step in drawn["steps"])
        if written is None:
            writer.close("stopped")
