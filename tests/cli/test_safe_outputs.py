"""Nothing lost, nothing overwritten in silence (issue 32, items 1 and 2).

Item 2: every output goes to a temporary file and is moved into place only if the name is
still free (:mod:`yarn_env.safe_write`), so of two runs writing one file one wins and the
other gets one clean line; a folder a run writes to over its course is locked.
Item 1: a training folder that holds a run is refused without ``--resume`` / ``--force``,
``--force`` deletes that run first, and ``--resume`` continues the newest state of the run
the folder's config.json describes (never a checkpoint another run left there) and says
which file.
"""
from __future__ import annotations

import errno
import importlib
import json
import os
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from yarn_env.tools.cli import main
from yarn_env.errors import YarnEnvError
from yarn_env.safe_write import atomic_path, file_id, folder_lock, temp_path

ROOT = Path(__file__).resolve().parents[2]
DROP = str(ROOT / "scenes" / "paper_drop.toml")
PIECING = str(ROOT / "scenes" / "paper_piecing.toml")
#: a run of a few milliseconds: 2 elements, 5 ms
CHEAP = ["--set", "model.elements=2", "--set", "run.t_end=0.005", "--set", "run.report_times=[0.005]"]


def one_error_line(capsys, prefix: str = "yarn-env: error: ") -> str:
    """The single error line on stderr (and nothing else), without its prefix."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix), err
    return lines[0][len(prefix):]


def names(folder: Path) -> list[str]:
    return sorted(p.name for p in Path(folder).iterdir())


# ----------------------------------------------------------------------------
# the helper: an exclusive move into place
# ----------------------------------------------------------------------------

def test_two_writers_racing_for_one_file_give_one_result_and_one_clean_error(tmp_path):
    """Both finish their temporary files before either moves it: one is in place, the
    other's error names the file, and no temporary file is left."""
    dest = tmp_path / "same.npz"
    both_written = threading.Barrier(2)
    outcome = {}

    def writer(k):
        try:
            with atomic_path(dest) as tmp:
                np.savez(tmp, k=np.array(k))
                both_written.wait(timeout=10)
            outcome[k] = "written"
        except YarnEnvError as exc:
            outcome[k] = str(exc)

    threads = [threading.Thread(target=writer, args=(k,)) for k in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=20)
    assert sorted(outcome) == [1, 2]
    winners = [k for k, v in outcome.items() if v == "written"]
    assert len(winners) == 1
    loser = outcome[3 - winners[0]]
    assert loser.startswith(f"--out {dest}: another run wrote this file") and "\n" not in loser
    with np.load(dest) as data:
        assert int(data["k"]) == winners[0]
    assert names(tmp_path) == ["same.npz"]


def test_a_file_that_appears_during_the_run_is_not_overwritten(tmp_path):
    dest = tmp_path / "out.csv"
    with pytest.raises(YarnEnvError, match=r"--gif .*out\.csv: another run wrote this file"):
        with atomic_path(dest, what="--gif") as tmp:
            tmp.write_text("mine")
            dest.write_text("theirs")       # another run finishes first
    assert dest.read_text() == "theirs" and names(tmp_path) == ["out.csv"]


def test_replaces_allows_only_the_file_seen_at_the_start(tmp_path):
    dest = tmp_path / "fig.png"
    dest.write_text("old")
    seen = file_id(dest)
    with atomic_path(dest, replaces=seen) as tmp:   # --force: the old file is replaced
        tmp.write_text("new")
    assert dest.read_text() == "new"
    seen = file_id(dest)
    with pytest.raises(YarnEnvError, match="the file changed while this run was going"):
        with atomic_path(dest, replaces=seen) as tmp:
            tmp.write_text("mine")
            os.replace(_write(tmp_path / "other", "theirs"), dest)   # another run's file
    assert dest.read_text() == "theirs" and names(tmp_path) == ["fig.png"]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_without_hard_links_the_name_is_claimed_exclusively(tmp_path, monkeypatch):
    def no_links(src, dst):
        raise OSError(errno.EPERM, "Operation not permitted")
    monkeypatch.setattr(os, "link", no_links)
    dest = tmp_path / "a.txt"
    with atomic_path(dest) as tmp:
        tmp.write_text("one")
    assert dest.read_text() == "one"
    with pytest.raises(YarnEnvError, match="another run wrote this file"):
        with atomic_path(dest) as tmp:
            tmp.write_text("two")
    assert dest.read_text() == "one" and names(tmp_path) == ["a.txt"]


