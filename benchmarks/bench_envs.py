"""Environment throughput: random-action steps per second for every registered environment id.

Each environment is made through ``gym.make`` (with the wrappers a learner gets), actions are
pre-sampled from the seeded action space, the episode is reset on termination or truncation, and
only the ``step`` calls are timed. For the MuJoCo environments the bare physics rate is measured in
the same run: ``mujoco.mj_step(model, data, nstep=frame_skip)`` with random controls on a fresh
``MjData`` of the environment's own model, i.e. what one primitive action costs without any Python
around it. The ratio ``env_rate / bare_rate`` is the share of time spent in physics.

The process is pinned to one core and numerical libraries to one thread, so the numbers describe a
single environment on a single core.

Usage::

    python benchmarks/bench_envs.py                      # all ids, default steps
    python benchmarks/bench_envs.py --ids PointMultiGoal-v0 --steps 50000 --json out.json
"""

from __future__ import annotations

import os

# Before numpy (or anything that starts a thread pool) is imported.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import asdict, dataclass  # noqa: E402
from typing import Any  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import sb3_hrlmg  # noqa: E402

#: Throughput targets: (kind, value). "ratio" compares with the bare physics rate.
TARGETS: dict[str, tuple[str, float]] = {
    "Ant": ("ratio", 0.85),
    "Point": ("rate", 20_000.0),
    "Maze": ("rate", 100_000.0),
}

#: Timed steps per repeat when ``--steps`` is not given: about 5-20 s per id on one core (the ant
#: runs at roughly a thousand steps per second, the maze at several hundred thousand).
DEFAULT_STEPS: dict[str, int] = {"Ant": 3_000, "Point": 20_000, "Maze": 100_000}
FALLBACK_STEPS = 10_000


#: A MuJoCo state to start the bare physics from: (qpos, qvel).
State = tuple[np.ndarray, np.ndarray]


@dataclass
class Result:
    """One environment's measurement (best of the repeats)."""

    env_id: str
    steps: int
    env_steps_per_s: float
    bare_steps_per_s: float | None
    ratio: float | None
    target: str
    meets_target: bool
    env_repeats: list[float]
    bare_repeats: list[float] | None


