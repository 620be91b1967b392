"""numpy's DQN updates against autograd's (``DQN.train``'s operations), and the phase's numpy inputs against torch's."""

from __future__ import annotations

import copy
from unittest import mock

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from torch import nn

from sb3_hrlmg import HRLMG
from sb3_hrlmg.hierarchy.fast.dqn import (
    autograd_dqn_updates,
    dqn_train,
    numpy_dqn_updates,
    numpy_greedy_values,
    numpy_phase_inputs,
    supports_numpy_dqn_updates,
    supports_numpy_greedy_values,
    supports_numpy_phase_inputs,
    unique_rows,
)


def _network(n_actions: int = 5) -> nn.Sequential:
    return nn.Sequential(nn.Linear(12, 16), nn.ReLU(), nn.Linear(16, 16), nn.ReLU(), nn.Linear(16, n_actions))


# 5 actions: the output layer as one product; 40 (wider than its input, as a maze level's cells): by the
# taken actions' rows
@pytest.mark.parametrize("n_actions", [5, 40])
@pytest.mark.parametrize("weight_decay", [0.0, 0.01])
def test_numpys_updates_follow_autograds_over_phases_to_rounding(weight_decay: float, n_actions: int) -> None:
    th.manual_seed(0)
    torch_net = _network(n_actions)
    numpy_net = copy.deepcopy(torch_net)
    torch_adam = th.optim.Adam(torch_net.parameters(), lr=1e-3, weight_decay=weight_decay)
    numpy_adam = th.optim.Adam(numpy_net.parameters(), lr=1e-3, weight_decay=weight_decay)
    for _ in range(3):  # Adam's lazy initialisation, then its saved moments
        # (40 * 32, 12) features, large targets so that the Huber loss and the clipping (0.5) both bite
        features, actions = th.randn(40 * 32, 12), th.randint(0, n_actions, (40 * 32, 1))
        targets = 3 * th.randn(40 * 32, 1)
        parameters = list(torch_net.parameters())
        torch_losses = autograd_dqn_updates(torch_net, torch_adam, parameters, features, actions, targets, 32, 0.5)
        numpy_losses = numpy_dqn_updates(numpy_net, numpy_adam, features, actions, targets, 32, 0.5)
        th.testing.assert_close(numpy_losses, torch_losses, rtol=1e-5, atol=1e-6)
    for mine, theirs in zip(numpy_net.parameters(), torch_net.parameters(), strict=True):
        th.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)
        assert mine.grad is None  # numpy's updates never write .grad
        for key in ("step", "exp_avg", "exp_avg_sq"):
            reference = torch_adam.state[theirs][key]
            # to rounding on the moments' own scale: an entry whose gradient sums terms of both signs
            # keeps a relative error of the sum's order (the output layer's gradient is summed per action)
            scale = float(reference.abs().max())
            th.testing.assert_close(numpy_adam.state[mine][key], reference, rtol=1e-5, atol=1e-5 * scale)
    # the optimizer goes on from the state numpy wrote, as from its own
    numpy_adam.load_state_dict(copy.deepcopy(numpy_adam.state_dict()))
    assert float(numpy_adam.state[next(numpy_net.parameters())]["step"]) == 120


def test_numpys_path_takes_only_what_it_computes() -> None:
    network = _network()
    assert supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=1e-3))
    assert not supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=1e-3, maximize=True))
    assert not supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=th.tensor(1e-3)))
    assert not supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=1e-3, amsgrad=True))
    assert not supports_numpy_dqn_updates(network, th.optim.SGD(network.parameters(), lr=1e-3))
    assert not supports_numpy_dqn_updates(network, th.optim.Adam(list(network.parameters())[:2], lr=1e-3))
    tanh = nn.Sequential(nn.Linear(12, 16), nn.Tanh(), nn.Linear(16, 5))
    assert not supports_numpy_dqn_updates(tanh, th.optim.Adam(tanh.parameters(), lr=1e-3))
    assert not supports_numpy_dqn_updates(network.half(), th.optim.Adam(network.parameters(), lr=1e-3))


def test_greedy_values_equal_the_max_of_the_clamped_q_values() -> None:
    """The clamp after the max (``BoundedQNetwork.greedy_values``) gives the max of the clamped values, exactly."""
    model = HRLMG("Maze2DMultiGoal-v0", seed=0)
    target = model.actuator.levels[-1].model.policy.q_net_target
    assert target.clip_output
    th.manual_seed(0)
    spaces = target.observation_space.spaces
    observations = {key: th.as_tensor(np.stack([space.sample() for _ in range(256)])) for key, space in spaces.items()}
    output = target.q_net[-1]
    with th.no_grad():
        for parameter in target.parameters():
            parameter.normal_(0.0, 3.0)
        # maxima above the bound's top (0), then, with a quieter output layer shifted down, below its bottom
        for low in (False, True):
            if low:
                output.weight.mul_(1e-6)
                output.bias.normal_(-3.0 * target.q_bound, 0.1)
            clamped_max = target(observations).max(dim=1).values
            assert th.equal(target.greedy_values(observations), clamped_max)
            target.clip_output = False
            raw_max = target(observations).max(dim=1).values
            target.clip_output = True
            assert (raw_max < -target.q_bound).all() if low else (raw_max > 0).any()


