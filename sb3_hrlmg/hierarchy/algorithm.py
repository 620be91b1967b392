"""The machinery the package's goal hierarchies (HRL-MG, HAC) share, as an SB3 ``BaseAlgorithm``.

Training has SB3's off-policy shape: :meth:`HierarchicalAlgorithm.learn` alternates
:meth:`~HierarchicalAlgorithm.collect_rollouts` (every environment advances one primitive action per
step until an episode ends; SB3's callbacks ``on_rollout_start``, ``on_step`` and ``on_rollout_end``
fire) and :meth:`~HierarchicalAlgorithm.train` (``gradient_steps`` updates of every learner, once per
finished episode). Acting lives in the policy (:class:`~sb3_hrlmg.hierarchy.policies.HierarchyPolicy`),
to which :meth:`~HierarchicalAlgorithm.predict` delegates.

A subclass's constructor takes its own arguments and the :class:`ActuatorSettings` fields, builds its
learners in ``_setup_model`` (between :meth:`HierarchicalAlgorithm._prepare_setup` and
:meth:`HierarchicalAlgorithm._build_actuator`: goal levels, a :class:`GoalHierarchy` named
``actuator``, possibly a selector) and provides the hooks ``_goal_levels``, ``_end_goal_chooser`` and
``_actuator_depth`` and, optionally, ``_other_learners``, ``_levels_in_training_order``, ``train``,
``_check_arguments``, ``_record_logs``, ``_stop_on_new_goal`` and ``_on_option_end``. Everything else
lives here once: reading the environment's ``goal_spec`` and resolving the settings against it, the
training loop over a VecEnv, logging, saving and loading (weights, optimisers, counters, replay buffers).
"""

from __future__ import annotations

import math
import time
import warnings
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, RolloutReturn
from stable_baselines3.common.utils import safe_mean
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize, unwrap_vec_wrapper

from sb3_hrlmg.common.compat import legacy_settings
from sb3_hrlmg.common.conventions import env_and_policy
from sb3_hrlmg.common.logger import PrefixedLogger, dump_episode_logs, record_finished_episodes
from sb3_hrlmg.common.persistence import check_env_set
from sb3_hrlmg.common.vec_env import step_vec_env, truncate_episode
from sb3_hrlmg.defaults import GENERIC_DEFAULTS, default_total_timesteps, environment_defaults
from sb3_hrlmg.envs.core import GoalSpec, check_multi_goal_space
from sb3_hrlmg.hierarchy.actuator import GoalHierarchy, HierarchyRows, PursuitEnd
from sb3_hrlmg.hierarchy.asynchronous import SEED_STRIDE, ActorPacket, ActorPool, ingest_packet
from sb3_hrlmg.hierarchy.fast.numpy_mlp import single_thread_blas
from sb3_hrlmg.hierarchy.levels import GoalLevel
from sb3_hrlmg.hierarchy.option_env import episode_step_limit
from sb3_hrlmg.hierarchy.policies import EndGoalChooser, HierarchyPolicy
from sb3_hrlmg.hierarchy.saving import SavedHierarchy
from sb3_hrlmg.hierarchy.settings import SETTING_NAMES, ActuatorSettings, check_seed, is_integer
from sb3_hrlmg.hierarchy.training_threads import TrainingPhase, available_cores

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


