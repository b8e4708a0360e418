"""The core layers must import and work with pygame absent (docs/architecture.md, the layers)."""

import subprocess
import sys

CORE_PACKAGES = [
    "peg_studio.sim",
    "peg_studio.learn",
    "peg_studio.stl",
    "peg_studio.worlds",
    "peg_studio.study",
]
CORE_MODULES = [
    *CORE_PACKAGES,
    "peg_studio.tasks",
    "peg_studio.cli",
    "peg_studio.task_monitor",
    "peg_studio.session.take",
    "peg_studio.recording",
]


def test_core_imports_with_pygame_blocked():
    code = (
        "import sys, pkgutil, importlib\n"
        "sys.modules['pygame'] = None\n"
        f"for pkg in map(importlib.import_module, {CORE_PACKAGES!r}):\n"
        "    for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "        importlib.import_module(info.name)\n"
        f"for name in {CORE_MODULES!r}:\n"
        "    importlib.import_module(name)\n"
        "assert 'pygame' not in {m for m in sys.modules if sys.modules[m] is not None}\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_blocking_pygame_really_blocks():
    code = "import sys\nsys.modules['pygame'] = None\nimport pygame\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode != 0 and "import of pygame halted" in result.stderr
