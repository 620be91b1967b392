"""The machinery the package's goal hierarchies (HRL-MG, HAC) share, as an SB3 ``BaseAlgorithm``.

A subclass adds its own constructor arguments to the shared constructor (the goal levels'
:class:`~sb3_hrlmg.hierarchy.settings.ActuatorSettings` and SB3's arguments), builds its learners in
``_setup_model`` (between :meth:`HierarchicalAlgorithm._prepare_setup` and
:meth:`HierarchicalAlgorithm._build_actuator`: goal levels, a :class:`GoalHierarchy` named ``actuator``,
possibly a selector) and provides the hooks ``_train_learners``, ``_goal_levels``,
``_choose_end_goal``, ``_actuator_depth`` and, optionally, ``_other_learners``, ``_check_arguments``,
``_record_logs``, ``_stop_on_new_goal`` and ``_on_option_end``. Everything else lives here once:
reading the environment's ``goal_spec`` and resolving the settings against it, the step-wise
training loop over a VecEnv with SB3 callbacks, logging, stateful prediction on the same step-wise
rules, saving and loading (weights, optimisers, counters, replay buffers).
"""

from __future__ import annotations

import inspect
import io
import math
import pathlib
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar, NamedTuple, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import safe_mean
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize, unwrap_vec_wrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_hrlmg.common.conventions import env_and_policy
from sb3_hrlmg.common.logger import PrefixedLogger, dump_episode_logs, record_finished_episodes
from sb3_hrlmg.common.persistence import CheckedLoad, check_env_set
from sb3_hrlmg.defaults import GENERIC_DEFAULTS, default_total_timesteps, environment_defaults
from sb3_hrlmg.envs.core import GoalSpec, check_multi_goal_space
from sb3_hrlmg.hierarchy.actuator import GoalHierarchy, HierarchyRows, PursuitEnd
from sb3_hrlmg.hierarchy.levels import GoalLevel
from sb3_hrlmg.hierarchy.option_env import episode_step_limit
from sb3_hrlmg.hierarchy.policies import HierarchyPolicy
from sb3_hrlmg.hierarchy.settings import LEGACY_SETTING_VALUES, ActuatorSettings

SelfHierarchicalAlgorithm = TypeVar("SelfHierarchicalAlgorithm", bound="HierarchicalAlgorithm")


class VecStep(NamedTuple):
    """What one step of every environment returned to the training loop.

    :param obs: the batched observations to act on next (after automatic resets).
    :param next_states: ``(n_envs, state_dim)``: the states the step reached (terminal ones at an
        episode end).
    :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached on the step.
    :param dones: ``(n_envs,)`` bool: the episode ended (terminated or truncated).
    :param finished: how many episodes ended (``dones.sum()``).
    :param terminated: ``(n_envs,)`` bool: the episode terminated (every goal reached, or a fall).
    :param terminal_obs: the terminal observations of the rows whose episode ended, by row.
    :param keep_training: False when a callback or the step budget stops training.
    :param failed: ``(n_envs,)`` bool: the episode terminated without success (an Ant made with
        ``terminate_on_fall`` fell over), a state no later step can make good.
    """

    obs: dict[str, np.ndarray]
    next_states: np.ndarray
    newly_reached: np.ndarray
    dones: np.ndarray
    finished: int
    terminated: np.ndarray
    terminal_obs: dict[int, dict[str, np.ndarray]]
    keep_training: bool
    failed: np.ndarray

    def final_obs(self, row: int) -> dict[str, np.ndarray]:
        """The observation ``row``'s step reached (the terminal one at an episode end)."""
        if row in self.terminal_obs:
            return self.terminal_obs[row]
        return {key: value[row] for key, value in self.obs.items()}


def _stack(arrays: list[np.ndarray]) -> np.ndarray:
    """``np.stack`` of one array per environment; a view for one environment (the common case)."""
    return np.asarray(arrays[0])[None] if len(arrays) == 1 else np.stack(arrays)


@dataclass
class _Collection:
    """The training loop's state between steps of one ``learn`` call.

    :param rows: the hierarchy's per-environment state.
    :param option_obs: per row, the observation the current pursuit (option) began from.
    :param attempts: ``(n_envs,)``: subgoals proposed to the bottom level in the row's episode.
    :param hits: ``(n_envs,)``: how many of them it reached.
    :param pursuits_ended: some row's pursuit ended on the last step (or none has begun yet), so
        some rows need an end goal before the next step.
    """

    rows: HierarchyRows
    option_obs: list[dict[str, np.ndarray]]
    attempts: np.ndarray
    hits: np.ndarray
    pursuits_ended: bool = True


