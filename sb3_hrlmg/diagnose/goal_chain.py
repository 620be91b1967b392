"""Where multi-goal episodes are lost: the first goal, the goals after it, or a fall.

Loads a trained HRL-MG or HAC model and plays deterministic episodes. Success on n goals is a
chain: the first goal is reached from a standing start, every later one from the state the previous
option ended in (moving, possibly tilted). This diagnosis splits the success rate along that chain:

* ``p(goal k | goal k-1)``: the share of episodes that reached k goals among those that reached k-1;
* the primitive steps each link took, and the (x, y) distance it had to cover;
* why failed episodes failed: the ant fell over (``info["fell_over"]`` at any step) or it was
  still standing when the step limit came.

If ``p(goal 2 | goal 1)`` is well below ``p(goal 1)`` although the second distance is no longer,
the start states that the second option inherits are what the actuator has not learned.

In an arena with rooms (four rooms: ``arena.room_of``), it also splits the options by the doorways
between the room an option starts in and its goal's room (0, 1 or 2), with the share of each that
reached its goal, how many of the bottom level's subgoals lay inside a wall or behind one (the
straight line from where they were proposed crosses a wall), and where the episodes that ended
standing were at the step limit: in their last goal's room or not, how far from that goal and from
the nearest doorway. Time-outs in the goal's
room point at the last metres; time-outs elsewhere at the way between rooms.

Example (the published Ant model)::

    python -m sb3_hrlmg.diagnose goal-chain --model models/hrlmg_ant2.zip \\
        --env AntMultiGoal-v0 --n-goals 2 --episodes 60 --json chain_ant2.json
"""

from __future__ import annotations

import argparse
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_hrlmg.analysis.evaluation import run_episodes
from sb3_hrlmg.diagnose.common import (
    add_env_arguments,
    add_episode_arguments,
    add_json_argument,
    add_model_arguments,
    check_model_env,
    load_hierarchy,
    make_env,
    write_json,
)


class FallRecorder(gym.Wrapper):
    """Remembers whether the robot fell over (``info["fell_over"]``) at any step of the episode."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.fell = False
        self.fell_at: int | None = None
        self._steps = 0

    def reset(self, **kwargs: Any) -> Any:
        self.fell, self.fell_at, self._steps = False, None, 0
        return super().reset(**kwargs)

    def step(self, action: Any) -> Any:
        result = super().step(action)
        self._steps += 1
        if bool(result[4].get("fell_over", False)) and not self.fell:
            self.fell, self.fell_at = True, self._steps
        return result


def chain_report(
    model: Any, env_id: str, n_goals: int, episodes: int, seed: int, env_kwargs: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Play ``episodes`` deterministic episodes and split their success along the goal chain.

    :param env_kwargs: further keyword arguments of the environment (the maze's ``m`` and ``layout``).
    """
    env = FallRecorder(gym.make(env_id, n_goals=n_goals, **(env_kwargs or {})))
    falls: list[bool] = []
    fall_goals: list[int] = []  # goals already reached when the fall happened
    records = []
    for episode in range(episodes):
        record = run_episodes(model, env, n_episodes=1, seed=seed + episode)[0]
        records.append(record)
        falls.append(env.fell)
        if env.fell:
            fall_goals.append(sum(1 for _, step in record.reach_order if step < (env.fell_at or 0)))
    reached = np.array([record.goals_reached for record in records])
    links: list[dict[str, Any]] = []
    for k in range(1, n_goals + 1):
        before = int(np.sum(reached >= k - 1))
        after = int(np.sum(reached >= k))
        steps, distances = [], []
        for record in records:
            if record.goals_reached < k:
                continue
            start_step = 0 if k == 1 else record.reach_order[k - 2][1]
            goal_index, end_step = record.reach_order[k - 1]
            steps.append(end_step - start_step)
            distances.append(float(np.linalg.norm(record.goals[goal_index][:2] - record.path[start_step])))
        links.append(
            {
                "goal": k,
                "episodes_at_start": before,
                "reached": after,
                "p_given_previous": after / before if before else float("nan"),
                "steps_mean": float(np.mean(steps)) if steps else float("nan"),
                "distance_mean": float(np.mean(distances)) if distances else float("nan"),
            }
        )
    failed = reached < n_goals
    fell = np.array(falls)
    arena = getattr(env.unwrapped, "arena", None)
    rooms = rooms_report(records, falls, arena) if hasattr(arena, "room_of") else None
    goal_spec = env.unwrapped.goal_spec  # type: ignore[attr-defined]
    subgoals = subgoal_report(records, falls, goal_spec.subgoal_test) if goal_spec.subgoal_dim == 2 else None
    return {
        "env": env_id,
        "n_goals": n_goals,
        "episodes": episodes,
        "success_rate": float(np.mean(~failed)),
        "goals_reached": float(np.mean(reached)),
        "fell_over_rate": float(np.mean(fell)),
        "failed_fallen": int(np.sum(failed & fell)),
        "failed_standing": int(np.sum(failed & ~fell)),
        # a deadlock (the same subgoal proposed again and again from the same state) barely moves
        "failed_standing_last_steps": LAST_STEPS,
        "failed_standing_spread_mean": _mean_or_nan(
            [last_steps_spread(r) for r, down in zip(records, fell, strict=True) if not down and not r.success]
        ),
        "falls_by_goals_reached_before": {str(k): fall_goals.count(k) for k in range(n_goals)},
        "links": links,
        **({"rooms": rooms} if rooms is not None else {}),
        **({"bottom_subgoals": subgoals} if subgoals is not None else {}),
    }


