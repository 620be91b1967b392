"""Run or evaluate a model trained with ``python -m sb3_hrlmg.train``, from the RL Zoo's log layout.

    python -m sb3_hrlmg.enjoy --algo hrlmg --env PointMultiGoal-v0 -f logs [--exp-id N] -n STEPS --no-render
    python -m sb3_hrlmg.enjoy --algo hrlmg --env PointMultiGoal-v0 -f logs --report [--n-eval-episodes 20] [--json FILE]

Without ``--report`` the command line goes to the zoo's own enjoy script (``rl_zoo3.enjoy``), with the
package's algorithms registered and ``-f logs`` (where the trainer writes) as the default folder.

``--report`` (implied by ``--json``) runs an evaluation of our own instead: the model of the chosen
run (last, ``--load-best`` or a checkpoint), the environment rebuilt as in training (the saved
config's wrappers and ``env_kwargs``, then ``--env-kwargs``), ``--n-eval-episodes`` whole episodes
played with :func:`sb3_hrlmg.analysis.evaluation.run_episodes`, deterministic unless ``--stochastic``; it
prints the success rate (all goals reached), the goals reached, the episode length and return, and
writes them as JSON with ``--json``, in the layout of :func:`sb3_hrlmg.analysis.evaluation.evaluation_report`
(the one ``examples/evaluate_model.py`` writes, each episode with its path, goals and subgoals).
``-n`` and ``--no-render`` are accepted and ignored there (episodes, never steps, are counted;
nothing renders). A run with a VecEnv wrapper (``normalize``, ``frame_stack``) is refused there: use
the zoo's enjoy.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.analysis.evaluation import evaluation_report, format_report, run_episodes
from sb3_hrlmg.zoo import ALGORITHMS, AlgorithmNotAvailableError, get_algorithm, register_with_zoo

#: the trainer's default log folder (the zoo's enjoy would default to its hub download folder)
DEFAULT_FOLDER = "logs"


def _parser() -> argparse.ArgumentParser:
    from rl_zoo3.utils import StoreDict

    parser = argparse.ArgumentParser(
        prog="python -m sb3_hrlmg.enjoy",
        description="Run a trained model with the zoo's enjoy script, or evaluate it with --report.",
    )
    parser.add_argument("--algo", default="hrlmg", help=f"algorithm ({', '.join(ALGORITHMS)} or a zoo one)")
    parser.add_argument("--env", required=True, help="environment id")
    parser.add_argument("-f", "--folder", default=DEFAULT_FOLDER, help="log folder of the trainer")
    parser.add_argument("--exp-id", type=int, default=0, help="run number (0: latest, -1: no run folder)")
    parser.add_argument("-n", "--n-timesteps", type=int, default=1000, help="steps for the zoo's enjoy")
    parser.add_argument("--no-render", action="store_true", help="do not render")
    parser.add_argument("--load-best", action="store_true", help="load best_model.zip")
    parser.add_argument("--load-checkpoint", type=int, help="load the checkpoint of this many steps")
    parser.add_argument("--load-last-checkpoint", action="store_true", help="load the last checkpoint")
    parser.add_argument("--deterministic", action="store_true", help="deterministic actions (the default)")
    parser.add_argument("--stochastic", action="store_true", help="exploring actions")
    parser.add_argument("--seed", type=int, default=0, help="seed of the environment and the model")
    parser.add_argument("--device", default="auto", help="torch device")
    parser.add_argument("--env-kwargs", type=str, nargs="+", action=StoreDict, help="extra env kwargs (key:value)")
    parser.add_argument("--verbose", type=int, default=1, help="0: quiet")
    parser.add_argument("--report", action="store_true", help="our evaluation report instead of the zoo's enjoy")
    parser.add_argument(
        "--model",
        type=Path,
        default=None,
        help="evaluate this saved model file (e.g. one of models/) instead of a run of -f; implies --report",
    )
    parser.add_argument("--n-eval-episodes", type=int, default=None, help="episodes of the report (default 10)")
    parser.add_argument("--json", type=Path, default=None, help="write the report to this JSON file")
    return parser


def _env_kwargs(run_params: str, hyperparams: dict[str, Any], cli_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    # as in training: the config's env_kwargs, replaced by --env-kwargs of the training command,
    # updated by this command's --env-kwargs
    env_kwargs = dict(hyperparams.pop("env_kwargs", None) or {})
    args_file = Path(run_params) / "args.yml"
    if args_file.is_file():
        train_args = yaml.load(args_file.read_text(), Loader=yaml.UnsafeLoader)
        if train_args.get("env_kwargs") is not None:
            env_kwargs = dict(train_args["env_kwargs"])
    env_kwargs.update(cli_kwargs or {})
    return env_kwargs


def evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate the model a command line names; returns the report (see the module docstring)."""
    from huggingface_sb3 import EnvironmentName
    from rl_zoo3.utils import create_test_env, get_model_path, get_saved_hyperparams

    algo_class = get_algorithm(args.algo) if args.algo in ALGORITHMS else _zoo_algorithm(args.algo)
    env_name = EnvironmentName(args.env)
    if args.model is not None:
        # a model file outside the zoo's log layout: no saved hyperparameters, the env kwargs given here
        if not args.model.is_file():
            raise ValueError(f"--model {args.model} is not a file")
        hyperparams: dict[str, Any] = {}
        model_path, stats_path = str(args.model), None
        env_kwargs = dict(args.env_kwargs or {})
    else:
        _, model_path, log_path = get_model_path(
            args.exp_id,
            args.folder,
            args.algo,
            env_name,
            args.load_best,
            args.load_checkpoint,
            args.load_last_checkpoint,
        )
        run_params = os.path.join(log_path, env_name)
        hyperparams, stats_path = get_saved_hyperparams(run_params, test_mode=True)
        env_kwargs = _env_kwargs(run_params, hyperparams, args.env_kwargs)
    env = create_test_env(
        env_name.gym_id,
        n_envs=1,
        stats_path=stats_path,
        seed=args.seed,
        should_render=False,
        hyperparams=hyperparams,
        env_kwargs=env_kwargs,
    )
    if not isinstance(env, DummyVecEnv):
        # run_episodes plays one unvectorised environment; a VecEnv wrapper (VecNormalize, frame
        # stacking) would be skipped and the model would see other observations than in training
        raise ValueError(
            f"--report plays its episodes on the run's environment without VecEnv wrappers, but this run's is "
            f"wrapped in {type(env).__name__}; use the zoo's enjoy (the same command without --report)"
        )
    model = algo_class.load(model_path, env=env, device=args.device, seed=args.seed)
    deterministic = not args.stochastic
    n_episodes = 10 if args.n_eval_episodes is None else args.n_eval_episodes
    if n_episodes < 1:
        raise ValueError(f"--n-eval-episodes must be >= 1, got {n_episodes}")

    started = time.time()
    # the one environment of the test VecEnv (the config's wrappers, its Monitor), first reset with
    # the seed the VecEnv would have used: the same episodes as stepping the VecEnv itself
    records = run_episodes(model, env.envs[0], n_episodes, deterministic=deterministic, seed=args.seed)
    env.close()

    # the layout examples/evaluate_model.py writes too
    return evaluation_report(
        records,
        algo=args.algo,
        env_id=env_name.gym_id,
        model_path=model_path,
        env_kwargs=env_kwargs,
        deterministic=deterministic,
        seed=args.seed,
        elapsed_s=time.time() - started,
    )


