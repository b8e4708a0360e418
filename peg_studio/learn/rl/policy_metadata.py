"""The JSON beside a saved policy: what it was trained on and how to rebuild it.

Plain JSON with no torch or stable-baselines3 import, so the studio can ask
which task file a policy was trained on without loading the learners.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from peg_studio.errors import PegError

__all__ = ["read_metadata", "trained_task_hash", "write_metadata"]

METADATA_FORMAT = "peg-studio-policy"
METADATA_VERSION = 1


def write_metadata(model_path: Path, metadata: Mapping[str, Any]) -> Path:
    """Write the JSON that sits beside a policy (`ppo_learned.pt` -> `ppo_learned.json`)."""
    path = model_path.with_suffix(".json")
    document = {"format": METADATA_FORMAT, "version": METADATA_VERSION, **metadata}
    path.write_text(json.dumps(document, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path


def read_metadata(model_path: str | Path) -> dict[str, Any]:
    """The JSON beside a policy; names the file when it is missing or not ours."""
    path = Path(model_path).with_suffix(".json")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PegError(
            f"{path}: missing; a policy needs the JSON written beside it by training"
        ) from None
    except json.JSONDecodeError as error:
        raise PegError(f"{path}: not valid JSON ({error.msg} at line {error.lineno})") from None
    if not isinstance(document, dict) or document.get("format") != METADATA_FORMAT:
        raise PegError(f"{path}: not a PeG Studio policy description")
    return document


def trained_task_hash(policy_path: str | Path) -> str | None:
    """The task file hash a saved policy was trained on (None if it records none)."""
    trained: str | None = read_metadata(policy_path).get("task_file_hash")
    return trained
