"""A study protocol, loaded strictly from a TOML file: blocks of trials, ratings, counterbalancing.

A study file (bundled ones in `assets/studies/`) has these top-level keys:

- `id` (a short name: letters, digits, ``-``, ``_``), `title`, `description` (optional);
- `seed` (whole number, default 0): every trial's env seed derives from it;
- `order`: "latin-square" (the blocks that are counterbalanced follow a balanced Latin
  square over participants) or "fixed" (the file's order for everyone);
- `sound` (default false): a tone at each trial's start, end and hard-spec violation,
  besides the visual cues;
- `conditions` (array of tables, optional): `name`, `description`, `input` (the input
  device for every recording block under this condition); one "default" condition without;
- `blocks` (array of tables, in order), each either a recording block (`kind = "record"`,
  the default): `name`, `task` (a bundled task or a .toml path relative to the study file),
  `input` (a device spec: keyboard, mouse, wheel, ...), `practice` and `trials` (counts),
  `instructions` (text; ``**bold**`` lines and blank-line paragraphs), `image` (optional,
  relative to the study file), `show_scores`, `show_specs` (what the participant sees,
  default false), `counterbalance` (default true: takes part in the Latin square), and an
  optional `[blocks.questionnaire]` of Likert `items` (`id`, `text`, `scale` 2..10,
  `labels` [low, high]) asked after the block;
  or a rating block (`kind = "rating"`): `name`, `task`, `demonstrations` (session files or
  globs relative to the study file), `batch_size` (default 5), `instructions`, and
  `[blocks.attention_check]` (`question`, `answer` on the Likert scale).

Every error names the file, the line and the fix (`ConfigError`).

Example:
    >>> study = load_study("grid")
    >>> study.id, [block.name for block in study.blocks]
    ('grid-paper', ['grid-5x5', 'grid-8x8', 'grid-15x15'])
"""

from __future__ import annotations

import glob
import hashlib
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from peg_studio.errors import ConfigError, PegError
from peg_studio.input.sources import SOURCE_KINDS
from peg_studio.paths import ASSETS_DIR
from peg_studio.tasks import Task, load_task

__all__ = [
    "BLOCK_KINDS",
    "ORDERS",
    "STUDIES_DIR",
    "AttentionCheck",
    "Block",
    "Condition",
    "LikertItem",
    "Study",
    "list_studies",
    "load_study",
]

STUDIES_DIR = ASSETS_DIR / "studies"
ORDERS = ("latin-square", "fixed")
BLOCK_KINDS = ("record", "rating")
STUDY_KEYS = ("id", "title", "description", "seed", "order", "sound", "conditions", "blocks")
CONDITION_KEYS = ("name", "description", "input")
RECORD_KEYS = (
    "kind",
    "name",
    "task",
    "input",
    "practice",
    "trials",
    "instructions",
    "image",
    "show_scores",
    "show_specs",
    "counterbalance",
    "questionnaire",
)
RATING_KEYS = (
    "kind",
    "name",
    "task",
    "demonstrations",
    "batch_size",
    "instructions",
    "image",
    "counterbalance",
    "attention_check",
)
QUESTIONNAIRE_KEYS = ("items",)
ITEM_KEYS = ("id", "text", "scale", "labels")
ATTENTION_KEYS = ("question", "answer")
DEFAULT_BATCH = 5
"""Demonstrations per rating batch: the paper's survey showed five at a time."""
LIKERT_POINTS = 5
MAX_TRIALS = 1000
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,39}")
_REQUIRED = object()


@dataclass(frozen=True)
class LikertItem:
    """One questionnaire item: agree on a scale 1..`scale`, `labels` naming its two ends."""

    id: str
    text: str
    scale: int = LIKERT_POINTS
    labels: tuple[str, str] = ("strongly disagree", "strongly agree")


@dataclass(frozen=True)
class AttentionCheck:
    """A question with one right answer on the 1..5 scale; a wrong answer marks a careless rater."""

    question: str
    answer: int


@dataclass(frozen=True)
class Condition:
    name: str
    description: str = ""
    input: str | None = None
    """The input device of every recording block under this condition (None: the block's)."""


