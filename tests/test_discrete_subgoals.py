"""Subgoals over a grid world's cells: a DQN level picking among the maze's free cells."""

from __future__ import annotations

import copy
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from samples import concatenate_samples

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.analysis.evaluation import run_episodes, summarize
from sb3_hrlmg.envs.maze import Maze2DMultiGoalEnv
from sb3_hrlmg.hierarchy import levels
from sb3_hrlmg.hierarchy.actuator import GoalHierarchy
from sb3_hrlmg.hierarchy.fast.dqn import supports_numpy_dqn_updates
from sb3_hrlmg.hierarchy.levels import GoalLevel, LevelConfig
from sb3_hrlmg.hierarchy.policies import BoundedDQNPolicy, BoundedQNetwork

TINY = dict(
    horizon=4,
    buffer_size=5_000,
    batch_size=32,
    gradient_steps=2,
    learning_starts=50,
    net_arch=(16, 16),
)


def maze_upper_level(env: Maze2DMultiGoalEnv, **config: object) -> GoalLevel:
    spec = env.goal_spec
    assert spec.subgoal_cells is not None
    return GoalLevel(
        "upper",
        env.observation_space["observation"],  # type: ignore[arg-type]
        spec.goal_space,
        spec.goal_test,
        spaces.Discrete(len(spec.subgoal_cells)),
        LevelConfig(algorithm="dqn", q_bound=4.0, **config),  # type: ignore[arg-type]
        seed=0,
        subgoal_cells=spec.subgoal_cells,
    )


def test_maze_lists_its_free_cells_as_subgoal_cells() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    cells = env.goal_spec.subgoal_cells
    assert cells is not None
    np.testing.assert_array_equal(cells, env.free_cells())
    assert not env.walls[cells[:, 1].astype(int), cells[:, 0].astype(int)].any()


def test_level_over_cells_never_proposes_the_cell_it_is_in() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    level = maze_upper_level(env, random_action_prob=0.5)
    cells = env.goal_spec.subgoal_cells
    assert cells is not None
    rng = np.random.default_rng(0)
    goal = cells[-1]
    for cell in cells[:10]:
        state = env.observation_table[int(cell[1]), int(cell[0])]
        proposals = {tuple(level.act(state, goal, explore=True, rng=rng, achieved_subgoal=cell)[0]) for _ in range(200)}
        assert tuple(cell) not in proposals
        # with half of the actions random, most other cells come up
        assert len(proposals) > len(cells) // 2
        deterministic, index = level.act(state, goal, explore=False, rng=rng, achieved_subgoal=cell)
        assert not np.array_equal(deterministic, cell)
        np.testing.assert_array_equal(cells[index[0]], deterministic)


def test_subgoal_action_is_the_index_of_the_nearest_cell() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    level = maze_upper_level(env)
    cells = env.goal_spec.subgoal_cells
    assert cells is not None
    for index in (0, 7, len(cells) - 1):
        np.testing.assert_array_equal(level.subgoal_action(cells[index] + 0.2), [index])


def test_level_over_cells_needs_a_matching_discrete_action_space() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    spec = env.goal_spec
    with pytest.raises(ValueError, match="subgoal_cells"):
        GoalLevel(
            "upper",
            env.observation_space["observation"],  # type: ignore[arg-type]
            spec.goal_space,
            spec.goal_test,
            spaces.Discrete(3),
            LevelConfig(algorithm="dqn"),
            subgoal_cells=spec.subgoal_cells,
        )