def test_a_failed_or_empty_block_leaves_nothing(tmp_path):
    dest = tmp_path / "x.gif"
    with pytest.raises(RuntimeError):
        with atomic_path(dest) as tmp:
            tmp.write_text("half")
            raise RuntimeError("cut short")
    with atomic_path(dest):
        pass
    assert names(tmp_path) == []
    assert temp_path(dest).suffix == ".gif" and temp_path(dest).name.startswith(".x.")


def test_a_locked_folder_refuses_a_second_run_and_is_free_afterwards(tmp_path):
    with folder_lock(tmp_path, "--out"):
        with pytest.raises(YarnEnvError, match=f"--out {tmp_path}: another run is writing to this folder"):
            with folder_lock(tmp_path, "--out"):
                pass
    with folder_lock(tmp_path):
        pass


# ----------------------------------------------------------------------------
# the commands: simulate, replay, plot, bench
# ----------------------------------------------------------------------------

def _competing_simulate(monkeypatch, target: Path, content: bytes):
    """``simulate`` as usual, except that another run writes ``target`` while it runs."""
    sim = importlib.import_module("yarn_env.runtime.simulate")
    real = sim.simulate

    def simulate(*args, **kwargs):
        traj = real(*args, **kwargs)
        target.write_bytes(content)
        return traj
    monkeypatch.setattr(sim, "simulate", simulate)


def test_simulate_out_written_meanwhile_by_another_run_is_kept(capsys, tmp_path, monkeypatch):
    target = tmp_path / "same.npz"
    _competing_simulate(monkeypatch, target, b"the other run's result")
    assert main(["simulate", DROP, "--out", str(target)] + CHEAP) == 2
    line = one_error_line(capsys)
    assert line.startswith(f"--out {target}: another run wrote this file")
    assert target.read_bytes() == b"the other run's result" and names(tmp_path) == ["same.npz"]


def test_simulate_force_replaces_the_old_file_but_not_a_newer_one(capsys, tmp_path, monkeypatch):
    target = tmp_path / "run.npz"
    target.write_bytes(b"old")
    _competing_simulate(monkeypatch, target, b"newer, from another run")
    assert main(["simulate", DROP, "--out", str(target), "--force"] + CHEAP) == 2
    assert "the file changed while this run was going" in one_error_line(capsys)
    assert target.read_bytes() == b"newer, from another run" and names(tmp_path) == ["run.npz"]
    monkeypatch.undo()
    assert main(["simulate", DROP, "--out", str(target), "--force"] + CHEAP) == 0   # as before
    with np.load(target) as data:
        assert data["t"][-1] == pytest.approx(0.005, abs=1e-12)


def test_replay_gif_goes_through_a_temporary_file(capsys, tmp_path, monkeypatch):
    """The GIF writer gets a temporary name beside ``--gif``; a GIF another run wrote
    meanwhile stays."""
    rp = importlib.import_module("yarn_env.tools.replay")
    gif = tmp_path / "roll.gif"
    given = []

    def replay(scene, agent, overrides=(), gif=None, gif_slowdown=1.0):
        given.append(Path(gif))
        Path(gif).write_bytes(b"GIF89a mine")
        return {"success": True}
    monkeypatch.setattr(rp, "replay", replay)
    assert main(["replay", PIECING, "--agent", "table3", "--gif", str(gif)]) == 0
    assert given[0].parent == tmp_path and given[0] != gif and given[0].suffix == ".gif"
    assert gif.read_bytes() == b"GIF89a mine" and names(tmp_path) == ["roll.gif"]
    capsys.readouterr()

    other = tmp_path / "other.gif"

    def racing(scene, agent, overrides=(), gif=None, gif_slowdown=1.0):
        Path(gif).write_bytes(b"GIF89a mine")
        other.write_bytes(b"GIF89a theirs")
        return {"success": True}
    monkeypatch.setattr(rp, "replay", racing)
    assert main(["replay", PIECING, "--agent", "table3", "--gif", str(other)]) == 2
    assert one_error_line(capsys).startswith(f"--gif {other}: another run wrote this file")
    assert other.read_bytes() == b"GIF89a theirs"


