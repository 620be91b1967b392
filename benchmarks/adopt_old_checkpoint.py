"""Turn a run's checkpoint of the old layout into a checkpoint folder that ``--resume`` continues.

Runs started before the checkpoint folders existed left ``OUT/checkpoint_seed<k>.zip`` and
``OUT/buffers_seed<k>.pkl``, written one after the other, so a kill between the two writes could pair
batch k's model with batch k+1's buffers. This script adopts such a checkpoint only when the pair is
consistent:

* the curve file's last row is the model's batch: its ``timesteps`` equal the model's step count and
  its rows are numbered 1 .. k without a gap;
* the bottom level's buffer (one transition per primitive step) holds exactly that many transitions
  (fewer than its capacity), for the package's hierarchies; the replay buffer does, for stock SB3 models.

It then writes ``OUT/checkpoint_seed<k>/`` with ``sb3_hrlmg.protocol.save_checkpoint`` and renames the old
files to ``*.adopted``. Example::

    python benchmarks/adopt_old_checkpoint.py --algo hrlmg --env AntMultiGoal-v0 --n-goals 2 \\
        --out results/ant2_l3 --seeds 0 1
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import gymnasium as gym

from sb3_hrlmg import protocol


def bottom_buffer_size(model: Any) -> tuple[int, int]:
    """(transitions, capacity) of the buffer that gets one transition per primitive step."""
    named = getattr(model, "_named_buffers", None)
    if named is not None:
        buffers = named()
        buffer = buffers.get("bottom", buffers.get("level0"))
    else:
        buffer = model.replay_buffer
    return int(buffer.size()), int(buffer.buffer_size)


def adopt(algo: str, env: gym.Env, out: Path, seed: int) -> Path:
    """Check the old checkpoint of ``seed`` in ``out`` and rewrite it as a checkpoint folder."""
    zip_path, buffers_path = out / f"checkpoint_seed{seed}.zip", out / f"buffers_seed{seed}.pkl"
    curve_path = out / f"curve_seed{seed}.jsonl"
    for path in (zip_path, buffers_path, curve_path):
        if not path.is_file():
            raise SystemExit(f"{path} is missing: nothing to adopt for seed {seed}")
    rows = [json.loads(line) for line in curve_path.read_text().splitlines() if line.strip()]
    model = protocol.ALGORITHMS[algo].load(zip_path, env=env)
    model.load_replay_buffer(buffers_path)
    size, capacity = bottom_buffer_size(model)
    problems = []
    if [row["batch"] for row in rows] != list(range(1, len(rows) + 1)):
        problems.append(f"the curve's batches are not 1 .. {len(rows)}")
    if not rows or rows[-1]["timesteps"] != model.num_timesteps:
        last = rows[-1]["timesteps"] if rows else None
        problems.append(f"the curve's last row has {last} steps, the model {model.num_timesteps}")
    if size >= capacity or size != model.num_timesteps:
        problems.append(
            f"the per-step buffer holds {size} transitions (capacity {capacity}), the model {model.num_timesteps} steps"
        )
    if problems:
        raise SystemExit(f"seed {seed}: not adopted, the old checkpoint is inconsistent: " + "; ".join(problems))
    folder = protocol.save_checkpoint(
        model, out, seed, batch=len(rows), wall_time_s=float(rows[-1]["wall_time_s"]), rows=rows
    )
    for path in (zip_path, buffers_path):
        os.replace(path, path.with_name(path.name + ".adopted"))
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", choices=["hrlmg", "hac", "ddpg_her"], default="hrlmg")
    parser.add_argument("--env", required=True)
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of extra environment kwargs")
    parser.add_argument("--out", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    for seed in args.seeds:
        env = protocol.make_env(args.algo, args.env, {"n_goals": args.n_goals, **json.loads(args.env_kwargs)})
        print(f"seed {seed}: adopted as {adopt(args.algo, env, Path(args.out), seed)}", flush=True)


if __name__ == "__main__":
    main()
