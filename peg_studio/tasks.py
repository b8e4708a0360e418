"""A task is an environment plus its STL specifications, loaded strictly from a TOML file.

A task file (`assets/tasks/NAME.toml`) has these top-level keys:

- `description` (string), `env_id` (a registered env id, e.g. "peg_studio/GridWorld-v0");
- `env_config` (table): keyword arguments of the env, checked against its config dataclass;
- `signals` (table, optional): declarations `NAME = { unit = "m", type = "real" }`
  (`type` optional, "real" or "integer"), each checked against what the env declares
  (its `SIGNALS`); with this table, formulas may use only the declared signals;
- `formulas` (table, optional): named sub-formulas, `near_goal = "d_goal < 1"`, used by
  name in specs' formulas and in each other (`F[0, T_goal](near_goal)`); each must be a
  formula of its own and be used;
- `specs` (array of tables): `name`, `formula` (STL text; its `formula` attribute is the
  text with the named sub-formulas written out), `hard` (bool, default false),
  `scale` (tanh scale > 0, default 1), `description`, `question` (optional: the spec in
  plain language, as a rating survey asks it, one line of at most 160 characters);
- `manual_dag` (array of [from, to] spec-name pairs): the hand-written performance
  graph of the manual baseline; it must be acyclic.

Time bounds: when the env has a control period (`step_seconds`, the car), a
bound needs a unit, `[0, 2s]` or `[0, 20 samples]` (0 needs none); without one
(the grid) a bare number counts steps (docs/method.md §1.1).

Anything else, a formula that does not parse or uses a signal or constant the
env does not provide, a bound without a unit where the env has a period, or a
bad DAG is a ConfigError naming the file and key.

Example:
    >>> task = load_task("grid-8x8")
    >>> task.spec_names
    ('avoid_obstacles', 'reach_goal', 'reach_goal_fast')
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import re
import tomllib
import types
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import gymnasium
import networkx as nx

from peg_studio.errors import ConfigError, PegError
from peg_studio.paths import TASKS_DIR
from peg_studio.sim.config import config_from_mapping
from peg_studio.sim.signals import SIGNAL_TYPES, Signal
from peg_studio.stl import (
    Formula,
    check_bounds,
    check_monitorable,
    param_names,
    parse,
    signal_names,
)
from peg_studio.stl.parser import tokenize
from peg_studio.untrusted import read_regular_file
from peg_studio.worlds import env_ids

__all__ = [
    "DEFAULT_TASK",
    "TASKS_DIR",
    "Spec",
    "Task",
    "list_tasks",
    "load_task",
    "session_task_file",
]

DEFAULT_TASK = "grid-8x8"
TASK_KEYS = ("description", "env_id", "env_config", "signals", "formulas", "specs", "manual_dag")
SPEC_KEYS = ("name", "formula", "hard", "scale", "description", "question")
QUESTION_MAX = 160
"""Characters a spec's plain-language question may have: one line a rater reads at a glance."""
SIGNAL_KEYS = ("unit", "type")
MAX_TASK_FILE_BYTES = 1 << 20
"""A task file is a few kB; a larger one is refused unread."""
MAX_SPECS = 64
"""Specs of one task at most: every batch scores each, the graph has one node each (and up
to n^2 edges), and a drawing of more is no longer legible."""
MAX_FORMULA_CHARS = 2000
"""A formula's text at most, its named sub-formulas expanded: deep or long formulas (1000
conjunctions) would exhaust the evaluator's recursion; split such a spec into several."""
_REQUIRED = object()


@dataclass(frozen=True)
class Spec:
    """One STL specification of a task; `scale` is the tanh scale c_j of docs/method.md §2."""

    name: str
    formula: str
    hard: bool = False
    scale: float = 1.0
    description: str = ""
    question: str = ""
    """The spec asked in plain language ("Did the car keep 3 m from the obstacle?"); a rating
    survey shows it, or the description when there is none."""

    @cached_property
    def parsed(self) -> Formula:
        """The formula's AST, parsed once (scoring asks for it per batch of sessions)."""
        return parse(self.formula)


