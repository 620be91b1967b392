"""Any Gymnasium goal environment as a multi-goal task: :class:`MultiGoalAdapter`.

A goal environment in Gymnasium's convention (Gymnasium-Robotics' mazes and Fetch tasks, or your own)
observes a ``Dict`` of ``observation``, ``achieved_goal`` and ``desired_goal`` and has one goal per
episode. The adapter keeps the environment as its simulator and gives it the package's layout
(:mod:`sb3_hrlmg.envs.core`): ``n_goals`` desired goals per episode, drawn by a goal sampler, reached
in any order under the environment's own success threshold, with a step limit per goal and a
:class:`~sb3_hrlmg.envs.core.GoalSpec`. The wrapped environment's own reward, termination and goal are
not used: it only moves the robot.

The adapter is itself the unwrapped environment (``env.unwrapped.goal_spec`` is what the algorithms
read), so it holds the goal environment rather than wrapping it as a ``gym.Wrapper``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_hrlmg.envs import core

#: Keys of a goal environment's observation (Gymnasium's ``GoalEnv`` convention).
GOAL_ENV_KEYS = ("observation", "achieved_goal", "desired_goal")

#: ``sampler(np_random, n_goals, achieved_goal) -> (n_goals, goal_dim)``: the desired goals of an episode,
#: given the achieved goal of its first state.
GoalSampler = Callable[[np.random.Generator, int, np.ndarray], np.ndarray]

#: How often the default sampler redraws a goal that the start already reaches or that another goal is
#: too close to, before it gives up with an error.
_MAX_REDRAWS = 100


def check_goal_env(env: gym.Env) -> spaces.Dict:
    """The observation space of ``env`` when it is a goal environment, else a ValueError naming what is missing."""
    space = env.observation_space
    missing = [key for key in GOAL_ENV_KEYS if not isinstance(space, spaces.Dict) or key not in space.spaces]
    if missing:
        raise ValueError(
            f"env must be a goal environment: a Dict observation with keys {GOAL_ENV_KEYS}; {space} lacks {missing}"
        )
    assert isinstance(space, spaces.Dict)
    for key in GOAL_ENV_KEYS:
        box = space.spaces[key]
        if not isinstance(box, spaces.Box) or len(box.shape) != 1:
            raise ValueError(f"env's observation {key!r} must be a 1-D Box, got {box}")
    if space.spaces["achieved_goal"].shape != space.spaces["desired_goal"].shape:
        raise ValueError(
            "env's achieved_goal and desired_goal must have the same shape, got "
            f"{space.spaces['achieved_goal'].shape} and {space.spaces['desired_goal'].shape}"
        )
    if not callable(getattr(env.unwrapped, "compute_reward", None)):
        raise ValueError("env must be a goal environment with compute_reward(achieved_goal, desired_goal, info)")
    return space


def _check_positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _finite_box(name: str, box: spaces.Box, dim: int) -> spaces.Box:
    if not isinstance(box, spaces.Box) or box.shape != (dim,):
        raise ValueError(f"{name} must be a Box of shape ({dim},), got {box!r}")
    if not (np.all(np.isfinite(box.low)) and np.all(np.isfinite(box.high)) and np.all(box.low < box.high)):
        raise ValueError(f"{name} must have finite bounds with low < high in every dimension, got {box}")
    return spaces.Box(box.low.astype(np.float64), box.high.astype(np.float64), dtype=np.float64)


class MultiGoalAdapter(gym.Env):
    """A goal environment with ``n_goals`` desired goals per episode, in the package's multi-goal layout.

    * **State** (``observation``): the goal environment's ``achieved_goal`` followed by its
      ``observation``, so that the goals are the state's first ``goal_dim`` entries (a goal environment
      often leaves the position out of its ``observation``, as the AntMaze does).
    * **Goals**: ``reset`` draws ``n_goals`` desired goals with ``goal_sampler``; a goal is reached the
      first time the achieved goal passes ``goal_threshold`` (the environment's own success test, which the
      adapter checks against its ``compute_reward`` after the first reset); the episode terminates with
      reward 1.0 when every goal is reached and is truncated after ``max_steps_per_goal`` x ``n_goals``
      steps. ``info`` holds ``is_success``, ``goals_reached`` and ``newly_reached``.
    * **Subgoals**: by default what the goals are (position, same test); ``subgoal_indices`` (entries of
      the state), ``subgoal_space`` and ``subgoal_threshold`` (a box test) declare a larger one, as HAC's
      ant uses.

    ``reset(options={"goals": array})`` pins the episode's goals ``(n_goals, goal_dim)``.

    :param env: the goal environment (an instance); its reward, termination and truncation are ignored
        (the adapter tests the goals and counts the steps itself).
    :param n_goals: desired goals per episode (1: the environment's own task).
    :param goal_threshold: the success radius (``goal_test="euclidean"``) or per-dimension half-widths
        (``"box"``) of the environment's own goal test, e.g. 0.45 for the Gymnasium-Robotics mazes.
    :param goal_test: ``"euclidean"`` or ``"box"``.
    :param goal_space: the bounds of the goals, where the environment's ``desired_goal`` space is unbounded.
    :param goal_sampler: draws an episode's goals (see :data:`GoalSampler`); ``None``: the environment's own
        goal distribution, one extra ``reset`` of the environment per goal beyond the first, redrawn where the
        start already reaches a goal or two goals are not distinct under the goal test.
    :param max_steps_per_goal: the step limit per goal; ``None``: the environment's registered step limit.
    :param max_episode_steps: the episode's step limit; ``None``: ``max_steps_per_goal`` x ``n_goals`` (as the
        package's own environments count it).
    :param subgoal_indices: state entries of a subgoal; ``None``: the goal's.
    :param subgoal_space: the bounds of the subgoals (with ``subgoal_indices``).
    :param subgoal_threshold: the box test of the subgoals, one half-width per subgoal entry (with
        ``subgoal_indices``).
    :param check_threshold: check ``goal_threshold`` against the environment's ``compute_reward`` after the
        first reset (a sparse reward is needed for that); False skips the check.
    :param subgoal_free_space: where a subgoal may lie (a :class:`~sb3_hrlmg.envs.core.FreeSpace` over
        subgoal entries, e.g. a maze's free cells), for ``free_space_subgoals=True``; ``None``: anywhere.
    """

    def __init__(
        self,
        env: gym.Env,
        n_goals: int = 1,
        goal_threshold: float | Sequence[float] = 0.05,
        goal_test: str = "euclidean",
        goal_space: spaces.Box | None = None,
        goal_sampler: GoalSampler | None = None,
        max_steps_per_goal: int | None = None,
        max_episode_steps: int | None = None,
        subgoal_indices: Sequence[int] | None = None,
        subgoal_space: spaces.Box | None = None,
        subgoal_threshold: Sequence[float] | None = None,
        check_threshold: bool = True,
        subgoal_free_space: core.FreeSpace | None = None,
    ) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError(f"env must be a gymnasium.Env (a goal environment), got {env!r}")
        inner_space = check_goal_env(env)
        self.goal_env = env
        self.n_goals = _check_positive_int("n_goals", n_goals)
        inner_goals: spaces.Box = inner_space.spaces["desired_goal"]  # type: ignore[assignment]
        inner_observations: spaces.Box = inner_space.spaces["observation"]  # type: ignore[assignment]
        goal_dim, observation_dim = int(inner_goals.shape[0]), int(inner_observations.shape[0])
        self._goal_dim = goal_dim

        if goal_space is None:
            if not (np.all(np.isfinite(inner_goals.low)) and np.all(np.isfinite(inner_goals.high))):
                raise ValueError(
                    "goal_space must be given: the environment's desired_goal space is unbounded "
                    f"({inner_goals}), and the hierarchy's subgoal levels need finite bounds"
                )
            goal_space = inner_goals
        goal_space = _finite_box("goal_space", goal_space, goal_dim)
        threshold = np.asarray(goal_threshold, dtype=np.float64)
        goal_check = core.make_goal_test(np.ones(goal_dim), goal_test, threshold)

        if max_steps_per_goal is None:
            spec_limit = env.spec.max_episode_steps if env.spec is not None else None
            if spec_limit is None:
                raise ValueError("max_steps_per_goal must be given: the environment has no registered step limit")
            max_steps_per_goal = spec_limit
        self.max_steps_per_goal = _check_positive_int("max_steps_per_goal", max_steps_per_goal)
        # read by the algorithms (their horizon is sized from the limit per goal)
        self.max_episode_steps = core.check_max_episode_steps(max_episode_steps, self.max_steps_per_goal * self.n_goals)

        state_dim = goal_dim + observation_dim
        goal_projection = core.Projection(tuple(range(goal_dim)), goal_space.low, goal_space.high)
        if subgoal_indices is None:
            if subgoal_space is not None or subgoal_threshold is not None:
                raise ValueError("subgoal_space and subgoal_threshold need subgoal_indices (the state entries)")
            sub_space, sub_projection, sub_test = goal_space, goal_projection, goal_check
        else:
            indices = tuple(int(i) for i in subgoal_indices)
            if not indices or any(not 0 <= i < state_dim for i in indices):
                raise ValueError(f"subgoal_indices must be entries of the {state_dim}-D state, got {subgoal_indices!r}")
            if subgoal_space is None or subgoal_threshold is None:
                raise ValueError("subgoal_indices need subgoal_space and subgoal_threshold")
            sub_space = _finite_box("subgoal_space", subgoal_space, len(indices))
            sub_projection = core.Projection(indices, sub_space.low, sub_space.high)
            sub_threshold = np.asarray(subgoal_threshold, dtype=np.float64)
            if sub_threshold.shape != (len(indices),):
                raise ValueError(
                    f"subgoal_threshold must have one value per subgoal entry ({len(indices)}), "
                    f"got {subgoal_threshold!r}"
                )
            sub_test = core.GoalTest(sub_threshold)
        if subgoal_free_space is not None:
            if not isinstance(subgoal_free_space, core.FreeSpace):
                raise ValueError(
                    f"subgoal_free_space must be a sb3_hrlmg.envs.FreeSpace or None, got {subgoal_free_space!r}"
                )
            if max(subgoal_free_space.indices) >= sub_space.shape[0]:
                raise ValueError(
                    f"subgoal_free_space bounds subgoal entries {subgoal_free_space.indices}, but subgoals have "
                    f"{sub_space.shape[0]} entries"
                )
        self.goal_spec = core.GoalSpec(
            goal_space,
            goal_projection,
            goal_check,
            sub_space,
            sub_projection,
            sub_test,
            subgoal_free_space=subgoal_free_space,
        )

        state_space = spaces.Box(-np.inf, np.inf, shape=(state_dim,), dtype=np.float64)
        self.observation_space = core.multi_goal_observation_space(state_space, goal_space, self.n_goals)
        self.action_space = env.action_space
        self.render_mode = env.render_mode
        self.metadata = dict(env.metadata)
        self.goal_sampler = goal_sampler
        self.check_threshold = bool(check_threshold)
        self.tracker = core.MultiGoalTracker(goal_check, self.n_goals)
        self.elapsed_steps = 0
        self._state = np.zeros(state_dim)
        self._achieved = goal_projection(self._state)
        self._needs_reset = True
        self._warned_clipping = False

    # --- the pieces a subclass may replace -------------------------------------------------------

    def _start_episode(self, seed: int | None, options: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Reset the goal environment and draw the goals: its first observation dict and ``(n_goals, goal_dim)``.

        Pinned goals (``options["goals"]``) are checked by :meth:`reset`; here they are taken as given.
        """
        if "goals" in options:
            first, _ = self.goal_env.reset(seed=seed)
            return first, np.asarray(options["goals"], dtype=np.float64)
        if self.goal_sampler is not None:
            first, _ = self.goal_env.reset(seed=seed)
            start_goal = self.goal_spec.goal_projection(self._inner_state(first))
            return first, np.asarray(self.goal_sampler(self.np_random, self.n_goals, start_goal), dtype=np.float64)
        return self._goals_from_resets(seed)

    def _goals_from_resets(self, seed: int | None) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The environment's own goal distribution: the desired goals of ``n_goals`` resets, the last one the start.

        Redrawn (all of them) where the start already reaches a goal or two goals are not distinct.
        """
        test = self.goal_spec.goal_test
        for _ in range(_MAX_REDRAWS):
            goals = []
            for _ in range(self.n_goals):
                first, _ = self.goal_env.reset(seed=seed)
                seed = None  # seeded once, at the episode's first reset
                goals.append(np.asarray(first["desired_goal"], dtype=np.float64))
            stacked = np.stack(goals)
            start_goal = self.goal_spec.goal_projection(self._inner_state(first))
            apart = all(bool(test.distinct(stacked[i], stacked[:i]).all()) for i in range(1, self.n_goals))
            if apart and not bool(test(start_goal, stacked).any()):
                return first, stacked
        raise RuntimeError(
            f"the environment's own goals were not {self.n_goals} distinct goals away from the start in "
            f"{_MAX_REDRAWS} draws; pass a goal_sampler or fewer n_goals"
        )

    def _add_info(self, info: dict[str, Any]) -> None:
        """Add a subclass's entries to a step's ``info``."""

    def _terminated(self, terminated: bool, info: dict[str, Any]) -> bool:
        """Whether the episode ends here (a subclass may end it earlier, on a fall)."""
        return terminated

    def _on_reset(self) -> None:
        """Called at the end of every ``reset`` (markers, for example)."""

    def _on_step(self, newly_reached: np.ndarray) -> None:
        """Called at the end of every ``step``."""

    # --- the environment ----------------------------------------------------------------------

    @property
    def goals(self) -> np.ndarray:
        """The current episode's desired goals, ``(n_goals, goal_dim)`` (a copy)."""
        return self.tracker.goals.copy()

    @property
    def reached(self) -> np.ndarray:
        """Which goals are reached so far, ``(n_goals,)`` int8 (a copy)."""
        return self.tracker.reached.copy()

    def _observation(self) -> dict[str, np.ndarray]:
        return {
            "observation": self._state.copy(),
            "achieved_goal": self._achieved.copy(),
            "desired_goals": self.tracker.goals.copy(),
            "reached": self.tracker.reached.copy(),
        }

    @staticmethod
    def _inner_state(inner: Mapping[str, np.ndarray]) -> np.ndarray:
        """The state ``(goal_dim + observation_dim,)``: the goal environment's achieved goal, then its observation."""
        return np.concatenate([inner["achieved_goal"], inner["observation"]]).astype(np.float64)

    def _set_state(self, inner: Mapping[str, np.ndarray]) -> None:
        self._state = self._inner_state(inner)
        self._achieved = self.goal_spec.goal_projection(self._state)  # (goal_dim,), once per step

    def _check_options(self, options: dict[str, Any] | None) -> dict[str, Any]:
        if options is None:
            return {}
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict or None, got {type(options).__name__}")
        unknown = set(options) - set(self.reset_option_keys)
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; accepted: {list(self.reset_option_keys)}")
        return options

    #: keys accepted by ``reset(options=...)``
    reset_option_keys: tuple[str, ...] = ("goals",)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = self._check_options(options)
        if "goals" in options:
            pinned = np.asarray(options["goals"], dtype=np.float64)
            if pinned.shape != (self.n_goals, self._goal_dim) or not np.all(np.isfinite(pinned)):
                raise ValueError(
                    f"options['goals'] must be finite, of shape {(self.n_goals, self._goal_dim)}, got {pinned.tolist()}"
                )
        first, goals = self._start_episode(seed, options)
        if goals.shape != (self.n_goals, self._goal_dim):
            raise ValueError(f"goal_sampler must return shape {(self.n_goals, self._goal_dim)}, got {goals.shape}")
        self._set_state(first)
        if self.check_threshold:
            self._check_threshold_once(goals[0])
        self.tracker.reset(goals)
        self.elapsed_steps = 0
        self.tracker.update(self._achieved)
        if self.tracker.all_reached:
            source = "options['goals']" if "goals" in options else "goal_sampler"
            raise ValueError(
                f"{source}: the start already reaches every goal (the episode would be over before it starts)"
            )
        self._needs_reset = False
        self._on_reset()
        info = self.tracker.info(np.zeros(self.n_goals, dtype=bool))
        self._add_info(info)
        return self._observation(), info

    def _check_threshold_once(self, goal: np.ndarray) -> None:
        """Check the goal test against the environment's ``compute_reward`` at and beyond the threshold."""
        self.check_threshold = False
        test = self.goal_spec.goal_test
        step = np.zeros_like(goal)
        step[0] = test.threshold[0]
        inside, outside = goal + 0.99 * step, goal + 1.01 * step
        compute_reward = self.goal_env.unwrapped.compute_reward  # type: ignore[attr-defined]
        rewards = [float(np.asarray(compute_reward(point, goal, {}))) for point in (goal, inside, outside)]
        if not (rewards[0] == rewards[1] > rewards[2]):
            raise ValueError(
                f"goal_threshold {test.threshold[0]} is not the environment's success threshold: its "
                f"compute_reward gives {rewards[0]} at the goal, {rewards[1]} just inside and {rewards[2]} just "
                "outside (a sparse reward changes at the threshold); pass the environment's threshold, or "
                "check_threshold=False for a dense reward"
            )

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("reset() must be called before step(), and again once an episode has ended")
        action = np.asarray(action, dtype=np.float64)
        if isinstance(self.action_space, spaces.Box):
            if action.shape != self.action_space.shape:
                raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
            clipped = np.clip(action, self.action_space.low, self.action_space.high)
            if not self._warned_clipping and not np.array_equal(clipped, action):
                self._warned_clipping = True
                warnings.warn(
                    f"an action outside the action space [{self.action_space.low}, {self.action_space.high}] was "
                    "clipped (warned once per environment)",
                    stacklevel=2,
                )
            action = clipped
        inner, _, _, _, _ = self.goal_env.step(action)
        self._set_state(inner)
        self.elapsed_steps += 1
        newly_reached = self.tracker.update(self._achieved)
        terminated = self.tracker.all_reached
        truncated = self.elapsed_steps >= self.max_episode_steps and not terminated
        info = self.tracker.info(newly_reached)
        self._add_info(info)
        terminated = self._terminated(terminated, info)
        self._needs_reset = terminated or truncated
        reward = 1.0 if self.tracker.all_reached else 0.0
        self._on_step(newly_reached)
        return self._observation(), reward, terminated, truncated, info

    def render(self) -> Any:
        return self.goal_env.render()

    def close(self) -> None:
        self.goal_env.close()
