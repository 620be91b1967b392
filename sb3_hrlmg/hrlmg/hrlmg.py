"""HRL-MG: a DQN selector over a two-level goal-conditioned actuator, with the dynamic goal test."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_hrlmg.common.persistence import check_saved_algorithm
from sb3_hrlmg.hierarchy.actuator import PursuitEnd
from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm, same_goal_spec
from sb3_hrlmg.hierarchy.buffers import GoalSequenceBuffer, OptionOutcome, OptionReplayBuffer
from sb3_hrlmg.hierarchy.fast.dqn import dqn_training_job
from sb3_hrlmg.hierarchy.levels import GoalLevel, check_learning_rate, check_net_arch
from sb3_hrlmg.hierarchy.option_env import SelectorOptionEnv
from sb3_hrlmg.hierarchy.policies import EndGoalChooser, MaskedDQN, MaskedDQNPolicy
from sb3_hrlmg.hierarchy.selectors import REFERENCE_SELECTORS, RuleChoice
from sb3_hrlmg.hierarchy.settings import ActuatorSettings, is_integer, is_number
from sb3_hrlmg.hierarchy.training_threads import TrainingPhase
from sb3_hrlmg.hrlmg.policies import SelectorChoice


class LevelBuffers(NamedTuple):
    """The replay buffers of the three learners (``actuator_levels=2``)."""

    selector: OptionReplayBuffer
    upper: GoalSequenceBuffer
    bottom: GoalSequenceBuffer


class ThreeLevelBuffers(NamedTuple):
    """The replay buffers of the four learners (``actuator_levels=3``)."""

    selector: OptionReplayBuffer
    upper: GoalSequenceBuffer
    middle: GoalSequenceBuffer
    bottom: GoalSequenceBuffer


class HRLMG(HierarchicalAlgorithm):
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
        SB3's positional order ``HRLMG("MultiInputPolicy", env)`` works as well as ``HRLMG(env)``.
    :param actuator_levels: goal levels of the actuator: 2 (the paper's upper and bottom level) or 3
        (beyond the paper: a middle level between them, as in HAC's 3-level agents); the root of
        the default ``horizon``.
    :param option_attempts: subgoals the actuator's top level may propose per option; ``None``: ``horizon``.
    :param dynamic_goal_test: the paper's dynamic goal test (False: the ablation).
    :param selector: "dqn" (the learned selector) or a non-learning reference rule replacing it:
        "nearest" (nearest unreached goal) or "listed" (first unreached goal in listed order).
    :param selector_learning_rate: the selector's learning rate.
    :param selector_buffer_size: the selector's replay capacity, in options.
    :param selector_batch_size: the selector's minibatch size.
    :param selector_gradient_steps: selector updates after every training episode.
    :param selector_learning_starts: options stored before the selector trains.
    :param selector_gamma: the selector's discount per option.
    :param selector_step_gamma: a discount per primitive step instead (beyond the paper; ``None``: the
        paper's ``selector_gamma`` per option): an option of k steps is discounted by
        ``selector_step_gamma ** k`` (SMDP Q-learning), in (0, 1]. Why: with the paper's reward and a
        discount per option, every order of goals earns the same return when every option succeeds, so
        the learned selector has no reason to prefer a short order; per-step discounting values an
        order by the steps it takes.
    :param selector_target_update_interval: options between the selector's target-network copies.
    :param selector_exploration_fraction: share of training over which its epsilon decays.
    :param selector_exploration_initial_eps: its initial epsilon.
    :param selector_exploration_final_eps: its final epsilon.
    :param selector_net_arch: hidden layers of the selector's Q-network.
    :param actuator_from: path of a saved HRLMG model whose actuator (every goal level's networks and
        optimisers) this model starts from, with a fresh selector: an actuator does not depend on the
        number of goals, only the selector's input does, so a model trained on 2 goals can start a
        10-goal one. The goal spaces, tests, state space, ``actuator_levels``, ``horizon`` and network
        shapes must match (a clear ``ValueError`` says which does not). Beyond the paper.
    :param transfer_selector: with ``actuator_from``, copy the source's learned selector too (its Q-networks
        and optimiser), so the new model is the source on this environment: both must use the learned
        selector (``selector="dqn"``) over the same number of goals. Why: a model tested as built this way
        meets the same test episodes as the source's actuator under a fixed rule (``selector="nearest"``),
        a paired comparison of the selectors.
    :param actuator_settings: the actuator's settings as one object
        (:class:`~sb3_hrlmg.hierarchy.settings.ActuatorSettings`, which documents each field in full); the
        keyword arguments below that differ from their defaults replace its fields.
    :param horizon: H, the most actions per goal of every level below the top; ``None``: HAC's rule from the step limit.
    :param middle_horizon: with 3 levels, the middle level's H alone; ``None``: ``horizon``.
    :param learning_rate: Adam learning rate of every goal level, or an SB3 schedule.
    :param buffer_size: replay capacity of each goal level, in transitions.
    :param top_buffer_size: replay capacity of the top goal level; ``None``: ``buffer_size``.
    :param batch_size: minibatch size of the goal levels' updates; ``None``: the environment's default.
    :param gradient_steps: updates per goal level after every training episode; ``None``: the environment's default.
    :param max_updates_per_step: most updates per level per primitive step collected; ``None``: the default.
    :param learning_starts: primitive steps collected before any learner trains; ``None``: the environment's default.
    :param gamma: discount factor of the goal levels.
    :param tau: soft target-update coefficient of continuous levels (1.0: no target network).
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
    :param subgoal_penalty_rule: ``"missed"``: penalise every missed tested subgoal; ``"exhausted"``: only one
        the level below missed after all its ``horizon`` actions (HAC's published rule; see
        ``sb3_hrlmg.hierarchy.settings.ActuatorSettings``).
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
    :param her_ratio: share of the levels' samples relabelled with hindsight goals.
    :param goal_selection_strategy: "future", "final", "episode" or "hac" (HAC's hindsight goals).
    :param penalty_replay_weight: how often a penalty transition is sampled relative to any other, in (0, 1].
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
    :param _init_setup_model: build the networks at construction (False only for loading, which
        ignores ``actuator_from``).
    """

    bottom: GoalLevel
    middle: GoalLevel  # actuator_levels=3 only
    upper: GoalLevel

    def __init__(
        self,
        env: GymEnv | str | None = None,
        policy: str | type = "MultiInputPolicy",
        actuator_levels: int = 2,
        option_attempts: int | None = None,
        dynamic_goal_test: bool = True,
        selector: str = "dqn",
        selector_learning_rate: float = 1e-3,
        selector_buffer_size: int = 100_000,
        selector_batch_size: int = 256,
        selector_gradient_steps: int = 10,
        selector_learning_starts: int = 200,
        selector_gamma: float = 0.9,
        selector_step_gamma: float | None = None,
        selector_target_update_interval: int = 200,
        selector_exploration_fraction: float = 0.3,
        selector_exploration_initial_eps: float = 1.0,
        selector_exploration_final_eps: float = 0.05,
        selector_net_arch: tuple[int, ...] | list[int] = (64, 64),
        actuator_from: str | Path | None = None,
        transfer_selector: bool = False,
        *,
        actuator_settings: ActuatorSettings | None = None,
        horizon: int | None = None,
        middle_horizon: int | None = None,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 500_000,
        top_buffer_size: int | None = None,
        batch_size: int | None = None,
        gradient_steps: int | None = None,
        max_updates_per_step: float | None = None,
        learning_starts: int | None = None,
        gamma: float = 0.98,
        tau: float = 0.05,
        level_algorithm: str = "ddpg",
        net_arch: Sequence[int] = (64, 64, 64),
        random_action_prob: float = 0.3,
        action_noise_std: float = 0.2,
        action_l2: float = 0.0,
        subgoal_testing: bool = True,
        subgoal_test_rate: float = 0.3,
        subgoal_penalty: float | None = None,
        subgoal_penalty_rule: str = "missed",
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
        her_ratio: float = 0.8,
        goal_selection_strategy: str = "future",
        penalty_replay_weight: float = 1.0,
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
        if actuator_levels not in (2, 3):
            raise ValueError(f"actuator_levels must be 2 or 3, got {actuator_levels!r}")
        if transfer_selector and actuator_from is None:
            raise ValueError("transfer_selector=True needs actuator_from (the saved model whose selector to copy)")
        # set before the shared constructor, which reads the environment and builds the model with them
        self.actuator_levels = actuator_levels
        self.option_attempts = option_attempts
        self.dynamic_goal_test = dynamic_goal_test
        self.selector_rule = selector
        self.selector_learning_rate = selector_learning_rate
        self.selector_buffer_size = selector_buffer_size
        self.selector_batch_size = selector_batch_size
        self.selector_gradient_steps = selector_gradient_steps
        # the fraction of a selector update carried between phases that max_updates_per_step cut
        self._selector_update_credit = 0.0
        self.selector_learning_starts = selector_learning_starts
        self.selector_gamma = selector_gamma
        self.selector_step_gamma = selector_step_gamma
        self.selector_target_update_interval = selector_target_update_interval
        self.selector_exploration_fraction = selector_exploration_fraction
        self.selector_exploration_initial_eps = selector_exploration_initial_eps
        self.selector_exploration_final_eps = selector_exploration_final_eps
        # a list from a YAML config or a JSON zip: one immutable form (anything else fails its check)
        arch = selector_net_arch
        self.selector_net_arch = tuple(arch) if isinstance(arch, list | tuple) else arch
        self._relabelled_options = 0
        self._total_options = 0
        self._relabelled_upper_transitions = 0
        #: the saved model the actuator was transferred from (``actuator_from``), kept for the record
        self.actuator_source: str | None = None
        #: whether the selector came from ``actuator_source`` too (``transfer_selector``)
        self.transfer_selector = bool(transfer_selector)
        super().__init__(
            env,
            policy,
            actuator_settings=ActuatorSettings.from_arguments(settings_arguments, actuator_settings),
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
        if _init_setup_model and actuator_from is not None:
            self.transfer_actuator(actuator_from, include_selector=self.transfer_selector)

    # --------------------------------------------------------------- set-up
    def _check_arguments(self) -> None:
        if isinstance(getattr(self, "selector", None), str):
            # `HRLMG.load(path, selector="nearest")` sets the constructor's name as an attribute,
            # which the learned selector built below would silently replace
            self.selector_rule = self.selector  # type: ignore[assignment]
        if self.selector_rule != "dqn" and self.selector_rule not in REFERENCE_SELECTORS:
            raise ValueError(
                f"selector must be 'dqn' or one of {sorted(REFERENCE_SELECTORS)}, got {self.selector_rule!r}"
            )
        for name in ("selector_batch_size", "selector_buffer_size"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        attempts = self.option_attempts
        if attempts is not None and (not is_integer(attempts) or attempts < 1):
            raise ValueError(f"option_attempts must be an integer >= 1 or None (the horizon), got {attempts!r}")
        for name in ("selector_gradient_steps", "selector_learning_starts"):
            value = getattr(self, name)
            if not is_integer(value) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        if not isinstance(self.dynamic_goal_test, bool | np.bool_):
            raise ValueError(f"dynamic_goal_test must be True or False, got {self.dynamic_goal_test!r}")
        for name in ("selector_gamma", "selector_exploration_initial_eps", "selector_exploration_final_eps"):
            value = getattr(self, name)
            if not is_number(value) or not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
        fraction = self.selector_exploration_fraction
        if not is_number(fraction) or not 0.0 < fraction <= 1.0:
            # SB3's linear schedule divides by it
            raise ValueError(
                f"selector_exploration_fraction (the share of training over which epsilon decays) must be a "
                f"number in (0, 1], got {fraction!r}"
            )
        step_gamma = self.selector_step_gamma
        if step_gamma is not None and (
            isinstance(step_gamma, bool) or not isinstance(step_gamma, int | float) or not 0.0 < step_gamma <= 1.0
        ):
            raise ValueError(f"selector_step_gamma must be None or in (0, 1], got {step_gamma!r}")
        interval = self.selector_target_update_interval
        if isinstance(interval, bool) or not isinstance(interval, int | np.integer) or interval < 1:
            raise ValueError(
                f"selector_target_update_interval (options between target-network copies) must be an integer >= 1, "
                f"got {interval!r}"
            )
        check_learning_rate("selector_learning_rate", self.selector_learning_rate)
        check_net_arch("selector_net_arch", self.selector_net_arch)

    def _setup_model(self) -> None:
        self._prepare_setup()
        assert isinstance(self.observation_space, spaces.Dict)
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
            seed=None if self.seed is None else self.seed + 1,
        )
        top = self.actuator_levels - 1
        self._build_actuator(
            self.level_names,
            # seeds 2 (upper) and 3 (bottom) as before the middle level existed
            seed_offsets=[2 if index == top else 3 + index for index in range(self.actuator_levels)],
            top_limit=self.resolved_option_attempts,
            other_policies={"selector": self.selector.policy},
        )

    def transfer_actuator(self, path: str | Path, include_selector: bool = False) -> None:
        """Copy the actuator (weights and optimiser states of every goal level) of the HRLMG saved at
        ``path`` into this model; the selector is left as it is unless ``include_selector``
        (see ``actuator_from`` and ``transfer_selector``)."""
        check_saved_algorithm(
            HRLMG, path, purpose="actuator_from (transfer_actuator) copies the goal levels of a model saved by HRLMG"
        )
        source = HRLMG.load(path, device=self.device)
        if include_selector:
            self._check_selector_source(source, path)
        assert source.goal_spec is not None and self.goal_spec is not None
        horizon = source.actuator_settings.horizon
        checks = {
            "goal and subgoal spaces and tests (goal_spec)": same_goal_spec(source.goal_spec, self.goal_spec),
            "robot state space": source.observation_space["observation"] == self.observation_space["observation"],  # type: ignore[index]
            f"actuator_levels ({source.actuator_levels} there)": source.actuator_levels == self.actuator_levels,
            f"horizon ({horizon} there)": horizon == self.actuator_settings.horizon,
            f"middle_horizon ({source.actuator_settings.middle_horizon} there)": (
                source.actuator_settings.middle_horizon == self.actuator_settings.middle_horizon
            ),
        }
        differing = [name for name, same in checks.items() if not same]
        if differing:
            raise ValueError(
                f"cannot start from the actuator of {path}: its {', '.join(differing)} differ from this model's "
                f"(here: actuator_levels={self.actuator_levels}, horizon={self.actuator_settings.horizon}); pass the "
                "source's values, on an environment of the same family"
            )
        source_levels = source._goal_levels()
        for name, level in self._goal_levels().items():
            mine, theirs = level.model, source_levels[name].model
            try:
                mine.policy.load_state_dict(theirs.policy.state_dict())
            except RuntimeError as error:
                raise ValueError(
                    f"cannot start from the actuator of {path}: the networks of level '{name}' differ "
                    f"(net_arch, level_algorithm, bounded_critic or one_hot_cells): {error}"
                ) from error
            for owner in ["policy"] if level.discrete else ["actor", "critic"]:
                getattr(mine, owner).optimizer.load_state_dict(getattr(theirs, owner).optimizer.state_dict())
            level.refresh_inference()
        if include_selector:
            self.selector.policy.load_state_dict(source.selector.policy.state_dict())
            self.selector.policy.optimizer.load_state_dict(source.selector.policy.optimizer.state_dict())
        self.actuator_source = str(path)

    def _check_selector_source(self, source: HRLMG, path: str | Path) -> None:
        """Refuse to copy a selector that this model would not use, or one over another number of goals."""
        if source.selector_rule != "dqn" or self.selector_rule != "dqn":
            raise ValueError(
                f"transfer_selector copies a learned selector: the source {path} uses selector="
                f"{source.selector_rule!r} and this model selector={self.selector_rule!r}; both must be 'dqn'"
            )
        theirs, mine = source.selector.action_space.n, self.selector.action_space.n  # type: ignore[attr-defined]
        if theirs != mine:
            raise ValueError(
                f"transfer_selector needs the same number of goals: the source {path} selects among {theirs} "
                f"goals, this environment has {mine}"
            )

    @property
    def level_names(self) -> tuple[str, ...]:
        """The actuator's levels, bottom first: ``("bottom", "upper")``, or ``("bottom", "middle", "upper")``."""
        return ("bottom", "middle", "upper") if self.actuator_levels == 3 else ("bottom", "upper")

    @property
    def replay_buffer(self) -> LevelBuffers | ThreeLevelBuffers:  # type: ignore[override]
        """The learners' replay buffers, selector first, then the actuator's from the top down."""
        selector: OptionReplayBuffer = self.selector.replay_buffer  # type: ignore[assignment]
        if self.actuator_levels == 3:
            return ThreeLevelBuffers(selector, self.upper.buffer, self.middle.buffer, self.bottom.buffer)
        return LevelBuffers(selector, self.upper.buffer, self.bottom.buffer)

    @property
    def resolved_option_attempts(self) -> int:
        """``option_attempts``, or the horizon where it is ``None``."""
        horizon = self.actuator_settings.horizon
        assert horizon is not None, "resolved with the settings"
        return self.option_attempts if self.option_attempts is not None else horizon

    # --------------------------------------------------------------- training
    def _store_option(
        self,
        selector_obs: dict[str, np.ndarray],
        final_obs: dict[str, np.ndarray],
        outcome: OptionOutcome,
        terminated: bool | None = None,
    ) -> bool:
        """Store the selector's transition of an option and step its schedules; return whether it was relabelled.

        ``terminated`` (no bootstrap from ``final_obs``) defaults to ``outcome.mission_done``.
        """
        next_selector_obs = {key: np.array(value) for key, value in final_obs.items()}
        selector_buffer: OptionReplayBuffer = self.selector.replay_buffer  # type: ignore[assignment]
        _, relabelled = selector_buffer.add_option(
            selector_obs,
            next_selector_obs,
            outcome,
            outcome.mission_done if terminated is None else terminated,
            self.dynamic_goal_test,
        )
        self._step_selector_schedules()
        return relabelled

    def _step_selector_schedules(self) -> None:
        """Count one stored option for the selector: its exploration rate and target-network copies
        follow the options stored (SB3's ``DQN._on_step``)."""
        self.selector.num_timesteps += 1
        self.selector._current_progress_remaining = self._current_progress_remaining
        self.selector._on_step()

    def _on_option_end(
        self, option_obs: dict[str, np.ndarray], final_obs: dict[str, np.ndarray], end: PursuitEnd, terminated: bool
    ) -> None:
        # an episode also terminates on a failure (an Ant made with terminate_on_fall fell over)
        mission_done = terminated and bool(np.all(final_obs["reached"]))
        outcome = OptionOutcome(end.end_goal_index, end.newly_reached, end.first_reached, mission_done, end.steps)
        relabelled = self._store_option(option_obs, final_obs, outcome, terminated)
        self._total_options += 1
        self._relabelled_options += int(relabelled)
        self._relabelled_upper_transitions += end.relabelled_transitions

    def _collection_counter_values(self) -> dict[str, int]:
        return {
            "_total_options": self._total_options,
            "_relabelled_options": self._relabelled_options,
            "_relabelled_upper_transitions": self._relabelled_upper_transitions,
        }

    def _on_option_ingested(self, learner: str) -> None:
        self._step_selector_schedules()

    def _levels_in_training_order(self) -> Iterable[GoalLevel]:
        # the levels top first, as before the middle level existed
        return reversed(self.actuator.levels)

    def _add_training_jobs(self, phase: TrainingPhase, gradient_steps: int, batch_size: int) -> None:
        """A training phase's jobs: the goal levels' (top first), then the learned selector's, whose
        ``selector_gradient_steps`` follow the levels' share of their ``gradient_steps`` this phase."""
        super()._add_training_jobs(phase, gradient_steps, batch_size)
        selector_buffer = self.selector.replay_buffer
        assert selector_buffer is not None
        learned = self.selector_rule == "dqn"
        if (
            learned
            and self.selector_gradient_steps > 0
            and selector_buffer.size() >= max(self.selector_learning_starts, 1)
        ):
            # the levels' share of their gradient_steps this phase (1 unless max_updates_per_step cut it)
            credit = self._selector_update_credit + self.selector_gradient_steps * self._phase_update_share
            updates = int(credit)
            self._selector_update_credit = credit - updates
            if updates > 0:
                self.selector._current_progress_remaining = self._current_progress_remaining
                # set on every phase: a buffer loaded with load_replay_buffer is a new object
                selector_buffer.step_gamma = self.selector_step_gamma  # type: ignore[attr-defined]
                phase.add(dqn_training_job(self.selector, updates, self.selector_batch_size))

    # ------------------------------------------------------------- hooks
    def _goal_levels(self) -> dict[str, GoalLevel]:
        return {name: getattr(self, name) for name in self.level_names}

    def _other_learners(self) -> dict[str, OffPolicyAlgorithm]:
        return {"selector": self.selector}

    def _end_goal_chooser(self) -> EndGoalChooser:
        if self.selector_rule != "dqn":
            return RuleChoice(REFERENCE_SELECTORS[self.selector_rule])
        return SelectorChoice(self.selector)

    def _end_goal_count(self) -> int | None:
        # the learned selector's Q-network has one output per goal
        return int(self.selector.action_space.n) if self.selector_rule == "dqn" else None  # type: ignore[attr-defined]

    @property
    def _stop_on_new_goal(self) -> bool:
        return self.dynamic_goal_test

    @property
    def _actuator_depth(self) -> int:
        return self.actuator_levels

    def _record_logs(self) -> None:
        self.logger.record("rollout/options", self._total_options)
        self.logger.record("rollout/relabelled_options", self._relabelled_options)
        self.logger.record("rollout/relabelled_upper_transitions", self._relabelled_upper_transitions)
