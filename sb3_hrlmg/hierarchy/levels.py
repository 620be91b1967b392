"""A level of a goal hierarchy as a reusable component.

:class:`GoalLevel` wraps one goal-conditioned SB3 learner (DDPG or TD3 for continuous actions, DQN
for discrete ones) with its hindsight buffer (:class:`~sb3_hrlmg.hierarchy.buffers.GoalSequenceBuffer`)
and its exploration. HRL-MG's actuator and the HAC baseline both compose levels of this kind; the
level does not know where it sits in the hierarchy: its goal space, goal test and action space are
given to it.

The level owns its buffer's protocol: the hierarchy stores transitions in a row's open attempt
(:meth:`~GoalLevel.store`), rewrites it with :meth:`~GoalLevel.relabel_attempt` (the dynamic goal test) and ends it
with :meth:`~GoalLevel.close_attempt`, after which hindsight relabelling may draw from it.

Acting runs on a numpy copy of the policy network, refreshed after every training phase: one
primitive step then costs a few microseconds instead of a torch call, which keeps learning cheap
next to the physics. Training dispatches to the kernels of :mod:`sb3_hrlmg.hierarchy.fast`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DDPG, DQN, TD3
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import polyak_update

from sb3_hrlmg.common.logger import PrefixedLogger
from sb3_hrlmg.envs.core import GoalTest, goal_reward
from sb3_hrlmg.hierarchy.buffers import GoalSequenceBuffer
from sb3_hrlmg.hierarchy.fast.actor_critic import (
    actor_critic_updates,
    draws_target_noise,
    record_actor_critic_losses,
    supports_actor_critic_updates,
)
from sb3_hrlmg.hierarchy.fast.dqn import (
    autograd_dqn_updates,
    numpy_dqn_updates,
    phase_inputs,
    record_dqn_updates,
    supports_numpy_dqn_updates,
    td_targets,
)
from sb3_hrlmg.hierarchy.fast.encoding import CellOneHot, CellOneHotExtractor
from sb3_hrlmg.hierarchy.fast.numpy_mlp import NumpyMLP, fused_adam_supported, single_thread_blas
from sb3_hrlmg.hierarchy.option_env import GoalLevelEnv
from sb3_hrlmg.hierarchy.policies import BoundedDQNPolicy, BoundedTD3Policy
from sb3_hrlmg.hierarchy.training_threads import TrainingJob


def check_learning_rate(name: str, value: float | Schedule) -> None:
    """Raise a ValueError naming ``name`` unless ``value`` is a finite rate >= 0 or a schedule.

    0 is accepted: it is what SB3's and the RL Zoo's loading for inference sets (no update then).
    A schedule is checked at both ends of training.
    """
    rates = [value(1.0), value(0.0)] if callable(value) else [value]
    for rate in rates:
        if isinstance(rate, bool) or not isinstance(rate, int | float | np.number) or not 0.0 <= rate < np.inf:
            where = " (a schedule's value at the start or the end of training)" if callable(value) else ""
            raise ValueError(f"{name} must be a finite number >= 0 or a schedule of such numbers, got {rate!r}{where}")


def check_net_arch(name: str, value: Any) -> None:
    """Raise a ValueError naming ``name`` unless ``value`` lists hidden-layer widths that are integers >= 1."""
    widths = tuple(value) if isinstance(value, list | tuple) else None
    # an empty list is a network without hidden layers, as SB3 builds it
    if widths is None or any(isinstance(w, bool) or not isinstance(w, int | np.integer) or w < 1 for w in widths):
        raise ValueError(
            f"{name} must be a list of hidden-layer widths, each an integer >= 1 (e.g. [64, 64]), got {value!r}"
        )


class LevelAlgorithm(str, Enum):
    """The SB3 learner of a level."""

    DDPG = "ddpg"
    TD3 = "td3"
    DQN = "dqn"


@dataclass
class LevelConfig:
    """Hyperparameters of one level (all exposed as constructor arguments of the algorithms).

    :param algorithm: "ddpg" or "td3" (continuous actions), "dqn" (discrete actions).
    :param learning_rate: Adam learning rate of actor and critic, or an SB3 schedule of the remaining
        progress.
    :param buffer_size: replay capacity in transitions.
    :param gamma: discount factor.
    :param tau: soft target-update coefficient (1.0 copies the online networks, HAC's "no target
        network"; for DQN the copy happens once per training phase).
    :param net_arch: hidden layer sizes of actor and critic.
    :param random_action_prob: share of exploratory actions drawn uniformly from the action space.
    :param noise_std: std of the Gaussian exploration noise, as a fraction of the action half-range.
    :param her_ratio: share of sampled transitions relabelled in hindsight.
    :param goal_selection_strategy: "future", "final", "episode" or "hac".
    :param penalty_replay_weight: sampling weight of penalty transitions relative to the others', in (0, 1].
    :param bounded_critic: bound the critic to ``[-q_bound, 0]`` (a DQN level: its target network, with
        pessimistic initial Q-values; see ``sb3_hrlmg.hierarchy.policies``).
    :param q_bound: the critic bound, usually the level's horizon.
    :param bound_mode: ``"target"`` (clip the TD targets' bootstrap) or ``"sigmoid"`` (HAC's squashed critic).
    :param learning_starts: transitions stored before this level trains.
    :param null_subgoal_redraws: a level proposing continuous subgoals draws a proposal again (with
        its exploration) up to this many times while the level below has achieved it already (see
        ``GoalLevel(child_goal_test=...)``); 0 keeps every proposal.
    :param redraw_noise: how a null proposal is drawn again: ``"exploration"`` (the level's exploration,
        uniform with ``random_action_prob``) or ``"gaussian"`` (the policy's output plus its Gaussian noise
        only, so a redraw stays near what the policy proposes).
    :param action_l2: weight of the mean squared action (in the actor's ``[-1, 1]`` units) added to a
        continuous level's actor loss; 0 leaves SB3's ``TD3.train`` loss.
    """

    algorithm: LevelAlgorithm | str = LevelAlgorithm.DDPG
    learning_rate: float | Schedule = 1e-3
    buffer_size: int = 500_000
    gamma: float = 0.98
    tau: float = 0.05
    net_arch: tuple[int, ...] = (64, 64, 64)
    random_action_prob: float = 0.3
    noise_std: float = 0.2
    her_ratio: float = 0.8
    goal_selection_strategy: str = "future"
    penalty_replay_weight: float = 1.0
    bounded_critic: bool = True
    q_bound: float = 25.0
    bound_mode: str = "target"
    learning_starts: int = 250
    null_subgoal_redraws: int = 0
    redraw_noise: str = "exploration"
    action_l2: float = 0.0

    def __post_init__(self) -> None:
        self.algorithm = LevelAlgorithm(self.algorithm)
        if self.redraw_noise not in REDRAW_NOISES:
            raise ValueError(f"redraw_noise must be one of {REDRAW_NOISES}, got {self.redraw_noise!r}")
        for name, low, high in (
            ("random_action_prob", 0.0, 1.0),
            ("her_ratio", 0.0, 1.0),
            ("gamma", 0.0, 1.0),
            ("tau", 0.0, 1.0),
        ):
            value = getattr(self, name)
            if not low <= value <= high:
                raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
        if self.noise_std < 0:
            raise ValueError(f"noise_std must be >= 0, got {self.noise_std}")
        if not self.action_l2 >= 0.0:
            raise ValueError(f"action_l2 must be >= 0, got {self.action_l2}")
        check_learning_rate("learning_rate", self.learning_rate)
        check_net_arch("net_arch", self.net_arch)
        if self.buffer_size < 1:
            raise ValueError(f"buffer_size must be >= 1, got {self.buffer_size}")


#: how a null subgoal proposal is drawn again (``LevelConfig.redraw_noise``)
REDRAW_NOISES = ("exploration", "gaussian")


class GoalLevel:
    """One goal-conditioned level: an SB3 learner, its hindsight buffer and its exploration.

    :param name: the level's name, used as its logger prefix (``train/<name>/...``).
    :param state_space: the robot state space.
    :param goal_space: the space of the goals this level pursues.
    :param goal_test: the goal test of ``goal_space`` (rewards: 0 reached, -1 otherwise).
    :param action_space: a ``Box`` (subgoals or continuous primitive actions) or ``Discrete``.
    :param config: the level's hyperparameters.
    :param device: torch device of the learner.
    :param seed: seed of the learner (network initialisation).
    :param subgoal_cells: ``(n_cells, subgoal_dim)``: a discrete level whose action ``i`` proposes the
        subgoal ``subgoal_cells[i]`` (a grid world's cells); ``action_space`` is then
        ``Discrete(n_cells)``. ``None``: actions are used as they are.
    :param child_goal_test: the goal test of the level below, for a level that proposes its subgoals
        (with ``config.null_subgoal_redraws``, a proposal it already passes is drawn again); ``None``
        for the bottom level.
    :param cell_coordinates: for a grid world, the state entries that are the agent's cell
        coordinates: those and the goal are then one-hot encoded at the networks' input (see
        ``sb3_hrlmg.hierarchy.fast.encoding``); state and goal bounds must be integers there. ``None``: raw inputs.
    """

    def __init__(
        self,
        name: str,
        state_space: spaces.Box,
        goal_space: spaces.Box,
        goal_test: GoalTest,
        action_space: spaces.Space,
        config: LevelConfig,
        device: th.device | str = "cpu",
        seed: int | None = None,
        subgoal_cells: np.ndarray | None = None,
        cell_coordinates: tuple[int, ...] | None = None,
        child_goal_test: GoalTest | None = None,
    ) -> None:
        self.name = name
        self.config = config
        self.goal_test = goal_test
        self.child_goal_test = child_goal_test
        self.discrete = isinstance(action_space, spaces.Discrete)
        if self.discrete != (config.algorithm is LevelAlgorithm.DQN):
            raise ValueError(
                f"level '{name}': algorithm '{LevelAlgorithm(config.algorithm).value}' does not fit the action "
                f"space {action_space}; use 'dqn' for Discrete actions and 'ddpg' or 'td3' for Box actions"
            )
        self.subgoal_cells: np.ndarray | None = None
        if subgoal_cells is not None:
            cells = np.asarray(subgoal_cells, dtype=np.float64)
            if cells.ndim != 2 or not isinstance(action_space, spaces.Discrete) or action_space.n != len(cells):
                raise ValueError(
                    f"level '{name}': subgoal_cells of shape (n_cells, subgoal_dim) needs action_space "
                    f"Discrete(n_cells); got cells of shape {cells.shape} and {action_space}"
                )
            self.subgoal_cells = cells
        self.view = GoalLevelEnv(state_space, goal_space, action_space, goal_test)
        self.encodings: dict[str, CellOneHot] = {}
        if cell_coordinates is not None:
            indices = tuple(int(i) for i in cell_coordinates)
            if len(indices) != goal_space.shape[0] or any(not 0 <= i < state_space.shape[0] for i in indices):
                raise ValueError(
                    f"level '{name}': cell_coordinates must name {goal_space.shape[0]} state entries in "
                    f"[0, {state_space.shape[0]}), got {cell_coordinates}"
                )
            self.encodings = {
                "observation": CellOneHot.from_bounds(
                    indices, state_space.low[list(indices)], state_space.high[list(indices)], state_space.shape[0]
                ),
                "desired_goal": CellOneHot.from_bounds(
                    tuple(range(goal_space.shape[0])), goal_space.low, goal_space.high, goal_space.shape[0]
                ),
            }
        self.model = self._make_model(device, seed)
        if config.action_l2 > 0 and (self.discrete or not supports_actor_critic_updates(self.model)):  # type: ignore[arg-type]
            kind = "discrete actions (DQN)" if self.discrete else "networks they do not handle"
            raise ValueError(
                f"level '{name}': action_l2 > 0 penalises a continuous level's actions in the package's DDPG/TD3 "
                f"updates; this level has {kind}: use action_l2=0"
            )
        self.buffer: GoalSequenceBuffer = self.model.replay_buffer  # type: ignore[assignment]
        self._key_order = list(self.view.observation_space.spaces.keys())  # type: ignore[attr-defined]
        # each entry's width in the network input (encoded or flat)
        dims = {"observation": state_space.shape[0], "desired_goal": goal_space.shape[0]}
        self._input_widths = {
            key: self.encodings[key].output_dim if key in self.encodings else dims[key] for key in dims
        }
        # each entry's rows of the first layer, in the features extractor's key order
        offsets = np.cumsum([0, *(self._input_widths[key] for key in self._key_order)])
        self._input_entries = {key: slice(offsets[i], offsets[i + 1]) for i, key in enumerate(self._key_order)}
        # goal_values' cache: (the last goals, the network copy, the goals' side of its first layer)
        self._goal_part: tuple[np.ndarray, NumpyMLP, np.ndarray] | None = None
        if isinstance(action_space, spaces.Box):
            self._low = action_space.low.astype(np.float64)
            self._half_range = (action_space.high.astype(np.float64) - self._low) / 2.0
        self.refresh_inference()

    def _make_model(self, device: th.device | str, seed: int | None) -> OffPolicyAlgorithm:
        config = self.config
        common: dict[str, Any] = dict(
            learning_rate=config.learning_rate,
            buffer_size=config.buffer_size,
            learning_starts=0,
            gamma=config.gamma,
            tau=config.tau,
            replay_buffer_class=GoalSequenceBuffer,
            replay_buffer_kwargs=dict(
                goal_test=self.goal_test,
                her_ratio=config.her_ratio,
                goal_selection_strategy=config.goal_selection_strategy,
                penalty_weight=config.penalty_replay_weight,
            ),
            device=device,
            seed=seed,
        )
        policy_kwargs: dict[str, Any] = dict(net_arch=list(config.net_arch))
        if self.encodings:
            policy_kwargs.update(
                features_extractor_class=CellOneHotExtractor, features_extractor_kwargs=dict(encodings=self.encodings)
            )
        if config.algorithm is LevelAlgorithm.DQN:
            if config.bounded_critic:
                bounded_kwargs = dict(policy_kwargs, q_bound=config.q_bound)
                return DQN(BoundedDQNPolicy, self.view, policy_kwargs=bounded_kwargs, **common)
            return DQN("MultiInputPolicy", self.view, policy_kwargs=policy_kwargs, **common)
        if config.bounded_critic:
            policy_kwargs.update(q_bound=config.q_bound, bound_mode=config.bound_mode)
        if fused_adam_supported(device):
            # one kernel per parameter list instead of a loop over the parameters (the same formula;
            # rounding differs by ~1e-7); benchmarks/bench_level_updates.py times it with the rest
            policy_kwargs.update(optimizer_kwargs=dict(fused=True))
        learner_class = DDPG if config.algorithm is LevelAlgorithm.DDPG else TD3
        return learner_class(BoundedTD3Policy, self.view, policy_kwargs=policy_kwargs, **common)

    # ------------------------------------------------------------------ acting
    def refresh_inference(self) -> None:
        """Copy the current policy network into the numpy inference path."""
        policy = self.model.policy
        network = policy.q_net.q_net if self.discrete else policy.actor.mu  # type: ignore[union-attr]
        self._network = NumpyMLP(network)  # type: ignore[arg-type]

    def _encoded(self, key: str, value: np.ndarray) -> np.ndarray:
        """The network input's part of observation entry ``key`` (``observation`` or ``desired_goal``)."""
        flat = np.atleast_1d(np.asarray(value, dtype=np.float64))
        return self.encodings[key].numpy(flat) if key in self.encodings else flat

    def _policy_input(self, state: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The network input of ``state`` ``(..., state_dim)`` and ``goal`` ``(..., goal_dim)`` (same leading shape)."""
        parts = {"observation": state, "desired_goal": goal}
        # the features extractor (CombinedExtractor, or CellOneHotExtractor with the same layout)
        # concatenates the flattened, possibly encoded, entries in the space's key order
        return np.concatenate([self._encoded(key, parts[key]) for key in self._key_order], axis=-1)

    def goal_values(self, states: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """The greedy value ``max_a Q(state, goal, a)`` of pursuing each of ``goals`` ``(n, goal_dim)``
        from each of ``states`` ``(..., state_dim)``, shape ``(..., n)``; a discrete level only (its
        numpy Q-network, :meth:`~sb3_hrlmg.hierarchy.fast.numpy_mlp.NumpyMLP.max_over_parts`: the first
        layer sees the ``m`` states and the ``n`` goals once each)."""
        if not self.discrete:
            raise TypeError(f"level '{self.name}': goal_values needs a discrete (DQN) level")
        states = np.asarray(states, dtype=np.float64)
        rows = states.reshape(-1, states.shape[-1])  # (m, state_dim)
        n_goals = len(goals)
        entries = self._input_entries
        network = self._network
        # the goals' side of the first layer, kept while the network copy and the goals stay the same
        # (the reachability test passes the level above's subgoal cells on every proposal)
        goals = np.asarray(goals, dtype=np.float64)
        cached = self._goal_part
        if cached is not None and cached[1] is network and np.array_equal(cached[0], goals):
            goal_part = cached[2]
        else:
            encoded = self._encoded("desired_goal", goals)
            goal_part = network.pair_part(encoded, entries["desired_goal"], with_bias=True)  # (n, hidden)
            self._goal_part = (goals.copy(), network, goal_part)
        state_part = network.pair_part(self._encoded("observation", rows), entries["observation"])  # (m, hidden)
        values = network.max_over_parts(state_part, goal_part)  # (m, n)
        return values.reshape((*states.shape[:-1], n_goals))

    def critic_values(self, states: np.ndarray, goals: np.ndarray, scaled_actions: np.ndarray) -> np.ndarray:
        """A continuous level's first critic ``Q(state, goal, action)`` for ``n`` rows: ``states``
        ``(n, state_dim)``, ``goals`` ``(n, goal_dim)``, ``scaled_actions`` ``(n, action_dim)`` in the
        actor's ``[-1, 1]`` units; ``(n,)``. The torch critic, without gradients."""
        if self.discrete:
            raise TypeError(f"level '{self.name}': critic_values needs a continuous (DDPG/TD3) level")
        policy = self.model.policy
        observations = {
            "observation": th.as_tensor(np.asarray(states), dtype=th.float32, device=policy.device),
            "desired_goal": th.as_tensor(np.asarray(goals), dtype=th.float32, device=policy.device),
        }
        actions = th.as_tensor(np.asarray(scaled_actions), dtype=th.float32, device=policy.device)
        with th.no_grad():
            values = policy.critic(observations, actions)[0]  # type: ignore[union-attr,operator]  # (n, 1)
        return values[:, 0].cpu().numpy().astype(np.float64)

    def policy_values(self, states: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """A continuous level's value ``Q(state, goal, pi(state, goal))`` of pursuing each of ``goals``
        ``(n, goal_dim)`` from ``states`` ``(n, state_dim)`` with its deterministic policy; ``(n,)``."""
        scaled = self._network(self._policy_input(states, goals))  # (n, action_dim)
        return self.critic_values(states, goals, scaled)

    def value_of_reaching_in(self, steps: int) -> float:
        """The value of a goal reached on the ``steps``-th action: reward -1 per action before it, 0 on it."""
        gamma = self.config.gamma
        return -float(steps - 1) if gamma == 1.0 else -(1.0 - gamma ** (steps - 1)) / (1.0 - gamma)

    def act(
        self,
        state: np.ndarray,
        goal: np.ndarray,
        explore: bool,
        rng: np.random.Generator,
        achieved_subgoal: np.ndarray | None = None,
        allowed: np.ndarray | None = None,
    ) -> tuple[np.ndarray | int, np.ndarray]:
        """Choose an action; return it in environment units and in the buffer's units.

        Continuous levels return ``(action, scaled action in [-1, 1])``; discrete levels return
        ``(index, index array)``, or ``(subgoal_cells[index], index array)`` over subgoal cells. With
        ``explore``: a uniformly random action with probability ``random_action_prob``, else
        (continuous) the policy plus Gaussian noise. Over subgoal cells, the cell of
        ``achieved_subgoal`` (the one the level below is in) is never proposed: it would be reached
        before the level below acts, and a deterministic policy proposing it again would never move.
        A discrete level's greedy choice is restricted to the ``allowed`` actions ``(n_actions,)`` bool
        when any of them is left (the random exploratory choice is not). A continuous level with a
        ``child_goal_test`` and ``config.null_subgoal_redraws`` draws a proposal that already passes
        that test at ``achieved_subgoal`` again with its exploration, up to that many times.

        One row of :meth:`act_rows` (same network call, same random draws).
        """
        actions, buffer_actions = self.act_rows(
            np.asarray(state)[None],
            np.asarray(goal)[None],
            np.array([explore]),
            rng,
            None if achieved_subgoal is None else np.asarray(achieved_subgoal)[None],
            None if allowed is None else np.asarray(allowed)[None],
        )
        if self.discrete and self.subgoal_cells is None:
            return int(actions[0]), buffer_actions[0]
        return actions[0], buffer_actions[0]

    def act_rows(
        self,
        states: np.ndarray,
        goals: np.ndarray,
        explore: np.ndarray,
        rng: np.random.Generator,
        achieved_subgoals: np.ndarray | None = None,
        allowed: np.ndarray | None = None,
        stuck: np.ndarray | None = None,
        greedy_cells: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`act` for ``m`` rows at once (one network call): ``states`` ``(m, state_dim)``, ``goals``
        ``(m, goal_dim)``, ``explore`` ``(m,)`` bool, ``achieved_subgoals`` ``(m, subgoal_dim)``,
        ``allowed`` ``(m, n_actions)`` bool; ``stuck`` ``(m,)`` bool: rows whose proposal is drawn again
        as a null one is, at least once (``GoalHierarchy(redraw_without_progress=True)``);
        ``greedy_cells`` ``(m,)`` int: over subgoal cells, the cell a row's greedy (non-random) choice
        takes instead of the network's argmax, or -1 for the argmax
        (``GoalHierarchy(propose_reachable_goal=True)``).

        Returns the actions in environment units ``(m, action_dim)`` (``(m,)`` indices for a discrete
        level without subgoal cells) and in the buffer's units ``(m, buffer_action_dim)``. The random
        draws are taken row by row in row order, each row's as :meth:`act` takes them (first whether
        to act at random, then the random action or the noise), so one row consumes the generator
        exactly as one :meth:`act` call.
        """
        outputs = self._network(self._policy_input(states, goals))  # (m, n_outputs)
        m = outputs.shape[0]
        if self.discrete:
            excluded = np.full(m, -1, dtype=np.int64)
            if self.subgoal_cells is not None and achieved_subgoals is not None:
                excluded = self.subgoal_actions(achieved_subgoals)
                outputs = outputs.copy()
                outputs[np.arange(m), excluded] = -np.inf
            indices = np.empty(m, dtype=np.int64)
            for row in range(m):
                output = outputs[row]
                skip = int(excluded[row])
                if explore[row] and rng.random() < self.config.random_action_prob:
                    index = int(rng.integers(output.shape[0] - (skip >= 0)))
                    index += int(0 <= skip <= index)  # skip the excluded cell
                elif greedy_cells is not None and greedy_cells[row] >= 0:
                    index = int(greedy_cells[row])
                else:
                    if allowed is not None:
                        restricted = np.where(allowed[row], output, -np.inf)
                        if np.isfinite(restricted).any():
                            output = restricted
                    index = int(np.argmax(output))
                indices[row] = index
            if self.subgoal_cells is not None:
                return self.subgoal_cells[indices].copy(), indices[:, None]
            return indices, indices[:, None]
        scaled = outputs.copy()
        for row in range(m):
            if explore[row]:
                scaled[row] = self._explored(outputs[row], rng)
        actions = self.unscale(scaled)
        redraws = self.config.null_subgoal_redraws
        if redraws and self.child_goal_test is not None and achieved_subgoals is not None:
            # a proposal the level below already achieves would end its attempt after one action
            # without progress; from a still state the same deterministic proposal would follow
            gaussian = self.config.redraw_noise == "gaussian"
            null = self.child_goal_test(achieved_subgoals, actions)  # (m,)
            if stuck is not None:
                null = null | stuck
            for null_row in np.flatnonzero(null):
                for _ in range(redraws):
                    scaled[null_row] = self._explored(outputs[null_row], rng, uniform=not gaussian)
                    actions[null_row] = self.unscale(scaled[null_row])
                    if not self.child_goal_test(achieved_subgoals[null_row], actions[null_row]):
                        break
        return actions, scaled

    def _explored(self, output: np.ndarray, rng: np.random.Generator, uniform: bool = True) -> np.ndarray:
        """One exploratory action in ``[-1, 1]`` around the policy's ``output`` ``(action_dim,)``: uniform
        with probability ``random_action_prob`` (only if ``uniform``), else the output plus Gaussian
        noise (clipped)."""
        if uniform and rng.random() < self.config.random_action_prob:
            return rng.uniform(-1.0, 1.0, size=output.shape)
        if self.config.noise_std > 0:
            noise = rng.normal(0.0, self.config.noise_std, size=output.shape)
            return np.clip(output + noise, -1.0, 1.0)
        return output

    def unscale(self, scaled: np.ndarray) -> np.ndarray:
        """Map an action from ``[-1, 1]`` to the action space's bounds."""
        return self._low + (np.asarray(scaled) + 1.0) * self._half_range

    def scale(self, action: np.ndarray) -> np.ndarray:
        """Map an action from the action space's bounds to ``[-1, 1]`` (clipped)."""
        return np.clip((np.asarray(action) - self._low) / self._half_range - 1.0, -1.0, 1.0)

    def subgoal_action(self, subgoal: np.ndarray) -> np.ndarray:
        """The buffer action that proposes ``subgoal`` (for hindsight action transitions).

        Continuous levels scale it to ``[-1, 1]``; over subgoal cells it is the index of the nearest
        cell, as a ``(1,)`` array.
        """
        if self.subgoal_cells is None:
            return self.scale(subgoal)
        return self.subgoal_actions(np.asarray(subgoal)[None])[:1]

    def subgoal_actions(self, subgoals: np.ndarray) -> np.ndarray:
        """The indices of the cells nearest to ``subgoals`` ``(m, subgoal_dim)``, shape ``(m,)``."""
        assert self.subgoal_cells is not None
        offsets = self.subgoal_cells[None] - np.asarray(subgoals, dtype=np.float64)[:, None]  # (m, n_cells, dim)
        return np.argmin(np.sum(offsets**2, axis=2), axis=1)

    # ---------------------------------------------------------------- learning
    def store(
        self,
        state: np.ndarray,
        goal: np.ndarray,
        buffer_action: np.ndarray,
        next_state: np.ndarray,
        next_achieved: np.ndarray,
        reached: bool,
        penalty: float | None = None,
        row: int = 0,
    ) -> None:
        """Store a transition of the open sequence of ``row`` (an environment).

        Reward :func:`~sb3_hrlmg.envs.core.goal_reward` (0 and no bootstrap when ``reached``, else -1);
        a ``penalty`` transition (failed subgoal test) stores that reward with no bootstrap and is
        never relabelled.
        """
        if penalty is not None:
            self.buffer.add_transition(
                state, goal, buffer_action, next_state, next_achieved, penalty, True, relabel=False, row=row
            )
        else:
            self.buffer.add_transition(
                state, goal, buffer_action, next_state, next_achieved, float(goal_reward(reached)), reached, row=row
            )

    def relabel_attempt(self, goal: np.ndarray, row: int) -> int:
        """Rewrite the open attempt of ``row`` as an attempt at ``goal``; return how many transitions it holds.

        The dynamic goal test's hindsight (HRL-MG): an option that reached another end goal than the
        one it pursued is kept as a pursuit of the goal it did reach, every transition's reward and
        bootstrap recomputed with the goal test (penalty transitions keep their reward). Call it
        before :meth:`close_attempt`.
        """
        return self.buffer.relabel_open_sequence(goal, row=row)

    def close_attempt(self, row: int) -> None:
        """Close the open attempt of ``row``: its transitions join the replay and from now on are drawn
        with hindsight goals achieved later in the same attempt (HER's "future" or "final").

        An attempt is the level's pursuit of one goal, or, with ``GoalHierarchy(hindsight_across_subgoals=True)``,
        everything a level below the top did in one attempt of the top level.
        """
        self.buffer.end_sequence(row=row)

    def close_all_attempts(self) -> None:
        """:meth:`close_attempt` on every row with an open attempt, in row order (a run that stopped mid-attempt)."""
        self.buffer.end_sequence()

    def set_hindsight_window(self, window: int | None) -> None:
        """Draw "future" hindsight goals from the next ``window`` transitions of an attempt (``None``: from
        anywhere later in it); see ``GoalSequenceBuffer(future_window=...)``."""
        self.buffer.future_window = window

    def q_values(self, states: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """A discrete level's Q-values ``(n, n_actions)`` of ``states`` ``(n, state_dim)`` and ``goals``
        ``(n, goal_dim)``, from the numpy network it acts with (its greedy action is the argmax)."""
        if not self.discrete:
            raise ValueError(f"level {self.name!r} is continuous: q_values needs a discrete (DQN) level")
        return self._network(self._policy_input(states, goals))

    def adopt_buffer(self, buffer: GoalSequenceBuffer, close_attempts: bool = True) -> None:
        """Replace the level's replay buffer by ``buffer`` (loaded from a file), keeping the level's
        hindsight window and penalty weight; with ``close_attempts`` the attempts the saved run left open are
        closed."""
        buffer.future_window = self.buffer.future_window
        buffer.penalty_weight = self.buffer.penalty_weight
        self.buffer = buffer
        self.model.replay_buffer = buffer
        if close_attempts:
            self.close_all_attempts()

    @property
    def buffer_action_dim(self) -> int:
        """Entries of an action as the buffer stores it (:meth:`act_rows`' second result)."""
        return math.prod(self.buffer.actions.shape[2:])

    def train(self, gradient_steps: int, batch_size: int, progress_remaining: float) -> bool:
        """Run ``gradient_steps`` updates if the buffer is warm; return whether it trained."""
        job = self.training_job(gradient_steps, batch_size, progress_remaining)
        if job is None:
            return False
        job.finish(job.compute())
        return True

    def training_job(self, gradient_steps: int, batch_size: int, progress_remaining: float) -> TrainingJob | None:
        """This level's part of a training phase, ``gradient_steps`` updates of ``batch_size`` rows, as a
        :class:`~sb3_hrlmg.hierarchy.training_threads.TrainingJob` (``None`` while the buffer is not
        warm): the minibatches are drawn and the learning rate set now; the job's computation runs the
        updates (in a worker thread, or here), its finish counts and logs them, moves the target
        network (DQN) and refreshes the acting copy."""
        if gradient_steps <= 0 or self.buffer.size() < max(self.config.learning_starts, 1):
            return None
        self.model._current_progress_remaining = progress_remaining
        if self.discrete:
            return self._dqn_job(gradient_steps, batch_size)
        return self._actor_critic_job(gradient_steps, batch_size)

    def _actor_critic_job(self, gradient_steps: int, batch_size: int) -> TrainingJob:
        """SB3's DDPG/TD3 update (``TD3.train``) ``gradient_steps`` times, with the phase's minibatches
        drawn and encoded once (:func:`~sb3_hrlmg.hierarchy.fast.actor_critic.actor_critic_updates`);
        models it does not handle take ``TD3.train`` (which draws its minibatches itself: then the
        whole update runs now)."""
        model = self.model
        assert isinstance(model, TD3)
        if not supports_actor_critic_updates(model):
            model.train(gradient_steps=gradient_steps, batch_size=batch_size)
            return TrainingJob(compute=lambda: None, finish=lambda _: self.refresh_inference())
        model.policy.set_training_mode(True)
        model._update_learning_rate([model.actor.optimizer, model.critic.optimizer])
        data = self.buffer.sample(gradient_steps * batch_size)

        def finish(losses: tuple[th.Tensor, th.Tensor]) -> None:
            record_actor_critic_losses(model, *losses)
            self.refresh_inference()

        return TrainingJob(
            compute=lambda: actor_critic_updates(model, data, gradient_steps, batch_size, self.config.action_l2),
            finish=finish,
            draws_torch_random=draws_target_noise(model),
        )

    def _dqn_job(self, gradient_steps: int, batch_size: int) -> TrainingJob:
        """SB3's DQN update (``DQN.train``) ``gradient_steps`` times, with the phase's shared work done once.

        The target network stays fixed within a training phase (it is copied after it), so the
        phase's minibatches are drawn in one call (independent uniform draws and hindsight
        relabelling, as SB3 draws them one at a time) and their TD targets computed before the
        updates, in one pass (:mod:`sb3_hrlmg.hierarchy.fast.dqn`); a features extractor without
        parameters (a concatenation, or one-hot cells) encodes the phase's observations once too. The
        updates take one of two paths: numpy's (:func:`~sb3_hrlmg.hierarchy.fast.dqn.numpy_dqn_updates`)
        for SB3's ReLU MLP under Adam on the CPU (the levels' networks); autograd's
        (:func:`~sb3_hrlmg.hierarchy.fast.dqn.autograd_dqn_updates`) for every other network, optimizer
        or device, a learned features extractor included.
        """
        model = self.model
        assert isinstance(model, DQN)
        policy = model.policy
        q_net, q_net_target = policy.q_net, policy.q_net_target
        policy.set_training_mode(True)
        model._update_learning_rate(policy.optimizer)
        data = self.buffer.sample(gradient_steps * batch_size)
        actions = data.actions.long()  # (k * b, 1)
        # a learned features extractor must see the gradient: features encoded once would not
        frozen_features = not any(parameter.requires_grad for parameter in q_net.features_extractor.parameters())

        def compute() -> th.Tensor:
            if frozen_features and supports_numpy_dqn_updates(q_net.q_net, policy.optimizer):
                features, targets = phase_inputs(q_net, q_net_target, data, model.gamma)
                with single_thread_blas():
                    return numpy_dqn_updates(
                        q_net.q_net, policy.optimizer, features, actions, targets, batch_size, model.max_grad_norm
                    )
            targets = td_targets(q_net_target, data, model.gamma)
            network: th.nn.Module = q_net
            inputs: th.Tensor | dict[str, th.Tensor] = data.observations  # type: ignore[assignment]
            if frozen_features:
                # the features once for the phase (as SB3's extractor computes them), then the MLP per update
                with th.no_grad():
                    network, inputs = q_net.q_net, q_net.extract_features(data.observations, q_net.features_extractor)
            return autograd_dqn_updates(
                network,
                policy.optimizer,
                list(policy.parameters()),  # DQN.train clips the whole policy's gradient
                inputs,
                actions,
                targets,
                batch_size,
                model.max_grad_norm,
            )

        def finish(losses: th.Tensor) -> None:
            record_dqn_updates(self.model, gradient_steps, losses)
            polyak_update(q_net.parameters(), q_net_target.parameters(), self.config.tau)
            self.refresh_inference()

        return TrainingJob(compute=compute, finish=finish)

    def _train_dqn(self, gradient_steps: int, batch_size: int) -> None:
        """A DQN phase's updates with their count and log, without what :meth:`train` does after them
        (the target network's copy, the acting copy's refresh): what ``DQN.train`` does, for the tests
        and benchmarks that compare the two."""
        record_dqn_updates(self.model, gradient_steps, self._dqn_job(gradient_steps, batch_size).compute())

    def _train_actor_critic(self, gradient_steps: int, batch_size: int) -> None:
        """A DDPG/TD3 phase's updates with their count and logs, without the acting copy's refresh:
        what ``TD3.train`` does (target networks included), for the tests and benchmarks that compare
        the two."""
        model = self.model
        assert isinstance(model, TD3)
        if not supports_actor_critic_updates(model):
            model.train(gradient_steps=gradient_steps, batch_size=batch_size)
            return
        record_actor_critic_losses(model, *self._actor_critic_job(gradient_steps, batch_size).compute())

    def set_logger(self, logger: Logger) -> None:
        self.model.set_logger(PrefixedLogger(logger, self.name))

    # ------------------------------------------------------------ persistence
    def counters(self) -> dict[str, Any]:
        """The learner's counters, saved with the hierarchy."""
        return {"n_updates": self.model._n_updates}

    def restore_counters(self, counters: dict[str, Any]) -> None:
        self.model._n_updates = int(counters["n_updates"])
