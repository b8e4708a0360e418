"""The type checker over the package, with the configuration committed in pyproject.toml.

mypy runs once, with the per-module allowances (`disable_error_code`) lifted: every error it
reports must be one that an allowance names, and every allowance must still be needed, so the
list of modules not yet typed only shrinks.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "peg_studio"
_ERROR = re.compile(
    r"^(?P<path>[^:]+\.py):(?P<line>\d+): error: (?P<message>.*?)\s+\[(?P<code>[a-z-]+)\]$"
)


def _ini_value(value: object) -> str:
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, list):
        return ", ".join(str(item) for item in value)
    return str(value)


def _config() -> tuple[dict[str, object], list[dict[str, object]]]:
    with open(ROOT / "pyproject.toml", "rb") as file:
        config = tomllib.load(file)["tool"]["mypy"]
    overrides = config.pop("overrides", [])
    return config, overrides


def _allowances(overrides: list[dict[str, object]]) -> dict[str, set[str]]:
    """Module -> the error codes its override disables."""
    allowed: dict[str, set[str]] = {}
    for override in overrides:
        if "disable_error_code" not in override:
            continue
        modules = override["module"]
        for module in [modules] if isinstance(modules, str) else modules:
            allowed.setdefault(module, set()).update(override["disable_error_code"])
    return allowed


def _ini_without_allowances(config: dict[str, object], overrides: list[dict[str, object]]) -> str:
    """The configuration as a mypy.ini, paths made absolute, every `disable_error_code` dropped."""
    settings = dict(config)
    settings["files"] = [str(ROOT / path) for path in settings["files"]]
    settings["cache_dir"] = str(ROOT / settings["cache_dir"])
    lines = ["[mypy]", *(f"{key} = {_ini_value(value)}" for key, value in settings.items())]
    for override in overrides:
        options = {k: v for k, v in override.items() if k not in ("module", "disable_error_code")}
        if not options:
            continue
        modules = override["module"]
        for module in [modules] if isinstance(modules, str) else modules:
            lines.append(f"[mypy-{module}]")
            lines += [f"{key} = {_ini_value(value)}" for key, value in options.items()]
    return "\n".join(lines) + "\n"


def _module(path: str) -> str:
    relative = (ROOT / path).resolve().relative_to(ROOT).with_suffix("")
    parts = relative.parts[:-1] if relative.name == "__init__" else relative.parts
    return ".".join(parts)


@pytest.fixture(scope="module")
def mypy_errors(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[str, str, str]]:
    """(module, error code, the error line) for each error mypy reports without allowances."""
    config, overrides = _config()
    ini = tmp_path_factory.mktemp("mypy") / "mypy.ini"
    ini.write_text(_ini_without_allowances(config, overrides))
    run = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", str(ini)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    errors = []
    for line in run.stdout.splitlines():
        match = _ERROR.match(line)
        if match:
            errors.append((_module(match["path"]), match["code"], line))
        elif ": error:" in line:
            pytest.fail(f"mypy printed an error this test cannot read: {line}")
    summary = run.stdout.strip().splitlines()[-1] if run.stdout.strip() else run.stderr
    assert re.search(r"\b\d+ source files", summary), summary  # mypy ran over the package
    return errors


def test_mypy_passes_with_the_committed_configuration(mypy_errors):
    allowed = _allowances(_config()[1])
    unexpected = [line for module, code, line in mypy_errors if code not in allowed.get(module, ())]
    assert not unexpected, "mypy errors:\n" + "\n".join(unexpected)


def test_every_allowance_is_still_needed(mypy_errors):
    """An error code disabled for a module that no longer raises it is taken off the list."""
    raised = {(module, code) for module, code, _ in mypy_errors}
    unused = sorted(
        f"{module}: {code}"
        for module, codes in _allowances(_config()[1]).items()
        if module.startswith("peg_studio")
        for code in codes
        if (module, code) not in raised
    )
    assert not unused, "remove these from disable_error_code in pyproject.toml:\n" + "\n".join(
        unused
    )


CORE = ("peg_studio.stl", "peg_studio.session", "peg_studio.sim", "peg_studio.learn")


def test_the_core_layers_are_checked_strictly():
    """stl, session, sim and learn (at least) have every strict flag on, and no allowance."""
    _, overrides = _config()
    strict = [o for o in overrides if "peg_studio.stl.*" in o["module"]]
    assert len(strict) == 1
    assert {f"{package}.*" for package in CORE} <= set(strict[0]["module"])
    for flag in ("disallow_untyped_defs", "disallow_any_generics", "warn_return_any"):
        assert strict[0][flag] is True
    allowed = _allowances(overrides)
    assert not [module for module in allowed if module.startswith(CORE)]


def _task_parameters(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            arguments = node.args
            for argument in (*arguments.posonlyargs, *arguments.args, *arguments.kwonlyargs):
                if argument.arg == "task":
                    yield node, argument


def test_every_task_parameter_is_typed_task():
    """A function that takes a task says so (`task: Task`, `Task | None`, ...), never Any."""
    untyped = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for function, argument in _task_parameters(tree):
            annotation = ast.unparse(argument.annotation) if argument.annotation else ""
            names = set(re.findall(r"\w+", annotation))
            if "Task" not in names or "Any" in names:
                where = f"{path.relative_to(ROOT)}:{function.lineno} {function.name}"
                untyped.append(f"{where}: task: {annotation}")
    assert not untyped, "\n".join(untyped)
