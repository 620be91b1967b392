"""Option-level views of a multi-goal environment, one per learner of the hierarchy.

Each learner of the hierarchy is an SB3 algorithm, which is built on an environment that defines its
observation and action spaces. These views define them:

* :class:`SelectorOptionEnv`: the selector's view: observation = the multi-goal observation, action =
  ``Discrete(n_goals)``, one step = one option. Built around an environment and a trained actuator it
  is a real environment: ``step(goal_index)`` runs the frozen actuator for one option, so a stock SB3
  or sb3-contrib algorithm can learn a selector on it (HRL-MG's own loop stays the fast path that
  trains both);
* :class:`GoalLevelEnv`: a goal-conditioned level's view: observation =
  ``{"observation": state, "desired_goal": goal}``, action = a subgoal (upper level) or a primitive
  action (bottom level), one step = one attempt or one primitive action. Spaces only: its steps are
  the hierarchy's (see its docstring); ``compute_reward`` is the level's vectorised goal test, so the
  view can also be used for relabelling outside the algorithm.
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_hrlmg.envs.core import GoalTest
from sb3_hrlmg.hierarchy.buffers import OptionOutcome, selector_reward

if TYPE_CHECKING:  # at run time imported where used: the actuator's levels import this module
    from sb3_hrlmg.hierarchy.actuator import GoalHierarchy

_DRIVEN_BY_HIERARCHY = (
    "{name} is the space definition of one level of the hierarchy: its steps are taken by the "
    "algorithm's option loop (HRLMG.learn), not by calling step()/reset() directly{hint}"
)


class _OptionView(gym.Env):
    _hint = ""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        raise RuntimeError(_DRIVEN_BY_HIERARCHY.format(name=type(self).__name__, hint=self._hint))

    def step(self, action: Any) -> Any:
        raise RuntimeError(_DRIVEN_BY_HIERARCHY.format(name=type(self).__name__, hint=self._hint))


class SelectorOptionEnv(_OptionView):
    """The selector's view: choose which of the ``n_goals`` desired goals the next option pursues.

    Given only an observation space it defines the selector's spaces (what HRL-MG builds its selector
    on). Given a multi-goal environment and a trained model it is an environment of its own, the
    selector's semi-MDP with the actuator frozen:

    * observation: the multi-goal observation, as the environment gives it (what HRL-MG's selector sees);
    * action: a goal index in ``[0, n_goals)``; ``step(goal_index)`` runs **one option**: the model's
      actuator pursues ``desired_goals[goal_index]`` one primitive step at a time, with HRL-MG's
      prediction rules (:meth:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy.actions` and
      :meth:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy.end_attempts`), until its top level's
      attempt ends: the chosen goal reached, its subgoal proposals used up, or, with the dynamic goal
      test, **any** not yet reached goal reached; or until the episode ends;
    * reward: paper Eq. 2, as HRL-MG's replay buffer computes it (+1 when the option accomplishes the
      mission, 0 when it reached the goal it is credited with, else -1). With the dynamic goal test an
      option that reached another goal first is credited with that goal (HRL-MG relabels the stored
      action to it, so its reward is 0); the action an algorithm stores is still the chosen one, which
      an environment cannot change: ``info["credited_goal"]`` gives HRL-MG's action for a buffer that
      wants the relabelled transition. The discount is the learner's own, per option (HRL-MG's
      ``selector_gamma``); ``info["primitive_steps"]`` gives an option's length for a per-step one;
    * terminated / truncated: the environment's, on the option's last primitive step.

    Choosing a goal already reached is allowed, as it must be for algorithms that cannot mask actions
    (stock ``DQN``): the actuator pursues that goal's position, and the option is credited with it only
    if the option reaches another goal on the way (else reward -1), costing the episode its steps, so a
    learner is taught to avoid it. HRL-MG's selector never makes that choice (it masks reached goals);
    :meth:`action_masks` gives the same mask to sb3-contrib's ``MaskablePPO``.

    :param env: the multi-goal environment (an instance with the package's observation layout), or only
        its ``Dict`` observation space for the spaces-only view (``reset`` and ``step`` then raise).
    :param actuator_model: the trained model whose actuator pursues the goals (an ``HRLMG`` or ``HAC``
        model, or the path of a saved one, loaded with :func:`sb3_hrlmg.load`); required with an
        environment. The actuator does not depend on the number of goals: a model trained on 2 goals
        can run the options of a 5-goal environment of the same family.
    :param deterministic: the actuator acts without exploration noise (as in evaluation); False: each
        level explores as in training (without subgoal testing).
    :param dynamic_goal_test: whether reaching any unreached goal ends the option (the paper's dynamic
        goal test); ``None``: the model's ``dynamic_goal_test`` (HRL-MG's; False for a model without one,
        as HAC, whose pursuits end on their own goal only).
    """

    _hint = "; SelectorOptionEnv(env, actuator_model) is a steppable environment"

    def __init__(
        self,
        env: gym.Env | spaces.Dict,
        actuator_model: Any = None,
        deterministic: bool = True,
        dynamic_goal_test: bool | None = None,
    ) -> None:
        if isinstance(env, spaces.Dict):
            if actuator_model is not None:
                raise ValueError(
                    "SelectorOptionEnv got an observation space and an actuator_model: pass the environment "
                    "itself to run options, or the observation space alone for the selector's spaces"
                )
            self.env: gym.Env | None = None
            observation_space = env
        elif isinstance(env, gym.Env):
            if actuator_model is None:
                raise ValueError(
                    "SelectorOptionEnv(env) needs actuator_model, the trained model (or its saved path) whose "
                    "actuator runs the options"
                )
            self.env = env
            observation_space = env.observation_space  # type: ignore[assignment]
        else:
            raise TypeError(
                f"env must be a multi-goal gymnasium.Env or its spaces.Dict observation space, got {type(env).__name__}"
            )
        for key in ("observation", "desired_goals", "reached"):
            if not isinstance(observation_space, spaces.Dict) or key not in observation_space.spaces:
                raise ValueError(
                    f"SelectorOptionEnv needs the package's multi-goal observation layout (a Dict with "
                    f"'observation', 'desired_goals' and 'reached'); got {observation_space}"
                )
        self.observation_space = observation_space
        self.n_goals = int(observation_space["reached"].n)  # type: ignore[attr-defined]
        self.action_space = spaces.Discrete(self.n_goals)
        self.deterministic = bool(deterministic)
        self.model: Any = None
        self.actuator: GoalHierarchy | None = None
        self.dynamic_goal_test = True if dynamic_goal_test is None else bool(dynamic_goal_test)
        self.render_mode = getattr(self.env, "render_mode", None)
        self._last_obs: dict[str, np.ndarray] | None = None
        self._episode_over = True
        if self.env is not None:
            self._attach(actuator_model, dynamic_goal_test)

    def _attach(self, actuator_model: Any, dynamic_goal_test: bool | None) -> None:
        """Load (when a path) and check the model whose actuator runs the options."""
        from sb3_hrlmg.hierarchy.actuator import GoalHierarchy

        if isinstance(actuator_model, str | pathlib.Path):
            from sb3_hrlmg.registry import load  # the registry imports the algorithms, which import this module

            actuator_model = load(actuator_model)
        actuator = getattr(actuator_model, "actuator", None)
        if not isinstance(actuator, GoalHierarchy):
            raise ValueError(
                f"actuator_model must be a model with a trained actuator (HRLMG, HAC) or its saved path, got "
                f"{type(actuator_model).__name__}"
            )
        assert self.env is not None and isinstance(self.observation_space, spaces.Dict)
        model_space, own_space = actuator_model.observation_space, self.observation_space
        differing = [
            f"{what} (model: {theirs}, environment: {mine})"
            for what, theirs, mine in (
                ("robot state shape", model_space["observation"].shape, own_space["observation"].shape),
                ("goal dimension", _goal_dim(model_space), _goal_dim(own_space)),
                ("primitive action space", actuator_model.action_space, self.env.action_space),
            )
            if theirs != mine
        ]
        if differing:
            raise ValueError(
                f"the actuator of {type(actuator_model).__name__} does not fit this environment: its "
                f"{'; '.join(differing)} differ; use a model trained on an environment of the same family"
            )
        self.model = actuator_model
        self.actuator = actuator
        if dynamic_goal_test is None:
            self.dynamic_goal_test = bool(getattr(actuator_model, "dynamic_goal_test", False))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if self.env is None:
            return super().reset(seed=seed, options=options)  # type: ignore[no-any-return]
        # seeds np_random, the actuator's exploration (and redraws) generator, with the environment
        gym.Env.reset(self, seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_obs = obs
        self._episode_over = False
        return obs, info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.env is None or self.actuator is None:
            return super().step(action)  # type: ignore[no-any-return]
        goal_index = self._goal_index(action)
        if self._episode_over or self._last_obs is None:
            raise RuntimeError(
                "SelectorOptionEnv.step() called before reset() or after the episode ended: call reset()"
            )
        env, actuator, obs = self.env, self.actuator, self._last_obs
        start_reached = np.asarray(obs["reached"], dtype=bool).copy()  # (n_goals,)
        rows = actuator.new_rows(1, int(obs["observation"].shape[-1]), self.n_goals)
        actuator.begin(rows, 0, np.array(obs["desired_goals"][goal_index], dtype=np.float64), goal_index)
        rows.testing[:] = self.deterministic  # no exploration anywhere, or everywhere (as HRL-MG's predict)
        dtype = env.action_space.dtype
        previous = start_reached
        terminated = truncated = False
        steps = 0
        info: dict[str, Any] = {}
        while True:
            states = np.asarray(obs["observation"], dtype=np.float64)[None]  # (1, state_dim)
            actions = actuator.actions(rows, states, self.np_random, training=False)
            obs, _, terminated, truncated, info = env.step(np.asarray(actions[0], dtype=dtype))
            steps += 1
            reached = np.asarray(obs["reached"], dtype=bool)
            newly_reached = (reached & ~previous)[None]  # (1, n_goals): end goals reached on this step
            previous = reached
            episode_done = np.array([terminated or truncated])
            next_states = np.asarray(obs["observation"], dtype=np.float64)[None]
            actuator.end_attempts(rows, next_states, newly_reached, episode_done, self.dynamic_goal_test)
            if episode_done[0] or not rows.active[-1, 0]:  # the top level's attempt ended: the option did
                break
        self._last_obs = obs
        self._episode_over = bool(terminated or truncated)
        option_reached = rows.newly_reached[0].copy()  # (n_goals,) bool
        first_reached = int(rows.first_reached[0])
        credited = goal_index
        if self.dynamic_goal_test and not option_reached[goal_index] and first_reached >= 0:
            credited = first_reached  # HRL-MG's relabelling of the selector's transition
        mission_done = bool(terminated and np.all(obs["reached"]))
        outcome = OptionOutcome(goal_index, option_reached, first_reached, mission_done, steps)
        option_info = {
            "chosen_goal": goal_index,
            "credited_goal": credited,
            "chose_reached_goal": bool(start_reached[goal_index]),
            "option_reached": option_reached,
            "primitive_steps": steps,
            "goals_reached": int(np.count_nonzero(obs["reached"])),
            "is_success": bool(info.get("is_success", mission_done)),
        }
        if "fell_over" in info:
            option_info["fell_over"] = bool(info["fell_over"])
        return (
            obs,
            selector_reward(outcome, credited),
            bool(terminated),
            bool(truncated and not terminated),
            option_info,
        )

    def _goal_index(self, action: Any) -> int:
        """``action`` as a goal index (a Python or NumPy integer, or a one-element array)."""
        value = np.asarray(action)
        if value.size == 1 and np.issubdtype(value.dtype, np.integer):
            index = int(value.reshape(()))
            if 0 <= index < self.n_goals:
                return index
        raise ValueError(
            f"goal_index (the action of SelectorOptionEnv.step) must be an integer in [0, {self.n_goals - 1}], "
            f"the index of one of the {self.n_goals} desired goals; got {action!r}"
        )

    def action_masks(self) -> np.ndarray:
        """The goals a masking selector may choose now: the unreached ones, ``(n_goals,)`` bool (all once
        every goal is reached, where nothing is chosen: a mask must allow some action)."""
        if self._last_obs is None:
            return np.ones(self.n_goals, dtype=bool)
        unreached = np.asarray(self._last_obs["reached"]) == 0
        return unreached if unreached.any() else np.ones(self.n_goals, dtype=bool)

    def render(self) -> Any:
        return None if self.env is None else self.env.render()

    def close(self) -> None:
        if self.env is not None:
            self.env.close()


def _goal_dim(observation_space: spaces.Dict) -> int:
    """The goal dimension of a multi-goal observation space (``desired_goals`` is ``(n_goals, goal_dim)``)."""
    shape = observation_space["desired_goals"].shape
    assert shape is not None
    return int(shape[-1])


class SelectorEvaluation(NamedTuple):
    """What a selector did over the episodes of :func:`evaluate_selector` (means per episode).

    :param episodes: the episodes played.
    :param success_rate: the share of episodes in which every goal was reached.
    :param goals_reached: goals reached per episode.
    :param primitive_steps: the episodes' length in primitive steps.
    :param options: options (selector decisions) per episode.
    :param reached_choices: decisions per episode that chose an already reached goal.
    """

    episodes: int
    success_rate: float
    goals_reached: float
    primitive_steps: float
    options: float
    reached_choices: float


def evaluate_selector(
    env: SelectorOptionEnv, choose: Callable[[dict[str, np.ndarray]], int], n_episodes: int, seed: int | None = 0
) -> SelectorEvaluation:
    """Play ``n_episodes`` episodes of ``env`` with the selector ``choose`` (observation -> goal index).

    The episodes are those of ``python -m sb3_hrlmg.enjoy --seed seed`` (the first reset seeded, the
    next ones continuing the environment's generator), so a model's published evaluation and a
    selector learned on its actuator meet the same episodes.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    totals = np.zeros(5)  # success, goals reached, primitive steps, options, reached choices
    for episode in range(n_episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        done = False
        info: dict[str, Any] = {}
        while not done:
            obs, _, terminated, truncated, info = env.step(choose(obs))
            done = terminated or truncated
            totals[2:] += (info["primitive_steps"], 1, info["chose_reached_goal"])
        totals[:2] += (info["is_success"], info["goals_reached"])
    means = totals / n_episodes
    return SelectorEvaluation(n_episodes, *(float(value) for value in means))


class GoalLevelEnv(_OptionView):
    """A goal-conditioned level's view (spaces only).

    Unlike the selector's, a level's transitions are not an environment's: where its goals come from
    (the level above), what it stores after an attempt (the hindsight action, the subgoal-test penalty)
    and when its attempt ends (a goal above reached) belong to the hierarchy, which
    :class:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy` owns; so this view defines the spaces and the
    goal test of the SB3 model of a level, and its steps are the algorithm's.

    :param state_space: the robot state space (the multi-goal observation's ``"observation"``).
    :param goal_space: the space of the goals this level is conditioned on.
    :param action_space: what this level outputs.
    :param goal_test: the goal test of ``goal_space``.
    """

    def __init__(
        self, state_space: spaces.Box, goal_space: spaces.Box, action_space: spaces.Space, goal_test: GoalTest
    ) -> None:
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(
                    state_space.low.astype(np.float32), state_space.high.astype(np.float32), dtype=np.float32
                ),
                "desired_goal": spaces.Box(
                    goal_space.low.astype(np.float32), goal_space.high.astype(np.float32), dtype=np.float32
                ),
            }
        )
        self.action_space = action_space
        self.goal_test = goal_test

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Sparse level reward (paper Eqs. 6-7), vectorised: 0 where reached, else -1."""
        return self.goal_test.reward(achieved_goal, desired_goal)


def episode_step_limit(venv: VecEnv) -> int:
    """The step limit the episodes of ``venv``'s (first) environment really have.

    The environment's own ``max_episode_steps`` or, when smaller, the limit of a Gymnasium
    ``TimeLimit`` around it: ``gym.make(id, max_episode_steps=50)`` adds such a wrapper and leaves
    the environment's own limit as it was, so reading only the latter would size the hierarchy for
    episodes longer than the ones it gets.

    :param venv: the algorithm's (one-environment) VecEnv.
    """
    limits = [int(venv.get_attr("max_episode_steps")[0])]
    if isinstance(venv, DummyVecEnv):
        wrapper = venv.envs[0]
        while isinstance(wrapper, gym.Wrapper):
            if isinstance(wrapper, TimeLimit):
                limits.append(int(wrapper._max_episode_steps))
            wrapper = wrapper.env
    else:  # the wrappers live in other processes: their spec records gym.make's limit
        spec = venv.get_attr("spec")[0]
        if spec is not None and spec.max_episode_steps is not None:
            limits.append(int(spec.max_episode_steps))
    return min(limits)
