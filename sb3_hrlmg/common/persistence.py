"""Checks on saved models that SB3's own loading leaves to a later, less clear error.

* :func:`check_model_zip`: a file that is not a whole SB3 model zip (not a zip, cut short, without an
  entry SB3's load needs, or with a corrupt ``data`` entry), told apart by reading the zip's directory
  before SB3 reads it (SB3 would say "No data found", or fail on a JSON or a missing key).
* :func:`check_saved_algorithm`: every algorithm of the package saves a zip of the same layout (SB3's),
  so ``HAC.load(<an HRLMG zip>)`` would build a HAC from HRL-MG's settings and fail on a missing
  learner, and a stock SB3 model (the DDPG+HER baseline's) on a missing goal_spec. The registry tells
  which class saved a zip (:func:`sb3_hrlmg.registry.saved_entry`) before SB3 builds anything.
* :func:`check_env_set`: ``learn()`` on a model loaded without an environment.
"""

from __future__ import annotations

import io
import json
import os
import pathlib
import zipfile
import zlib
from typing import Any, TypeVar

import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import open_path
from stable_baselines3.common.type_aliases import GymEnv

from sb3_hrlmg.registry import saved_data, saved_entry

SelfCheckedLoad = TypeVar("SelfCheckedLoad", bound="CheckedLoad")

#: the entries of a model zip that SB3's ``load`` cannot do without, and what they hold
REQUIRED_ENTRIES: dict[str, str] = {"data": "the model's settings, JSON", "policy.pth": "the policy's weights"}
#: how a zip's first entry begins (its local file header)
_LOCAL_FILE_HEADER = b"PK\x03\x04"


def check_model_zip(path: str | pathlib.Path | io.BufferedIOBase) -> None:
    """Raise a ValueError that names the file and what is wrong with it unless ``path`` is a whole SB3 model zip.

    Reads the zip's directory and its ``data`` entry (what SB3 reads first); a stream is left where it was.

    :param path: what ``load`` takes (a ``.zip`` suffix may be left out, as with SB3).
    """
    file = open_path(path, "r", verbose=0, suffix="zip")
    name = getattr(file, "name", None)
    position = file.tell()
    try:
        problem = _model_zip_problem(file)
    finally:
        if isinstance(path, str | pathlib.Path):
            file.close()
        else:
            file.seek(position)
    if problem is not None:
        raise ValueError(f"{name if isinstance(name, str) else path} cannot be loaded as a model: {problem}")


def _model_zip_problem(file: io.BufferedIOBase) -> str | None:
    """What is wrong with the model zip ``file`` (read from where it is), ``None`` when nothing is."""
    start = file.tell()
    head = file.read(34)  # a local file header (30 bytes) and the first entry's name
    file.seek(start)
    if not head:
        return "the file is empty"
    # SB3 writes 'data' first: a file that begins with that entry began as a model zip
    begins_as_model = head[:4] == _LOCAL_FILE_HEADER and head[26:28] == b"\x04\x00" and head[30:34] == b"data"
    truncated = (
        "it is truncated: it begins as a zip, but the end of a zip (the list of its entries) is missing; "
        "a save or a copy was cut short"
    )
    try:
        archive = zipfile.ZipFile(file)
    except zipfile.BadZipFile:
        if head[:4] == _LOCAL_FILE_HEADER:
            return truncated
        return f"it is not a zip file (a saved model is SB3's zip, with the entries {list(REQUIRED_ENTRIES)})"
    with archive:
        names = archive.namelist()
        if "data" not in names:
            # the zip found at the end of a cut file is a policy.pth of its own (torch saves zips)
            if begins_as_model:
                return truncated
            return f"it is a zip but not a saved model: it has no 'data' entry (its first entries: {names[:4]})"
        for entry, holds in REQUIRED_ENTRIES.items():
            if entry not in names:
                return f"it has no entry '{entry}' ({holds}): it is not a whole model zip"
        try:
            settings = json.loads(archive.read("data").decode())
        except (zipfile.BadZipFile, zlib.error, EOFError) as error:  # bad CRC, corrupt or cut deflate stream
            return f"its 'data' entry ({REQUIRED_ENTRIES['data']}) is corrupt: {error}"
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            return f"its 'data' entry ({REQUIRED_ENTRIES['data']}) is corrupt, not the JSON SB3 writes: {error}"
    if not isinstance(settings, dict):
        return f"its 'data' entry holds a JSON {type(settings).__name__}, not the object of a model's settings"
    return None


def sb3_algorithm_name(saved: dict[str, Any]) -> str | None:
    """The stock SB3 (or sb3-contrib) algorithm whose model's ``data`` is ``saved``, as its import path
    (``"stable_baselines3.DDPG"``), read from the module of its policy class and, where two algorithms
    share a policy, from their settings; ``None`` when the policy is the package's own or from elsewhere."""
    policy = saved.get("policy_class")
    module = policy.get("__module__") if isinstance(policy, dict) else None
    parts = module.split(".") if isinstance(module, str) else []
    if len(parts) < 3 or parts[0] not in ("stable_baselines3", "sb3_contrib"):
        return None
    family = parts[1]  # stable_baselines3.<family>.policies
    if family == "td3":  # DDPG is TD3 without the delayed, smoothed target policy
        name = "DDPG" if saved.get("policy_delay") == 1 and saved.get("target_noise_clip") == 0.0 else "TD3"
    elif family == "common":  # the actor-critic policies of PPO and A2C
        name = "PPO" if "clip_range" in saved else "A2C"
    else:
        name = family.upper()
    return f"{parts[0]}.{name}"


def check_saved_algorithm(cls: type, path: str | pathlib.Path | io.BufferedIOBase, purpose: str = "") -> None:
    """Raise a ValueError when ``path`` holds a model of another algorithm than ``cls``: another of the
    package's, or a stock SB3 one (the DDPG+HER baseline's, or any other).

    :param cls: the class whose ``load`` was called (a subclass of the saving class is fine).
    :param path: what ``load`` takes.
    :param purpose: what the file was given for, said instead of how to load it (e.g. for ``actuator_from``).
    """
    entry = saved_entry(path)
    if entry is None or entry.saved_marker is None:
        saved = saved_data(path)
        other = None if saved is None else sb3_algorithm_name(saved)
        if other is None:
            return  # not a zip of a known algorithm: SB3's loading reports what it finds
        short = other.rpartition(".")[2]
        advice = f"load it with {other}.load(path)" + (" or sb3_hrlmg.load(path)" if short == "DDPG" else "")
        raise ValueError(f"{path} holds an SB3 {short} model, not a {cls.__name__} one: {purpose or advice}")
    if entry.class_name not in {klass.__name__ for klass in cls.__mro__}:
        advice = (
            f"load it with {entry.class_name}.load(...) (from sb3_hrlmg import {entry.class_name}), "
            "or with sb3_hrlmg.load(path)"
        )
        raise ValueError(f"{path} holds a {entry.class_name} model, not a {cls.__name__} one: {purpose or advice}")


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
        check_model_zip(path)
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
