"""Saving and loading a goal hierarchy: weights, optimisers, counters and replay buffers.

:class:`SavedHierarchy` is the persistence half of
:class:`~sb3_hrlmg.hierarchy.algorithm.HierarchicalAlgorithm`: SB3's zip holds the policy container's
weights (every learner's networks), each learner's optimisers and the levels' counters, and the
settings one JSON entry per field (the layout of the models saved before
:class:`~sb3_hrlmg.hierarchy.settings.ActuatorSettings` existed); the replay buffers of all learners
go to one pickle.
"""

from __future__ import annotations

import inspect
import io
import pathlib
from typing import Any

import torch as th
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl

from sb3_hrlmg.common.persistence import CheckedLoad
from sb3_hrlmg.hierarchy.levels import GoalLevel
from sb3_hrlmg.hierarchy.settings import ActuatorSettings


class SavedHierarchy(CheckedLoad):
    """SB3's saving and loading for a model made of goal levels and other SB3 learners.

    A subclass names its learners with :meth:`_goal_levels` and :meth:`_other_learners`.
    """

    actuator_settings: ActuatorSettings
    _level_counters: dict[str, dict[str, Any]]

    @classmethod
    def _check_load_keywords(cls, kwargs: dict[str, Any]) -> None:
        """``load``'s keywords replace the saved constructor arguments and settings by name
        (``HRLMG.load(path, selector="nearest", horizon=10)``); a name the constructor does not take is
        refused (SB3 would set it as a stray attribute)."""
        unknown = sorted(set(kwargs) - cls._constructor_arguments())
        if unknown:
            raise TypeError(
                f"{cls.__name__}.load() got unexpected keyword argument(s) {unknown}: it takes the constructor's "
                f"arguments (help({cls.__name__}))"
            )
        cls._check_run_keywords(kwargs)

    @classmethod
    def _check_run_keywords(cls, kwargs: dict[str, Any]) -> None:
        """Hook: check ``load``'s overrides of the arguments the constructor checks itself (SB3's
        ``load`` sets them without the constructor)."""

    @classmethod
    def _constructor_arguments(cls) -> set[str]:
        """The names the algorithm's own constructor takes (an adapter's ``*args, **kwargs``, the RL
        Zoo's, looked through)."""
        for klass in cls.__mro__:
            init = klass.__dict__.get("__init__")
            if init is None:
                continue
            parameters = inspect.signature(init).parameters
            if not any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
                return set(parameters) - {"self", "env", "policy", "_init_setup_model"}
        return set()

    def _goal_levels(self) -> dict[str, GoalLevel]:
        """The goal levels by attribute name (bottom first)."""
        raise NotImplementedError

    def _other_learners(self) -> dict[str, OffPolicyAlgorithm]:
        """SB3 learners that are not goal levels (a selector), by attribute name."""
        return {}

    def _excluded_save_params(self) -> list[str]:
        learners = [*self._goal_levels(), *self._other_learners()]
        # the running process's, not the model's
        transient = ["_rollout", "_warned_before_learning_starts", "_actor_pool"]
        return [*super()._excluded_save_params(), *learners, "actuator", "actuator_settings", *transient]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        optimizers = [f"{name}.policy.optimizer" for name in self._other_learners()]
        for name, level in self._goal_levels().items():
            if level.discrete:
                optimizers.append(f"{name}.model.policy.optimizer")
            else:
                optimizers += [f"{name}.model.actor.optimizer", f"{name}.model.critic.optimizer"]
        return ["policy", *optimizers], []

    def _collect_level_counters(self) -> None:
        counters: dict[str, dict[str, Any]] = {name: level.counters() for name, level in self._goal_levels().items()}
        for name, learner in self._other_learners().items():
            counters[name] = {
                "n_updates": learner._n_updates,
                "n_calls": getattr(learner, "_n_calls", 0),
                "num_timesteps": learner.num_timesteps,
                "exploration_rate": getattr(learner, "exploration_rate", 0.0),
            }
        self._level_counters = counters

    def _restore_level_counters(self) -> None:
        for name, level in self._goal_levels().items():
            level.restore_counters(self._level_counters[name])
        for name, learner in self._other_learners().items():
            counters = self._level_counters[name]
            learner._n_updates = int(counters["n_updates"])
            learner.num_timesteps = int(counters["num_timesteps"])
            if hasattr(learner, "_n_calls"):
                learner._n_calls = int(counters["n_calls"])
            if hasattr(learner, "exploration_rate"):
                learner.exploration_rate = float(counters["exploration_rate"])

    def save(self, path: str | pathlib.Path | io.BufferedIOBase, exclude: Any = None, include: Any = None) -> None:
        self._collect_level_counters()
        # the settings go into the zip's `data` one JSON entry per field, the layout of the models saved
        # before ActuatorSettings existed; `_absorb_saved_settings` reads them back at load
        saved = self.actuator_settings.as_dict()
        self.__dict__.update(saved)
        try:
            super().save(path, exclude=exclude, include=include)
        finally:
            for name in saved:
                del self.__dict__[name]

    def set_parameters(
        self, load_path_or_dict: Any, exact_match: bool = True, device: th.device | str = "auto"
    ) -> None:
        try:
            super().set_parameters(load_path_or_dict, exact_match=exact_match, device=device)
        except RuntimeError as error:
            if "size mismatch" not in str(error):
                raise
            # the likely cause on a grid world: a model saved before `one_hot_cells` existed. A
            # RuntimeError, as torch's: SB3's `load` treats a ValueError here as an old DQN format
            raise RuntimeError(
                f"the saved networks do not fit this model's ({error}). A model saved before "
                "one_hot_cells existed has raw inputs: load it with one_hot_cells=False"
            ) from error
        # acting runs on numpy copies of the networks: refresh them from the loaded weights
        for level in self._goal_levels().values():
            level.refresh_inference()

    def _named_buffers(self) -> dict[str, Any]:
        buffers: dict[str, Any] = {name: level.buffer for name, level in self._goal_levels().items()}
        buffers.update({name: learner.replay_buffer for name, learner in self._other_learners().items()})
        return buffers

    def save_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase) -> None:
        """Save the replay buffers of every learner to one pickle file."""
        save_to_pkl(path, self._named_buffers(), self.verbose)

    def load_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase, truncate_last_traj: bool = True) -> None:
        """Load the replay buffers saved by :meth:`save_replay_buffer` into every learner.

        :param truncate_last_traj: close the open sequences (the saved run stopped mid-attempt).
        """
        buffers = load_from_pkl(path, self.verbose)
        expected = set(self._named_buffers())
        if not isinstance(buffers, dict) or set(buffers) != expected:
            raise ValueError(
                f"{path} does not hold the replay buffers of this {type(self).__name__} "
                f"(a dict with keys {sorted(expected)})"
            )
        for name, current in self._named_buffers().items():
            for attribute in ("observation_space", "action_space"):
                saved, expected_space = getattr(buffers[name], attribute, None), getattr(current, attribute)
                if saved != expected_space:
                    raise ValueError(
                        f"{path} holds replay buffers of another environment: the {name} buffer's {attribute} is "
                        f"{saved}, this {type(self).__name__}'s is {expected_space}. Load the buffers saved with "
                        "this model (same environment and arguments)"
                    )
        for name, level in self._goal_levels().items():
            level.adopt_buffer(buffers[name], close_attempts=truncate_last_traj)
        for name, learner in self._other_learners().items():
            learner.replay_buffer = buffers[name]
        for buffer in buffers.values():
            buffer.device = self.device
