"""Every zoo config entry builds its model and trains a few steps, so configs never drift."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest
import yaml
from stable_baselines3.common.env_util import make_vec_env

import sb3_hrlmg
from sb3_hrlmg import HAC, HRLMG

CONFIGS = Path(__file__).resolve().parents[1] / "zoo_configs"
ALGORITHMS = {"hrlmg": HRLMG, "hac": HAC}
ENTRIES = [
    (algo, env_id, entry)
    for algo in ALGORITHMS
    for env_id, entry in yaml.safe_load((CONFIGS / f"{algo}.yml").read_text()).items()
]


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_every_environment_has_an_entry(algo: str) -> None:
    entries = yaml.safe_load((CONFIGS / f"{algo}.yml").read_text())
    assert set(sb3_hrlmg.ENV_ENTRY_POINTS) <= set(entries)


#: every algorithm with a zoo config; their entries are read by the zoo (not only by the constructors above)
CONFIG_FILES = sorted(CONFIGS.glob("*.yml"))


@pytest.mark.parametrize("config", CONFIG_FILES, ids=[path.stem for path in CONFIG_FILES])
def test_every_entry_logs_success_in_the_monitor(config: Path) -> None:
    # the zoo's ExperimentManager takes monitor_kwargs out of the hyperparameters for its Monitor;
    # without is_success there, `rl_zoo3.plots.plot_train -y success` has nothing to draw
    for env_id, entry in yaml.safe_load(config.read_text()).items():
        kwargs = entry.get("monitor_kwargs")
        assert isinstance(kwargs, str), f"{config.name}: {env_id} has no monitor_kwargs"
        assert "is_success" in eval(kwargs)["info_keywords"], f"{config.name}: {env_id}"


@pytest.mark.parametrize("algo, env_id, entry", ENTRIES, ids=[f"{algo}-{env_id}" for algo, env_id, _ in ENTRIES])
def test_entry_instantiates_and_runs(algo: str, env_id: str, entry: dict) -> None:
    hyperparams = dict(entry)
    assert hyperparams.pop("n_timesteps") > 0
    env_kwargs = hyperparams.pop("env_kwargs", {})
    hyperparams.pop("monitor_kwargs")  # the zoo's, for its Monitor wrapper
    n_envs = hyperparams.pop("n_envs", 1)  # the zoo's too: environments of its VecEnv
    # a tiny run: keep the entry's arguments, shrink only what makes it slow
    hyperparams.update(learning_starts=20, batch_size=16, gradient_steps=1, buffer_size=2_000)
    env = make_vec_env(env_id, n_envs=n_envs, env_kwargs={"max_episode_steps": 60, **env_kwargs})
    model = ALGORITHMS[algo](env=env, seed=0, **hyperparams)
    model.learn(60)
    assert model.num_timesteps >= 60 and model.env.num_envs == n_envs
