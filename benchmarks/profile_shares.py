"""Inclusive time shares of the functions in a sampling profile of collapsed stacks (py-spy's ``raw`` format).

Each line of the input is ``frame;frame;...;frame COUNT``; a function's share is the fraction of
samples whose stack contains it (counted once per sample). Reads plain or gzip-compressed files::

    py-spy record -d 40 -r 50 --pid PID -f raw -o profile.txt      # a running training process
    python benchmarks/profile_shares.py results/profiles/ant_fourrooms_n2_s1_batch3.pyspy.txt.gz --top 30
"""

from __future__ import annotations

import argparse
import collections
import gzip
from pathlib import Path


def inclusive_shares(lines: list[str]) -> tuple[int, collections.Counter[str]]:
    """Total samples and, per function name, the samples whose stack holds it."""
    total = 0
    counts: collections.Counter[str] = collections.Counter()
    for line in lines:
        if not line.strip():
            continue
        stack, samples = line.rsplit(" ", 1)
        n = int(samples)
        total += n
        for name in {frame.split(" (")[0] for frame in stack.split(";")}:
            counts[name] += n
    return total, counts


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("profile", type=Path)
    parser.add_argument("--top", type=int, default=30)
    args = parser.parse_args(argv)
    opener = gzip.open if args.profile.suffix == ".gz" else open
    with opener(args.profile, "rt") as handle:
        total, counts = inclusive_shares(handle.readlines())
    print(f"{total} samples")
    for name, n in counts.most_common(args.top):
        print(f"{100.0 * n / total:5.1f}%  {name}")


if __name__ == "__main__":
    main()
