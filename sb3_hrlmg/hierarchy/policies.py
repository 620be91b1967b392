"""Networks of the hierarchy's levels, as small extensions of SB3's policies.

* :class:`BoundedTD3Policy`: TD3/DDPG policy whose critics are bounded to ``[-q_bound, 0]``: with
  rewards in ``{-1, 0}`` and at most ``q_bound`` steps the true value lies in that range, and the
  bound keeps the critic from drifting while relabelled goals change the targets. Two ways:

  - ``"target"`` (default): the target critic's output is clipped to ``[-q_bound, 0]``, so every TD
    target ``r + gamma * Q'`` is bounded, while the online critic stays linear;
  - ``"sigmoid"``: HAC's ``-q_bound * sigmoid(x + offset)`` output, initialised near ``q_init``. Its
    optimistic end saturates: where the pre-activation grows large the output sticks near 0 with a
    vanishing gradient, and an actor can settle on such actions (we saw an upper level propose
    subgoals next to the agent for 300k steps with Q = 0 there). Kept for faithfulness to HAC.
* :class:`BoundedDQNPolicy`: the same bound for a goal level's DQN (the maze's levels): the target
  network's Q-values are clipped to ``[-q_bound, 0]``, and the online network's output bias starts
  at ``q_init`` (pessimistic). A level over many discrete subgoals tries few of them from any state;
  with SB3's zero-centred initialisation the untried ones look like the best value there is (0), and
  the ``max`` of every TD target would pick one of them.
* :class:`MaskedDQNPolicy` / :class:`MaskedDQN`: DQN over the selector's Discrete(n) action space
  that never picks an already reached goal: Q-values of reached goals are masked with the
  observation's ``"reached"`` entry, in acting (greedy and random) and therefore also in the TD target's
  ``max`` over next actions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.type_aliases import PyTorchObs
from stable_baselines3.dqn.policies import MultiInputPolicy as DQNMultiInputPolicy
from stable_baselines3.dqn.policies import QNetwork
from stable_baselines3.td3.policies import MultiInputPolicy as TD3MultiInputPolicy
from torch import nn

if TYPE_CHECKING:  # the hierarchy's modules build on these networks
    from sb3_hrlmg.hierarchy.actuator import GoalHierarchy

#: Q-value given to masked (reached) goals: finite, so that ``0 * masked`` stays 0 in TD targets.
MASKED_Q_VALUE = -1.0e6


BOUND_MODES = ("target", "sigmoid")


class BoundedContinuousCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` bounded to ``[-q_bound, 0]`` (see the module docstring).

    :param q_bound: magnitude of the lower bound (the level's horizon H in HAC).
    :param q_init: initial output of a ``"sigmoid"`` critic for a zero pre-activation, in ``(-q_bound, 0)``.
    :param bound_mode: ``"target"`` (clip the outputs of the target critic) or ``"sigmoid"``.
    :param kwargs: forwarded to ``ContinuousCritic``.
    """

    def __init__(
        self, *args: Any, q_bound: float, q_init: float = -0.1, bound_mode: str = "target", **kwargs: Any
    ) -> None:
        super().__init__(*args, **kwargs)
        if q_bound <= 0:
            raise ValueError(f"q_bound must be > 0, got {q_bound}")
        if not -q_bound < q_init < 0:
            raise ValueError(f"q_init must be in (-q_bound, 0) = ({-q_bound}, 0), got {q_init}")
        if bound_mode not in BOUND_MODES:
            raise ValueError(f"bound_mode must be one of {BOUND_MODES}, got {bound_mode!r}")
        self.q_bound = float(q_bound)
        self.bound_mode = bound_mode
        #: set on the target critic in "target" mode: its outputs are clipped
        self.clip_output = False
        # sigmoid(offset) * -q_bound == q_init at a zero pre-activation
        self.q_offset = -math.log(self.q_bound / -q_init - 1.0)

    def _bound(self, raw: th.Tensor) -> th.Tensor:
        if self.bound_mode == "sigmoid":
            return -self.q_bound * th.sigmoid(raw + self.q_offset)
        if self.clip_output:
            return raw.clamp(-self.q_bound, 0.0)
        return raw

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        return tuple(self._bound(q) for q in super().forward(obs, actions))

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return self._bound(super().q1_forward(obs, actions))


