"""Summarise the JSON-lines curves written by ``learning_curve.py`` as a markdown table.

python benchmarks/summarize_curves.py results/point2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", help="an --out folder of learning_curve.py")
    parser.add_argument("--threshold", type=float, default=0.9, help="success rate to report the first crossing of")
    parser.add_argument("--last", type=int, default=10, help="batches averaged in the 'mean of the last' column")
    args = parser.parse_args()
    curves = {
        path.stem.removeprefix("curve_"): [json.loads(line) for line in path.read_text().splitlines() if line]
        for path in sorted(Path(args.folder).glob("curve_seed*.jsonl"))
    }
    print(
        f"| seed | batches | primitive steps | final success | mean of the last {args.last} | best success "
        f"| drop best -> final | first >= {args.threshold:.0%} at steps | wall time (s) | peak memory (MB) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for seed, rows in curves.items():
        if not rows:
            continue
        crossing = next((row["timesteps"] for row in rows if row["success_rate"] >= args.threshold), None)
        tail = [row["success_rate"] for row in rows[-args.last :]]
        best = max(row["success_rate"] for row in rows)
        first = "never" if crossing is None else f"{crossing:,}"
        print(
            f"| {seed.removeprefix('seed')} | {len(rows)} | {rows[-1]['timesteps']:,} | {rows[-1]['success_rate']:.2f} "
            f"| {sum(tail) / len(tail):.2f} | {best:.2f} | {best - rows[-1]['success_rate']:.2f} | {first} "
            f"| {rows[-1]['wall_time_s']:.0f} | {max(row.get('peak_rss_mb', 0) for row in rows):.0f} |"
        )
    print()
    print("success rate per batch (deterministic test episodes):")
    for seed, rows in curves.items():
        print(f"- {seed}: " + ", ".join(f"{row['success_rate']:.2f}" for row in rows))


if __name__ == "__main__":
    main()