@dataclass(frozen=True, eq=False)
class Task:
    """A validated, read-only task; `env_config` is an immutable mapping."""

    name: str
    path: Path
    file_hash: str
    """sha256 hex digest of the task file's bytes, recorded in sessions."""
    description: str
    env_id: str
    env_config: Mapping[str, Any]
    specs: tuple[Spec, ...]
    manual_dag: tuple[tuple[str, str], ...]

    @property
    def spec_names(self) -> tuple[str, ...]:
        return tuple(spec.name for spec in self.specs)

    def spec(self, name: str) -> Spec:
        for spec in self.specs:
            if spec.name == name:
                return spec
        raise ConfigError(
            f"task {self.name!r} has no spec {name!r}; its specs: {', '.join(self.spec_names)}"
        )

    def params_for(self, recorded_map: Any) -> dict[str, float]:
        """The STL params (`T_goal`, ...) of an episode of this task played on `recorded_map`
        (a session header's `map`): from the task, and from the map where the env derives
        them, never from what a header claims.

        >>> load_task("grid-5x5").params_for(["SFF", "FHF", "FFG"])
        {'T_goal': 4.0}
        """
        params: dict[str, float] = _env_class(self.env_id).params_of_map(
            self.env_config, recorded_map
        )
        return params

    def make_env(self, seed: int | None = None, **config_overrides: Any) -> gymnasium.Env[Any, Any]:
        """A new `gymnasium.make` env with this task's config (overrides win).

        With a seed, the env and its action space are seeded (one `reset(seed=seed)`),
        so the caller's next `reset()` continues that stream deterministically.
        """
        env = gymnasium.make(self.env_id, **{**self.env_config, **config_overrides})
        if seed is not None:
            env.reset(seed=seed)
            env.action_space.seed(seed)
        return env


def list_tasks() -> list[Task]:
    """Every bundled task (assets/tasks/*.toml), sorted by name."""
    return [load_task(path) for path in sorted(TASKS_DIR.glob("*.toml"))]


_TASK_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def session_task_file(name: str, session_path: Path) -> Path:
    """The task file a session's header names: a bundled task, else a task file beside the
    session (same folder). A header is not trusted with a path (it could name a device, a
    FIFO or any file on disk), so a name that is not a plain file stem is refused.

    >>> session_task_file("grid-8x8", Path("shared/a.pegs")).name
    'grid-8x8.toml'
    """
    if not (_TASK_NAME.fullmatch(name) and ".." not in name):
        raise ConfigError(
            f"the session names the task {name[:60]!r}, which is not a task name (a session "
            "names a bundled task or a task file beside it); score it with --task FILE"
        )
    for folder in (TASKS_DIR, session_path.parent):
        path = folder / f"{name}.toml"
        if path.exists():
            return path
    names = sorted(p.stem for p in TASKS_DIR.glob("*.toml"))
    raise ConfigError(
        f"unknown task {name!r}: not a bundled task ({', '.join(names)}) and no {name}.toml "
        f"beside the session; score it with --task FILE"
    )


def load_task(name_or_path: str | Path) -> Task:
    """Load and validate a task by bundled name ("grid-8x8") or by file path (a regular file:
    a FIFO or a device is refused, not read)."""
    path = _resolve(name_or_path)
    data = read_regular_file(path, "task file", ConfigError, MAX_TASK_FILE_BYTES)
    try:
        table = tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ConfigError(f"{path.name}: not valid TOML: {error}") from error
    return _build_task(path, hashlib.sha256(data).hexdigest(), table)


