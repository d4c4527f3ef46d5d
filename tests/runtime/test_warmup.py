"""The numba warm-up (:mod:`yarn_env.runtime.warmup`): it compiles its kernels for exactly the argument
types that a run passes them (else the run would compile them again and the warm-up would
gain nothing), and it starts no process where it is off or the cache is warm."""
from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest

import yarn_env  # noqa: F401  (registers the environment)
from yarn_env import warmup
from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate


def test_a_run_compiles_no_other_signature_of_the_warmed_kernels():
    compiled = warmup.compile_all()
    assert all(len(sigs) >= 1 for sigs in compiled.values())
    simulate(load_scene("paper_drop", ["run.t_end=0.01", "run.report_times=[0.01]"]))
    env = gym.make("yarn_env/YarnPiecing-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform(-1, 1, 3).astype(np.float32))
    assert warmup.signatures() == compiled


def test_no_process_where_off_or_warm(monkeypatch):
    monkeypatch.setattr(warmup, "_started", False)
    monkeypatch.setenv(warmup.ENV_VAR, "0")
    assert warmup.start() is None
    assert warmup._started is False           # off: not even looked at
    monkeypatch.delenv(warmup.ENV_VAR)
    warmup.compile_all()                      # the block LU is in the cache now
    assert warmup._cache_dir() is None
    assert warmup.start() is None
    assert warmup._started is True            # once per process


def test_the_child_removes_its_lock(tmp_path):
    lock = tmp_path / "yarn_env_warmup.lock"
    lock.write_text("")
    assert warmup.main([str(lock)]) == 0
    assert not lock.exists()


def test_busy_cpus_decide_the_start(monkeypatch, tmp_path):
    """The CPUs busy now (from ``/proc/stat`` where there is one, the load average where not)
    decide whether a second compilation would run beside the first or only take turns."""
    busy = warmup._busy_cpus(0.05)
    cpus = os.cpu_count()
    assert busy is None or 0.0 <= busy <= cpus
    monkeypatch.setattr(warmup, "_started", False)
    monkeypatch.delenv(warmup.ENV_VAR, raising=False)
    monkeypatch.setattr(warmup, "_cache_dir", lambda: str(tmp_path))   # a cold cache
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(2)), raising=False)
    monkeypatch.setattr(warmup, "_busy_cpus", lambda sample_s=0.1: 1.0)
    assert warmup._spare_cpus() == 0.0
    assert warmup.start() is None and warmup._started      # the other CPU is busy
    assert not (tmp_path / "yarn_env_warmup.lock").exists()
    monkeypatch.setattr(warmup, "_busy_cpus", lambda sample_s=0.1: None)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.2, 0.0, 0.0))
    assert warmup._spare_cpus() == pytest.approx(0.8)      # the load average stands in