def same_goal_spec(a: GoalSpec, b: GoalSpec) -> bool:
    """Whether two environments declare the same goal and subgoal spaces, projections and tests."""
    return (
        a.goal_space == b.goal_space
        and a.subgoal_space == b.subgoal_space
        and a.goal_test == b.goal_test
        and a.subgoal_test == b.subgoal_test
        and a.goal_projection == b.goal_projection
        and a.subgoal_projection == b.subgoal_projection
        and (a.subgoal_cells is None) == (b.subgoal_cells is None)
        and (a.subgoal_cells is None or np.array_equal(a.subgoal_cells, b.subgoal_cells))
    )


class _SettingAttribute:
    """``model.<field>``: a read-only view of one field of the model's resolved :class:`ActuatorSettings`.

    A data descriptor, so it wins over an instance entry of the same name: SB3's ``load`` writes a
    saved model's fields (and its keyword overrides) into the instance ``__dict__``, where
    :meth:`HierarchicalAlgorithm._absorb_saved_settings` collects them into the settings.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.__doc__ = f"The model's ``actuator_settings.{name}`` (resolved against the environment)."

    def __get__(self, model: HierarchicalAlgorithm | None, owner: type | None = None) -> Any:
        if model is None:
            return self
        return getattr(model.actuator_settings, self.name)

    def __set__(self, model: HierarchicalAlgorithm, value: Any) -> None:
        if value is getattr(model.actuator_settings, self.name):
            return  # SB3's BaseAlgorithm.__init__ stores the learning rate it is passed: the settings' own
        raise AttributeError(
            f"{self.name} is one of the model's frozen actuator settings: pass {self.name}=... to the constructor "
            f"or to load(), or build a model with actuator_settings=dataclasses.replace(model.actuator_settings, "
            f"{self.name}=...)"
        )


def _with_setting_attributes(cls: type[SelfHierarchicalAlgorithm]) -> type[SelfHierarchicalAlgorithm]:
    """Give ``cls`` one :class:`_SettingAttribute` per :class:`ActuatorSettings` field."""
    for item in fields(ActuatorSettings):
        setattr(cls, item.name, _SettingAttribute(item.name))
    return cls


def _full_signature(init: Callable[..., None]) -> inspect.Signature:
    """A subclass constructor's signature as its callers see it: its own parameters, then the shared
    constructor's (:class:`HierarchicalAlgorithm`) and the :class:`ActuatorSettings` fields, keyword-only.

    What ``help()``, the RL Zoo's samplers and ``sb3_hrlmg.protocol`` read; the subclass's own
    ``**kwargs`` forwards exactly these.
    """
    keyword = inspect.Parameter.KEYWORD_ONLY
    own = [p for p in list(inspect.signature(init).parameters.values())[1:] if p.kind is not p.VAR_KEYWORD]
    present = {p.name for p in own}
    shared = [
        p.replace(kind=keyword)
        for p in list(inspect.signature(HierarchicalAlgorithm.__init__).parameters.values())[1:]
        if p.name not in present and p.kind is not p.VAR_KEYWORD
    ]
    settings = [
        inspect.Parameter(item.name, keyword, default=item.default, annotation=item.type)
        for item in fields(ActuatorSettings)
    ]
    return inspect.Signature([*own, *shared, *settings])


@_with_setting_attributes
class HierarchicalAlgorithm(CheckedLoad):
    """Base class of the package's goal hierarchies, and their shared constructor; see the module
    docstring for the hooks.

    A subclass's constructor sets its own arguments as attributes (what ``_actuator_depth`` and its
    ``_setup_model`` read) and passes every other argument on to this one, which reads the
    environment, resolves the settings and builds the model. The subclass's ``inspect.signature``
    lists its own arguments, then these, then the :class:`ActuatorSettings` fields (keyword-only), and
    each field reads as a read-only attribute (``model.horizon``: the resolved value).

    :param env: the multi-goal environment (an id or an instance with the package's observation
        layout and a ``goal_spec``). ``None`` only when loading.
    :param policy: "MultiInputPolicy" (the container of the levels' SB3 policies; kept for SB3/RL Zoo
        construction). SB3's positional order ``HRLMG("MultiInputPolicy", env)`` works as well as ``HRLMG(env)``.
    :param actuator_settings: the goal levels' settings as one object; keyword arguments named after
        its fields replace those fields (``None``: the defaults of :class:`ActuatorSettings`).
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log folder (None: no TensorBoard).
    :param policy_kwargs: unused placeholder kept for SB3/RL Zoo compatibility (must be empty).
    :param verbose: 0 silent, 1 training logs, 2 debug.
    :param seed: seed of everything (networks, exploration, environment).
    :param device: torch device ("auto" picks CUDA when present; the networks are small, CPU is fine).
    :param _init_setup_model: build the networks at construction (False only for loading).
    :param actuator_kwargs: :class:`ActuatorSettings` fields by name (``horizon=10``); any other name
        is a ``TypeError`` that lists the fields.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": HierarchyPolicy}  # type: ignore[dict-item]
    policy: HierarchyPolicy  # type: ignore[assignment]
    actuator: GoalHierarchy
    actuator_settings: ActuatorSettings
    #: what ``inspect.signature`` reports for a subclass (set in ``__init_subclass__``)
    __signature__: ClassVar[inspect.Signature]
    goal_spec: GoalSpec | None
    _rng: np.random.Generator

    def __init__(
        self,
        env: GymEnv | str | None,
        policy: str | type,
        actuator_settings: ActuatorSettings | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        **actuator_kwargs: Any,
    ) -> None:
        name = type(self).__name__
        if policy_kwargs:
            raise ValueError(
                f"{name} takes no policy_kwargs: set net_arch and the other arguments of its docstring instead"
            )
        # set before SB3's constructor, which stores the learning rate through the settings' attribute
        self.actuator_settings = ActuatorSettings.from_keywords(actuator_kwargs, actuator_settings, owner=name)
        env, policy = self._env_and_policy(env, policy)
        super().__init__(
            policy=policy,  # type: ignore[arg-type]
            env=env,
            learning_rate=self.actuator_settings.learning_rate,
            policy_kwargs=None,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Box, spaces.Discrete),
        )
        self.goal_spec = None
        self._init_statistics(stats_window_size)
        if self.env is not None:
            self._read_environment()
        if _init_setup_model:
            self._setup_model()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "__init__" in cls.__dict__:  # a subclass without its own constructor inherits the signature
            cls.__signature__ = _full_signature(cls.__init__)

    # ------------------------------------------------------------ hooks
    def _goal_levels(self) -> dict[str, GoalLevel]:
        """The goal levels by attribute name (bottom first)."""
        raise NotImplementedError

    def _other_learners(self) -> dict[str, OffPolicyAlgorithm]:
        """SB3 learners that are not goal levels (a selector), by attribute name."""
        return {}

    def _train_learners(self) -> None:
        """Update the learners after a training episode."""
        raise NotImplementedError

    def _choose_end_goal(self, obs: dict[str, np.ndarray], deterministic: bool) -> int:
        """The end goal to pursue next, from an unbatched observation (prediction)."""
        raise NotImplementedError

    @property
    def _stop_on_new_goal(self) -> bool:
        """Whether reaching any unreached goal ends the pursuit of the current one."""
        return False

    def _record_logs(self) -> None:
        """Record the subclass's own scalars before a dump."""

    @property
    def _actuator_depth(self) -> int:
        """Goal levels below the end goal that share the step limit (the default horizon's root)."""
        raise NotImplementedError

    def _check_arguments(self) -> None:
        """Check the subclass's own arguments (the settings check themselves)."""

    # ----------------------------------------------------------- set-up
    def _init_statistics(self, stats_window_size: int) -> None:
        self._level_counters: dict[str, dict[str, Any]] = {}
        self._recent_goals_reached: deque[int] = deque(maxlen=stats_window_size)
        self._recent_subgoal_hits: deque[float] = deque(maxlen=stats_window_size)
        # max_updates_per_step's bookkeeping: primitive steps since the last training phase, the
        # fraction of an update carried over, and the last phase's share of gradient_steps
        self._steps_since_phase = 0
        self._update_credit = 0.0
        self._phase_update_share = 1.0

    @classmethod
    def _env_and_policy(cls, env: GymEnv | str | type | None, policy: str | type) -> tuple[GymEnv | str | None, Any]:
        """The constructor's ``(env, policy)``, also in SB3's positional order (:func:`env_and_policy`)."""
        return env_and_policy(env, policy, cls.policy_aliases)

    def _check_observation_layout(self) -> None:
        assert self.env is not None
        name = type(self).__name__
        if unwrap_vec_wrapper(self.env, VecNormalize) is not None:
            raise ValueError(
                f"{name} does not support VecNormalize: every level's goal test, the hindsight relabelling "
                "and the dynamic goal test compare raw states with raw goals (positions within a threshold), "
                "which normalised observations would break; pass the environment without VecNormalize"
            )
        check_multi_goal_space(self.observation_space, name)

    def _steps_per_goal(self) -> float:
        """The episodes' step limit (a ``TimeLimit`` wrapper's when smaller) per desired goal."""
        assert self.env is not None
        n_goals = int(self.observation_space["reached"].n)  # type: ignore[index]
        return episode_step_limit(self.env) / n_goals

    def _read_environment(self) -> None:
        assert self.env is not None
        self._check_observation_layout()
        goal_spec = self.env.get_attr("goal_spec")[0]
        if self.goal_spec is not None and not same_goal_spec(self.goal_spec, goal_spec):
            raise ValueError("the environment's goal_spec differs from the one this model was trained with")
        self.goal_spec = goal_spec
        self._resolve_settings()
        if self.actuator_settings.terminate_on_fall and not self.env.has_attr("set_terminate_on_fall"):
            env_id = getattr(self.env.get_attr("spec")[0], "id", None)
            raise ValueError(
                "terminate_on_fall=True needs environments with a set_terminate_on_fall method (the package's "
                f"Ant tasks); {env_id or 'this environment'} has none: use terminate_on_fall=False"
            )

    def _resolve_settings(self) -> None:
        """Resolve the settings against the goal spec and, where there is one, the environment.

        Once resolved, a value stays (a saved model keeps its horizon on another environment or
        none); a ``None`` put back by a load override is resolved again.
        """
        assert self.goal_spec is not None
        steps_per_goal, env_id = None, None
        if self.env is not None:
            steps_per_goal = self._steps_per_goal()
            env_id = getattr(self.env.get_attr("spec")[0], "id", None)
        algorithm = next((cls.__name__ for cls in type(self).__mro__ if cls.__name__ in GENERIC_DEFAULTS), "")
        self.actuator_settings = self.actuator_settings.resolve(
            self.goal_spec, steps_per_goal, self._actuator_depth, environment_defaults(algorithm, env_id)
        )

    def _absorb_saved_settings(self) -> None:
        """Move entries named after settings fields from the instance ``__dict__`` into the settings.

        SB3's ``load`` writes the saved fields there (``save`` stores them one by one, as models saved
        before :class:`ActuatorSettings` existed did), then its keyword overrides, which so win.
        """
        names = [item.name for item in fields(ActuatorSettings) if item.name in self.__dict__]
        if names:
            saved = {name: self.__dict__.pop(name) for name in names}
            # a zip saved before a setting existed behaves as it was trained
            for name, value in LEGACY_SETTING_VALUES.items():
                saved.setdefault(name, value)
            self.actuator_settings = ActuatorSettings.from_keywords(saved, self.actuator_settings)

    def _prepare_setup(self) -> spaces.Box:
        """The start of every ``_setup_model``: the settings (and the subclass's arguments) read back
        and checked, the learning-rate schedule, the seeds; returns the robot's state space."""
        if self.goal_spec is None:
            raise ValueError(
                f"{type(self).__name__} needs an environment (or a saved model) to read its goal_spec from"
            )
        self._absorb_saved_settings()
        self._resolve_settings()
        self._check_arguments()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(self.seed)
        assert isinstance(self.observation_space, spaces.Dict)
        state_space = self.observation_space["observation"]
        assert isinstance(state_space, spaces.Box)
        return state_space

    def _goal_level(self, name: str, index: int, n_levels: int, seed_offset: int) -> GoalLevel:
        """Goal level ``index`` (0: the bottom) of ``n_levels``, seeded ``seed + seed_offset``.

        The top level pursues end goals, the others subgoals; the bottom one acts in the
        environment's action space, those above propose subgoals (:meth:`_subgoal_level_parts`).
        """
        assert self.goal_spec is not None and isinstance(self.observation_space, spaces.Dict)
        goal_spec, settings = self.goal_spec, self.actuator_settings
        top = index == n_levels - 1
        if index == 0:
            action_space, subgoal_cells = self._primitive_action_space(), None
            algorithm = "dqn" if isinstance(self.action_space, spaces.Discrete) else settings.level_algorithm
        else:
            action_space, algorithm, subgoal_cells = self._subgoal_level_parts()
        return GoalLevel(
            name,
            self.observation_space["observation"],  # type: ignore[arg-type]
            goal_spec.goal_space if top else goal_spec.subgoal_space,
            goal_spec.goal_test if top else goal_spec.subgoal_test,
            action_space,
            settings.level_config(algorithm),
            device=self.device,
            seed=None if self.seed is None else self.seed + seed_offset,
            subgoal_cells=subgoal_cells,
            cell_coordinates=self._cell_coordinates(),
            child_goal_test=None if index == 0 else goal_spec.subgoal_test,
        )

    def _primitive_action_space(self) -> spaces.Space:
        """The bottom level's action space: the environment's, a ``Box`` shrunk about its centre by
        ``primitive_action_scale``."""
        scale = float(self.actuator_settings.primitive_action_scale)
        space = self.action_space
        if scale == 1.0 or not isinstance(space, spaces.Box):
            return space
        centre = (space.high.astype(np.float64) + space.low) / 2.0
        half_range = (space.high.astype(np.float64) - space.low) / 2.0 * scale
        return spaces.Box((centre - half_range).astype(space.dtype), (centre + half_range).astype(space.dtype))

    def _build_actuator(
        self,
        names: Sequence[str],
        seed_offsets: Sequence[int],
        top_limit: int | None,
        other_policies: Mapping[str, BasePolicy] | None = None,
    ) -> None:
        """The end of every ``_setup_model``: the goal levels (attributes ``names``, bottom first), the
        hierarchy ``actuator`` over them, the policy container and the restored counters.

        :param seed_offsets: per level, its seed's offset from the model's.
        :param top_limit: actions per goal of the top level (``None``: until the end goal is reached).
        :param other_policies: the policies of the learners that are not goal levels, first in the container.
        """
        assert self.goal_spec is not None
        levels = []
        for index, (name, offset) in enumerate(zip(names, seed_offsets, strict=True)):
            level = self._goal_level(name, index, len(names), offset)
            setattr(self, name, level)
            levels.append(level)
        self.actuator = self.actuator_settings.hierarchy(levels, self.goal_spec, top_limit)
        level_policies = {name: level.model.policy for name, level in zip(names, levels, strict=True)}
        self.policy = HierarchyPolicy({**(other_policies or {}), **level_policies}, predict=self.predict)
        if self._level_counters:
            self._restore_level_counters()

    def _train_levels(self, levels: Iterable[GoalLevel]) -> bool:
        """Train ``levels`` in the given order once ``learning_starts`` steps are collected; return whether they did."""
        settings = self.actuator_settings
        # resolved against the environment (ActuatorSettings.resolve)
        assert settings.learning_starts is not None and settings.gradient_steps is not None
        assert settings.batch_size is not None
        updates = self._phase_gradient_steps()
        if self.num_timesteps < settings.learning_starts:
            return False
        self._phase_update_share = updates / settings.gradient_steps if settings.gradient_steps else 0.0
        for level in levels:
            level.train(updates, settings.batch_size, self._current_progress_remaining)
        return True

    def _phase_gradient_steps(self) -> int:
        """This training phase's updates per goal level: ``gradient_steps``, or fewer where
        ``max_updates_per_step`` times the steps collected since the last phase allows fewer."""
        settings = self.actuator_settings
        assert settings.gradient_steps is not None and settings.max_updates_per_step is not None
        steps = self._steps_since_phase
        self._steps_since_phase = 0
        if math.isinf(settings.max_updates_per_step):
            return settings.gradient_steps
        credit = self._update_credit + settings.max_updates_per_step * steps
        updates = min(settings.gradient_steps, int(credit))
        # a phase cut by the cap drops its surplus: long episodes must not bank updates for short ones
        self._update_credit = credit - updates if updates < settings.gradient_steps else 0.0
        return updates

    def _episode_step_limit(self) -> int:
        """The step limit the training environment's episodes really have (a ``TimeLimit``'s when smaller)."""
        assert self.env is not None
        return episode_step_limit(self.env)

    def _subgoal_level_parts(self) -> tuple[spaces.Space, str, np.ndarray | None]:
        """Action space, learner and subgoal cells of a level that proposes subgoals.

        Over a continuous subgoal space: the subgoal ``Box`` and ``level_algorithm``. With
        ``discrete_subgoals`` over an environment's ``subgoal_cells`` (the maze): ``Discrete(n_cells)``
        and DQN, so the level picks a cell by its Q-values instead of following a critic's gradient
        across walls.
        """
        assert self.goal_spec is not None
        if self.uses_discrete_subgoals:
            cells = self.goal_spec.subgoal_cells
            assert cells is not None
            return spaces.Discrete(len(cells)), "dqn", cells
        return self.goal_spec.subgoal_space, self.actuator_settings.level_algorithm, None

    @property
    def uses_discrete_subgoals(self) -> bool:
        """Whether subgoals are proposed over the environment's ``subgoal_cells``."""
        return bool(self.actuator_settings.discrete_subgoals)

    @property
    def uses_one_hot_cells(self) -> bool:
        """Whether the goal levels see one-hot encoded cell coordinates."""
        return bool(self.actuator_settings.one_hot_cells)

    @property
    def uses_reachable_subgoals(self) -> bool:
        """Whether levels over subgoal cells propose greedily only cells the level below can reach."""
        return bool(self.actuator_settings.reachable_subgoals)

    def _cell_coordinates(self) -> tuple[int, ...] | None:
        """The state entries a goal level one-hot encodes (``GoalLevel(cell_coordinates=...)``)."""
        assert self.goal_spec is not None
        return self.goal_spec.subgoal_projection.indices if self.uses_one_hot_cells else None

    # --------------------------------------------------------- training
    def _set_level_loggers(self) -> None:
        for level in self._goal_levels().values():
            level.set_logger(self.logger)
        for name, learner in self._other_learners().items():
            learner.set_logger(PrefixedLogger(self.logger, name))

    def _setup_learn(self, *args: Any, **kwargs: Any) -> tuple[int, BaseCallback]:
        check_env_set(self)
        if self.env is not None and self.goal_spec is not None:
            self._read_environment()
        self._switch_on_fall_termination()
        total_timesteps, callback = super()._setup_learn(*args, **kwargs)
        self._set_level_loggers()
        return total_timesteps, callback

    def _switch_on_fall_termination(self) -> None:
        """With ``terminate_on_fall``, make the training environments end an episode on a fall.

        Done when learning starts, on whatever environment the model then trains on (the constructor's
        or a later ``set_env``), so that the environments a model is evaluated on play the task as made.
        """
        if self.actuator_settings.terminate_on_fall and self.env is not None:
            self.env.env_method("set_terminate_on_fall", True)

    def learn(
        self: SelfHierarchicalAlgorithm,
        total_timesteps: int | None = None,
        callback: MaybeCallback = None,
        log_interval: int = 10,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfHierarchicalAlgorithm:
        """Train for ``total_timesteps`` primitive environment steps.

        All environments of the VecEnv advance together, one primitive action per step. Update
        schedule: after every finished episode (of any environment) each learner runs its
        ``gradient_steps`` updates, so ``n`` episodes finishing on one step give ``n`` training
        phases, as ``n`` episodes of one environment would. When the budget or a callback stops
        training, every environment's pursuit ends there (its transitions stored) and the learners
        train once more (counted as an episode, as for one environment); the episodes go on at the
        next ``learn(..., reset_num_timesteps=False)``.

        :param total_timesteps: primitive steps to train for; ``None``: the paper's protocol of 2,000
            training episodes counted at the episode step limit
            (``sb3_hrlmg.defaults.default_total_timesteps``: 2M steps on ``AntMultiGoal-v0`` with 2 goals).
        :param callback: SB3 callback(s), called after every primitive step.
        :param log_interval: episodes between log dumps (None or 0: never).
        :param tb_log_name: TensorBoard run name (default: the algorithm's class name).
        :param reset_num_timesteps: restart the step counter (False: continue a loaded run).
        :param progress_bar: show a tqdm/rich progress bar.
        """
        if total_timesteps is None:
            if self.env is None:
                raise ValueError("learn() without total_timesteps needs an environment to read its step limit from")
            total_timesteps = default_total_timesteps(self._episode_step_limit())
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name or type(self).__name__, progress_bar
        )
        previous_threads = th.get_num_threads()
        if self.actuator_settings.torch_num_threads is not None:
            th.set_num_threads(self.actuator_settings.torch_num_threads)
        callback.on_training_start(locals(), globals())
        try:
            self._learn_steps(total_timesteps, callback, log_interval)
        finally:
            th.set_num_threads(previous_threads)
        callback.on_training_end()
        return self

    def _after_collection(self, log_interval: int | None) -> None:
        """Train the learners after a collected episode (``_episode_num`` counts it already)."""
        self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
        self._train_learners()
        if log_interval and self._episode_num % log_interval == 0:
            self._dump_logs()

    def _learn_steps(self, total_timesteps: int, callback: BaseCallback, log_interval: int | None) -> None:
        """The training loop: all environments advance one primitive action per iteration."""
        assert self.env is not None and self._last_obs is not None and isinstance(self._last_obs, dict)
        n_envs = self.env.num_envs
        state_dim = int(self._last_obs["observation"].shape[-1])
        n_goals = int(self._last_obs["reached"].shape[-1])
        collection = _Collection(
            rows=self.actuator.new_rows(n_envs, state_dim, n_goals),
            option_obs=[{} for _ in range(n_envs)],
            attempts=np.zeros(n_envs, dtype=np.int64),
            hits=np.zeros(n_envs, dtype=np.int64),
        )
        while self.num_timesteps < total_timesteps:
            finished, keep_training = self._collect_step(collection, callback)
            self._steps_since_phase += n_envs
            # one training phase per finished episode; a collection cut short counts as one
            for _ in range(max(finished, int(not keep_training))):
                self._episode_num += 1
                self._after_collection(log_interval)
            if not keep_training:
                break

    def _collect_step(self, collection: _Collection, callback: BaseCallback) -> tuple[int, bool]:
        """Advance every environment by one primitive action; return the finished episodes and whether to go on."""
        assert isinstance(self._last_obs, dict)
        obs = self._last_obs
        rows = collection.rows
        for row in rows.idle_rows() if collection.pursuits_ended else ():
            row_obs = {key: np.array(value[row]) for key, value in obs.items()}
            goal_index = self._choose_end_goal(row_obs, deterministic=False)
            collection.option_obs[row] = row_obs
            self.actuator.begin(rows, int(row), row_obs["desired_goals"][goal_index].copy(), goal_index)
        actions = self.actuator.actions(rows, obs["observation"], self._rng)
        step = self._vec_step(actions, callback)
        stop_on_new_goal = self._stop_on_new_goal
        ends = self.actuator.observe(
            rows,
            step.next_states,
            step.newly_reached,
            step.dones,
            step.keep_training,
            obs["desired_goals"],
            stop_on_new_goal=stop_on_new_goal,
            relabel_on_new_goal=stop_on_new_goal,
            failed=step.failed,
        )
        collection.pursuits_ended = bool(ends)
        for end in ends:
            collection.attempts[end.row] += end.child_attempts[0]
            collection.hits[end.row] += end.child_hits[0]
            final_obs = step.final_obs(end.row)
            self._on_option_end(collection.option_obs[end.row], final_obs, end, bool(step.terminated[end.row]))
        # episode statistics of the rows whose episode ended (or all, when the collection is cut)
        finished = step.finished
        for row in np.flatnonzero(step.dones | (not step.keep_training)) if finished or not step.keep_training else ():
            if collection.attempts[row]:
                self._recent_subgoal_hits.append(collection.hits[row] / collection.attempts[row])
            collection.attempts[row] = collection.hits[row] = 0
        self._last_obs = step.obs
        return finished, step.keep_training

    def _on_option_end(
        self, option_obs: dict[str, np.ndarray], final_obs: dict[str, np.ndarray], end: PursuitEnd, terminated: bool
    ) -> None:
        """Hook of the training loop: a pursuit (option) ended on row ``end.row``.

        :param option_obs: the observation it began from.
        :param final_obs: the observation it ended on (the terminal one at an episode end).
        :param end: what the pursuit did.
        :param terminated: the episode terminated on its last step.
        """

    def _vec_step(self, actions: np.ndarray, callback: BaseCallback) -> VecStep:
        """Step every environment with ``actions`` ``(n_envs, ...)``, with SB3's auto-reset and callbacks.

        A ``DummyVecEnv``'s environments are stepped directly, with its auto-reset and the
        ``Monitor``'s episode statistics alike (its per-step deep copy of the infos would cost more
        than the point's physics); other VecEnvs (``SubprocVecEnv``) through ``step``.
        """
        assert self.env is not None
        n_envs = self.env.num_envs
        if isinstance(self.env, DummyVecEnv) and n_envs == 1:
            # the common case without the per-key lists below: a view of each entry with a batch axis
            obs, reward, done, info = self._step_one(self.env.envs[0], actions[0])
            new_obs = {key: value[None] for key, value in obs.items()}
            rewards = np.array([reward], dtype=np.float32)
            dones = np.array([done])
            infos = [info]
            newly_reached = np.asarray(info["newly_reached"], dtype=bool)[None]
        elif isinstance(self.env, DummyVecEnv):
            results = [self._step_one(env, action) for env, action in zip(self.env.envs, actions, strict=True)]
            new_obs = {key: _stack([result[0][key] for result in results]) for key in results[0][0]}
            rewards = np.array([result[1] for result in results], dtype=np.float32)
            dones = np.array([result[2] for result in results], dtype=bool)
            infos = [result[3] for result in results]
            newly_reached = np.stack([info["newly_reached"] for info in infos]).astype(bool)
        else:
            vec_return: VecEnvStepReturn = self.env.step(actions)
            new_obs, rewards, dones, infos = vec_return  # type: ignore[assignment]
            dones = np.asarray(dones, dtype=bool)
            newly_reached = np.stack([info["newly_reached"] for info in infos]).astype(bool)
        assert isinstance(new_obs, dict)
        self.num_timesteps += n_envs
        next_states = new_obs["observation"]
        terminated = dones
        terminal_obs: dict[int, dict[str, np.ndarray]] = {}
        finished = int(np.count_nonzero(dones))
        failed = np.zeros(n_envs, dtype=bool)
        if finished:
            terminal_obs = {int(row): infos[row]["terminal_observation"] for row in np.flatnonzero(dones)}
            next_states = next_states.copy()
            for row, row_obs in terminal_obs.items():
                next_states[row] = row_obs["observation"]
            terminated = dones & ~np.array([bool(info.get("TimeLimit.truncated", False)) for info in infos])
            failed = terminated & ~np.array([bool(info.get("is_success", True)) for info in infos])
            record_finished_episodes(self, infos, dones, self._recent_goals_reached)
        # SB3's off-policy loop's names (new_obs, rewards, dones, infos) are locals already; the
        # first environment's `done` and `info` too, for callbacks written for one environment
        done, info = bool(dones[0]), infos[0]
        callback.update_locals(locals())
        keep_training = callback.on_step() and self.num_timesteps < self._total_timesteps
        return VecStep(
            new_obs, next_states, newly_reached, dones, finished, terminated, terminal_obs, keep_training, failed
        )

    @staticmethod
    def _step_one(env: gym.Env, action: Any) -> tuple[dict[str, np.ndarray], float, bool, dict[str, Any]]:
        """One environment's step with a VecEnv's auto-reset: ``(obs, reward, done, info)``."""
        obs, reward, terminated, truncated, info = env.step(action)
        done = bool(terminated or truncated)
        if done:
            info["terminal_observation"] = obs
            info["TimeLimit.truncated"] = bool(truncated and not terminated)
            obs, _ = env.reset()
        return obs, float(reward), done, info

    def _dump_logs(self) -> None:
        def record_extra() -> None:
            if self._recent_subgoal_hits:
                self.logger.record("rollout/subgoal_hit_rate", safe_mean(list(self._recent_subgoal_hits)))
            self._record_logs()

        dump_episode_logs(self, self._recent_goals_reached, record_extra)

    # -------------------------------------------------------- prediction
    def initial_state(self, n_envs: int) -> np.ndarray:
        """A fresh hierarchy state for ``n_envs`` environments (no goal chosen yet)."""
        return self.actuator.initial_state(n_envs, int(self.observation_space["reached"].n))  # type: ignore[index]

    def predict(  # type: ignore[override]
        self,
        observation: dict[str, np.ndarray],
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Act with the whole hierarchy, carrying its state between calls.

        The rules are training's, on the same step-wise path: the attempts the last action ended
        end (:meth:`GoalHierarchy.end_attempts`), rows without a pursuit get an end goal, the
        levels without a goal get a subgoal, the bottom level acts (:meth:`GoalHierarchy.actions`);
        nothing is stored, no subgoal is tested, and every level explores unless ``deterministic``.
        The state is SB3's: one row per environment (:meth:`GoalHierarchy.pack_state`: the end
        goal, each level's actions taken and subgoal, the goals reached), passed back with
        ``episode_start`` (as ``evaluate_policy`` does), which starts a row afresh.

        :return: the primitive actions ``(n_envs, ...)`` (unbatched for an unbatched observation)
            and the next state.
        """
        batched = {key: np.asarray(value) for key, value in observation.items()}
        single = batched["reached"].ndim == 1
        if single:
            batched = {key: value[None] for key, value in batched.items()}
        n_envs, n_goals = batched["reached"].shape
        actuator = self.actuator
        # sized by the observation: a rule-based end goal choice (HAC's) acts on any number of goals
        state = actuator.initial_state(n_envs, n_goals) if state is None else np.array(state, dtype=np.float64)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            state[starts] = actuator.initial_state(int(starts.sum()), n_goals)
        states = batched["observation"]
        rows, newly_reached = actuator.unpack_state(state, batched)
        # the observation is the one the last action reached: the attempts it ended end, as in training
        actuator.end_attempts(rows, states, newly_reached, np.zeros(n_envs, dtype=bool), self._stop_on_new_goal)
        for row in rows.idle_rows():
            row_obs = {key: value[row] for key, value in batched.items()}
            goal_index = self._choose_end_goal(row_obs, deterministic)
            actuator.begin(rows, int(row), row_obs["desired_goals"][goal_index], goal_index)
        rows.testing[:] = deterministic  # no exploration anywhere, or everywhere
        actions = np.asarray(actuator.actions(rows, states, self._rng, training=False), dtype=self.action_space.dtype)
        state = actuator.pack_state(rows, batched["reached"])
        if single:
            return actions[0], state
        return actions, state

    # ------------------------------------------------------- persistence
    def _excluded_save_params(self) -> list[str]:
        learners = [*self._goal_levels(), *self._other_learners()]
        return [*super()._excluded_save_params(), *learners, "actuator", "actuator_settings"]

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
            # the hindsight window is the hierarchy's setting, not the saved buffer's
            buffers[name].future_window = level.buffer.future_window
            level.buffer = buffers[name]
            level.model.replay_buffer = buffers[name]
            if truncate_last_traj:
                level.buffer.end_sequence()
        for name, learner in self._other_learners().items():
            learner.replay_buffer = buffers[name]
        for buffer in buffers.values():
            buffer.device = self.device
