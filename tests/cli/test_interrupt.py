"""Ctrl-C (and SIGTERM) keeps the finished work: ``simulate --out`` writes the trajectory so
far, ``plan`` prints (and draws) the best schedule so far, ``bench`` writes the rows of the
runs done and ``bench accuracy --resume`` goes on from them; each output marked partial,
one line on stderr, exit status 130.

The interrupts are a ``KeyboardInterrupt`` raised by a function deep in the loop after a
given number of calls; one test sends a real SIGTERM to a ``python -m yarn_env`` process."""
from __future__ import annotations

import csv
import json
import os
import re
import select
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import yarn_env.tools.bench.accuracy as accuracy
import yarn_env.tools.bench.effects as effects
import yarn_env.policies.planning as planning
from yarn_env.tools.bench import RESUME_FILE, BenchRun, accuracy_jobs
from yarn_env.tools.bench.core import PARTIAL_COLUMN
from yarn_env.tools.cli import main
from yarn_env.interrupt import Interrupted
from yarn_env.physics.model import build_model
from yarn_env.solvers.generalized_alpha import GeneralizedAlpha

ROOT = Path(__file__).resolve().parents[2]
DROP = str(ROOT / "scenes" / "paper_drop.toml")
#: 2 elements for 10 ms, reported at 2, 4 and 6 ms: the time loop advances to 2, 4, 6, 10 ms
SHORT = ["--set", "model.elements=2", "--set", "run.t_end=0.01",
         "--set", "run.report_times=[0.002, 0.004, 0.006]"]


def interrupt_at(monkeypatch, owner, name: str, k: int) -> list:
    """Make ``owner.name`` raise ``KeyboardInterrupt`` at its ``k``-th call (the calls
    before run as usual); returns the list of the calls' arguments."""
    real = getattr(owner, name)
    calls = []

    def wrapped(*args, **kwargs):
        calls.append(args)
        if len(calls) == k:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(owner, name, wrapped)
    return calls


def one_line(err: str) -> str:
    """The single line on stderr (no traceback), after what a progress bar drew: a bar
    redraws itself after a carriage return, so the line must begin after the bar's last."""
    assert "Traceback" not in err
    lines = [line for line in err.split("\n") if line.strip()]
    assert len(lines) == 1, err
    return lines[0].split("\r")[-1]


# --------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------

def test_simulate_out_keeps_the_trajectory_so_far(capsys, tmp_path, monkeypatch):
    """Interrupted in its third advance (to 6 ms), ``simulate --out`` writes the steps to
    4 ms and the snapshots at 2 and 4 ms, marked partial; SIGTERM is an interrupt while
    the command runs, and its handler is put back afterwards."""
    before = signal.getsignal(signal.SIGTERM)
    seen = []
    real = GeneralizedAlpha.advance

    def advance(self, *args, **kwargs):
        seen.append(signal.getsignal(signal.SIGTERM))
        if len(seen) == 3:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(GeneralizedAlpha, "advance", advance)
    out = tmp_path / "run.npz"
    assert main(["simulate", DROP, "--out", str(out)] + SHORT) == 130
    captured = capsys.readouterr()
    assert one_line(captured.err) == (f"yarn-env: interrupted at t = 0.004 s; wrote the "
                                      f"trajectory so far to {out} (partial)")
    assert seen[0] not in (signal.SIG_DFL, signal.SIG_IGN, None)   # SIGTERM raises while it runs
    assert signal.getsignal(signal.SIGTERM) == before
    with np.load(out) as data:
        assert bool(data["partial"]) and float(data["t_stopped"]) == pytest.approx(0.004)
        t = data["t"]
        assert t[0] == 0.0 and t[-1] == pytest.approx(0.004) and np.all(np.diff(t) > 0)
        assert data["q"].shape == data["v"].shape == (len(t), 6 * 3)
        assert data["positions"].shape == (len(t), 3, 3)
        np.testing.assert_allclose(data["report_times"], [0.002, 0.004])
        assert data["snapshots"].shape == (2, 3, 3)
        i = int(np.argmin(abs(t - 0.004)))
        np.testing.assert_allclose(data["snapshots"][1], data["positions"][i])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]