class BoundedTD3Policy(TD3MultiInputPolicy):
    """TD3/DDPG ``MultiInputPolicy`` whose critics are bounded (see :class:`BoundedContinuousCritic`).

    :param q_bound: magnitude of the critic's lower bound; ``None`` keeps SB3's unbounded critic.
    :param q_init: initial critic output of a ``"sigmoid"`` critic.
    :param bound_mode: ``"target"`` or ``"sigmoid"`` (see the module docstring).
    :param kwargs: forwarded to SB3's TD3 ``MultiInputPolicy``.
    """

    def __init__(
        self,
        *args: Any,
        q_bound: float | None = None,
        q_init: float = -0.1,
        bound_mode: str = "target",
        **kwargs: Any,
    ) -> None:
        self.q_bound = q_bound
        self.q_init = q_init
        self.bound_mode = bound_mode
        super().__init__(*args, **kwargs)

    def make_critic(self, features_extractor: Any = None) -> ContinuousCritic:
        if self.q_bound is None:
            return super().make_critic(features_extractor)
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return BoundedContinuousCritic(
            **critic_kwargs, q_bound=self.q_bound, q_init=self.q_init, bound_mode=self.bound_mode
        ).to(self.device)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        if isinstance(self.critic_target, BoundedContinuousCritic):
            self.critic_target.clip_output = True

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(q_bound=self.q_bound, q_init=self.q_init, bound_mode=self.bound_mode)
        return data


class MaskedQNetwork(QNetwork):
    """SB3's ``QNetwork`` that masks the Q-values of goals marked in ``obs["reached"]``."""

    def forward(self, obs: PyTorchObs) -> th.Tensor:
        q_values = super().forward(obs)  # (batch, n_goals)
        assert isinstance(obs, dict), "MaskedQNetwork needs dict observations with a 'reached' entry"
        return q_values.masked_fill(obs["reached"] > 0.5, MASKED_Q_VALUE)


class MaskedDQNPolicy(DQNMultiInputPolicy):
    """DQN ``MultiInputPolicy`` built on :class:`MaskedQNetwork`."""

    def make_q_net(self) -> QNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQNetwork(**net_args).to(self.device)


