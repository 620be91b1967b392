"""Checks on saved models that SB3's own loading leaves to a later, less clear error.

* :func:`check_saved_algorithm`: every algorithm of the package saves a zip of the same layout (SB3's),
  so ``HAC.load(<an HRLMG zip>)`` would build a HAC from HRL-MG's settings and fail on a missing
  learner. The registry tells which class saved a zip (:func:`sb3_hrlmg.registry.saved_entry`)
  before SB3 builds anything.
* :func:`check_env_set`: ``learn()`` on a model loaded without an environment.
"""

from __future__ import annotations

import io
import os
import pathlib
from typing import Any, TypeVar

import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.type_aliases import GymEnv

from sb3_hrlmg.registry import saved_entry

SelfCheckedLoad = TypeVar("SelfCheckedLoad", bound="CheckedLoad")


def check_saved_algorithm(cls: type, path: str | pathlib.Path | io.BufferedIOBase) -> None:
    """Raise a ValueError when ``path`` holds a model of another of the package's algorithms than ``cls``.

    :param cls: the class whose ``load`` was called (a subclass of the saving class is fine).
    :param path: what ``load`` takes.
    """
    entry = saved_entry(path)
    if entry is None or entry.saved_marker is None:
        return  # not one of the package's zips: SB3's loading reports what it finds
    if entry.class_name not in {klass.__name__ for klass in cls.__mro__}:
        raise ValueError(
            f"{path} holds a {entry.class_name} model, not a {cls.__name__} one: load it with "
            f"{entry.class_name}.load(...) (from sb3_hrlmg import {entry.class_name}), or with sb3_hrlmg.load(path)"
        )


def check_env_set(model: BaseAlgorithm) -> None:
    """Raise SB3's error for ``learn()`` without an environment, saying how to give one."""
    if model.env is None:
        name = type(model).__name__
        raise ValueError(
            f"You must set the environment before calling learn(): model.set_env(env), or load the model "
            f"with {name}.load(path, env=env)"
        )


class CheckedLoad(BaseAlgorithm):
    """SB3's ``load``, first checking that the file holds a model of this class (not another of the package's),
    and SB3's ``save`` made atomic for a path: the zip is written beside it and swapped in whole, so a
    failed save (a full disk, a kill) leaves the previous file as it was."""

    @classmethod
    def _check_load_keywords(cls, kwargs: dict[str, Any]) -> None:
        """Hook: refuse ``load`` keywords the class does not take (default: SB3's, any)."""

    def save(self, path: str | pathlib.Path | io.BufferedIOBase, exclude: Any = None, include: Any = None) -> None:
        if not isinstance(path, str | pathlib.Path):
            super().save(path, exclude=exclude, include=include)  # a stream: the caller's to manage
            return
        target = pathlib.Path(path)
        if target.suffix == "":  # SB3 appends its suffix to a path without one
            target = target.with_suffix(".zip")
        if target.is_dir():
            super().save(path, exclude=exclude, include=include)  # SB3's own answer (it saves beside the folder)
            return
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{target.name}.{os.getpid()}.partial")
        try:
            super().save(partial, exclude=exclude, include=include)
            os.replace(partial, target)
        finally:
            partial.unlink(missing_ok=True)

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfCheckedLoad],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfCheckedLoad:
        check_saved_algorithm(cls, path)
        cls._check_load_keywords(kwargs)
        return super().load(  # type: ignore[return-value]
            path,
            env=env,
            device=device,
            custom_objects=custom_objects,
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )
