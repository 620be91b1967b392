"""Checks on saved models that SB3's own loading leaves to a later, less clear error.

* :func:`check_saved_algorithm`: every algorithm of the package saves a zip of the same layout (SB3's),
  so ``HAC.load(<an HRLMG zip>)`` would build a HAC from HRL-MG's settings and fail on a missing
  learner. The zip's ``data`` entry tells which class saved it, by attribute names that only that
  class saves; it is read before SB3 builds anything.
* :func:`check_env_set`: ``learn()`` on a model loaded without an environment.
"""

from __future__ import annotations

import io
import json
import pathlib
import zipfile
from typing import Any, TypeVar

import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import open_path
from stable_baselines3.common.type_aliases import GymEnv

SelfCheckedLoad = TypeVar("SelfCheckedLoad", bound="CheckedLoad")

#: (class name, an attribute only that class saves), checked in order: how a zip's saver is told apart
SAVED_SIGNATURES: tuple[tuple[str, str], ...] = (
    ("HRLMG", "selector_rule"),
    ("HAC", "n_levels"),
    ("QLearning", "goal_segments"),
)


def saved_algorithm(path: str | pathlib.Path | io.BufferedIOBase) -> str | None:
    """The name of the package's algorithm class that saved the SB3 zip at ``path``.

    :param path: what ``load`` takes (a ``.zip`` suffix may be left out, as with SB3).
    :return: ``None`` when the file is no SB3 zip or was not saved by one of :data:`SAVED_SIGNATURES`
        (SB3's loading then reports what it finds).
    """
    file = open_path(path, "r", verbose=0, suffix="zip")
    position = file.tell()
    try:
        with zipfile.ZipFile(file) as archive:
            if "data" not in archive.namelist():
                return None
            saved = json.loads(archive.read("data").decode())
    except (zipfile.BadZipFile, ValueError):
        return None
    finally:
        if isinstance(path, str | pathlib.Path):
            file.close()
        else:  # the caller's stream: SB3 reads it next, from where it was
            file.seek(position)
    if not isinstance(saved, dict):
        return None
    return next((name for name, attribute in SAVED_SIGNATURES if attribute in saved), None)


def check_saved_algorithm(cls: type, path: str | pathlib.Path | io.BufferedIOBase) -> None:
    """Raise a ValueError when ``path`` holds a model of another of the package's algorithms than ``cls``.

    :param cls: the class whose ``load`` was called (a subclass of the saving class is fine).
    :param path: what ``load`` takes.
    """
    saved = saved_algorithm(path)
    if saved is not None and saved not in {klass.__name__ for klass in cls.__mro__}:
        raise ValueError(
            f"{path} holds a {saved} model, not a {cls.__name__} one: load it with {saved}.load(...) "
            f"(from sb3_hrlmg import {saved})"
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
    """SB3's ``load``, first checking that the file holds a model of this class (not another of the package's)."""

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
        return super().load(  # type: ignore[return-value]
            path,
            env=env,
            device=device,
            custom_objects=custom_objects,
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )
