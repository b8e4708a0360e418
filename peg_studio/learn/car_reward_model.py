"""The fitted car reward model and its file format: a small MLP over normalized car
features, evaluated in numpy, saved as a versioned torch file of tensors and plain values.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from peg_studio.errors import PegError
from peg_studio.learn.tensors import load_tensors

if TYPE_CHECKING:
    import torch

__all__ = ["MODEL_FORMAT", "MODEL_VERSION", "CarRewardModel", "build_network"]

_Layer = tuple[NDArray[np.float64], NDArray[np.float64]]
"""One dense layer of the numpy forward pass: (weight, bias)."""

MODEL_FORMAT = "peg-studio-car-reward"
MODEL_VERSION = 1


def build_network(inputs: int, hidden: Sequence[int]) -> torch.nn.Sequential:
    """A torch MLP from `inputs` features through ReLU layers of sizes `hidden` to one reward."""
    import torch

    layers: list[torch.nn.Module] = []
    width = inputs
    for size in hidden:
        layers += [torch.nn.Linear(width, size), torch.nn.ReLU()]
        width = size
    layers.append(torch.nn.Linear(width, 1))
    return torch.nn.Sequential(*layers)


@dataclass
class CarRewardModel:
    """A fitted reward over car features; `predict` takes raw (unnormalized) features.

    `features` names the signals in column order; `low`/`high` normalize them
    to [0, 1]; `input_mean`/`input_std` standardize before the network.
    """

    features: tuple[str, ...]
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    input_mean: NDArray[np.float64]
    input_std: NDArray[np.float64]
    hidden: tuple[int, ...]
    network: torch.nn.Sequential
    fit_info: dict[str, Any] = field(default_factory=dict)
    _layers: list[_Layer] | None = field(default=None, repr=False)

    def predict(self, features: NDArray[np.float64] | Sequence[float]) -> NDArray[np.float64]:
        """Reward of each row of `features` (shape (n, d) or (d,)); float64 array of n."""
        values = np.asarray(features, dtype=float)
        single = values.ndim == 1
        values = np.atleast_2d(values)
        if values.shape[1] != len(self.features):
            raise PegError(
                f"reward model takes {len(self.features)} features "
                f"({', '.join(self.features)}), got {values.shape[1]}"
            )
        hidden = ((values - self.low) / (self.high - self.low) - self.input_mean) / self.input_std
        # A numpy forward pass: the env calls this once per step with one row,
        # where torch's per-call overhead would dominate the step time.
        layers = self._numpy_layers()
        for weight, bias in layers[:-1]:
            hidden = np.maximum(hidden @ weight + bias, 0.0)
        weight, bias = layers[-1]
        out = (hidden @ weight + bias)[:, 0]
        return out[:1] if single else out

    def predict_signals(self, signals: Mapping[str, float]) -> float:
        """Reward of one step given its `info["signals"]`."""
        return float(self.predict([signals[name] for name in self.features])[0])

    def _numpy_layers(self) -> list[_Layer]:
        if self._layers is None:
            import torch

            linear = [m for m in self.network if isinstance(m, torch.nn.Linear)]
            self._layers = [
                (
                    m.weight.detach().numpy().astype(float).T.copy(),
                    m.bias.detach().numpy().astype(float),
                )
                for m in linear
            ]
        return self._layers

    def save(self, path: str | Path) -> Path:
        """Write the model as a torch file of tensors and plain values (safe to load)."""
        import torch

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "format": MODEL_FORMAT,
                "version": MODEL_VERSION,
                "features": list(self.features),
                "low": self.low.tolist(),
                "high": self.high.tolist(),
                "input_mean": self.input_mean.tolist(),
                "input_std": self.input_std.tolist(),
                "hidden": list(self.hidden),
                "fit_info": json.dumps(self.fit_info),
                "state_dict": self.network.state_dict(),
            },
            path,
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> CarRewardModel:
        """Read a model written by `save`; only tensors and plain values are unpickled."""
        path = Path(path)
        data = load_tensors(path, "car reward model")
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            raise PegError(f"{path}: not a PeG Studio car reward model")
        if data.get("version") != MODEL_VERSION:
            raise PegError(
                f"{path}: car reward model version {data.get('version')} is not supported "
                f"(this PeG Studio reads version {MODEL_VERSION}); fit it again"
            )
        hidden = tuple(int(h) for h in data["hidden"])
        network = build_network(len(data["features"]), hidden)
        network.load_state_dict(data["state_dict"])
        network.eval()
        return cls(
            features=tuple(data["features"]),
            low=np.array(data["low"], dtype=float),
            high=np.array(data["high"], dtype=float),
            input_mean=np.array(data["input_mean"], dtype=float),
            input_std=np.array(data["input_std"], dtype=float),
            hidden=hidden,
            network=network,
            fit_info=json.loads(data["fit_info"]),
        )
