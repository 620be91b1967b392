"""Acting on numpy copies of small SB3 networks, and the thread settings that keep them fast.

Acting calls a level's policy once per primitive step on one state: a torch call costs tens of
microseconds of overhead there, a numpy matrix product of a 3 x 64 network a few.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.utils import get_device
from threadpoolctl import ThreadpoolController
from torch import nn

_BLAS_THREADS: ThreadpoolController | None = None


def single_thread_blas() -> AbstractContextManager[Any]:
    """A context in which numpy's BLAS runs on one thread.

    OpenBLAS splits a large matrix product over every core; on a machine whose cores the simulation
    and the learners already keep busy, those threads wait for each other. The maze's goal-value
    batch (199 cells through a 3 x 64 network) took 0.8-1.0 ms so and 0.3-0.5 ms on one thread, with
    one training job beside it on 2 cores (``benchmarks/bench_maze_learner.py --goal-values``).
    """
    global _BLAS_THREADS
    if _BLAS_THREADS is None:
        _BLAS_THREADS = ThreadpoolController()
    return _BLAS_THREADS.limit(limits=1, user_api="blas")


class NumpyMLP:
    """A numpy copy of an SB3 MLP (``Linear``/``ReLU``/``Tanh`` layers) for single-sample inference."""

    def __init__(self, module: nn.Sequential) -> None:
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        self.activations: list[str] = []
        for layer in module:
            if isinstance(layer, nn.Linear):
                weight = layer.weight.detach().cpu().numpy().astype(np.float64).T.copy()  # (in, out)
                bias = layer.bias.detach().cpu().numpy().astype(np.float64)
                self.layers.append((weight, bias))
                self.activations.append("linear")
            elif isinstance(layer, nn.ReLU):
                self.activations[-1] = "relu"
            elif isinstance(layer, nn.Tanh):
                self.activations[-1] = "tanh"
            else:
                raise TypeError(f"numpy inference supports Linear/ReLU/Tanh layers, got {type(layer).__name__}")

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.after_first_layer(x @ self.layers[0][0] + self.layers[0][1])

    def after_first_layer(self, x: np.ndarray) -> np.ndarray:
        """The output from the first layer's pre-activation ``x`` ``(batch, hidden)``."""
        for layer, ((weight, bias), activation) in enumerate(zip(self.layers, self.activations, strict=True)):
            if layer:
                x = x @ weight + bias
            if activation == "relu":
                x = np.maximum(x, 0.0)
            elif activation == "tanh":
                x = np.tanh(x)
        return x


def fused_adam_supported(device: th.device | str) -> bool:
    """Whether torch's fused Adam runs on ``device`` (CPU from torch 2.4 on, CUDA)."""
    kind = get_device(device).type
    if kind == "cuda":
        return True
    major, minor = (int(part) for part in th.__version__.split(".")[:2])
    return kind == "cpu" and (major, minor) >= (2, 4)
