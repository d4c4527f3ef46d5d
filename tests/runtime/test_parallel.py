"""Fan-out over Ray workers gives the serial results (yarn_env.parallel, agents.parallel).

The Ray tests share one local 2-CPU Ray instance (started once, about 5-10 s,
shut down after the module); every parallel result is compared with the same
jobs run serially, record for record.
"""
from __future__ import annotations

import logging
import sys
import tempfile

import numpy as np
import pytest

from yarn_env import bench
from yarn_env.tools.cli import main
from yarn_env.errors import UsageError
from yarn_env.parallel import check_workers, parallel_map

from tests.helpers import one_error_line

RANDOM = "scenes/piecing_random.toml"
TINY = dict(population=2, elites=1, iterations=1)     # a planner budget of 3 simulated schedules


def _square(x):
    return x * x


@pytest.fixture(scope="module")
def ray_local():
    import ray                    # the [ray] extra, part of [test]
    ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.WARNING,
             _temp_dir=tempfile.mkdtemp(prefix="yarn_env_ray_test_"), log_to_driver=False)
    yield ray
    ray.shutdown()


def test_serial_map_keeps_the_order_and_reports_each_result():
    seen = []
    assert parallel_map(_square, [3, 1, 2], on_result=lambda i, r: seen.append((i, r))) == [9, 1, 4]
    assert seen == [(0, 9), (1, 1), (2, 4)]


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_worker_counts_name_the_value(bad):
    with pytest.raises(UsageError, match=f"workers = {bad!r}: expected an integer >= 1"):
        check_workers(bad)


def test_serial_runs_do_not_import_ray(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)     # any `import ray` now raises ImportError
    assert parallel_map(_square, [2]) == [4]
    with pytest.raises(ImportError, match=r"pip install 'yarn_env\[ray\]'"):
        parallel_map(_square, [2], workers=2)


@pytest.mark.ray
def test_ray_map_keeps_the_order(ray_local):
    seen = []
    out = parallel_map(_square, range(7), workers=2, on_result=lambda i, r: seen.append(i))
    assert out == [i * i for i in range(7)]
    assert sorted(seen) == list(range(7))
    assert ray_local.is_initialized()        # an instance the caller started is left running


@pytest.mark.ray
def test_evaluation_on_two_workers_equals_the_serial_run(ray_local):
    from agents.evaluate import evaluate, load_agent, make_env
    from agents.parallel import AgentSpec, evaluate_parallel
    env = make_env(RANDOM)
    serial = evaluate(load_agent("table3", env=env), env, episodes=4, seed=3, progress=False)
    par = evaluate_parallel(AgentSpec("table3", RANDOM), 4, seed=3, workers=2, progress=False)
    assert [r["seed"] for r in par.per_episode] == [3, 4, 5, 6]
    assert par.per_episode == serial.per_episode             # every field, bit for bit
    assert (par.success_rate, par.contact_rate, par.scene) == \
        (serial.success_rate, serial.contact_rate, serial.scene)
    # the randomized scenes differ between seeds: not the same episode four times
    assert len({r["min_clearance_m"] for r in serial.per_episode}) > 1 or \
        len({r["contact"] for r in serial.per_episode}) > 1


@pytest.mark.ray
def test_planner_demos_on_two_workers_equal_the_serial_ones_and_replay(ray_local):
    from agents.demos import DEMO_KEYS, collect_demos
    from agents.evaluate import make_env
    from agents.planner import PlannerSettings
    settings = PlannerSettings(**TINY)
    serial = collect_demos(RANDOM, 2, seed=0, settings=settings)
    par = collect_demos(RANDOM, 2, seed=0, settings=settings, workers=2)
    assert set(serial) == set(DEMO_KEYS)
    for key in DEMO_KEYS:
        assert serial[key].dtype == par[key].dtype and np.array_equal(serial[key], par[key]), key
    T = len(serial["actions"])
    assert serial["observations"].shape[0] == T and serial["actions"].shape == (T, 3)
    assert serial["steps"].sum() == T and serial["episode_starts"].sum() == 2
    assert np.all(np.abs(serial["actions"]) <= 1.0)
    # the recorded pairs are the rollout: replaying the actions from the seeded reset gives
    # the recorded observations, step for step
    env = make_env(RANDOM)
    for ep, seed in enumerate(serial["seeds"]):
        rows = serial["episode"] == ep
        obs, _ = env.reset(seed=int(seed))
        for o, a in zip(serial["observations"][rows], serial["actions"][rows]):
            assert np.array_equal(np.asarray(obs, np.float32), o)
            obs, *_ = env.step(a)


