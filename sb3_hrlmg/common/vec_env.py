"""One vectorised environment step for every training loop of the package, with SB3's auto-reset.

:func:`step_env` is what ``DummyVecEnv.step_wait`` does for one environment (the terminal
observation and ``TimeLimit.truncated`` in ``info``, then a reset), without its per-step deep copy
of the infos, which costs more than the point mass's physics. :func:`step_vec_env` steps a whole
VecEnv: a ``DummyVecEnv``'s environments through :func:`step_env`, any other VecEnv
(``SubprocVecEnv``) through its own ``step``.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

#: one environment's step: ``(obs, reward, done, info)``, as a VecEnv returns them per row
EnvStep = tuple[dict[str, np.ndarray], float, bool, dict[str, Any]]
#: a VecEnv's step: ``(obs, rewards, dones, infos)``, observations batched per key ``(n_envs, ...)``
VecStepReturn = tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, list[dict[str, Any]]]


def step_env(env: gym.Env, action: Any) -> EnvStep:
    """One step of ``env`` with a VecEnv's auto-reset.

    At an episode end ``info`` gets ``terminal_observation`` (the observation the step reached) and
    ``TimeLimit.truncated`` (truncated and not terminated), and the returned observation is the
    next episode's first.
    """
    obs, reward, terminated, truncated, info = env.step(action)
    done = bool(terminated or truncated)
    if done:
        info["terminal_observation"] = obs
        info["TimeLimit.truncated"] = bool(truncated and not terminated)
        obs, _ = env.reset()
    return obs, float(reward), done, info


def truncate_episode(env: gym.Env, info: dict[str, Any], obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """End ``env``'s episode now, as a truncation after the step that gave ``obs`` and ``info``; return the
    next episode's first observation.

    What :func:`step_env` does at a time limit, for an episode the training loop ends itself (HAC's
    top level out of attempts): ``info`` gets ``terminal_observation`` and ``TimeLimit.truncated``, and
    the episode's ``Monitor`` (if ``env`` has one) records it as its own episode end does, so that
    SB3's episode statistics count it (an early reset alone would drop it).
    """
    info["terminal_observation"] = obs
    info["TimeLimit.truncated"] = True
    monitor = env
    while not isinstance(monitor, Monitor) and isinstance(monitor, gym.Wrapper):
        monitor = monitor.env
    if isinstance(monitor, Monitor):
        # Monitor.step's bookkeeping at an episode end
        episode_return, episode_length = sum(monitor.rewards), len(monitor.rewards)
        elapsed = time.time() - monitor.t_start
        episode: dict[str, Any] = {"r": round(episode_return, 6), "l": episode_length, "t": round(elapsed, 6)}
        for key in monitor.info_keywords:  # e.g. the zoo's is_success: the step's info has it
            episode[key] = info.get(key)
        episode.update(monitor.current_reset_info)
        monitor.episode_returns.append(episode_return)
        monitor.episode_lengths.append(episode_length)
        monitor.episode_times.append(elapsed)
        if monitor.results_writer is not None:
            monitor.results_writer.write_row(episode)
        monitor.needs_reset = True
        info["episode"] = episode
    next_obs, _ = env.reset()
    return next_obs


def _stack(arrays: list[np.ndarray]) -> np.ndarray:
    """``np.stack`` of one array per environment; a view with a batch axis for one environment."""
    return np.asarray(arrays[0])[None] if len(arrays) == 1 else np.stack(arrays)


def step_vec_env(venv: VecEnv, actions: np.ndarray) -> VecStepReturn:
    """Step every environment of ``venv`` with ``actions`` ``(n_envs, ...)``; SB3's ``(obs, rewards, dones, infos)``.

    A ``DummyVecEnv``'s environments are stepped directly (:func:`step_env`, their ``Monitor``
    recording episodes as usual); other VecEnvs through ``venv.step``. Observations are dicts of
    ``(n_envs, ...)`` arrays, ``rewards`` float32 and ``dones`` bool ``(n_envs,)``.
    """
    if isinstance(venv, DummyVecEnv):
        results = [step_env(env, action) for env, action in zip(venv.envs, actions, strict=True)]
        obs = {key: _stack([result[0][key] for result in results]) for key in results[0][0]}
        rewards = np.array([result[1] for result in results], dtype=np.float32)
        dones = np.array([result[2] for result in results], dtype=bool)
        return obs, rewards, dones, [result[3] for result in results]
    vec_obs, rewards, dones, infos = venv.step(actions)
    assert isinstance(vec_obs, dict), "the package's environments observe dicts"
    return vec_obs, np.asarray(rewards, dtype=np.float32), np.asarray(dones, dtype=bool), list(infos)