@dataclass(frozen=True, eq=False)
class Block:
    """One block of a study: trials recorded on a task, or batches of demonstrations rated."""

    name: str
    kind: str
    task: Task
    instructions: str
    image: Path | None
    counterbalance: bool
    input: str = "keyboard"
    practice: int = 0
    trials: int = 0
    show_scores: bool = False
    show_specs: bool = False
    questionnaire: tuple[LikertItem, ...] = ()
    demonstrations: tuple[Path, ...] = ()
    batch_size: int = DEFAULT_BATCH
    attention_check: AttentionCheck | None = None

    @property
    def rating(self) -> bool:
        return self.kind == "rating"

    def batches(self) -> tuple[tuple[Path, ...], ...]:
        """The demonstrations in batches of `batch_size` (the last may be smaller)."""
        size = self.batch_size
        items = self.demonstrations
        return tuple(items[start : start + size] for start in range(0, len(items), size))


@dataclass(frozen=True, eq=False)
class Study:
    """A validated, read-only study protocol."""

    id: str
    title: str
    description: str
    path: Path
    file_hash: str
    """sha256 hex digest of the study file's bytes, recorded in every participant's log."""
    seed: int
    order: str
    conditions: tuple[Condition, ...]
    blocks: tuple[Block, ...]
    sound: bool = False

    def block(self, name: str) -> Block:
        for block in self.blocks:
            if block.name == name:
                return block
        names = ", ".join(block.name for block in self.blocks)
        raise ConfigError(f"study {self.id!r} has no block {name!r}; its blocks: {names}")

    def condition(self, name: str) -> Condition:
        for condition in self.conditions:
            if condition.name == name:
                return condition
        names = ", ".join(condition.name for condition in self.conditions)
        raise ConfigError(f"study {self.id!r} has no condition {name!r}; choose one of: {names}")

    @property
    def tasks(self) -> tuple[Task, ...]:
        """The distinct tasks of the blocks, in block order."""
        found: dict[Path, Task] = {}
        for block in self.blocks:
            found.setdefault(block.task.path, block.task)
        return tuple(found.values())


def list_studies() -> list[Study]:
    """Every bundled study (assets/studies/*.toml), sorted by file name."""
    return [load_study(path) for path in sorted(STUDIES_DIR.glob("*.toml"))]


def load_study(name_or_path: str | Path) -> Study:
    """Load and validate a study by bundled name ("grid") or by the path of its .toml file."""
    path = _resolve(name_or_path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ConfigError(f"cannot read study file {path}: {error.strerror}") from None
    try:
        text = data.decode("utf-8")
        table = tomllib.loads(text)
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not UTF-8 text; save the study file as UTF-8") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(
            f"{path}: not valid TOML ({error}); fix the syntax at that line"
        ) from None
    return _Loader(path, text).study(table, hashlib.sha256(data).hexdigest())