def _resolve(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    bundled = TASKS_DIR / f"{name_or_path}.toml"
    if bundled.exists():
        return bundled
    names = sorted(p.stem for p in TASKS_DIR.glob("*.toml"))
    raise ConfigError(
        f"unknown task {str(name_or_path)!r}; bundled tasks: {', '.join(names)} "
        "(or give the path of a .toml file)"
    )


def _build_task(path: Path, file_hash: str, table: dict[str, Any]) -> Task:
    where = path.name
    _check_keys(table, TASK_KEYS, where)
    env_id = _require(table, "env_id", str, where)
    if env_id not in env_ids():
        raise ConfigError(
            f"{where}: env_id: unknown env {env_id!r}; valid env ids: {', '.join(env_ids())}"
        )
    env_config = _require(table, "env_config", dict, where, default={})
    env_class = _env_class(env_id)
    config_from_mapping(env_class.CONFIG, env_config, f"{where}: env_config")
    try:  # building the env checks what types cannot: maps, layouts, densities
        env = env_class(**env_config)
    except PegError as error:
        raise ConfigError(f"{where}: env_config: {error}") from error
    step_seconds = getattr(env, "step_seconds", None)  # None: bounds count steps
    env.close()
    signals_only = Vocabulary(
        provided=env_class.SIGNALS,
        signals=_build_signals(table, env_class, where),
        params=tuple(env_class.PARAMS),
        formulas={},
        step_seconds=step_seconds,
    )
    formulas = _build_formulas(table, signals_only, where)
    vocabulary = dataclasses.replace(signals_only, formulas=formulas)
    raw_specs = _require(table, "specs", list, where)
    if not raw_specs:
        raise ConfigError(f"{where}: specs: a task needs at least one [[specs]] table")
    if len(raw_specs) > MAX_SPECS:
        raise ConfigError(
            f"{where}: specs: {len(raw_specs)} specs, more than the {MAX_SPECS} a task may "
            "have; split the task"
        )
    specs = tuple(
        _build_spec(raw, f"{where}: specs[{index}]", vocabulary)
        for index, raw in enumerate(raw_specs)
    )
    _check_formulas_used(table, raw_specs, where)
    names = [spec.name for spec in specs]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"{where}: specs: duplicate spec name {duplicates[0]!r}")
    manual_dag = _build_dag(_require(table, "manual_dag", list, where, default=[]), names, where)
    return Task(
        name=path.stem,
        path=path.resolve(),
        file_hash=file_hash,
        description=_require(table, "description", str, where, default=""),
        env_id=env_id,
        env_config=_freeze(env_config),
        specs=specs,
        manual_dag=manual_dag,
    )


@dataclass(frozen=True)
class Vocabulary:
    """What a task's formulas may name: the signals (the declared ones when the file has a
    [signals] table, else all the env `provided`), the env's params, the named sub-formulas
    (expanded text by name), and the env's control period for the bounds."""

    provided: Mapping[str, Signal]
    signals: Mapping[str, Signal]
    params: tuple[str, ...]
    formulas: Mapping[str, str]
    step_seconds: float | None


def _build_signals(table: Mapping[str, Any], env_class: Any, where: str) -> Mapping[str, Signal]:
    """The [signals] declarations, each checked against the env's; all the env's without one."""
    provided: Mapping[str, Signal] = env_class.SIGNALS
    if "signals" not in table:
        return provided
    declared = {}
    for name, raw in _require(table, "signals", dict, where).items():
        key = f"{where}: signals.{name}"
        if name not in provided:
            raise ConfigError(
                f"{key}: unknown signal {name!r}; the env provides {_signal_list(provided)}"
            )
        actual = provided[name]
        fix = f'write {name} = {{ unit = "{actual.unit}", type = "{actual.type}" }}'
        if not isinstance(raw, dict):
            raise ConfigError(f"{key}: expected a table such as {{ unit = ... }}; {fix}")
        _check_keys(raw, SIGNAL_KEYS, key)
        unit = _require(raw, "unit", str, key)
        if unit != actual.unit:
            raise ConfigError(
                f"{key}: unit {unit!r}, but the env measures {name} in {actual.unit!r}; {fix}"
            )
        kind = _require(raw, "type", str, key, default=actual.type)
        if kind not in SIGNAL_TYPES:
            raise ConfigError(f"{key}: type {kind!r} is not one of {', '.join(SIGNAL_TYPES)}")
        if kind != actual.type:
            raise ConfigError(
                f"{key}: type {kind!r}, but the env's {name} is {actual.type!r}; {fix}"
            )
        declared[name] = actual
    return types.MappingProxyType(declared)


def _signal_list(signals: Mapping[str, Signal]) -> str:
    return ", ".join(f"{name} ({signal.unit})" for name, signal in signals.items()) or "(none)"


