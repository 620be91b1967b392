"""Replay samples for the update tests: minibatches joined as one phase's draw."""

from __future__ import annotations

from collections.abc import Sequence

import torch as th
from stable_baselines3.common.type_aliases import DictReplayBufferSamples


def concatenate_samples(batches: Sequence[DictReplayBufferSamples]) -> DictReplayBufferSamples:
    """One ``DictReplayBufferSamples`` of several, row after row (what a phase's single draw returns)."""

    def cat(values: list) -> object:
        if values[0] is None:  # n-step discounts: unused by the levels
            return None
        if isinstance(values[0], dict):
            return {key: th.cat([value[key] for value in values]) for key in values[0]}
        return th.cat(values)

    return DictReplayBufferSamples(*(cat([getattr(batch, name) for batch in batches]) for name in batches[0]._fields))
