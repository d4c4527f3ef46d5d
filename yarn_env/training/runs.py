"""A training run's folder: ``config.json`` (written by :mod:`yarn_env.training.train`, read by
:mod:`yarn_env.training.evaluate` to rebuild the same agent and environment) and the trained agent
it holds (model, observation normalization)."""
from __future__ import annotations

import hashlib
import json
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np

CONFIG_NAME = "config.json"
#: the files a training run writes into its folder (``demos.npz`` is not one: an input the
#: run reuses)
RUN_FILES = (CONFIG_NAME, "progress.csv", "model.zip", "vecnormalize.pkl", "evaluations.npz",
             "curve.csv", "curve.png", "gate.npz")
#: the folders a training run writes into its folder
RUN_DIRS = ("checkpoints", "best", "tb")
#: what a save cut short leaves (temporary names, renamed when whole)
PARTIAL_PATTERNS = ("*.tmp.zip", "*.pkl.tmp", "*.json.tmp")


def file_sha256(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for mod in ("yarn_env", "stable_baselines3", "gymnasium", "torch", "numpy"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - informational only
            out[mod] = None
    return out


def run_files(folder) -> list[Path]:
    """The files of a training run in ``folder`` (those of :data:`RUN_FILES` there and
    the folders of :data:`RUN_DIRS` that are not empty); empty when it holds no run."""
    folder = Path(folder)
    found = [folder / name for name in RUN_FILES if (folder / name).exists()]
    for name in RUN_DIRS:
        path = folder / name
        if path.is_dir() and any(path.iterdir()):
            found.append(path)
    return found


def check_run_folder(out, resume=None, force: bool = False) -> None:
    """Refuse ``out`` as a new run's folder when it is not a folder, or when it holds a
    run (:func:`run_files`) that is neither continued in place (``resume`` is ``out``)
    nor to be replaced (``force``): a ``FileExistsError`` naming the folder, the files
    found and the flags that allow it."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out}: is a file; expected a folder for the run")
    if resume is not None and out.resolve() == Path(resume).resolve():
        return
    found = run_files(out)
    if found and not force:
        names = ", ".join(p.name + ("/" if p.is_dir() else "") for p in found)
        raise FileExistsError(f"--out {out}: holds a training run already ({names}); pass --resume "
                              f"{out} to continue it, pass --force to delete its files and start "
                              "afresh, or choose another --out")


def clear_run(folder) -> list[Path]:
    """Delete the run in ``folder`` (:data:`RUN_FILES`, :data:`RUN_DIRS` and the temporary
    files of saves cut short); other files (``demos.npz``, a user's own) stay. Returns
    what was deleted."""
    folder = Path(folder)
    gone = [folder / name for name in RUN_FILES if (folder / name).is_file()]
    gone += [p for pattern in PARTIAL_PATTERNS for p in folder.glob(pattern)]
    for path in gone:
        path.unlink(missing_ok=True)
    for name in RUN_DIRS:
        if (folder / name).is_dir():
            shutil.rmtree(folder / name)
            gone.append(folder / name)
    return gone


def write_config(out: Path, config: dict) -> Path:
    """``out/config.json`` (written to a temporary file first, then renamed)."""
    path = Path(out) / CONFIG_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(config, indent=2) + "\n")
    tmp.replace(path)
    return path


def read_config(folder) -> dict | None:
    """The ``config.json`` of a training folder, or None (not a folder, or an
    older run without one)."""
    try:
        path = Path(folder) / CONFIG_NAME
    except TypeError:
        return None
    if not path.is_file():
        return None
    try:
        cfg = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable training config ({exc})") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: expected a JSON object")
    res = cfg.get("residual")
    if res is not None:
        from .residual import check_residual
        if not isinstance(res, dict) or "schedule" not in res or "scale" not in res:
            raise ValueError(f"{path}: residual = {res!r}: expected "
                             '{"schedule": NAME, "scale": S} or null')
        check_residual(res["schedule"], res["scale"])
    return cfg


def config_scene(cfg: dict) -> str | None:
    """The scene a training config names: the path as given if it exists from
    here, else the absolute path recorded at training time (a warning if the
    file changed since)."""
    given, absolute = cfg.get("scene"), cfg.get("scene_path")
    path = given if given and Path(given).is_file() else (absolute or given)
    digest = cfg.get("scene_sha256")
    if path and digest and Path(path).is_file() and file_sha256(path) != digest:
        warnings.warn(f"scene {path} changed since the agent was trained on it", stacklevel=3)
    return path


class NormalizedPolicy:
    """A stable-baselines3 model with its saved observation normalization.

    ``config`` is the training folder's ``config.json`` (None for older runs).
    """

    def __init__(self, model, vecnormalize=None, config=None):
        self.model = model
        self.vecnormalize = vecnormalize
        self.config = config

    def reset(self):
        pass

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = observation
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(np.asarray(observation, dtype=np.float32))
        return self.model.predict(obs, state=state, episode_start=episode_start,
                                  deterministic=deterministic)


def load_trained(folder: Path):
    """A trained agent with ``predict`` (observation normalization applied;
    ``.config`` the folder's config.json or None). A residual policy's
    actions are corrections: step it in ``yarn_env.training.episodes.make_env(scene,
    agent=folder)``, which adds the schedule."""
    import pickle

    from yarn_env.extras import require
    require("stable_baselines3", "rl", "a trained agent", package="stable-baselines3")
    from stable_baselines3 import PPO, SAC

    folder = Path(folder)
    config = read_config(folder)
    classes = {"ppo": PPO, "sac": SAC}
    algo = (config or {}).get("algo")
    order = [classes[algo]] if algo in classes else [PPO, SAC]
    model = None
    path = folder / "model.zip"
    if not path.is_file() and (folder / "best_model.zip").is_file():
        path = folder / "best_model.zip"  # a run's best/ folder
    for cls in order:
        try:
            model = cls.load(path, device="cpu")
            break
        except Exception:  # noqa: BLE001 - try the other algorithm
            continue
    if model is None:
        names = "a " + algo.upper() if algo in classes else "a PPO or SAC"
        raise SystemExit(f"cannot load {path} as {names} model")
    vn = None
    if (folder / "vecnormalize.pkl").exists():
        with open(folder / "vecnormalize.pkl", "rb") as fh:
            vn = pickle.load(fh)
        vn.training = False
    return NormalizedPolicy(model, vn, config)
