"""The session file format (``.pegs``): record layout, validation and the upgrader.

A session file is UTF-8 JSON Lines: one record per line, each ended by a newline.
A record is committed when its newline is written; a final line without one is a
torn record (the recorder was killed mid-write) and is dropped by the reader.

Records, in order:

1. ``header``: ``format`` (``"peg-studio-session"``), ``version``, ``app_version``,
   ``task`` (``name``, ``file_hash``), ``env`` (``id``, ``config``), ``seed``, ``map``,
   ``params`` (the env's ``info["params"]`` at reset), ``operator``, ``input_device``,
   ``start_time`` (ISO 8601 UTC), ``action_space`` and ``observation_space``
   (``dtype`` ``"int64"`` or ``"float64"``, ``shape``), ``signal_names``, ``dt``
   (seconds of simulated time per env step, or null for turn-based worlds).
   ``map`` is a grid's rows of cells, a car's layout as an object, or null.
   Optional: ``raw_log``, the file name (beside the session) of the input's raw
   traffic during the take, e.g. a CAN bus's frames as python-can ``.blf``.
2. ``reset``: sample 0, the state after ``env.reset``: ``sim_time``, ``host_time``
   (``time.monotonic()`` seconds), ``obs``, ``signals``.
3. ``step`` records ``i`` = 1, 2, ...: ``sim_time``, ``host_time``, ``action`` (the
   normalized env action), ``raw`` (the input device's raw values, a JSON object;
   ``"stale": true`` in it flags a step whose controls were held neutral because the
   device's values had gone stale, e.g. a silent CAN bus),
   ``reward``, ``obs``, ``signals`` (a JSON object with exactly ``signal_names``).
   ``pause`` / ``resume`` records (``i`` = the next step's index, ``host_time``)
   may sit between steps.
4. ``footer`` (absent when the recorder was killed): ``outcome`` (one of
   `OUTCOMES`), ``steps``, ``duration_s`` (host seconds from start to close, pauses
   included, on the monotonic clock), ``end_time`` (``start_time`` plus the duration,
   so never before it), ``episode_over`` (whether the env had ended the
   episode: goal, hard failure or time limit; absent in files written before it was
   recorded), and ``clock_jump_s`` (present only when the wall clock was moved during
   the take: by how many seconds its span differs from the duration). A "stopped"
   take whose episode had not ended is *incomplete* (`Session.incomplete`). The
   recorder derives the outcome unless told one:
   "hard_violation" when a hard spec of the task has negative robustness on the
   recording (whether or not the env terminated), else "goal_reached" when the
   env terminated the episode, else "stopped" (time limit, input finished, the
   person stopped). "discarded" marks a take thrown away; "recovered" a session
   finished by `recover_session` after its recorder died (a file still without
   footer also reads as "recovered", with ``truncated`` set).

A session of N steps therefore has N + 1 samples of every signal, observation,
``sim_time`` and ``host_time`` (sample 0 is the initial state; STL sees it), and
N actions, raw values and rewards.

Versions: 3 is current. `upgrade` turns every older version into the current
one, a step at a time; one fixture per version lives in ``tests/fixtures/``, and
``session-v2-car.pegs`` is a car drive recorded with version 2's steering.

- 1 -> 2: version 1 had no ``raw`` field in steps (the person's raw device
  values were not kept) and stored ``signals`` as a JSON array in the order of
  the header's ``signal_names``.
- 2 -> 3: the car (``peg_studio/Car2D-v0``) counted steering the other way.
  Version 2's car turned counter-clockwise (to the driver's left) for positive
  steering and had no rolling resistance; version 3's positive steering is the
  driver's right (docs/method.md §7.2). So that re-simulating a version-2 car
  session from its seed and actions drives the car it recorded, the upgrade
  negates the steering of every action (``action[1]``) and the steering angle
  psi of every observation (``obs[8]``), and sets ``rolling_resistance_m_s2`` to
  0 in the header's env config where it is absent (today's task file may give
  the car rolling resistance). The signals and the ``raw`` values stay as
  recorded: they are what happened and what the device said. Other envs'
  sessions are unchanged but for the version.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from peg_studio.errors import SessionFormatError

FORMAT_NAME = "peg-studio-session"
FORMAT_VERSION = 3
SESSION_SUFFIX = ".pegs"
OUTCOMES = ("goal_reached", "hard_violation", "stopped", "discarded", "recovered")
"""How a session ended; "recovered" is a session read back without its footer."""

INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
SPACE_DTYPES = ("int64", "float64")

Line = tuple[int, dict[str, Any]]
"""A decoded record with its 1-based line number, for error messages."""


JSON_TYPE_NAMES = {
    int: "a number",
    float: "a number",
    str: "a string",
    dict: "an object",
    list: "a list",
    bool: "a boolean",
    type(None): "null",
}


def _json_type(value: Any) -> str:
    """The JSON name of a decoded value's type, for messages: "string", "object", ..."""
    return JSON_TYPE_NAMES.get(type(value), type(value).__name__).split()[-1]


