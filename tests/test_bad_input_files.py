"""A file that is not a whole model of the class loading it gets an error that names the file and what
is wrong with it, before SB3 builds anything.

The inputs are kept here so that they can be run again (see tests/test_bad_input.py).
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import pytest
from stable_baselines3 import PPO

from sb3_hrlmg import HAC, HRLMG, QLearning
from sb3_hrlmg.baselines.her import make_ddpg_her

POINT_MODEL = Path(__file__).resolve().parents[1] / "models" / "hrlmg_point2.zip"


def _rewritten(target: Path, drop: str | None = None, replace: dict[str, bytes] | None = None) -> Path:
    """The published point model's zip written to ``target`` without the entry ``drop`` and with ``replace``'s."""
    with zipfile.ZipFile(POINT_MODEL) as source, zipfile.ZipFile(target, "w") as copy:
        for name in source.namelist():
            if name != drop:
                copy.writestr(name, (replace or {}).get(name, source.read(name)))
    return target


def _cut(fraction: float) -> Callable[[Path], Path]:
    def write(target: Path) -> Path:
        data = POINT_MODEL.read_bytes()
        target.write_bytes(data[: int(len(data) * fraction)])
        return target

    return write


BROKEN_FILES: list[tuple[str, Callable[[Path], Path], str]] = [
    # a cut at most points leaves a zip that SB3 does not open; at some, the last of its torch entries
    # (themselves zips) is found instead, and SB3 said "No data found"
    *[(f"cut at {f:.0%}", _cut(f), "it is truncated: it begins as a zip") for f in (0.05, 0.5, 0.75, 0.999)],
    ("empty", lambda target: (target.write_bytes(b""), target)[1], "the file is empty"),
    ("text", lambda target: (target.write_text("no model here"), target)[1], "it is not a zip file"),
    ("no data", lambda target: _rewritten(target, drop="data"), "it is a zip but not a saved model: it has no 'data'"),
    ("no policy.pth", lambda target: _rewritten(target, drop="policy.pth"), "it has no entry 'policy.pth'"),
    (
        "corrupt data",
        lambda target: _rewritten(target, replace={"data": b'{"policy_class": '}),
        "its 'data' entry .* is corrupt, not the JSON SB3 writes",
    ),
    (
        "data not an object",
        lambda target: _rewritten(target, replace={"data": b"[1, 2]"}),
        "its 'data' entry holds a JSON list",
    ),
]


@pytest.mark.parametrize("algorithm", [HRLMG, HAC, QLearning])
@pytest.mark.parametrize("make, match", [c[1:] for c in BROKEN_FILES], ids=[c[0] for c in BROKEN_FILES])
def test_load_of_a_broken_zip_names_the_file_and_what_is_wrong(
    tmp_path: Path, algorithm: type, make: Callable[[Path], Path], match: str
) -> None:
    path = make(tmp_path / "model.zip")
    with pytest.raises(ValueError, match=rf"{path} cannot be loaded as a model: {match}"):
        algorithm.load(path)
    with pytest.raises(ValueError, match=match):
        algorithm.load(io.BytesIO(path.read_bytes()))  # a stream, likewise


@pytest.fixture(scope="module")
def sb3_zips(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A stock DDPG saved by the DDPG+HER baseline, and a PPO: zips of SB3's layout, not the package's."""
    folder = tmp_path_factory.mktemp("sb3")
    make_ddpg_her(gym.make("PointMultiGoal-v0"), buffer_size=1_000, net_arch=(8,)).save(folder / "ddpg")
    PPO("MlpPolicy", "CartPole-v1", n_steps=64, policy_kwargs=dict(net_arch=[8])).save(folder / "ppo")
    return {"DDPG": folder / "ddpg.zip", "PPO": folder / "ppo.zip"}


@pytest.mark.parametrize("saved", ["DDPG", "PPO"])
@pytest.mark.parametrize("algorithm", [HRLMG, HAC, QLearning])
def test_loading_a_stock_sb3_model_says_which_it_is_and_how_to_load_it(
    sb3_zips: dict[str, Path], algorithm: type, saved: str
) -> None:
    path = sb3_zips[saved]
    message = rf"holds an SB3 {saved} model, not a {algorithm.__name__} one: load it with stable_baselines3.{saved}"
    with pytest.raises(ValueError, match=message):
        algorithm.load(path)


@pytest.mark.parametrize("saved", ["DDPG", "PPO"])
def test_actuator_from_refuses_a_stock_sb3_model(sb3_zips: dict[str, Path], saved: str) -> None:
    with pytest.raises(ValueError, match=rf"holds an SB3 {saved} model, not a HRLMG one: actuator_from"):
        HRLMG(gym.make("PointMultiGoal-v0"), buffer_size=1_000, actuator_from=sb3_zips[saved])
