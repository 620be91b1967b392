"""Hierarchical Actor-Critic (HAC), the baseline HRL-MG is compared with."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv

from sb3_hrlmg.common.base import HierarchicalAlgorithm
from sb3_hrlmg.common.hierarchy import GoalHierarchy
from sb3_hrlmg.common.levels import GoalLevel
from sb3_hrlmg.common.policies import HierarchyPolicy
from sb3_hrlmg.common.selectors import first_unreached


class HAC(HierarchicalAlgorithm):
    """Hierarchical Actor-Critic (HAC), 2 or 3 levels, on the package's multi-goal tasks.

    Levy, Konidaris, Platt & Saenko, "Learning Multi-Level Hierarchies with Hindsight", ICLR 2019
    (https://arxiv.org/abs/1712.00948). Every level is a goal-conditioned DDPG learner with
    hindsight goal and action transitions and subgoal testing; the top level is conditioned on the
    end goal and runs until it is reached or the episode ends, each level below takes at most
    ``horizon`` actions per goal. It composes the same level components as HRL-MG's actuator
    (:class:`~sb3_hrlmg.common.hierarchy.GoalHierarchy`). On a multi-goal task the end goal is the
    first unreached goal in the environment's listed order; there is no learned goal selection.

    Defaults follow the HAC ant tasks: 3 x 64 networks, Adam 1e-3, gamma 0.98, critics bounded to
    ``[-horizon, 0]``, 30% random actions else 0.2 Gaussian noise, subgoal testing rate 0.3 with
    penalty ``-horizon``, 40 updates of batch 1024 per level after every episode. The reference code
    used HAC's sigmoid-bounded critic and no target networks: ``critic_bound_mode="sigmoid"`` and
    ``tau=1.0`` reproduce that; the defaults here are this package's (target clipping, tau 0.05).

    :param env: the multi-goal environment (an id or an instance); ``None`` only when loading.
    :param policy: "MultiInputPolicy" (the container of the levels' SB3 policies). SB3's positional
        order ``HAC("MultiInputPolicy", env)`` works as well as ``HAC(env)``.
    :param n_levels: 2 or 3.
    :param horizon: H, actions per goal of every level below the top; ``None``: HAC's
        ``ceil(L ** (1 / n_levels))`` with L the step limit per goal (23 for the Ant reacher with 2
        levels, 8 with 3; the reference used 10 for 3 levels).
    :param learning_rate: Adam learning rate of every level.
    :param buffer_size: replay capacity of each level, in transitions.
    :param batch_size: minibatch size of the updates.
    :param gradient_steps: updates per level after every training episode.
    :param learning_starts: primitive steps collected before any learner trains; ``None``: the
        environment's value in ``sb3_hrlmg.defaults`` (25,000 on the Ant reacher, 5,000 where none is listed).
    :param gamma: discount factor.
    :param tau: soft target-update coefficient of continuous levels (1.0: HAC's "no target network");
        a DQN level (the maze) copies its network to its target after every training phase.
    :param level_algorithm: "ddpg" or "td3" (the maze's bottom level is always DQN).
    :param net_arch: hidden layers of every network.
    :param random_action_prob: share of uniformly random actions while exploring.
    :param action_noise_std: Gaussian exploration noise, as a fraction of each action half-range.
    :param subgoal_testing: enable subgoal testing.
    :param subgoal_test_rate: probability that a proposed subgoal is tested.
    :param subgoal_penalty: reward of a missed tested subgoal; ``None``: ``-horizon``.
    :param hindsight_action: store achieved subgoals as actions when the level below missed.
    :param bounded_critic: bound the critics to ``[-critic_bound, 0]``.
    :param critic_bound: the bound; ``None``: ``horizon``.
    :param critic_bound_mode: "target" (clip the target critic) or "sigmoid" (HAC's squashed critic).
    :param discrete_subgoals: levels above the bottom pick subgoals among the environment's
        ``goal_spec.subgoal_cells`` with a DQN (the maze); ``None``: whenever the environment lists them.
    :param one_hot_cells: on a grid world (an environment listing ``goal_spec.subgoal_cells``), feed
        the levels' networks one-hot cell coordinates of the state and goal instead of the raw
        numbers (``sb3_hrlmg.common.encoding``); ``None``: whenever the environment lists such cells.
    :param reachable_subgoals: with ``discrete_subgoals``, a level over subgoal cells proposes
        greedily only cells the level below values as reachable within its H actions (its Q-value at
        least that of a goal reached on the H-th action); exploratory proposals still range over all
        cells. Without it a deterministic hierarchy can wait out the episode: the upper level keeps
        proposing a far cell, the bottom level, with equal Q-values for every action there, keeps
        walking into a wall. ``None``: whenever subgoals are discrete.
    :param her_ratio: share of samples relabelled with hindsight goals.
    :param goal_selection_strategy: "future" or "final".
    :param torch_num_threads: torch threads while learning (``None`` leaves the setting alone).
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log folder.
    :param policy_kwargs: must be empty (set ``net_arch`` and the level arguments instead).
    :param verbose: 0 silent, 1 training logs.
    :param seed: seed of everything.
    :param device: torch device.
    :param _init_setup_model: build the networks at construction (False only for loading).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": HierarchyPolicy}  # type: ignore[dict-item]
    policy: HierarchyPolicy  # type: ignore[assignment]

    def __init__(
        self,
        env: GymEnv | str | None = None,
        policy: str | type = "MultiInputPolicy",
        n_levels: int = 2,
        horizon: int | None = None,
        learning_rate: float = 1e-3,
        buffer_size: int = 500_000,
        batch_size: int = 1024,
        gradient_steps: int = 40,
        learning_starts: int | None = None,
        gamma: float = 0.98,
        tau: float = 0.05,
        level_algorithm: str = "ddpg",
        net_arch: tuple[int, ...] | list[int] = (64, 64, 64),
        random_action_prob: float = 0.3,
        action_noise_std: float = 0.2,
        subgoal_testing: bool = True,
        subgoal_test_rate: float = 0.3,
        subgoal_penalty: float | None = None,
        hindsight_action: bool = True,
        bounded_critic: bool = True,
        critic_bound: float | None = None,
        critic_bound_mode: str = "target",
        discrete_subgoals: bool | None = None,
        one_hot_cells: bool | None = None,
        reachable_subgoals: bool | None = None,
        her_ratio: float = 0.8,
        goal_selection_strategy: str = "future",
        torch_num_threads: int | None = 1,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if policy_kwargs:
            raise ValueError("HAC takes no policy_kwargs: set net_arch and the per-level arguments instead")
        if n_levels not in (2, 3):
            raise ValueError(f"n_levels must be 2 or 3, got {n_levels}")
        env, policy = self._env_and_policy(env, policy)
        super().__init__(
            policy=policy,  # type: ignore[arg-type]
            env=env,
            learning_rate=learning_rate,
            policy_kwargs=None,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Box, spaces.Discrete),
        )
        self.n_levels = n_levels
        self.horizon = horizon
        self.buffer_size = buffer_size
        self.batch_size = batch_size
        self.gradient_steps = gradient_steps
        self.learning_starts = learning_starts
        self.gamma = gamma
        self.tau = tau
        self.level_algorithm = level_algorithm
        self.net_arch = tuple(net_arch)
        self.random_action_prob = random_action_prob
        self.action_noise_std = action_noise_std
        self.subgoal_testing = subgoal_testing
        self.subgoal_test_rate = subgoal_test_rate
        self.subgoal_penalty = subgoal_penalty
        self.hindsight_action = hindsight_action
        self.bounded_critic = bounded_critic
        self.critic_bound = critic_bound
        self.critic_bound_mode = critic_bound_mode
        self.discrete_subgoals = discrete_subgoals
        self.one_hot_cells = one_hot_cells
        self.reachable_subgoals = reachable_subgoals
        self.her_ratio = her_ratio
        self.goal_selection_strategy = goal_selection_strategy
        self.torch_num_threads = torch_num_threads
        self.goal_spec = None
        self._init_statistics(stats_window_size)
        if self.env is not None:
            self._read_environment()
        if _init_setup_model:
            self._setup_model()

    def _read_environment(self) -> None:
        self._check_observation_layout()  # before the horizon below reads the layout
        if self.horizon is None and self.env is not None:
            # HAC's rule: H ** n_levels covers the step limit per goal
            self.horizon = max(2, int(np.ceil(self._steps_per_goal() ** (1.0 / self.n_levels) - 1e-9)))
        super()._read_environment()

    def _setup_model(self) -> None:
        if self.goal_spec is None:
            raise ValueError("HAC needs an environment (or a saved model) to read its goal_spec from")
        self._check_level_arguments()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(self.seed)
        goal_spec = self.goal_spec
        assert isinstance(self.observation_space, spaces.Dict) and self.horizon is not None
        state_space = self.observation_space["observation"]
        assert isinstance(state_space, spaces.Box)
        levels = []
        for index in range(self.n_levels):
            top = index == self.n_levels - 1
            if index == 0:
                action_space, subgoal_cells = self.action_space, None
                algorithm = "dqn" if isinstance(self.action_space, spaces.Discrete) else self.level_algorithm
            else:
                action_space, algorithm, subgoal_cells = self._subgoal_level_parts()
            level = GoalLevel(
                f"level{index}",
                state_space,
                goal_spec.goal_space if top else goal_spec.subgoal_space,
                goal_spec.goal_test if top else goal_spec.subgoal_test,
                action_space,
                self._level_config(algorithm),
                device=self.device,
                seed=None if self.seed is None else self.seed + index + 1,
                subgoal_cells=subgoal_cells,
                cell_coordinates=self._cell_coordinates(),
            )
            setattr(self, f"level{index}", level)
            levels.append(level)
        penalty = self.subgoal_penalty if self.subgoal_penalty is not None else -float(self.horizon)
        self.actuator = GoalHierarchy(
            levels,
            goal_spec,
            limits=[self.horizon] * (self.n_levels - 1) + [None],
            subgoal_testing=self.subgoal_testing,
            subgoal_test_rate=self.subgoal_test_rate,
            subgoal_penalty=penalty,
            hindsight_action=self.hindsight_action,
            reachable_subgoals=self.uses_reachable_subgoals,
        )
        self.policy = HierarchyPolicy(
            {f"level{i}": level.model.policy for i, level in enumerate(levels)}, predict=self.predict
        )
        if self._level_counters:
            self._restore_level_counters()

    # ------------------------------------------------------------- hooks
    def _goal_levels(self) -> dict[str, GoalLevel]:
        return {f"level{i}": getattr(self, f"level{i}") for i in range(self.n_levels)}

    def _choose_end_goal(self, obs: dict[str, np.ndarray], deterministic: bool) -> int:
        return first_unreached(obs)

    def _collect_episode(self, callback: BaseCallback) -> bool:
        assert self._last_obs is not None
        obs = {key: value[0] for key, value in self._last_obs.items()}  # type: ignore[union-attr]
        attempts = hits = 0
        while True:
            goal_index = first_unreached(obs)
            result = self.actuator.pursue(
                obs,
                obs["desired_goals"][goal_index].copy(),
                goal_index,
                lambda action: self._primitive_step(action, callback),
                self._rng,
                stop_on_new_goal=False,
                relabel_on_new_goal=False,
            )
            obs = result.obs
            attempts += result.child_attempts[0]
            hits += result.child_hits[0]
            if result.last_step.episode_done or not result.last_step.keep_training:
                break
        self._last_obs = {key: value[None] for key, value in obs.items()}  # type: ignore[assignment]
        self._episode_num += 1
        if attempts:
            self._recent_subgoal_hits.append(hits / attempts)
        return result.last_step.keep_training

    def _train_learners(self) -> None:
        assert self.learning_starts is not None, "resolved from the environment in _read_environment"
        if self.num_timesteps < self.learning_starts:
            return
        for level in self._goal_levels().values():
            level.train(self.gradient_steps, self.batch_size, self._current_progress_remaining)
