"""Evaluation episodes with everything needed to report and draw them.

:func:`run_episodes` plays whole episodes with any model that has SB3's ``predict`` (HRL-MG, HAC,
or a stock SB3 model on a flat view of a task) and returns one :class:`EpisodeRecord` per episode:
the outcome, the achieved (x, y) path, the order in which the goals were reached and, for the
package's hierarchies, the subgoals the upper levels proposed, read from the prediction state.
:func:`summarize` and :func:`summarize_over_seeds` turn records into the numbers of a report,
:func:`evaluation_report` builds the JSON report that ``python -m sb3_hrlmg.enjoy --report --json``
and ``examples/evaluate_model.py`` both write. The curve files of training runs are read by
:mod:`sb3_hrlmg.analysis.curves`.

Example::

    import gymnasium as gym
    from sb3_hrlmg import HRLMG
    from sb3_hrlmg.analysis.evaluation import format_summary, run_episodes, summarize

    model = HRLMG.load("hrlmg_point")
    records = run_episodes(model, gym.make("PointMultiGoal-v0"), n_episodes=20, seed=0)
    print(format_summary(summarize(records)))
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

#: the metrics of :func:`summarize`: output key -> EpisodeRecord attribute
METRICS = {"success_rate": "success", "goals_reached": "goals_reached", "ep_len": "length"}


@dataclass
class EpisodeRecord:
    """One evaluation episode.

    Steps are counted in primitive actions: ``path[t]`` is the achieved (x, y) after ``t`` actions
    (``path[0]`` after the reset), a goal reached at step ``t`` was reached by the ``t``-th action
    (0: already at the reset), and a subgoal proposed at step ``t`` was in force for action ``t + 1``,
    taken from ``path[t]``.

    :param success: every goal was reached.
    :param goals_reached: how many goals were reached.
    :param length: primitive actions taken.
    :param path: achieved (x, y) after the reset and after every action, ``(length + 1, 2)``.
    :param reach_order: ``(goal index, step)`` of each goal reached, in the order reached.
    :param goals: the desired goals, ``(n_goals, goal_dim)``.
    :param start: the start (x, y), ``(2,)``.
    :param subgoals: ``(step, level, subgoal)`` whenever the goal of a level below the top changed:
        ``level`` is the level that pursues the subgoal (0: the bottom), proposed by level ``level + 1``.
        Empty for models without a goal hierarchy (stock SB3 models).
    :param chosen_goals: ``(step, goal index)`` whenever the hierarchy's end goal changed (HRL-MG's
        selector, HAC's listed order); empty for models without a goal hierarchy.
    :param reward: the sum of the environment's rewards.
    :param fell_over: whether ``info["fell_over"]`` was true at any step (the Ant); ``None`` where the
        environment does not report it.
    :param frames: the ``rgb_array`` frames (one after the reset and one after every action) when
        rendering, else empty.
    """

    success: bool
    goals_reached: int
    length: int
    path: np.ndarray
    reach_order: list[tuple[int, int]]
    goals: np.ndarray
    start: np.ndarray
    subgoals: list[tuple[int, int, np.ndarray]] = field(default_factory=list)
    chosen_goals: list[tuple[int, int]] = field(default_factory=list)
    reward: float = 0.0
    fell_over: bool | None = None
    frames: list[np.ndarray] = field(default_factory=list, repr=False)

    @property
    def reached(self) -> np.ndarray:
        """Which goals were reached, bool ``(n_goals,)``."""
        mask = np.zeros(len(self.goals), dtype=bool)
        for index, _ in self.reach_order:
            mask[index] = True
        return mask

    @property
    def path_length(self) -> float:
        """The (x, y) distance travelled: the summed lengths of the path's steps."""
        path = np.asarray(self.path, dtype=np.float64)
        return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready copy (without the frames; ``fell_over`` where the environment reports it)."""
        extra = {} if self.fell_over is None else {"fell_over": bool(self.fell_over)}
        return {
            "success": bool(self.success),
            "goals_reached": int(self.goals_reached),
            "length": int(self.length),
            "reward": float(self.reward),
            "start": np.asarray(self.start, dtype=float).tolist(),
            "goals": np.asarray(self.goals, dtype=float).tolist(),
            "reach_order": [[int(i), int(t)] for i, t in self.reach_order],
            "chosen_goals": [[int(t), int(i)] for t, i in self.chosen_goals],
            "subgoals": [
                {"step": int(t), "level": int(level), "subgoal": np.asarray(sg, dtype=float).tolist()}
                for t, level, sg in self.subgoals
            ],
            "path": np.round(np.asarray(self.path, dtype=float), 4).tolist(),
            **extra,
        }


def _achieved_xy(obs: Any, unwrapped: Any) -> np.ndarray:
    """The achieved (x, y), from the observation where it has one, else from the environment."""
    if isinstance(obs, dict) and "achieved_goal" in obs:
        return np.array(obs["achieved_goal"][:2], dtype=np.float64)
    if hasattr(unwrapped, "position"):  # the maze
        return np.array(unwrapped.position[:2], dtype=np.float64)
    state = unwrapped._state()  # the MuJoCo tasks
    return np.array(unwrapped.goal_spec.goal_projection(state)[:2], dtype=np.float64)


def _desired_goals(obs: Any, unwrapped: Any) -> np.ndarray:
    if isinstance(obs, dict) and "desired_goals" in obs:
        return np.array(obs["desired_goals"], dtype=np.float64)
    return np.array(unwrapped.goals, dtype=np.float64)


class EpisodeRecorder:
    """Builds an :class:`EpisodeRecord` step by step, from what ``reset`` and ``step`` return.

    For loops that drive the environment themselves (a random rollout, a custom policy);
    :func:`run_episodes` uses it too.

    :param env: the environment (wrappers allowed); goals and positions missing from the
        observation are read from ``env.unwrapped``.
    """

    def __init__(self, env: gym.Env) -> None:
        self.unwrapped: Any = env.unwrapped
        self._clear()

    def _clear(self) -> None:
        self._path: list[np.ndarray] = []
        self._goals = np.zeros((0, 2))
        self._reach_order: list[tuple[int, int]] = []
        self._subgoals: list[tuple[int, int, np.ndarray]] = []
        self._chosen: list[tuple[int, int]] = []
        self._frames: list[np.ndarray] = []
        self._info: dict[str, Any] = {}
        self._reward = 0.0
        self._fell_over: bool | None = None

    @property
    def steps(self) -> int:
        """Actions recorded so far."""
        return max(len(self._path) - 1, 0)

    def start(self, obs: Any, info: dict[str, Any]) -> None:
        """Start an episode from the output of ``reset``."""
        self._clear()
        self._goals = _desired_goals(obs, self.unwrapped)
        self._path = [_achieved_xy(obs, self.unwrapped)]
        self._note_reached(info, 0)
        self._info = info

    def step(self, obs: Any, reward: float, info: dict[str, Any]) -> None:
        """Record the output of one ``step``."""
        self._path.append(_achieved_xy(obs, self.unwrapped))
        self._reward += float(reward)
        self._note_reached(info, self.steps)
        if "fell_over" in info:
            self._fell_over = bool(self._fell_over) or bool(info["fell_over"])
        self._info = info

    def add_subgoal(self, level: int, subgoal: np.ndarray) -> None:
        """A new subgoal for ``level``, proposed before the next action."""
        self._subgoals.append((self.steps, int(level), np.array(subgoal, dtype=np.float64)))

    def add_chosen_goal(self, goal_index: int) -> None:
        """A new end goal, chosen before the next action."""
        self._chosen.append((self.steps, int(goal_index)))

    def add_frame(self, frame: Any) -> None:
        if frame is not None:
            self._frames.append(np.asarray(frame))

    def _note_reached(self, info: dict[str, Any], step: int) -> None:
        newly = info.get("newly_reached")
        if newly is None:
            return
        known = {index for index, _ in self._reach_order}
        for index in np.flatnonzero(np.asarray(newly)):
            if int(index) not in known:
                self._reach_order.append((int(index), step))

    def finish(self) -> EpisodeRecord:
        """The record of the episode so far."""
        info = self._info
        goals_reached = int(info.get("goals_reached", len(self._reach_order)))
        n_goals = len(self._goals)
        success = bool(info.get("is_success", n_goals > 0 and goals_reached == n_goals))
        path = np.stack(self._path) if self._path else np.zeros((0, 2))
        return EpisodeRecord(
            success=success,
            goals_reached=goals_reached,
            length=self.steps,
            path=path,
            reach_order=list(self._reach_order),
            goals=self._goals,
            start=path[0].copy() if len(path) else np.zeros(2),
            subgoals=list(self._subgoals),
            chosen_goals=list(self._chosen),
            reward=self._reward,
            fell_over=self._fell_over,
            frames=list(self._frames),
        )


def _hierarchy_slices(model: Any) -> list[slice]:
    """The state columns of each level's current subgoal (bottom first); empty without a hierarchy."""
    actuator = getattr(model, "actuator", None)
    if actuator is None or not hasattr(actuator, "subgoal_slice"):
        return []
    return [actuator.subgoal_slice(i) for i in range(actuator.n_levels - 1)]