def pin_to_one_core(core: int | None) -> int | None:
    """Pin this process to one core (Linux); return the core, or None where unsupported."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed[0] if core is None else core
    if chosen not in allowed:
        raise SystemExit(f"--core {chosen} is not available to this process; allowed cores: {allowed}")
    os.sched_setaffinity(0, {chosen})
    return chosen


def target_for(env_id: str) -> tuple[str, float] | None:
    for prefix, target in TARGETS.items():
        if env_id.startswith(prefix):
            return target
    return None


def default_steps(env_id: str) -> int:
    for prefix, steps in DEFAULT_STEPS.items():
        if env_id.startswith(prefix):
            return steps
    return FALLBACK_STEPS


def env_rate(env: gym.Env, actions: list[Any], seed: int) -> float:
    """Steps per second of ``env.step`` over the given actions (resets are not timed)."""
    env.reset(seed=seed)
    step = env.step
    clock = time.perf_counter
    elapsed = 0.0
    for action in actions:
        start = clock()
        _, _, terminated, truncated, _ = step(action)
        elapsed += clock() - start
        if terminated or truncated:
            env.reset()
    return len(actions) / elapsed


def bare_rate(model: Any, frame_skip: int, controls: np.ndarray, reset_every: int, start: State) -> float:
    """Steps per second of ``frame_skip`` physics substeps per step, random controls, no Python env.

    The physics starts from ``start`` (a state the environment reset to) and goes back to it as
    often as the environment's step limit would reset it, so that it sees the same kind of motion
    and contacts as in ``env_rate``.
    """
    import mujoco

    data = mujoco.MjData(model)

    def restart() -> None:
        mujoco.mj_resetData(model, data)
        data.qpos[:], data.qvel[:] = start
        mujoco.mj_forward(model, data)

    restart()
    mj_step = mujoco.mj_step
    ctrl = data.ctrl
    begin = time.perf_counter()
    for i, control in enumerate(controls):
        if i % reset_every == reset_every - 1:
            restart()
        ctrl[:] = control
        mj_step(model, data, nstep=frame_skip)
    return len(controls) / (time.perf_counter() - begin)


def bench(env_id: str, steps: int, repeats: int, warmup: int, seed: int, env_kwargs: dict[str, Any]) -> Result:
    env = gym.make(env_id, **env_kwargs)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env_rate(env, actions[:warmup], seed)

    unwrapped: Any = env.unwrapped
    model = getattr(unwrapped, "model", None)
    controls = None
    frame_skip, reset_every, start = 1, 1, (np.zeros(0), np.zeros(0))
    if model is not None:
        rng = np.random.default_rng(seed)
        low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
        controls = rng.uniform(low, high, size=(steps, model.nu))
        frame_skip = int(unwrapped.frame_skip)
        reset_every = max(1, int(unwrapped.max_episode_steps))
        env.reset(seed=seed)
        start = (unwrapped.data.qpos.copy(), unwrapped.data.qvel.copy())
        bare_rate(model, frame_skip, controls[:warmup], reset_every, start)

    env_repeats: list[float] = []
    bare_repeats: list[float] = []
    # Interleaved, so that a disturbance on the machine hits both measurements alike.
    for r in range(repeats):
        env_repeats.append(env_rate(env, actions, seed + 1 + r))
        if controls is not None:
            bare_repeats.append(bare_rate(model, frame_skip, controls, reset_every, start))
    env.close()

    best_env = max(env_repeats)
    best_bare = max(bare_repeats) if bare_repeats else None
    ratio = best_env / best_bare if best_bare else None
    target = target_for(env_id)
    if target is None:
        target_text, meets = "-", True
    elif target[0] == "ratio":
        target_text, meets = f"ratio >= {target[1]:.2f}", ratio is not None and ratio >= target[1]
    else:
        target_text, meets = f">= {target[1]:,.0f} steps/s", best_env >= target[1]
    return Result(env_id, steps, best_env, best_bare, ratio, target_text, meets, env_repeats, bare_repeats or None)


def markdown_table(results: list[Result]) -> str:
    lines = [
        "| env id | env steps/s | bare physics steps/s | env / bare | target | met |",
        "|---|---:|---:|---:|---|:-:|",
    ]
    for r in results:
        bare = f"{r.bare_steps_per_s:,.0f}" if r.bare_steps_per_s is not None else "-"
        ratio = f"{r.ratio:.2f}" if r.ratio is not None else "-"
        met = "yes" if r.meets_target else "**no**"
        lines.append(f"| {r.env_id} | {r.env_steps_per_s:,.0f} | {bare} | {ratio} | {r.target} | {met} |")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--ids",
        nargs="+",
        default=None,
        help="environment ids (default: every id in sb3_hrlmg.ENV_ENTRY_POINTS)",
    )
    parser.add_argument(
        "--steps",
        type=int,
        default=None,
        help=f"timed steps per repeat, for every id (default per family: {DEFAULT_STEPS}, else {FALLBACK_STEPS})",
    )
    parser.add_argument("--repeats", type=int, default=3, help="repeats per id; the best is reported (default: 3)")
    parser.add_argument("--warmup", type=int, default=500, help="untimed steps before measuring (default: 500)")
    parser.add_argument("--n-goals", type=int, default=None, help="n_goals for every env (default: env default)")
    parser.add_argument("--seed", type=int, default=0, help="seed of actions and resets (default: 0)")
    parser.add_argument("--core", type=int, default=None, help="core to pin to (default: first allowed core)")
    parser.add_argument("--json", type=str, default=None, metavar="OUT", help="write the results as JSON here")
    parser.add_argument("--strict", action="store_true", help="exit with status 1 when a target is missed")
    args = parser.parse_args(argv)
    if (args.steps is not None and args.steps < 1) or args.repeats < 1 or args.warmup < 0:
        parser.error("--steps and --repeats must be >= 1 and --warmup >= 0")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    core = pin_to_one_core(args.core)
    ids = args.ids or list(sb3_hrlmg.ENV_ENTRY_POINTS)
    unknown = [i for i in ids if i not in gym.registry]
    if unknown:
        raise SystemExit(f"unknown environment ids {unknown}; registered: {list(sb3_hrlmg.ENV_ENTRY_POINTS)}")
    env_kwargs: dict[str, Any] = {} if args.n_goals is None else {"n_goals": args.n_goals}

    results = []
    for env_id in ids:
        print(f"benchmarking {env_id} ...", flush=True)
        steps = args.steps or default_steps(env_id)
        results.append(bench(env_id, steps, args.repeats, min(args.warmup, steps), args.seed, env_kwargs))

    import mujoco

    machine = {
        "date": datetime.date.today().isoformat(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "pinned_core": core,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "mujoco": mujoco.__version__,
        "sb3_hrlmg": sb3_hrlmg.__version__,
        "torch_imported": "torch" in sys.modules,
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }
    command = "python benchmarks/bench_envs.py " + " ".join(argv if argv is not None else sys.argv[1:])
    print()
    print(f"{command.strip()}  ({machine['date']}, {machine['cpu_count']} cores, pinned to core {core})")
    print()
    print(markdown_table(results))
    if args.json:
        out = os.path.abspath(args.json)
        os.makedirs(os.path.dirname(out), exist_ok=True)
        with open(out, "w") as f:
            payload = {
                "command": command.strip(),
                "machine": machine,
                "results": [asdict(r) for r in results],
            }
            json.dump(payload, f, indent=2)
        print(f"\nwrote {out}")
    missed = [r.env_id for r in results if not r.meets_target]
    if missed:
        print(f"\ntargets missed: {', '.join(missed)}")
    return 1 if (missed and args.strict) else 0


if __name__ == "__main__":
    sys.exit(main())
