"""The repository stands alone: every document, section and file it cites is in it.

Scanned: the package, tests, benchmarks, tools, assets, docs and the top-level
README and pyproject. Checked there: citations `docs/NAME.md §N` (the file exists
and has a heading numbered N), repository paths such as `peg_studio/stl/kernels.py`
(the file exists), markdown links (the target exists, and so does its `#anchor`,
spelled as GitHub spells heading anchors), and that no text names a document
that lives outside the repository.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED_FOLDERS = ("peg_studio", "tests", "bench", "tools", "assets", "docs", ".ci")
SCANNED_TOP_FILES = ("README.md", "pyproject.toml")
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".sh", ""}

# Planning documents that live outside the repository (this file is not scanned itself).
OUTSIDE_DOCUMENTS = ("ALGORITHMS", "DESIGN", "STYLE", "ECOSYSTEM")
OUTSIDE_MENTION = re.compile(
    r"\b(?:" + "|".join(OUTSIDE_DOCUMENTS) + r")\b"
    r"|(?i:\b(?:" + "|".join(OUTSIDE_DOCUMENTS) + r")\.md\b)"
)

NUMBER = r"\d+(?:\.\d+)*"
SECTION_CITATION = re.compile(
    rf"(?<![\w/.-])(docs/[\w./-]+\.md)`{{0,2}}\s*§\s*({NUMBER})(?:\s*[-–]\s*({NUMBER}))?"
)
REPOSITORY_PATH = re.compile(
    r"(?<![\w/.-])((?:peg_studio|docs|tests|bench|tools|assets)/[\w./*-]+\.(?:py|md|toml|json|png))"
)
MARKDOWN_LINK = re.compile(r"\]\(([^)\s]+)\)")
INLINE_CODE = re.compile(r"`[^`]*`")  # `G[0,T](x>=1)` is code, not a link
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
NUMBERED_HEADING = re.compile(rf"^({NUMBER})\.?\s")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z_]*$")  # assets/tasks/NAME.toml: a pattern, not a file


def scanned_files() -> Iterator[Path]:
    for name in SCANNED_TOP_FILES:
        yield ROOT / name
    for folder in SCANNED_FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in TEXT_SUFFIXES and "__pycache__" not in path.parts:
                yield path


def outside_code_fences(text: str) -> Iterator[tuple[int, str]]:
    """(line number, line) of a markdown text, skipping fenced code blocks."""
    fenced = False
    for number, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced:
            yield number, line


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@cache
def headings(path: Path) -> tuple[set[str], set[str]]:
    """The anchors and the section numbers (`4`, `4.2`) of a markdown file's headings."""
    anchors: set[str] = set()
    numbers: set[str] = set()
    seen: dict[str, int] = {}
    for _, line in outside_code_fences(path.read_text(encoding="utf-8")):
        match = HEADING.match(line)
        if match is None:
            continue
        title = match.group(2)
        anchor = github_anchor(title)
        count = seen.get(anchor, 0)
        seen[anchor] = count + 1
        anchors.add(anchor if count == 0 else f"{anchor}-{count}")
        numbered = NUMBERED_HEADING.match(title)
        if numbered:
            numbers.add(numbered.group(1))
    return anchors, numbers


def citation_problems(path: Path, text: str) -> list[str]:
    """Everything `text` (the content of `path`) cites that the repository does not have."""
    problems = []
    where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    lines = list(enumerate(text.splitlines(), start=1))
    for number, line in lines:
        if OUTSIDE_MENTION.search(line):
            problems.append(f"{where}:{number}: names a document outside the repository: {line}")
        checked = set()
        for match in SECTION_CITATION.finditer(line):
            checked.add(match.group(1))
            target = ROOT / match.group(1)
            if not target.is_file():
                problems.append(f"{where}:{number}: cites missing {match.group(1)}")
                continue
            sections = headings(target)[1]
            for section in filter(None, match.group(2, 3)):
                if section not in sections:
                    problems.append(f"{where}:{number}: {match.group(1)} has no section {section}")
        for match in REPOSITORY_PATH.finditer(line):
            cited = match.group(1)
            if cited in checked:
                continue
            if "*" in cited:
                if not any(ROOT.glob(cited)):
                    problems.append(f"{where}:{number}: no file matches {cited}")
            elif not PLACEHOLDER.match(Path(cited).stem) and not (ROOT / cited).exists():
                problems.append(f"{where}:{number}: cites missing {cited}")
    if path.suffix == ".md":
        for number, line in outside_code_fences(text):
            for match in MARKDOWN_LINK.finditer(INLINE_CODE.sub("", line)):
                problem = link_problem(path, match.group(1))
                if problem:
                    problems.append(f"{where}:{number}: {problem}")
    return list(dict.fromkeys(problems))  # a path cited twice on a line is one problem


def link_problem(page: Path, link: str) -> str | None:
    """Why a markdown link on `page` is broken, or None."""
    if re.match(r"^[a-z][a-z0-9+.-]*:", link):  # https:, mailto:
        return None
    address, _, anchor = link.partition("#")
    target = (page.parent / address).resolve() if address else page
    if not target.exists():
        return f"link to missing {link}"
    if anchor and target.suffix == ".md" and anchor not in headings(target)[0]:
        return f"link to missing section {link}"
    return None


def test_every_citation_points_into_the_repository():
    problems = []
    cited = 0
    for path in scanned_files():
        if path == Path(__file__):
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        cited += len(SECTION_CITATION.findall(text))
        problems += citation_problems(path, text)
    assert not problems, "\n".join(problems)
    assert cited >= 10, f"only {cited} section citations found: is the scan looking anywhere?"


def test_method_sections_have_the_numbered_anchors_code_cites():
    anchors, numbers = headings(ROOT / "docs" / "method.md")
    assert {"1", "2", "3", "4", "5", "6", "7", "8", "4.2", "5.1"} <= numbers
    assert "4-rewards" in anchors


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("see docs/method.md §99", "has no section 99"),
        ("see docs/method.md §1-99", "has no section 99"),
        ("see docs/nowhere.md §1", "cites missing docs/nowhere.md"),
        ("see peg_studio/nowhere.py", "cites missing peg_studio/nowhere.py"),
        ("[method](method.md#no-such-section)", "link to missing section"),
        ("[gone](gone.md)", "link to missing gone.md"),
        ("as ALGORITHMS §4 says", "outside the repository"),
        ("see design.md", "outside the repository"),
    ],
)
def test_a_broken_citation_is_reported(text, expected):
    page = ROOT / "docs" / "example.md"
    problems = citation_problems(page, text)
    assert len(problems) == 1 and expected in problems[0], problems


def test_valid_citations_pass():
    text = (
        "docs/method.md §4.2, ``docs/method.md`` §2-3, assets/tasks/NAME.toml, "
        "assets/tasks/*.toml, [STL](method.md#1-stl), [results](results/grid.md), "
        "[here](#8-measurements), CAR_STYLES"
    )
    assert citation_problems(ROOT / "docs" / "method.md", text) == []
