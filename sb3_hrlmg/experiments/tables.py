"""An experiment's table and figure from its cells' folders: ``table.md``, ``table.json``, ``curves.png``.

Per group (a row), the mean ± std over its finished seeds of the final batch's test metrics beside the
paper's numbers, the steps and wall-clock each cell cost, and where a group's rows were tested as built
on one source model, their differences paired by seed.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from sb3_hrlmg.experiments.protocol import cell_result, cell_rows
from sb3_hrlmg.experiments.spec import TABLE_METRICS, Cell, CellGroup, CellResult, Experiment


@dataclass
class GroupSummary:
    """A row of the table: a group's cells, mean and spread over seeds of their final test metrics.

    :param group: the group.
    :param cells: its cells' results (those with at least one batch).
    :param metrics: metric -> ``{"mean", "std", "per_seed"}`` (:data:`TABLE_METRICS` that its cells report).
    :param timesteps_per_cell: mean primitive training steps per cell.
    :param wall_time_s_per_cell: mean wall-clock seconds per cell.
    :param source_cost: for a transfer group: its source group's steps and wall-clock per cell.
    :param counted: the cells the metrics and costs average: the finished ones, or, before any has
        finished, every cell with a batch (their latest batch).
    """

    group: CellGroup
    cells: list[CellResult]
    metrics: dict[str, dict[str, Any]]
    timesteps_per_cell: float
    wall_time_s_per_cell: float
    source_cost: dict[str, float] | None = None
    counted: list[str] = field(default_factory=list)

    @property
    def partial(self) -> bool:
        """Whether the numbers come from cells still running (none of the group has finished)."""
        return bool(self.cells) and not any(cell.finished for cell in self.cells)

    def to_dict(self) -> dict[str, Any]:
        group = self.group
        return {
            "group": group.name,
            "label": group.label,
            "algo": group.algo,
            "env": group.env_id,
            "env_kwargs": dict(group.env_kwargs),
            "train_env_kwargs": dict(group.train_env_kwargs),
            "hyperparams": dict(group.hyperparams),
            "n_envs": group.n_envs,
            "n_goals": group.env_kwargs.get("n_goals"),
            "protocol": asdict(group.protocol),
            "actuator_from": group.actuator_from,
            "adopt": group.adopt,
            "source_cost": self.source_cost,
            "paper": None if group.paper is None else asdict(group.paper),
            "seeds": [cell.seed for cell in self.cells],
            "finished": sum(cell.finished for cell in self.cells),
            "batches": [cell.batches for cell in self.cells],
            "timesteps_per_cell": self.timesteps_per_cell,
            "wall_time_s_per_cell": self.wall_time_s_per_cell,
            "metrics": self.metrics,
            "counted": list(self.counted),
            "partial": self.partial,
            "cells": [asdict(cell) for cell in self.cells],
        }


def summarize_groups(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> list[GroupSummary]:
    """The table's rows for the groups of ``cells``, read from the cells' folders.

    A group's numbers average its finished cells only, so that a seed stopped part-way does not pull
    the mean of finished ones; before any cell of the group has finished, they average every cell's
    latest batch (marked partial in the table).
    """
    results = {cell.name: cell_result(root, cell) for cell in cells}
    summaries: dict[str, GroupSummary] = {}
    for group in experiment.groups:
        mine = [results[c.name] for c in cells if c.group == group.name and results[c.name].batches]
        group_cells = [c for c in cells if c.group == group.name]
        if not group_cells:
            continue
        # the protocol the cells ran under (the command line's --max-batches included), not the grid file's
        group = replace(group, protocol=group_cells[0].protocol)
        counted = [cell for cell in mine if cell.finished] or mine
        metrics: dict[str, dict[str, Any]] = {}
        for key in TABLE_METRICS:
            values = [cell.final[key] for cell in counted if key in cell.final]
            if values:
                metrics[key] = {"mean": float(np.mean(values)), "std": float(np.std(values)), "per_seed": values}
        summaries[group.name] = GroupSummary(
            group=group,
            cells=mine,
            metrics=metrics,
            timesteps_per_cell=float(np.mean([c.timesteps for c in counted])) if counted else 0.0,
            wall_time_s_per_cell=float(np.mean([c.wall_time_s for c in counted])) if counted else 0.0,
            counted=[cell.name for cell in counted],
        )
    for summary in summaries.values():
        source = summary.group.actuator_from
        if source is not None and source in summaries:
            summary.source_cost = {
                "timesteps_per_cell": summaries[source].timesteps_per_cell,
                "wall_time_s_per_cell": summaries[source].wall_time_s_per_cell,
            }
    return list(summaries.values())


def _spread(metrics: Mapping[str, Mapping[str, Any]], key: str, digits: int = 2) -> str:
    if key not in metrics:
        return "-"
    return f"{metrics[key]['mean']:.{digits}f} ± {metrics[key]['std']:.{digits}f}"


def markdown_table(experiment: Experiment, summaries: Sequence[GroupSummary]) -> str:
    """The experiment's table: ours beside the paper's, then the other test metrics."""
    lines = [
        f"# {experiment.name}",
        "",
        experiment.description,
        "",
        "Final batch's deterministic test episodes, mean ± std over the finished seeds (population std); "
        "a group none of whose seeds has finished shows their latest batch, marked partial.",
        "",
        "| group | algorithm | env | goals | seeds (finished) | batches | success | goals reached | goals fraction "
        "| paper | steps per cell | wall-clock per cell | notes |",
        "|---|---|---|---:|---:|---|---:|---:|---:|---|---:|---:|---|",
    ]
    for s in summaries:
        g = s.group
        batches = ", ".join(str(cell.batches) for cell in s.cells) or "0"
        if g.protocol.max_batches == 0:
            batches = "none: tested as built"
        notes = ""
        # the cells' own records name where an adopted run came from (the grid may no longer say)
        sources = sorted({cell.adopted_from for cell in s.cells if cell.adopted_from is not None})
        if sources:
            # a run of another group of this experiment (equal settings), or one made outside the runner
            own = all(Path(source).parent.name == experiment.name for source in sources)
            made = "another group's cells" if own else "trained outside the runner"
            notes = (
                f"adopted: the runs of {', '.join(f'`{source}`' for source in sources)} (same settings, checked; "
                f"{made})"
            )
        if g.actuator_from is not None:
            notes = f"actuator transfer from `{g.actuator_from}`"
            if s.source_cost is not None:
                notes += (
                    f" (source: {s.source_cost['timesteps_per_cell']:,.0f} steps, "
                    f"{s.source_cost['wall_time_s_per_cell'] / 3600:.1f} h per cell)"
                )
        unfinished = len(s.cells) - sum(c.finished for c in s.cells)
        if s.partial:
            notes += f"{'; ' if notes else ''}partial: no seed finished, the latest batch of each"
        elif unfinished:
            notes += f"{'; ' if notes else ''}{unfinished} unfinished seed(s) not in the mean"
        if g.protocol.converged_success is not None:
            # the final row is the last of a streak that met the bar: say so beside the number
            notes += (
                f"{'; ' if notes else ''}a cell ends once {g.protocol.converged_batches} test batches in a row "
                f"reach {g.protocol.converged_success:.2f} (or at its budget)"
            )
        lines.append(
            f"| {g.name} | {g.label} | {g.env_id} | {g.env_kwargs.get('n_goals', '-')} "
            f"| {len(s.cells)} ({sum(c.finished for c in s.cells)}) "
            f"| {batches}{'' if g.protocol.max_batches == 0 else f' / {g.protocol.max_batches}'} "
            f"| {_spread(s.metrics, 'success_rate')} | {_spread(s.metrics, 'goals_reached')} "
            f"| {_spread(s.metrics, 'goals_fraction')} | {g.paper if g.paper is not None else '-'} "
            f"| {s.timesteps_per_cell:,.0f} | {s.wall_time_s_per_cell / 3600:.2f} h | {notes} |"
        )
    lines += [
        "",
        "| group | episode length | path length | fell over | nearest-first order (episodes) "
        "| nearest choice (decisions) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for s in summaries:
        lines.append(
            f"| {s.group.name} | {_spread(s.metrics, 'ep_len', 1)} | {_spread(s.metrics, 'path_length', 1)} "
            f"| {_spread(s.metrics, 'fell_over_rate')} | {_spread(s.metrics, 'nearest_order_rate')} "
            f"| {_spread(s.metrics, 'nearest_choice_rate')} |"
        )
    lines += paired_comparison_lines(summaries)
    lines += [
        "",
        "Goals fraction: goals reached / n goals. Path length: (x, y) distance travelled. Fell over: share of "
        "episodes with `info['fell_over']` at some step (Ant). Nearest-first order: share of episodes whose goals "
        "were reached in the greedy nearest-first order from the start; nearest choice: share of the hierarchy's "
        "goal choices that picked the nearest unreached goal (HRL-MG, HAC).",
    ]
    return "\n".join(lines) + "\n"


def paired_comparisons(summaries: Sequence[GroupSummary]) -> dict[str, list[GroupSummary]]:
    """The groups tested as built (protocol ``max_batches`` 0) on one source group's models and one test
    environment, keyed by the source's name and the goal count, where there are at least two: a seed's
    cells of such groups meet the same test episodes (the test environment is seeded with
    ``10_000 + seed``), so their differences are paired by seed. The group that keeps the source's learned
    selector (``transfer_selector``) comes first, as the reference."""
    by_source: dict[tuple[str, str], list[GroupSummary]] = {}
    for summary in summaries:
        group = summary.group
        if group.protocol.max_batches == 0 and group.actuator_from is not None and summary.cells:
            test_env = f"{group.env_id} {json.dumps(dict(group.env_kwargs), sort_keys=True)}"
            by_source.setdefault((group.actuator_from, test_env), []).append(summary)
    return {
        f"{source}, {members[0].group.env_kwargs.get('n_goals', '-')} goals": sorted(
            members, key=lambda s: not s.group.hyperparams.get("transfer_selector", False)
        )
        for (source, _), members in by_source.items()
        if len(members) >= 2
    }


def paired_comparison_lines(summaries: Sequence[GroupSummary]) -> list[str]:
    """Markdown lines of :func:`paired_comparisons`: per row, the mean over the seeds every row of its
    source has finished, and its difference from the reference row, mean ± std of the per-seed differences."""
    comparisons = paired_comparisons(summaries)
    if not comparisons:
        return []
    lines = [
        "",
        "Untrained rows on one source model, paired by seed (the same test episodes); differences from the "
        "first row of each source, mean ± std over the seeds:",
        "",
        "| source, goals | seeds | row | success | success - first row | episode length | episode length - first row |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for source, members in comparisons.items():
        finals = [{cell.seed: cell.final for cell in member.cells if cell.finished} for member in members]
        seeds = sorted(set.intersection(*(set(final) for final in finals)))
        if not seeds:
            continue
        for member, final in zip(members, finals, strict=True):
            cells = []
            for key in ("success_rate", "ep_len"):
                values = np.array([final[seed].get(key, np.nan) for seed in seeds])
                reference = np.array([finals[0][seed].get(key, np.nan) for seed in seeds])
                digits = 2 if key == "success_rate" else 0
                difference = values - reference
                cells.append(f"{np.mean(values):.{digits}f}")
                cells.append(
                    "-"
                    if member is members[0]
                    else f"{np.mean(difference):+.{digits}f} ± {np.std(difference):.{digits}f}"
                )
            seed_list = ", ".join(str(seed) for seed in seeds)
            lines.append(f"| {source} | {seed_list} | {member.group.name} | {' | '.join(cells)} |")
    return lines


def write_figure(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> Path | None:
    """Write ``ROOT/curves.png``: test success against training episodes per group, the mean over its
    seeds with their range and each seed faintly (:func:`sb3_hrlmg.analysis.plotting.plot_learning_curves`).

    Groups whose cells have fewer than 2 curve rows (not started, or tested only) are left out.
    :return: the figure's path, or ``None`` when no group has a curve to draw.
    """
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for group in experiment.groups:
        curves = {f"seed{cell.seed}": cell_rows(root, cell) for cell in cells if cell.group == group.name}
        curves = {seed: rows for seed, rows in curves.items() if len(rows) >= 2}
        if curves:
            runs[f"{group.label} ({group.name})" if group.label != group.name else group.name] = curves
    if not runs:
        return None
    from sb3_hrlmg.analysis.plotting import plot_learning_curves  # matplotlib: only where there is a figure to draw

    return plot_learning_curves(runs, Path(root) / "curves.png", title=f"{experiment.name}: test success per batch")


def milestone_batches(max_batches: int) -> list[int]:
    """The batches a curve is shown at in the tables: its quarters (``[5, 10, 15, 20]`` of 20 batches)."""
    return sorted({round(max_batches * quarter / 4) for quarter in range(1, 5)} - {0}) if max_batches >= 4 else []


#: the batches at a curve's end that the tables average (beside its best batch)
LAST_BATCHES = 5

#: the shares of a step budget a step-bounded cell's curve is shown at
STEP_QUARTERS = (0.25, 0.5, 0.75, 1.0)


def _step_bounded(cell: Cell) -> bool:
    """Whether a cell's protocol ends at a step budget (``max_steps``) rather than at a batch count."""
    return cell.protocol.max_steps < type(cell.protocol)().max_steps


