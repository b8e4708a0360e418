"""`peg-studio score`: batch re-scoring of session files and folders against their tasks' STL specs.

Each session gets every spec's robustness ``rho``, ``z = tanh(rho / scale)`` and
``satisfied``, a weighted score (weights from ``--graph``, else the task's manual
DAG, else uniform) and its rank among the sessions of its task (1 = best). A
file that cannot be read or scored is reported and the rest is scored; the
exit status is then 1. Discarded sessions are skipped unless
``--include-discarded``, incomplete ones (stopped before the episode ended)
unless ``--include-incomplete``. The output names the weights behind the scores.
``--explain`` adds, per session and spec, the comparison and the moment that
decide its robustness (`peg_studio.stl.explain`).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from peg_studio.commands import (
    add_scaleout_arguments,
    one_line,
    scaleout_from_args,
    spreadsheet_safe,
)

HELP = "re-score session files and folders against the tasks' STL specs"
FORMATS = ("table", "json", "csv")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "paths", nargs="+", metavar="PATH", help="session files or folders (searched recursively)"
    )
    parser.add_argument(
        "--task", metavar="T", help="task name or .toml file (default: each session's own task)"
    )
    parser.add_argument(
        "--graph", metavar="FILE", type=Path, help="performance graph JSON for the weights"
    )
    parser.add_argument("--format", choices=FORMATS, default="table", help="output (table)")
    parser.add_argument(
        "--explain",
        action="store_true",
        help="say per spec which comparison and moment decide its robustness",
    )
    parser.add_argument(
        "--include-discarded", action="store_true", help="score discarded sessions too"
    )
    parser.add_argument(
        "--include-incomplete",
        action="store_true",
        help="score incomplete sessions too (stopped before the episode ended)",
    )
    add_scaleout_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from peg_studio.learn.graph import load_graph
    from peg_studio.learn.scoring import score_paths
    from peg_studio.progress import TerminalProgress

    graph = load_graph(args.graph) if args.graph else "manual"
    result = score_paths(
        args.paths,
        task=args.task,
        graph=graph,
        workers=scaleout_from_args(args),
        include_discarded=args.include_discarded,
        include_incomplete=args.include_incomplete,
        explain=args.explain,
        progress=TerminalProgress(sys.stderr),
    )
    explanations = {
        line.path: dict(line.explanations)
        for line in result.sessions
        if line.explanations is not None
    }
    if args.format == "json":
        document = result.as_json()
        for line in document["sessions"]:
            for name, spec in line["specs"].items():
                if line["path"] in explanations:
                    spec["explanation"] = explanations[line["path"]][name].as_json()
        _print_json(document)
    elif args.format == "csv":
        _print_csv(result)
    else:
        _print_table(result, explanations)
    if args.format != "json":
        for error in result.errors:
            where = "" if error.error.startswith(error.path) else f"{error.path}: "
            print(f"error: {where}{error.error}", file=sys.stderr)
    reasons: dict[str, int] = {}
    for skipped in result.skipped:
        kind = skipped.reason.split(":")[0]
        reasons[kind] = reasons.get(kind, 0) + 1
    for kind, count in reasons.items():
        print(f"skipped {count} {kind} session{'s' * (count != 1)}", file=sys.stderr)
    return 1 if result.errors else 0


def _print_json(document: dict) -> None:
    """One session (and one error) a line: as easy to read as indented JSON, and written by
    the C encoder (indenting takes the pure-Python one, slower than scoring the sessions)."""
    parts = []
    for key, items in document.items():
        body = ",\n".join(f"    {json.dumps(item)}" for item in items)
        parts.append(
            f"  {json.dumps(key)}: [\n{body}\n  ]" if items else f"  {json.dumps(key)}: []"
        )
    print("{\n" + ",\n".join(parts) + "\n}")


def _spec_columns(result) -> list[str]:
    return list(dict.fromkeys(name for line in result.sessions for name in line.specs))


def _print_csv(result) -> None:
    names = _spec_columns(result)
    writer = csv.writer(sys.stdout, lineterminator="\n")
    fields = [f"{name}.{part}" for name in names for part in ("rho", "z", "satisfied")]
    writer.writerow(["path", "task", "steps", "truncated", *fields, "score", "weighting", "rank"])
    for line in result.sessions:
        cells = []
        for name in names:
            cells.extend(line.specs.get(name, ("", "", "")))
        writer.writerow(
            [
                spreadsheet_safe(line.path),
                spreadsheet_safe(line.task),
                line.steps,
                line.truncated,
                *cells,
                line.score,
                line.weighting,
                line.rank,
            ]
        )


def _print_table(result, explanations: dict[str, dict]) -> None:
    by_task: dict[str, list] = {}
    for line in result.sessions:
        by_task.setdefault(line.task, []).append(line)
    for index, (task, lines) in enumerate(by_task.items()):
        if index:
            print()
        table = result.tables[task]
        weights = ", ".join(
            f"{name} {w:.3f}" for name, w in zip(table.spec_names, table.weights, strict=True)
        )
        print(
            f"{task}: {len(lines)} session{'s' * (len(lines) != 1)}; "
            f"weights ({table.weighting}) {weights}"
        )
        names = list(lines[0].specs)
        widths = [max(len(name), 8) for name in names]
        spec_header = [f"{name:>{width}}" for name, width in zip(names, widths, strict=True)]
        print("  ".join(["rank", "  score", "steps", *spec_header, "path"]))
        for line in sorted(lines, key=lambda item: item.rank):
            spec_cells = [
                f"{_rho_text(*line.specs[name]):>{width}}"
                for name, width in zip(names, widths, strict=True)
            ]
            cells = [f"{line.rank:>4}", f"{line.score:+.4f}", f"{line.steps:>5}", *spec_cells]
            suffix = " (truncated)" if line.truncated else ""
            print("  ".join(cells) + f"  {one_line(line.path)}{suffix}")
            for name, explanation in explanations.get(line.path, {}).items():
                print(f"      {explanation.text(name)}")
    if result.sessions:
        print("rho per spec; ! marks a violated spec")
    else:
        print("no sessions to score", file=sys.stderr)


def _rho_text(rho: float, z: float, satisfied: bool) -> str:
    return f"{rho:+.3f}" + ("" if satisfied else "!")