def _formula_references(text: str, names: Mapping[str, object]) -> list[str]:
    """The named sub-formulas that `text` uses, in order (text that does not tokenize uses none:
    parsing it reports the problem)."""
    try:
        tokens = tokenize(text)
    except PegError:
        return []
    return [token.text for token in tokens if token.kind == "name" and token.text in names]


def _substitute(text: str, formulas: Mapping[str, str]) -> str:
    """`text` with every named sub-formula replaced by its text, in parentheses unless the
    name already stands alone inside a pair: `F(near_goal)` becomes `F(d_goal < 1)`."""
    tokens = tokenize(text)
    pieces, last = [], 0
    for index, token in enumerate(tokens):
        if token.kind != "name" or token.text not in formulas:
            continue
        enclosed = index > 0 and tokens[index - 1].op == "(" and tokens[index + 1].op == ")"
        inner = formulas[token.text]
        pieces += [text[last : token.position], inner if enclosed else f"({inner})"]
        last = token.position + len(token.text)
    return "".join(pieces) + text[last:]


def _expand(text: str, formulas: Mapping[str, str], where: str) -> str:
    try:
        return _substitute(text, formulas)
    except PegError as error:
        raise ConfigError(f"{where}: {error}") from error


def _build_formulas(table: Mapping[str, Any], vocabulary: Vocabulary, where: str) -> dict[str, str]:
    """The [formulas] table, name -> text with the sub-formulas it uses expanded; each one is
    checked as a formula of its own, and a formula that uses itself is refused."""
    raw = _require(table, "formulas", dict, where, default={})
    for name, text in raw.items():
        key = f"{where}: formulas.{name}"
        if not isinstance(text, str):
            raise ConfigError(f'{key}: expected STL text such as "d_goal < 1", got {text!r}')
        if not name.isidentifier() or tokenize(name)[0].kind != "name":
            raise ConfigError(f"{key}: {name!r} is not usable as a name: use one like near_goal")
        if name in vocabulary.provided or name in vocabulary.params:
            raise ConfigError(
                f"{key}: {name!r} is a signal or param of the env: rename the formula"
            )
    graph = nx.DiGraph()
    graph.add_nodes_from(raw)
    graph.add_edges_from(
        (name, used) for name, text in raw.items() for used in _formula_references(text, raw)
    )
    if not nx.is_directed_acyclic_graph(graph):
        cycle = [u for u, _ in nx.find_cycle(graph)]
        raise ConfigError(
            f"{where}: formulas: {' -> '.join([*cycle, cycle[0]])} uses itself; "
            "a named formula can only use others defined without it"
        )
    expanded: dict[str, str] = {}
    for name in reversed(list(nx.topological_sort(graph))):
        key = f"{where}: formulas.{name}"
        expanded[name] = _expand(raw[name], expanded, key)
        _check_formula(expanded[name], raw[name], key, vocabulary)
    return expanded


def _check_formulas_used(table: Mapping[str, Any], raw_specs: list[Any], where: str) -> None:
    raw = table.get("formulas", {})
    used = set()
    pending = [name for spec in raw_specs for name in _formula_references(spec["formula"], raw)]
    while pending:
        name = pending.pop()
        if name not in used:
            used.add(name)
            pending += _formula_references(raw[name], raw)
    unused = [name for name in raw if name not in used]
    if unused:
        raise ConfigError(
            f"{where}: formulas.{unused[0]}: no spec uses it; use it in a formula or remove it"
        )


def _build_spec(raw: Any, where: str, vocabulary: Vocabulary) -> Spec:
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a table with keys {', '.join(SPEC_KEYS)}")
    _check_keys(raw, SPEC_KEYS, where)
    scale = _require(raw, "scale", (int, float), where, default=1.0)
    if isinstance(scale, bool) or not scale > 0:
        raise ConfigError(f"{where}: scale must be a number > 0, got {scale!r}")
    written = _require(raw, "formula", str, where)
    spec = Spec(
        name=_require(raw, "name", str, where),
        formula=_expand(written, vocabulary.formulas, f"{where}: formula"),
        hard=_require(raw, "hard", bool, where, default=False),
        scale=float(scale),
        description=_require(raw, "description", str, where, default=""),
        question=_require(raw, "question", str, where, default=""),
    )
    if len(spec.question) > QUESTION_MAX or not spec.question.isprintable():
        raise ConfigError(
            f"{where}: question must be one line of at most {QUESTION_MAX} characters; "
            "shorten it (the description can say more)"
        )
    if not spec.name.isidentifier():
        raise ConfigError(f"{where}: name {spec.name!r} must be an identifier like reach_goal")
    _check_formula(spec.formula, written, f"{where}: formula", vocabulary)
    return spec


