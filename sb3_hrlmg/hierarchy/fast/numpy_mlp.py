"""Acting on numpy copies of small SB3 networks, and the thread settings that keep them fast.

Acting calls a level's policy once per primitive step on one state: a torch call costs tens of
microseconds of overhead there, a numpy matrix product of a 3 x 64 network a few.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.utils import get_device
from threadpoolctl import ThreadpoolController
from torch import nn

_BLAS_THREADS: ThreadpoolController | None = None
# the limit of single_thread_blas is the process's, held by one thread at a time: the thread whose
# outermost context set it (its ident, None while none holds it), and that thread's open contexts
_BLAS_LIMIT_LOCK = threading.Lock()
_BLAS_LIMIT_HOLDER: int | None = None
_BLAS_LIMIT_DEPTH = 0
_BLAS_LIMITER: Any = None


@contextmanager
def single_thread_blas() -> Iterator[None]:
    """A context in which numpy's BLAS runs on one thread.

    OpenBLAS splits a large matrix product over every core; on a machine whose cores the simulation
    and the learners already keep busy, those threads wait for each other. The maze's goal-value
    batch (199 cells through a 3 x 64 network) took 0.8-1.0 ms so and 0.3-0.5 ms on one thread, with
    one training job beside it on 2 cores (``benchmarks/bench_maze_learner.py --goal-values``).

    BLAS's thread count is one setting of the process, and OpenBLAS takes a change of it from the
    thread that made the one before only (a restore from another thread is lost), so the limit
    belongs to the thread that set it: its contexts nest, and its outermost one restores the count it
    found. A context entered in another thread while one holds the limit (a training phase's learners
    in worker threads, :mod:`sb3_hrlmg.hierarchy.training_threads`, whose calling thread holds it
    throughout) changes nothing.
    """
    global _BLAS_THREADS, _BLAS_LIMIT_HOLDER, _BLAS_LIMIT_DEPTH, _BLAS_LIMITER
    me = threading.get_ident()
    with _BLAS_LIMIT_LOCK:
        holds = _BLAS_LIMIT_HOLDER in (None, me)
        if holds:
            if _BLAS_LIMIT_HOLDER is None:
                if _BLAS_THREADS is None:
                    _BLAS_THREADS = ThreadpoolController()
                _BLAS_LIMITER = _BLAS_THREADS.limit(limits=1, user_api="blas")
                _BLAS_LIMIT_HOLDER = me
            _BLAS_LIMIT_DEPTH += 1
    try:
        yield
    finally:
        if holds:
            with _BLAS_LIMIT_LOCK:
                _BLAS_LIMIT_DEPTH -= 1
                if _BLAS_LIMIT_DEPTH == 0:
                    _BLAS_LIMITER.restore_original_limits()
                    _BLAS_LIMITER, _BLAS_LIMIT_HOLDER = None, None


class NumpyMLP:
    """A numpy copy of an SB3 MLP (``Linear``/``ReLU``/``Tanh`` layers) for single-sample inference."""

    def __init__(self, module: nn.Sequential) -> None:
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        self.activations: list[str] = []
        self._layers32: list[tuple[np.ndarray, np.ndarray]] | None = None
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

    def pair_part(self, x: np.ndarray, inputs: slice, with_bias: bool = False) -> np.ndarray:
        """The first layer's pre-activation from the entries ``inputs`` of its input alone, ``x``
        ``(n, d)`` -> ``(n, hidden)`` float32, plus its bias if ``with_bias``: one side of
        :meth:`max_over_parts`, which a caller may keep while the network and ``x`` stay the same."""
        weight, bias = self._float32_layers[0]  # (input_dim, hidden), (hidden,)
        with single_thread_blas():
            part = np.asarray(x, dtype=np.float32) @ weight[inputs]  # (n, hidden)
        if with_bias:
            part += bias
        return part

    def max_over_parts(self, row_part: np.ndarray, column_part: np.ndarray) -> np.ndarray:
        """The largest output of the network on the input of every pair of ``m`` rows and ``n`` columns
        (a level's states and goals, each one part of the concatenated input), from both sides'
        :meth:`pair_part` (the columns' with the bias): ``(m, hidden)`` and ``(n, hidden)`` -> ``(m, n)``
        float32.

        The first layer is linear in the concatenated input, so a pair's pre-activation is the sum of
        the two parts' (the bias added once): ``m + n`` products with the first layer instead of
        ``m * n``; all pairs then go through the rest as one ``(m * n, hidden)`` batch, on one BLAS thread.

        In float32, the dtype the network trains in (the torch network's values to float32 rounding):
        the ``m * n`` pairs are the arithmetic of the maze's reachability test (every free cell as a
        goal, from each proposing state), where float64's products cost more at no gain in accuracy."""
        with single_thread_blas():
            hidden = (row_part[:, None, :] + column_part[None, :, :]).reshape(-1, row_part.shape[1])  # (m * n, hidden)
            for layer, ((weight, bias), activation) in enumerate(
                zip(self._float32_layers, self.activations, strict=True)
            ):
                if layer:
                    hidden = hidden @ weight
                    hidden += bias
                if activation == "relu":
                    np.maximum(hidden, 0.0, out=hidden)
                elif activation == "tanh":
                    np.tanh(hidden, out=hidden)
            values = hidden.max(axis=1)  # (m * n, n_outputs) -> (m * n,)
        return values.reshape(row_part.shape[0], column_part.shape[0])

    @property
    def _float32_layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The layers in float32 (made on first use: only the goal values need them)."""
        if self._layers32 is None:
            self._layers32 = [(weight.astype(np.float32), bias.astype(np.float32)) for weight, bias in self.layers]
        return self._layers32


def fused_adam_supported(device: th.device | str) -> bool:
    """Whether torch's fused Adam runs on ``device`` (CPU from torch 2.4 on, CUDA)."""
    kind = get_device(device).type
    if kind == "cuda":
        return True
    major, minor = (int(part) for part in th.__version__.split(".")[:2])
    return kind == "cpu" and (major, minor) >= (2, 4)