def subgoal_report(records: list[Any], falls: list[bool], subgoal_test: Any) -> dict[str, Any]:
    """The bottom level's subgoals in the successful and in the timed-out episodes: how many were
    proposed (changes of the bottom level's goal, ``EpisodeRecord.subgoals``), the share the bottom
    level reached before the next proposal, and how many distinct ones the last :data:`LAST_STEPS`
    steps of a timed-out episode had (few: the upper level cycles among them).

    Only for 2-D subgoals, which the episode's (x, y) path can be tested against (the maze's cells).
    """
    groups: dict[str, dict[str, list[float]]] = {
        name: {"proposed": [], "reached": [], "distinct_last": [], "cycling": [], "period": []}
        for name in ("success", "timed_out")
    }
    for record, fell in zip(records, falls, strict=True):
        if fell:
            continue
        bottom = [(int(step), np.asarray(goal, float)) for step, level, goal in record.subgoals if level == 0]
        reached = 0
        for index, (step, goal) in enumerate(bottom):
            end = bottom[index + 1][0] if index + 1 < len(bottom) else record.length
            window = np.asarray(record.path)[step + 1 : end + 1, :2]
            reached += bool(window.size and np.any(subgoal_test(window, goal[None, :])))
        late = {tuple(np.round(goal, 6)) for step, goal in bottom if step >= record.length - LAST_STEPS}
        group = groups["success" if record.success else "timed_out"]
        if not record.success:
            period = subgoal_cycle_period([goal for _, goal in bottom])
            group["cycling"].append(float(period is not None))
            if period is not None:
                group["period"].append(float(period))
        group["proposed"].append(len(bottom))
        group["reached"].append(reached / len(bottom) if bottom else float("nan"))
        group["distinct_last"].append(len(late))
    return {
        name: {
            "episodes": len(values["proposed"]),
            "proposed_mean": _mean_or_nan(values["proposed"]),
            "reached_share_mean": float(np.nanmean(values["reached"])) if values["reached"] else float("nan"),
            "distinct_in_last_steps_mean": _mean_or_nan(values["distinct_last"]),
            # timed-out episodes only: the share whose last subgoals repeat with a short period
            "cycling_share": _mean_or_nan(values["cycling"]),
            "cycle_period_mean": _mean_or_nan(values["period"]),
        }
        for name, values in groups.items()
    }


#: :func:`subgoal_cycle_period` looks for periods up to this, repeated :data:`CYCLE_REPEATS` times
MAX_CYCLE_PERIOD, CYCLE_REPEATS = 8, 3


def subgoal_cycle_period(subgoals: list[np.ndarray]) -> int | None:
    """The shortest period ``p <= MAX_CYCLE_PERIOD`` with which the last ``CYCLE_REPEATS * p`` subgoals
    repeat (each equal to the one ``p`` before it), or ``None``: a deterministic hierarchy in such a cycle
    proposes the same few subgoals until the step limit."""
    for period in range(1, MAX_CYCLE_PERIOD + 1):
        span = CYCLE_REPEATS * period
        if len(subgoals) < span + period:
            break
        tail = subgoals[-(span + period) :]
        if all(np.allclose(tail[i], tail[i + period]) for i in range(span)):
            return period
    return None


#: the steps at the end of a timed-out episode over which :func:`last_steps_spread` measures its movement
LAST_STEPS = 100