def test_bounded_dqn_policy_starts_pessimistic_and_clips_its_target() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    level = maze_upper_level(env)
    policy = level.model.policy
    assert isinstance(policy, BoundedDQNPolicy)
    assert isinstance(policy.q_net_target, BoundedQNetwork) and policy.q_net_target.clip_output
    assert not policy.q_net.clip_output  # type: ignore[union-attr]
    obs = {
        "observation": th.tensor(env.observation_table[1, 1][None], dtype=th.float32),
        "desired_goal": th.tensor([[5.0, 5.0]]),
    }
    with th.no_grad():
        q_values = policy.q_net(obs)
        # the output bias starts at -q_bound: every untried cell looks as bad as a missed subgoal
        assert float(q_values.mean()) < -3.0
        last = [m for m in policy.q_net_target.q_net if isinstance(m, th.nn.Linear)][-1]
        last.bias.fill_(-100.0)
        assert float(policy.q_net_target(obs).min()) == -4.0
    with pytest.raises(ValueError, match="q_init"):
        BoundedDQNPolicy(level.view.observation_space, level.view.action_space, lambda _: 1e-3, q_bound=4.0, q_init=1.0)


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_maze_upper_levels_pick_cells_by_default(algorithm: type) -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=0)
    model = algorithm(env, seed=0, **TINY)
    assert model.uses_discrete_subgoals
    upper = model.upper if algorithm is HRLMG else model.level1
    assert isinstance(upper.view.action_space, spaces.Discrete)
    assert upper.subgoal_cells is not None and len(upper.subgoal_cells) == len(env.unwrapped.free_cells())
    model.learn(300)
    # every proposal was a free cell: hindsight actions and the subgoal markers are cells
    stored = upper.buffer.actions[: upper.buffer.size(), 0, 0].astype(int)
    assert stored.size > 0 and stored.max() < len(upper.subgoal_cells)

    continuous = algorithm(gym.make("Maze2DMultiGoal-v0", m=0), seed=0, discrete_subgoals=False, **TINY)
    upper = continuous.upper if algorithm is HRLMG else continuous.level1
    assert isinstance(upper.view.action_space, spaces.Box)


def test_discrete_subgoals_need_an_environment_with_cells() -> None:
    with pytest.raises(ValueError, match="discrete_subgoals"):
        HRLMG(gym.make("PointMultiGoal-v0"), discrete_subgoals=True, **TINY)
    with pytest.raises(ValueError, match="discrete_subgoals"):
        HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), discrete_subgoals="yes", **TINY)


def test_maze_save_load_identical_deterministic_actions(tmp_path) -> None:
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), seed=0, **TINY)
    model.learn(400)
    model.save(tmp_path / "maze")
    loaded = HRLMG.load(tmp_path / "maze")
    assert loaded.uses_discrete_subgoals
    env = gym.make("Maze2DMultiGoal-v0", m=0)
    obs, _ = env.reset(seed=3)
    states = [None, None]
    starts = np.ones(1, dtype=bool)
    for _ in range(40):
        (a, states[0]), (b, states[1]) = (
            m.predict(obs, state=s, episode_start=starts, deterministic=True)
            for m, s in zip((model, loaded), states, strict=True)
        )
        assert a == b
        obs, _, terminated, truncated, _ = env.step(a)
        starts = np.array([terminated or truncated])
        if terminated or truncated:
            obs, _ = env.reset()


def maze_success_rate(model: HRLMG, episodes: int = 30) -> tuple[float, float]:
    summary = summarize(run_episodes(model, gym.make("Maze2DMultiGoal-v0", m=0), episodes, seed=1234))
    return summary["success_rate"]["mean"], summary["goals_reached"]["mean"]


def test_learns_the_small_maze_cheaply() -> None:
    """Cheap learning check (CI) of the discrete-subgoal hierarchy: m = 0 maze, 2 goals, fixed seed.

    An untrained hierarchy reaches few goals within the step limit; after 30k steps it reaches most.
    """
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), seed=0, batch_size=256)
    before = maze_success_rate(model)
    model.learn(30_000)
    after = maze_success_rate(model)
    assert before[1] <= 0.5, before
    assert after[1] >= 0.9 and after[0] >= 0.3, (before, after)


