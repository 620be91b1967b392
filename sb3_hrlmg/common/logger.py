"""One logger for the whole hierarchy, with a key prefix per level."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.logger import Logger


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
