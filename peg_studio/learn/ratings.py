"""Human ratings as PeGLearn input: the JIGSAWS meta-file format and a generic CSV.

Where a task has no formal specification, ratings on a Likert scale (1..5)
stand in for STL robustness: each criterion is a node of the performance
graph and ``Z`` is the ratings mapped affinely to [0, 1] (docs/method.md §2-3).
A graph is learned per group (JIGSAWS: the self-claimed skill N, I or E) and
for all demonstrations together, as [1]_ does for the JIGSAWS knot-tying task.

References
----------
.. [1] A. G. Puranic, J. V. Deshmukh, S. Nikolaidis, "Learning Performance
   Graphs from Demonstrations via Task-Based Evaluations", IEEE RA-L 8(1),
   2023, supplement §IV.
.. [2] Y. Gao et al., "JHU-ISI Gesture and Skill Assessment Working Set
   (JIGSAWS)", MICCAI Workshop M2CAI, 2014.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import FileFormatError
from peg_studio.learn.graph import LearnedGraph, learn_graph

__all__ = [
    "JIGSAWS_CRITERIA",
    "LIKERT_RANGE",
    "SKILL_LEVELS",
    "SURVEY_COLUMNS",
    "RatingGraphs",
    "Ratings",
    "RatingsFormatError",
    "learn_rating_graphs",
    "ratings_z",
    "read_jigsaws_meta",
    "read_ratings",
    "read_ratings_csv",
]

JIGSAWS_CRITERIA = ("TR", "SNH", "TM", "FO", "P", "Q")
"""Modified-OSATS items in file order: respect for tissue, suture/needle handling,
time and motion, flow of operation, overall performance, quality of final product."""
SKILL_LEVELS = {"N": "novice", "I": "intermediate", "E": "expert"}
LIKERT_RANGE = (1.0, 5.0)
CSV_GROUP_COLUMN = "group"
CSV_NAME_COLUMNS = ("demo", "name", "trial")
SURVEY_COLUMNS = ("rater", "batch", "attention", "overall", "priority", "condition", "block")
"""A rating survey's columns besides the criteria (`peg-studio study export` writes them):
who rated, the batch shown together, the attention check (pass, fail or empty), the batch's
overall rating 1-3, the criteria by the rater's priority ("a>b>c"), the rater's condition
and the rating block."""
ATTENTION_VALUES = {"pass": True, "fail": False, "": None}


class RatingsFormatError(FileFormatError):
    """A ratings file with a malformed line; the message starts with ``file:line``."""

    def __init__(self, path: object, line: int | None, message: str) -> None:
        super().__init__(path, message, line)


@dataclass(frozen=True)
class Ratings:
    """Ratings of ``m`` demonstrations on ``n`` criteria, read from one file.

    Attributes
    ----------
    path : Path
    criteria : tuple of str, length n
        Column names, the node ids of the performance graph.
    demos : tuple of str, length m
        Demonstration (trial) names, in file order.
    groups : tuple of str, length m, or None
        Each demonstration's group (JIGSAWS skill letter); None without groups.
    values : numpy.ndarray, shape (m, n), read-only
        The ratings, within ``scale``.
    scale : (float, float)
        Lowest and highest possible rating.
    survey : dict of str to tuple, length m each
        A rating survey's columns (`SURVEY_COLUMNS` the file has), per row: ``rater``,
        ``batch``, ``condition``, ``block`` as text, ``attention`` as True, False or None,
        ``overall`` as an int, ``priority`` as a tuple of criteria.
    """

    path: Path
    criteria: tuple[str, ...]
    demos: tuple[str, ...]
    groups: tuple[str, ...] | None
    values: NDArray[np.float64] = field(repr=False)
    scale: tuple[float, float] = LIKERT_RANGE
    survey: dict[str, tuple[object, ...]] = field(default_factory=dict, repr=False)

    def careless_raters(self) -> tuple[str, ...]:
        """The raters who failed an attention check, in order of first appearance."""
        if "attention" not in self.survey:
            return ()
        raters = self.survey.get("rater", self.demos)
        attention = self.survey["attention"]
        return tuple(
            dict.fromkeys(str(r) for r, ok in zip(raters, attention, strict=True) if ok is False)
        )

    def select(self, rows: Sequence[int]) -> Ratings:
        """These rows only (indices), every column kept."""
        index = np.asarray(rows, dtype=int)
        values = self.values[index]
        values.setflags(write=False)
        return Ratings(
            path=self.path,
            criteria=self.criteria,
            demos=tuple(self.demos[i] for i in index),
            groups=None if self.groups is None else tuple(self.groups[i] for i in index),
            values=values,
            scale=self.scale,
            survey={name: tuple(column[i] for i in index) for name, column in self.survey.items()},
        )

    def attentive(self) -> Ratings:
        """The ratings without the careless raters' rows (every row of a rater who failed an
        attention check): what the analysis uses; the file keeps them."""
        careless = set(self.careless_raters())
        raters = self.survey.get("rater", ("",) * len(self.demos))
        return self.select([i for i, r in enumerate(raters) if r not in careless])

    def group_names(self) -> tuple[str, ...]:
        """The distinct groups in order of first appearance (empty without groups)."""
        return tuple(dict.fromkeys(self.groups or ()))

    def rows_of(self, group: str) -> NDArray[np.float64]:
        """Indices of the demonstrations in ``group``."""
        return np.array([i for i, g in enumerate(self.groups or ()) if g == group], dtype=int)


def ratings_z(values: object, scale: tuple[float, float] = LIKERT_RANGE) -> NDArray[np.float64]:
    """Map ratings affinely to [0, 1]: ``(r - low) / (high - low)`` (docs/method.md §2, no tanh).

    Examples
    --------
    >>> ratings_z([[1, 3, 5]])
    array([[0. , 0.5, 1. ]])
    """
    low, high = scale
    return (np.asarray(values, dtype=np.float64) - low) / (high - low)


def _frozen(values: list[list[float]], n: int) -> NDArray[np.float64]:
    array = np.array(values, dtype=np.float64).reshape(len(values), n)
    array.setflags(write=False)
    return array


def read_jigsaws_meta(path: str | Path) -> Ratings:
    """Read a JIGSAWS meta file (``meta_file_Knot_Tying.txt`` and the like).

    One trial per line, whitespace separated, no header: trial name, self-claimed
    skill ``N``/``I``/``E``, GRS total (the sum of the next six), then the six
    modified-OSATS ratings 1..5 in the order of :data:`JIGSAWS_CRITERIA`.
    Blank lines are skipped.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Ratings
        Groups are the skill letters.

    Raises
    ------
    RatingsFormatError
        Naming ``file:line`` for a wrong number of fields, an unknown skill
        letter, a rating that is not an integer in 1..5, or a GRS that is not
        the sum of the six ratings; or when the file has no trial.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "meta_file_Knot_Tying.txt")
    >>> _ = open(path, "w").write("Knot_Tying_B001\\tN\\t13\\t2\\t2\\t2\\t2\\t2\\t3\\n")
    >>> ratings = read_jigsaws_meta(path)
    >>> ratings.demos, ratings.groups, ratings.values.tolist()
    (('Knot_Tying_B001',), ('N',), [[2.0, 2.0, 2.0, 2.0, 2.0, 3.0]])
    """
    source = Path(path)
    expected = 3 + len(JIGSAWS_CRITERIA)
    demos: list[str] = []
    groups: list[str] = []
    values: list[list[float]] = []
    for number, line in enumerate(_read_lines(source), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != expected:
            raise RatingsFormatError(
                source,
                number,
                f"expected {expected} whitespace-separated fields (trial, skill N/I/E, GRS, "
                f"{' '.join(JIGSAWS_CRITERIA)}), found {len(fields)}",
            )
        name, skill, total, *items = fields
        if skill not in SKILL_LEVELS:
            raise RatingsFormatError(
                source, number, f"unknown skill letter {skill!r}; expected N, I or E"
            )
        ratings = [
            _likert_integer(source, number, criterion, text)
            for criterion, text in zip(JIGSAWS_CRITERIA, items, strict=True)
        ]
        grs = _integer(source, number, "GRS", total)
        if grs != sum(ratings):
            raise RatingsFormatError(
                source,
                number,
                f"GRS {grs} is not the sum of the six ratings ({sum(ratings)}); "
                "check the line against the original file",
            )
        demos.append(name)
        groups.append(skill)
        values.append([float(r) for r in ratings])
    if not demos:
        raise RatingsFormatError(source, None, "no trials; expected one trial per line")
    return Ratings(
        path=source,
        criteria=JIGSAWS_CRITERIA,
        demos=tuple(demos),
        groups=tuple(groups),
        values=_frozen(values, len(JIGSAWS_CRITERIA)),
    )


def read_ratings_csv(path: str | Path, *, scale: tuple[float, float] = LIKERT_RANGE) -> Ratings:
    """Read a generic ratings CSV: one row per demonstration, one column per criterion.

    The header names the columns. A column called ``group`` holds the group
    (optional); a column called ``demo``, ``name`` or ``trial`` the
    demonstration's name (optional; row numbers otherwise); every other column
    is a criterion whose values are numbers within ``scale``. A rating survey's columns
    (`SURVEY_COLUMNS`: rater, batch, attention, overall, priority, condition, block) are read
    into ``Ratings.survey``, one row per rater x demonstration.

    Parameters
    ----------
    path : str or Path
    scale : (float, float)
        The lowest and highest possible rating (Likert 1..5 by default).

    Returns
    -------
    Ratings

    Raises
    ------
    RatingsFormatError
        Naming ``file:line`` for a row with the wrong number of columns, a
        value that is not a number or lies outside ``scale``, an empty group;
        or for a header without criteria or with repeated names.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "ratings.csv")
    >>> _ = open(path, "w").write("demo,group,speed,care\\nrun1,A,5,1\\nrun2,A,2,4\\n")
    >>> ratings = read_ratings_csv(path)
    >>> ratings.criteria, ratings.groups, ratings.values.tolist()
    (('speed', 'care'), ('A', 'A'), [[5.0, 1.0], [2.0, 4.0]])
    """
    source = Path(path)
    low, high = scale
    reader = csv.reader(_read_lines(source))
    header = next(reader, None)
    if header is None:
        raise RatingsFormatError(source, None, "empty file; expected a header row")
    header = [name.strip() for name in header]
    lowered = [name.lower() for name in header]
    repeated = sorted({name for name in lowered if lowered.count(name) > 1})
    if repeated:
        raise RatingsFormatError(source, 1, f"repeated column names: {', '.join(repeated)}")
    group_index = lowered.index(CSV_GROUP_COLUMN) if CSV_GROUP_COLUMN in lowered else None
    name_index = next((lowered.index(c) for c in CSV_NAME_COLUMNS if c in lowered), None)
    survey_indices = {name: lowered.index(name) for name in SURVEY_COLUMNS if name in lowered}
    criterion_indices = [
        i
        for i in range(len(header))
        if i not in (group_index, name_index, *survey_indices.values())
    ]
    if not criterion_indices or any(not header[i] for i in criterion_indices):
        raise RatingsFormatError(
            source, 1, "the header needs named criterion columns besides demo and group"
        )
    demos: list[str] = []
    groups: list[str] = []
    values: list[list[float]] = []
    criteria = tuple(header[i] for i in criterion_indices)
    survey: dict[str, list[object]] = {name: [] for name in survey_indices}
    for row in reader:
        number = reader.line_num
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise RatingsFormatError(
                source, number, f"expected {len(header)} columns as in the header, found {len(row)}"
            )
        ratings = []
        for i in criterion_indices:
            value = _number(source, number, header[i], row[i])
            if not low <= value <= high:
                raise RatingsFormatError(
                    source,
                    number,
                    f"{header[i]} rating {row[i].strip()} is outside {low:g}..{high:g}",
                )
            ratings.append(value)
        if group_index is not None:
            group = row[group_index].strip()
            if not group:
                raise RatingsFormatError(source, number, "empty group; name every row's group")
            groups.append(group)
        for name, index in survey_indices.items():
            survey[name].append(_survey_cell(source, number, name, row[index].strip(), criteria))
        demos.append(row[name_index].strip() if name_index is not None else f"row{len(demos) + 1}")
        values.append(ratings)
    if not demos:
        raise RatingsFormatError(source, None, "no rows; expected one row per demonstration")
    return Ratings(
        path=source,
        criteria=criteria,
        demos=tuple(demos),
        groups=tuple(groups) if group_index is not None else None,
        values=_frozen(values, len(criterion_indices)),
        scale=(float(low), float(high)),
        survey={name: tuple(column) for name, column in survey.items()},
    )


def _survey_cell(
    source: Path, number: int, column: str, text: str, criteria: Sequence[str]
) -> object:
    """One survey cell as `Ratings.survey` keeps it; a bad one names file:line and the fix."""
    if column == "attention":
        if text.lower() not in ATTENTION_VALUES:
            raise RatingsFormatError(
                source, number, f"attention {text!r} is not pass, fail or empty"
            )
        return ATTENTION_VALUES[text.lower()]
    if column == "overall":
        value = _integer(source, number, "overall rating", text)
        if not 1 <= value <= 3:
            raise RatingsFormatError(source, number, f"overall rating {value} is outside 1..3")
        return value
    if column == "priority":
        order = tuple(name.strip() for name in text.split(">"))
        if sorted(order) != sorted(criteria):
            raise RatingsFormatError(
                source,
                number,
                f"priority {text!r} does not order every criterion once; write "
                f"{'>'.join(criteria)} in the rater's order",
            )
        return order
    if column in ("rater", "batch") and not text:
        raise RatingsFormatError(source, number, f"empty {column}; name every row's {column}")
    return text


def read_ratings(path: str | Path) -> Ratings:
    """Read either format: ``.csv`` as the generic CSV, anything else as a JIGSAWS meta file."""
    source = Path(path)
    if source.suffix.lower() == ".csv":
        return read_ratings_csv(source)
    return read_jigsaws_meta(source)


@dataclass(frozen=True)
class RatingGraphs:
    """Performance graphs learned from ratings: all demonstrations, and each group."""

    overall: LearnedGraph
    groups: dict[str, LearnedGraph]


def learn_rating_graphs(
    ratings: Ratings, *, aggregate: str = "sum", eps: float = 1e-9
) -> RatingGraphs:
    """Learn the overall graph and one graph per group from ratings.

    Parameters
    ----------
    ratings : Ratings
    aggregate : {"sum", "votes"}
        As in :func:`peg_studio.learn.graph.learn_graph`.
    eps : float

    Returns
    -------
    RatingGraphs
        Node ids are the criteria (``TR``, ``SNH``, ... for JIGSAWS); no
        criterion is hard.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "ratings.csv")
    >>> _ = open(path, "w").write("group,speed,care\\nA,5,1\\nB,2,4\\n")
    >>> graphs = learn_rating_graphs(read_ratings_csv(path))
    >>> list(graphs.overall.graph.edges), list(graphs.groups["B"].graph.edges)
    ([('speed', 'care')], [('care', 'speed')])

    Notes
    -----
    ``O((g + 1) m n^2)`` for g groups.
    """
    Z = ratings_z(ratings.values, ratings.scale)
    overall = learn_graph(Z, ratings.criteria, aggregate=aggregate, eps=eps)
    groups = {
        group: learn_graph(
            Z[ratings.rows_of(group)], ratings.criteria, aggregate=aggregate, eps=eps
        )
        for group in ratings.group_names()
    }
    return RatingGraphs(overall=overall, groups=groups)


def _read_lines(source: Path) -> list[str]:
    try:
        return source.read_text(encoding="utf-8-sig").splitlines()
    except OSError as error:
        raise RatingsFormatError(source, None, f"cannot read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise RatingsFormatError(source, None, "not a text file (UTF-8 expected)") from None


def _integer(source: Path, number: int, what: str, text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise RatingsFormatError(source, number, f"{what} {text!r} is not an integer") from None


def _likert_integer(source: Path, number: int, criterion: str, text: str) -> int:
    value = _integer(source, number, f"{criterion} rating", text)
    low, high = (int(bound) for bound in LIKERT_RANGE)
    if not low <= value <= high:
        raise RatingsFormatError(
            source, number, f"{criterion} rating {value} is outside {low}..{high}"
        )
    return value


def _number(source: Path, number: int, criterion: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RatingsFormatError(
            source, number, f"{criterion} rating {text.strip()!r} is not a number"
        ) from None
    if not np.isfinite(value):
        raise RatingsFormatError(source, number, f"{criterion} rating {text.strip()} is not finite")
    return value