def test_plot_out_written_meanwhile_by_another_run_is_kept(capsys, tmp_path, monkeypatch):
    plots = importlib.import_module("yarn_env.tools.plots")
    out = tmp_path / "shapes.png"
    real = plots.run_shapes

    def run_shapes(*args, **kwargs):
        shapes = real(*args, **kwargs)
        out.write_bytes(b"theirs")
        return shapes
    monkeypatch.setattr(plots, "run_shapes", run_shapes)
    assert main(["plot", DROP, "--out", str(out)] + CHEAP) == 2
    assert one_error_line(capsys).startswith(f"--out {out}: another run wrote this file")
    assert out.read_bytes() == b"theirs" and names(tmp_path) == ["shapes.png"]


def test_bench_files_a_rerun_replaces_and_those_another_run_wrote(tmp_path):
    from yarn_env.tools.bench.core import Report, output_ids, write_csv
    csv_path, txt = tmp_path / "speed.csv", tmp_path / "speed.txt"
    csv_path.write_text("an earlier run's table\n")
    seen = output_ids([csv_path, txt])
    write_csv(csv_path, ["a"], [{"a": 1}], seen[csv_path])          # a rerun: replaced
    assert csv_path.read_text().splitlines() == ["a", "1"]
    rep = Report()
    rep("mine")
    txt.write_text("theirs\n")                                      # appeared during the run
    with pytest.raises(YarnEnvError, match="speed.txt: another run wrote this file"):
        rep.save(txt, seen[txt])
    assert txt.read_text() == "theirs\n" and names(tmp_path) == ["speed.csv", "speed.txt"]


def test_a_second_bench_into_a_folder_in_use_is_refused_before_any_work(capsys, tmp_path, monkeypatch):
    bench = importlib.import_module("yarn_env.tools.bench")
    monkeypatch.setattr(bench, "bench_effects", lambda quick, out: pytest.fail("the benchmark ran"))
    with folder_lock(tmp_path):
        assert main(["bench", "effects", "--quick", "--out", str(tmp_path)]) == 2
    assert one_error_line(capsys).startswith(f"--out {tmp_path}: another run is writing to this folder")


# ----------------------------------------------------------------------------
# agents.train: a folder that holds a run, --force, --resume
# ----------------------------------------------------------------------------

TINY = ["--scene", PIECING, "--algo", "ppo", "--n-envs", "1", "--n-steps", "32", "--steps", "32",
        "--hp", "batch_size=32", "--hp", "n_epochs=2", "--eval-episodes", "1", "--checkpoint-freq", "0"]


class Stop(Exception):
    """Raised where a test stops agents.train: after its folder is claimed, before any env."""


@pytest.fixture
def no_envs(monkeypatch):
    """agents.train stops with :class:`Stop` where it would build its environments."""
    pytest.importorskip("stable_baselines3")
    tr = importlib.import_module("agents.train")

    def stop(*args, **kwargs):
        raise Stop
    monkeypatch.setattr(tr, "_vec_env", stop)
    return tr