def _resolve(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ConfigError(f"study file {path} not found; give the path of a .toml file")
        return path
    bundled = STUDIES_DIR / f"{name_or_path}.toml"
    if bundled.exists():
        return bundled
    names = sorted(p.stem for p in STUDIES_DIR.glob("*.toml"))
    raise ConfigError(
        f"unknown study {str(name_or_path)!r}; bundled studies: {', '.join(names)} "
        "(or give the path of a .toml file)"
    )


class _Lines:
    """Where each key of a TOML file is written: (key path) -> 1-based line.

    A key path is a tuple of names and array-of-tables indices, ("blocks", 1, "trials").
    Only what a study file uses is understood: `[table]`, `[[array]]` headers (nested
    ones too) and `key = value` lines; a path not found falls back to its nearest parent.
    """

    _HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-]+)\s*\]\]?")
    _KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+)\s*=")

    def __init__(self, text: str) -> None:
        self.lines: dict[tuple[Any, ...], int] = {}
        counts: dict[tuple[Any, ...], int] = {}
        table: tuple[Any, ...] = ()
        depth = 0  # open brackets of a multi-line value: its lines hold no keys of the table
        in_string = False
        for number, line in enumerate(text.splitlines(), start=1):
            if line.count('"""') % 2 == 1:
                in_string = not in_string
                if in_string and (match := self._KEY.match(line)) and depth == 0:
                    self.lines.setdefault((*table, match.group(1)), number)
                continue
            if in_string:
                continue
            if depth == 0 and (header := self._HEADER.match(line)):
                names = header.group(2).split(".")
                table = self._resolve(names, counts)
                if header.group(1) == "[[":
                    base = table
                    index = counts.get(base, 0)
                    counts[base] = index + 1
                    table = (*base, index)
                self.lines.setdefault(table, number)
                continue
            if depth == 0 and (match := self._KEY.match(line)):
                self.lines.setdefault((*table, match.group(1)), number)
            depth = max(depth + line.count("[") + line.count("{"), 0)
            depth = max(depth - line.count("]") - line.count("}"), 0)

    @staticmethod
    def _resolve(names: Sequence[str], counts: Mapping[tuple[Any, ...], int]) -> tuple[Any, ...]:
        """A dotted header's path, each array of tables on the way taken at its last element."""
        path: tuple[Any, ...] = ()
        for index, name in enumerate(names):
            path = (*path, name)
            if index < len(names) - 1 and path in counts:
                path = (*path, counts[path] - 1)
        return path

    def of(self, path: tuple[Any, ...]) -> int | None:
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return None