def _check_formula(text: str, written: str, where: str, vocabulary: Vocabulary) -> None:
    """`text` (the `written` formula with its sub-formulas expanded) parses, fits the
    control period, can be monitored live, and names only the vocabulary's signals and
    params."""
    if len(text) > MAX_FORMULA_CHARS:
        raise ConfigError(
            f"{where}: the formula {written[:40]!r}... is {len(text):,} characters long "
            f"(sub-formulas expanded), more than {MAX_FORMULA_CHARS:,}; split it into "
            "several specs"
        )
    try:
        formula = parse(text)
        check_bounds(formula, vocabulary.step_seconds)
        check_monitorable(formula)
    except PegError as error:
        raise ConfigError(f"{where}: {error}") from error
    unknown_signals = sorted(signal_names(formula) - {*vocabulary.signals, *vocabulary.params})
    if unknown_signals:
        name = unknown_signals[0]
        if name in vocabulary.provided:
            unit = vocabulary.provided[name].unit
            raise ConfigError(
                f"{where}: signal {name!r} in {written!r} is not declared in [signals]: "
                f'add {name} = {{ unit = "{unit}" }}'
            )
        raise ConfigError(
            f"{where}: unknown signal {name!r} in {written!r}; "
            f"the env provides signals {', '.join(vocabulary.provided)} "
            f"and params {', '.join(vocabulary.params) or '(none)'}"
        )
    unknown_params = sorted(param_names(formula) - set(vocabulary.params))
    if unknown_params:
        raise ConfigError(
            f"{where}: unknown constant {unknown_params[0]!r} in {written!r}; "
            f"the env provides params {', '.join(vocabulary.params) or '(none)'}"
        )


def _build_dag(raw: list[Any], names: list[str], where: str) -> tuple[tuple[str, str], ...]:
    edges = []
    for index, edge in enumerate(raw):
        key = f"{where}: manual_dag[{index}]"
        if not (
            isinstance(edge, list) and len(edge) == 2 and all(isinstance(e, str) for e in edge)
        ):
            raise ConfigError(f'{key}: expected a pair of spec names like ["a", "b"], got {edge!r}')
        for end in edge:
            if end not in names:
                raise ConfigError(f"{key}: unknown spec {end!r}; specs: {', '.join(names)}")
        if edge[0] == edge[1]:
            raise ConfigError(f"{key}: edge from {edge[0]!r} to itself")
        edges.append((edge[0], edge[1]))
    graph = nx.DiGraph(edges)
    if not nx.is_directed_acyclic_graph(graph):
        cycle = " -> ".join(u for u, _ in nx.find_cycle(graph))
        raise ConfigError(
            f"{where}: manual_dag has a cycle ({cycle}); a performance graph is a DAG"
        )
    return tuple(edges)


def _env_class(env_id: str) -> Any:
    """The registered env's class, imported from its string entry point."""
    module_name, _, attr = str(gymnasium.spec(env_id).entry_point).partition(":")
    return getattr(importlib.import_module(module_name), attr)


def _check_keys(table: Mapping[str, Any], valid: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(valid)}")


def _require(
    table: Mapping[str, Any], key: str, kind: Any, where: str, default: Any = _REQUIRED
) -> Any:
    """`table[key]` checked to be a `kind`; `default` when absent, unless the key is required."""
    if key not in table:
        if default is not _REQUIRED:
            return default
        raise ConfigError(f"{where}: missing key {key!r}")
    value = table[key]
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        expected = getattr(kind, "__name__", "number")
        raise ConfigError(f"{where}: {key} must be a {expected}, got {value!r}")
    return value


def _freeze(value: Any) -> Any:
    if isinstance(value, dict):
        return types.MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    return value