def test_demos_cli_refuses_to_overwrite_and_bad_flags(tmp_path, capsys):
    from agents import demos
    out = tmp_path / "demos.npz"
    out.write_bytes(b"keep")
    with pytest.raises(SystemExit) as exc:
        demos.main(["--scene", RANDOM, "--episodes", "1", "--out", str(out)])
    assert exc.value.code == 2 and "exists: pass --force" in capsys.readouterr().err
    assert out.read_bytes() == b"keep"
    for flags, message in ((["--workers", "0"], "--workers: '0': expected an integer >= 1"),
                           (["--elites", "5", "--population", "2"], "--elites 5: expected at most"),
                           (["--episodes", "0"], "--episodes 0: expected a positive integer")):
        with pytest.raises(SystemExit) as exc:
            demos.main(["--out", str(tmp_path / "x.npz")] + flags)
        assert exc.value.code == 2 and message in capsys.readouterr().err


def test_evaluate_cli_rejects_zero_workers(capsys):
    from agents import evaluate
    with pytest.raises(SystemExit) as exc:
        evaluate.main(["--agent", "table3", "--workers", "0"])
    assert exc.value.code == 2
    assert "argument --workers: '0': expected an integer >= 1" in capsys.readouterr().err


def _short_jobs():
    """Five short runs of Case 1, each timed once: two cost keys of generalized-alpha
    (10 ms), two RK45 (20 us, viscosity off as in the sweep's RK45 study)."""
    case = bench.CASE["case1"]

    def job(label, overrides, t_end=0.01, drop=()):
        scene = bench.horizon(bench.variant(case, overrides, drop), t_end)
        return bench._Job(case, "test", label, scene, repeats=1)
    return [job("4 el dt 2e-3", bench.ga(4, 2e-3, 0.5)), job("2 el", bench.ga(2, 1e-3, 0.5)),
            job("4 el dt 1e-3", bench.ga(4, 1e-3, 0.5)),
            job("rk45 a", bench.rk45(2, 1e-3), 2e-5, ("viscosity",)),
            job("rk45 b", bench.rk45(2, 1e-4), 2e-5, ("viscosity",))]


def test_accuracy_chains_keep_each_cost_key_in_order():
    jobs = _short_jobs()
    assert bench._chains(jobs) == [[0, 2], [1], [3], [4]]
    # the plan holds every run of the sweep, once (labels unique per case)
    st = bench.QUICK
    per_case = (len(st.element_axis) * (2 + len(st.elements) * len(st.dts) * len(st.rhos))
                + 2 + 2 * len(st.form_elements)
                + 2 + len(st.rk_rtols) + len(st.rk_ga_dts) * len(st.rhos) + 1)
    assert bench.accuracy_jobs(st) == 2 * per_case
    for case in bench.CASES:
        labels = [j.label for j in bench.accuracy_plan(case, st)]
        assert len(labels) == len(set(labels)) == per_case


def test_bench_workers_apply_to_accuracy_only(capsys):
    from yarn_env.tools.cli import main
    assert main(["bench", "speed", "--workers", "2"]) == 2
    assert "only 'bench accuracy' runs on several workers" in capsys.readouterr().err