def _fail(path: Path, line: int | None, message: str) -> SessionFormatError:
    return SessionFormatError(path, message, line)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_float(path: Path, line: int, field: str, value: Any) -> float:
    """A JSON number as float64 (NaN and +-inf allowed: they are faithful recordings)."""
    if not _is_number(value):
        raise _fail(path, line, f"{field} must be a number, got {_json_type(value)} {value!r:.60}")
    try:
        return float(value)
    except OverflowError:
        raise _fail(path, line, f"{field} is out of the float64 range: {value!r:.60}") from None


def check_int(path: Path, line: int, field: str, value: Any) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise _fail(
            path, line, f"{field} must be an integer, got {_json_type(value)} {value!r:.60}"
        )
    if not INT64_MIN <= value <= INT64_MAX:
        raise _fail(path, line, f"{field} is out of the int64 range: {value!r:.60}")
    return value


def check_value(path: Path, line: int, field: str, value: Any, space: dict[str, Any]) -> Any:
    """Check an action or observation against its declared dtype and shape; return it as is."""
    check = check_int if space["dtype"] == "int64" else check_float

    def walk(item: Any, shape: list[int], where: str) -> None:
        if not shape:
            check(path, line, where, item)
            return
        if not isinstance(item, list) or len(item) != shape[0]:
            got = f"a list of {len(item)}" if isinstance(item, list) else _json_type(item)
            raise _fail(path, line, f"{where} must be a list of {shape[0]} values, got {got}")
        for index, element in enumerate(item):
            walk(element, shape[1:], f"{where}[{index}]")

    walk(value, space["shape"], field)
    return value


def require(
    path: Path, line: int, record: dict[str, Any], field: str, kind: type | tuple[type, ...]
) -> Any:
    """A field of a record that must exist and have one of the JSON types `kind`."""
    if field not in record:
        raise _fail(path, line, f"{record.get('type', 'record')} record lacks the field {field!r}")
    value = record[field]
    kinds = (kind,) if isinstance(kind, type) else kind
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        names = " or ".join(dict.fromkeys(JSON_TYPE_NAMES[k] for k in kinds))
        raise _fail(path, line, f"{field} must be {names}, got {_json_type(value)} {value!r:.60}")
    return value


MAX_HEADER_DEPTH = 32
"""JSON levels a header may nest (a grid's map is 2, a car's layout 4): a deeper one is
refused before anything walks it recursively."""


def nesting_depth(value: Any, limit: int) -> int:
    """How many levels of lists and objects `value` nests, counted up to `limit` + 1 (no
    recursion: a hostile file may nest thousands of levels)."""
    depth, level = 0, [value]
    while level and depth <= limit:
        children: list[Any] = []
        for item in level:
            if isinstance(item, dict):
                children.extend(item.values())
            elif isinstance(item, list):
                children.extend(item)
        if children or any(isinstance(item, dict | list) for item in level):
            depth += 1
        level = children
    return depth


def check_header(path: Path, header: dict[str, Any]) -> None:
    """Validate a current-version header (line 1) in place."""
    if nesting_depth(header, MAX_HEADER_DEPTH) > MAX_HEADER_DEPTH:
        raise _fail(
            path, 1, f"the header nests deeper than {MAX_HEADER_DEPTH} levels: not a session"
        )
    for field in ("app_version", "operator", "input_device", "start_time"):
        require(path, 1, header, field, str)
    task = require(path, 1, header, "task", dict)
    require(path, 1, task, "name", str)
    require(path, 1, task, "file_hash", str)
    env = require(path, 1, header, "env", dict)
    require(path, 1, env, "id", str)
    require(path, 1, env, "config", dict)
    seed = require(path, 1, header, "seed", (int, type(None)))
    if seed is not None:
        check_int(path, 1, "seed", seed)
    require(path, 1, header, "params", dict)
    for name, value in header["params"].items():
        check_float(path, 1, f"params.{name}", value)
    if "map" not in header:
        raise _fail(path, 1, "header record lacks the field 'map'")
    dt = require(path, 1, header, "dt", (int, float, type(None)))
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise _fail(path, 1, f"dt must be a positive number of seconds or null, got {dt!r}")
    for field in ("action_space", "observation_space"):
        space = require(path, 1, header, field, dict)
        if space.get("dtype") not in SPACE_DTYPES:
            raise _fail(
                path, 1, f"{field}.dtype must be one of {SPACE_DTYPES}, got {space.get('dtype')!r}"
            )
        shape = require(path, 1, space, "shape", list)
        if not all(
            isinstance(n, int) and not isinstance(n, bool) and 0 <= n < 2**31 for n in shape
        ):
            raise _fail(
                path, 1, f"{field}.shape must be a list of non-negative integers, got {shape!r:.60}"
            )
    names = require(path, 1, header, "signal_names", list)
    if not all(isinstance(name, str) and name for name in names) or len(set(names)) != len(names):
        raise _fail(path, 1, f"signal_names must be distinct non-empty strings, got {names!r:.80}")


