"""Tabular Q-learning for the discrete multi-goal maze (the paper's Fig. 4 baseline)."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_hrlmg.common.conventions import env_and_policy
from sb3_hrlmg.common.logger import dump_episode_logs, record_finished_episodes
from sb3_hrlmg.common.persistence import CheckedLoad, check_env_set
from sb3_hrlmg.common.vec_env import step_env
from sb3_hrlmg.envs.core import MULTI_GOAL_KEYS, check_multi_goal_space, goal_reward
from sb3_hrlmg.envs.maze import Maze2DMultiGoalEnv
from sb3_hrlmg.hierarchy.option_env import episode_step_limit
from sb3_hrlmg.hierarchy.selectors import first_unreached_goal
from sb3_hrlmg.hierarchy.settings import check_seed

SelfQLearning = TypeVar("SelfQLearning", bound="QLearning")

#: uniform random numbers drawn from the generator at a time while learning
_RANDOM_CHUNK = 65_536
#: the ``info`` of an agent whose episode goes on (read-only: one object for all of them)
_NO_INFO: Mapping[str, Any] = MappingProxyType({})
#: the most agents ``QLearning(n_agents=...)`` trains side by side
MAX_AGENTS = 65_536


@dataclass
class _Agents:
    """The episodes of :class:`QLearning`'s ``n_agents`` agents (free-cell numbers throughout).

    :param cell: each agent's cell, int ``(K,)``.
    :param goals: its goals in listed order, int ``(K, n_goals)``.
    :param reached: its reached mask, bool ``(K, n_goals)``.
    :param elapsed: the steps of its episode so far, int ``(K,)``.
    """

    cell: np.ndarray
    goals: np.ndarray
    reached: np.ndarray
    elapsed: np.ndarray


def _step_agents(
    agents: _Agents, actions: np.ndarray, moves: np.ndarray, reach: np.ndarray, max_steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One step of every agent, by ``Maze2DMultiGoalEnv.step``'s rules, in place on ``agents``.

    The agent moves to ``moves[cell, action]`` (a move into a wall stays); a goal is reached the
    first time the agent stands on a cell that passes its test (``reach[cell, goal cell]``),
    whichever goal it was heading for; the episode terminates when all goals are reached (reward 0,
    else -1) and truncates, unterminated, at ``max_steps`` steps.

    :return: ``newly`` reached goals ``(K, n_goals)``, goals reached so far ``(K,)``, ``terminated``
        and ``truncated`` ``(K,)`` and the rewards ``(K,)``.
    """
    agents.cell = moves[agents.cell, actions]
    agents.elapsed += 1
    hit = reach[agents.cell[:, None], agents.goals]  # (K, n_goals): the goals this cell reaches
    newly = hit & ~agents.reached
    agents.reached |= hit
    n_reached = agents.reached.sum(axis=1)
    terminated = n_reached == agents.reached.shape[1]
    truncated = ~terminated & (agents.elapsed >= max_steps)
    return newly, n_reached, terminated, truncated, np.where(terminated, 0.0, -1.0)


class _AgentObservations(Mapping[str, np.ndarray]):
    """The observations of a batch of agents in the maze's ``Dict`` layout, each entry built on access.

    The agents' cells, goals and reached masks are copied at construction; the entries
    (``(batch, ...)`` arrays, as a VecEnv gives them) are looked up when read.
    """

    _KEYS = ("observation", "achieved_goal", "desired_goals", "reached")

    def __init__(
        self, rows: np.ndarray, cell_xy: np.ndarray, cell: np.ndarray, goals: np.ndarray, reached: np.ndarray
    ) -> None:
        self._rows, self._xy = rows, cell_xy
        self._cell, self._goals, self._reached = cell.copy(), goals.copy(), reached.copy()

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "observation":
            return self._rows[self._cell]
        if key == "achieved_goal":
            return self._xy[self._cell]
        if key == "desired_goals":
            return self._xy[self._goals]
        if key == "reached":
            return self._reached.astype(np.int8)
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._KEYS)

    def __len__(self) -> int:
        return len(self._KEYS)


