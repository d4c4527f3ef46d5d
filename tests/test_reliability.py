"""Reliability: output paths checked before any work, user mistakes as one line on
stderr (exit 2), seeds, and values checked at load time rather than when used."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from yarn_env.cli import main

ROOT = Path(__file__).resolve().parents[1]
DROP = str(ROOT / "scenes" / "paper_drop.toml")
PIECING = str(ROOT / "scenes" / "paper_piecing.toml")
#: a run of a few milliseconds: 2 elements, 5 ms
CHEAP = ["--set", "model.elements=2", "--set", "run.t_end=0.005", "--set", "run.report_times=[0.005]"]


def one_error_line(capsys, prefix="yarn-env: error: ") -> str:
    """The single error line on stderr (and nothing else, no traceback)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix), err
    return lines[0][len(prefix):]


def no_simulation(monkeypatch):
    """Make any simulation fail the test: the command must refuse before it."""
    from yarn_env import plots

    def boom(*args, **kwargs):
        raise AssertionError("the command simulated before checking its output")

    monkeypatch.setattr(plots, "run_shapes", boom)


# ----------------------------------------------------------------------------
# plot --out
# ----------------------------------------------------------------------------

def test_plot_out_without_suffix_checks_the_png_it_writes(capsys, tmp_path, monkeypatch):
    """``--out keep`` writes ``keep.png``: an existing ``keep.png`` is refused, by name."""
    no_simulation(monkeypatch)
    keep = tmp_path / "keep.png"
    keep.write_text("precious\n")
    assert main(["plot", DROP, "--out", str(tmp_path / "keep")] + CHEAP) == 2
    line = one_error_line(capsys)
    assert str(keep) in line and "--force" in line
    assert keep.read_text() == "precious\n"


def test_plot_out_without_suffix_reports_the_png(capsys, tmp_path):
    assert main(["plot", DROP, "--out", str(tmp_path / "fig")] + CHEAP) == 0
    assert f"figure written to {tmp_path / 'fig.png'}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


def test_plot_out_with_an_unknown_format_is_refused_first(capsys, tmp_path, monkeypatch):
    no_simulation(monkeypatch)
    assert main(["plot", DROP, "--out", str(tmp_path / "fig.xyz")] + CHEAP) == 2
    line = one_error_line(capsys)
    assert "fig.xyz" in line and "'xyz'" in line and "png" in line
    assert not any(tmp_path.iterdir())


# ----------------------------------------------------------------------------
# simulate --out
# ----------------------------------------------------------------------------

def test_simulate_out_refuses_a_folder_without_suffix(capsys, tmp_path):
    folder = tmp_path / "results"
    folder.mkdir()
    assert main(["simulate", DROP, "--out", str(folder)] + CHEAP) == 2
    assert "is a folder" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_simulate_out_refuses_a_device(capsys):
    before = os.path.exists("/dev/null.npz")
    assert main(["simulate", DROP, "--out", "/dev/null"] + CHEAP) == 2
    assert "/dev/null: is not a regular file" in one_error_line(capsys)
    assert os.path.exists("/dev/null.npz") == before


def test_simulate_out_refuses_a_fifo(capsys, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert main(["simulate", DROP, "--out", str(fifo), "--force"] + CHEAP) == 2
    assert "is not a regular file" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


# ----------------------------------------------------------------------------
# replay: agent and schedule mistakes
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--agent", "nosuch"], "unknown agent 'nosuch': expected one of ['table3', 'table3_late']"),
    (["--agent", "table3", "--set", "gripper.v_max=2"], "exceeds v_max = 2 m/s"),
    (["--agent", "table3", "--set", "env.control_dt=0.03"],
     "is not a whole number of control steps of 0.03 s"),
])
def test_replay_agent_errors_are_one_line(capsys, args, message):
    assert main(["replay", PIECING] + args) == 2
    line = one_error_line(capsys)
    assert line.startswith("--agent ") and message in line


# ----------------------------------------------------------------------------
# bench --out: checked before the sweep
# ----------------------------------------------------------------------------

def _no_bench(monkeypatch):
    from yarn_env import bench

    def boom(*args, **kwargs):
        raise AssertionError("the benchmark ran before its output was checked")

    for name in ("bench_accuracy", "bench_speed", "bench_effects"):
        monkeypatch.setattr(bench, name, boom)


@pytest.mark.parametrize("what", ["accuracy", "speed", "effects"])
def test_bench_out_that_is_a_file_is_refused_first(capsys, tmp_path, monkeypatch, what):
    _no_bench(monkeypatch)
    out = tmp_path / "bench_out"
    out.write_text("precious")
    assert main(["bench", what, "--quick", "--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert str(out) in line and "not a folder" in line
    assert out.read_text() == "precious"


def test_bench_output_file_that_is_a_folder_is_refused_first(capsys, tmp_path, monkeypatch):
    _no_bench(monkeypatch)
    (tmp_path / "speed.csv").mkdir()
    assert main(["bench", "speed", "--quick", "--out", str(tmp_path)]) == 2
    assert f"{tmp_path / 'speed.csv'}: is a folder" in one_error_line(capsys)


def test_bench_out_folder_cannot_be_created(capsys, tmp_path, monkeypatch):
    _no_bench(monkeypatch)
    (tmp_path / "file").write_text("x")
    assert main(["bench", "effects", "--out", str(tmp_path / "file" / "sub")]) == 2
    assert "cannot create the folder" in one_error_line(capsys)


# ----------------------------------------------------------------------------
# --seed
# ----------------------------------------------------------------------------

def test_evaluate_negative_seed_is_one_line(capsys):
    from agents import evaluate as evaluate_cli
    with pytest.raises(SystemExit) as info:
        evaluate_cli.main(["--agent", "table3", "--episodes", "1", "--seed", "-1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--seed -1: expected an integer in [0, " in err


def test_evaluate_function_refuses_a_negative_seed():
    from agents.evaluate import evaluate
    with pytest.raises(ValueError, match="seed = -1"):
        evaluate(None, None, 1, seed=-1, progress=False)


def test_train_negative_seed_is_refused_before_writing(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents import train as train_cli
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as info:
        train_cli.main(["--out", str(out), "--steps", "64", "--seed", "-1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--seed -1: expected an integer in [0, " in err
    assert not out.exists()