def check_signals(path: Path, line: int, signals: Any, names: list[str]) -> dict[str, float]:
    if not isinstance(signals, dict):
        raise _fail(path, line, f"signals must be an object, got {type(signals).__name__}")
    if list(signals) != names and set(signals) != set(names):
        missing = sorted(set(names) - set(signals))
        extra = sorted(set(signals) - set(names))
        raise _fail(
            path,
            line,
            f"signals differ from the header's signal_names: missing {missing}, unexpected {extra}",
        )
    return {name: check_float(path, line, f"signals.{name}", signals[name]) for name in names}


# --- upgrader --------------------------------------------------------------------------------


RecordUpgrade = Callable[[int, dict[str, Any]], None]
"""Rewrites one record (line number, decoded record) of an older file in place."""


def _upgrade_1_to_2(path: Path, header: dict[str, Any]) -> RecordUpgrade:
    """Version 1 stored signals as an array in signal_names order and had no raw values."""
    names = header.get("signal_names")
    if not isinstance(names, list):
        raise _fail(path, 1, "version 1 header lacks the list signal_names")
    header["version"] = 2

    def record_upgrade(line: int, record: dict[str, Any]) -> None:
        if record.get("type") not in ("reset", "step"):
            return
        values = record.get("signals")
        if not isinstance(values, list) or len(values) != len(names):
            raise _fail(
                path,
                line,
                f"version 1 signals must be a list of {len(names)} numbers in signal_names order",
            )
        record["signals"] = dict(zip(names, values, strict=True))
        if record["type"] == "step":
            record["raw"] = {}

    return record_upgrade


CAR_ENV_ID = "peg_studio/Car2D-v0"
V2_CAR_STEERING = 1
"""Index of the steering in a version-2 car action ``[longitudinal, steering, gear]``."""
V2_CAR_PSI = 8
"""Index of the steering angle psi in a version-2 car observation (after the state's rates)."""


def _negate_item(values: Any, index: int) -> None:
    """Negate ``values[index]`` when it is a number; anything else is left for validation."""
    if isinstance(values, list) and len(values) > index and _is_number(values[index]):
        values[index] = -values[index]


def _upgrade_2_to_3(path: Path, header: dict[str, Any]) -> RecordUpgrade:
    """Version 2's car steered positive to the left and had no rolling resistance (see above)."""
    env = header.get("env")
    header["version"] = 3
    if not (isinstance(env, dict) and env.get("id") == CAR_ENV_ID):
        return lambda line, record: None
    config = env.get("config")
    if isinstance(config, dict):
        config.setdefault("rolling_resistance_m_s2", 0.0)

    def record_upgrade(line: int, record: dict[str, Any]) -> None:
        if record.get("type") == "step":
            _negate_item(record.get("action"), V2_CAR_STEERING)
        if record.get("type") in ("reset", "step"):
            _negate_item(record.get("obs"), V2_CAR_PSI)

    return record_upgrade


UPGRADERS: dict[int, Callable[[Path, dict[str, Any]], RecordUpgrade]] = {
    1: _upgrade_1_to_2,
    2: _upgrade_2_to_3,
}
"""UPGRADERS[v] rewrites a version-v header (in place) as version v + 1 and returns the
rewrite of each later record, so that a file is upgraded as it is read, a record at a time."""


def upgrade(path: Path, header: dict[str, Any]) -> tuple[int, RecordUpgrade | None]:
    """Bring a decoded header of any known version up to `FORMAT_VERSION`; return its version
    and the rewrite of every later record (None for a current file)."""
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise _fail(path, 1, f"header version must be an integer, got {version!r:.40}")
    if version > FORMAT_VERSION:
        raise _fail(
            path,
            1,
            f"format version {version} is newer than this PeG Studio reads (up to "
            f"{FORMAT_VERSION}); upgrade PeG Studio to read it",
        )
    if version < 1:
        raise _fail(path, 1, f"unknown format version {version} (known: 1..{FORMAT_VERSION})")
    original = version
    steps: list[RecordUpgrade] = []
    while version < FORMAT_VERSION:
        steps.append(UPGRADERS[version](path, header))
        version = header["version"]
    if not steps:
        return original, None

    def record_upgrade(line: int, record: dict[str, Any]) -> None:
        for step in steps:
            step(line, record)

    return original, record_upgrade