def maze_cell_index(size: int, free_cells: np.ndarray) -> np.ndarray:
    """Map every cell ``y * size + x`` of a ``size x size`` maze to its free-cell number (-1 on walls).

    :param size: the grid side n.
    :param free_cells: int ``(k, 2)`` rows ``(x, y)``, as ``Maze2DMultiGoalEnv.free_cells()`` lists them.
    :return: int64 ``(size * size,)``; free cells are numbered ``0 .. k-1`` in the listed order.
    """
    cells = np.asarray(free_cells, dtype=np.int64).reshape(-1, 2)
    index = np.full(size * size, -1, dtype=np.int64)
    index[cells[:, 1] * size + cells[:, 0]] = np.arange(cells.shape[0])
    return index


class TabularPolicy(BasePolicy):
    """The Q-table of :class:`QLearning` and its greedy policy.

    The table is indexed ``[agent, target, action]``, where ``agent`` and ``target`` number free
    cells (``cell_index``, saved with the table): the tabular state is the agent's cell and the cell
    of the next unreached goal in listed order (see :class:`QLearning`).

    :param observation_space: the maze's multi-goal ``Dict`` observation space.
    :param action_space: ``Discrete(4)``.
    :param lr_schedule: unused (SB3's policy signature); the learning rate is the algorithm's.
    :param maze_size: the grid side n.
    :param n_free_cells: number of free cells of the layout.
    """

    q_table: th.Tensor
    cell_index: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule | None = None,
        maze_size: int = 11,
        n_free_cells: int = 1,
    ) -> None:
        super().__init__(observation_space, action_space)
        assert isinstance(action_space, spaces.Discrete)
        self.maze_size = int(maze_size)
        self.n_free_cells = int(n_free_cells)
        shape = (self.n_free_cells, self.n_free_cells, int(action_space.n))
        self.register_buffer("q_table", th.zeros(shape, dtype=th.float64))
        self.register_buffer("cell_index", th.full((self.maze_size * self.maze_size,), -1, dtype=th.int64))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(maze_size=self.maze_size, n_free_cells=self.n_free_cells)
        return data

    def cells(self, points: np.ndarray) -> np.ndarray:
        """Free-cell numbers of cells ``(..., 2)`` given as ``(x, y)``; a ValueError off the free cells."""
        xy = np.rint(np.asarray(points, dtype=np.float64)).astype(np.int64)
        n = self.maze_size
        inside = np.all((xy >= 0) & (xy < n), axis=-1)
        flat = np.where(inside, xy[..., 1] * n + xy[..., 0], 0)
        index = np.where(inside, self.cell_index.numpy()[flat], -1)
        if np.any(index < 0):
            raise ValueError(
                "an observed cell is not a free cell of the maze this Q-table was built for "
                "(same m, layout, maze_seed, loop_fraction and obstacle_density are needed)"
            )
        return index

    def state_keys(self, observation: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The tabular state of a batch of observations: ``(agent cells, target cells)``, int ``(batch,)``.

        The target is :func:`~sb3_hrlmg.hierarchy.selectors.first_unreached_goal`: the first goal of
        ``desired_goals`` not yet reached, the last goal when all are (a terminal observation).
        """
        achieved = np.asarray(observation["achieved_goal"]).reshape(-1, 2)
        goals = np.asarray(observation["desired_goals"])
        goals = goals.reshape(achieved.shape[0], -1, 2)
        reached = np.asarray(observation["reached"]).reshape(achieved.shape[0], -1)
        target = goals[np.arange(goals.shape[0]), first_unreached_goal(reached)]
        return self.cells(achieved), self.cells(target)

    def q_values(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Q-values ``(batch, n_actions)`` of a batch of observations (a view into the table)."""
        agent, target = self.state_keys(observation)
        return self.q_table.numpy()[agent, target]

    def forward(self, obs: dict[str, th.Tensor], deterministic: bool = True) -> th.Tensor:  # type: ignore[override]
        return self._predict(obs, deterministic)

    def _predict(self, observation: dict[str, th.Tensor], deterministic: bool = True) -> th.Tensor:  # type: ignore[override]
        values = self.q_values({key: value.cpu().numpy() for key, value in observation.items()})
        return th.as_tensor(values.argmax(axis=1))


class QLearning(CheckedLoad):
    """Tabular Q-learning (Watkins & Dayan, 1992) for ``Maze2DMultiGoal-v0``, the HRL-MG paper's Fig. 4 baseline.

    Tabular state: the pair (agent cell, cell of the next unreached goal in the environment's listed
    order), the same "listed order" rule as the HAC and DDPG+HER baselines. With goals redrawn
    every episode, the full state (agent cell, all goal cells, reached mask) has about
    ``cells**(n_goals + 1) * 2**n_goals`` values, far too many for a table; the pair keeps
    ``cells x cells x 4`` entries (free cells numbered once, plain integer indexing) and is what a
    policy that takes the goals in listed order needs: goals passed on the way count as reached
    (the environment's rule) and are skipped. The local wall view is not part of the key (the cell
    determines it).

    The episode is learnt as a sequence of segments, one per target (``goal_segments=True``, the
    default): the reward is the goal test's sparse reward for the current target (0 on the step
    that reaches it, -1 on every other step, the DDPG+HER baseline's reward), and a segment ends
    when its target is reached. Then ``Q[agent, target]`` is the (discounted, negated) number of
    steps to the target, which the key determines: the key is Markov for the segment. Bootstrapping
    across a target switch instead (``goal_segments=False``, plain Q-learning on the maze's reward
    of -1 per step until all goals are reached) makes the value of a key depend on the goals left
    after the target, which the key does not hold: the same key then gets returns that differ by
    the length of the rest of the episode, and learning is much slower.

    Update, one per step: ``Q[s, a] += alpha * (target - Q[s, a])`` with ``target = r`` when the
    segment (or, without segments, the episode) ends and ``r + gamma * max_a' Q[s', a']``
    otherwise; truncation at the step limit bootstraps. The table starts at 0, which is optimistic
    under these rewards. Exploration: epsilon-greedy, epsilon decaying linearly from
    ``exploration_initial_eps`` to ``exploration_final_eps`` over ``exploration_fraction`` of the
    run; greedy ties go to the lowest action. The environment (one, in a ``DummyVecEnv``) is
    stepped directly, with auto-reset and its ``Monitor`` episode statistics (which report the
    maze's own reward).

    Logged scalars: ``rollout/success_rate``, ``rollout/goals_reached``, ``rollout/ep_len_mean``,
    ``rollout/ep_rew_mean``, ``train/epsilon``, ``train/learning_rate``, ``time/fps``.

    :param env: the maze (an id or an instance, ``Discrete(4)`` actions and the package's
        multi-goal observation layout). ``None`` only when loading. SB3's positional order
        ``QLearning("TabularPolicy", env)`` is accepted too.
    :param policy: "TabularPolicy" (kept for SB3/RL Zoo construction).
    :param learning_rate: step size alpha in (0, 1], or an SB3 schedule of the remaining progress
        (read once per episode). Default 1: the maze is deterministic and, with goal segments, so
        is every key's transition, so the last sample is exact; use less with ``goal_segments=False``.
    :param gamma: discount factor in [0, 1].
    :param goal_segments: learn each stretch towards one target as its own episode (see above);
        False: plain Q-learning on the maze's reward, bootstrapping across target switches.
    :param n_agents: agents trained side by side, an integer in ``[1, 65536]``. 1 (the default) steps the
        environment itself, as described above. More: ``n_agents`` agents walk the environment's layout
        in numpy, one vector step moving all of them (see :meth:`learn`), much faster per step; the
        environment then only provides the layout, the drawing of starts and goals
        (:meth:`Maze2DMultiGoalEnv.draw_episodes`, with its random stream) and ``predict``'s inputs.
    :param exploration_fraction: share of training over which epsilon decays, in [0, 1].
    :param exploration_initial_eps: initial epsilon, in [0, 1].
    :param exploration_final_eps: final epsilon, in [0, 1]; also the epsilon of ``predict`` with
        ``deterministic=False`` after training.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log folder (None: no TensorBoard).
    :param policy_kwargs: unused placeholder kept for SB3/RL Zoo compatibility (must be empty).
    :param verbose: 0 silent, 1 training logs, 2 debug.
    :param seed: seed of the exploration and of the environment.
    :param device: ignored: the table always lives on the CPU.
    :param _init_setup_model: build the table at construction (False only for loading).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"TabularPolicy": TabularPolicy}
    policy: TabularPolicy

    def __init__(
        self,
        env: GymEnv | str | None = None,
        policy: str | type[TabularPolicy] = "TabularPolicy",
        learning_rate: float | Schedule = 1.0,
        gamma: float = 0.99,
        goal_segments: bool = True,
        n_agents: int = 1,
        exploration_fraction: float = 0.5,
        exploration_initial_eps: float = 1.0,
        exploration_final_eps: float = 0.05,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "cpu",
        _init_setup_model: bool = True,
    ) -> None:
        if policy_kwargs:
            raise ValueError("QLearning takes no policy_kwargs: the table's size follows from the maze")
        seed = check_seed(seed, "QLearning")
        env, policy = env_and_policy(env, policy, self.policy_aliases)
        super().__init__(
            policy=policy,  # type: ignore[arg-type]
            env=env,
            learning_rate=learning_rate,
            policy_kwargs=None,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device="cpu",
            support_multi_env=False,
            seed=seed,
            supported_action_spaces=None,  # Discrete(4) only: checked with a ValueError in _read_environment
        )
        self.gamma = gamma
        self.goal_segments = goal_segments
        self.n_agents = n_agents
        self.exploration_fraction = exploration_fraction
        self.exploration_initial_eps = exploration_initial_eps
        self.exploration_final_eps = exploration_final_eps
        self.exploration_rate = exploration_initial_eps
        self.maze_size = 0
        self.n_free_cells = 0
        self._env_cell_index: np.ndarray | None = None
        self._recent_goals_reached: deque[int] = deque(maxlen=stats_window_size)
        #: the episodes of the ``n_agents > 1`` agents between ``learn`` calls (not saved)
        self._agents: _Agents | None = None
        if self.env is not None:
            self._read_environment()
        if _init_setup_model:
            self._setup_model()

    # --------------------------------------------------------------- set-up
    def _read_environment(self) -> None:
        assert self.env is not None
        space = check_multi_goal_space(self.observation_space, "QLearning")
        if not isinstance(self.action_space, spaces.Discrete) or self.action_space.n != 4:
            raise ValueError(f"QLearning is for the maze's Discrete(4) actions, got {self.action_space}")
        if space["achieved_goal"].shape != (2,):
            raise ValueError(
                f"QLearning needs maze cells (x, y) as goals, got goal shape {space['achieved_goal'].shape}"
            )
        try:
            size = int(self.env.get_attr("size")[0])
            free_cells = np.asarray(self.env.get_attr("free_cells")[0]())
        except AttributeError:
            raise ValueError(
                "QLearning is for Maze2DMultiGoal-v0: the environment must expose the maze's `size` and `free_cells()`"
            ) from None
        self._env_cell_index = maze_cell_index(size, free_cells)
        self.maze_size = size
        self.n_free_cells = int(free_cells.shape[0])

    def _check_arguments(self) -> None:
        rates = (
            [self.learning_rate(1.0), self.learning_rate(0.0)] if callable(self.learning_rate) else [self.learning_rate]
        )
        for rate in rates:
            if isinstance(rate, bool) or not isinstance(rate, int | float | np.number) or not 0.0 < rate <= 1.0:
                raise ValueError(f"learning_rate (the step size alpha) must be in (0, 1], got {rate!r}")
        n_agents = self.n_agents
        if isinstance(n_agents, bool) or not isinstance(n_agents, int | np.integer) or not 1 <= n_agents <= MAX_AGENTS:
            raise ValueError(
                f"n_agents (agents trained side by side) must be an integer in [1, {MAX_AGENTS}], got {n_agents!r}"
            )
        self.n_agents = int(n_agents)
        if not isinstance(self.goal_segments, bool | np.bool_):
            raise ValueError(f"goal_segments must be True or False, got {self.goal_segments!r}")
        for name in ("gamma", "exploration_fraction", "exploration_initial_eps", "exploration_final_eps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number) or not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")

    def _setup_model(self) -> None:
        if self.n_free_cells < 1:
            raise ValueError("QLearning needs an environment (or a saved model) to size its table from")
        self._check_arguments()
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        if not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(self.seed)
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            maze_size=self.maze_size,
            n_free_cells=self.n_free_cells,
        )
        if self._env_cell_index is not None and self._env_cell_index.shape == self.policy.cell_index.shape:
            self.policy.cell_index.copy_(th.as_tensor(self._env_cell_index))

    @property
    def q_table(self) -> np.ndarray:
        """The Q-table ``[agent cell, target cell, action]`` (a numpy view, shared with the policy)."""
        return self.policy.q_table.numpy()

    @property
    def _single_env(self) -> gym.Env:
        if not isinstance(self.env, DummyVecEnv) or self.env.num_envs != 1:
            raise ValueError(
                "QLearning trains on one environment in a DummyVecEnv (what passing an env or an env id gives); "
                f"got {type(self.env).__name__}"
            )
        return self.env.envs[0]

    def _setup_learn(self, *args: Any, **kwargs: Any) -> tuple[int, BaseCallback]:
        check_env_set(self)
        self._read_environment()
        assert self._env_cell_index is not None
        if not np.array_equal(self._env_cell_index, self.policy.cell_index.numpy()):
            raise ValueError(
                "the environment's maze layout differs from the one this Q-table was built for "
                "(same m, layout, maze_seed, loop_fraction and obstacle_density are needed)"
            )
        return super()._setup_learn(*args, **kwargs)

    # --------------------------------------------------------------- training
    def learn(
        self: SelfQLearning,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 100,
        tb_log_name: str = "QLearning",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfQLearning:
        """Train for ``total_timesteps`` environment steps.

        With ``n_agents`` K > 1, every vector step moves all K agents at once (numpy over the
        agents): the environment's transition table (:meth:`Maze2DMultiGoalEnv.transition_table`),
        its reached rule (a goal counts the first time an agent stands on a cell that passes the
        goal's test, whichever goal it was heading for), its step limit (the maze's own, or a
        smaller ``TimeLimit``'s; truncation bootstraps) and,
        for every episode that ends, a new start and goals drawn by the environment's own code
        (:meth:`Maze2DMultiGoalEnv.draw_episodes`, with its ``np_random``). The TD targets are the
        ones above, epsilon is read once per vector step from ``num_timesteps``, and the K updates
        are one fancy-indexed write into the table: each reads the table as it was before the step,
        and when two agents update the same entry on the same step one of the writes wins (numpy
        keeps the last) instead of both being applied in turn. ``num_timesteps`` grows by K per
        vector step, so the last one may end up to K - 1 steps past ``total_timesteps``. The
        agents' episodes go on across ``learn`` calls (``reset_num_timesteps=False``); a fresh run,
        and a loaded model (the episodes are not saved), start new ones.

        :param total_timesteps: environment steps to train for (agent steps with ``n_agents > 1``).
        :param callback: SB3 callback(s), called after every step (``locals`` hold ``new_obs``,
            ``rewards``, ``dones`` and ``infos``, each a list over the one environment). With
            ``n_agents`` K > 1, after every vector step, with batched ``locals`` as a VecEnv of K
            environments gives them: ``new_obs`` (dict of ``(K, ...)`` arrays, a new episode's first
            observation where one ended), ``rewards`` and ``dones`` ``(K,)`` and ``infos`` (K dicts;
            only the agents whose episode ended get entries: ``is_success``, ``goals_reached``,
            ``newly_reached``, ``TimeLimit.truncated``, ``terminal_observation`` and the Monitor's
            ``episode``, whose ``t`` counts from the start of this ``learn`` call).
        :param log_interval: episodes between log dumps (None or 0: never).
        :param tb_log_name: TensorBoard run name.
        :param reset_num_timesteps: restart the step counter (False: continue a loaded run).
        :param progress_bar: show a tqdm/rich progress bar.
        """
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        if self.n_agents > 1:
            self._learn_agents(total_timesteps, callback, log_interval, fresh=reset_num_timesteps)
            callback.on_training_end()
            return self
        env = self._single_env
        policy = self.policy
        q = self.q_table
        cell_of = policy.cell_index.numpy().tolist()  # y * n + x -> free-cell number
        n = self.maze_size
        gamma = float(self.gamma)
        goal_segments = bool(self.goal_segments)
        # the goal test's reward of a segment's steps, as plain floats for the loop
        reached_reward, missed_reward = float(goal_reward(True)), float(goal_reward(False))
        eps_start, eps_end = float(self.exploration_initial_eps), float(self.exploration_final_eps)
        decay_steps = float(self.exploration_fraction) * total_timesteps
        alpha = float(self.lr_schedule(self._current_progress_remaining))
        assert self._last_obs is not None
        obs = {key: value[0] for key, value in self._last_obs.items()}  # type: ignore[union-attr]
        goal_cells, goal, agent = self._episode_start(obs)
        uniforms: list[float] = []
        k = 0
        eps = self.exploration_rate
        keep_training = True
        while keep_training and self.num_timesteps < total_timesteps:
            if k == len(uniforms):
                uniforms, k = self._rng.random(_RANDOM_CHUNK).tolist(), 0
            elapsed = self.num_timesteps
            eps = eps_end if elapsed >= decay_steps else eps_start + (eps_end - eps_start) * elapsed / decay_steps
            u = uniforms[k]
            k += 1
            target = goal_cells[goal]
            row = q[agent, target]
            if u < eps:
                action = int(u * 4.0 / eps)  # u / eps is uniform on [0, 1) given u < eps
            else:
                values = row.tolist()
                action = values.index(max(values))
            new_obs, reward, done, info = step_env(env, action)
            self.num_timesteps += 1
            # the observation the step reached (the terminal one, when the episode ended and reset)
            reached_obs = info["terminal_observation"] if done else new_obs
            terminated = done and not info["TimeLimit.truncated"]
            achieved = reached_obs["achieved_goal"]
            next_agent = cell_of[int(achieved[1]) * n + int(achieved[0])]
            reached = reached_obs["reached"]
            if goal_segments:
                # the segment towards the target ends when the target is reached: reward 0 there
                # (the goal test's reward), -1 on every other step
                if reached[goal]:
                    td_target = reached_reward
                    goal = int(first_unreached_goal(reached))  # after the last goal: reset below
                else:
                    td_target = missed_reward + gamma * max(q[next_agent, target].tolist())
            elif terminated:
                td_target = float(reward)
            else:
                if reached[goal]:  # the target is reached: the next unreached goal in listed order
                    goal = int(first_unreached_goal(reached))
                td_target = float(reward) + gamma * max(q[next_agent, goal_cells[goal]].tolist())
            row[action] += alpha * (td_target - row[action])
            if done:
                record_finished_episodes(self, [info], np.array([True]), self._recent_goals_reached)
                self._episode_num += 1
                goal_cells, goal, next_agent = self._episode_start(new_obs)
                self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
                alpha = float(self.lr_schedule(self._current_progress_remaining))
                if log_interval and self._episode_num % log_interval == 0:
                    self.exploration_rate = eps
                    self._dump_logs(alpha)
            agent = next_agent
            callback.update_locals({"new_obs": [new_obs], "rewards": [reward], "dones": [done], "infos": [info]})
            keep_training = callback.on_step()
            obs = new_obs
        self.exploration_rate = eps
        if total_timesteps > 0:  # learn(0) trains nothing, and leaves the progress where it was
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
        self._last_obs = {key: np.asarray(value)[None] for key, value in obs.items()}  # type: ignore[assignment]
        callback.on_training_end()
        return self

    def _learn_agents(self, total_timesteps: int, callback: BaseCallback, log_interval: int, fresh: bool) -> None:
        """The training loop of ``n_agents > 1`` (see :meth:`learn`)."""
        env = self._single_env.unwrapped
        if not isinstance(env, Maze2DMultiGoalEnv):
            raise ValueError(
                f"QLearning with n_agents > 1 walks Maze2DMultiGoal-v0's layout in numpy; got {type(env).__name__} "
                "(use n_agents=1)"
            )
        n_agents, n_free, n = self.n_agents, self.n_free_cells, self.maze_size
        q_rows = self.q_table.reshape(n_free * n_free, -1)  # [agent * n_free + target, action], a view
        q_flat = q_rows.reshape(-1)
        cell_index = self.policy.cell_index.numpy()
        free = np.asarray(env.free_cells(), dtype=np.int64)
        free_flat = free[:, 1] * n + free[:, 0]
        moves = cell_index[np.asarray(env.transition_table())[free_flat]]  # [free cell, action] -> free cell
        observation_rows = np.asarray(env.observation_table).reshape(n * n, -1)[free_flat]
        free_xy = free.astype(np.float64)
        reach = np.asarray(env.free_cell_goal_test())  # [cell, goal cell]: the goal test
        assert self.env is not None
        max_steps = episode_step_limit(self.env)  # the maze's own, or a smaller TimeLimit's
        gamma = float(self.gamma)
        goal_segments = bool(self.goal_segments)
        reached_reward, missed_reward = float(goal_reward(True)), float(goal_reward(False))
        eps_start, eps_end = float(self.exploration_initial_eps), float(self.exploration_final_eps)
        decay_steps = float(self.exploration_fraction) * total_timesteps
        alpha = float(self.lr_schedule(self._current_progress_remaining))
        agents = self._agents
        if fresh or agents is None or agents.cell.shape[0] != n_agents:
            starts, goals = env.draw_episodes(n_agents)
            agents = _Agents(
                cell=starts,
                goals=goals,
                reached=np.zeros(goals.shape, dtype=bool),
                elapsed=np.zeros(n_agents, dtype=np.int64),
            )
        self._agents = agents
        everyone = np.arange(n_agents)

        def observations(rows: np.ndarray | slice) -> _AgentObservations:
            """The environment's observations of the agents ``rows`` (the VecEnv batch layout)."""
            return _AgentObservations(
                observation_rows, free_xy, agents.cell[rows], agents.goals[rows], agents.reached[rows]
            )

        start_time = time.time()
        eps = self.exploration_rate
        keep_training = True
        while keep_training and self.num_timesteps < total_timesteps:
            elapsed = self.num_timesteps
            eps = eps_end if elapsed >= decay_steps else eps_start + (eps_end - eps_start) * elapsed / decay_steps
            cell, reached = agents.cell, agents.reached
            goal = first_unreached_goal(reached)
            target = agents.goals[everyone, goal]
            key = cell * n_free + target
            actions = q_rows[key].argmax(axis=1)  # greedy ties go to the lowest action
            if eps > 0.0:
                u = self._rng.random(n_agents)
                explore = u < eps
                # u / eps is uniform on [0, 1) given u < eps
                actions = np.where(explore, (u * (4.0 / eps)).astype(np.int64), actions)
            newly, n_reached, terminated, truncated, rewards = _step_agents(agents, actions, moves, reach, max_steps)
            next_cell = agents.cell
            if goal_segments:
                # the segment towards the target ends when it is reached (reward 0), -1 on every other step
                bootstrap = missed_reward + gamma * q_rows[next_cell * n_free + target].max(axis=1)
                td_target = np.where(reached[everyone, goal], reached_reward, bootstrap)
            else:
                next_target = agents.goals[everyone, first_unreached_goal(reached)]
                bootstrap = rewards + gamma * q_rows[next_cell * n_free + next_target].max(axis=1)
                td_target = np.where(terminated, rewards, bootstrap)
            entries = key * 4 + actions
            old = q_flat[entries]
            q_flat[entries] = old + alpha * (td_target - old)  # repeated entries: one write wins
            self.num_timesteps += n_agents
            dones = terminated | truncated
            infos: list[Mapping[str, Any]] = [_NO_INFO] * n_agents
            ended = np.flatnonzero(dones)
            if ended.size:
                terminal = dict(observations(ended))
                seconds = round(time.time() - start_time, 6)
                finished: list[dict[str, Any]] = []
                for row, i in enumerate(ended.tolist()):
                    info = {
                        "is_success": bool(terminated[i]),
                        "goals_reached": int(n_reached[i]),
                        "newly_reached": newly[i].copy(),
                        "TimeLimit.truncated": bool(truncated[i]),
                        "terminal_observation": {key: value[row] for key, value in terminal.items()},
                        "episode": {
                            "r": float(rewards[i]) - float(agents.elapsed[i] - 1),
                            "l": int(agents.elapsed[i]),
                            "t": seconds,
                        },
                    }
                    infos[i] = info
                    finished.append(info)
                record_finished_episodes(self, finished, np.ones(ended.size, dtype=bool), self._recent_goals_reached)
                episodes_before = self._episode_num
                self._episode_num += int(ended.size)
                agents.cell[ended], agents.goals[ended] = env.draw_episodes(int(ended.size))
                agents.reached[ended] = False
                agents.elapsed[ended] = 0
                self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
                alpha = float(self.lr_schedule(self._current_progress_remaining))
                if log_interval and episodes_before // log_interval != self._episode_num // log_interval:
                    self.exploration_rate = eps
                    self._dump_logs(alpha)
            callback.update_locals(
                {"new_obs": observations(slice(None)), "rewards": rewards, "dones": dones, "infos": infos}
            )
            keep_training = callback.on_step()
        self.exploration_rate = eps
        if total_timesteps > 0:
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)

    def _episode_start(self, obs: dict[str, np.ndarray]) -> tuple[list[int], int, int]:
        """Goal cells (free-cell numbers, listed order), the first unreached goal and the agent's cell."""
        goal_cells = self.policy.cells(obs["desired_goals"]).tolist()
        goal = int(first_unreached_goal(obs["reached"]))
        agent = int(self.policy.cells(obs["achieved_goal"]))
        return goal_cells, goal, agent

    def _dump_logs(self, alpha: float) -> None:
        def record_extra() -> None:
            self.logger.record("train/epsilon", self.exploration_rate)
            self.logger.record("train/learning_rate", alpha)

        dump_episode_logs(self, self._recent_goals_reached, record_extra)

    # ------------------------------------------------------------- prediction
    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Greedy actions from the table; with ``deterministic=False``, epsilon-greedy at the current epsilon.

        Takes one observation or a batch from a VecEnv; ``state`` and ``episode_start`` are passed
        through (the policy has no memory). An observation without a key of the multi-goal layout,
        with an entry of another shape than the model's, or with entries of different batch sizes is
        refused with a ValueError that names them.
        """
        checked = self._checked_observation(observation)
        actions, state = self.policy.predict(checked, state, episode_start, deterministic=True)
        if not deterministic and self.exploration_rate > 0:
            flat = np.array(actions).reshape(-1)
            explore = self._rng.random(flat.shape[0]) < self.exploration_rate
            flat[explore] = self._rng.integers(int(self.action_space.n), size=int(explore.sum()))  # type: ignore[attr-defined]
            actions = flat.reshape(np.shape(actions))
        return actions, state

    def _checked_observation(self, observation: Any) -> dict[str, np.ndarray]:
        """``observation`` as a dict of arrays, refused with a ValueError that says what is wrong unless it
        is one maze observation of this model's layout, or a batch of them with one batch size."""
        if not isinstance(observation, Mapping) or any(key not in observation for key in MULTI_GOAL_KEYS):
            got = (
                f"one without {[key for key in MULTI_GOAL_KEYS if key not in observation]}"
                if isinstance(observation, Mapping)
                else type(observation).__name__
            )
            raise ValueError(
                f"predict takes a multi-goal observation, a dict with keys {list(MULTI_GOAL_KEYS)}; got {got}"
            )
        space = self.observation_space
        assert isinstance(space, spaces.Dict)
        arrays = {key: np.asarray(observation[key]) for key in MULTI_GOAL_KEYS}
        batch_sizes: dict[str, int | None] = {}
        for key, value in arrays.items():
            shape = space[key].shape
            assert shape is not None
            if value.shape == shape:
                batch_sizes[key] = None
            elif value.ndim == len(shape) + 1 and value.shape[1:] == shape:
                batch_sizes[key] = value.shape[0]
            else:
                batched = ", ".join(["batch", *(str(size) for size in shape)])
                raise ValueError(
                    f"predict: '{key}' has shape {value.shape}; this model's is {shape} for one observation, "
                    f"({batched}) for a batch"
                )
        if len(set(batch_sizes.values())) > 1:
            shapes = {key: value.shape for key, value in arrays.items()}
            raise ValueError(
                f"predict: the entries must be one observation or a batch of the same size, got shapes {shapes}"
            )
        return arrays

    # ------------------------------------------------------------ persistence

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_env_cell_index", "_agents"]
