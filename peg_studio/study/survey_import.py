"""A rating survey run in an online questionnaire tool, its CSV export read into the ratings
file that `peg-studio learn --ratings` reads (the one `study export` writes).

The tool's export has one row per respondent and one column per question; the questions
are told apart by their column names (the "export tag" or "question id" most tools let
you set), written ``BATCH|DEMO|SPEC``:

- ``BATCH|DEMO|SPEC``: the 1-5 rating of spec SPEC for demonstration DEMO (a session file,
  as the ratings file should name it: relative to where the ratings file is written);
- ``BATCH|overall``: the batch's overall rating 1-3;
- ``BATCH|priority``: the specs in priority order, ``a>b>c`` — or one column per spec,
  ``BATCH|priority|SPEC``, holding its rank (1 = most important), as rank questions export;
- the rater's id and the attention check: the columns named by `rater_column` and
  `attention_column` (the right answer `attention_answer`).

Other columns (time stamps, consent, ...) are ignored. Numbers only: export the tool's
numeric values, not the answer labels.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from peg_studio.errors import FileFormatError
from peg_studio.study.export import RATINGS_COLUMNS, write_csv

__all__ = ["SurveyColumns", "import_survey_csv", "write_ratings"]

SEPARATOR = "|"


@dataclass(frozen=True)
class SurveyColumns:
    rater: str = "rater"
    attention: str | None = None
    attention_answer: int | None = None


def import_survey_csv(
    path: str | Path, columns: SurveyColumns = SurveyColumns()
) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """(the specs, one ratings row per respondent x demonstration) from a tool's CSV export.

    Raises FileFormatError naming file:line and the column for a missing rater column, a
    rating that is not a number in its range, a priority that does not order every spec.
    """
    path = Path(path)
    try:
        text = path.read_text("utf-8-sig")
    except (OSError, UnicodeDecodeError) as error:
        raise FileFormatError(
            path, f"cannot read as UTF-8 CSV ({error}); export it as CSV"
        ) from None
    reader = csv.DictReader(io.StringIO(text))
    header = reader.fieldnames or []
    if columns.rater not in header:
        raise FileFormatError(
            path, f"no column {columns.rater!r} for the rater's id; name it with --rater-column", 1
        )
    if columns.attention is not None and columns.attention not in header:
        raise FileFormatError(path, f"no attention-check column {columns.attention!r}", 1)
    layout = _layout(path, header)
    specs = tuple(
        dict.fromkeys(
            spec for batch in layout.values() for demo in batch["demos"].values() for spec in demo
        )
    )
    rows: list[dict[str, Any]] = []
    for row in reader:
        line = reader.line_num
        rater = row[columns.rater].strip()
        if not rater:
            raise FileFormatError(path, f"column {columns.rater!r}: empty rater id", line)
        attention = ""
        if columns.attention is not None:
            answer = _number(path, line, columns.attention, row[columns.attention], 1, 5)
            attention = "pass" if answer == columns.attention_answer else "fail"
        for batch, parts in layout.items():
            overall = _number(path, line, parts["overall"], row[parts["overall"]], 1, 3)
            priority = _priority(path, line, batch, parts, row)
            for demo, spec_columns in parts["demos"].items():
                rows.append(
                    {
                        "rater": rater,
                        "condition": "",
                        "block": "",
                        "batch": batch,
                        "demo": demo,
                        "attention": attention,
                        "overall": overall,
                        "priority": ">".join(priority),
                        **{
                            spec: _number(path, line, column, row[column], 1, 5)
                            for spec, column in spec_columns.items()
                        },
                    }
                )
    if not rows:
        raise FileFormatError(path, "no respondent; expected one row per rater")
    return specs, rows


def _layout(path: Path, header: Sequence[str]) -> dict[str, dict[str, Any]]:
    """batch -> {"overall": column, "priority": column or {spec: column}, "demos": {demo:
    {spec: column}}}, from the ``BATCH|...`` column names; every batch complete."""
    layout: dict[str, dict[str, Any]] = {}
    for name in header:
        parts = name.split(SEPARATOR)
        if len(parts) < 2:
            continue
        entry = layout.setdefault(parts[0], {"overall": None, "priority": {}, "demos": {}})
        if parts[1:] == ["overall"]:
            entry["overall"] = name
        elif parts[1:] == ["priority"]:
            entry["priority"] = name
        elif parts[1] == "priority" and len(parts) == 3 and isinstance(entry["priority"], dict):
            entry["priority"][parts[2]] = name
        elif len(parts) == 3:
            entry["demos"].setdefault(parts[1], {})[parts[2]] = name
        else:
            raise FileFormatError(
                path, f"column {name!r} is not BATCH|DEMO|SPEC, BATCH|overall or BATCH|priority", 1
            )
    if not layout:
        raise FileFormatError(
            path, "no BATCH|DEMO|SPEC columns; name the survey's questions that way", 1
        )
    for batch, found in layout.items():
        if not found["demos"]:
            raise FileFormatError(path, f"batch {batch!r} has no BATCH|DEMO|SPEC column", 1)
        specs = {tuple(sorted(columns)) for columns in found["demos"].values()}
        if len(specs) != 1:
            raise FileFormatError(
                path, f"batch {batch!r}: its demonstrations are rated on different specs", 1
            )
        if found["overall"] is None:
            raise FileFormatError(path, f"no column {batch}|overall (the batch's rating 1-3)", 1)
        wanted = next(iter(specs))
        if not found["priority"] or (
            isinstance(found["priority"], dict) and tuple(sorted(found["priority"])) != wanted
        ):
            raise FileFormatError(
                path, f"no {batch}|priority column (a>b>c) or {batch}|priority|SPEC per spec", 1
            )
        found["specs"] = wanted
    return layout


def _number(path: Path, line: int, column: str, text: str, low: int, high: int) -> int:
    try:
        value = int(text.strip())
    except ValueError:
        value = None
    if value is None or not low <= value <= high:
        raise FileFormatError(
            path,
            f"column {column!r}: {text.strip()!r} is not a whole number in {low}..{high}; "
            "export the tool's numeric values",
            line,
        )
    return value


def _priority(
    path: Path, line: int, batch: str, parts: Mapping[str, Any], row: Mapping[str, str]
) -> list[str]:
    specs = parts["specs"]
    priority = parts["priority"]
    if isinstance(priority, str):
        order = [name.strip() for name in row[priority].split(">")]
    else:
        ranks = {
            spec: _number(path, line, column, row[column], 1, len(specs))
            for spec, column in priority.items()
        }
        order = sorted(ranks, key=ranks.__getitem__)
        if sorted(ranks.values()) != list(range(1, len(specs) + 1)):
            order = []
    if sorted(order) != list(specs):
        raise FileFormatError(
            path, f"batch {batch!r}: the priority does not order {', '.join(specs)} once each", line
        )
    return order


def write_ratings(path: str | Path, specs: tuple[str, ...], rows: list[dict[str, Any]]) -> Path:
    """The ratings file (`learn --ratings` input): the survey columns, then one per spec."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_csv(path, (*RATINGS_COLUMNS, *specs), rows)
    return path