@pytest.mark.ray
def test_accuracy_runs_on_two_workers_equal_the_serial_ones(ray_local):
    jobs = _short_jobs()
    st = bench.QUICK
    serial = bench.run_jobs(jobs, st)
    par = bench.run_jobs(jobs, st, workers=2)
    for (a, skip_a), (b, skip_b) in zip(serial, par):
        assert skip_a == skip_b == "" and a.ok and b.ok
        assert (a.steps, a.rejected, a.newton_iterations) == (b.steps, b.rejected, b.newton_iterations)
        assert np.array_equal(a.q, b.q)                       # the same trajectories, bit for bit
        assert bench.trajectory_error(a, b) == 0.0


def test_agent_spec_makes_paths_absolute_but_keeps_agent_names(tmp_path, monkeypatch):
    from pathlib import Path

    from agents.parallel import AgentSpec
    (tmp_path / "planner").mkdir()             # a folder that shares an agent's name
    (tmp_path / "s.toml").write_text("")
    monkeypatch.chdir(tmp_path)
    spec = AgentSpec("planner", "s.toml").absolute()
    assert spec.agent == "planner" and spec.scene == str(tmp_path / "s.toml")
    assert Path(AgentSpec("run_dir_missing").absolute().agent) == Path("run_dir_missing")


@pytest.mark.ray
def test_evaluate_cli_with_workers_prints_the_serial_records(ray_local, capsys):
    import json

    from agents import evaluate
    args = ["--agent", "table3", "--scene", RANDOM, "--episodes", "2", "--seed", "7", "--json"]
    assert evaluate.main(args) == 0
    serial = json.loads(capsys.readouterr().out)
    assert evaluate.main(args + ["--workers", "2"]) == 0
    par = json.loads(capsys.readouterr().out)
    assert par["per_episode"] == serial["per_episode"] and par["episodes"] == 2


# ----------------------------------------------------------------------------
# an unreachable Ray address, the connection timeout
# ----------------------------------------------------------------------------

def test_an_unreachable_ray_address_fails_before_the_work(capsys, tmp_path):
    """``--ray-address 127.0.0.1:1`` (nothing listens there): one clean line within the
    connection timeout, before any run and with no output folder, instead of Ray's
    minutes of retries."""
    import time
    from yarn_env.errors import UsageError
    from yarn_env.parallel import check_reachable, parallel_map
    start = time.perf_counter()
    with pytest.raises(UsageError, match=r"--ray-address 127\.0\.0\.1:1: no Ray cluster answers"):
        check_reachable("127.0.0.1:1", timeout=5.0)
    with pytest.raises(UsageError):
        parallel_map(abs, [1, 2], workers=2, address="ray://127.0.0.1:1")
    check_reachable("auto")                      # left to Ray
    out = tmp_path / "bench"
    assert main(["bench", "accuracy", "--quick", "--ray-address", "127.0.0.1:1",
                 "--out", str(out)]) == 2
    assert "no Ray cluster answers there" in one_error_line(capsys) and not out.exists()
    assert time.perf_counter() - start < 20.0


def test_the_ray_connection_timeout_is_an_option(capsys, tmp_path):
    """``--ray-timeout S`` sets how long a cluster address may take to answer (default 30 s);
    a bad value is one error line naming the option."""
    from yarn_env import parallel
    try:
        out = tmp_path / "bench"
        assert main(["bench", "accuracy", "--quick", "--ray-address", "127.0.0.1:1",
                     "--ray-timeout", "1.5", "--out", str(out)]) == 2
        assert "within 1.5 s" in one_error_line(capsys) and not out.exists()
        with pytest.raises(SystemExit):
            main(["bench", "accuracy", "--ray-timeout", "0"])
        assert "--ray-timeout" in capsys.readouterr().err
        with pytest.raises(parallel.UsageError, match="timeout"):
            parallel.set_connect_timeout(-1.0)
    finally:
        parallel.set_connect_timeout(parallel.RAY_CONNECT_TIMEOUT)