def last_steps_spread(record: Any) -> float:
    """The farthest (x, y) distance from the episode's final position over its last :data:`LAST_STEPS` steps."""
    path = np.asarray(record.path)[-LAST_STEPS:, :2]
    return float(np.max(np.linalg.norm(path - path[-1], axis=1)))


def _mean_or_nan(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def option_segments(record: Any) -> list[tuple[int, int, int, bool]]:
    """The options of one episode as ``(goal index, first step, last step, reached)``: from each change
    of the hierarchy's chosen goal (``record.chosen_goals``) to the next change or the episode's end."""
    reached_at = dict(record.reach_order)
    segments = []
    for number, (start_step, goal_index) in enumerate(record.chosen_goals):
        end_step = record.chosen_goals[number + 1][0] if number + 1 < len(record.chosen_goals) else record.length
        reached = goal_index in reached_at and start_step < reached_at[goal_index] <= end_step
        segments.append((goal_index, start_step, end_step, reached))
    return segments


def blocked_by_wall(arena: Any, start_xy: np.ndarray, end_xy: np.ndarray, spacing: float = 0.1) -> bool:
    """Whether the straight segment from ``start_xy`` to ``end_xy`` passes through a wall (sampled every
    ``spacing`` metres; the walls are 0.5 m thick or more)."""
    points = max(2, int(np.ceil(np.linalg.norm(end_xy - start_xy) / spacing)) + 1)
    return any(arena.in_wall(xy) for xy in np.linspace(start_xy, end_xy, points))


def subgoal_walls(record: Any, arena: Any, start_step: int, end_step: int) -> tuple[int, int, int]:
    """The bottom level's subgoals (proposed by the level above it) in force during steps
    ``start_step..end_step``: ``(count, inside a wall, behind a wall)``, where "behind" means that the
    straight line from the position the subgoal was proposed at to the subgoal crosses a wall."""
    count = inside = behind = 0
    for step, level, subgoal in record.subgoals:
        if level != 0 or not start_step <= step < end_step:
            continue
        target = np.asarray(subgoal, dtype=float)[:2]
        count += 1
        if arena.in_wall(target):
            inside += 1
        elif blocked_by_wall(arena, np.asarray(record.path[step], dtype=float), target):
            behind += 1
    return count, inside, behind


def rooms_report(records: list[Any], falls: list[bool], arena: Any) -> dict[str, Any]:
    """Options by the doorways between their start room and their goal's room, and where the episodes
    that ended standing were at the step limit (see the module's docstring)."""
    by_doorways: dict[int, list[tuple[bool, int]]] = {0: [], 1: [], 2: []}
    # the bottom level's subgoals (count, inside a wall, behind a wall) in options reached / not reached
    subgoals = {"reached": np.zeros(3, dtype=int), "not_reached": np.zeros(3, dtype=int)}
    timeouts: list[dict[str, Any]] = []
    doorways = np.asarray(arena.doorways, dtype=float)  # (4, 2)
    for record, fell in zip(records, falls, strict=True):
        segments = option_segments(record)
        crossed = 0
        for goal_index, start_step, end_step, reached in segments:
            start_room = int(arena.room_of(record.path[start_step]))
            goal_room = int(arena.room_of(record.goals[goal_index][:2]))
            crossed = arena.doorways_between(start_room, goal_room)
            by_doorways[crossed].append((reached, end_step - start_step))
            subgoals["reached" if reached else "not_reached"] += subgoal_walls(record, arena, start_step, end_step)
        if record.success or fell or not segments:
            continue
        final_xy = record.path[-1]
        goal_xy = record.goals[segments[-1][0]][:2]
        timeouts.append(
            {
                "doorways_from_option_start": crossed,  # the last option's
                "in_goal_room": bool(arena.room_of(final_xy) == arena.room_of(goal_xy)),
                "distance_to_goal": float(np.linalg.norm(final_xy - goal_xy)),
                "distance_to_doorway": float(np.min(np.linalg.norm(doorways - final_xy, axis=1))),
            }
        )
    options = {
        str(crossed): {
            "options": len(outcomes),
            "reached": int(sum(reached for reached, _ in outcomes)),
            "reached_rate": float(np.mean([reached for reached, _ in outcomes])) if outcomes else float("nan"),
            "steps_mean_reached": float(np.mean([steps for reached, steps in outcomes if reached]))
            if any(reached for reached, _ in outcomes)
            else float("nan"),
        }
        for crossed, outcomes in by_doorways.items()
    }
    return {
        "options_by_doorways": options,
        "subgoals": {
            outcome: {
                "subgoals": int(counts[0]),
                "inside_wall_rate": float(counts[1] / counts[0]) if counts[0] else float("nan"),
                "behind_wall_rate": float(counts[2] / counts[0]) if counts[0] else float("nan"),
            }
            for outcome, counts in subgoals.items()
        },
        "timeouts": len(timeouts),
        "timeouts_in_goal_room": int(sum(entry["in_goal_room"] for entry in timeouts)),
        "timeouts_by_doorways": {
            str(k): int(sum(entry["doorways_from_option_start"] == k for entry in timeouts)) for k in range(3)
        },
        "timeout_distance_to_goal_mean": float(np.mean([e["distance_to_goal"] for e in timeouts]))
        if timeouts
        else float("nan"),
        "timeout_distance_to_doorway_mean": float(np.mean([e["distance_to_doorway"] for e in timeouts]))
        if timeouts
        else float("nan"),
        "timeout_episodes": timeouts,
    }


def format_report(report: dict[str, Any]) -> str:
    lines = [
        f"{report['env']}, {report['n_goals']} goals, {report['episodes']} deterministic episodes: "
        f"success {report['success_rate']:.2f}, goals reached {report['goals_reached']:.2f}, "
        f"fell over in {report['fell_over_rate']:.2f}",
        f"failed episodes: {report['failed_fallen']} fallen, {report['failed_standing']} standing at the step limit; "
        f"falls after 0, 1, ... goals: {report['falls_by_goals_reached_before']}",
        f"  those standing moved at most {report['failed_standing_spread_mean']:.2f} (mean, (x, y) distance from the "
        f"final position) in their last {report['failed_standing_last_steps']} steps",
    ]
    for name, group in report.get("bottom_subgoals", {}).items():
        lines.append(
            f"  bottom subgoals, {name} ({group['episodes']} episodes): {group['proposed_mean']:.1f} proposed, "
            f"{group['reached_share_mean']:.2f} of them reached, {group['distinct_in_last_steps_mean']:.1f} distinct "
            f"in the last {report['failed_standing_last_steps']} steps"
            + (
                f"; {group['cycling_share']:.2f} end in a cycle (period {group['cycle_period_mean']:.1f} on average)"
                if name == "timed_out" and group["episodes"]
                else ""
            )
        )
    for link in report["links"]:
        lines.append(
            f"  goal {link['goal']}: reached in {link['reached']} of {link['episodes_at_start']} "
            f"(p = {link['p_given_previous']:.2f}), {link['steps_mean']:.0f} steps on average "
            f"for an (x, y) distance of {link['distance_mean']:.1f}"
        )
    rooms = report.get("rooms")
    if rooms is not None:
        for crossed, entry in rooms["options_by_doorways"].items():
            lines.append(
                f"  options crossing {crossed} doorway(s): {entry['options']}, reached {entry['reached']} "
                f"({entry['reached_rate']:.2f}), {entry['steps_mean_reached']:.0f} steps on average when reached"
            )
        for outcome, entry in rooms["subgoals"].items():
            lines.append(
                f"  subgoals in options {outcome.replace('_', ' ')}: {entry['subgoals']}, inside a wall "
                f"{entry['inside_wall_rate']:.2f}, behind a wall (the straight line crosses one) "
                f"{entry['behind_wall_rate']:.2f}"
            )
        lines.append(
            f"  standing at the step limit: {rooms['timeouts']} episodes, {rooms['timeouts_in_goal_room']} of them in "
            f"their last goal's room; by the doorways their last option had to cross: {rooms['timeouts_by_doorways']}; "
            f"{rooms['timeout_distance_to_goal_mean']:.1f} from that goal and "
            f"{rooms['timeout_distance_to_doorway_mean']:.1f} from the nearest doorway on average"
        )
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser)
    add_env_arguments(parser)
    add_episode_arguments(parser, episodes=100)
    add_json_argument(parser, "write the report here as JSON")


def run(args: argparse.Namespace) -> None:
    env = make_env(args.env, args.env_kwargs, n_goals=args.n_goals)
    model = load_hierarchy(args.model, args.algo, **args.load_kwargs)
    check_model_env(model, env, args.env)
    env.close()
    report = chain_report(model, args.env, args.n_goals, args.episodes, args.seed, args.env_kwargs)
    report["model"] = args.model
    report["env_kwargs"] = args.env_kwargs
    report["load_kwargs"] = args.load_kwargs
    # the report is written before it is printed: a closed stdout (``| head``) must not lose it
    if args.json:
        write_json(args.json, report)
    print(format_report(report), flush=True)
