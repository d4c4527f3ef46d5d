"""Checkpoints of a training run and where ``--resume`` continues from.

A run's folder ``DIR`` holds, besides the final ``model.zip`` and
``vecnormalize.pkl``:

- ``DIR/checkpoints/model_<N>_steps.zip`` and
  ``model_vecnormalize_<N>_steps.pkl``, every ``--checkpoint-freq`` steps
  (stable-baselines3's ``CheckpointCallback`` names). Each file is written to a
  temporary name and renamed, the normalization before the model, so a
  checkpoint whose ``.zip`` exists is whole even if the process was killed.
- ``DIR/best/best_model.zip`` (``EvalCallback``'s best model by mean
  evaluation return) with its ``vecnormalize.pkl`` and ``config.json``, so
  ``yarn-env evaluate --agent DIR/best`` evaluates it.

:func:`resume_point` picks the newest whole state of the run the folder's
``config.json`` describes: ``model.zip`` (saved at the end or on Ctrl-C; its step
count in ``config.json``) or the run's last checkpoint (after a kill); a checkpoint
left by another run is never picked.
"""
from __future__ import annotations

import csv
import io
import os
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CHECKPOINT_DIR = "checkpoints"
BEST_DIR = "best"
PREFIX = "model"
_NAME = re.compile(rf"^{PREFIX}_(\d+)_steps\.zip$")


@dataclass(frozen=True)
class ResumePoint:
    """A saved state to continue from: ``steps`` timesteps, ``model`` (.zip)
    and ``vecnormalize`` (.pkl, or None for a run without normalization)."""

    steps: int
    model: Path
    vecnormalize: Path | None


def save_model(model, path) -> Path:
    """``model.save`` to a temporary name, then rename to ``path`` (.zip)."""
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.zip")
    model.save(tmp)
    os.replace(tmp, path)
    return path


def save_vecnormalize(venv, path) -> Path | None:
    """``VecNormalize.save`` to a temporary name, then rename; None (nothing
    written) when ``venv`` is None."""
    if venv is None:
        return None
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    venv.save(str(tmp))
    os.replace(tmp, path)
    return path


def remove_partial(out: Path) -> None:
    """Delete the temporary files a save cut short left in ``out`` and its
    checkpoints (``*.tmp.zip``, ``*.pkl.tmp``)."""
    for folder in (Path(out), Path(out) / CHECKPOINT_DIR, Path(out) / BEST_DIR):
        for pattern in ("*.tmp.zip", "*.pkl.tmp"):
            for path in folder.glob(pattern):
                path.unlink(missing_ok=True)


def checkpoint_callback(out: Path, save_freq: int, on_saved=None):
    """A ``CheckpointCallback`` into ``out/checkpoints`` every ``save_freq``
    calls (one call = ``n_envs`` steps) with atomic files;
    ``on_saved(steps, model_path)`` after each."""
    from stable_baselines3.common.callbacks import CheckpointCallback

    class AtomicCheckpoint(CheckpointCallback):
        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                vn = self.model.get_vec_normalize_env()
                save_vecnormalize(vn, self._checkpoint_path("vecnormalize_", extension="pkl"))
                path = save_model(self.model, self._checkpoint_path(extension="zip"))
                if on_saved is not None:
                    on_saved(int(self.num_timesteps), path)
            return True

    return AtomicCheckpoint(save_freq, str(Path(out) / CHECKPOINT_DIR), name_prefix=PREFIX,
                            save_vecnormalize=True)


def best_saver(out: Path, config: dict):
    """``EvalCallback``'s ``callback_on_new_best``: writes the training
    normalization and a ``config.json`` (``"best"``: timesteps and mean
    return) next to ``best_model.zip`` in ``out/best``."""
    from stable_baselines3.common.callbacks import BaseCallback

    from .runs import write_config

    class SaveBest(BaseCallback):
        def _on_step(self) -> bool:
            folder = Path(out) / BEST_DIR
            folder.mkdir(parents=True, exist_ok=True)
            save_vecnormalize(self.model.get_vec_normalize_env(), folder / "vecnormalize.pkl")
            write_config(folder, {**config, "complete": True, "total_timesteps": int(self.num_timesteps),
                                  "best": {"timesteps": int(self.num_timesteps),
                                           "mean_return": float(self.parent.best_mean_reward)}})
            return True

    return SaveBest()


