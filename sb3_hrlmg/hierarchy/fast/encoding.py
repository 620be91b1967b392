"""One-hot input encoding of grid-cell coordinates, for the levels of a grid world (the maze).

A goal level of the maze maps (its cell, its goal cell) to Q-values; over a perfect maze these
change abruptly from one cell to the next (a wall between two cells makes them far apart). An MLP
fed the raw coordinates fits that poorly: regressed on the exact shortest-path Q-values of the
m = 5 maze (199 free cells, goals within 15 steps; 40k Adam steps), a 3 x 64 network picks a best
action in 79% of the pairs with raw coordinates and in 99.7% with one-hot ones. A 2 x 256 network
gets 98% from raw coordinates, at about three times the time per update (``benchmarks/fit_maze_q.py``
at commit 76af376, in git history).

:class:`CellOneHot` describes which input entries are cell coordinates and encodes them, in numpy
(the levels' acting path) and in torch (:class:`CellOneHotExtractor`, the SB3 features extractor of
the levels' networks), in the same layout: every coordinate becomes ``size`` indicator entries,
followed by the input's other entries.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor


@dataclass(frozen=True)
class CellOneHot:
    """Which entries of one input are integer cell coordinates, and their ranges.

    :param coordinate_indices: the input entries that are coordinates, in order.
    :param low: smallest value of each coordinate.
    :param sizes: number of values of each coordinate (``high - low + 1``).
    :param input_dim: length of the input vector.
    """

    coordinate_indices: tuple[int, ...]
    low: tuple[int, ...]
    sizes: tuple[int, ...]
    input_dim: int
    #: the input entries that are not coordinates (derived)
    other_indices: list[int] = field(init=False, repr=False, compare=False)
    _offsets: list[int] = field(init=False, repr=False, compare=False)
    # (n_coordinates,) each: the coordinates' input entries, lows, highest cells and output offsets
    _coordinates: np.ndarray = field(init=False, repr=False, compare=False)
    _lows: np.ndarray = field(init=False, repr=False, compare=False)
    _highest_cells: np.ndarray = field(init=False, repr=False, compare=False)
    _block_starts: np.ndarray = field(init=False, repr=False, compare=False)
    _others: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (len(self.coordinate_indices) == len(self.low) == len(self.sizes)):
            raise ValueError("coordinate_indices, low and sizes must have the same length")
        if any(not 0 <= index < self.input_dim for index in self.coordinate_indices):
            raise ValueError(f"coordinate_indices must lie in [0, {self.input_dim}), got {self.coordinate_indices}")
        if len(set(self.coordinate_indices)) != len(self.coordinate_indices):
            raise ValueError(f"coordinate_indices must be distinct, got {self.coordinate_indices}")
        if any(size < 1 for size in self.sizes):
            raise ValueError(f"sizes must be >= 1, got {self.sizes}")
        # derived once: `numpy` runs at every primitive step (the levels' acting path)
        coordinates = set(self.coordinate_indices)
        object.__setattr__(self, "other_indices", [i for i in range(self.input_dim) if i not in coordinates])
        # where each coordinate's one-hot block starts in the output, then where the other entries start
        object.__setattr__(self, "_offsets", [int(v) for v in np.cumsum([0, *self.sizes])])
        object.__setattr__(self, "_coordinates", np.array(self.coordinate_indices, dtype=np.intp))
        object.__setattr__(self, "_lows", np.array(self.low, dtype=np.float64))
        object.__setattr__(self, "_highest_cells", np.array(self.sizes, dtype=np.float64) - 1.0)
        object.__setattr__(self, "_block_starts", np.array(self._offsets[:-1], dtype=np.intp))
        object.__setattr__(self, "_others", np.array(self.other_indices, dtype=np.intp))

    def __setstate__(self, state: dict[str, object]) -> None:
        # an encoding pickled by an earlier version lacks (or has other) derived fields: derive them again
        self.__dict__.update({name: state[name] for name in ("coordinate_indices", "low", "sizes", "input_dim")})
        self.__post_init__()

    @classmethod
    def from_bounds(
        cls, coordinate_indices: tuple[int, ...], low: np.ndarray, high: np.ndarray, input_dim: int
    ) -> CellOneHot:
        """Encoding of the coordinates ``coordinate_indices``, whose bounds must be finite integers."""
        low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        if (
            not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)))
            or np.any(low != np.rint(low))
            or np.any(high != np.rint(high))
        ):
            raise ValueError(f"one-hot cell coordinates need finite integer bounds, got low={low}, high={high}")
        sizes = tuple(int(h - lo) + 1 for lo, h in zip(low, high, strict=True))
        return cls(tuple(int(i) for i in coordinate_indices), tuple(int(v) for v in low), sizes, int(input_dim))

    @property
    def output_dim(self) -> int:
        return sum(self.sizes) + self.input_dim - len(self.coordinate_indices)

    def _hot_columns(self, values: np.ndarray) -> np.ndarray:
        """The output column of each coordinate's 1 for ``values`` ``(batch, input_dim)``: ``(batch,
        n_coordinates)``, every coordinate at once (out-of-range ones clipped to their block)."""
        cells = np.rint(values[:, self._coordinates])  # (batch, n_coordinates)
        cells -= self._lows
        np.clip(cells, 0.0, self._highest_cells, out=cells)
        columns = cells.astype(np.intp)
        columns += self._block_starts
        return columns

    def numpy(self, values: np.ndarray) -> np.ndarray:
        """Encode ``(..., input_dim)`` into ``(..., output_dim)`` float64; out-of-range coordinates are clipped.

        The acting path's encoding (a few rows per primitive step), so it is a handful of numpy calls
        whatever the number of coordinates."""
        values = np.asarray(values, dtype=np.float64)
        rows = values.reshape(-1, self.input_dim)  # (batch, input_dim)
        encoded = np.zeros((rows.shape[0], self.output_dim))  # (batch, output_dim)
        encoded[np.arange(rows.shape[0])[:, None], self._hot_columns(rows)] = 1.0
        if self.other_indices:
            encoded[:, self._offsets[-1] :] = rows[:, self._others]
        return encoded.reshape(*values.shape[:-1], self.output_dim)

    def numpy_batch(self, values: np.ndarray, dtype: type[np.floating] = np.float32) -> np.ndarray:
        """:meth:`torch`'s encoding in numpy: ``(batch, input_dim)`` into ``(batch, output_dim)`` of ``dtype``.

        For a training phase's rows (10,240 on the maze); :meth:`numpy` serves the acting path's few rows
        of any leading shape."""
        values = np.asarray(values)
        encoded = np.zeros((values.shape[0], self.output_dim), dtype=dtype)  # (batch, output_dim)
        self.numpy_into(values, encoded, 0)
        return encoded

    def numpy_into(self, values: np.ndarray, out: np.ndarray, column: int) -> None:
        """Write the encoding of ``values`` ``(batch, input_dim)`` into ``out[:, column : column + output_dim]``.

        ``out`` ``(batch, width)`` must be C-contiguous and zero there: a 1 is written per coordinate,
        through flat indices into ``out`` (about twice as fast as a row-and-column fancy index on
        10,240 rows), then the other entries."""
        if not out.flags.c_contiguous:
            raise ValueError("numpy_into writes through a flat view: out must be C-contiguous")
        flat = out.reshape(-1)  # a view of out
        row_starts = np.arange(values.shape[0]) * out.shape[1] + column  # (batch,)
        columns = self._hot_columns(values)  # (batch, n_coordinates)
        columns += row_starts[:, None]
        flat[columns] = 1.0
        if self.other_indices:
            out[:, column + self._offsets[-1] : column + self.output_dim] = values[:, self.other_indices]

    def torch(self, values: th.Tensor) -> th.Tensor:
        """The same encoding on a ``(batch, input_dim)`` tensor.

        Written into one zero buffer, a 1 per coordinate, instead of ``one_hot`` (int64), its conversion
        and a concatenation per coordinate over a training phase's 10,240 rows."""
        encoded = values.new_zeros((values.shape[0], self.output_dim))  # (batch, output_dim)
        rows = th.arange(values.shape[0], device=values.device)
        for index, low, size, offset in zip(
            self.coordinate_indices, self.low, self.sizes, self._offsets[:-1], strict=True
        ):
            cell = th.clamp(th.round(values[:, index]) - low, 0, size - 1).long()  # (batch,)
            encoded[rows, offset + cell] = 1.0
        encoded[:, self._offsets[-1] :] = values[:, self.other_indices]
        return encoded


