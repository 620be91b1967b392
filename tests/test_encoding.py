"""One-hot cell encoding of the grid levels' inputs: layout, numpy/torch agreement, errors, wiring."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.fast.encoding import CellOneHot, CellOneHotExtractor

TINY = dict(learning_starts=50, batch_size=16, buffer_size=2_000, gradient_steps=2)


def test_layout_puts_indicators_first_then_the_other_entries() -> None:
    encoding = CellOneHot.from_bounds((0, 1), np.array([1.0, 1.0]), np.array([3.0, 4.0]), input_dim=4)
    assert encoding.sizes == (3, 4) and encoding.output_dim == 3 + 4 + 2
    encoded = encoding.numpy(np.array([2.0, 4.0, 0.5, -1.0]))
    np.testing.assert_array_equal(encoded, [0, 1, 0, 0, 0, 0, 1, 0.5, -1.0])
    # out-of-range coordinates are clipped to the nearest cell
    np.testing.assert_array_equal(encoding.numpy(np.array([9.0, 0.0, 0.0, 0.0]))[:7], [0, 0, 1, 1, 0, 0, 0])


def test_numpy_and_torch_agree_on_a_batch() -> None:
    rng = np.random.default_rng(0)
    encoding = CellOneHot.from_bounds((2, 0), np.array([0.0, -2.0]), np.array([5.0, 2.0]), input_dim=5)
    values = rng.uniform(-3, 6, size=(7, 5))
    expected = encoding.numpy(values)
    got = encoding.torch(th.tensor(values, dtype=th.float64)).numpy()
    np.testing.assert_allclose(got, expected)
    # the training phase's float32 batch encoding (flat indices into one buffer): the same layout
    batch = encoding.numpy_batch(values)
    assert batch.dtype == np.float32
    np.testing.assert_allclose(batch, expected.astype(np.float32))
    with pytest.raises(ValueError, match="C-contiguous"):
        encoding.numpy_into(values, np.zeros((encoding.output_dim, 7), dtype=np.float32).T, 0)


@pytest.mark.parametrize(
    ("low", "high", "match"),
    [([0.0], [np.inf], "finite integer"), ([0.5], [3.0], "finite integer")],
)
def test_bounds_must_be_finite_integers(low: list[float], high: list[float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        CellOneHot.from_bounds((0,), np.array(low), np.array(high), input_dim=1)


def test_extractor_checks_its_keys_and_sizes() -> None:
    space = spaces.Dict({"a": spaces.Box(0, 3, (2,)), "b": spaces.Box(-1, 1, (1,))})
    encoding = CellOneHot.from_bounds((0, 1), np.zeros(2), np.full(2, 3.0), input_dim=2)
    extractor = CellOneHotExtractor(space, {"a": encoding})
    assert extractor.features_dim == 8 + 1
    out = extractor({"a": th.tensor([[1.0, 3.0]]), "b": th.tensor([[0.25]])})
    np.testing.assert_array_equal(out.numpy(), [[0, 1, 0, 0, 0, 0, 0, 1, 0.25]])
    # in numpy, every key into one float32 buffer (a training phase's features)
    observations = {"a": np.array([[1.0, 3.0], [0.0, 2.0]]), "b": np.array([[0.25], [-0.5]])}
    expected = extractor({key: th.tensor(value, dtype=th.float32) for key, value in observations.items()})
    np.testing.assert_array_equal(extractor.numpy_forward(observations), expected.numpy())
    with pytest.raises(ValueError, match="lacks"):
        CellOneHotExtractor(space, {"c": encoding})
    with pytest.raises(ValueError, match="expects"):
        CellOneHotExtractor(space, {"b": encoding})


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_maze_levels_use_the_encoding_by_default_and_acting_matches_the_network(algorithm: type) -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=1)
    model = algorithm(env, seed=0, **TINY)
    assert model.uses_one_hot_cells
    obs, _ = env.reset(seed=1)
    for level in model.actuator.levels:
        q_net = level.model.policy.q_net
        assert isinstance(q_net.features_extractor, CellOneHotExtractor)
        goal = obs["desired_goals"][0]
        with th.no_grad():
            expected = q_net(
                {
                    "observation": th.tensor(obs["observation"][None], dtype=th.float32),
                    "desired_goal": th.tensor(goal[None], dtype=th.float32),
                }
            ).numpy()[0]
        np.testing.assert_allclose(level._network(level._policy_input(obs["observation"], goal)), expected, atol=1e-5)
    raw = algorithm(env, seed=0, one_hot_cells=False, **TINY)
    assert not raw.uses_one_hot_cells
    assert not isinstance(raw.actuator.levels[0].model.policy.q_net.features_extractor, CellOneHotExtractor)


def test_one_hot_cells_errors_name_the_parameter() -> None:
    with pytest.raises(ValueError, match="one_hot_cells"):
        HRLMG(gym.make("PointMultiGoal-v0"), one_hot_cells=True, **TINY)
    with pytest.raises(ValueError, match="one_hot_cells"):
        HRLMG(gym.make("Maze2DMultiGoal-v0", m=0), one_hot_cells=1, **TINY)


def test_a_model_with_raw_inputs_loads_with_a_clear_hint(tmp_path) -> None:  # type: ignore[no-untyped-def]
    env = gym.make("Maze2DMultiGoal-v0", m=0)
    HRLMG(env, seed=0, one_hot_cells=False, **TINY).save(tmp_path / "raw")
    # a saved False is kept
    assert not HRLMG.load(tmp_path / "raw.zip", env=env).uses_one_hot_cells
    # a model saved before the option existed has no entry and gets the default (None: encode):
    # simulated by overriding the saved value at load
    with pytest.raises(RuntimeError, match="one_hot_cells=False"):
        HRLMG.load(tmp_path / "raw.zip", env=env, one_hot_cells=None)


def test_an_encoding_pickled_by_an_earlier_version_loads_and_encodes_the_same() -> None:
    # before 24 December 2026 the derived fields were the identity matrices of each coordinate
    encoding = CellOneHot((0, 1), (1, 1), (19, 19), 11)
    earlier_state = {
        "coordinate_indices": (0, 1),
        "low": (1, 1),
        "sizes": (19, 19),
        "input_dim": 11,
        "other_indices": list(range(2, 11)),
        "_identities": [np.eye(19), np.eye(19)],
        "_offsets": [0, 19, 38],
    }
    loaded = object.__new__(CellOneHot)
    loaded.__setstate__(earlier_state)
    values = np.array([[3.0, 19.0, *([1.0, 0.0] * 4), 1.0], [0.0, 25.0, *([0.0] * 9)]])
    assert loaded == encoding
    np.testing.assert_array_equal(loaded.numpy(values), encoding.numpy(values))
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(encoding)).numpy(values), encoding.numpy(values))
