"""`peg-studio learn`: the performance graph (PeGLearn) from sessions or human ratings.

A study export (`peg-studio study export`) among the PATHs stands for its trials, practice
and excluded ones left out unless `--include-practice` / `--include-excluded`.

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
    parser.add_argument(
        "--include-practice",
        action="store_true",
        help="from a study export (peg-studio study export): learn from its practice trials too",
    )
    parser.add_argument(
        "--include-excluded",
        action="store_true",
        help="from a study export: learn from the trials the operator excluded too",
    )
    parser.add_argument("--out", metavar="DIR", type=Path, required=True, help="output folder")
    add_scaleout_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if bool(args.paths) == bool(args.ratings):
        return _usage("give session PATHs or --ratings FILE (exactly one of them)")
    session_options = (
        args.task,
        args.hard_above_soft,
        args.include_incomplete,
        args.include_practice,
        args.include_excluded,
    )
    if args.ratings and any(session_options):
        return _usage(
            "--task, --hard-above-soft and --include-incomplete/-practice/-excluded apply to "
            "sessions, not to --ratings"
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
    from peg_studio.errors import PegError
    from peg_studio.learn.graph import ranking
    from peg_studio.learn.ratings import learn_rating_graphs, ratings_z, read_ratings
    from peg_studio.session import safe_name_part

    every = read_ratings(args.ratings)
    careless = every.careless_raters()
    ratings = every.attentive()
    if careless:
        print(
            f"left out {len(careless)} careless rater{'s' * (len(careless) != 1)} (failed the "
            f"attention check; kept in the file): {', '.join(map(one_line, careless))}"
        )
    if not ratings.demos:
        raise PegError(f"{every.path.name}: every rater failed the attention check")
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
    if "batch" in ratings.survey:
        _survey(args, every)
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


def _survey(args: argparse.Namespace, ratings) -> None:
    """A rating survey: per batch the raters' graph and PeGLearn's from the demonstrations'
    STL scores, and the chart and table of both orderings on [0, 3]."""
    from peg_studio.learn.survey import compare_batches, render_orderings
    from peg_studio.session import safe_name_part

    def stl_graph(demos):
        return _stl_graph(ratings.path.parent, demos, ratings.criteria)

    comparisons = compare_batches(ratings, stl_graph, aggregate=args.aggregate)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for comparison in comparisons:
        stem = f"graph-batch-{safe_name_part(comparison.batch, 'batch')}"
        comparison.rater_graph.graph.graph.update(ratings=ratings.path.name, batch=comparison.batch)
        _write_graph(
            args.out / stem, comparison.rater_graph.graph, f"batch {comparison.batch}: raters"
        )
        _write_graph(
            args.out / f"{stem}-stl", comparison.stl_graph, f"batch {comparison.batch}: STL"
        )
        print(
            f"batch {one_line(comparison.batch)} ({len(comparison.raters)} raters): raters "
            f"{_order_line(comparison.rater_graph.graph)}; PeGLearn from STL "
            f"{_order_line(comparison.stl_graph)}"
        )
        for j, name in enumerate(ratings.criteria):
            user = comparison.user[:, j]
            rows.append(
                [
                    spreadsheet_safe(comparison.batch),
                    name,
                    len(user),
                    f"{user.mean():.4g}" if len(user) else "",
                    f"{user.std():.4g}" if len(user) else "",
                    "" if comparison.auto is None else f"{comparison.auto[j]:.4g}",
                ]
            )
    with open(args.out / "orderings.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["batch", "spec", "raters", "raters_mean", "raters_sd", "peglearn_stl"])
        writer.writerows(rows)
    render_orderings(comparisons, ratings.criteria, args.out / "orderings.png")
    print(f"wrote {args.out / 'orderings.csv'}, {args.out / 'orderings.png'}")


def _stl_graph(folder: Path, demos, criteria):
    """PeGLearn's graph from the STL scores of `demos` (session files relative to `folder`,
    as a study export's ratings.csv names them)."""
    from peg_studio.errors import PegError
    from peg_studio.learn.scoring import score_paths
    from peg_studio.session import read_session
    from peg_studio.tasks import session_task_file

    files = [folder / demo for demo in demos]
    missing = [str(path) for path in files if not path.is_file()]
    if missing:
        raise PegError(
            f"the survey's demonstration {missing[0]} is not there; keep the ratings file in its "
            "study export (its demo column names session files relative to it)"
        )
    first = read_session(files[0])
    try:
        task = session_task_file(first.task_name, first.path)
    except PegError:
        task = folder / "tasks" / f"{first.task_name}.toml"
    batch = score_paths(files, task=str(task), graph="learned")
    if batch.errors:
        raise PegError(batch.errors[0].error)
    (table,) = batch.tables.values()
    if tuple(table.spec_names) != tuple(criteria):
        raise PegError(
            f"the survey rates {', '.join(criteria)} but task {table.task} has specs "
            f"{', '.join(table.spec_names)}; rate the task's specs"
        )
    return table.graph


def _order_line(graph) -> str:
    """The specs from highest priority down, ties (no edge either way) joined by '='."""
    import networkx as nx

    return " > ".join(" = ".join(sorted(level)) for level in nx.topological_generations(graph))


def _name_clash(group: str, other: str):
    from peg_studio.errors import ConfigError

    return ConfigError(
        f"groups {other!r} and {group!r} give the same file name; rename one of them"
    )


def _learn_from_sessions(args: argparse.Namespace) -> int:
    from peg_studio.errors import PegError
    from peg_studio.learn.scoring import score_paths
    from peg_studio.progress import TerminalProgress
    from peg_studio.study.export import dataset_sessions

    paths = dataset_sessions(
        args.paths,
        include_practice=args.include_practice,
        include_excluded=args.include_excluded,
    )
    batch = score_paths(
        paths,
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
    from peg_studio.errors import ConfigError
    from peg_studio.learn.graph import save_graph
    from peg_studio.learn.graph_render import render_graph

    save_graph(graph, stem.with_suffix(".json"))
    drawing = stem.with_suffix(".png")
    try:
        render_graph(graph, drawing, title=title)
    except ConfigError as error:  # too large to draw: the JSON is what counts
        drawing.unlink(missing_ok=True)  # an older run's drawing would belie the graph
        print(f"warning: {drawing} not drawn: {error}", file=sys.stderr)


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
    written = [out / name for name in ("graph.json", "graph.png", "scores.csv")]
    print(f"wrote {', '.join(str(path) for path in written if path.exists())}")