def test_a_whole_simulate_out_says_it_is_not_partial(capsys, tmp_path):
    out = tmp_path / "run.npz"
    assert main(["simulate", DROP, "--out", str(out)] + SHORT) == 0
    with np.load(out) as data:
        assert not bool(data["partial"]) and float(data["t_stopped"]) == pytest.approx(0.01)


def test_simulate_without_out_says_so_in_one_line(capsys, monkeypatch):
    interrupt_at(monkeypatch, GeneralizedAlpha, "advance", 2)
    assert main(["simulate", DROP] + SHORT) == 130
    assert one_line(capsys.readouterr().err) == ("yarn-env: interrupted at t = 0.002 s; "
                                                 "nothing was saved")


@pytest.mark.skipif(os.name != "posix" or not hasattr(signal, "SIGTERM"),
                    reason="needs POSIX signals and a pseudo-terminal")
def test_sigterm_to_simulate_writes_the_trajectory_so_far(tmp_path):
    """``kill PID`` of ``python -m yarn_env simulate paper_drop --out X.npz`` on a long run,
    once its progress bar shows simulated time: exit status 130 and the partial file."""
    import fcntl
    import pty
    import struct
    import termios
    out = tmp_path / "long.npz"
    master, slave = pty.openpty()   # a terminal for stderr: the progress bar is drawn
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # 120 columns
    proc = subprocess.Popen([sys.executable, "-m", "yarn_env", "simulate", "paper_drop", "--out",
                             str(out), "--set", "run.t_end=120"], cwd=tmp_path,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    text = ""
    try:
        text = _read_until(master, proc, lambda s: _simulated(s) > 0.05, timeout=120)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        text += _read_until(master, proc, lambda s: False, timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    assert proc.returncode == 130, text[-2000:]
    assert "Traceback" not in text
    m = re.search(r"yarn-env: interrupted at t = ([0-9.e+-]+) s; wrote the trajectory so far to "
                  r"(\S+) \(partial\)", text)
    assert m and Path(m.group(2)) == out, text[-2000:]
    with np.load(out) as data:
        t_stopped = float(data["t_stopped"])
        assert bool(data["partial"]) and 0.05 < t_stopped < 120
        assert t_stopped == pytest.approx(float(m.group(1)), rel=1e-5)
        assert data["t"][-1] == t_stopped and data["q"].shape[0] == len(data["t"])
        assert np.all(data["report_times"] <= t_stopped) and np.all(np.isfinite(data["q"]))


def _simulated(text: str) -> float:
    """The simulated time [s] the last drawn progress bar shows (0 before one is drawn)."""
    found = re.findall(r"([0-9]+\.[0-9]{3})/120\.000 s", text)
    return float(found[-1]) if found else 0.0


def _read_until(fd: int, proc, done, timeout: float) -> str:
    """What the process writes to the pseudo-terminal ``fd`` until ``done(text)``, the
    process ends or ``timeout`` [s] passes."""
    text, t0 = "", time.monotonic()
    while time.monotonic() - t0 < timeout and not done(text):
        ready, _, _ = select.select([fd], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:   # the process closed its end
                break
            if not chunk:
                break
            text += chunk.decode(errors="replace")
        elif proc.poll() is not None:
            break
    return text


# --------------------------------------------------------------------------
# plan
# --------------------------------------------------------------------------

PLAN = ["plan", "paper_piecing", "--population", "2", "--iterations", "3",
        "--stop-clearance", "0.01"]


def test_cem_interrupted_keeps_the_best_so_far():
    """The search's partial result is the best of the candidates scored before the interrupt."""
    scored = []

    def score(x):
        if len(scored) == 6:
            raise KeyboardInterrupt
        scored.append((x.copy(), -float(np.sum((x - 1.0) ** 2))))
        return scored[-1][1]

    with pytest.raises(Interrupted) as info:
        planning.cem(score, np.zeros(2), np.ones(2), planning.CEMSettings(population=4, elites=2,
                                                                          iterations=5))
    res = info.value.partial
    assert info.value.message == "interrupted after 6 candidates" and res.evaluations == 6
    best_x, best = max(scored, key=lambda s: s[1])
    assert res.score == best and np.array_equal(res.x, best_x)


def test_plan_prints_the_best_schedule_so_far(capsys, tmp_path, monkeypatch):
    """Interrupted in its fourth episode (the start and one iteration of 2 played), ``plan``
    prints the best schedule as a whole plan prints it, marked partial, draws it to
    ``--out`` and says so in one line."""
    calls = interrupt_at(monkeypatch, planning, "play", 4)
    out = tmp_path / "plan.png"
    assert main(PLAN + ["--out", str(out)]) == 130
    captured = capsys.readouterr()
    assert len(calls) == 4
    assert one_line(captured.err) == ("yarn-env: interrupted after 3 candidates; printed the best "
                                      f"schedule so far; wrote {out} (partial)")
    text = captured.out
    first = text.splitlines()[0]
    assert first.startswith("# plan for paper_piecing (partial: interrupted after 3 candidates): "
                            "the scene as written; CEM 2 x 3")
    assert "3 schedules simulated" in first
    assert "# plan    on the scene as written: " in text and "# table3  on the scene" in text
    assert f"# picture of the motion: {out}" in text
    block = tomllib.loads(text[text.index("\n[gripper]\n") + 1:])
    assert len(block["gripper"]["schedule"]) == 3
    assert out.is_file() and out.stat().st_size > 0


def test_plan_json_marks_the_plan_partial(capsys, monkeypatch):
    interrupt_at(monkeypatch, planning, "play", 4)
    assert main(PLAN + ["--json"]) == 130
    captured = capsys.readouterr()
    plan = json.loads(captured.out)
    assert plan["partial"] == "interrupted after 3 candidates" and plan["evaluations"] == 3
    assert plan["success"] in (True, False) and plan["toml"].startswith("[gripper]")
    assert one_line(captured.err).startswith("yarn-env: interrupted after 3 candidates")


def test_plan_interrupted_before_any_schedule_says_so(capsys, monkeypatch):
    interrupt_at(monkeypatch, planning, "play", 1)
    assert main(PLAN) == 130
    captured = capsys.readouterr()
    assert captured.out == ""
    assert one_line(captured.err) == ("yarn-env: interrupted before the first schedule was "
                                      "scored; nothing was saved")


# --------------------------------------------------------------------------
# bench
# --------------------------------------------------------------------------

def fake_run(scene, *args, **kwargs) -> BenchRun:
    """A :class:`BenchRun` of ``scene`` in no time: the straight yarn at every report time."""
    model = build_model(scene)
    report = np.array([t for t in scene.run.report_times if t <= scene.run.t_end])
    wall = 1e-3 * model.n_el
    return BenchRun(scene, model.n_el, scene.yarn.length, report,
                    np.tile(model.q0, (len(report), 1)), wall, 10, 0, 20, "ok",
                    scene.run.t_end, [wall])


def fake_bench(monkeypatch, module, interrupt: int = 0) -> list:
    """``module``'s runs replaced by :func:`fake_run` (no warm-up); a ``KeyboardInterrupt``
    at the ``interrupt``-th run (0: none). Returns the scenes run."""
    scenes = []

    def timed(scene, *args, **kwargs):
        scenes.append(scene)
        if len(scenes) == interrupt:
            raise KeyboardInterrupt
        return fake_run(scene)

    monkeypatch.setattr(module, "timed", timed)
    monkeypatch.setattr(module, "warm_up", lambda scenes: 0.0)
    return scenes


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_bench_accuracy_writes_the_rows_done_and_resumes(capsys, tmp_path, monkeypatch):
    """Interrupted at its 5th run, ``bench accuracy`` writes the 4 rows done (marked
    ``partial``), its text and the runs; ``--resume`` runs only the others and writes the
    whole sweep's files, as a sweep without an interrupt does."""
    total = accuracy_jobs(accuracy.settings(True))
    fake_bench(monkeypatch, accuracy, interrupt=5)
    out = tmp_path / "bench"
    assert main(["bench", "accuracy", "--quick", "--out", str(out)]) == 130
    line = one_line(capsys.readouterr().err)
    assert line == (f"yarn-env: interrupted after 4 of {total} runs; wrote the rows done to "
                    f"{out / 'accuracy.csv'} and {out / 'accuracy.txt'} (partial) and the runs "
                    f"to {out / RESUME_FILE} (yarn-env bench accuracy --quick --out {out} "
                    "--resume continues)")
    rows = read_csv(out / "accuracy.csv")
    assert len(rows) == 4 and all(r[PARTIAL_COLUMN] == f"4 of {total} runs" for r in rows)
    assert list(rows[0])[:-1] == list(accuracy.ACCURACY_COLUMNS)
    assert [r["study"] for r in rows] == ["reference", "reference", "mesh-time", "mesh-time"]
    assert float(rows[0]["error_m"]) == 0.0 and rows[2]["elements"] == "4"
    assert all(r["status"] == "ok" for r in rows)
    assert f"interrupted after 4 of {total} runs" in (out / "accuracy.txt").read_text()
    assert sorted(p.name for p in out.iterdir()) == sorted(["accuracy.csv", "accuracy.txt",
                                                            RESUME_FILE])

    monkeypatch.undo()
    # fake runs are straight yarns: a metric that tells the meshes apart gives the tables
    # errors to order (the real one would give 0 for each)
    monkeypatch.setattr(accuracy, "trajectory_error",
                        lambda a, b: 1e-4 * (1 + abs(a.n_el - b.n_el)) * (1 + a.scene.solver.dt))
    again = fake_bench(monkeypatch, accuracy)
    assert main(["bench", "accuracy", "--quick", "--out", str(out), "--resume"]) == 0
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert f"resumed from {out / RESUME_FILE}: 4 of {total} runs done before" in captured.out
    assert 0 < len(again) <= total - 4
    rows = read_csv(out / "accuracy.csv")
    assert PARTIAL_COLUMN not in rows[0] and tuple(rows[0]) == accuracy.ACCURACY_COLUMNS
    assert not (out / RESUME_FILE).exists() and (out / "accuracy.png").is_file()


def test_bench_accuracy_resume_needs_the_runs_of_an_interrupted_sweep(capsys, tmp_path):
    assert main(["bench", "accuracy", "--quick", "--out", str(tmp_path), "--resume"]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"yarn-env: error: --resume: {tmp_path / RESUME_FILE}: no such file")
    assert main(["bench", "effects", "--quick", "--out", str(tmp_path), "--resume"]) == 2
    assert "only 'bench accuracy' continues" in one_line(capsys.readouterr().err)


def test_bench_effects_writes_the_rows_done(capsys, tmp_path, monkeypatch):
    fake_bench(monkeypatch, effects, interrupt=4)
    assert main(["bench", "effects", "--quick", "--out", str(tmp_path)]) == 130
    csv_path, txt = tmp_path / "effects.csv", tmp_path / "effects.txt"
    total = len(effects.EFFECT_VARIANTS)
    assert one_line(capsys.readouterr().err) == (
        f"yarn-env: interrupted after 3 of {total} runs; wrote the rows done to {csv_path} and "
        f"{txt} (partial)")
    rows = read_csv(csv_path)
    assert [r["variant"] for r in rows] == [label for label, _, _ in effects.EFFECT_VARIANTS[:3]]
    assert all(r[PARTIAL_COLUMN] == f"3 of {total} runs" for r in rows)
    assert float(rows[0]["diff_to_bundled_m"]) == 0.0
    assert txt.read_text().rstrip().endswith(f"interrupted after 3 of {total} runs: partial")
