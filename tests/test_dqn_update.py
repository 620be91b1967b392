"""numpy's DQN updates against torch's hand-written ones (which equal SB3's DQN.train bit for bit)."""

from __future__ import annotations

import copy

import pytest
import torch as th
from torch import nn

from sb3_hrlmg.common.dqn_update import (
    mlp_dqn_updates,
    numpy_dqn_updates,
    supports_mlp_dqn_updates,
    supports_numpy_dqn_updates,
)


def _network() -> nn.Sequential:
    return nn.Sequential(nn.Linear(12, 16), nn.ReLU(), nn.Linear(16, 16), nn.ReLU(), nn.Linear(16, 5))


@pytest.mark.parametrize("weight_decay", [0.0, 0.01])
def test_numpys_updates_follow_torchs_over_phases_to_rounding(weight_decay: float) -> None:
    th.manual_seed(0)
    torch_net = _network()
    numpy_net = copy.deepcopy(torch_net)
    torch_adam = th.optim.Adam(torch_net.parameters(), lr=1e-3, weight_decay=weight_decay)
    numpy_adam = th.optim.Adam(numpy_net.parameters(), lr=1e-3, weight_decay=weight_decay)
    for _ in range(3):  # Adam's lazy initialisation, then its saved moments
        # (40 * 32, 12) features, large targets so that the Huber loss and the clipping (0.5) both bite
        features, actions, targets = th.randn(40 * 32, 12), th.randint(0, 5, (40 * 32, 1)), 3 * th.randn(40 * 32, 1)
        torch_losses = mlp_dqn_updates(torch_net, torch_adam, features, actions, targets, 32, 0.5)
        numpy_losses = numpy_dqn_updates(numpy_net, numpy_adam, features, actions, targets, 32, 0.5)
        th.testing.assert_close(numpy_losses, torch_losses, rtol=1e-5, atol=1e-6)
    for mine, theirs in zip(numpy_net.parameters(), torch_net.parameters(), strict=True):
        th.testing.assert_close(mine, theirs, rtol=1e-5, atol=1e-6)
        assert mine.grad is None
        for key in ("step", "exp_avg", "exp_avg_sq"):
            th.testing.assert_close(numpy_adam.state[mine][key], torch_adam.state[theirs][key], rtol=1e-5, atol=1e-9)
    # the optimizer goes on from the state numpy wrote, as from its own
    numpy_adam.load_state_dict(copy.deepcopy(numpy_adam.state_dict()))
    assert float(numpy_adam.state[next(numpy_net.parameters())]["step"]) == 120


def test_numpys_path_takes_only_what_it_computes() -> None:
    network = _network()
    assert supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=1e-3))
    assert not supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=1e-3, maximize=True))
    assert not supports_numpy_dqn_updates(network, th.optim.Adam(network.parameters(), lr=th.tensor(1e-3)))
    assert supports_mlp_dqn_updates(network, th.optim.Adam(network.parameters(), lr=1e-3, maximize=True))
    assert not supports_numpy_dqn_updates(network.half(), th.optim.Adam(network.parameters(), lr=1e-3))
