"""``python -m sb3_hrlmg.diagnose <name> [flags]``: run one diagnosis (``--help`` lists them)."""

from __future__ import annotations

import argparse
import importlib
import os
from collections.abc import Sequence

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.diagnose import DIAGNOSES
from sb3_hrlmg.diagnose.common import UsageError


def build_parser() -> argparse.ArgumentParser:
    """The command line: one sub-command per diagnosis, its one-line help the first line of its docstring."""
    parser = argparse.ArgumentParser(
        prog="python -m sb3_hrlmg.diagnose",
        description=(
            "Diagnoses of trained models, of the tasks and of learning curves: where episodes are lost, and why."
        ),
    )
    commands = parser.add_subparsers(dest="diagnosis", required=True, metavar="<name>")
    for name, module_name in DIAGNOSES.items():
        module = importlib.import_module(f"sb3_hrlmg.diagnose.{module_name}")
        doc = module.__doc__ or ""
        command = commands.add_parser(
            name,
            help=doc.strip().split("\n")[0],
            description=doc,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(command)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering where a diagnosis renders
    try:
        importlib.import_module(f"sb3_hrlmg.diagnose.{DIAGNOSES[args.diagnosis]}").run(args)
    except UsageError as error:
        parser.error(f"{args.diagnosis}: {error}")


if __name__ == "__main__":
    main()