def maze_bottom_level(env: Maze2DMultiGoalEnv) -> GoalLevel:
    spec = env.goal_spec
    return GoalLevel(
        "bottom",
        env.observation_space["observation"],  # type: ignore[arg-type]
        spec.subgoal_space,
        spec.subgoal_test,
        env.action_space,
        LevelConfig(algorithm="dqn", q_bound=4.0, gamma=0.9),
        seed=0,
        cell_coordinates=spec.subgoal_projection.indices,
    )


def test_goal_values_are_the_greedy_q_values_of_the_network() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    bottom = maze_bottom_level(env)
    cells = env.goal_spec.subgoal_cells
    assert cells is not None
    state = env.observation_table[int(cells[3, 1]), int(cells[3, 0])]
    values = bottom.goal_values(state, cells)
    obs = {
        "observation": th.as_tensor(np.repeat(state[None], len(cells), axis=0), dtype=th.float32),
        "desired_goal": th.as_tensor(cells, dtype=th.float32),
    }
    with th.no_grad():
        expected = bottom.model.policy.q_net(obs).max(dim=1).values.numpy()  # type: ignore[union-attr]
    assert values.shape == (len(cells),)
    np.testing.assert_allclose(values, expected, atol=1e-4)
    # several states in one call: one row of values per state, as one call each
    other = env.observation_table[int(cells[0, 1]), int(cells[0, 0])]
    batched = bottom.goal_values(np.stack([state, other]), cells)
    assert batched.shape == (2, len(cells))
    np.testing.assert_allclose(batched, np.stack([values, bottom.goal_values(other, cells)]))
    # the value of a goal reached on the k-th action: 0, -1, -(1 + gamma), ...
    assert [bottom.value_of_reaching_in(k) for k in (1, 2, 3)] == pytest.approx([0.0, -1.0, -1.9])


def test_goal_values_follow_new_weights_and_new_goals_after_the_cached_goal_side() -> None:
    """``goal_values`` keeps the goals' side of the first layer between calls; new weights (a training
    phase's ``refresh_inference``) and other goals, even in the same array, are seen."""
    env = Maze2DMultiGoalEnv(m=0)
    bottom = maze_bottom_level(env)
    cells = env.goal_spec.subgoal_cells
    assert cells is not None
    state = env.observation_table[int(cells[3, 1]), int(cells[3, 0])]

    def torch_values(goals: np.ndarray) -> np.ndarray:
        obs = {
            "observation": th.as_tensor(np.repeat(state[None], len(goals), axis=0), dtype=th.float32),
            "desired_goal": th.as_tensor(goals, dtype=th.float32),
        }
        with th.no_grad():
            return bottom.model.policy.q_net(obs).max(dim=1).values.numpy()  # type: ignore[union-attr]

    before = bottom.goal_values(state, cells)
    with th.no_grad():
        for parameter in bottom.model.policy.q_net.parameters():
            parameter.add_(0.05 * th.randn_like(parameter))
    bottom.refresh_inference()
    after = bottom.goal_values(state, cells)
    np.testing.assert_allclose(after, torch_values(cells), atol=1e-4)
    assert not np.allclose(after, before, atol=1e-3)
    goals = cells.copy()
    bottom.goal_values(state, goals)
    goals[:] = goals[::-1]  # the same array, other goals
    np.testing.assert_allclose(bottom.goal_values(state, goals), after[::-1], atol=1e-5)


def test_greedy_choice_keeps_to_allowed_cells_and_exploration_does_not() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    level = maze_upper_level(env, random_action_prob=1.0)
    cells = env.goal_spec.subgoal_cells
    assert cells is not None
    rng = np.random.default_rng(0)
    state, goal = env.observation_table[int(cells[0, 1]), int(cells[0, 0])], cells[-1]
    greedy = int(level.act(state, goal, explore=False, rng=rng)[1][0])
    allowed = np.zeros(len(cells), dtype=bool)
    allowed[[(greedy - 1) % len(cells), (greedy + 1) % len(cells)]] = True
    choice = int(level.act(state, goal, explore=False, rng=rng, allowed=allowed)[1][0])
    assert allowed[choice]
    # nothing allowed: the restriction is dropped
    nothing = np.zeros(len(cells), dtype=bool)
    assert int(level.act(state, goal, explore=False, rng=rng, allowed=nothing)[1][0]) == greedy
    explored = {int(level.act(state, goal, explore=True, rng=rng, allowed=allowed)[1][0]) for _ in range(100)}
    assert not explored <= set(np.flatnonzero(allowed))


