"""`peg-studio tasks`: the bundled tasks (or given task files) with their specifications."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from peg_studio.tasks import Task

HELP = "list the tasks with their STL specifications and manual DAGs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "tasks", nargs="*", metavar="TASK", help="task names or .toml paths (default: all bundled)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def run(args: argparse.Namespace) -> int:
    from peg_studio.tasks import list_tasks, load_task
    from peg_studio.worlds import world_of

    tasks = [load_task(name) for name in args.tasks] if args.tasks else list_tasks()
    if args.json:
        print(json.dumps([_as_dict(task) for task in tasks], indent=2))
        return 0
    for index, task in enumerate(tasks):
        if index:
            print()
        print(f"{task.name}  ({world_of(task).name}, {task.env_id})")
        if task.description:
            print(f"  {task.description}")
        width = max(len(spec.name) for spec in task.specs)
        for spec in task.specs:
            kind = "hard" if spec.hard else "soft"
            print(f"  {spec.name:<{width}}  {kind}  scale {spec.scale:g}  {spec.formula}")
        if task.manual_dag:
            print("  manual DAG: " + ", ".join(f"{a} -> {b}" for a, b in task.manual_dag))
    return 0


def _as_dict(task: Task) -> dict:
    from peg_studio.worlds import world_of

    return {
        "name": task.name,
        "path": str(task.path),
        "kind": world_of(task).name,
        "env_id": task.env_id,
        "env_config": {
            k: list(v) if isinstance(v, tuple) else v for k, v in task.env_config.items()
        },
        "description": task.description,
        "specs": [
            {
                "name": spec.name,
                "formula": spec.formula,
                "hard": spec.hard,
                "scale": spec.scale,
                "description": spec.description,
            }
            for spec in task.specs
        ],
        "manual_dag": [list(edge) for edge in task.manual_dag],
    }
