"""Your own multi-goal task, written against the package's public contract only, trained with HRL-MG.

A dot in an 8 x 8 square moves by half its action each step and must visit ``n_goals`` points
(docs/extending.md explains each piece)::

    python examples/own_environment.py            # trains for 20,000 steps, then tests 50 episodes
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_hrlmg.envs import GoalSpec, GoalTest, MultiGoalTracker, Projection
from sb3_hrlmg.envs.core import multi_goal_observation_space


class DotMultiGoalEnv(gym.Env):
    """A dot at ``(x, y)`` in ``[-4, 4]^2``, actions ``(dx, dy)`` in ``[-1, 1]^2`` scaled by 0.5.

    :param n_goals: desired goals per episode.
    :param max_episode_steps: the episode's step limit (default: 30 per goal).
    """

    def __init__(self, n_goals: int = 2, max_episode_steps: int | None = None) -> None:
        self.n_goals = n_goals
        self.max_episode_steps = max_episode_steps or 30 * n_goals  # read by the algorithms
        square = spaces.Box(-4.0, 4.0, shape=(2,), dtype=np.float64)
        reached_within = GoalTest(np.array([0.4, 0.4]), "euclidean")  # a goal is reached within 0.4
        position = Projection.select((0, 1))  # the goals are the state's entries 0 and 1
        # end goals and subgoals: both positions, tested alike
        self.goal_spec = GoalSpec(square, position, reached_within, square, position, reached_within)
        self.observation_space = multi_goal_observation_space(square, square, n_goals)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.tracker = MultiGoalTracker(reached_within, n_goals)  # which goals are reached, and the info keys
        self.position = np.zeros(2)
        self.steps = 0

    def _observation(self) -> dict[str, np.ndarray]:
        return {
            "observation": self.position.copy(),
            "achieved_goal": self.position.copy(),
            "desired_goals": self.tracker.goals.copy(),
            "reached": self.tracker.reached.copy(),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        self.position = self.np_random.uniform(-1.0, 1.0, size=2)
        self.tracker.reset(self.np_random.uniform(-3.0, 3.0, size=(self.n_goals, 2)))
        self.steps = 0
        return self._observation(), {}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        self.position = np.clip(self.position + 0.5 * np.clip(action, -1.0, 1.0), -4.0, 4.0)
        self.steps += 1
        newly_reached = self.tracker.update(self.position)
        terminated = self.tracker.all_reached
        truncated = self.steps >= self.max_episode_steps and not terminated
        # info: is_success, goals_reached and newly_reached, which the algorithms read
        return self._observation(), float(newly_reached.sum()), terminated, truncated, self.tracker.info(newly_reached)


gym.register("DotMultiGoal-v0", entry_point=DotMultiGoalEnv)  # an id, so that n_actors can make it again

if __name__ == "__main__":
    from sb3_hrlmg import HRLMG
    from sb3_hrlmg.analysis.evaluation import run_episodes, summarize

    # a small task: smaller and fewer updates than the defaults (40 x 1,024 after every episode)
    model = HRLMG("DotMultiGoal-v0", seed=0, learning_starts=1_000, batch_size=256, gradient_steps=10, verbose=1)
    model.learn(20_000, log_interval=50)
    records = run_episodes(model, gym.make("DotMultiGoal-v0"), 50, seed=1)
    print(f"test success over 50 episodes: {summarize(records)['success_rate']['mean']:.2f}")