def checkpoints(folder) -> list[ResumePoint]:
    """The whole checkpoints of ``folder`` (oldest first)."""
    found = []
    ck = Path(folder) / CHECKPOINT_DIR
    if not ck.is_dir():
        return found
    for path in ck.iterdir():
        m = _NAME.match(path.name)
        if m is None or not zipfile.is_zipfile(path):
            continue
        steps = int(m.group(1))
        vn = ck / f"{PREFIX}_vecnormalize_{steps}_steps.pkl"
        found.append(ResumePoint(steps, path, vn if vn.is_file() else None))
    return sorted(found, key=lambda p: p.steps)


def run_started(config: dict | None) -> float | None:
    """When the run of ``config`` started [s since the epoch]: its ``started_unix``, else
    its ``started`` text (to the second); None when it says neither."""
    if not config:
        return None
    if isinstance(config.get("started_unix"), (int, float)):
        return float(config["started_unix"])
    text = config.get("started")
    if not isinstance(text, str):
        return None
    from datetime import datetime
    try:
        return datetime.strptime(text, "%Y-%m-%dT%H:%M:%S%z").timestamp()
    except ValueError:
        return None


def of_run(path: Path, folder: Path, config: dict | None) -> bool:
    """Whether the saved model ``path`` in ``folder`` belongs to the run ``config``
    describes: the checkpoint its ``last_checkpoint`` names, the state it was resumed
    from, or a file written after the run started (:func:`run_started`). A config that
    does not say when its run started (an older run): every file."""
    started = run_started(config)
    if started is None:
        return True
    path = Path(path)
    last = (config.get("last_checkpoint") or {}).get("model")
    resumed = config.get("resumed_from")
    if last and (Path(folder) / last).resolve() == path.resolve():
        return True
    if resumed and Path(resumed).resolve() == path.resolve():
        return True
    try:
        return path.stat().st_mtime >= started
    except OSError:
        return False


def resume_point(folder, config: dict | None) -> ResumePoint | None:
    """The newest saved state of the run ``config`` (the folder's ``config.json``)
    describes, or None.

    Only that run's files count (:func:`of_run`): a checkpoint another run left in the
    folder (one killed before this one started there) is never continued from.
    ``model.zip`` counts with the ``total_timesteps`` of ``config`` (a folder without
    config.json: an older run, its model.zip wins); a model.zip of this run whose step
    count was not recorded (``total_timesteps`` null) loses to the run's checkpoints.
    """
    folder = Path(folder)
    points = [p for p in checkpoints(folder) if of_run(p.model, folder, config)]
    main = folder / "model.zip"
    if main.is_file():
        steps = float("inf") if config is None else config.get("total_timesteps")
        if steps is not None or of_run(main, folder, config):
            steps = -1 if steps is None else steps
            vn = folder / "vecnormalize.pkl"
            points.append(ResumePoint(steps, main, vn if vn.is_file() else None))
    if not points:
        return None
    return max(points, key=lambda p: (p.steps, p.model.name == "model.zip"))


def earlier_progress(folder: Path, upto: int):
    """The header and the rows of ``folder/progress.csv`` with
    ``time/total_timesteps <= upto`` (None without one)."""
    path = Path(folder) / "progress.csv"
    if not path.is_file():
        return None
    lines = path.read_text().splitlines(keepends=True)
    if not lines:
        return None
    header = lines[0].rstrip("\n").split(",")
    if "time/total_timesteps" not in header:
        return None
    col = header.index("time/total_timesteps")
    keep = []
    for row in csv.reader(lines[1:]):
        try:
            if float(row[col]) <= upto:
                keep.append(row)
        except (IndexError, ValueError):
            continue
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(keep)
    return header, buf.getvalue()


def earlier_evaluations(folder: Path, upto: int):
    """``folder/evaluations.npz`` up to ``upto`` steps, or None."""
    path = Path(folder) / "evaluations.npz"
    if not path.is_file():
        return None
    with np.load(path) as data:
        keep = data["timesteps"] <= upto
        return {k: data[k][keep] for k in data.files}


def prefill_evaluator(evaluator, evals: dict) -> None:
    """Start ``evaluator`` from a resumed run's evaluations, so its
    ``evaluations.npz`` and best model continue that run's."""
    evaluator.evaluations_timesteps = [int(t) for t in evals["timesteps"]]
    evaluator.evaluations_results = [list(r) for r in evals["results"]]
    evaluator.evaluations_length = [list(r) for r in evals["ep_lengths"]]
    if "successes" in evals and len(evals["successes"]) == len(evals["timesteps"]):
        evaluator.evaluations_successes = [list(s) for s in evals["successes"]]
    if len(evals["results"]):
        evaluator.best_mean_reward = float(np.max(np.mean(evals["results"], axis=1)))
