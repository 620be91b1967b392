"""HRL-MG: a DQN selector over a two-level goal-conditioned actuator, with the dynamic goal test."""

from __future__ import annotations

import io
import math
import pathlib
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback
from stable_baselines3.common.utils import safe_mean
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_hrlmg.common.buffers import GoalSequenceBuffer, OptionOutcome, OptionReplayBuffer
from sb3_hrlmg.common.levels import GoalLevel, LevelConfig
from sb3_hrlmg.common.logger import PrefixedLogger
from sb3_hrlmg.common.policies import MaskedDQN, MaskedDQNPolicy
from sb3_hrlmg.common.wrappers import SelectorOptionEnv
from sb3_hrlmg.envs.core import GoalSpec
from sb3_hrlmg.hrlmg.policies import HierarchyPolicy

SelfHRLMG = TypeVar("SelfHRLMG", bound="HRLMG")

#: the multi-goal observation layout every environment of the package uses
REQUIRED_KEYS = ("observation", "achieved_goal", "desired_goals", "reached")


class LevelBuffers(NamedTuple):
    """The replay buffers of the three learners."""

    selector: OptionReplayBuffer
    upper: GoalSequenceBuffer
    bottom: GoalSequenceBuffer


@dataclass
class _EpisodeStats:
    options: int = 0
    attempts: int = 0
    subgoals_reached: int = 0
    relabelled_options: int = 0
    relabelled_upper_transitions: int = 0
    goals_reached: int = 0
    newly_reached_log: list[int] = field(default_factory=list)


class _StepResult(NamedTuple):
    obs: dict[str, np.ndarray]  # observation to act on next (after an auto-reset at an episode end)
    next_state: np.ndarray  # the state reached by the step (the terminal one at an episode end)
    newly_reached: np.ndarray  # (n_goals,) bool
    episode_done: bool
    terminated: bool
    keep_training: bool
    info: dict[str, Any]


