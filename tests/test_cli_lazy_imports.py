"""`peg-studio score` starts fast: scoring never imports torch or stable-baselines3.

The modules that need them at import time (the SB3 callbacks) are imported only inside
the commands that train; this test fails as soon as one of them is imported eagerly.
"""

import json
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "assets" / "examples"
HEAVY = ("torch", "stable_baselines3")


def loaded_heavy_modules(code: str) -> list[str]:
    """Run `code` in a fresh interpreter; the heavy modules it left in `sys.modules`."""
    probe = (
        f"{code}\nimport json, sys\n"
        f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))\n"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_score_imports_neither_torch_nor_stable_baselines3():
    sessions = sorted(str(p) for p in EXAMPLES.glob("*.pegs"))
    assert any("car-2d" in s for s in sessions) and any("grid-" in s for s in sessions)
    code = (
        "from peg_studio.cli import main\n"
        f"assert main(['score', *{sessions!r}, '--format', 'json']) == 0\n"
    )
    assert loaded_heavy_modules(code) == []


def test_the_probe_sees_the_callbacks_module_pull_them_in():
    code = "import peg_studio.learn.rl.callbacks\n"
    assert loaded_heavy_modules(code) == sorted(HEAVY)