def _zip(path: Path, mtime: float) -> Path:
    """A stand-in for a saved model: a zip file, modified at ``mtime`` [s since the epoch]."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("data", "{}")
    os.utime(path, (mtime, mtime))
    return path


def _run_folder(folder: Path, *, complete: bool, started: float) -> dict:
    """A folder as a killed run K (checkpoints to 6000 steps, before ``started``) and then
    a run N started at ``started`` (its config.json, a checkpoint at 2000, and with
    ``complete`` its model.zip at 3000 steps) leave it."""
    _zip(folder / "checkpoints" / "model_4000_steps.zip", started - 100)       # run K
    _zip(folder / "checkpoints" / "model_6000_steps.zip", started - 50)        # run K
    _zip(folder / "checkpoints" / "model_2000_steps.zip", started + 10)        # run N
    cfg = {"format": 1, "algo": "ppo", "residual": None, "schedule": None,
           "env_kwargs": {"observe_hook": False, "observe_time": False, "overrides": []},
           "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(started)),
           "started_unix": started, "total_timesteps": None, "complete": False,
           "last_checkpoint": {"timesteps": 2000, "model": "checkpoints/model_2000_steps.zip"},
           "n_steps": 32, "policy_kwargs": {"net_arch": [64, 64]}, "hyperparams": {}}
    if complete:
        _zip(folder / "model.zip", started + 20)
        cfg.update(total_timesteps=3000, complete=True)
    (folder / "config.json").write_text(json.dumps(cfg))
    return cfg


@pytest.mark.parametrize("leftover", ["config.json", "progress.csv", "model.zip",
                                      "checkpoints/model_6000_steps.zip"])
def test_a_folder_that_holds_a_run_is_refused_without_resume_or_force(capsys, tmp_path, no_envs, leftover):
    path = tmp_path / leftover
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("the earlier run's\n")
    assert no_envs.main(TINY + ["--out", str(tmp_path)]) == 2
    line = one_error_line(capsys, "train: error: ")
    assert line.startswith(f"--out {tmp_path}: holds a training run already ({Path(leftover).parts[0]}")
    assert "pass --resume" in line and "pass --force" in line
    assert path.read_text() == "the earlier run's\n"
    with pytest.raises(FileExistsError, match="holds a training run already"):   # the function too
        no_envs.train(PIECING, "ppo", 32, tmp_path)


def test_force_deletes_the_old_run_and_keeps_other_files(tmp_path, no_envs):
    _run_folder(tmp_path, complete=True, started=time.time() - 1000)
    (tmp_path / "progress.csv").write_text("x\n" * 64)
    (tmp_path / "demos.npz").write_bytes(b"demonstrations")
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(Stop):
        no_envs.main(TINY + ["--out", str(tmp_path), "--force"])
    assert names(tmp_path) == ["config.json", "demos.npz", "notes.txt"]
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["complete"] is False and cfg["last_checkpoint"] is None and cfg["steps"] == 32
    with folder_lock(tmp_path):   # released although the run stopped
        pass


def test_a_second_run_into_a_folder_in_use_is_refused(capsys, tmp_path, no_envs):
    with folder_lock(tmp_path):
        assert no_envs.main(TINY + ["--out", str(tmp_path)]) == 2
    assert one_error_line(capsys, "train: error: ").startswith(
        f"--out {tmp_path}: another run is writing to this folder")
    assert names(tmp_path) == []


@pytest.mark.parametrize("complete, expected", [(True, "model.zip"),
                                                (False, "checkpoints/model_2000_steps.zip")])
def test_resume_point_is_the_newest_state_of_the_run_in_the_config(tmp_path, complete, expected):
    """Run K's checkpoints at 4000 and 6000 steps are older than run N's start: N's
    model.zip (3000 steps), or after a kill its checkpoint at 2000, is continued."""
    from agents.checkpoints import resume_point
    cfg = _run_folder(tmp_path, complete=complete, started=time.time() - 1000)
    point = resume_point(tmp_path, cfg)
    assert point.model == tmp_path / expected and point.steps == (3000 if complete else 2000)
    # a checkpoint N saved just before a kill, not yet in its config, is N's too
    _zip(tmp_path / "checkpoints" / "model_8000_steps.zip", cfg["started_unix"] + 30)
    assert resume_point(tmp_path, cfg).steps == 8000
    # a folder without config.json (an older run): every file counts, model.zip first
    (tmp_path / "config.json").unlink()
    assert resume_point(tmp_path, None).model == tmp_path / ("model.zip" if complete else
                                                            "checkpoints/model_8000_steps.zip")


def test_resume_says_which_file_it_continues_from(capsys, tmp_path, no_envs):
    _run_folder(tmp_path, complete=True, started=time.time() - 1000)
    with pytest.raises(Stop):
        no_envs.main(TINY + ["--out", str(tmp_path), "--resume", str(tmp_path)])
    out = capsys.readouterr().out
    assert f"resuming from {tmp_path / 'model.zip'} at 3000 steps" in out
    assert "model_6000_steps" not in out
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["resumed_from"] == str((tmp_path / "model.zip").resolve())
