"""`peg-studio learn`: the performance graph (PeGLearn) from sessions or human ratings.

Writes ``graph.json`` (networkx node-link), ``graph.png``, ``scores.csv`` (one
row per demonstration, best first) into ``--out`` and prints the weights and
the ranking. With ``--ratings`` it also writes ``graph-GROUP.json``/``.png``
for every group of the file (JIGSAWS: the skill letters N, I, E).
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

from peg_studio.cli import EXIT_BAD_INPUT, EXIT_USAGE
from peg_studio.commands import (
    add_scaleout_arguments,
    one_line,
    scaleout_from_args,
    spreadsheet_safe,
)

HELP = "learn the performance graph (PeGLearn) from sessions or ratings; write graph, scores"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "paths", nargs="*", metavar="PATH", help="session files or folders (searched recursively)"
    )
    parser.add_argument(
        "--task", metavar="T", help="task name or .toml file (default: the sessions' own task)"
    )
    parser.add_argument(
        "--ratings",
        metavar="FILE",
        type=Path,
        help="learn from human ratings instead: a JIGSAWS meta file or a CSV (one row per demo)",
    )
    parser.add_argument(
        "--aggregate",
        choices=("sum", "votes"),
        default="sum",
        help="sum the local edge weights (default) or count one vote per demonstration",
    )
    parser.add_argument(
        "--hard-above-soft",
        action="store_true",
        help="put every hard specification above every soft one",
    )
    parser.add_argument(
        "--include-incomplete",
        action="store_true",
        help="learn from incomplete sessions too (stopped before the episode ended)",
    )
    parser.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    add_scaleout_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if bool(args.paths) == bool(args.ratings):
        return _usage("give session PATHs or --ratings FILE (exactly one of them)")
    if args.ratings and (args.task or args.hard_above_soft or args.include_incomplete):
        return _usage(
            "--task, --hard-above-soft and --include-incomplete apply to sessions, not to --ratings"
        )
    try:
        return _learn_from_ratings(args) if args.ratings else _learn_from_sessions(args)
    except OSError as error:
        from peg_studio.errors import PegError

        where = error.filename or args.out
        raise PegError(f"cannot write {where}: {error.strerror}; choose another --out") from None


def _usage(message: str) -> int:
    print(f"peg-studio learn: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _learn_from_ratings(args: argparse.Namespace) -> int:
    from peg_studio.learn.graph import ranking
    from peg_studio.learn.ratings import learn_rating_graphs, ratings_z, read_ratings
    from peg_studio.session import safe_name_part

    ratings = read_ratings(args.ratings)
    graphs = learn_rating_graphs(ratings, aggregate=args.aggregate)
    extra = {}
    for group, learned in graphs.groups.items():
        stem = f"graph-{safe_name_part(group, 'group')}"
        if stem in extra:
            raise _name_clash(group, extra[stem][0])
        extra[stem] = (group, learned)
    graph = graphs.overall.graph
    graph.graph["ratings"] = ratings.path.name
    _write_graph(args.out / "graph", graph, f"{ratings.path.name}: all")
    for stem, (group, learned) in extra.items():
        learned.graph.graph.update(ratings=ratings.path.name, group=group)
        _write_graph(args.out / stem, learned.graph, f"{ratings.path.name}: group {group}")
        print(f"group {group}: {_weights_line(learned.graph)}")
    z = ratings_z(ratings.values, ratings.scale)
    _, scores, ranks = ranking(z, graph, ratings.criteria)
    _report(
        args.out,
        graph,
        dropped=graphs.overall.dropped_edges,
        columns=ratings.criteria,
        Z=z,
        scores=scores,
        ranks=ranks,
        demos=list(ratings.demos),
        groups=ratings.groups,
    )
    return 0


def _name_clash(group: str, other: str):
    from peg_studio.errors import ConfigError

    return ConfigError(
        f"groups {other!r} and {group!r} give the same file name; rename one of them"
    )


def _learn_from_sessions(args: argparse.Namespace) -> int:
    from peg_studio.errors import PegError
    from peg_studio.learn.scoring import score_paths
    from peg_studio.progress import TerminalProgress

    batch = score_paths(
        args.paths,
        task=args.task,
        graph="learned",
        aggregate=args.aggregate,
        hard_above_soft=args.hard_above_soft,
        include_incomplete=args.include_incomplete,
        workers=scaleout_from_args(args),
        progress=TerminalProgress(),
    )
    for error in batch.errors:
        print(f"peg-studio learn: error: {error.error}", file=sys.stderr)
    for skipped in batch.skipped:
        print(f"peg-studio learn: skipped {skipped.path}: {skipped.reason}", file=sys.stderr)
    if not batch.sessions:
        raise PegError("no session could be read and scored; nothing to learn from")
    if len(batch.tables) > 1:
        raise PegError(
            f"the sessions belong to several tasks ({', '.join(sorted(batch.tables))}); learn "
            "each task's sessions separately, or pass --task to score them all against one"
        )
    (table,) = batch.tables.values()
    table.graph.graph["task"] = table.task
    demos = [session.path for session in batch.sessions]
    _write_graph(args.out / "graph", table.graph, f"{table.task}: {len(demos)} sessions")
    _report(
        args.out,
        table.graph,
        dropped=table.dropped_edges,
        columns=table.spec_names,
        Z=table.z,
        scores=table.scores,
        ranks=table.ranks,
        demos=demos,
        groups=None,
    )
    return EXIT_BAD_INPUT if batch.errors else 0


def _write_graph(stem: Path, graph, title: str) -> None:
    from peg_studio.learn.graph import save_graph
    from peg_studio.learn.graph_render import render_graph

    save_graph(graph, stem.with_suffix(".json"))
    render_graph(graph, stem.with_suffix(".png"), title=title)


def _weights_line(graph) -> str:
    return ", ".join(f"{name} {data['weight']:.3f}" for name, data in graph.nodes(data=True))


def _report(
    out: Path,
    graph,
    *,
    dropped: Sequence[tuple[str, str, float]],
    columns: Sequence[str],
    Z,
    scores,
    ranks,
    demos: Sequence[str],
    groups: Sequence[str] | None,
) -> None:
    """Write scores.csv (best first) and print the weights, dropped edges and ranking.

    `Z`, `scores` and `ranks` have a row per demonstration; `columns` names Z's columns."""
    order = sorted(range(len(demos)), key=lambda i: (ranks[i], i))
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "scores.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["rank", "demo", *(["group"] if groups else []), "score", *columns])
        for i in order:
            writer.writerow(
                [
                    int(ranks[i]),
                    spreadsheet_safe(demos[i]),
                    *([spreadsheet_safe(groups[i])] if groups else []),
                    f"{scores[i]:.6g}",
                    *(f"{z:.6g}" for z in Z[i]),
                ]
            )
    print(f"weights: {_weights_line(graph)}")
    edges = ", ".join(
        f"{u} -> {v} ({'hard>soft' if data.get('imposed') else format(data['weight'], '.3g')})"
        for u, v, data in graph.edges(data=True)
    )
    print(f"edges: {edges or 'none (all specifications tie)'}")
    if dropped:
        listed = ", ".join(f"{u} -> {v} ({w:.3g})" for u, v, w in dropped)
        print(f"dropped edges: {listed}")
    width = max(len(str(len(demos))), 4)
    print(f"{'rank':>{width}}  {'score':>8}  demo")
    for i in order:
        group = f"  [{one_line(groups[i])}]" if groups else ""
        print(f"{ranks[i]:>{width}}  {scores[i]:>8.4f}  {one_line(demos[i])}{group}")
    print(f"wrote {out / 'graph.json'}, {out / 'graph.png'}, {out / 'scores.csv'}")
