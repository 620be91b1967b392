"""The actuator settings HRL-MG and HAC share: one typed, frozen object, checked and resolved once.

Both algorithms compose the same goal levels (:class:`~sb3_hrlmg.hierarchy.levels.GoalLevel`) into a
:class:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy`; :class:`ActuatorSettings` is everything that
configures them. Its constructor checks every value (an error names the field and what it accepts);
:meth:`ActuatorSettings.resolve` turns the ``None`` defaults that depend on the environment into
concrete values; :meth:`ActuatorSettings.level_config` and :meth:`ActuatorSettings.hierarchy` build
the components from the resolved settings. The algorithms take the fields as keyword arguments
(``HRLMG(env, horizon=10)``) or as one object (``HRLMG(env, actuator_settings=ActuatorSettings(...))``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import Schedule

from sb3_hrlmg.envs.core import GoalSpec
from sb3_hrlmg.hierarchy.actuator import PENALTY_RULES, GoalHierarchy
from sb3_hrlmg.hierarchy.buffers import GoalSelectionStrategy
from sb3_hrlmg.hierarchy.levels import REDRAW_NOISES, GoalLevel, LevelConfig, check_learning_rate, check_net_arch

#: settings that only apply to a grid world (an environment listing ``goal_spec.subgoal_cells``):
#: ``None`` turns them on exactly there
GRID_OPTIONS = (
    "discrete_subgoals",
    "one_hot_cells",
    "reachable_subgoals",
    "propose_reachable_goal",
    "avoid_repeated_subgoals",
)

#: the fields whose ``None`` :meth:`ActuatorSettings.resolve` replaces by a concrete value
RESOLVED_FIELDS = (
    "horizon",
    "buffer_size",
    "batch_size",
    "gradient_steps",
    "max_updates_per_step",
    "learning_starts",
    "subgoal_penalty",
    "critic_bound",
    "null_subgoal_redraws",
    "redraw_without_progress",
    "free_space_subgoals",
    "primitive_action_scale",
    "deterministic_action_scale",
    "terminate_on_fall",
    *GRID_OPTIONS,
)


def is_integer(value: object) -> bool:
    """Whether ``value`` is an integer a setting can take (not a bool, a float or a string)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def is_number(value: object) -> bool:
    """Whether ``value`` is a real number a setting can take (not a bool, a string or NaN)."""
    return isinstance(value, int | float | np.number) and not isinstance(value, bool) and not np.isnan(value)


#: the largest seed numpy's legacy seeding (SB3's ``set_random_seed``) takes
MAX_SEED = 2**32 - 1


def check_seed(seed: object, owner: str, headroom: int = 0) -> int | None:
    """``seed`` as an ``int`` (or ``None``), or a ValueError naming ``seed`` and the values it accepts.

    :param seed: ``None`` (unseeded) or an integer in ``[0, MAX_SEED - headroom]``; numpy integers are
        accepted (and returned as ``int``: SB3's seeding refuses them), booleans, floats and strings not.
    :param owner: who takes the seed, for the message (e.g. "HRLMG").
    :param headroom: the largest offset ``owner`` adds to the seed for its parts (levels, learners,
        actors), each of which must stay a seed numpy takes.
    """
    largest = MAX_SEED - headroom
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed <= largest:
        raise ValueError(f"{owner}: seed must be None or an integer in [0, {largest}], got {seed!r}")
    return int(seed)