@dataclass
class RolloutState:
    """The state :meth:`HierarchicalAlgorithm.collect_rollouts` carries between its calls in one ``learn``.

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
    """Whether two environments declare the same goal and subgoal spaces, projections, tests, subgoal cells
    and subgoal free space (a hierarchy keeps the free space it was built with)."""
    cells_a, cells_b = a.subgoal_cells, b.subgoal_cells
    same_cells = (
        cells_a is None and cells_b is None
        if cells_a is None or cells_b is None
        else bool(np.array_equal(cells_a, cells_b))
    )
    return (
        a.goal_space == b.goal_space
        and a.subgoal_space == b.subgoal_space
        and a.goal_test == b.goal_test
        and a.subgoal_test == b.subgoal_test
        and a.goal_projection == b.goal_projection
        and a.subgoal_projection == b.subgoal_projection
        and same_cells
        and a.subgoal_free_space == b.subgoal_free_space
    )


def checked_run_arguments(
    owner: str,
    seed: Any = None,
    n_actors: Any = 0,
    max_actor_lag: Any = 1,
    stats_window_size: Any = 100,
    training_threads: Any = None,
) -> int | None:
    """Check the arguments of a hierarchy's run that are not settings (the constructor's, and ``load``'s
    overrides of them), each named with its accepted values in a ValueError; return the seed as an int."""
    if not is_integer(stats_window_size) or stats_window_size < 1:
        raise ValueError(
            f"stats_window_size (episodes averaged in the logs) must be an integer >= 1, got {stats_window_size!r}"
        )
    for argument, value, low in (("n_actors", n_actors, 0), ("max_actor_lag", max_actor_lag, 1)):
        if not is_integer(value) or value < low:
            raise ValueError(f"{argument} must be an integer >= {low}, got {value!r}")
    if training_threads is not None and (not is_integer(training_threads) or training_threads < 1):
        raise ValueError(
            "training_threads (threads updating a training phase's learners side by side) must be an integer "
            f">= 1, or None for one per learner up to the free cores; got {training_threads!r}"
        )
    # the learners are seeded up to seed + 4, actor k at seed + SEED_STRIDE * k
    return check_seed(seed, owner, headroom=4 + SEED_STRIDE * max(int(n_actors) - 1, 0))


class HierarchicalAlgorithm(SavedHierarchy):
    """Base class of the package's goal hierarchies, and their shared constructor; see the module
    docstring for the hooks.

    A subclass's constructor takes its own arguments and the :class:`ActuatorSettings` fields (each by
    name, as the settings document them), sets its own as attributes (what ``_actuator_depth`` and its
    ``_setup_model`` read) and passes the settings and SB3's arguments on to this one, which reads the
    environment, resolves the settings and builds the model. Each settings field reads as a
    read-only attribute: ``model.horizon`` is ``model.actuator_settings.horizon`` (the resolved value).

    :param env: the multi-goal environment (an id or an instance with the package's observation
        layout and a ``goal_spec``). ``None`` only when loading.
    :param policy: "MultiInputPolicy" (the hierarchy's policy; kept for SB3/RL Zoo construction). SB3's
        positional order ``HRLMG("MultiInputPolicy", env)`` works as well as ``HRLMG(env)``.
    :param actuator_settings: the goal levels' settings (``None``: the defaults of :class:`ActuatorSettings`).
    :param n_actors: actor processes that collect experience while this process trains (0: collect
        and train in turn, bit-exact reproducible; see :mod:`sb3_hrlmg.hierarchy.asynchronous`).
    :param max_actor_lag: collections (episodes, on one environment) each actor may have sent that the learner
        has not yet trained on (with ``n_actors``); 1: each episode is collected with the weights of every
        training phase but the previous episode's.
    :param training_threads: threads that update a training phase's learners (the goal levels, a
        selector) side by side, with the same numbers as one after another
        (:mod:`sb3_hrlmg.hierarchy.training_threads`); ``None``: one per learner, up to the cores the
        actor processes leave; 1: one after another in this thread.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log folder (None: no TensorBoard).
    :param policy_kwargs: SB3's ``dict(net_arch=[...])``: every goal level's ``net_arch`` (no other key).
    :param action_noise: SB3's exploration noise object: refused, naming the settings that explore here.
    :param verbose: 0 silent, 1 training logs, 2 debug.
    :param seed: seed of everything (networks, exploration, environment).
    :param device: torch device ("auto" picks CUDA when present; the networks are small, CPU is fine).
    :param _init_setup_model: build the networks at construction (False only for loading).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": HierarchyPolicy}  # type: ignore[dict-item]
    policy: HierarchyPolicy  # type: ignore[assignment]
    actuator: GoalHierarchy
    actuator_settings: ActuatorSettings
    goal_spec: GoalSpec | None
    _rng: np.random.Generator
    #: a model saved before the setting existed loads with its default
    training_threads: int | None = None

    def __init__(
        self,
        env: GymEnv | str | None,
        policy: str | type,
        actuator_settings: ActuatorSettings | None = None,
        n_actors: int = 0,
        max_actor_lag: int = 1,
        training_threads: int | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        action_noise: ActionNoise | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        name = type(self).__name__
        if action_noise is not None:
            raise ValueError(
                f"{name} takes no action_noise: every goal level explores with Gaussian noise of action_noise_std "
                "times its action half-range and with random_action_prob uniform actions; pass action_noise_std=... "
                "(and random_action_prob=0.0 for noise alone)"
            )
        seed = checked_run_arguments(name, seed, n_actors, max_actor_lag, stats_window_size, training_threads)
        self.n_actors = int(n_actors)
        self.max_actor_lag = int(max_actor_lag)
        self.training_threads = None if training_threads is None else int(training_threads)
        self._actor_pool: ActorPool | None = None
        settings = actuator_settings if actuator_settings is not None else ActuatorSettings()
        # set before SB3's constructor, which stores the learning rate it is passed (the settings' own)
        self.actuator_settings = settings.with_policy_kwargs(policy_kwargs, name)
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
        self._rollout: RolloutState | None = None
        self._warned_before_learning_starts = False
        self._init_statistics(stats_window_size)
        if self.env is not None:
            self._read_environment()
        if _init_setup_model:
            self._setup_model()

    def __getattr__(self, name: str) -> Any:
        # reached only when the usual lookup fails: ``model.horizon`` reads the resolved setting
        settings = self.__dict__.get("actuator_settings")
        if settings is not None and name in SETTING_NAMES:
            return getattr(settings, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __setattr__(self, name: str, value: Any) -> None:
        settings = self.__dict__.get("actuator_settings")
        if settings is not None and name in SETTING_NAMES:
            if value is getattr(settings, name):
                return  # SB3's BaseAlgorithm.__init__ stores the learning rate it is passed: the settings' own
            raise AttributeError(
                f"{name} is one of the model's frozen actuator settings: pass {name}=... to the constructor "
                f"or to load(), or build a model with actuator_settings=dataclasses.replace(model.actuator_settings, "
                f"{name}=...)"
            )
        super().__setattr__(name, value)

    @classmethod
    def _check_run_keywords(cls, kwargs: dict[str, Any]) -> None:
        names = ("seed", "n_actors", "max_actor_lag", "stats_window_size", "training_threads")
        given = {name: kwargs[name] for name in names if name in kwargs}
        if given:
            seed = checked_run_arguments(cls.__name__, **given)
            if "seed" in kwargs:
                kwargs["seed"] = seed

    # ------------------------------------------------------------ hooks
    def _levels_in_training_order(self) -> Iterable[GoalLevel]:
        """The goal levels in the order :meth:`train` updates them (bottom first)."""
        return self._goal_levels().values()

    def _end_goal_chooser(self) -> EndGoalChooser:
        """How the policy chooses the end goal to pursue next (built once the learners exist)."""
        raise NotImplementedError

    def _end_goal_count(self) -> int | None:
        """The number of goals the end goal choice needs (``None``: any, a rule's)."""
        return None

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
        # max_updates_per_step's bookkeeping: each environment's primitive steps since its last training
        # phase (n_envs,), those of the phases the last collection ends with, the fraction of an update
        # carried over, and the last phase's share of gradient_steps
        self._env_steps_since_phase = np.zeros(0, dtype=np.int64)
        self._phase_steps: list[int] = []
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
        goal_spec = self._checked_goal_spec()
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

    def _checked_goal_spec(self) -> GoalSpec:
        """The environment's ``goal_spec``, checked against its spaces; a ValueError naming the missing
        or mismatched piece of the contract (docs/extending.md) otherwise."""
        assert self.env is not None
        name, contract = type(self).__name__, "see docs/extending.md, 'your own environment'"
        for attribute, what in (
            ("goal_spec", "a sb3_hrlmg.envs.GoalSpec: the goal and subgoal spaces, projections and tests"),
            ("max_episode_steps", "the episode's step limit, an int"),
        ):
            if not self.env.has_attr(attribute):
                raise ValueError(
                    f"{name} needs env.unwrapped.{attribute} ({what}); this environment has none: {contract}"
                )
        goal_spec = self.env.get_attr("goal_spec")[0]
        if not isinstance(goal_spec, GoalSpec):
            raise ValueError(f"{name}: env.unwrapped.goal_spec must be a sb3_hrlmg.envs.GoalSpec, got {goal_spec!r}")
        space = self.observation_space
        assert isinstance(space, spaces.Dict)
        state_dim = int(space["observation"].shape[-1])  # type: ignore[index]
        n_goals = int(space["reached"].n)  # type: ignore[index,attr-defined]
        expected = {
            "achieved_goal": (goal_spec.goal_dim,),
            "desired_goals": (n_goals, goal_spec.goal_dim),
        }
        for key, shape in expected.items():
            found = space[key].shape
            if found != shape:
                raise ValueError(
                    f"{name}: the observation's {key!r} has shape {found}, but goal_spec's goal space "
                    f"makes it {shape} (n_goals = {n_goals}, goal_dim = {goal_spec.goal_dim}): {contract}"
                )
        for label, projection, dim in (
            ("goal_projection", goal_spec.goal_projection, goal_spec.goal_dim),
            ("subgoal_projection", goal_spec.subgoal_projection, goal_spec.subgoal_dim),
        ):
            if len(projection.indices) != dim or any(not 0 <= i < state_dim for i in projection.indices):
                raise ValueError(
                    f"{name}: goal_spec.{label} must select {dim} entries of the {state_dim}-entry state "
                    f"(indices in [0, {state_dim})), got indices {projection.indices}: {contract}"
                )
        return goal_spec

    def _resolve_settings(self) -> None:
        """Resolve the settings against the goal spec and, where there is one, the environment.

        Once resolved, a value stays (a saved model keeps its horizon on another environment or
        none); a ``None`` put back by a load override is resolved again.
        """
        assert self.goal_spec is not None
        steps_per_goal, env_id, n_goals = None, None, 1
        if self.env is not None:
            steps_per_goal = self._steps_per_goal()
            env_id = getattr(self.env.get_attr("spec")[0], "id", None)
            n_goals = int(self.observation_space["reached"].n)  # type: ignore[index]
        algorithm = next((cls.__name__ for cls in type(self).__mro__ if cls.__name__ in GENERIC_DEFAULTS), "")
        self.actuator_settings = self.actuator_settings.resolve(
            self.goal_spec, steps_per_goal, self._actuator_depth, environment_defaults(algorithm, env_id, n_goals)
        )

    def _absorb_saved_settings(self) -> None:
        """Move entries named after settings fields from the instance ``__dict__`` into the settings.

        SB3's ``load`` writes the saved fields there (``save`` stores them one by one, as models saved
        before :class:`ActuatorSettings` existed did), then its keyword overrides, which so win.
        """
        names = [item.name for item in fields(ActuatorSettings) if item.name in self.__dict__]
        if names:
            # a zip saved before a setting existed behaves as it was trained
            saved = legacy_settings({name: self.__dict__.pop(name) for name in names})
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
            settings.level_config(algorithm, top=top, bottom=index == 0),
            device=self.device,
            seed=None if self.seed is None else self.seed + seed_offset,
            subgoal_cells=subgoal_cells,
            cell_coordinates=self._cell_coordinates(),
            child_goal_test=None if index == 0 else goal_spec.subgoal_test,
        )

    def _primitive_action_space(self) -> spaces.Space:
        """The bottom level's action space: the environment's, a ``Box`` shrunk about its centre by
        ``primitive_action_scale``."""
        assert self.actuator_settings.primitive_action_scale is not None, "resolve() gives it a value"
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
        top_horizon_in_training: bool = False,
    ) -> None:
        """The end of every ``_setup_model``: the goal levels (attributes ``names``, bottom first), the
        hierarchy ``actuator`` over them, the policy container and the restored counters.

        :param seed_offsets: per level, its seed's offset from the model's.
        :param top_limit: actions per goal of the top level (``None``: until the end goal is reached).
        :param top_horizon_in_training: in training the top level has ``horizon`` actions per goal, and a
            training episode ends when they run out (:meth:`_end_episodes_early`).
        :param other_policies: the policies of the learners that are not goal levels, first in the container.
        """
        assert self.goal_spec is not None
        levels = []
        for index, (name, offset) in enumerate(zip(names, seed_offsets, strict=True)):
            level = self._goal_level(name, index, len(names), offset)
            setattr(self, name, level)
            levels.append(level)
        self.actuator = self.actuator_settings.hierarchy(levels, self.goal_spec, top_limit, top_horizon_in_training)
        level_policies = {name: level.model.policy for name, level in zip(names, levels, strict=True)}
        self.policy = HierarchyPolicy(
            {**(other_policies or {}), **level_policies},
            self.actuator,
            self._end_goal_chooser(),
            self._stop_on_new_goal,
            self.action_space,
            self._rng,
            observation_space=self.observation_space,  # type: ignore[arg-type]
            goal_count=self._end_goal_count(),
        )
        if self._level_counters:
            self._restore_level_counters()

    def _phases_gradient_steps(self, phase_steps: Sequence[int]) -> list[int]:
        """The updates per goal level of the training phases of one collection, one per entry of
        ``phase_steps``: the primitive steps its environment made since that environment's last phase.

        A phase runs ``gradient_steps`` updates, or fewer where ``max_updates_per_step`` times its steps
        allows fewer, the fraction of an update carried to the next phase; a phase that gets
        ``gradient_steps`` drops its surplus (long episodes must not bank updates for short ones). Each
        episode so gets what it would on one environment, also when episodes of ``n`` environments end
        on the same step (all of them do while every episode runs to its step limit)."""
        settings = self.actuator_settings
        assert settings.gradient_steps is not None and settings.max_updates_per_step is not None
        full = settings.gradient_steps
        if math.isinf(settings.max_updates_per_step):
            return [full] * len(phase_steps)
        phases = []
        for steps in phase_steps:
            credit = self._update_credit + settings.max_updates_per_step * steps
            updates = min(full, int(credit))
            self._update_credit = credit - updates if updates < full else 0.0
            phases.append(updates)
        return phases

    def _count_collection_step(self, dones: np.ndarray, cut: bool) -> None:
        """Count one vector step of every environment. The episodes that ended on it (``dones``
        ``(n_envs,)``) get a training phase each, for their environment's steps since its last phase
        (:attr:`_phase_steps`); a collection ``cut`` with none ended gets one, for its longest
        unfinished episode's steps (every count restarts)."""
        n_envs = dones.shape[0]
        if self._env_steps_since_phase.shape != (n_envs,):  # a new environment count (set_env)
            self._env_steps_since_phase = np.zeros(n_envs, dtype=np.int64)
        counts = self._env_steps_since_phase
        counts += 1
        ended = np.flatnonzero(dones)
        if ended.size:
            self._phase_steps = [int(count) for count in counts[ended]]
            counts[ended] = 0
        elif cut:
            self._phase_steps = [int(counts.max())]
            counts[:] = 0
        else:
            self._phase_steps = []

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
        self._check_episode_ends_early()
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

        SB3's off-policy loop with a training frequency of one episode: :meth:`collect_rollouts`
        advances all environments of the VecEnv together, one primitive action per step, until an
        episode ends; then each finished episode (of any environment) gets one :meth:`train` phase of
        ``gradient_steps`` updates per learner, so ``n`` episodes finishing on one step give ``n``
        phases, as ``n`` episodes of one environment would. When the budget or a callback stops
        training, every environment's pursuit ends there (its transitions stored) and the learners
        train once more (counted as an episode, as for one environment); the episodes go on at the
        next ``learn(..., reset_num_timesteps=False)``.

        :param total_timesteps: primitive steps to train for; ``None``: the paper's protocol of 2,000
            training episodes counted at the episode step limit
            (``sb3_hrlmg.defaults.default_total_timesteps``: 2M steps on ``AntMultiGoal-v0`` with 2 goals).
        :param callback: SB3 callback(s): ``on_step`` after every primitive step, ``on_rollout_start`` /
            ``on_rollout_end`` around every collection.
        :param log_interval: episodes between log dumps (None or 0: never).
        :param tb_log_name: TensorBoard run name (default: the algorithm's class name).
        :param reset_num_timesteps: restart the step counter (False: continue a loaded run).
        :param progress_bar: show a tqdm/rich progress bar.
        """
        if total_timesteps is None:
            if self.env is None:
                raise ValueError("learn() without total_timesteps needs an environment to read its step limit from")
            total_timesteps = default_total_timesteps(self._episode_step_limit())
        if not is_integer(total_timesteps) or total_timesteps < 0:
            # 0 trains nothing, as in SB3
            raise ValueError(
                f"total_timesteps (primitive steps to train for) must be an integer >= 0 or None (the paper's "
                f"2,000 episodes), got {total_timesteps!r}"
            )
        if log_interval is not None and (not is_integer(log_interval) or log_interval < 0):
            raise ValueError(
                f"log_interval (episodes between log dumps) must be an integer >= 0 or None, got {log_interval!r}"
            )
        # named for the callbacks too: SB3's read it from learn's locals (StopTrainingOnMaxEpisodes' message)
        tb_log_name = tb_log_name or type(self).__name__
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        assert self.env is not None
        settings = self.actuator_settings
        # resolved against the environment (ActuatorSettings.resolve)
        assert settings.learning_starts is not None and settings.batch_size is not None
        if total_timesteps <= settings.learning_starts and not self._warned_before_learning_starts:
            self._warned_before_learning_starts = True
            warnings.warn(
                f"{type(self).__name__}.learn() stops at {total_timesteps} steps, before learning_starts="
                f"{settings.learning_starts}: no learner trains in this call. Train for more steps, or pass "
                "a smaller learning_starts to the constructor",
                stacklevel=2,
            )
        previous_threads = th.get_num_threads()
        if settings.torch_num_threads is not None:
            th.set_num_threads(settings.torch_num_threads)
        try:
            callback.on_training_start(locals(), globals())
            # numpy's BLAS on one thread for the whole call: every product of learn's is small (acting, the
            # goal values, the updates) and held so anyway; set once here, the many nested holds cost nothing
            with single_thread_blas():
                try:
                    if self.n_actors:
                        self._learn_with_actors(callback, log_interval, reset_num_timesteps)
                    else:
                        self._rollout = self._new_rollout_state()
                        while self.num_timesteps < total_timesteps:
                            rollout = self.collect_rollouts(self.env, callback)
                            # one training phase per finished episode; a collection cut short counts as one
                            self._training_phases(self._phase_steps, log_interval)
                            if not rollout.continue_training:
                                break
                finally:
                    self._rollout = None
        finally:
            # after the BLAS hold ends: numpy's OpenBLAS shares torch's OpenMP pool, and its restore sets
            # the thread count it found on entry (torch_num_threads), over a restore made inside
            th.set_num_threads(previous_threads)
        callback.on_training_end()
        return self

    def _training_phases(self, phase_steps: Sequence[int], log_interval: int | None) -> None:
        """Run a training phase per entry of ``phase_steps`` (one per finished episode, or one for a cut
        collection: :meth:`_count_collection_step`), dumping logs every ``log_interval`` episodes."""
        settings = self.actuator_settings
        assert settings.learning_starts is not None and settings.batch_size is not None
        for gradient_steps in self._phases_gradient_steps(phase_steps):
            self._episode_num += 1
            self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
            if self.num_timesteps >= settings.learning_starts:
                self.train(gradient_steps, settings.batch_size)
            if log_interval and self._episode_num % log_interval == 0:
                self._dump_logs()

    # ------------------------------------------------------ asynchronous
    def _learn_with_actors(self, callback: BaseCallback, log_interval: int | None, reset_num_timesteps: bool) -> None:
        """``learn`` with ``n_actors`` actor processes collecting (:mod:`sb3_hrlmg.hierarchy.asynchronous`):
        store each episode's packet, replay its steps to the callback, run the training phases the
        synchronous loop would, and share the new weights."""
        if self.num_timesteps >= self._total_timesteps:
            return  # nothing to collect (learn(0)), as in the synchronous loop
        pool = self._actor_pool
        if pool is None or not pool.alive():
            if pool is not None:
                pool.close()
            self._actor_pool = pool = ActorPool(self, self.n_actors, self.max_actor_lag)
        pool.begin(self.num_timesteps, self._total_timesteps, reset_num_timesteps)
        stopped, finished = False, False
        try:
            for packet in pool.packets_until_done():
                ingest_packet(self, packet)
                if stopped:
                    self.num_timesteps += packet.steps  # collected before the actors saw the stop
                elif not self._replay_steps(packet, callback):
                    stopped = True
                    pool.stop()
                # publications since the weights the packet was collected with: one per training phase
                self.logger.record_mean("async/weight_lag", (pool.weights.version - packet.weights_version) // 2)
                self.logger.record_mean("async/data_age_s", time.time() - (packet.started + packet.ended) / 2)
                self._training_phases(packet.phase_steps, log_interval)
                pool.publish(trained_actor=packet.actor)
            finished = True
        finally:
            if not finished:  # an error or Ctrl-C: the actors may be mid-episode
                pool.close()
                self._actor_pool = None

    def _replay_steps(self, packet: ActorPacket, callback: BaseCallback) -> bool:
        """Count a packet's steps and call the callback's hooks for them as the synchronous loop does
        (``on_step`` once per vector step, with ``dones`` and ``infos`` where episodes ended); return
        False when the callback stops training (the packet's remaining steps are counted all the same)."""
        callback.on_rollout_start()
        no_dones = np.zeros(packet.n_envs, dtype=bool)
        no_infos: list[dict[str, Any]] = [{} for _ in range(packet.n_envs)]
        ends = {index: (dones, infos) for index, dones, infos in packet.episode_ends}
        shown: np.ndarray | None = None
        for index in range(packet.vec_steps):
            self.num_timesteps += packet.n_envs
            dones, infos = ends.get(index, (no_dones, no_infos))
            if dones is not shown:
                callback.update_locals({"dones": dones, "infos": infos, "done": bool(dones[0]), "info": infos[0]})
                shown = dones
            if not callback.on_step():
                self.num_timesteps += (packet.vec_steps - index - 1) * packet.n_envs
                return False
        callback.on_rollout_end()
        return True

    def close_actors(self) -> None:
        """End the actor processes of asynchronous training (they end with the model or the process
        otherwise; the next ``learn`` starts new ones)."""
        if self._actor_pool is not None:
            self._actor_pool.close()
            self._actor_pool = None

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        # actors step copies of the old environments
        self.close_actors()
        super().set_env(env, force_reset=force_reset)

    def _collection_counter_values(self) -> dict[str, int]:
        """Hook: the integer attributes that collecting increments (an actor sends their increments
        with each packet, the learner adds them)."""
        return {}

    def _on_option_ingested(self, learner: str) -> None:
        """Hook: an actor's option transition was written into ``learner``'s buffer (its schedules step)."""

    def train(self, gradient_steps: int, batch_size: int) -> None:
        """One training phase: ``gradient_steps`` updates of ``batch_size`` for every goal level
        (:meth:`_levels_in_training_order`); a subclass trains its other learners after them.

        :param gradient_steps: updates per goal level (``learn`` passes ``gradient_steps``, or fewer
            where ``max_updates_per_step`` allows fewer).
        :param batch_size: minibatch size of every update.
        """
        full = self.actuator_settings.gradient_steps
        # the share of a full phase, which learners with their own gradient_steps (a selector) follow
        self._phase_update_share = gradient_steps / full if full else 0.0
        with TrainingPhase(self._training_thread_count()) as phase:
            self._add_training_jobs(phase, gradient_steps, batch_size)

    def _add_training_jobs(self, phase: TrainingPhase, gradient_steps: int, batch_size: int) -> None:
        """Hook: add every learner's job of this training phase to ``phase``, in the learners' order
        (their minibatches are drawn as they are added): here the goal levels'
        (:meth:`_levels_in_training_order`)."""
        for level in self._levels_in_training_order():
            phase.add(level.training_job(gradient_steps, batch_size, self._current_progress_remaining))

    def _training_thread_count(self) -> int:
        """Threads for a training phase's learners: ``training_threads``, or where it is ``None`` one per
        learner up to the cores this process may use that the actor processes leave (at least 1)."""
        if self.training_threads is not None:
            return self.training_threads
        learners = len(self._goal_levels()) + len(self._other_learners())
        return max(1, min(learners, available_cores() - self.n_actors))

    def _new_rollout_state(self) -> RolloutState:
        """A fresh rollout state for the current environments (every row without a pursuit)."""
        assert self.env is not None and isinstance(self._last_obs, dict)
        n_envs = self.env.num_envs
        state_dim = int(self._last_obs["observation"].shape[-1])
        n_goals = int(self._last_obs["reached"].shape[-1])
        return RolloutState(
            rows=self.actuator.new_rows(n_envs, state_dim, n_goals),
            option_obs=[{} for _ in range(n_envs)],
            attempts=np.zeros(n_envs, dtype=np.int64),
            hits=np.zeros(n_envs, dtype=np.int64),
        )

    def collect_rollouts(self, env: VecEnv, callback: BaseCallback) -> RolloutReturn:  # type: ignore[override]
        """Collect experience until an episode ends (of any environment), or the budget or a callback
        stops training, storing every level's transitions and every finished option as they come.

        SB3's ``OffPolicyAlgorithm.collect_rollouts`` with ``train_freq=(1, "episode")``: the callback's
        ``on_rollout_start``, then ``on_step`` after each step, then ``on_rollout_end`` (not when a
        callback stopped training, as in SB3). The rows' pursuits carry over to the next call within
        one ``learn``.

        :param env: the training environments (``self.env``).
        :param callback: the callback of ``learn``.
        :return: the primitive steps taken (over all environments), the episodes finished on the
            last step, and whether training goes on.
        """
        assert env is self.env, "collect_rollouts steps the model's own environments"
        if self._rollout is None:
            self._rollout = self._new_rollout_state()
        callback.on_rollout_start()
        steps, finished, keep_training = 0, 0, True
        while not finished and keep_training:
            finished, keep_training = self._collect_step(self._rollout, callback)
            steps += env.num_envs
        if keep_training or self.num_timesteps >= self._total_timesteps:  # not when a callback stopped training
            callback.on_rollout_end()
        return RolloutReturn(steps, finished, keep_training)

    def _collect_step(self, rollout: RolloutState, callback: BaseCallback) -> tuple[int, bool]:
        """Advance every environment by one primitive action; return the finished episodes and whether to go on."""
        assert isinstance(self._last_obs, dict)
        obs = self._last_obs
        rows = rollout.rows
        for row in rows.idle_rows() if rollout.pursuits_ended else ():
            row_obs = {key: np.array(value[row]) for key, value in obs.items()}
            goal_index = self.policy.choose_end_goal(row_obs, False)
            rollout.option_obs[row] = row_obs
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
        rollout.pursuits_ended = bool(ends)
        for end in ends:
            rollout.attempts[end.row] += end.child_attempts[0]
            rollout.hits[end.row] += end.child_hits[0]
            final_obs = step.final_obs(end.row)
            self._on_option_end(rollout.option_obs[end.row], final_obs, end, bool(step.terminated[end.row]))
        # episode statistics of the rows whose episode ended (or all, when the collection is cut)
        finished = step.finished
        self._count_collection_step(step.dones, cut=not step.keep_training)
        for row in np.flatnonzero(step.dones | (not step.keep_training)) if finished or not step.keep_training else ():
            if rollout.attempts[row]:
                self._recent_subgoal_hits.append(rollout.hits[row] / rollout.attempts[row])
            rollout.attempts[row] = rollout.hits[row] = 0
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
        """Step every environment with ``actions`` ``(n_envs, ...)`` (:func:`step_vec_env`: SB3's
        auto-reset), count the steps, record finished episodes and call the callback's ``on_step``."""
        assert self.env is not None
        n_envs = self.env.num_envs
        new_obs, rewards, dones, infos = step_vec_env(self.env, actions)
        try:
            newly_reached = np.stack([info["newly_reached"] for info in infos]).astype(bool)  # (n_envs, n_goals)
        except KeyError:
            raise ValueError(
                f"{type(self).__name__} reads info['newly_reached'] (the goals reached on the step, (n_goals,) bool) "
                "after every step, and this environment's info has none (MultiGoalTracker.info gives it): see "
                "docs/extending.md, 'your own environment'"
            ) from None
        self.num_timesteps += n_envs
        if self.actuator.training_top_limit is not None and self._rollout is not None:
            out_of_attempts = self.actuator.top_attempts_run_out(
                self._rollout.rows, new_obs["observation"], newly_reached, dones, self._stop_on_new_goal
            )
            if np.count_nonzero(out_of_attempts):
                new_obs, dones = self._end_episodes_early(np.flatnonzero(out_of_attempts), new_obs, dones, infos)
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

    def _end_episodes_early(
        self, rows: np.ndarray, new_obs: dict[str, np.ndarray], dones: np.ndarray, infos: list[dict[str, Any]]
    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """End the episodes of ``rows`` ``(k,)`` on this step, as truncations (the top level's attempts ran
        out under ``training_top_limit``); return the batched observations with those rows' next episodes'
        first ones, and ``dones`` with them set. ``infos`` get what an episode end gives them
        (:func:`~sb3_hrlmg.common.vec_env.truncate_episode`)."""
        assert isinstance(self.env, DummyVecEnv)  # _check_episode_ends_early at learn's start
        new_obs = {key: np.array(value) for key, value in new_obs.items()}
        dones = dones.copy()
        for row in map(int, rows):
            step_obs = {key: value[row].copy() for key, value in new_obs.items()}
            next_obs = truncate_episode(self.env.envs[row], infos[row], step_obs)
            for key, value in next_obs.items():
                new_obs[key][row] = value
            dones[row] = True
        return new_obs, dones

    def _check_episode_ends_early(self) -> None:
        """With ``training_top_limit``, the training loop ends episodes itself, which it can do on the
        environments it steps one by one (a ``DummyVecEnv``'s) only."""
        if self.actuator.training_top_limit is not None and not isinstance(self.env, DummyVecEnv):
            raise ValueError(
                f"{type(self).__name__} with the top level's horizon in training (limit_top_level_in_training=True) "
                f"ends training episodes when the top level's attempts run out, which needs a DummyVecEnv (the "
                f"package steps its environments one by one); got {type(self.env).__name__}: train on a DummyVecEnv, "
                "or pass limit_top_level_in_training=False"
            )

    def _dump_logs(self) -> None:
        """Record the episode statistics and every learner's scalars, then dump the logger."""

        def record_extra() -> None:
            if self._actor_pool is not None:
                learner_wait, actor_wait = self._actor_pool.take_timers()
                self.logger.record("async/learner_wait", learner_wait)
                self.logger.record("async/actor_wait", actor_wait)
            if self._recent_subgoal_hits:
                self.logger.record("rollout/subgoal_hit_rate", safe_mean(list(self._recent_subgoal_hits)))
            self._record_logs()

        dump_episode_logs(self, self._recent_goals_reached, record_extra)

    # -------------------------------------------------------- prediction
    def initial_state(self, n_envs: int) -> np.ndarray:
        """A fresh hierarchy state for ``n_envs`` environments (no goal chosen yet)."""
        return self.policy.initial_state(n_envs, int(self.observation_space["reached"].n))  # type: ignore[index]

    def predict(  # type: ignore[override]
        self,
        observation: dict[str, np.ndarray],
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Act with the whole hierarchy, carrying its state between calls: the policy's
        :meth:`~sb3_hrlmg.hierarchy.policies.HierarchyPolicy.predict`, as in SB3.

        :return: the primitive actions ``(n_envs, ...)`` (unbatched for an unbatched observation)
            and the next state.
        """
        # the policy explores with the model's generator (saved with the model, and replaceable)
        self.policy.rng = self._rng
        return self.policy.predict(observation, state, episode_start, deterministic)