def _at_steps(rows: Sequence[Mapping[str, Any]], steps: float) -> Mapping[str, Any] | None:
    """The first curve row at or past ``steps`` training steps (``None``: the curve has not got there)."""
    return next((row for row in rows if int(row["timesteps"]) >= steps), None)


def milestone_lines(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> list[str]:
    """Each cell's test success at the quarters of its protocol (rows of its curve), with its steps and
    wall-clock so far: how fast each seed learned, which the final batch alone does not say.

    Cells that end at a batch count are shown at the quarters of the longest protocol's batches; cells that
    end at a step budget (``max_steps``, the mazes' grids) at the first batch past each quarter of their own
    budget, in a table of their own.
    """
    lines: list[str] = []
    by_batches = [cell for cell in cells if not _step_bounded(cell)]
    batches = milestone_batches(max((cell.protocol.max_batches for cell in by_batches), default=0))
    rows_of = {cell.name: sorted(cell_rows(root, cell), key=lambda row: int(row["batch"])) for cell in cells}
    batch_lines: list[str] = []
    for cell in by_batches:
        batch_rows = {int(row["batch"]): row for row in rows_of[cell.name]}
        if not batch_rows:
            continue
        last = batch_rows[max(batch_rows)]
        values = [f"{batch_rows[batch]['success_rate']:.2f}" if batch in batch_rows else "-" for batch in batches]
        successes = [float(batch_rows[batch]["success_rate"]) for batch in sorted(batch_rows)]
        best, recent = max(successes), successes[-LAST_BATCHES:]
        hours = float(last["wall_time_s"]) / 3600
        batch_lines.append(
            f"| {cell.name} | {' | '.join(values)} | {best:.2f} | {sum(recent) / len(recent):.2f} | "
            f"{int(last['timesteps']):,} | {hours:.2f} h |"
        )
    if batches and batch_lines:
        lines += [
            "",
            f"Test success per cell after batches {', '.join(str(batch) for batch in batches)} (each cell's curve), "
            f"its best batch and the mean of its last {LAST_BATCHES} batches (the drop from best to final, and how "
            "steady the end of the curve is), with its steps and wall-clock at its last batch:",
            "",
            f"| cell | {' | '.join(f'batch {batch}' for batch in batches)} | best | last {LAST_BATCHES} | steps | "
            "wall-clock |",
            f"|---|{'---:|' * (len(batches) + 4)}",
            *batch_lines,
        ]
    step_lines: list[str] = []
    for cell in cells:
        rows = rows_of[cell.name]
        if not _step_bounded(cell) or not rows:
            continue
        budget = cell.protocol.max_steps
        reached = [_at_steps(rows, share * budget) for share in STEP_QUARTERS]
        # a cell that ended early (converged) shows its last row from there on
        if cell_finished_early(cell, rows):
            reached = [row if row is not None else rows[-1] for row in reached]
        values = [f"{row['success_rate']:.2f}" if row is not None else "-" for row in reached]
        last = rows[-1]
        hours = float(last["wall_time_s"]) / 3600
        step_lines.append(
            f"| {cell.name} | {budget:,} | {' | '.join(values)} | {int(last['timesteps']):,} | {hours:.2f} h |"
        )
    if step_lines:
        shares = " | ".join(f"{share:.0%} of the steps" for share in STEP_QUARTERS)
        lines += [
            "",
            "Test success per step-bounded cell at the first batch past each quarter of its step budget (a cell "
            "that ended early, converged, keeps its last value), with its steps and wall-clock at its last batch:",
            "",
            f"| cell | budget | {shares} | steps | wall-clock |",
            f"|---|{'---:|' * (len(STEP_QUARTERS) + 3)}",
            *step_lines,
        ]
    return lines


def cell_finished_early(cell: Cell, rows: Sequence[Mapping[str, Any]]) -> bool:
    """Whether a step-bounded cell's curve ended before its budget because it converged
    (``converged_success``)."""
    threshold, streak = cell.protocol.converged_success, cell.protocol.converged_batches
    if threshold is None or len(rows) < streak:
        return False
    return all(float(row["success_rate"]) >= threshold for row in rows[-streak:])


def write_table(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> tuple[Path, Path]:
    """Write ``ROOT/table.md`` and ``ROOT/table.json``, and ``ROOT/curves.png`` where there are curves
    (:func:`write_figure`); returns the table's paths."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    write_figure(experiment, cells, root)
    summaries = summarize_groups(experiment, cells, root)
    markdown, data = root / "table.md", root / "table.json"
    milestones = milestone_lines(experiment, cells, root)
    markdown.write_text(markdown_table(experiment, summaries) + "".join(line + "\n" for line in milestones))
    data.write_text(
        json.dumps(
            {
                "experiment": experiment.name,
                "description": experiment.description,
                "groups": [summary.to_dict() for summary in summaries],
            },
            indent=1,
        )
    )
    return markdown, data


__all__ = [
    "GroupSummary",
    "cell_finished_early",
    "markdown_table",
    "milestone_batches",
    "milestone_lines",
    "paired_comparison_lines",
    "paired_comparisons",
    "summarize_groups",
    "write_figure",
    "write_table",
]