@dataclass(frozen=True)
class ActuatorSettings:
    """The settings of a goal hierarchy's levels (HRL-MG's actuator, HAC's levels).

    :param horizon: H, the most actions per goal of every goal level below the top (primitive
        actions at the bottom, subgoals above); ``None``: HAC's rule ``ceil(L ** (1 / levels))``, with
        L the environment's step limit per goal and ``levels`` the goal levels below the end goal
        (``actuator_levels`` of HRL-MG, ``n_levels`` of HAC): 23 for the Ant reacher's 500 with 2
        levels, 8 with 3, 27 for four rooms' 700.
    :param middle_horizon: with three goal levels, H of the middle one alone (its most subgoals per goal),
        the bottom keeping ``horizon`` primitive actions per goal (beyond HAC, whose levels share one H):
        a bottom level that learns to walk with the 2-level horizon under a middle level of a few long
        hops. ``None``: ``horizon``. Where ``subgoal_penalty`` and ``critic_bound`` are ``None`` they
        follow the longer of the two (the levels share them).
    :param learning_rate: Adam learning rate of every goal level, or an SB3 schedule.
    :param buffer_size: replay capacity of each goal level, in transitions; ``None``: the
        environment's value in ``sb3_hrlmg.defaults`` (HAC's published memory on the Ant tasks).
    :param top_buffer_size: replay capacity of the top goal level, in transitions; ``None``: the
        environment's value in ``sb3_hrlmg.defaults`` where ``buffer_size`` is the environment's too
        (``None``), else ``buffer_size``. HAC's top level kept about
        its last 500 episodes (about 12,500 of these transitions per goal on the Ant reacher, 15,000 in
        four rooms), so its early penalties and hindsight goals, recorded while the level below could
        not walk, leave its memory.
    :param batch_size: minibatch size of the goal levels' updates; ``None``: the environment's value in
        ``sb3_hrlmg.defaults`` (1024, HAC's, where none is listed; 256 for HRL-MG on the maze).
    :param gradient_steps: updates per goal level after every training episode; ``None``: the
        environment's value in ``sb3_hrlmg.defaults`` (40, HAC's; 80 for HRL-MG on the 2-goal Ant
        reacher's twice longer episodes).
    :param max_updates_per_step: at most this many updates per goal level per primitive step
        collected (counted over all environments), a positive number or ``math.inf`` (no cap): a training
        phase runs ``gradient_steps`` updates, or fewer where the steps collected since the last phase
        allow fewer (the fraction carried to the next phase, the surplus of a capped phase dropped; each
        phase counts its own environment's steps, so an episode of ``n`` environments gets what it would on one). Why:
        ``gradient_steps`` counts per episode, so once a policy is good and its episodes are short the
        updates per step, and the cost per step, grow with the success (the maze's 20-step episodes
        of a converged run cost 40 updates each). Long episodes keep ``gradient_steps`` exactly. HRL-MG's
        selector follows the same share of its ``selector_gradient_steps``. ``None``: the environment's
        value in ``sb3_hrlmg.defaults`` (0.1 for HRL-MG on the maze), ``math.inf`` where none is listed; a
        model saved before the setting existed loads with ``math.inf``, as it was trained.
    :param learning_starts: primitive steps collected before any learner trains; ``None``: the
        environment's value in ``sb3_hrlmg.defaults`` (HRL-MG: 25,000 on the Ant reacher; HAC: 12,500 per
        goal there; 5,000 where none is listed).
    :param gamma: discount factor of the goal levels.
    :param tau: soft target-update coefficient of continuous levels (1.0: HAC's "no target
        network"); a DQN level (the maze) copies its network to its target after every training phase.
    :param level_algorithm: "ddpg" or "td3" for continuous levels (a bottom level over discrete
        actions, the maze's, is always DQN).
    :param net_arch: hidden layers of every goal level's networks (HAC: 3 x 64).
    :param random_action_prob: share of uniformly random actions of the exploring levels.
    :param action_noise_std: Gaussian exploration noise, as a fraction of each action half-range.
    :param action_l2: weight of the bottom level's mean squared primitive action (in its actor's
        ``[-1, 1]`` units) added to that level's actor loss, as the DDPG of OpenAI's HER baselines does
        (weight 1.0 there) against saturated, bang-bang torques; 0 (the paper's and HAC's DDPG) leaves
        SB3's loss. Continuous primitive actions only (not the maze's DQN bottom level).
    :param subgoal_testing: enable HAC's subgoal testing.
    :param subgoal_test_rate: probability that a proposed subgoal is tested (pursued without noise).
    :param subgoal_penalty: reward of a missed tested subgoal; ``None``: ``-horizon``.
    :param subgoal_penalty_rule: when a tested subgoal the level below missed is penalised: ``"missed"``
        (HRL-MG's default: whatever ended the level below's attempt, also the end goal reached first or the
        episode's end) or ``"exhausted"`` (HAC's published rule: only when the level below used all its
        ``horizon`` actions without reaching it; HAC's default; docs/hac_audit.md, item 9). Under
        ``"missed"`` the action that reaches the end goal while a tested subgoal is still unmet is stored
        both as a success and as a penalty. A model saved before the setting existed loads with ``"missed"``.
    :param hindsight_action: store the achieved subgoal as a level's action when the level below
        missed the proposed one.
    :param bounded_critic: bound the critics to ``[-critic_bound, 0]``.
    :param critic_bound: the bound; ``None``: ``horizon`` (HAC's choice).
    :param critic_bound_mode: ``"target"``: clip the target critic, so TD targets stay in the bound
        while the online critic is linear (default); ``"sigmoid"``: HAC's squashed critic output, whose
        saturated optimistic end can trap an actor (see ``sb3_hrlmg.hierarchy.policies``).
    :param discrete_subgoals: levels above the bottom pick subgoals among the environment's
        ``goal_spec.subgoal_cells`` with a DQN (a grid world: the maze's free cells) instead of a
        DDPG over the subgoal box; ``None``: whenever the environment lists such cells.
    :param one_hot_cells: on a grid world, feed the levels' networks one-hot cell coordinates of the
        state and goal instead of the raw numbers (``sb3_hrlmg.hierarchy.fast.encoding``); ``None``: whenever
        the environment lists subgoal cells.
    :param reachable_subgoals: with ``discrete_subgoals``, a level over subgoal cells proposes
        greedily only cells the level below values as reachable within its H actions (its Q-value at
        least that of a goal reached on the H-th action); exploratory proposals still range over all
        cells. Without it a deterministic hierarchy can wait out the episode: the upper level keeps
        proposing a far cell, the bottom level, with equal Q-values for every action there, keeps
        walking into a wall. ``None``: whenever subgoals are discrete.
    :param propose_reachable_goal: with ``reachable_subgoals``, a level over subgoal cells whose goal
        is a cell the level below values as reachable proposes that goal in its greedy choices (beyond
        the paper; its random exploratory proposals are unchanged). Why: proposing the goal ends the
        pursuit on the next attempt, the best action there is, but the level's network must learn to
        rank it above hundreds of cells whose values differ by less than its errors; on the m = 10
        room the trained upper level proposed the goal in 31% of its greedy choices where it lay
        within 15 steps, and its failed test episodes ended in a cycle of a few cells
        (the results page, ablation M5). ``None``: whenever ``reachable_subgoals`` is on; a model
        saved before the setting existed loads with False, as it was trained.
    :param avoid_repeated_subgoals: with ``reachable_subgoals``, in prediction a level over subgoal
        cells never proposes a cell it already proposed, or stood on when it proposed, in its current
        attempt, while a reachable cell it has not is left (beyond the paper; a test-time rule, training
        is unchanged). Why: far from its goal a trained upper level's values are flat, and its
        deterministic argmax cycles between two or three cells to the step limit; on the perfect
        m = 5 maze that was 3 in 4 of the failed test episodes, and two trained models went from 0.58
        to 0.86 and from 0.36 to 0.71 on 100 test episodes with the rule (the results page,
        ablation M6). ``None``: whenever ``reachable_subgoals`` is on; a model saved before the setting existed
        loads with False.
    :param null_subgoal_redraws: a level over a continuous subgoal space never keeps a proposal that
        the level below has already achieved where it stands (the subgoal test passes before it
        acts): such a proposal ends the attempt after one primitive action without progress, and a
        deterministic hierarchy that proposes it again from the same still state never moves
        (the continuous counterpart of the rule that keeps a maze level from proposing its own
        cell). It is drawn again up to this many times with the level's exploration (a uniform
        action with ``random_action_prob``, else the policy plus its Gaussian noise); the last draw
        is kept. 0: the paper's and HAC's behaviour, the proposal is kept. ``None``: the algorithm's
        value in ``sb3_hrlmg.defaults`` (HRL-MG 10, HAC 0, the baseline as published; 0 where none is
        listed). A model
        saved before this setting existed loads with 0, as it was trained.
    :param null_subgoal_redraw_noise: how a null proposal is drawn again: ``"exploration"`` (the
        level's exploration: uniform over the subgoal box with ``random_action_prob``, else Gaussian)
        or ``"gaussian"`` (the policy's proposal plus the Gaussian noise only, no uniform subgoals;
        on the published Ant model it changed neither success nor falls, the results page, ablation A5).
    :param redraw_without_progress: with ``null_subgoal_redraws`` > 0, a level whose child is still
        where it was (within the child's goal test) when the level last proposed draws its next
        proposal again, as a null proposal is (beyond the paper): the second deadlock of a deterministic
        hierarchy, where the bottom level stands still under a subgoal 0.5-1.3 away and the upper level,
        from the unchanged state, proposes it again (the results page, ablation A3). False: the
        proposal is kept.
        ``None``: the environment's value in ``sb3_hrlmg.defaults`` (HRL-MG on the Ant reacher True;
        False where none is listed); a model saved before the setting existed loads with False.
    :param free_space_subgoals: a level over a continuous subgoal space gives the level below the point of
        the environment's free space (``goal_spec.subgoal_free_space``: the Gymnasium-Robotics mazes' free
        cells) nearest to its proposal, in training and prediction (beyond the paper): on the point maze
        10-20% of the upper level's proposals lay inside walls, where no subgoal can be reached and only a
        tested one is penalised. Measured on the 2-level point maze (one seed each, 100 test episodes): 0.85
        with 1 goal and 0.90 with 2, against 0.90 and 0.89-0.94 without; its failures are loops, not walls
        (the results page, the robotics mazes), so no environment lists it. ``None``: the environment's value
        in ``sb3_hrlmg.defaults`` (False where none is listed); True needs a ``subgoal_free_space``.
    :param subgoal_search: in prediction, a level over a continuous subgoal space (above a continuous
        level) weighs its proposal against this many candidates near the subgoal the level below has
        achieved and near the proposal, and proposes, of those the level below values as reachable within
        its H actions, the one its own critic values highest (beyond the paper; a test-time rule, training
        is unchanged; see ``GoalHierarchy(subgoal_search=...)``). The continuous counterpart of
        ``reachable_subgoals``, against the loops and the wall crossings of a deterministic upper level on
        the Gymnasium-Robotics mazes. Measured on final models of both mazes: no gain (the results page, the
        robotics mazes), so it stays off. 0: off; a model saved before the setting existed loads with 0.
    :param primitive_action_scale: the bottom level acts in the environment's action box shrunk about
        its centre by this factor, in (0, 1] (beyond the paper; 1: the whole box). On the Ant, gentler
        torques than the motors allow: the deterministic policies of three Ant runs fell over in 15-19%
        of their test episodes, and 2-6% with their torques scaled by 0.8 at test time
        (``python -m sb3_hrlmg.diagnose falls proxy``; the results page, ablations A6 and A2). The
        Gymnasium-Robotics ant (gear 150) falls over under uniformly random torques in 98% of 500-step
        episodes at the whole range, 20% at half (``benchmarks/ant_falls.py``). ``None``: the environment's
        value in ``sb3_hrlmg.defaults`` (HRL-MG on the ``sb3_hrlmg/AntMaze_*`` ids 0.5; 1.0 where none is
        listed).
    :param deterministic_action_scale: in prediction with ``deterministic=True`` (the protocol's test
        episodes), a continuous bottom level scales its actions about the action box's centre by this
        factor, in (0, 1] (beyond the paper; training is unchanged). Why: in training the bottom level
        executes the policy's action only with its noise, and a uniform action in
        ``random_action_prob`` of the steps, so on average about ``1 - random_action_prob`` of it;
        the deterministic policy's full actions are stronger than anything it was trained under. On
        the Ant the final models of three runs fell over in 15-27% of their test episodes at 1.0
        and 3-9% at 0.8 (``python -m sb3_hrlmg.diagnose falls proxy``; the results page, ablations A2 and
        A3). 1: the policy's actions.
        ``None``: the environment's value in ``sb3_hrlmg.defaults`` (HRL-MG on the Ant reacher 0.8, on
        four rooms 0.6; 1.0 where none is listed); a model saved before the setting existed loads with 1.0.
    :param terminate_on_fall: training episodes end, as failures, on the step the robot falls over
        (beyond the paper): ``learn`` switches its environments so through
        ``env_method("set_terminate_on_fall", True)`` (the package's Ant tasks), and the hierarchy
        stores the fall as a penalty transition (``GoalHierarchy.observe``) instead of hundreds of steps
        of a fallen ant whose hindsight goals look reachable. Evaluation environments are not touched,
        and False leaves a training environment as it was made. HAC on the Ant reacher trained so: 0.96 /
        0.80 at 1M steps against 0.82 / 0.80, test falls 0-2% against 4-36% (the results page, ablation R1).
        ``None``: the environment's value in ``sb3_hrlmg.defaults`` (False where none is listed); a model
        saved before the setting existed loads with False.
    :param her_ratio: share of the levels' samples relabelled with hindsight goals.
    :param goal_selection_strategy: "future", "final", "episode" or "hac" (HAC's two hindsight copies of
        every transition, half each: the attempt's final achieved goal and one drawn from the whole
        attempt; see :class:`~sb3_hrlmg.hierarchy.buffers.GoalSelectionStrategy`).
    :param penalty_replay_weight: how often the levels sample a penalty transition (a missed tested
        subgoal, a fall), relative to any other, in (0, 1]. HAC stores every other transition three
        times (its goal and two hindsight goals) and a penalty once: ``her_ratio=2/3``,
        ``goal_selection_strategy="hac"`` and ``penalty_replay_weight=1/3`` replay HAC's mix.
    :param hindsight_across_subgoals: the levels below the top draw their "future" hindsight goals
        from their next H transitions across the subgoals of one option, not from the transitions
        of one subgoal only (beyond the paper; see
        :class:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy`).
    :param torch_num_threads: torch intra-op threads used while learning (small networks are
        fastest on one thread, which leaves the other core to the simulation); ``None`` leaves it.
    """

    horizon: int | None = None
    middle_horizon: int | None = None
    learning_rate: float | Schedule = 1e-3
    buffer_size: int | None = 500_000
    top_buffer_size: int | None = None
    batch_size: int | None = None
    gradient_steps: int | None = None
    max_updates_per_step: float | None = None
    learning_starts: int | None = None
    gamma: float = 0.98
    tau: float = 0.05
    level_algorithm: str = "ddpg"
    net_arch: Sequence[int] = (64, 64, 64)
    random_action_prob: float = 0.3
    action_noise_std: float = 0.2
    action_l2: float = 0.0
    subgoal_testing: bool = True
    subgoal_test_rate: float = 0.3
    subgoal_penalty: float | None = None
    subgoal_penalty_rule: str = "missed"
    hindsight_action: bool = True
    bounded_critic: bool = True
    critic_bound: float | None = None
    critic_bound_mode: str = "target"
    discrete_subgoals: bool | None = None
    one_hot_cells: bool | None = None
    reachable_subgoals: bool | None = None
    propose_reachable_goal: bool | None = None
    avoid_repeated_subgoals: bool | None = None
    null_subgoal_redraws: int | None = None
    null_subgoal_redraw_noise: str = "exploration"
    redraw_without_progress: bool | None = None
    free_space_subgoals: bool | None = None
    subgoal_search: int = 0
    primitive_action_scale: float | None = None
    deterministic_action_scale: float | None = None
    terminate_on_fall: bool | None = None
    her_ratio: float = 0.8
    goal_selection_strategy: str = "future"
    penalty_replay_weight: float = 1.0
    hindsight_across_subgoals: bool = False
    torch_num_threads: int | None = 1

    def __post_init__(self) -> None:
        for name in GRID_OPTIONS:
            choice = getattr(self, name)
            if choice is not None and not isinstance(choice, bool | np.bool_):
                raise ValueError(f"{name} must be None, True or False, got {choice!r}")
        if self.reachable_subgoals and self.discrete_subgoals is False:
            raise ValueError("reachable_subgoals=True needs discrete_subgoals (None or True): it restricts their cells")
        if self.avoid_repeated_subgoals and self.reachable_subgoals is False:
            raise ValueError(
                "avoid_repeated_subgoals=True needs reachable_subgoals (None or True): it narrows the cells that "
                "test passes"
            )
        if self.propose_reachable_goal and self.reachable_subgoals is False:
            raise ValueError(
                "propose_reachable_goal=True needs reachable_subgoals (None or True): it proposes a goal that "
                "test passes"
            )
        for name in ("horizon", "middle_horizon", "batch_size", "buffer_size", "top_buffer_size"):
            value = getattr(self, name)
            if value is None:
                continue
            if not is_integer(value) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("gradient_steps", "learning_starts"):
            value = getattr(self, name)
            if value is not None and (not is_integer(value) or value < 0):
                raise ValueError(f"{name} must be an integer >= 0 or None (the environment's default), got {value!r}")
        for name in ("subgoal_testing", "hindsight_action", "bounded_critic"):
            if not isinstance(getattr(self, name), bool | np.bool_):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        cap = self.max_updates_per_step
        if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int | float | np.number) or not cap > 0):
            raise ValueError(f"max_updates_per_step must be a number > 0 (math.inf: no cap) or None, got {cap!r}")
        redraws = self.null_subgoal_redraws
        if redraws is not None and (not is_integer(redraws) or redraws < 0):
            raise ValueError(
                f"null_subgoal_redraws must be an integer >= 0 (0: keep every proposal) or None, got {redraws!r}"
            )
        if self.subgoal_penalty_rule not in PENALTY_RULES:
            raise ValueError(f"subgoal_penalty_rule must be one of {PENALTY_RULES}, got {self.subgoal_penalty_rule!r}")
        if self.null_subgoal_redraw_noise not in REDRAW_NOISES:
            raise ValueError(
                f"null_subgoal_redraw_noise must be one of {REDRAW_NOISES}, got {self.null_subgoal_redraw_noise!r}"
            )
        if self.redraw_without_progress is not None and not isinstance(self.redraw_without_progress, bool | np.bool_):
            raise ValueError(
                f"redraw_without_progress must be None, True or False, got {self.redraw_without_progress!r}"
            )
        if self.free_space_subgoals is not None and not isinstance(self.free_space_subgoals, bool | np.bool_):
            raise ValueError(f"free_space_subgoals must be None, True or False, got {self.free_space_subgoals!r}")
        search = self.subgoal_search
        if not is_integer(search) or search < 0:
            raise ValueError(f"subgoal_search must be an integer >= 0 (0: off), got {search!r}")
        if not isinstance(self.hindsight_across_subgoals, bool | np.bool_):
            raise ValueError(f"hindsight_across_subgoals must be True or False, got {self.hindsight_across_subgoals!r}")
        if self.terminate_on_fall is not None and not isinstance(self.terminate_on_fall, bool | np.bool_):
            raise ValueError(f"terminate_on_fall must be None, True or False, got {self.terminate_on_fall!r}")
        for name in ("primitive_action_scale", "deterministic_action_scale"):
            scale = getattr(self, name)
            if scale is None:
                continue
            if isinstance(scale, bool) or not isinstance(scale, int | float | np.number) or not 0.0 < scale <= 1.0:
                raise ValueError(f"{name} must be a number in (0, 1], got {scale!r}")
        check_learning_rate("learning_rate", self.learning_rate)
        check_net_arch("net_arch", self.net_arch)
        # a list from a YAML config or a JSON zip: one hashable, immutable form
        object.__setattr__(self, "net_arch", tuple(self.net_arch))
        penalty = self.subgoal_penalty
        if penalty is not None and (isinstance(penalty, bool) or not np.isfinite(penalty) or penalty > 0):
            raise ValueError(
                f"subgoal_penalty (the reward of a missed tested subgoal) must be a finite number <= 0, or None "
                f"for -horizon; got {penalty!r}"
            )
        bound = self.critic_bound
        if bound is not None and (isinstance(bound, bool) or not np.isfinite(bound) or bound <= 0):
            raise ValueError(f"critic_bound must be a finite number > 0, or None for horizon; got {bound!r}")
        for name in ("subgoal_test_rate", "action_noise_std", "random_action_prob", "her_ratio", "gamma", "tau"):
            value = getattr(self, name)
            if not is_number(value) or not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
        if not is_number(self.action_l2) or not 0.0 <= self.action_l2 < np.inf:
            raise ValueError(f"action_l2 must be a finite number >= 0, got {self.action_l2!r}")
        if self.critic_bound_mode not in ("target", "sigmoid"):
            raise ValueError(f"critic_bound_mode must be 'target' or 'sigmoid', got {self.critic_bound_mode!r}")
        if self.level_algorithm not in ("ddpg", "td3"):
            raise ValueError(f"level_algorithm must be 'ddpg' or 'td3', got {self.level_algorithm!r}")
        strategies = [strategy.value for strategy in GoalSelectionStrategy]
        if self.goal_selection_strategy not in strategies:
            raise ValueError(
                f"goal_selection_strategy must be one of {strategies}, got {self.goal_selection_strategy!r}"
            )
        weight = self.penalty_replay_weight
        if not is_number(weight) or not 0.0 < weight <= 1.0:
            raise ValueError(f"penalty_replay_weight must be a number in (0, 1], got {weight!r}")
        if self.hindsight_across_subgoals and self.goal_selection_strategy != "future":
            raise ValueError(
                "hindsight_across_subgoals=True draws 'future' hindsight goals across subgoals: it needs "
                f"goal_selection_strategy='future', got {self.goal_selection_strategy!r}"
            )
        threads = self.torch_num_threads
        if threads is not None and (not is_integer(threads) or threads < 1):
            raise ValueError(f"torch_num_threads must be an integer >= 1, or None to leave torch's; got {threads!r}")

    # ------------------------------------------------------------ building
    @classmethod
    def from_keywords(
        cls, keywords: Mapping[str, Any], base: ActuatorSettings | None = None, owner: str = "ActuatorSettings"
    ) -> ActuatorSettings:
        """``base`` (default: the defaults) with the fields named in ``keywords`` replaced.

        :param keywords: field values, as an algorithm's constructor or ``load`` receives them.
        :param owner: who received them, for the error message.
        :raises TypeError: naming a keyword that is no field, and listing the fields.
        """
        known = [item.name for item in fields(cls)]
        unknown = sorted(set(keywords) - set(known))
        if unknown:
            raise TypeError(
                f"{owner}() got unexpected keyword argument(s) {unknown}: besides its own arguments it takes the "
                f"actuator settings {known} (sb3_hrlmg.hierarchy.settings.ActuatorSettings)"
            )
        return replace(base if base is not None else cls(), **keywords)

    @classmethod
    def from_arguments(
        cls,
        arguments: Mapping[str, Any],
        base: ActuatorSettings | None = None,
        signature_defaults: Mapping[str, Any] | None = None,
    ) -> ActuatorSettings:
        """The settings an algorithm's constructor was given: its arguments named after the fields.

        Without ``base``, the fields are the arguments. With ``base`` (``actuator_settings=``), an
        argument replaces its field only where it differs from its default, so
        ``HRLMG(env, actuator_settings=settings, horizon=10)`` is ``settings`` with ``horizon=10``;
        to set a field of ``base`` back to its default use ``dataclasses.replace``.

        :param arguments: the constructor's arguments by name (other names are ignored).
        :param signature_defaults: the constructor's own defaults where they differ from the fields'
            (HAC's published ones); ``None``: the fields' defaults.
        """
        given = {item.name: arguments[item.name] for item in fields(cls) if item.name in arguments}
        if base is None:
            return cls(**given)
        defaults = {**_DEFAULTS, **(signature_defaults or {})}
        changed = {name: value for name, value in given.items() if not _same_value(value, defaults[name])}
        return replace(base, **changed) if changed else base

    def with_policy_kwargs(self, policy_kwargs: Mapping[str, Any] | None, owner: str) -> ActuatorSettings:
        """These settings with SB3's ``policy_kwargs=dict(net_arch=...)`` applied, as TD3/DDPG read it.

        ``net_arch`` (a list, or ``dict(pi=..., qf=...)`` with the same layers for both) becomes the
        levels' ``net_arch``; any other key has no counterpart here and is refused, as is a
        ``net_arch`` that differs from one given as a setting.

        :param owner: the algorithm's name, for the messages.
        """
        if not policy_kwargs:
            return self
        other = sorted(set(policy_kwargs) - {"net_arch"})
        if other:
            raise ValueError(
                f"{owner} reads only net_arch from policy_kwargs (every goal level's hidden layers); {other} "
                "have no counterpart: set the settings of its docstring instead (learning_rate, gamma, tau, ...)"
            )
        arch = policy_kwargs["net_arch"]
        if isinstance(arch, Mapping):
            actor, critic = arch.get("pi"), arch.get("qf")
            if actor is None or critic is None or list(actor) != list(critic):
                raise ValueError(
                    f"{owner} gives every level one net_arch for its actor and its critic: policy_kwargs net_arch "
                    f"{dict(arch)} needs pi == qf (or pass a list)"
                )
            arch = actor
        if not isinstance(arch, Sequence) or isinstance(arch, str):
            raise ValueError(f"policy_kwargs net_arch must be a list of layer sizes, got {arch!r}")
        if tuple(self.net_arch) not in (tuple(arch), _DEFAULTS["net_arch"]):
            raise ValueError(
                f"{owner} got net_arch={list(self.net_arch)} and policy_kwargs=dict(net_arch={list(arch)}): pass one"
            )
        return replace(self, net_arch=tuple(arch))

    def as_dict(self) -> dict[str, Any]:
        """The fields by name (the values themselves, not copies)."""
        return {item.name: getattr(self, item.name) for item in fields(self)}

    # ---------------------------------------------------------- resolution
    @property
    def is_resolved(self) -> bool:
        """Whether every environment-dependent ``None`` has been replaced (see :meth:`resolve`)."""
        return all(getattr(self, name) is not None for name in RESOLVED_FIELDS)

    def resolve(
        self,
        goal_spec: GoalSpec,
        steps_per_goal: float | None,
        depth: int,
        defaults: Mapping[str, Any] | None = None,
    ) -> ActuatorSettings:
        """These settings with every ``None`` of :data:`RESOLVED_FIELDS` replaced by its value here.

        A value already set is kept, so resolving resolved settings changes nothing.

        :param goal_spec: the environment's goal contract (its ``subgoal_cells`` decide the grid options).
        :param steps_per_goal: the episodes' step limit per desired goal (the default horizon's L);
            ``None`` when no environment is at hand (then ``horizon`` must be set).
        :param depth: the goal levels below the end goal that share that step limit.
        :param defaults: per-environment values of fields left at ``None``
            (``sb3_hrlmg.defaults.environment_defaults``).
        :raises ValueError: for a grid option set to True on an environment without subgoal cells, a
            ``None`` that cannot be resolved, or ``redraw_without_progress`` without redraws.
        """
        has_cells = goal_spec.subgoal_cells is not None
        for name in GRID_OPTIONS:
            if getattr(self, name) and not has_cells:
                raise ValueError(
                    f"{name}=True needs an environment whose goal_spec lists subgoal_cells (a grid world "
                    "such as Maze2DMultiGoal-v0); use None or False here"
                )
        if self.free_space_subgoals and goal_spec.subgoal_free_space is None:
            raise ValueError(
                "free_space_subgoals=True needs an environment whose goal_spec has a subgoal_free_space (the "
                "Gymnasium-Robotics mazes' sb3_hrlmg/PointMaze_* and sb3_hrlmg/AntMaze_* ids); use None or False"
            )
        known = {item.name for item in fields(self)}
        unknown = sorted(set(defaults or {}) - known)
        if unknown:
            raise ValueError(f"the environment defaults name {unknown}, which are no actuator settings")
        given = {name: value for name, value in (defaults or {}).items() if getattr(self, name) is None}
        if self.buffer_size is not None:
            # a capacity given for the levels is the top level's too, unless that is given as well
            given.pop("top_buffer_size", None)
        settings = replace(self, **given) if given else self
        if settings.middle_horizon is not None and depth != 3:
            raise ValueError(
                f"middle_horizon (the middle level's H) needs three goal levels (actuator_levels=3, n_levels=3), "
                f"got {depth}; use None here"
            )
        horizon = settings.horizon
        if horizon is None:
            if steps_per_goal is None:
                raise ValueError(
                    "horizon=None is read from the environment's step limit: give an environment or a horizon"
                )
            # HAC's rule: H ** depth covers the step limit per goal (the tolerance keeps 8 ** 3 = 512 at 8)
            horizon = max(2, math.ceil(steps_per_goal ** (1.0 / depth) - 1e-9))
        if settings.max_updates_per_step is None:
            settings = replace(settings, max_updates_per_step=math.inf)
        for name in ("batch_size", "gradient_steps", "learning_starts", "buffer_size"):
            if getattr(settings, name) is None:
                raise ValueError(f"{name}=None has no environment default (sb3_hrlmg.defaults): give a value")
        if settings.top_buffer_size is None:  # resolved to a number, so that a saved model keeps it
            settings = replace(settings, top_buffer_size=settings.buffer_size)
        redraws = settings.null_subgoal_redraws
        if settings.redraw_without_progress and not redraws:
            # the rule only marks proposals for a redraw; with no redraws allowed it would change nothing
            raise ValueError(
                "redraw_without_progress=True needs null_subgoal_redraws >= 1 (the redraws it triggers), got "
                f"null_subgoal_redraws={redraws!r}"
            )
        discrete = has_cells if settings.discrete_subgoals is None else bool(settings.discrete_subgoals)
        reachable = has_cells if settings.reachable_subgoals is None else bool(settings.reachable_subgoals)
        penalty, bound = settings.subgoal_penalty, settings.critic_bound
        # the levels share one penalty and bound: the longest H's, so that no level's values are cut
        longest = max(horizon, settings.middle_horizon or horizon)
        return replace(
            settings,
            horizon=horizon,
            subgoal_penalty=penalty if penalty is not None else -float(longest),
            critic_bound=float(bound if bound is not None else longest),
            discrete_subgoals=discrete,
            one_hot_cells=has_cells if settings.one_hot_cells is None else bool(settings.one_hot_cells),
            reachable_subgoals=reachable and discrete,
            propose_reachable_goal=reachable and discrete and settings.propose_reachable_goal is not False,
            avoid_repeated_subgoals=reachable and discrete and settings.avoid_repeated_subgoals is not False,
            # without a listed default, every proposal is kept and the policy's actions are taken
            # as they are (the paper's behaviour)
            null_subgoal_redraws=redraws if redraws is not None else 0,
            redraw_without_progress=bool(settings.redraw_without_progress),
            # a listed default needs the environment's free space too; without one the setting means nothing
            free_space_subgoals=bool(settings.free_space_subgoals) and goal_spec.subgoal_free_space is not None,
            primitive_action_scale=(
                1.0 if settings.primitive_action_scale is None else float(settings.primitive_action_scale)
            ),
            deterministic_action_scale=(
                1.0 if settings.deterministic_action_scale is None else float(settings.deterministic_action_scale)
            ),
            terminate_on_fall=bool(settings.terminate_on_fall),
        )

    # ---------------------------------------------------------- components
    def _resolved(self) -> tuple[int, float, float]:
        """``(horizon, subgoal_penalty, critic_bound)``, refusing unresolved settings."""
        if self.horizon is None or self.subgoal_penalty is None or self.critic_bound is None:
            raise ValueError("these settings are not resolved yet: call resolve() against the environment first")
        return self.horizon, self.subgoal_penalty, self.critic_bound

    def level_config(self, algorithm: str, top: bool = False, bottom: bool = False) -> LevelConfig:
        """The configuration of one goal level learning with ``algorithm`` ("ddpg", "td3" or "dqn"),
        the top goal level or one below it, the bottom level (``action_l2``'s) or one above it."""
        _, _, critic_bound = self._resolved()
        assert self.buffer_size is not None, "resolve() gives buffer_size a value"
        return LevelConfig(
            algorithm=algorithm,
            learning_rate=self.learning_rate,
            buffer_size=self.top_buffer_size if top and self.top_buffer_size is not None else self.buffer_size,
            gamma=self.gamma,
            # a DQN level copies its network to its target once per training phase
            tau=self.tau if algorithm != "dqn" else 1.0,
            net_arch=tuple(self.net_arch),
            random_action_prob=self.random_action_prob,
            noise_std=self.action_noise_std,
            her_ratio=self.her_ratio,
            goal_selection_strategy=self.goal_selection_strategy,
            penalty_replay_weight=float(self.penalty_replay_weight),
            bounded_critic=self.bounded_critic,
            q_bound=critic_bound,
            bound_mode=self.critic_bound_mode,
            null_subgoal_redraws=int(self.null_subgoal_redraws or 0),  # None: resolved to 0 without a default
            redraw_noise=self.null_subgoal_redraw_noise,
            # a subgoal level's actions are positions: a penalty would pull its proposals to the box's centre
            action_l2=float(self.action_l2) if bottom else 0.0,
        )

    def hierarchy(
        self,
        levels: Sequence[GoalLevel],
        goal_spec: GoalSpec,
        top_limit: int | None,
        top_horizon_in_training: bool = False,
    ) -> GoalHierarchy:
        """The hierarchy of ``levels`` (bottom first): ``horizon`` actions per goal below the top (the middle
        level's ``middle_horizon`` where that is set),
        ``top_limit`` at the top (``None``: until the end goal is reached or the episode ends), and
        ``horizon`` at the top in training with ``top_horizon_in_training`` (HAC's published rule)."""
        horizon, penalty, _ = self._resolved()
        return GoalHierarchy(
            levels,
            goal_spec,
            # the bottom level's H, then the middle one's (``middle_horizon``, else H), then the top's limit
            limits=[horizon] + [self.middle_horizon or horizon] * (len(levels) - 2) + [top_limit],
            subgoal_testing=self.subgoal_testing,
            subgoal_test_rate=self.subgoal_test_rate,
            subgoal_penalty=penalty,
            subgoal_penalty_rule=self.subgoal_penalty_rule,
            hindsight_action=self.hindsight_action,
            reachable_subgoals=bool(self.reachable_subgoals),
            redraw_without_progress=bool(self.redraw_without_progress),
            deterministic_action_scale=float(self.deterministic_action_scale or 1.0),
            propose_reachable_goal=bool(self.propose_reachable_goal),
            avoid_repeated_subgoals=bool(self.avoid_repeated_subgoals),
            hindsight_across_subgoals=bool(self.hindsight_across_subgoals),
            training_top_limit=horizon if top_horizon_in_training else None,
            free_space_subgoals=bool(self.free_space_subgoals),
            subgoal_search=int(self.subgoal_search),
        )


#: the names of the settings' fields (each also a read-only attribute of the algorithms)
SETTING_NAMES = frozenset(item.name for item in fields(ActuatorSettings))
_DEFAULTS: dict[str, Any] = {item.name: item.default for item in fields(ActuatorSettings)}


def _same_value(value: Any, default: Any) -> bool:
    """Whether a constructor argument equals a field's default (a list and a tuple alike)."""
    if isinstance(value, list | tuple) and isinstance(default, list | tuple):
        return tuple(value) == tuple(default)
    return type(value) is type(default) and value == default