def first_proposal(model: HRLMG, obs: dict[str, np.ndarray], reachable: list[int]) -> int:
    """The cell index the upper level proposes first from ``obs`` in a deterministic episode, with the
    bottom level made to value exactly the cells ``reachable`` as reachable within H."""
    threshold = model.bottom.value_of_reaching_in(model.horizon)  # type: ignore[arg-type]

    def goal_values(states: np.ndarray, goals: np.ndarray) -> np.ndarray:
        values = np.full((*np.shape(states)[:-1], len(goals)), threshold - 1.0)
        values[..., reachable] = threshold
        return values

    model.bottom.goal_values = goal_values  # type: ignore[method-assign]
    _, state = model.predict(obs, episode_start=np.ones(1, dtype=bool), deterministic=True)
    assert state is not None
    return int(model.upper.subgoal_action(np.asarray(state)[0, model.actuator.subgoal_slice(0)])[0])


@pytest.mark.parametrize("reachable", [True, False])
def test_upper_level_proposes_only_cells_the_bottom_level_can_reach(reachable: bool) -> None:
    # one goal: the selector's choice is known
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1), seed=0, reachable_subgoals=reachable, **TINY)
    cells = model.upper.subgoal_cells
    assert cells is not None and model.uses_reachable_subgoals is reachable
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    greedy = int(
        model.upper.act(
            obs["observation"], obs["desired_goals"][0], explore=False, rng=rng, achieved_subgoal=obs["achieved_goal"]
        )[1][0]
    )
    # pretend the bottom level reaches exactly one cell within H, not the one the upper level prefers
    reachable_index = (greedy + 1) % len(cells)
    assert (first_proposal(model, obs, [reachable_index]) == reachable_index) is reachable


def test_reachable_subgoals_errors_name_the_parameter() -> None:
    with pytest.raises(ValueError, match="reachable_subgoals"):
        HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), discrete_subgoals=False, reachable_subgoals=True, **TINY)
    with pytest.raises(ValueError, match="reachable_subgoals"):
        HAC(gym.make("Maze2DMultiGoal-v0", m=0), reachable_subgoals=1, **TINY)
    with pytest.raises(ValueError, match="reachable_subgoals"):
        HRLMG(gym.make("PointMultiGoal-v0"), reachable_subgoals=True, **TINY)


def test_reachable_subgoals_need_a_discrete_level_below() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    spec = env.goal_spec
    continuous_bottom = GoalLevel(
        "bottom",
        env.observation_space["observation"],  # type: ignore[arg-type]
        spec.subgoal_space,
        spec.subgoal_test,
        spaces.Box(-1.0, 1.0, shape=(2,)),
        LevelConfig(algorithm="ddpg", q_bound=4.0),
        seed=0,
    )
    upper = maze_upper_level(env)
    with pytest.raises(ValueError, match="reachable_subgoals needs a discrete"):
        GoalHierarchy([continuous_bottom, upper], spec, limits=[4, 4], reachable_subgoals=True)
    GoalHierarchy([continuous_bottom, upper], spec, limits=[4, 4], reachable_subgoals=False)