def _show_subgoals(unwrapped: Any, subgoals: list[np.ndarray]) -> None:
    """Place the environment's subgoal markers (as many as it has), if it has any."""
    setter = getattr(unwrapped, "set_subgoal_markers", None)
    if setter is None:
        return
    if not subgoals:
        setter(None)
        return
    rows = np.stack(subgoals)
    limit = getattr(unwrapped, "_n_subgoal_markers", None)
    if limit is not None:
        # the subgoals of the higher levels are the ones that show the plan: keep those
        rows = rows[len(rows) - int(limit) :] if limit else rows[:0]
    setter(rows if len(rows) else None)


def run_episodes(
    model: Any,
    env: gym.Env,
    n_episodes: int,
    deterministic: bool = True,
    seed: int | None = None,
    render: bool = False,
    show_subgoals: bool = True,
    max_steps: int | None = None,
) -> list[EpisodeRecord]:
    """Play ``n_episodes`` whole episodes with ``model.predict`` and record them.

    The hierarchy's state is carried between ``predict`` calls (``episode_start`` at each reset), so
    HRL-MG and HAC act as in training; any other model with SB3's ``predict`` works too. The subgoals
    are read from the prediction state of models with an ``actuator`` (a goal hierarchy) after every
    ``predict``, and recorded whenever they change.

    :param model: anything with ``predict(obs, state, episode_start, deterministic)``.
    :param env: one (unvectorised) environment, the view the model acts on; a multi-goal task of the
        package, possibly wrapped (e.g. a flat single-goal view: goals and positions then come from
        ``env.unwrapped`` and ``info``).
    :param n_episodes: episodes to play.
    :param deterministic: act deterministically.
    :param seed: seed of the first reset (the later ones continue its random stream), also the seed
        of the action space; ``None``: not seeded.
    :param render: record ``env.render()`` frames (the environment needs ``render_mode="rgb_array"``):
        one after the reset and one after every action, in :attr:`EpisodeRecord.frames`.
    :param show_subgoals: when rendering, show the hierarchy's current subgoals with the
        environment's ``set_subgoal_markers`` before each frame.
    :param max_steps: stop an episode after this many actions (default: when the environment ends it).
    """
    if n_episodes < 0:
        raise ValueError(f"n_episodes must be >= 0, got {n_episodes}")
    slices = _hierarchy_slices(model)
    recorder = EpisodeRecorder(env)
    unwrapped = recorder.unwrapped
    if seed is not None:
        env.action_space.seed(seed)
    records: list[EpisodeRecord] = []
    for episode in range(n_episodes):
        obs, info = env.reset(seed=seed if episode == 0 else None)
        recorder.start(obs, info)
        state: Any = None
        episode_start = np.ones(1, dtype=bool)
        current: list[np.ndarray | None] = [None] * len(slices)
        end_goal: int | None = None
        if render:
            if show_subgoals:
                _show_subgoals(unwrapped, [])
            recorder.add_frame(env.render())
        while max_steps is None or recorder.steps < max_steps:
            action, state = model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
            episode_start = np.zeros(1, dtype=bool)
            if slices and state is not None:
                row = np.asarray(state, dtype=np.float64).reshape(-1)
                if end_goal is None or int(row[0]) != end_goal:
                    end_goal = int(row[0])
                    recorder.add_chosen_goal(end_goal)
                for level, columns in enumerate(slices):
                    subgoal = row[columns]
                    previous = current[level]
                    if previous is None or not np.array_equal(previous, subgoal):
                        current[level] = subgoal.copy()
                        recorder.add_subgoal(level, subgoal)
            obs, reward, terminated, truncated, info = env.step(action)
            recorder.step(obs, float(reward), info)
            if render:
                if show_subgoals:
                    _show_subgoals(unwrapped, [sg for sg in current if sg is not None])
                recorder.add_frame(env.render())
            if terminated or truncated:
                break
        records.append(recorder.finish())
    return records


