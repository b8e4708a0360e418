"""Reading the project's torch files: tensors and plain values only, never arbitrary pickles.

A policy or reward model travels between people; `torch.load` with
``weights_only=True`` refuses any pickled object other than tensors and plain
containers, so a crafted file cannot run code when it is opened.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

from peg_studio.errors import PegError


def load_tensors(path: Path, what: str) -> Any:
    """The tensors and plain values in `path`, a `what` ("car reward model") file.

    Raises:
        PegError: one line: the file is missing, holds other objects (refused unread),
            or is not a torch file.
    """
    import torch

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise PegError(f"{path}: no such {what} file") from None
    except pickle.UnpicklingError:
        raise PegError(
            f"{path}: not a PeG Studio {what}: it holds objects other than tensors, which "
            "could run code when loaded, so it is refused"
        ) from None
    except Exception as error:  # torch reports a damaged file in many ways
        lines = str(error).strip().splitlines()
        reason = (lines[0] if lines else type(error).__name__)[:200]
        raise PegError(f"{path}: not a PeG Studio {what} ({reason})") from None