@pytest.mark.parametrize("path", ["numpy", "autograd", "learned_extractor"])
@pytest.mark.parametrize("level_name", ["bottom", "upper"])
def test_the_maze_levels_update_is_sb3s_dqn_update(level_name: str, path: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # the same minibatches through SB3's DQN.train and through the level's batched update, in two
    # phases (Adam's lazy initialisation, then its saved moments): the same parameters and optimizer
    # state, to float32 rounding on numpy's path (numpy_dqn_updates, the CPU's) and bit for bit on
    # autograd's (the other networks' and devices'), a learned features extractor included
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2, max_episode_steps=60)
    model = HRLMG(env, seed=0, learning_starts=10**9, buffer_size=5_000)
    model.learn(400)
    level = getattr(model, level_name)
    policy = level.model.policy
    assert supports_numpy_dqn_updates(policy.q_net.q_net, policy.optimizer)
    if path == "autograd":
        monkeypatch.setattr(levels, "supports_numpy_dqn_updates", lambda network, optimizer: False)
    if path == "learned_extractor":
        # a trainable scale on the online network's features, in its optimizer: numpy's path cannot take it
        extractor = policy.q_net.features_extractor
        scale = th.nn.Parameter(th.full((1,), 0.9))
        extractor.register_parameter("scale", scale)
        monkeypatch.setattr(
            extractor, "forward", lambda observations, encode=extractor.forward: encode(observations) * scale
        )
        policy.optimizer.add_param_group({"params": [scale]})
        assert not supports_numpy_dqn_updates(policy.q_net.q_net, policy.optimizer)
    # numpy's products and reductions round in another order than torch's
    rtol, atol = (1e-5, 1e-6) if path == "numpy" else (0.0, 0.0)
    steps, batch_size = 3, 32
    phases = [[level.buffer.sample(batch_size) for _ in range(steps)] for _ in range(2)]
    start = copy.deepcopy((policy.state_dict(), policy.optimizer.state_dict()))

    queue = [batch for phase in phases for batch in phase]
    level.buffer.sample = lambda size, env=None: queue.pop(0)  # type: ignore[method-assign]
    for _ in phases:
        level.model.train(gradient_steps=steps, batch_size=batch_size)
    expected = copy.deepcopy((policy.state_dict(), policy.optimizer.state_dict()))

    policy.load_state_dict(start[0])
    policy.optimizer.load_state_dict(start[1])
    phase_queue = list(phases)
    level.buffer.sample = lambda size: concatenate_samples(phase_queue.pop(0))  # type: ignore[method-assign]
    for _ in phases:
        level._train_dqn(steps, batch_size)
    for name, value in policy.state_dict().items():
        if "q_net_target" not in name:
            th.testing.assert_close(value, expected[0][name], rtol=rtol, atol=atol, msg=name)
    state = policy.optimizer.state_dict()["state"]
    assert state.keys() == expected[1]["state"].keys()
    for index, moments in state.items():
        assert moments.keys() == expected[1]["state"][index].keys()
        for key, value in moments.items():
            th.testing.assert_close(value, expected[1]["state"][index][key], rtol=rtol, atol=atol, msg=f"{index}.{key}")
    if path == "learned_extractor":
        assert float(scale.detach()) != 0.9  # the extractor's gradient reached it, as in DQN.train


def test_the_maze_levels_optimizer_state_survives_save_load_and_resumes(tmp_path: Path) -> None:
    # the hand-written update writes Adam's state as Adam.step would: it saves, loads, and training goes on
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2, max_episode_steps=60)
    model = HRLMG(env, seed=0, learning_starts=200, buffer_size=5_000, gradient_steps=4, batch_size=32)
    model.learn(500)
    assert model.bottom.model._n_updates > 0
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffers")
    loaded = HRLMG.load(tmp_path / "model", env=gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2, max_episode_steps=60))
    loaded.load_replay_buffer(tmp_path / "buffers")  # warm buffers: the loaded levels train at once
    for name in ("bottom", "upper"):
        mine, theirs = getattr(model, name).model.policy.optimizer, getattr(loaded, name).model.policy.optimizer
        saved, restored = mine.state_dict()["state"], theirs.state_dict()["state"]
        trained = getattr(model, name).model._n_updates > 0  # the upper level's buffer may still be cold
        assert saved.keys() == restored.keys() and len(saved) == (8 if trained else 0)  # 4 layers' weights, biases
        for index, moments in saved.items():
            assert set(moments) == {"step", "exp_avg", "exp_avg_sq"}
            for key, value in moments.items():
                assert th.equal(value, restored[index][key]), f"{name}: {index}.{key}"
        assert supports_numpy_dqn_updates(getattr(loaded, name).model.policy.q_net.q_net, theirs)
    steps = float(next(iter(loaded.bottom.model.policy.optimizer.state.values()))["step"])
    loaded.learn(200, reset_num_timesteps=False)
    new_updates = loaded.bottom.model._n_updates - model.bottom.model._n_updates
    assert new_updates > 0
    state = loaded.bottom.model.policy.optimizer.state
    assert {float(moments["step"]) for moments in state.values()} == {steps + new_updates}


