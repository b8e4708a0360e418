"""pygame and pygame-ce both installed (or upstream pygame alone): the studio stops with one
line that names both and the command that repairs it, not pygame_gui's long traceback."""

import subprocess
import sys
import types

from peg_studio.ui import REPAIR_PYGAME, pygame_problem

CE = types.SimpleNamespace(IS_CE=True, version=types.SimpleNamespace(ver="2.5.8"))
UPSTREAM = types.SimpleNamespace(version=types.SimpleNamespace(ver="2.6.1"))


def versions(**installed):
    return lambda name: installed.get(name.replace("-", "_"))


def test_pygame_ce_alone_is_fine():
    assert pygame_problem(versions(pygame_ce="2.5.8"), lambda: CE) is None


def test_both_distributions_installed_is_named_with_the_repair():
    problem = pygame_problem(versions(pygame="2.6.1", pygame_ce="2.5.8"), lambda: CE)
    assert "pygame 2.6.1 and pygame-ce 2.5.8 are both installed" in problem
    assert problem.endswith(f"run {REPAIR_PYGAME}")
    assert "pip uninstall -y pygame && " in REPAIR_PYGAME
    assert "pip install --force-reinstall pygame-ce" in REPAIR_PYGAME


def test_an_upstream_pygame_module_without_is_ce_is_named():
    problem = pygame_problem(versions(), lambda: UPSTREAM)
    assert (
        problem == f"the pygame module is upstream pygame 2.6.1, not pygame-ce: run {REPAIR_PYGAME}"
    )


def test_the_studio_command_stops_with_one_line():
    # as a person would meet it: `peg-studio` with upstream pygame's metadata beside pygame-ce's
    code = (
        "import importlib.metadata as metadata, sys\n"
        "real = metadata.version\n"
        "metadata.version = lambda name: '2.6.1' if name == 'pygame' else real(name)\n"
        "from peg_studio.cli import main\n"
        "sys.exit(main(['studio', '--headless', '--frames', '1']))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("peg-studio: error: pygame 2.6.1 and pygame-ce ")
    assert lines[0].endswith(REPAIR_PYGAME)