class _Loader:
    """Builds a `Study` from its parsed table; every error says file:line: problem; fix."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = _Lines(text)

    def error(self, where: tuple[Any, ...], message: str) -> ConfigError:
        line = self.lines.of(where)
        name = ".".join(str(part) if isinstance(part, str) else f"[{part}]" for part in where)
        name = name.replace(".[", "[")
        place = f"{self.path}:{line}" if line is not None else str(self.path)
        return ConfigError(f"{place}: {name + ': ' if name else ''}{message}")

    def keys(self, table: Mapping[str, Any], valid: Sequence[str], where: tuple[Any, ...]) -> None:
        unknown = sorted(set(table) - set(valid))
        if unknown:
            raise self.error(
                (*where, unknown[0]),
                f"unknown key {unknown[0]!r}; valid keys: {', '.join(valid)} (rename or remove it)",
            )

    def get(
        self,
        table: Mapping[str, Any],
        key: str,
        kind: type | tuple[type, ...],
        where: tuple[Any, ...],
        default: Any = _REQUIRED,
        example: str = "",
    ) -> Any:
        if key not in table:
            if default is not _REQUIRED:
                return default
            raise self.error(where, f"missing key {key!r}; add {example or key + ' = ...'}")
        value = table[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not isinstance(value, kinds) or (bool not in kinds and isinstance(value, bool)):
            wanted = " or ".join(k.__name__ for k in kinds)
            raise self.error(
                (*where, key),
                f"must be a {wanted}, got {value!r}; write {example or key + ' = ...'}",
            )
        return value

    def count(
        self, table: Mapping[str, Any], key: str, where: tuple[Any, ...], low: int, high: int
    ) -> int:
        value: int = self.get(table, key, int, where, default=low, example=f"{key} = {low}")
        if not low <= value <= high:
            raise self.error(
                (*where, key), f"{value} is out of range; write a whole number in {low}..{high}"
            )
        return value

    def name(self, table: Mapping[str, Any], key: str, where: tuple[Any, ...]) -> str:
        value: str = self.get(table, key, str, where, example=f'{key} = "block-1"')
        if not _NAME.fullmatch(value):
            raise self.error(
                (*where, key),
                f"{value!r} is not a short name; use letters, digits, - and _ (at most 40)",
            )
        return value

    # --- the study ----------------------------------------------------------------------------

    def study(self, table: Mapping[str, Any], file_hash: str) -> Study:
        self.keys(table, STUDY_KEYS, ())
        order = self.get(table, "order", str, (), default="latin-square")
        if order not in ORDERS:
            raise self.error(("order",), f"unknown order {order!r}; write one of {ORDERS}")
        seed = self.get(table, "seed", int, (), default=0, example="seed = 0")
        if seed < 0:
            raise self.error(("seed",), f"{seed} is negative; write a whole number >= 0")
        raw_blocks = self.get(table, "blocks", list, (), example="[[blocks]] tables")
        if not raw_blocks:
            raise self.error(("blocks",), "a study needs at least one [[blocks]] table")
        blocks = tuple(self.block(raw, ("blocks", index)) for index, raw in enumerate(raw_blocks))
        seen: set[str] = set()
        for index, block in enumerate(blocks):
            if block.name in seen:
                raise self.error(
                    ("blocks", index, "name"),
                    f"a second block named {block.name!r}; give every block its own name",
                )
            seen.add(block.name)
        return Study(
            id=self.name(table, "id", ()),
            title=self.get(table, "title", str, (), example='title = "..."'),
            description=self.get(table, "description", str, (), default=""),
            path=self.path.resolve(),
            file_hash=file_hash,
            seed=seed,
            order=order,
            conditions=self.conditions(table),
            blocks=blocks,
            sound=self.get(table, "sound", bool, (), default=False, example="sound = true"),
        )

    def conditions(self, table: Mapping[str, Any]) -> tuple[Condition, ...]:
        raw = self.get(table, "conditions", list, (), default=[], example="[[conditions]] tables")
        if not raw:
            return (Condition("default"),)
        conditions = []
        for index, item in enumerate(raw):
            where = ("conditions", index)
            if not isinstance(item, dict):
                raise self.error(where, 'expected a table; write [[conditions]] name = "..."')
            self.keys(item, CONDITION_KEYS, where)
            device = self.get(item, "input", str, where, default=None)
            if device is not None:
                self.device(device, (*where, "input"))
            conditions.append(
                Condition(
                    name=self.name(item, "name", where),
                    description=self.get(item, "description", str, where, default=""),
                    input=device,
                )
            )
        names = [condition.name for condition in conditions]
        for index, name in enumerate(names):
            if names.index(name) != index:
                raise self.error(
                    ("conditions", index, "name"), f"a second condition named {name!r}; rename it"
                )
        return tuple(conditions)

    def device(self, spec: str, where: tuple[Any, ...]) -> None:
        kind = spec.partition(":")[0]
        if kind not in SOURCE_KINDS:
            raise self.error(
                where, f"unknown input {spec!r}; write one of {', '.join(SOURCE_KINDS)}"
            )

    def block(self, raw: Any, where: tuple[Any, ...]) -> Block:
        if not isinstance(raw, dict):
            raise self.error(where, 'expected a table; write [[blocks]] name = "..."')
        kind = self.get(raw, "kind", str, where, default="record")
        if kind not in BLOCK_KINDS:
            raise self.error(
                (*where, "kind"), f"unknown block kind {kind!r}; write one of {BLOCK_KINDS}"
            )
        self.keys(raw, RECORD_KEYS if kind == "record" else RATING_KEYS, where)
        common = {
            "name": self.name(raw, "name", where),
            "kind": kind,
            "task": self.task(raw, where),
            "instructions": self.get(raw, "instructions", str, where, default=""),
            "image": self.file(raw, "image", where),
            "counterbalance": self.get(raw, "counterbalance", bool, where, default=True),
        }
        if kind == "rating":
            return Block(
                **common,
                demonstrations=self.demonstrations(raw, where),
                batch_size=self.count(raw, "batch_size", where, 1, 20)
                if "batch_size" in raw
                else DEFAULT_BATCH,
                attention_check=self.attention(raw, where),
            )
        device = self.get(raw, "input", str, where, example='input = "keyboard"')
        self.device(device, (*where, "input"))
        practice = self.count(raw, "practice", where, 0, MAX_TRIALS)
        trials = self.count(raw, "trials", where, 0, MAX_TRIALS)
        if practice + trials == 0:
            raise self.error(where, "a block without trials; write trials = 1 or more")
        return Block(
            **common,
            input=device,
            practice=practice,
            trials=trials,
            show_scores=self.get(raw, "show_scores", bool, where, default=False),
            show_specs=self.get(raw, "show_specs", bool, where, default=False),
            questionnaire=self.questionnaire(raw, where),
        )

    def task(self, raw: Mapping[str, Any], where: tuple[Any, ...]) -> Task:
        name = self.get(raw, "task", str, where, example='task = "grid-8x8"')
        reference: str | Path = name
        if name.endswith(".toml"):
            reference = self.path.parent / name
        try:
            return load_task(reference)
        except PegError as error:
            raise self.error((*where, "task"), f"{error}") from None

    def file(self, raw: Mapping[str, Any], key: str, where: tuple[Any, ...]) -> Path | None:
        name: str | None = self.get(raw, key, str, where, default=None)
        if name is None:
            return None
        path = self.path.parent / name
        if not path.is_file():
            raise self.error(
                (*where, key), f"no file {path}; give a path relative to the study file"
            )
        return path.resolve()

    def demonstrations(self, raw: Mapping[str, Any], where: tuple[Any, ...]) -> tuple[Path, ...]:
        patterns = self.get(
            raw, "demonstrations", list, where, example='demonstrations = ["demos/*.pegs"]'
        )
        found: list[Path] = []
        for pattern in patterns:
            if not isinstance(pattern, str):
                raise self.error(
                    (*where, "demonstrations"), f"{pattern!r} is not a file name or glob in quotes"
                )
            matches = sorted(glob.glob(str(self.path.parent / pattern)))
            if not matches:
                raise self.error(
                    (*where, "demonstrations"),
                    f"{pattern!r} names no file; give session files relative to the study file",
                )
            found.extend(Path(match).resolve() for match in matches)
        unique = tuple(dict.fromkeys(found))
        if not unique:
            raise self.error((*where, "demonstrations"), "no demonstration to rate; list some")
        return unique

    def attention(self, raw: Mapping[str, Any], where: tuple[Any, ...]) -> AttentionCheck | None:
        if "attention_check" not in raw:
            return None
        at = (*where, "attention_check")
        item = self.get(raw, "attention_check", dict, where)
        self.keys(item, ATTENTION_KEYS, at)
        answer = self.count(item, "answer", at, 1, LIKERT_POINTS) if "answer" in item else None
        if answer is None:
            raise self.error(at, "missing key 'answer'; add answer = 2 (the right rating)")
        return AttentionCheck(
            question=self.get(item, "question", str, at, example='question = "Rate this 2."'),
            answer=answer,
        )

    def questionnaire(
        self, raw: Mapping[str, Any], where: tuple[Any, ...]
    ) -> tuple[LikertItem, ...]:
        if "questionnaire" not in raw:
            return ()
        at = (*where, "questionnaire")
        table = self.get(raw, "questionnaire", dict, where)
        self.keys(table, QUESTIONNAIRE_KEYS, at)
        items = self.get(table, "items", list, at, example="[[blocks.questionnaire.items]]")
        built = []
        for index, item in enumerate(items):
            here = (*at, "items", index)
            if not isinstance(item, dict):
                raise self.error(here, "expected a table; write [[blocks.questionnaire.items]]")
            self.keys(item, ITEM_KEYS, here)
            labels = self.get(
                item, "labels", list, here, default=["strongly disagree", "strongly agree"]
            )
            if len(labels) != 2 or not all(isinstance(label, str) for label in labels):
                raise self.error(
                    (*here, "labels"), 'expected two texts; write labels = ["low", "high"]'
                )
            built.append(
                LikertItem(
                    id=self.name(item, "id", here),
                    text=self.get(item, "text", str, here, example='text = "It was easy."'),
                    scale=self.count(item, "scale", here, 2, 10)
                    if "scale" in item
                    else LIKERT_POINTS,
                    labels=(labels[0], labels[1]),
                )
            )
        ids = [item.id for item in built]
        for index, name in enumerate(ids):
            if ids.index(name) != index:
                raise self.error(
                    (*at, "items", index, "id"), f"a second item {name!r}; give each its own id"
                )
        if not built:
            raise self.error(
                at, "a questionnaire without items; add [[blocks.questionnaire.items]]"
            )
        return tuple(built)
