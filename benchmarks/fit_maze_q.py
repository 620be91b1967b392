"""How well can a level's network represent the maze's goal-conditioned Q-values? A supervised check.

For every pair (cell, goal cell) of ``Maze2DMultiGoal-v0`` at most ``--horizon`` path steps apart, the
exact Q-values of the four moves under the levels' sparse reward are ``-min(1 + d(next cell, goal),
horizon)`` (``-1`` for the move that reaches the goal), from breadth-first path lengths ``d``. A
network of the given hidden layers is fitted to them by regression (Adam, batches of 1024), with
raw or one-hot coordinates at its input, and we report the share of pairs whose greedy action is a
best one. This isolates representation from exploration and bootstrapping: a network that cannot
fit the exact values cannot learn them by TD either.

Example (the numbers quoted in ``sb3_hrlmg/hierarchy/fast/encoding.py`` and the README)::

    python benchmarks/fit_maze_q.py --m 5 --steps 40000 --configs raw:64,64,64 one_hot:64,64,64 raw:256,256
"""

from __future__ import annotations

import argparse
import time
from collections import deque

import gymnasium as gym
import numpy as np
import torch as th

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.envs.maze import ACTION_OFFSETS
from sb3_hrlmg.hierarchy.fast.encoding import CellOneHot


def path_lengths(walls: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Free cells ``(n_free, 2)`` as (x, y), all-pairs path lengths ``(n_free, n_free)`` and the cell
    each action leads to ``(n_free, 4)``."""
    cells = np.argwhere(~walls)[:, ::-1]
    index = {(int(x), int(y)): i for i, (x, y) in enumerate(cells)}
    successor = np.array(
        [[index.get((int(x) + dx, int(y) + dy), i) for dx, dy in ACTION_OFFSETS] for i, (x, y) in enumerate(cells)]
    )
    unreached = np.iinfo(np.int32).max
    distances = np.full((len(cells), len(cells)), unreached, dtype=np.int64)
    for source in range(len(cells)):
        distances[source, source] = 0
        queue = deque([source])
        while queue:
            cell = queue.popleft()
            for neighbour in successor[cell]:
                if distances[source, neighbour] == unreached:
                    distances[source, neighbour] = distances[source, cell] + 1
                    queue.append(neighbour)
    return cells, distances, successor


def fit(
    inputs: np.ndarray, targets: np.ndarray, hidden: tuple[int, ...], steps: int, seed: int
) -> tuple[float, np.ndarray]:
    """Regress ``targets (N, 4)`` on ``inputs (N, d)``; return the final loss and the greedy actions."""
    th.manual_seed(seed)
    x, y = th.tensor(inputs, dtype=th.float32), th.tensor(targets, dtype=th.float32)
    layers: list[th.nn.Module] = []
    width = x.shape[1]
    for size in hidden:
        layers += [th.nn.Linear(width, size), th.nn.ReLU()]
        width = size
    network = th.nn.Sequential(*layers, th.nn.Linear(width, targets.shape[1]))
    optimizer = th.optim.Adam(network.parameters(), lr=1e-3)
    generator = th.Generator().manual_seed(seed)
    loss = th.tensor(0.0)
    for _ in range(steps):
        batch = th.randint(0, len(x), (1024,), generator=generator)
        loss = th.mean((network(x[batch]) - y[batch]) ** 2)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with th.no_grad():
        greedy = network(x).argmax(dim=1).numpy()
    return float(loss.detach()), greedy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--m", type=int, default=5, help="maze difficulty, n = 11 + 2 m")
    parser.add_argument("--horizon", type=int, default=15, help="pairs at most this many steps apart; Q bound")
    parser.add_argument("--steps", type=int, default=40_000, help="Adam steps per fit")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--configs",
        nargs="+",
        default=["raw:64,64,64", "one_hot:64,64,64"],
        help="encoding:hidden layers, encoding in {raw, one_hot}",
    )
    args = parser.parse_args()
    th.set_num_threads(1)

    env = gym.make("Maze2DMultiGoal-v0", m=args.m).unwrapped
    cells, distances, successor = path_lengths(env._walls)  # type: ignore[attr-defined]
    pairs = np.argwhere((distances > 0) & (distances <= args.horizon))  # (N, 2): (cell, goal)
    cell, goal = pairs[:, 0], pairs[:, 1]
    next_distance = distances[successor[cell], goal[:, None]]  # (N, 4)
    targets = np.where(next_distance == 0, -1.0, -np.minimum(1 + next_distance, args.horizon))
    states = env.observation_table[cells[cell, 1], cells[cell, 0]]  # type: ignore[attr-defined]  # (N, state_dim)
    goals = cells[goal].astype(np.float64)  # (N, 2)
    state_space = env.observation_space["observation"]  # type: ignore[index]
    state_encoding = CellOneHot.from_bounds((0, 1), state_space.low[:2], state_space.high[:2], states.shape[1])
    goal_space = env.goal_spec.goal_space  # type: ignore[attr-defined]
    goal_encoding = CellOneHot.from_bounds((0, 1), goal_space.low, goal_space.high, 2)
    print(f"m = {args.m}: {len(cells)} free cells, {len(pairs)} pairs at most {args.horizon} steps apart")
    print("| input | hidden layers | final loss | greedy action best | time (s) |")
    print("|---|---|---:|---:|---:|")
    for config in args.configs:
        encoding, _, layers = config.partition(":")
        if encoding not in ("raw", "one_hot"):
            raise ValueError(f"--configs encoding must be 'raw' or 'one_hot', got {encoding!r}")
        hidden = tuple(int(size) for size in layers.split(","))
        if encoding == "one_hot":
            inputs = np.concatenate([goal_encoding.numpy(goals), state_encoding.numpy(states)], axis=1)
        else:
            inputs = np.concatenate([goals, states], axis=1)
        start = time.perf_counter()
        loss, greedy = fit(inputs, targets, hidden, args.steps, args.seed)
        best = targets[np.arange(len(targets)), greedy] == targets.max(axis=1)
        seconds = time.perf_counter() - start
        print(f"| {encoding} | {hidden} | {loss:.3f} | {best.mean():.1%} | {seconds:.0f} |", flush=True)


if __name__ == "__main__":
    main()