def test_numpys_phase_inputs_are_torchs_features_and_targets() -> None:
    """A maze level's training-phase inputs in numpy (one-hot features, the target network's clamped greedy
    values, the TD targets) equal the torch path's, to float32 rounding, on both levels."""
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2, max_episode_steps=60)
    model = HRLMG(env, seed=0, learning_starts=10**9, buffer_size=5_000)
    model.learn(400)  # fills the buffers, no updates
    for level in model.actuator.levels:
        dqn = level.model
        q_net, target = dqn.policy.q_net, dqn.policy.q_net_target
        assert supports_numpy_phase_inputs(q_net, target)
        with th.no_grad():
            for parameter in target.parameters():  # Q-values on both sides of the bound
                parameter.normal_(0.0, 1.0)
        data = level.buffer.sample(512)
        features, targets = numpy_phase_inputs(q_net, target, data, dqn.gamma)
        with th.no_grad():
            expected_features = q_net.extract_features(data.observations, q_net.features_extractor)
            next_values = target.greedy_values(data.next_observations).reshape(-1, 1)
            expected_targets = data.rewards + (1.0 - data.dones) * dqn.gamma * next_values
        assert features.dtype == th.float32 and targets.shape == (512, 1)
        th.testing.assert_close(features, expected_features, rtol=0.0, atol=0.0)
        th.testing.assert_close(targets, expected_targets, rtol=1e-5, atol=1e-5)
        # unbounded: the plain maximum
        raw = numpy_greedy_values(target.q_net, features.numpy())
        with th.no_grad():
            th.testing.assert_close(th.from_numpy(raw), target.q_net(features).max(dim=1).values, rtol=1e-5, atol=1e-5)
    assert not supports_numpy_greedy_values(_network().half())
    assert not supports_numpy_greedy_values(nn.Sequential(nn.Linear(3, 4), nn.Tanh(), nn.Linear(4, 2)))


def test_unique_rows_groups_equal_rows_and_survives_a_collision(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(1)
    matrix = rng.integers(0, 4, size=(500, 3)).astype(np.float32)  # at most 64 distinct rows
    representatives, inverse = unique_rows(matrix)
    np.testing.assert_array_equal(matrix[representatives[inverse]], matrix)
    assert len(representatives) == len(np.unique(matrix, axis=0))

    # a projection that cannot tell rows apart (zero weights: every row projects to 0): the check finds
    # it, and every row stands for itself
    class ZeroWeights:
        def standard_normal(self, size: int) -> np.ndarray:
            return np.zeros(size)

    monkeypatch.setattr(np.random, "default_rng", lambda seed: ZeroWeights())
    flat = np.zeros((4, 2), dtype=np.float32)
    flat[1, 0] = 1.0
    representatives, inverse = unique_rows(flat)
    np.testing.assert_array_equal(representatives, np.arange(4))
    np.testing.assert_array_equal(inverse, np.arange(4))
    assert unique_rows(np.zeros((0, 2)))[0].shape == (0,)


def _selector_with_options(step_gamma: float | None) -> HRLMG:
    """An HRL-MG on the maze whose selector buffer holds a few hundred options (no updates yet)."""
    model = HRLMG("Maze2DMultiGoal-v0", seed=0, learning_starts=10**9, selector_step_gamma=step_gamma)
    model.learn(3_000)
    assert model.selector.replay_buffer is not None and model.selector.replay_buffer.size() > 20
    return model


@pytest.mark.parametrize("step_gamma", [None, 0.99])
def test_the_selectors_phase_equals_dqn_train_on_the_same_minibatches(step_gamma: float | None) -> None:
    """``dqn_train`` (one draw for the phase, numpy's updates) against SB3's ``DQN.train`` fed the same
    minibatches one at a time: the same parameters, optimizer state and counters, to rounding."""
    model = _selector_with_options(step_gamma)
    fast, reference = model.selector, copy.deepcopy(model.selector)
    buffer = fast.replay_buffer
    assert buffer is not None
    buffer.step_gamma = reference.replay_buffer.step_gamma = step_gamma  # type: ignore[union-attr]
    gradient_steps, batch_size = 6, 32
    data = buffer.sample(gradient_steps * batch_size)
    assert (data.discounts is None) == (step_gamma is None)

    def minibatch(index: int) -> object:
        rows = slice(index * batch_size, (index + 1) * batch_size)
        return type(data)(
            {key: value[rows] for key, value in data.observations.items()},  # type: ignore[union-attr]
            data.actions[rows],
            {key: value[rows] for key, value in data.next_observations.items()},  # type: ignore[union-attr]
            data.dones[rows],
            data.rewards[rows],
            None if data.discounts is None else data.discounts[rows],
        )

    draws = iter(range(gradient_steps))
    with (
        mock.patch.object(type(buffer), "sample", lambda self, size, env=None: data),
        mock.patch.object(fast, "train", side_effect=AssertionError("dqn_train fell back to DQN.train")),
    ):
        dqn_train(fast, gradient_steps, batch_size)
    with mock.patch.object(type(buffer), "sample", lambda self, size, env=None: minibatch(next(draws))):
        reference.train(gradient_steps, batch_size)
    assert fast._n_updates == reference._n_updates == gradient_steps
    for mine, theirs in zip(fast.policy.parameters(), reference.policy.parameters(), strict=True):
        th.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)
    mine_state = fast.policy.optimizer.state_dict()["state"]
    their_state = reference.policy.optimizer.state_dict()["state"]
    for key in their_state:
        th.testing.assert_close(mine_state[key]["exp_avg"], their_state[key]["exp_avg"], rtol=1e-5, atol=1e-6)


def test_the_selectors_phase_falls_back_to_dqn_train_where_numpy_does_not_compute_it() -> None:
    """An optimizer numpy's path does not take (here SGD) leaves the phase to ``DQN.train``."""
    model = _selector_with_options(None)
    selector = model.selector
    selector.policy.optimizer = th.optim.SGD(selector.policy.q_net.parameters(), lr=1e-3)
    with mock.patch.object(selector, "train") as train:
        dqn_train(selector, 3, 16)
    train.assert_called_once_with(gradient_steps=3, batch_size=16)
