"""Compile time apart from run time (issue 32 item 13): :class:`CompileClock`, the
``compile_time_s`` beside ``wall_time_s``, and ``yarn-env warmup``."""
from __future__ import annotations

import json
import time

from numba import njit

from yarn_env.tools.cli import main
from yarn_env.runtime.compile_clock import CompileClock
from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate


def test_the_clock_counts_a_compilation_once_and_a_compiled_call_not_at_all():
    @njit
    def inner(x):
        return x + 1.0

    @njit
    def outer(x):
        return 2.0 * inner(x)

    with CompileClock() as clock:
        t0 = time.perf_counter()
        outer(1.0)                       # compiles outer and, within it, inner
        elapsed = time.perf_counter() - t0
    assert 0.0 < clock.seconds <= elapsed   # nested compilations are not added twice
    with CompileClock() as again:
        outer(2.0)
    assert again.seconds == 0.0
    outer(3.0)                           # a closed clock no longer listens
    assert clock.seconds <= elapsed


def test_simulate_reports_compile_time_beside_its_run_time():
    traj = simulate(load_scene("paper_drop"), t_end=0.01)
    assert traj.compile_time_s >= 0.0 and traj.wall_time_s > 0.0


def test_simulate_json_carries_compile_time_s(capsys):
    assert main(["simulate", "paper_drop", "--set", "run.t_end=0.01",
                 "--set", "run.report_times=[0.0]", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["compile_time_s"] >= 0.0 and out["wall_time_s"] > 0.0


def test_warmup_caches_the_named_scenes_and_refuses_an_unknown_one(capsys):
    assert main(["warmup", "paper_drop", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["scene"] for s in out["scenes"]] == ["paper_drop"]
    assert main(["warmup", "no_such_scene"]) == 2
    assert "no_such_scene" in capsys.readouterr().err
