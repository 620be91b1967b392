"""One logger for the whole hierarchy, with a key prefix per level."""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.utils import safe_mean


def prefixed_key(prefix: str, key: str) -> str:
    """Insert a level name after the key's namespace: ``train/loss`` -> ``train/selector/loss``."""
    namespace, sep, name = key.partition("/")
    return f"{namespace}/{prefix}/{name}" if sep else f"{prefix}/{key}"


class PrefixedLogger(Logger):
    """A view of another SB3 ``Logger`` that prefixes every key with a level name.

    The levels' SB3 learners record into it (``train/critic_loss`` becomes
    ``train/upper/critic_loss``); only the owning algorithm dumps the shared logger.

    :param base: the logger that receives the prefixed records.
    :param prefix: the level name.
    """

    def __init__(self, base: Logger, prefix: str) -> None:
        super().__init__(folder=base.get_dir(), output_formats=[])
        self.base = base
        self.prefix = prefix

    def record(self, key: str, value: Any, exclude: str | tuple[str, ...] | None = None) -> None:
        self.base.record(prefixed_key(self.prefix, key), value, exclude)

    def record_mean(self, key: str, value: float | None, exclude: str | tuple[str, ...] | None = None) -> None:
        self.base.record_mean(prefixed_key(self.prefix, key), value, exclude)

    def dump(self, step: int = 0) -> None:
        # the owning algorithm dumps the shared logger once for all levels
        return None


def record_finished_episodes(
    model: BaseAlgorithm, infos: list[dict[str, Any]], dones: np.ndarray, goals_reached: deque[int]
) -> None:
    """The episode bookkeeping every algorithm of the package does when episodes end on a step.

    SB3's episode and success buffers (the ``Monitor``'s ``episode`` entry and ``is_success``) and the
    goals each finished episode reached, from the step's ``infos`` and ``dones`` ``(n_envs,)``.
    """
    model._update_info_buffer(infos, dones)
    for info, done in zip(infos, dones, strict=True):
        if done:
            if "goals_reached" not in info:
                raise ValueError(
                    f"{type(model).__name__} reads info['goals_reached'] (the goals reached so far, an int) at the end "
                    "of every episode, and this environment's info has none (MultiGoalTracker.info gives it): see "
                    "docs/extending.md, 'your own environment'"
                )
            goals_reached.append(int(info["goals_reached"]))


def dump_episode_logs(
    model: BaseAlgorithm, goals_reached: Iterable[int], record_extra: Callable[[], None] | None = None
) -> None:
    """Record the episode statistics every algorithm of the package logs, then dump.

    ``rollout/ep_rew_mean``, ``ep_len_mean``, ``success_rate``, ``goals_reached`` and the ``time/``
    keys; ``record_extra`` records the algorithm's own keys before the dump.
    """
    assert model.ep_info_buffer is not None and model.ep_success_buffer is not None
    time_elapsed = max((time.time_ns() - model.start_time) / 1e9, sys.float_info.epsilon)
    fps = int((model.num_timesteps - model._num_timesteps_at_start) / time_elapsed)
    logger = model.logger
    logger.record("time/episodes", model._episode_num, exclude="tensorboard")
    if len(model.ep_info_buffer) > 0:
        logger.record("rollout/ep_rew_mean", safe_mean([ep["r"] for ep in model.ep_info_buffer]))
        logger.record("rollout/ep_len_mean", safe_mean([ep["l"] for ep in model.ep_info_buffer]))
    if len(model.ep_success_buffer) > 0:
        logger.record("rollout/success_rate", safe_mean(list(model.ep_success_buffer)))
    reached = list(goals_reached)
    if reached:
        logger.record("rollout/goals_reached", safe_mean(reached))
    if record_extra is not None:
        record_extra()
    logger.record("time/fps", fps)
    logger.record("time/time_elapsed", int(time_elapsed), exclude="tensorboard")
    logger.record("time/total_timesteps", model.num_timesteps, exclude="tensorboard")
    logger.dump(step=model.num_timesteps)
