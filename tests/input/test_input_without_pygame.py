"""Only pygame_events may import pygame: the rest of the input layer works without it."""

import subprocess
import sys


def test_input_layer_imports_with_pygame_blocked():
    code = (
        "import sys, pkgutil, importlib\n"
        "sys.modules['pygame'] = None\n"
        "import peg_studio.input as pkg\n"
        "for info in pkgutil.iter_modules(pkg.__path__):\n"
        "    if info.name != 'pygame_events':\n"
        "        importlib.import_module(f'peg_studio.input.{info.name}')\n"
        "from peg_studio.input.sources import open_source\n"
        "from peg_studio.tasks import load_task\n"
        "task = load_task('car-2d')\n"
        "source = open_source('wheel', task=task, env=task.make_env(seed=0))\n"
        "assert source.next_frame(None, {}).action is None\n"
        "import peg_studio.commands.can_monitor, peg_studio.commands.can_replay\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