def random_unreached(reached: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unreached goal index per row of ``reached`` ``(batch, n_goals)``.

    Rows with every goal reached get the last goal, the package's one answer there
    (``sb3_hrlmg.hierarchy.selectors.first_unreached_goal``; the episode is over for them).
    """
    unreached = reached < 0.5  # (batch, n_goals)
    weights = rng.random(reached.shape) * unreached  # 0 where reached
    return np.where(unreached.any(axis=1), np.argmax(weights, axis=1), reached.shape[1] - 1)


class MaskedDQN(DQN):
    """SB3 ``DQN`` whose exploration also never picks an already reached goal.

    Its observations must contain ``"reached"`` (the package's multi-goal layout). Same parameters
    as :class:`stable_baselines3.DQN`; the default policy is :class:`MaskedDQNPolicy`.
    """

    policy_aliases = {"MultiInputPolicy": MaskedDQNPolicy}  # type: ignore[assignment]

    def predict(  # type: ignore[override]
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        if not deterministic and np.random.rand() < self.exploration_rate:
            reached = np.asarray(observation["reached"])
            vectorized = reached.ndim == 2
            rng = np.random.default_rng(np.random.randint(2**31))
            action = random_unreached(reached.reshape(-1, reached.shape[-1]), rng)
            return (action if vectorized else action[0]), state
        return self.policy.predict(observation, state, episode_start, deterministic)


#: how a hierarchy chooses the end goal to pursue next: ``(observation, deterministic) -> goal index``,
#: from one unbatched multi-goal observation (HRL-MG's selector, HAC's first unreached goal)
EndGoalChooser = Callable[[dict[str, np.ndarray], bool], int]


class HierarchyPolicy(nn.Module):
    """The policy of a goal hierarchy: its learners' SB3 policies, and acting with all of them.

    One submodule per learner (e.g. ``selector``, ``upper``, ``bottom``) and no parameters of its
    own, so its ``state_dict()`` is the whole hierarchy's weights (what ``save``/``load`` store).
    :meth:`predict` acts with the whole hierarchy on the training loop's step-wise rules, carrying
    its state between calls as SB3's recurrent policies do; ``model.predict`` delegates to it.

    :param policies: the learners' policies by name.
    :param actuator: the goal hierarchy that acts (its option and attempt rules).
    :param choose_end_goal: the end goal a row without a pursuit pursues next (:data:`EndGoalChooser`).
    :param stop_on_new_goal: whether reaching any unreached goal ends the pursuit of the current one
        (HRL-MG's dynamic goal test).
    :param action_space: the environment's action space (the dtype of the returned actions).
    :param rng: the generator of the levels' exploration when not ``deterministic``.
    :param observation_space: the multi-goal observation space the hierarchy was built for: what
        :meth:`predict` checks its input against (``None``: no check).
    :param goal_count: the number of goals the end goal choice needs (a learned selector's); ``None``:
        any number (a rule).
    """

    def __init__(
        self,
        policies: dict[str, BasePolicy],
        actuator: GoalHierarchy,
        choose_end_goal: EndGoalChooser,
        stop_on_new_goal: bool,
        action_space: spaces.Space,
        rng: np.random.Generator,
        observation_space: spaces.Dict | None = None,
        goal_count: int | None = None,
    ) -> None:
        super().__init__()
        for name, policy in policies.items():
            self.add_module(name, policy)
        self.actuator = actuator
        self.choose_end_goal = choose_end_goal
        self.stop_on_new_goal = stop_on_new_goal
        self.action_space = action_space
        self.rng = rng
        self.observation_space = observation_space
        self.goal_count = goal_count
        # the last prediction's state and the observation's goals and reached mask, for a caller that
        # does not pass the state back (_carried_state)
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def initial_state(self, n_envs: int, n_goals: int) -> np.ndarray:
        """A fresh hierarchy state for ``n_envs`` environments with ``n_goals`` goals (no goal chosen yet)."""
        return self.actuator.initial_state(n_envs, n_goals)

    def predict(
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
        batched = self._checked_observation(observation)
        single = batched["reached"].ndim == 1
        if single:
            batched = {key: value[None] for key, value in batched.items()}
        n_envs, n_goals = batched["reached"].shape
        actuator = self.actuator
        # sized by the observation: a rule-based end goal choice (HAC's) acts on any number of goals
        if state is None and episode_start is None:
            state = self._carried_state(batched)
        state = actuator.initial_state(n_envs, n_goals) if state is None else np.array(state, dtype=np.float64)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            state[starts] = actuator.initial_state(int(starts.sum()), n_goals)
        states = batched["observation"]
        rows, newly_reached = actuator.unpack_state(state, batched)
        # the observation is the one the last action reached: the attempts it ended end, as in training
        actuator.end_attempts(rows, states, newly_reached, np.zeros(n_envs, dtype=bool), self.stop_on_new_goal)
        for row in rows.idle_rows():
            row_obs = {key: value[row] for key, value in batched.items()}
            goal_index = self.choose_end_goal(row_obs, deterministic)
            actuator.begin(rows, int(row), row_obs["desired_goals"][goal_index], goal_index)
        rows.testing[:] = deterministic  # no exploration anywhere, or everywhere
        actions = np.asarray(actuator.actions(rows, states, self.rng, training=False), dtype=self.action_space.dtype)
        state = actuator.pack_state(rows, batched["reached"])
        self._last = (state.copy(), batched["desired_goals"].copy(), batched["reached"].copy())
        if single:
            return actions[0], state
        return actions, state

    def _checked_observation(self, observation: Any) -> dict[str, np.ndarray]:
        """``observation`` as arrays, refused with a ValueError that says what is wrong unless it is one
        multi-goal observation (or a batch of them) of the layout the hierarchy was built for."""
        keys = ("observation", "achieved_goal", "desired_goals", "reached")
        if not isinstance(observation, dict) or any(key not in observation for key in keys):
            got = sorted(observation) if isinstance(observation, dict) else type(observation).__name__
            raise ValueError(f"predict takes a multi-goal observation, a dict with keys {list(keys)}; got {got}")
        batched = {key: np.asarray(value) for key, value in observation.items()}
        reached, goals, states = batched["reached"], batched["desired_goals"], batched["observation"]
        if reached.ndim not in (1, 2) or goals.ndim != reached.ndim + 1 or states.ndim != reached.ndim:
            raise ValueError(
                f"predict: 'reached' (n_goals,), 'desired_goals' (n_goals, goal_dim) and 'observation' (state_dim,), "
                f"each with a leading batch axis or none; got shapes {reached.shape}, {goals.shape}, {states.shape}"
            )
        if goals.shape[:-1] != reached.shape or states.shape[:-1] != reached.shape[:-1]:
            raise ValueError(
                f"predict: 'desired_goals' {goals.shape} must list one goal per entry of 'reached' {reached.shape}, "
                f"and 'observation' {states.shape} the same batch"
            )
        if not np.isin(reached, (0, 1)).all():
            raise ValueError(f"predict: 'reached' holds 0 or 1 per goal, got {np.unique(reached).tolist()}")
        for key in ("observation", "desired_goals", "achieved_goal"):
            if not np.isfinite(batched[key]).all():
                raise ValueError(f"predict: '{key}' holds NaN or infinite values")
        space = self.observation_space
        if space is not None:
            for key in ("observation", "desired_goals"):
                expected = space[key].shape[-1]  # type: ignore[index]
                if batched[key].shape[-1] != expected:
                    raise ValueError(
                        f"predict: '{key}' entries have {batched[key].shape[-1]} numbers, this model's have {expected}"
                    )
        if self.goal_count is not None and reached.shape[-1] != self.goal_count:
            raise ValueError(
                f"predict: this model's selector chooses among {self.goal_count} goals, the observation has "
                f"{reached.shape[-1]} (a rule, selector='nearest' or 'listed', takes any number)"
            )
        return batched

    def _carried_state(self, batched: dict[str, np.ndarray]) -> np.ndarray | None:
        """The state to go on from when ``predict`` is called without one (SB3's plain loop,
        ``action, _ = model.predict(obs)``): the last prediction's, with every row whose episode
        visibly started again (other desired goals, or fewer goals reached) fresh; ``None`` when there
        is no last prediction of this shape.

        Without it such a loop would start the hierarchy afresh on every step: a new end goal, a new
        subgoal and no attempt ever carried to its end. Passing ``state`` and ``episode_start`` back,
        as ``evaluate_policy`` does, stays the exact way (a new episode with the same goals and none
        reached yet cannot be told from the last one).
        """
        if self._last is None:
            return None
        state, goals, reached = self._last
        if goals.shape != batched["desired_goals"].shape:
            return None
        goal_axes = tuple(range(1, goals.ndim))
        restarted = np.any(goals != batched["desired_goals"], axis=goal_axes) | np.any(
            batched["reached"] < reached, axis=1
        )  # (n_envs,)
        state = state.copy()
        state[restarted] = self.actuator.initial_state(int(restarted.sum()), reached.shape[1])
        return state


class BoundedQNetwork(QNetwork):
    """SB3's ``QNetwork`` whose outputs can be clipped to ``[-q_bound, 0]`` (set on the target network).

    :param q_bound: magnitude of the lower bound.
    :param kwargs: forwarded to ``QNetwork``.
    """

    def __init__(self, *args: Any, q_bound: float, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if q_bound <= 0:
            raise ValueError(f"q_bound must be > 0, got {q_bound}")
        self.q_bound = float(q_bound)
        self.clip_output = False

    def forward(self, obs: PyTorchObs) -> th.Tensor:
        q_values = super().forward(obs)
        return q_values.clamp(-self.q_bound, 0.0) if self.clip_output else q_values

    def greedy_values(self, obs: PyTorchObs) -> th.Tensor:
        """``forward(obs).max(dim=1).values``, ``(batch,)``: the clamp applied after the max, to one value
        per row instead of every action's (the same numbers: the clamp is monotone), which on a level with
        one output per cell (2,209 on the m = 19 maze) is most of the clamp's work."""
        values = super().forward(obs).max(dim=1).values
        return values.clamp(-self.q_bound, 0.0) if self.clip_output else values


class BoundedDQNPolicy(DQNMultiInputPolicy):
    """DQN ``MultiInputPolicy`` of a goal level: bounded target network, pessimistic initial Q-values.

    :param q_bound: magnitude of the bound of the target network's Q-values.
    :param q_init: initial output bias of the Q-network, in ``[-q_bound, 0]``.
    :param kwargs: forwarded to SB3's DQN ``MultiInputPolicy``.
    """

    def __init__(self, *args: Any, q_bound: float, q_init: float | None = None, **kwargs: Any) -> None:
        self.q_bound = float(q_bound)
        self.q_init = -self.q_bound if q_init is None else float(q_init)
        if not -self.q_bound <= self.q_init <= 0:
            raise ValueError(f"q_init must be in [-q_bound, 0] = [{-self.q_bound}, 0], got {self.q_init}")
        super().__init__(*args, **kwargs)

    def make_q_net(self) -> QNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        network = BoundedQNetwork(**net_args, q_bound=self.q_bound).to(self.device)
        output_layer = [module for module in network.q_net if isinstance(module, nn.Linear)][-1]
        nn.init.constant_(output_layer.bias, self.q_init)
        return network

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        assert isinstance(self.q_net_target, BoundedQNetwork)
        self.q_net_target.clip_output = True

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(q_bound=self.q_bound, q_init=self.q_init)
        return data