@pytest.mark.parametrize("propose_goal", [True, False])
def test_upper_level_proposes_its_goal_when_the_bottom_level_can_reach_it(propose_goal: bool) -> None:
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1), seed=0, propose_reachable_goal=propose_goal, **TINY)
    assert model.actuator.propose_reachable_goal is propose_goal
    cells = model.upper.subgoal_cells
    assert cells is not None
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1)
    obs, _ = env.reset(seed=0)
    goal = obs["desired_goals"][0]
    goal_index = int(model.upper.subgoal_action(goal)[0])
    # the upper level's network prefers another cell that the bottom level reaches too
    preferred = (goal_index + 1) % len(cells)
    if np.array_equal(cells[preferred], obs["achieved_goal"]):
        preferred = (goal_index + 2) % len(cells)
    n_cells = len(cells)

    def upper_outputs(inputs: np.ndarray) -> np.ndarray:
        outputs = np.zeros((inputs.shape[0], n_cells))
        outputs[:, preferred] = 1.0
        return outputs

    model.upper._network = upper_outputs  # type: ignore[method-assign]
    proposed = first_proposal(model, obs, [goal_index, preferred])
    assert proposed == (goal_index if propose_goal else preferred)
    # an unreachable goal is never forced: the network's choice among the reachable cells
    assert first_proposal(model, obs, [preferred]) == preferred


def test_the_goal_proposal_leaves_exploration_and_random_draws_alone() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    level = maze_upper_level(env)
    cells = level.subgoal_cells
    assert cells is not None
    state = env.reset(seed=0)[0]["observation"]
    goal = cells[3]
    greedy_cells = np.array([3])
    allowed = np.ones((1, len(cells)), dtype=bool)
    explore = np.array([True])
    draws = {}
    for forced in (None, greedy_cells):
        rng = np.random.default_rng(7)
        draws[forced is None] = [
            int(level.act_rows(state[None], goal[None], explore, rng, allowed=allowed, greedy_cells=forced)[1][0, 0])
            for _ in range(200)
        ]
        # the random stream is consumed the same way: the same draws come next
        draws[(forced is None, "next")] = float(rng.random())
    assert draws[(True, "next")] == draws[(False, "next")]
    # exploratory (random) choices are the same; only the greedy ones become the goal cell
    free, forced_draws = np.array(draws[True]), np.array(draws[False])
    differs = free != forced_draws
    assert np.all(forced_draws[differs] == 3) and 0 < differs.sum() < 200
    assert len(set(forced_draws.tolist())) > 10


def test_propose_reachable_goal_needs_reachable_subgoals() -> None:
    with pytest.raises(ValueError, match="propose_reachable_goal=True needs reachable_subgoals"):
        HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), reachable_subgoals=False, propose_reachable_goal=True, **TINY)
    # off with the reachability test it uses; on by default on the maze
    without_reachability = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), reachable_subgoals=False, **TINY)
    assert not without_reachability.actuator.propose_reachable_goal
    assert HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), **TINY).propose_reachable_goal is True
    assert HRLMG("PointMultiGoal-v0", **TINY).propose_reachable_goal is False


