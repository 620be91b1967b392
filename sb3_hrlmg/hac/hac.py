"""Hierarchical Actor-Critic (HAC), the baseline HRL-MG is compared with."""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Sequence
from dataclasses import fields
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm
from sb3_hrlmg.hierarchy.levels import GoalLevel
from sb3_hrlmg.hierarchy.policies import EndGoalChooser
from sb3_hrlmg.hierarchy.selectors import RuleChoice, first_unreached
from sb3_hrlmg.hierarchy.settings import ActuatorSettings


class HAC(HierarchicalAlgorithm):
    """Hierarchical Actor-Critic (HAC), 2 or 3 levels, on the package's multi-goal tasks.

    Levy, Konidaris, Platt & Saenko, "Learning Multi-Level Hierarchies with Hindsight", ICLR 2019
    (https://arxiv.org/abs/1712.00948). Every level is a goal-conditioned DDPG learner with
    hindsight goal and action transitions and subgoal testing; the top level is conditioned on the
    end goal and runs until it is reached or the episode ends, each level below takes at most
    ``horizon`` actions per goal. It composes the same level components as HRL-MG's actuator
    (:class:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy`). On a multi-goal task the end goal is the
    first unreached goal in the environment's listed order; there is no learned goal selection.

    The defaults are the published code's, point by point (``docs/hac_audit.md``): 3 x 64 networks,
    Adam 1e-3, gamma 0.98, no target networks (``tau=1.0``), 30% random actions else 0.2 Gaussian
    noise, subgoal testing rate 0.3 with penalty ``-horizon`` for a subgoal the level below missed
    after all its H actions, every transition replayed with its own goal and two hindsight goals and a
    penalty once (``her_ratio=0.6667``, ``goal_selection_strategy="hac"``,
    ``penalty_replay_weight=0.3333``), 40 updates of batch 1024 per level after every episode, and in
    training at most H top-level subgoals per goal. On the Ant tasks the pre-training and the levels'
    memory are the published ones per goal (``sb3_hrlmg.defaults``). One difference is kept: the
    critics are bounded to ``[-horizon, 0]`` by clipping the target, not by HAC's sigmoid output
    (``critic_bound_mode="sigmoid"``), which saturated at Q = 0 on the point task (the results page,
    ablation C1). With these defaults, 1 goal and 1M steps, 2 seeds: the reacher 0.89 +- 0.03, four
    rooms 0.67 +- 0.13 (the results page, "HAC as published"). The package's additions (falls as
    failures, redraws of null subgoals, test torques) are options, off by default. Models saved before 24 December 2026
    (tau 0.05, every missed test penalised, 80% "future" relabelling, 500k transitions per level, no
    top-level limit) load with the settings they were trained with.

    :param env: the multi-goal environment (an id or an instance); ``None`` only when loading.
    :param policy: "MultiInputPolicy" (the container of the levels' SB3 policies; ``HAC("MultiInputPolicy",
        env)`` works too).
    :param n_levels: 2 or 3 goal levels; the root of the default ``horizon`` (8 on the Ant reacher
        with 3 levels, where the reference used 10).
    :param limit_top_level_in_training: in training the top level, too, proposes at most ``horizon``
        subgoals per goal, and the episode ends (truncated) when they run out: the published code's rule,
        under which episodes whose subgoals are reached quickly end early and the updates after each
        episode come more often. Test episodes run to the step limit either way. Needs a
        ``DummyVecEnv`` (the default); with n environments in subprocesses pass False. False: the top
        level proposes until its goal is reached or the episode's step limit.
    :param actuator_settings: the actuator's settings as one object
        (:class:`~sb3_hrlmg.hierarchy.settings.ActuatorSettings`, which documents each field in full); the
        keyword arguments below that differ from their defaults replace its fields. ``ActuatorSettings()``'s
        own defaults are HRL-MG's: start from :meth:`default_settings` to keep HAC's published ones (an
        object that holds the former where they differ gets a warning).
    :param horizon: H, the most actions per goal of every level below the top; ``None``: HAC's rule from the step limit.
    :param middle_horizon: with 3 levels, the middle level's H alone; ``None``: ``horizon``.
    :param learning_rate: Adam learning rate of every goal level, or an SB3 schedule.
    :param buffer_size: replay capacity of each goal level, in transitions; ``None``: the environment's
        default (HAC's last 500 episodes on the Ant tasks: 265k / 365k steps per goal), else 500k.
    :param top_buffer_size: replay capacity of the top goal level; ``None``: the environment's default
        (12,500 / 15,000 transitions per goal on the Ant tasks), else ``buffer_size``.
    :param batch_size: minibatch size of the goal levels' updates; ``None``: the environment's default.
    :param gradient_steps: updates per goal level after every training episode; ``None``: the environment's default.
    :param max_updates_per_step: most updates per level per primitive step collected; ``None``: the default.
    :param learning_starts: primitive steps collected before any learner trains; ``None``: the environment's default.
    :param gamma: discount factor of the goal levels.
    :param tau: soft target-update coefficient of continuous levels (1.0: no target network, HAC's).
    :param level_algorithm: "ddpg" or "td3" for continuous levels.
    :param net_arch: hidden layers of every goal level's networks.
    :param random_action_prob: share of uniformly random actions of the exploring levels.
    :param action_noise_std: Gaussian exploration noise, as a fraction of each action half-range.
    :param action_l2: weight of the bottom level's mean squared primitive action (in its actor's
        ``[-1, 1]`` units) added to that level's actor loss, as the DDPG of OpenAI's HER baselines does
        (weight 1.0 there) against saturated, bang-bang torques; 0 (the paper's and HAC's DDPG) leaves
        SB3's loss. Continuous primitive actions only (not the maze's DQN bottom level).
    :param subgoal_testing: enable HAC's subgoal testing.
    :param subgoal_test_rate: probability that a proposed subgoal is tested (pursued without noise).
    :param subgoal_penalty: reward of a missed tested subgoal; ``None``: ``-horizon``.
    :param subgoal_penalty_rule: ``"exhausted"``: penalise a tested subgoal only when the level below
        missed it after all its ``horizon`` actions (HAC's published rule); ``"missed"``: every missed
        tested subgoal (see ``sb3_hrlmg.hierarchy.settings.ActuatorSettings``).
    :param hindsight_action: store the achieved subgoal as the action when the level below missed.
    :param bounded_critic: bound the critics to ``[-critic_bound, 0]``.
    :param critic_bound: the bound; ``None``: ``horizon``.
    :param critic_bound_mode: ``"target"`` (clip the target critic) or ``"sigmoid"`` (HAC's squashed output).
    :param discrete_subgoals: pick subgoals among the environment's subgoal cells with a DQN; ``None``: on grid worlds.
    :param one_hot_cells: one-hot cell coordinates as the levels' inputs; ``None``: on grid worlds.
    :param reachable_subgoals: propose greedily only cells the level below can reach; ``None``: on grid worlds.
    :param propose_reachable_goal: propose the goal itself when it is reachable; ``None``: the environment's default.
    :param avoid_repeated_subgoals: in prediction, never propose a cell twice; ``None``: the environment's default.
    :param null_subgoal_redraws: redraws of a proposal the level below has already achieved; ``None``: the default.
    :param null_subgoal_redraw_noise: how a null proposal is drawn again ("exploration", ...).
    :param redraw_without_progress: redraw when the level below made no progress; ``None``: the default.
    :param free_space_subgoals: move each continuous proposal to the nearest point of the environment's
        free space (``goal_spec.subgoal_free_space``); ``None``: the environment's default.
    :param subgoal_search: in prediction, weigh each continuous proposal against this many candidates and
        propose the reachable one the level's critic values highest (0: off; see ``ActuatorSettings``).
    :param primitive_action_scale: the bottom level's action box shrunk about its centre by this factor, in
        (0, 1]; ``None``: the default.
    :param deterministic_action_scale: deterministic primitive actions scaled by this, in (0, 1]; ``None``: the default.
    :param terminate_on_fall: training episodes end, as failures, when the robot falls; ``None``: the default.
    :param her_ratio: share of the levels' samples relabelled with hindsight goals (HAC's 2 of 3 copies).
    :param goal_selection_strategy: "hac" (HAC's hindsight goals: half the attempt's final achieved
        goal, half one from anywhere in it), "future", "final" or "episode".
    :param penalty_replay_weight: how often a penalty transition is sampled relative to any other, in
        (0, 1] (HAC stored a penalty once and every other transition 3 times).
    :param hindsight_across_subgoals: draw "future" hindsight goals across the subgoals of one option.
    :param torch_num_threads: torch intra-op threads while learning; ``None`` leaves torch's.
    :param n_actors: actor processes that collect experience while this process trains (0: collect
        and train in turn, bit-exact reproducible; see ``sb3_hrlmg.hierarchy.asynchronous``).
    :param max_actor_lag: collections (episodes, on one environment) each actor may have sent that the learner
        has not yet trained on (with ``n_actors``); 1: each episode is collected with the weights of every
        training phase but the previous episode's.
    :param training_threads: threads updating a training phase's learners side by side, with the same
        numbers as one after another (``None``: one per learner up to the free cores; 1: in turn).
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log folder (None: no TensorBoard).
    :param policy_kwargs: SB3's ``dict(net_arch=[...])``: every goal level's ``net_arch`` (no other key).
    :param action_noise: SB3's exploration noise object: refused, naming the settings that explore here.
    :param verbose: 0 silent, 1 training logs, 2 debug.
    :param seed: seed of everything (networks, exploration, environment).
    :param device: torch device ("auto" picks CUDA when present; the networks are small, CPU is fine).
    :param _init_setup_model: build the networks at construction (False only for loading).
    """

    #: (a class default: models saved before the setting existed load with the unlimited top level;
    #: SB3's ``load`` builds the model with ``_init_setup_model=False``, which leaves it in place)
    limit_top_level_in_training: bool = False

    def __init__(
        self,
        env: GymEnv | str | None = None,
        policy: str | type = "MultiInputPolicy",
        n_levels: int = 2,
        *,
        limit_top_level_in_training: bool = True,
        actuator_settings: ActuatorSettings | None = None,
        horizon: int | None = None,
        middle_horizon: int | None = None,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int | None = None,
        top_buffer_size: int | None = None,
        batch_size: int | None = None,
        gradient_steps: int | None = None,
        max_updates_per_step: float | None = None,
        learning_starts: int | None = None,
        gamma: float = 0.98,
        tau: float = 1.0,
        level_algorithm: str = "ddpg",
        net_arch: Sequence[int] = (64, 64, 64),
        random_action_prob: float = 0.3,
        action_noise_std: float = 0.2,
        action_l2: float = 0.0,
        subgoal_testing: bool = True,
        subgoal_test_rate: float = 0.3,
        subgoal_penalty: float | None = None,
        subgoal_penalty_rule: str = "exhausted",
        hindsight_action: bool = True,
        bounded_critic: bool = True,
        critic_bound: float | None = None,
        critic_bound_mode: str = "target",
        discrete_subgoals: bool | None = None,
        one_hot_cells: bool | None = None,
        reachable_subgoals: bool | None = None,
        propose_reachable_goal: bool | None = None,
        avoid_repeated_subgoals: bool | None = None,
        null_subgoal_redraws: int | None = None,
        null_subgoal_redraw_noise: str = "exploration",
        redraw_without_progress: bool | None = None,
        free_space_subgoals: bool | None = None,
        subgoal_search: int = 0,
        primitive_action_scale: float | None = None,
        deterministic_action_scale: float | None = None,
        terminate_on_fall: bool | None = None,
        her_ratio: float = 0.6667,
        goal_selection_strategy: str = "hac",
        penalty_replay_weight: float = 0.3333,
        hindsight_across_subgoals: bool = False,
        torch_num_threads: int | None = 1,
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
        # the arguments named after ActuatorSettings fields, read before any other local exists
        settings_arguments = dict(locals())
        if n_levels not in (2, 3):
            raise ValueError(f"n_levels must be 2 or 3, got {n_levels}")
        if not isinstance(limit_top_level_in_training, bool | np.bool_):
            raise ValueError(f"limit_top_level_in_training must be True or False, got {limit_top_level_in_training!r}")
        if actuator_settings is not None and _init_setup_model:
            _warn_on_unpublished_defaults(actuator_settings, settings_arguments)
        self.n_levels = n_levels
        if _init_setup_model:
            # not when loading: a saved model's value is read back, an older one's is the class default
            self.limit_top_level_in_training = bool(limit_top_level_in_training)
        super().__init__(
            env,
            policy,
            actuator_settings=ActuatorSettings.from_arguments(
                settings_arguments, actuator_settings, _SIGNATURE_DEFAULTS
            ),
            n_actors=n_actors,
            max_actor_lag=max_actor_lag,
            training_threads=training_threads,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            action_noise=action_noise,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    @classmethod
    def default_settings(cls) -> ActuatorSettings:
        """HAC's defaults as a settings object (the published code's; ``ActuatorSettings()`` holds HRL-MG's):
        the start for ``HAC(env, actuator_settings=dataclasses.replace(HAC.default_settings(), ...))``."""
        return ActuatorSettings.from_arguments(_SIGNATURE_DEFAULTS)

    def _setup_model(self) -> None:
        self._prepare_setup()
        names = [f"level{index}" for index in range(self.n_levels)]
        self._build_actuator(
            names,
            seed_offsets=[index + 1 for index in range(self.n_levels)],
            top_limit=None,
            top_horizon_in_training=self.limit_top_level_in_training,
        )

    # ------------------------------------------------------------- hooks
    def _goal_levels(self) -> dict[str, GoalLevel]:
        return {f"level{i}": getattr(self, f"level{i}") for i in range(self.n_levels)}

    def _end_goal_chooser(self) -> EndGoalChooser:
        return RuleChoice(first_unreached)

    @property
    def _actuator_depth(self) -> int:
        return self.n_levels


#: HAC's own defaults, against which ``actuator_settings=`` is overridden only by arguments given
_SIGNATURE_DEFAULTS: dict[str, Any] = {
    name: parameter.default
    for name, parameter in inspect.signature(HAC.__init__).parameters.items()
    if parameter.default is not inspect.Parameter.empty
}


def _warn_on_unpublished_defaults(settings: ActuatorSettings, arguments: dict[str, Any]) -> None:
    """Warn where ``settings`` holds ``ActuatorSettings()``'s defaults (HRL-MG's) instead of HAC's published
    ones and no keyword argument (``arguments``, the constructor's) replaces them."""
    differing = {
        item.name: getattr(settings, item.name)
        for item in fields(ActuatorSettings)
        if item.name in _SIGNATURE_DEFAULTS
        and _SIGNATURE_DEFAULTS[item.name] != item.default
        and getattr(settings, item.name) == item.default
        and arguments.get(item.name) == _SIGNATURE_DEFAULTS[item.name]
    }
    if differing:
        shown = ", ".join(f"{name}={value!r}" for name, value in differing.items())
        warnings.warn(
            f"HAC's actuator_settings hold ActuatorSettings' own defaults (HRL-MG's) for {shown}, not HAC's "
            "published ones; build them from HAC.default_settings() (dataclasses.replace) to keep those, or "
            "pass these values as keyword arguments too where they are meant",
            UserWarning,
            stacklevel=3,
        )