def _zoo_algorithm(name: str) -> Any:
    from rl_zoo3.utils import ALGOS

    if name not in ALGOS:
        raise AlgorithmNotAvailableError(f"unknown algorithm {name!r}: choose one of {', '.join(ALGOS)}")
    return ALGOS[name]


def main(argv: list[str] | None = None) -> None:
    """Parse the command line (``sys.argv[1:]`` by default) and run the zoo's enjoy or the report."""
    argv = sys.argv[1:] if argv is None else list(argv)
    register_with_zoo()
    parser = _parser()
    args, unknown = parser.parse_known_args(argv)
    report_mode = args.report or args.json is not None or args.model is not None
    try:
        if args.algo in ALGORITHMS:
            get_algorithm(args.algo)
        if report_mode:
            if unknown:
                parser.error(f"unrecognized arguments with --report: {' '.join(unknown)}")
            report = evaluate(args)
        elif args.n_eval_episodes is not None:
            parser.error("--n-eval-episodes is an option of --report")
    except (AlgorithmNotAvailableError, ValueError, AssertionError) as error:
        sys.exit(f"sb3_hrlmg.enjoy: error: {error}")

    if report_mode:
        if args.verbose > 0:
            print(format_report(report))
        if args.json is not None:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(report, indent=2) + "\n")
            if args.verbose > 0:
                print(f"report written to {args.json}")
        return

    from rl_zoo3.enjoy import enjoy

    # the zoo's enjoy reads sys.argv itself; repeating the parsed values sets our defaults
    # (its own are ppo and the hub download folder) and changes nothing else
    sys.argv = [sys.argv[0], *argv, "--algo", args.algo, "--env", args.env, "-f", args.folder]
    enjoy()


if __name__ == "__main__":
    main()