class CellOneHotExtractor(BaseFeaturesExtractor):
    """SB3 features extractor for a ``Dict`` observation: each key is encoded by its :class:`CellOneHot`
    (keys without one are flattened as they are), concatenated in the space's key order, as SB3's
    ``CombinedExtractor`` does with the raw entries.

    :param observation_space: a ``Dict`` of 1-D ``Box`` entries.
    :param encodings: the encoding of each key that holds cell coordinates.
    """

    def __init__(self, observation_space: gym.Space, encodings: dict[str, CellOneHot]) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise ValueError(f"CellOneHotExtractor needs a Dict observation space, got {observation_space}")
        unknown = set(encodings) - set(observation_space.spaces)
        if unknown:
            raise ValueError(f"encodings name keys {sorted(unknown)} that the observation space lacks")
        features_dim = 0
        for key, subspace in observation_space.spaces.items():
            size = int(np.prod(subspace.shape))  # type: ignore[arg-type]
            if key in encodings:
                if encodings[key].input_dim != size:
                    expected = encodings[key].input_dim
                    raise ValueError(f"encoding of '{key}' expects {expected} entries, the space has {size}")
                size = encodings[key].output_dim
            features_dim += size
        super().__init__(observation_space, features_dim)
        self.keys = list(observation_space.spaces.keys())
        self.encodings = dict(encodings)

    def numpy_forward(self, observations: Mapping[str, np.ndarray]) -> np.ndarray:
        """:meth:`forward` in numpy, float32: ``(batch, features_dim)`` from arrays of ``(batch, ...)``,
        every key written into one buffer."""
        n_rows = len(observations[self.keys[0]])
        features = np.zeros((n_rows, self.features_dim), dtype=np.float32)  # (batch, features_dim)
        column = 0
        for key in self.keys:
            flat = np.asarray(observations[key]).reshape(n_rows, -1)  # (batch, input_dim)
            if key in self.encodings:
                self.encodings[key].numpy_into(flat, features, column)
                column += self.encodings[key].output_dim
            else:
                features[:, column : column + flat.shape[1]] = flat
                column += flat.shape[1]
        return features

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:  # type: ignore[override]
        parts = []
        for key in self.keys:
            flat = observations[key].flatten(start_dim=1)  # (batch, input_dim)
            parts.append(self.encodings[key].torch(flat) if key in self.encodings else flat)
        return th.cat(parts, dim=1)  # (batch, features_dim)