def test_a_maze_model_saved_before_the_goal_proposal_loads_without_it() -> None:
    published = Path(__file__).resolve().parent.parent / "models" / "hrlmg_maze5.zip"
    assert HRLMG.load(published).actuator.propose_reachable_goal is False
    assert HRLMG.load(published, propose_reachable_goal=True).actuator.propose_reachable_goal is True


def proposals_when_every_subgoal_is_reached(model: HRLMG, steps: int) -> list[int]:
    """The cells a deterministic upper level proposes in turn when its agent stands on each proposal at
    the next prediction (as a bottom level that always arrives would leave it), from the reset cell."""
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1)
    obs, _ = env.reset(seed=0)
    table = env.unwrapped.observation_table  # type: ignore[attr-defined]
    cells = model.upper.subgoal_cells
    assert cells is not None
    state, start, proposals = None, np.ones(1, dtype=bool), []
    for _ in range(steps):
        _, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        index = int(model.upper.subgoal_action(np.asarray(state)[0, model.actuator.subgoal_slice(0)])[0])
        proposals.append(index)
        x, y = cells[index].astype(np.int64)
        obs = {**obs, "observation": table[y, x].copy(), "achieved_goal": cells[index].copy()}
    return proposals


@pytest.mark.parametrize("avoid", [True, False])
def test_a_deterministic_upper_level_does_not_cycle_with_avoid_repeated_subgoals(avoid: bool) -> None:
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1), seed=0, avoid_repeated_subgoals=avoid, **TINY)
    assert model.actuator.avoid_repeated_subgoals is avoid
    cells = model.upper.subgoal_cells
    assert cells is not None
    # every cell reachable, the goal not among the preferred ones; the network ranks cells 0, 1, 2, ... first
    model.bottom.goal_values = lambda states, goals: np.zeros((*np.shape(states)[:-1], len(goals)))  # type: ignore[method-assign]
    model.actuator.propose_reachable_goal = False
    preference = -np.arange(len(cells), dtype=np.float64)
    model.upper._network = lambda inputs: np.tile(preference, (inputs.shape[0], 1))  # type: ignore[method-assign]
    limit = model.actuator.limits[-1]  # subgoals per attempt of the top level (an option)
    assert limit == 4
    proposals = proposals_when_every_subgoal_is_reached(model, steps=limit + 1)
    if avoid:
        # never a cell proposed (or stood on) before in the attempt: the next-ranked fresh cell; the
        # next attempt starts afresh
        assert proposals == [0, 1, 2, 3, 0]
    else:
        # from cell 0 its best is cell 1, from cell 1 cell 0 again: a cycle to the step limit
        assert proposals == [0, 1, 0, 1, 0]


def test_avoid_repeated_subgoals_is_a_prediction_rule_on_the_maze_only() -> None:
    with pytest.raises(ValueError, match="avoid_repeated_subgoals=True needs reachable_subgoals"):
        HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), reachable_subgoals=False, avoid_repeated_subgoals=True, **TINY)
    assert HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), **TINY).avoid_repeated_subgoals is True
    assert HRLMG("PointMultiGoal-v0", **TINY).avoid_repeated_subgoals is False
    # training's rows keep no memory of their proposals: its choices are unchanged
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1), seed=0, **TINY)
    model.learn(200)
    plain = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1), seed=0, avoid_repeated_subgoals=False, **TINY)
    plain.learn(200)
    for level, plain_level in zip(model.actuator.levels, plain.actuator.levels, strict=True):
        assert level.buffer.pos == plain_level.buffer.pos
        np.testing.assert_array_equal(
            level.buffer.actions[: level.buffer.pos], plain_level.buffer.actions[: level.buffer.pos]
        )


def test_a_maze_model_saved_before_avoid_repeated_subgoals_loads_without_it() -> None:
    published = Path(__file__).resolve().parent.parent / "models" / "hrlmg_maze5.zip"
    assert HRLMG.load(published).actuator.avoid_repeated_subgoals is False
    assert HRLMG.load(published, avoid_repeated_subgoals=True).actuator.avoid_repeated_subgoals is True