# ------------------------------------------------------------------- summaries
def _mean_std(values: Sequence[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=np.float64)
    if array.size == 0:
        return {"mean": math.nan, "std": math.nan}
    return {"mean": float(array.mean()), "std": float(array.std())}


def summarize(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Mean and (population) standard deviation over episodes of the success rate, the goals
    reached and the episode length.

    :return: ``{"n_episodes": n, "success_rate": {"mean", "std"}, "goals_reached": {...},
        "ep_len": {...}}``.
    """
    summary: dict[str, Any] = {"n_episodes": len(records)}
    for key, attribute in METRICS.items():
        summary[key] = _mean_std([float(getattr(record, attribute)) for record in records])
    return summary


def nearest_first_order(start: np.ndarray, goals: np.ndarray) -> list[int]:
    """The goals' nearest-first order: from ``start``, the nearest goal, then the nearest of the rest
    from there, and so on (Euclidean in (x, y); ties to the lower index).

    :param start: the start (x, y).
    :param goals: the goals, ``(n_goals, goal_dim)`` (their first two entries are the (x, y)).
    """
    points = np.asarray(goals, dtype=np.float64)[:, :2]
    here = np.asarray(start, dtype=np.float64)[:2]
    left = list(range(len(points)))
    order: list[int] = []
    while left:
        distances = [float(np.linalg.norm(points[index] - here)) for index in left]
        chosen = left.pop(int(np.argmin(distances)))
        order.append(chosen)
        here = points[chosen]
    return order


def follows_nearest_order(record: EpisodeRecord) -> bool:
    """Whether the goals were reached in the nearest-first order from the start
    (:func:`nearest_first_order`; the goals reached, in order, are its first ones)."""
    reached = [index for index, _ in record.reach_order]
    return reached == nearest_first_order(record.start, record.goals)[: len(reached)]


def nearest_choices(record: EpisodeRecord) -> list[bool]:
    """For every end goal the hierarchy chose (:attr:`EpisodeRecord.chosen_goals`): whether it was the
    unreached goal nearest to the position where it was chosen (the ``nearest`` selector's rule, in (x, y))."""
    points = np.asarray(record.goals, dtype=np.float64)[:, :2]
    agreements = []
    for step, index in record.chosen_goals:
        reached = {goal for goal, when in record.reach_order if when <= step}
        unreached = [goal for goal in range(len(points)) if goal not in reached]
        if not unreached:
            continue
        here = np.asarray(record.path[min(step, len(record.path) - 1)], dtype=np.float64)
        nearest = min(unreached, key=lambda goal: float(np.linalg.norm(points[goal] - here)))
        agreements.append(int(index) == nearest)
    return agreements


def episode_metrics(records: Sequence[EpisodeRecord]) -> dict[str, float]:
    """The means over episodes that a curve row and an experiment table report.

    * ``success_rate``, ``goals_reached`` (mean count), ``goals_fraction`` (goals reached / n goals, the
      "progress" of multi-object navigation benchmarks), ``ep_len`` (primitive actions) and
      ``path_length`` (the (x, y) distance travelled, :attr:`EpisodeRecord.path_length`);
    * ``fell_over_rate``: the share of episodes in which ``info["fell_over"]`` was true at some step
      (only where the environment reports it: the Ant);
    * ``nearest_order_rate``: the share of episodes whose goals were reached in the nearest-first order
      (:func:`follows_nearest_order`; only with 2 goals or more);
    * ``nearest_choice_rate``: the share of the hierarchy's end-goal choices that picked the nearest
      unreached goal (:func:`nearest_choices`; only for models that choose goals: HRL-MG, HAC).

    :return: the metrics (empty without records).
    """
    if not records:
        return {}
    metrics = {
        "success_rate": float(np.mean([record.success for record in records])),
        "goals_reached": float(np.mean([record.goals_reached for record in records])),
        "goals_fraction": float(
            np.mean([record.goals_reached / len(record.goals) if len(record.goals) else 0.0 for record in records])
        ),
        "ep_len": float(np.mean([record.length for record in records])),
        "path_length": round(float(np.mean([record.path_length for record in records])), 4),
    }
    fell = [record.fell_over for record in records if record.fell_over is not None]
    if fell:
        metrics["fell_over_rate"] = float(np.mean(fell))
    if any(len(record.goals) > 1 for record in records):
        metrics["nearest_order_rate"] = float(np.mean([follows_nearest_order(record) for record in records]))
    choices = [agreement for record in records for agreement in nearest_choices(record)]
    if choices:
        metrics["nearest_choice_rate"] = float(np.mean(choices))
    return metrics


def summarize_over_seeds(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The spread over seeds of per-seed :func:`summarize` results.

    For every metric: the mean and (population) standard deviation over seeds of the per-seed
    means, their minimum and maximum, and the per-seed means themselves.
    """
    result: dict[str, Any] = {
        "n_seeds": len(summaries),
        "n_episodes": int(sum(int(s.get("n_episodes", 0)) for s in summaries)),
    }
    for key in METRICS:
        means = [float(s[key]["mean"]) for s in summaries]
        spread = _mean_std(means)
        result[key] = {
            **spread,
            "min": float(np.min(means)) if means else math.nan,
            "max": float(np.max(means)) if means else math.nan,
            "per_seed": means,
        }
    return result


def format_summary(summary: dict[str, Any]) -> str:
    """One line: ``success 0.80 +- 0.40 | goals reached ... | length ...`` (from either summary)."""
    names = {"success_rate": "success", "goals_reached": "goals reached", "ep_len": "length"}
    parts = []
    for key, name in names.items():
        value = summary[key]
        digits = 1 if key == "ep_len" else 2
        parts.append(f"{name} {value['mean']:.{digits}f} ± {value['std']:.{digits}f}")
    count = f"{summary['n_seeds']} seeds" if "n_seeds" in summary else f"{summary['n_episodes']} episodes"
    return " | ".join(parts) + f" ({count})"


# ------------------------------------------------------------------- the JSON report
#: the keys of :func:`evaluation_report`, in order: the one layout of the package's evaluation reports
REPORT_KEYS = (
    "algo",
    "env",
    "model_path",
    "env_kwargs",
    "n_goals",
    "deterministic",
    "seed",
    "n_episodes",
    "success_rate",
    "goals_reached_mean",
    "goals_reached_std",
    "episode_length_mean",
    "episode_length_std",
    "episode_return_mean",
    "episode_return_std",
    "elapsed_s",
    "files",
    "episodes",
)
#: the keys every entry of a report's ``episodes`` has (an :class:`EpisodeRecord` adds its path, goals, ...)
EPISODE_KEYS = ("success", "goals_reached", "length", "return")


def _jsonable(value: Any) -> bool:
    try:
        json.dumps(value)
    except (TypeError, ValueError):
        return False
    return True


def _episode_entry(episode: EpisodeRecord | Mapping[str, Any]) -> dict[str, Any]:
    if isinstance(episode, EpisodeRecord):
        entry = episode.to_dict()
        entry["return"] = entry.pop("reward")
    else:
        entry = dict(episode)
    missing = [key for key in EPISODE_KEYS if key not in entry]
    if missing:
        raise ValueError(f"an episode of the report lacks {missing}: give {list(EPISODE_KEYS)} (or an EpisodeRecord)")
    goals = entry["goals_reached"]
    head = {
        "success": bool(entry["success"]),
        "goals_reached": None if goals is None else int(goals),
        "length": int(entry["length"]),
        "return": float(entry["return"]),
    }
    return {**head, **{key: value for key, value in entry.items() if key not in head}}


def evaluation_report(
    episodes: Sequence[EpisodeRecord | Mapping[str, Any]],
    *,
    algo: str,
    env_id: str,
    model_path: str | Path,
    env_kwargs: Mapping[str, Any] | None = None,
    n_goals: int | None = None,
    deterministic: bool = True,
    seed: int | None = None,
    elapsed_s: float | None = None,
    files: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The evaluation report of a model, JSON-ready, with the keys :data:`REPORT_KEYS` in that order.

    :param episodes: the evaluation episodes: :class:`EpisodeRecord` (their path, goals and subgoals
        are kept) or mappings with at least :data:`EPISODE_KEYS` (``goals_reached`` may be ``None``).
    :param algo: the algorithm's name (``hrlmg``, ``hac``, ...).
    :param env_id: the environment id.
    :param model_path: the model file evaluated.
    :param env_kwargs: the environment's keyword arguments (values that are not JSON are left out).
    :param n_goals: goals per episode; ``None``: from the records' goals, if any.
    :param deterministic: whether the actions were deterministic.
    :param seed: the seed of the first reset.
    :param elapsed_s: the evaluation's wall-clock time.
    :param files: what the command wrote besides the report (e.g. ``{"plots": [...], "video": ...}``).
    :raises ValueError: without episodes, or for an episode that lacks a key of :data:`EPISODE_KEYS`.
    """
    if not episodes:
        raise ValueError("an evaluation report needs at least one episode")
    entries = [_episode_entry(episode) for episode in episodes]
    if n_goals is None:
        n_goals = next((len(e.goals) for e in episodes if isinstance(e, EpisodeRecord)), None)
    goals = [float(entry["goals_reached"]) for entry in entries if entry["goals_reached"] is not None]
    goal_stats = _mean_std(goals) if goals else {"mean": None, "std": None}
    lengths = _mean_std([float(entry["length"]) for entry in entries])
    returns = _mean_std([float(entry["return"]) for entry in entries])
    return {
        "algo": algo,
        "env": env_id,
        "model_path": str(model_path),
        "env_kwargs": {key: value for key, value in (env_kwargs or {}).items() if _jsonable(value)},
        "n_goals": None if n_goals is None else int(n_goals),
        "deterministic": bool(deterministic),
        "seed": seed,
        "n_episodes": len(entries),
        "success_rate": float(np.mean([entry["success"] for entry in entries])),
        "goals_reached_mean": goal_stats["mean"],
        "goals_reached_std": goal_stats["std"],
        "episode_length_mean": lengths["mean"],
        "episode_length_std": lengths["std"],
        "episode_return_mean": returns["mean"],
        "episode_return_std": returns["std"],
        "elapsed_s": None if elapsed_s is None else round(float(elapsed_s), 2),
        "files": dict(files or {}),
        "episodes": entries,
    }


def format_report(report: Mapping[str, Any]) -> str:
    """The lines a command prints for an :func:`evaluation_report`."""
    n = report["n_episodes"]
    successes = round(report["success_rate"] * n)
    goals = "n/a" if report["goals_reached_mean"] is None else f"{report['goals_reached_mean']:.2f}"
    of_goals = "" if report["n_goals"] is None else f" of {report['n_goals']}"
    mode = "deterministic" if report["deterministic"] else "stochastic"
    return "\n".join(
        [
            f"{report['algo']} on {report['env']}: {n} {mode} episodes of {report['model_path']}",
            f"success rate: {report['success_rate']:.3f} ({successes}/{n})",
            f"goals reached: {goals}{of_goals} per episode",
            f"episode length: {report['episode_length_mean']:.1f} +/- {report['episode_length_std']:.1f}",
            f"episode return: {report['episode_return_mean']:.2f} +/- {report['episode_return_std']:.2f}",
        ]
    )


__all__ = [
    "EPISODE_KEYS",
    "METRICS",
    "REPORT_KEYS",
    "EpisodeRecord",
    "EpisodeRecorder",
    "episode_metrics",
    "evaluation_report",
    "follows_nearest_order",
    "format_report",
    "format_summary",
    "nearest_choices",
    "nearest_first_order",
    "run_episodes",
    "summarize",
    "summarize_over_seeds",
]