class HRLMG(BaseAlgorithm):
    """Hierarchical Reinforcement Learning with Multi-Goal (HRL-MG).

    Yan, Luo & Xu, "Hierarchical reinforcement learning for handling sparse rewards in multi-goal
    navigation", Artificial Intelligence Review 57:156 (2024). A DQN *selector* chooses which of the
    n desired goals the next option pursues (never a reached one); the *actuator* pursues it with two
    goal-conditioned levels learning with hindsight relabelling: the upper level proposes subgoals
    (at most ``option_attempts`` per option), the bottom level takes primitive actions (at most
    ``horizon`` per subgoal). With the *dynamic goal test*, every primitive step is tested against all
    desired goals: reaching another unreached goal ends the option at once, and the selector's
    transition and the option's upper-level transitions are relabelled to that goal.

    The actuator carries HAC's machinery (Levy et al., ICLR 2019), each piece switchable: hindsight
    action transitions, subgoal testing with a penalty, bounded critics, per-level exploration.
    Goal spaces, goal tests and subgoal bounds come from the environment's ``goal_spec``.

    :param env: the multi-goal environment (an id or an instance with the package's observation
        layout and a ``goal_spec``). ``None`` only when loading.
    :param policy: "MultiInputPolicy" (the hierarchy of SB3 policies; kept for SB3/RL Zoo construction).
    :param horizon: H, the most primitive actions per subgoal; ``None``: ``ceil(sqrt(L))`` with L the
        environment's step limit per goal (HAC's 23 for the Ant reacher's 500, 27 for four rooms' 700).
    :param option_attempts: subgoals the upper level may propose per option; ``None``: ``horizon``.
    :param learning_rate: Adam learning rate of both actuator levels.
    :param buffer_size: replay capacity of each actuator level, in transitions.
    :param batch_size: minibatch size of the actuator levels' updates.
    :param gradient_steps: updates per actuator level after every training episode.
    :param learning_starts: primitive steps collected before any learner trains.
    :param gamma: discount factor of the actuator levels.
    :param tau: soft target-update coefficient of the actuator levels (1.0: HAC's "no target network").
    :param level_algorithm: "ddpg" or "td3" for continuous levels (the maze's bottom level is always DQN).
    :param net_arch: hidden layers of every actuator network (HAC: 3 x 64).
    :param random_action_prob: share of uniformly random actions of the exploring actuator levels.
    :param action_noise_std: Gaussian exploration noise, as a fraction of each action half-range.
    :param subgoal_testing: enable HAC's subgoal testing.
    :param subgoal_test_rate: probability that a proposed subgoal is tested (pursued without noise).
    :param subgoal_penalty: reward of a missed tested subgoal; ``None``: ``-horizon``.
    :param hindsight_action: store the achieved subgoal as the upper level's action when the bottom
        level missed the proposed one.
    :param bounded_critic: bound the actuator critics to ``[-critic_bound, 0]``.
    :param critic_bound: the bound; ``None``: ``horizon`` (HAC's choice).
    :param her_ratio: share of actuator samples relabelled with hindsight goals.
    :param goal_selection_strategy: "future" or "final".
    :param dynamic_goal_test: the paper's dynamic goal test (False: the ablation).
    :param selector_learning_rate: the selector's learning rate.
    :param selector_buffer_size: the selector's replay capacity, in options.
    :param selector_batch_size: the selector's minibatch size.
    :param selector_gradient_steps: selector updates after every training episode.
    :param selector_learning_starts: options stored before the selector trains.
    :param selector_gamma: the selector's discount per option.
    :param selector_target_update_interval: options between the selector's target-network copies.
    :param selector_exploration_fraction: share of training over which its epsilon decays.
    :param selector_exploration_initial_eps: its initial epsilon.
    :param selector_exploration_final_eps: its final epsilon.
    :param selector_net_arch: hidden layers of the selector's Q-network.
    :param torch_num_threads: torch intra-op threads used while learning (small networks are
        fastest on one thread, which leaves the other core to the simulation); ``None`` leaves it.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log folder (None: no TensorBoard).
    :param policy_kwargs: unused placeholder kept for SB3/RL Zoo compatibility (must be empty).
    :param verbose: 0 silent, 1 training logs, 2 debug.
    :param seed: seed of everything (networks, exploration, environment).
    :param device: torch device ("auto" picks CUDA when present; the networks are small, CPU is fine).
    :param _init_setup_model: build the networks at construction (False only for loading).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": HierarchyPolicy}  # type: ignore[dict-item]
    policy: HierarchyPolicy  # type: ignore[assignment]

    def __init__(
        self,
        env: GymEnv | str | None = None,
        policy: str | type = "MultiInputPolicy",
        horizon: int | None = None,
        option_attempts: int | None = None,
        learning_rate: float = 1e-3,
        buffer_size: int = 500_000,
        batch_size: int = 1024,
        gradient_steps: int = 40,
        learning_starts: int = 5_000,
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
        her_ratio: float = 0.8,
        goal_selection_strategy: str = "future",
        dynamic_goal_test: bool = True,
        selector_learning_rate: float = 1e-3,
        selector_buffer_size: int = 100_000,
        selector_batch_size: int = 256,
        selector_gradient_steps: int = 10,
        selector_learning_starts: int = 200,
        selector_gamma: float = 0.9,
        selector_target_update_interval: int = 200,
        selector_exploration_fraction: float = 0.3,
        selector_exploration_initial_eps: float = 1.0,
        selector_exploration_final_eps: float = 0.05,
        selector_net_arch: tuple[int, ...] | list[int] = (64, 64),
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
            raise ValueError(
                "HRLMG takes no policy_kwargs: set net_arch / selector_net_arch and the per-level arguments instead"
            )
        super().__init__(
            policy=policy,  # type: ignore[arg-type]
            env=env,
            learning_rate=learning_rate,
            policy_kwargs=None,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=False,
            seed=seed,
            supported_action_spaces=(spaces.Box, spaces.Discrete),
        )
        self.horizon = horizon
        self.option_attempts = option_attempts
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
        self.her_ratio = her_ratio
        self.goal_selection_strategy = goal_selection_strategy
        self.dynamic_goal_test = dynamic_goal_test
        self.selector_learning_rate = selector_learning_rate
        self.selector_buffer_size = selector_buffer_size
        self.selector_batch_size = selector_batch_size
        self.selector_gradient_steps = selector_gradient_steps
        self.selector_learning_starts = selector_learning_starts
        self.selector_gamma = selector_gamma
        self.selector_target_update_interval = selector_target_update_interval
        self.selector_exploration_fraction = selector_exploration_fraction
        self.selector_exploration_initial_eps = selector_exploration_initial_eps
        self.selector_exploration_final_eps = selector_exploration_final_eps
        self.selector_net_arch = tuple(selector_net_arch)
        self.torch_num_threads = torch_num_threads
        self.goal_spec: GoalSpec | None = None
        self._level_counters: dict[str, dict[str, Any]] = {}
        self._recent_goals_reached: deque[int] = deque(maxlen=stats_window_size)
        self._recent_subgoal_hits: deque[float] = deque(maxlen=stats_window_size)
        self._relabelled_options = 0
        self._total_options = 0
        self._relabelled_upper_transitions = 0

        if self.env is not None:
            self._read_environment()
        if _init_setup_model:
            self._setup_model()

    # --------------------------------------------------------------- set-up
    def _read_environment(self) -> None:
        assert self.env is not None
        if not isinstance(self.observation_space, spaces.Dict) or any(
            key not in self.observation_space.spaces for key in REQUIRED_KEYS
        ):
            raise ValueError(
                f"HRLMG needs the multi-goal observation layout (a Dict with keys {REQUIRED_KEYS}); "
                f"got {self.observation_space}"
            )
        goal_spec = self.env.get_attr("goal_spec")[0]
        if self.goal_spec is not None and not _same_goal_spec(self.goal_spec, goal_spec):
            raise ValueError("the environment's goal_spec differs from the one this model was trained with")
        self.goal_spec = goal_spec
        if self.horizon is None:
            n_goals = int(self.observation_space["reached"].n)  # type: ignore[attr-defined]
            steps_per_goal = int(self.env.get_attr("max_episode_steps")[0]) / n_goals
            self.horizon = max(2, math.ceil(math.sqrt(steps_per_goal)))

    def _check_arguments(self) -> None:
        assert self.horizon is not None
        for name in ("horizon", "batch_size", "buffer_size", "selector_batch_size", "selector_buffer_size"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.option_attempts is not None and self.option_attempts < 1:
            raise ValueError(f"option_attempts must be >= 1 or None, got {self.option_attempts}")
        for name in ("gradient_steps", "learning_starts", "selector_gradient_steps", "selector_learning_starts"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("subgoal_test_rate", "action_noise_std", "selector_gamma", "selector_exploration_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        if self.level_algorithm not in ("ddpg", "td3"):
            raise ValueError(f"level_algorithm must be 'ddpg' or 'td3', got {self.level_algorithm!r}")

    def _level_config(self, algorithm: str, learning_starts: int = 250) -> LevelConfig:
        assert self.horizon is not None
        return LevelConfig(
            algorithm=algorithm,
            learning_rate=float(self.learning_rate),  # type: ignore[arg-type]
            buffer_size=self.buffer_size,
            gamma=self.gamma,
            tau=self.tau if algorithm != "dqn" else 1.0,
            net_arch=self.net_arch,
            random_action_prob=self.random_action_prob,
            noise_std=self.action_noise_std,
            her_ratio=self.her_ratio,
            goal_selection_strategy=self.goal_selection_strategy,
            bounded_critic=self.bounded_critic,
            q_bound=float(self.critic_bound if self.critic_bound is not None else self.horizon),
            learning_starts=learning_starts,
        )

    def _setup_model(self) -> None:
        if self.goal_spec is None:
            raise ValueError("HRLMG needs an environment (or a saved model) to read its goal_spec from")
        self._check_arguments()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(self.seed)
        goal_spec = self.goal_spec
        assert isinstance(self.observation_space, spaces.Dict)
        state_space = self.observation_space["observation"]
        assert isinstance(state_space, spaces.Box)
        seed = self.seed

        def level_seed(offset: int) -> int | None:
            return None if seed is None else seed + offset

        self.selector = MaskedDQN(
            MaskedDQNPolicy,
            SelectorOptionEnv(self.observation_space),
            learning_rate=self.selector_learning_rate,
            buffer_size=self.selector_buffer_size,
            learning_starts=0,
            batch_size=self.selector_batch_size,
            gamma=self.selector_gamma,
            target_update_interval=self.selector_target_update_interval,
            exploration_fraction=self.selector_exploration_fraction,
            exploration_initial_eps=self.selector_exploration_initial_eps,
            exploration_final_eps=self.selector_exploration_final_eps,
            replay_buffer_class=OptionReplayBuffer,
            policy_kwargs=dict(net_arch=list(self.selector_net_arch)),
            device=self.device,
            seed=level_seed(1),
        )
        self.upper = GoalLevel(
            "upper",
            state_space,
            goal_spec.goal_space,
            goal_spec.goal_test,
            goal_spec.subgoal_space,
            self._level_config(self.level_algorithm),
            device=self.device,
            seed=level_seed(2),
        )
        bottom_algorithm = "dqn" if isinstance(self.action_space, spaces.Discrete) else self.level_algorithm
        self.bottom = GoalLevel(
            "bottom",
            state_space,
            goal_spec.subgoal_space,
            goal_spec.subgoal_test,
            self.action_space,
            self._level_config(bottom_algorithm),
            device=self.device,
            seed=level_seed(3),
        )
        self.policy = HierarchyPolicy(self.selector.policy, self.upper.model.policy, self.bottom.model.policy)
        if self._level_counters:
            self._restore_level_counters()

    @property
    def replay_buffer(self) -> LevelBuffers:  # type: ignore[override]
        """The three learners' replay buffers."""
        return LevelBuffers(self.selector.replay_buffer, self.upper.buffer, self.bottom.buffer)  # type: ignore[arg-type]

    @property
    def resolved_option_attempts(self) -> int:
        assert self.horizon is not None
        return self.option_attempts if self.option_attempts is not None else self.horizon

    @property
    def resolved_subgoal_penalty(self) -> float:
        assert self.horizon is not None
        return self.subgoal_penalty if self.subgoal_penalty is not None else -float(self.horizon)

    # --------------------------------------------------------------- training
    def _set_level_loggers(self) -> None:
        self.selector.set_logger(PrefixedLogger(self.logger, "selector"))
        self.upper.set_logger(self.logger)
        self.bottom.set_logger(self.logger)

    def learn(
        self: SelfHRLMG,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 10,
        tb_log_name: str = "HRLMG",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfHRLMG:
        """Train for ``total_timesteps`` primitive environment steps (whole episodes).

        :param total_timesteps: primitive steps to train for.
        :param callback: SB3 callback(s), called after every primitive step.
        :param log_interval: episodes between log dumps (None or 0: never).
        :param tb_log_name: TensorBoard run name.
        :param reset_num_timesteps: restart the step counter (False: continue a loaded run).
        :param progress_bar: show a tqdm/rich progress bar.
        """
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        previous_threads = th.get_num_threads()
        if self.torch_num_threads is not None:
            th.set_num_threads(self.torch_num_threads)
        callback.on_training_start(locals(), globals())
        try:
            while self.num_timesteps < total_timesteps:
                keep_training = self._collect_episode(callback)
                self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
                self._train_learners()
                if log_interval and self._episode_num % log_interval == 0:
                    self._dump_logs()
                if not keep_training:
                    break
        finally:
            th.set_num_threads(previous_threads)
        callback.on_training_end()
        return self

    def _primitive_step(self, action: Any, callback: BaseCallback) -> _StepResult:
        # The hierarchy runs one environment: it is stepped directly rather than through the
        # DummyVecEnv, whose per-step deep copy of the infos would cost more than the point's physics.
        # Auto-reset and the Monitor's episode statistics behave as with the VecEnv.
        new_obs, _, terminated, truncated, info = self._single_env.step(action)
        self.num_timesteps += 1
        done = bool(terminated or truncated)
        next_state = new_obs["observation"]
        if done:
            info["terminal_observation"] = new_obs
            info["TimeLimit.truncated"] = bool(truncated and not terminated)
            self._update_info_buffer([info], np.array([True]))
            self._recent_goals_reached.append(int(info["goals_reached"]))
            new_obs, _ = self._single_env.reset()
        callback.update_locals(locals())
        keep_training = callback.on_step() and self.num_timesteps < self._total_timesteps
        return _StepResult(
            new_obs, np.asarray(next_state), info["newly_reached"], done, bool(terminated), keep_training, info
        )

    def _collect_episode(self, callback: BaseCallback) -> bool:
        """Run one training episode through the hierarchy; return False if a callback stopped training."""
        assert self._last_obs is not None
        obs = {key: value[0] for key, value in self._last_obs.items()}  # type: ignore[union-attr]
        stats = _EpisodeStats()
        while True:
            chosen = int(self.selector.predict(obs, deterministic=False)[0])
            obs, episode_done, keep_training = self._run_option(obs, chosen, callback, stats)
            if episode_done or not keep_training:
                break
        self._last_obs = {key: value[None] for key, value in obs.items()}  # type: ignore[assignment]
        self._episode_num += 1
        self._total_options += stats.options
        self._relabelled_options += stats.relabelled_options
        self._relabelled_upper_transitions += stats.relabelled_upper_transitions
        if stats.attempts:
            self._recent_subgoal_hits.append(stats.subgoals_reached / stats.attempts)
        return keep_training

    def _run_option(
        self, obs: dict[str, np.ndarray], chosen: int, callback: BaseCallback, stats: _EpisodeStats
    ) -> tuple[dict[str, np.ndarray], bool, bool]:
        """One option: pursue goal ``chosen`` with the actuator until the option ends.

        Stores the upper level's transitions (relabelled by the dynamic goal test where it applies)
        and the selector's transition. Returns the observation to continue from, whether the episode
        ended and whether training goes on.
        """
        selector_obs = {key: value.copy() for key, value in obs.items()}
        assert self.goal_spec is not None
        goal_spec = self.goal_spec
        goals = obs["desired_goals"].copy()  # (n_goals, goal_dim), fixed in the episode
        goal = goals[chosen]
        newly_reached = np.zeros(goals.shape[0], dtype=bool)
        first_reached = -1
        step = None
        for _ in range(self.resolved_option_attempts):
            state = obs["observation"].copy()
            testing = self.subgoal_testing and self._rng.random() < self.subgoal_test_rate
            subgoal, subgoal_buffer_action = self.upper.act(state, goal, explore=True, rng=self._rng)
            step, obs, attempt_reached = self._run_attempt(obs, np.asarray(subgoal), chosen, testing, callback)
            if first_reached < 0 and attempt_reached.any():
                first_reached = int(np.flatnonzero(attempt_reached)[0])
            newly_reached |= attempt_reached
            next_state = step.next_state
            achieved_subgoal = goal_spec.subgoal_projection(next_state)
            achieved_goal = goal_spec.goal_projection(next_state)
            subgoal_reached = bool(goal_spec.subgoal_test(achieved_subgoal, subgoal))
            goal_reached = bool(goal_spec.goal_test(achieved_goal, goal))
            stats.attempts += 1
            stats.subgoals_reached += int(subgoal_reached)
            buffer_action = subgoal_buffer_action
            if self.hindsight_action and not subgoal_reached:
                buffer_action = self.upper.scale(achieved_subgoal)
            self.upper.store(state, goal, buffer_action, next_state, achieved_goal, goal_reached)
            if testing and not subgoal_reached:
                self.upper.store(
                    state,
                    goal,
                    subgoal_buffer_action,
                    next_state,
                    achieved_goal,
                    False,
                    penalty=self.resolved_subgoal_penalty,
                )
            other_goal_reached = self.dynamic_goal_test and attempt_reached.any()
            if goal_reached or newly_reached[chosen] or other_goal_reached or step.episode_done:
                break
            if not step.keep_training:
                break
        assert step is not None
        if self.dynamic_goal_test and not newly_reached[chosen] and first_reached >= 0:
            # the dynamic goal test: the option's upper-level transitions become transitions towards
            # the goal actually reached, with rewards recomputed by the goal test
            stats.relabelled_upper_transitions += self.upper.buffer.relabel_open_sequence(goals[first_reached])
        self.upper.buffer.end_sequence()
        outcome = OptionOutcome(chosen, newly_reached, first_reached, bool(step.terminated))
        final_obs = step.info["terminal_observation"] if step.episode_done else obs
        next_selector_obs = {key: np.array(value) for key, value in final_obs.items()}
        selector_buffer: OptionReplayBuffer = self.selector.replay_buffer  # type: ignore[assignment]
        _, relabelled = selector_buffer.add_option(
            selector_obs, next_selector_obs, outcome, step.terminated, self.dynamic_goal_test
        )
        stats.options += 1
        stats.relabelled_options += int(relabelled)
        self.selector.num_timesteps += 1
        self.selector._current_progress_remaining = self._current_progress_remaining
        self.selector._on_step()
        return obs, step.episode_done, step.keep_training

    def _run_attempt(
        self, obs: dict[str, np.ndarray], subgoal: np.ndarray, chosen: int, testing: bool, callback: BaseCallback
    ) -> tuple[_StepResult, dict[str, np.ndarray], np.ndarray]:
        """The bottom level pursues ``subgoal`` for at most ``horizon`` primitive steps."""
        assert self.goal_spec is not None and self.horizon is not None
        goal_spec = self.goal_spec
        reached = np.zeros(obs["reached"].shape[0], dtype=bool)
        step = None
        for _ in range(self.horizon):
            state = obs["observation"].copy()
            action, buffer_action = self.bottom.act(state, subgoal, explore=not testing, rng=self._rng)
            step = self._primitive_step(action, callback)
            achieved_subgoal = goal_spec.subgoal_projection(step.next_state)
            subgoal_reached = bool(goal_spec.subgoal_test(achieved_subgoal, subgoal))
            self.bottom.store(state, subgoal, buffer_action, step.next_state, achieved_subgoal, subgoal_reached)
            reached |= step.newly_reached
            obs = step.obs
            other_goal_reached = self.dynamic_goal_test and step.newly_reached.any()
            if subgoal_reached or step.episode_done or reached[chosen] or other_goal_reached:
                break
            if not step.keep_training:
                break
        assert step is not None
        self.bottom.buffer.end_sequence()
        return step, obs, reached

    def _train_learners(self) -> None:
        if self.num_timesteps < self.learning_starts:
            return
        progress = self._current_progress_remaining
        self.upper.train(self.gradient_steps, self.batch_size, progress)
        self.bottom.train(self.gradient_steps, self.batch_size, progress)
        selector_buffer = self.selector.replay_buffer
        assert selector_buffer is not None
        if self.selector_gradient_steps > 0 and selector_buffer.size() >= max(self.selector_learning_starts, 1):
            self.selector._current_progress_remaining = progress
            self.selector.train(self.selector_gradient_steps, self.selector_batch_size)

    def _dump_logs(self) -> None:
        assert self.ep_info_buffer is not None and self.ep_success_buffer is not None
        time_elapsed = max((time.time_ns() - self.start_time) / 1e9, sys.float_info.epsilon)
        fps = int((self.num_timesteps - self._num_timesteps_at_start) / time_elapsed)
        self.logger.record("time/episodes", self._episode_num, exclude="tensorboard")
        if len(self.ep_info_buffer) > 0:
            self.logger.record("rollout/ep_rew_mean", safe_mean([ep["r"] for ep in self.ep_info_buffer]))
            self.logger.record("rollout/ep_len_mean", safe_mean([ep["l"] for ep in self.ep_info_buffer]))
        if len(self.ep_success_buffer) > 0:
            self.logger.record("rollout/success_rate", safe_mean(list(self.ep_success_buffer)))
        if self._recent_goals_reached:
            self.logger.record("rollout/goals_reached", safe_mean(list(self._recent_goals_reached)))
        if self._recent_subgoal_hits:
            self.logger.record("rollout/subgoal_hit_rate", safe_mean(list(self._recent_subgoal_hits)))
        self.logger.record("rollout/options", self._total_options)
        self.logger.record("rollout/relabelled_options", self._relabelled_options)
        self.logger.record("rollout/relabelled_upper_transitions", self._relabelled_upper_transitions)
        self.logger.record("time/fps", fps)
        self.logger.record("time/time_elapsed", int(time_elapsed), exclude="tensorboard")
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(step=self.num_timesteps)

    # ------------------------------------------------------------- prediction
    #: layout of one row of the hierarchy's state: see :meth:`predict`
    _STATE_GOAL, _STATE_ATTEMPTS, _STATE_STEPS, _STATE_REACHED_AT_START, _STATE_SUBGOAL = 0, 1, 2, 3, 4

    def initial_state(self, n_envs: int) -> np.ndarray:
        """A fresh hierarchy state for ``n_envs`` environments (no goal chosen yet)."""
        assert self.goal_spec is not None
        state = np.zeros((n_envs, self._STATE_SUBGOAL + self.goal_spec.subgoal_dim), dtype=np.float64)
        state[:, self._STATE_GOAL] = -1
        return state

    def predict(  # type: ignore[override]
        self,
        observation: dict[str, np.ndarray],
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Act with the whole hierarchy, carrying its state between calls.

        The state has one row per environment: ``[goal index (-1: none), subgoals proposed in the
        option, primitive steps under the current subgoal, goals reached when the option started,
        subgoal...]``. Pass it back with ``episode_start`` (as ``evaluate_policy`` does); the
        option and attempt rules are the ones of training: an attempt ends when its subgoal is
        reached or after ``horizon`` steps, an option when its goal is reached, after
        ``option_attempts`` subgoals, or (dynamic goal test) when any other goal is reached.

        :return: the primitive actions ``(n_envs, ...)`` and the next state.
        """
        assert self.goal_spec is not None and self.horizon is not None
        goal_spec = self.goal_spec
        batched = {key: np.asarray(value) for key, value in observation.items()}
        single = batched["reached"].ndim == 1
        if single:
            batched = {key: value[None] for key, value in batched.items()}
        n_envs = batched["reached"].shape[0]
        state = self.initial_state(n_envs) if state is None else np.array(state, dtype=np.float64)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            state[starts] = self.initial_state(int(starts.sum()))
        actions = []
        for i in range(n_envs):
            env_obs = {key: value[i : i + 1] for key, value in batched.items()}
            robot_state = env_obs["observation"][0]
            reached = env_obs["reached"][0]
            n_reached = float(reached.sum())
            row = state[i]
            goal_index = int(row[self._STATE_GOAL])
            option_over = (
                goal_index < 0
                or reached[goal_index] > 0
                or (self.dynamic_goal_test and n_reached != row[self._STATE_REACHED_AT_START])
            )
            subgoal = row[self._STATE_SUBGOAL :]
            attempt_over = option_over or row[self._STATE_STEPS] >= self.horizon
            if not attempt_over:
                achieved = goal_spec.subgoal_projection(robot_state)
                attempt_over = bool(goal_spec.subgoal_test(achieved, subgoal))
            if attempt_over and row[self._STATE_ATTEMPTS] >= self.resolved_option_attempts:
                option_over = True
            if option_over:
                goal_index = int(self.selector.predict(env_obs, deterministic=deterministic)[0][0])
                row[self._STATE_GOAL] = goal_index
                row[self._STATE_ATTEMPTS] = 0
                row[self._STATE_REACHED_AT_START] = n_reached
                attempt_over = True
            if attempt_over:
                goal = env_obs["desired_goals"][0, goal_index]
                new_subgoal, _ = self.upper.act(robot_state, goal, explore=not deterministic, rng=self._rng)
                row[self._STATE_SUBGOAL :] = new_subgoal
                row[self._STATE_ATTEMPTS] += 1
                row[self._STATE_STEPS] = 0
            action, _ = self.bottom.act(
                robot_state, row[self._STATE_SUBGOAL :], explore=not deterministic, rng=self._rng
            )
            row[self._STATE_STEPS] += 1
            actions.append(action)
        action_array = np.asarray(actions, dtype=self.action_space.dtype)
        if single:
            return action_array[0], state
        return action_array, state

    # ------------------------------------------------------------ persistence
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "selector", "upper", "bottom"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        optimizers = ["selector.policy.optimizer"]
        for name, level in (("upper", self.upper), ("bottom", self.bottom)):
            if level.discrete:
                optimizers.append(f"{name}.model.policy.optimizer")
            else:
                optimizers += [f"{name}.model.actor.optimizer", f"{name}.model.critic.optimizer"]
        return ["policy", *optimizers], []

    def _collect_level_counters(self) -> None:
        self._level_counters = {
            "selector": {
                "n_updates": self.selector._n_updates,
                "n_calls": self.selector._n_calls,
                "num_timesteps": self.selector.num_timesteps,
                "exploration_rate": self.selector.exploration_rate,
            },
            "upper": self.upper.counters(),
            "bottom": self.bottom.counters(),
        }

    def _restore_level_counters(self) -> None:
        selector = self._level_counters["selector"]
        self.selector._n_updates = int(selector["n_updates"])
        self.selector._n_calls = int(selector["n_calls"])
        self.selector.num_timesteps = int(selector["num_timesteps"])
        self.selector.exploration_rate = float(selector["exploration_rate"])
        self.upper.restore_counters(self._level_counters["upper"])
        self.bottom.restore_counters(self._level_counters["bottom"])

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Any = None,
        include: Any = None,
    ) -> None:
        self._collect_level_counters()
        super().save(path, exclude=exclude, include=include)

    def set_parameters(
        self, load_path_or_dict: Any, exact_match: bool = True, device: th.device | str = "auto"
    ) -> None:
        super().set_parameters(load_path_or_dict, exact_match=exact_match, device=device)
        # acting runs on numpy copies of the networks: refresh them from the loaded weights
        self.upper.refresh_inference()
        self.bottom.refresh_inference()

    @property
    def _single_env(self) -> gym.Env:
        if not isinstance(self.env, DummyVecEnv) or self.env.num_envs != 1:
            raise ValueError(
                "HRLMG trains on one environment in a DummyVecEnv (what passing an env or an env id gives); "
                f"got {type(self.env).__name__}"
            )
        return self.env.envs[0]

    def _setup_learn(self, *args: Any, **kwargs: Any) -> tuple[int, BaseCallback]:
        if self.env is not None and self.goal_spec is not None:
            self._read_environment()
        total_timesteps, callback = super()._setup_learn(*args, **kwargs)
        self._set_level_loggers()
        return total_timesteps, callback

    def save_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase) -> None:
        """Save the replay buffers of all three learners to one pickle file."""
        save_to_pkl(path, self.replay_buffer._asdict(), self.verbose)

    def load_replay_buffer(self, path: str | pathlib.Path | io.BufferedIOBase, truncate_last_traj: bool = True) -> None:
        """Load the replay buffers saved by :meth:`save_replay_buffer` into the three learners."""
        buffers = load_from_pkl(path, self.verbose)
        expected = set(LevelBuffers._fields)
        if not isinstance(buffers, dict) or set(buffers) != expected:
            raise ValueError(f"{path} does not hold HRLMG replay buffers (a dict with keys {sorted(expected)})")
        self.selector.replay_buffer = buffers["selector"]
        self.upper.model.replay_buffer = buffers["upper"]
        self.upper.buffer = buffers["upper"]
        self.bottom.model.replay_buffer = buffers["bottom"]
        self.bottom.buffer = buffers["bottom"]
        for buffer in buffers.values():
            buffer.device = self.device
        if truncate_last_traj:
            self.upper.buffer.end_sequence()
            self.bottom.buffer.end_sequence()


def _same_goal_spec(a: GoalSpec, b: GoalSpec) -> bool:
    return (
        a.goal_space == b.goal_space
        and a.subgoal_space == b.subgoal_space
        and a.goal_test == b.goal_test
        and a.subgoal_test == b.subgoal_test
        and a.goal_projection == b.goal_projection
        and a.subgoal_projection == b.subgoal_projection
    )
