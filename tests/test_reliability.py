"""Reliability: output paths checked before any work, user mistakes as one line on
stderr (exit 2), seeds, and values checked at load time rather than when used."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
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
    (["--agent", "nosuch"],
     "unknown agent 'nosuch': expected one of ['table3', 'table3_late', 'table3_pullback', 'scene', 'trained']"),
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


# ----------------------------------------------------------------------------
# the gripper ramp rule, also for the first phase
# ----------------------------------------------------------------------------

def _gripper_displacement(overrides):
    import numpy as np

    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.simulate import simulate
    scene = load_scene(PIECING, overrides)
    model = build_model(scene)
    traj = simulate(scene, model=model, record=True)
    return scene, traj.q[-1][model.drive] - model.q0[model.drive]


@pytest.mark.parametrize("schedule, ramp, expected", [
    # docs/model.md's rule: the end of each phase is where the sharp schedule is, less the first
    # phase's lag v1 ramp / 2. Sharp: 1 m/s for 10 ms = 10 mm; lag 1 * 0.01 / 2 = 5 mm.
    ("[{velocity=[1,0,0],duration=0.01},{velocity=[0,0,0],duration=0.04}]", 0.01, [0.005, 0, 0]),
    # phases longer than 1.5 ramps (no overlap): 10 mm + 20 mm - 2.5 mm
    ("[{velocity=[1,0,0],duration=0.01},{velocity=[2,0,0],duration=0.01},"
     "{velocity=[0,0,0],duration=0.01}]", 0.005, [0.0275, 0, 0]),
])
def test_ramped_gripper_ends_where_the_rule_says(schedule, ramp, expected):
    import numpy as np
    total = 0.05 if "0.04" in schedule else 0.03
    _, d = _gripper_displacement([f"gripper.ramp={ramp}", f"gripper.schedule={schedule}",
                                  f"run.t_end={total}", f"run.report_times=[{total}]"])
    assert np.allclose(d, expected, rtol=0.0, atol=1e-12)


def test_ramped_velocity_is_the_sharp_one_averaged_over_the_ramp():
    """Overlapping ramps add: the velocity is the sharp schedule's, averaged over a
    window of ``ramp`` seconds (shifted by ``ramp / 2`` for the first change)."""
    import numpy as np

    from yarn_env.scene import load_scene
    scene = load_scene(PIECING, ["gripper.ramp=0.01", "gripper.schedule=[{velocity=[1,0,0],"
                                 "duration=0.01},{velocity=[0,0,0],duration=0.04}]"])
    cmds = scene.gripper.commands()
    # piecewise constant accelerations: 100 m/s^2 on [0, 5 ms], 0 on [5, 10 ms], -100 on [10, 15 ms]
    assert [round(t, 12) for t, _, _ in cmds][:3] == [0.0, 0.005, 0.01]
    assert [float(v[0]) for _, v, _ in cmds][:3] == pytest.approx([0.5, 0.5, 0.0], abs=1e-12)


def test_run_commands_gives_each_command_at_its_time():
    """The run loop (``simulate.run_commands``, which ``drive_to`` and
    ``scenes/place_hook.py`` use) stops at every command time, stop and ``t_end``, and
    gives each command there: the gripper moves 1 m/s x 10 ms along x, then 2 m/s x 10 ms
    along y, then stands; a command at ``t_end`` is not given."""
    import numpy as np

    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    from yarn_env.simulate import run_commands
    from yarn_env.solvers import make_integrator
    scene = load_scene(PIECING)
    model, integ = build_model(scene), make_integrator(scene.solver)
    state = model.initial_state()
    integ.prepare(model, state)
    commands = [(0.0, (1.0, 0.0, 0.0), 0.0), (0.01, (0.0, 2.0, 0.0), 0.0),
                (0.02, (0.0, 0.0, 0.0), 0.0), (0.025, (5.0, 0.0, 0.0), 0.0)]
    events = []
    run_commands(model, integ, state, commands, 0.025, on_event=lambda s: events.append(s.t),
                 stops=[0.005])
    assert events == [0.005, 0.01, 0.02, 0.025]
    d = state.q[model.drive] - model.q0[model.drive]
    assert np.allclose(d, [0.01, 0.02, 0.0], rtol=0.0, atol=1e-12)
    assert np.all(state.v[model.drive] == 0.0)


# ----------------------------------------------------------------------------
# [random] ranges checked at load, hook pose bounded, rewards finite
# ----------------------------------------------------------------------------

def _scene_with_random(tmp_path, table: str) -> Path:
    path = tmp_path / "random.toml"
    path.write_text(Path(PIECING).read_text() + "\n[random]\n" + table + "\n")
    return path


@pytest.mark.parametrize("table, field", [
    ('"yarn.diameter" = { low = 0.0006, high = 0.05 }', "random.yarn.diameter"),
    ('"yarn.E_L" = { low = 1e2, high = 2e8 }', "random.yarn.E_L"),
    ('"hook.position" = { low = [0.16, -0.05, 0.12], high = [0.16, -0.05, 1e3] }',
     "random.hook.position"),
    ('"hook.gap" = { low = 0.003, high = 0.009 }', "random.hook.gap"),
])
def test_random_range_ends_are_checked_at_load(tmp_path, table, field):
    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError) as info:
        YarnPiecingEnv(scene=_scene_with_random(tmp_path, table))
    assert info.value.field == field


def test_valid_random_ranges_still_load(tmp_path):
    from yarn_env.piecing.env import YarnPiecingEnv
    env = YarnPiecingEnv(scene=_scene_with_random(
        tmp_path, '"yarn.diameter" = { low = 0.0006, high = 0.0007 }\n'
                  '"hook.position" = { low = [0.155, -0.06, 0.12], high = [0.165, -0.05, 0.13] }'))
    env.reset(seed=0)
    assert 0.0006 <= env.scene.yarn.diameter <= 0.0007


def test_hook_position_is_bounded_like_the_yarn_start():
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the env)
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match=r"hook\.position.*100"):
        gym.make("yarn_env/YarnPiecing-v0", overrides=["hook.position=[1e160,0,0]"])


def test_a_non_finite_reward_ends_the_episode_instead_of_being_returned(monkeypatch):
    import math

    import numpy as np

    from yarn_env.piecing.env import YarnPiecingEnv
    env = YarnPiecingEnv()
    env.reset(seed=0)
    real = env.task.reward_terms

    def nan_terms(status, action):
        terms = real(status, action)
        terms["progress"] = float("nan")
        return terms

    monkeypatch.setattr(env.task, "reward_terms", nan_terms)
    obs, reward, terminated, truncated, info = env.step(np.zeros(3))
    assert math.isfinite(reward) and np.all(np.isfinite(obs))
    assert truncated and not terminated
    assert info["reason"].startswith("non_finite: ") and "progress" in info["reason"]
    assert all(math.isfinite(v) for v in info["reward_terms"].values())


# ----------------------------------------------------------------------------
# smaller scene checks
# ----------------------------------------------------------------------------

def test_millimetre_hint_only_for_values_that_could_be_millimetres():
    from yarn_env.errors import SceneError
    from yarn_env.scene import load_scene
    with pytest.raises(SceneError) as info:
        load_scene(DROP, ["yarn.length=1e21"])
    assert "millimetres" not in str(info.value) and "(0, 20] m" in str(info.value)
    with pytest.raises(SceneError, match="millimetres"):
        load_scene(DROP, ["yarn.length=320"])


@pytest.mark.parametrize("override, field", [
    ("name.x=1", "name"), ("description.a.b=2", "description"),
    ("yarn.length.mm=320", "yarn.length"),
])
def test_set_into_a_value_that_is_not_a_table(override, field):
    from yarn_env.errors import SceneError
    from yarn_env.scene import load_scene
    with pytest.raises(SceneError) as info:
        load_scene(DROP, [override])
    assert info.value.field == field and "not a table" in str(info.value)


def test_name_must_be_a_string():
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match="name = 3: expected a string"):
        _load_with_top(DROP, "name", 3)


def _load_with_top(path, key, value):
    import tomllib

    from yarn_env.scene import parse_scene
    data = tomllib.loads(Path(path).read_text())
    data[key] = value
    return parse_scene(data)


@pytest.mark.parametrize("overrides, field", [
    (["env.success_min_time=0.5"], "env.success_min_time"),
    (["env.max_episode_time=true"], "env.max_episode_time"),
])
def test_env_times_are_checked(overrides, field):
    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError) as info:
        YarnPiecingEnv(overrides=overrides)
    assert info.value.field == field


def test_env_max_episode_time_argument_is_a_number():
    from yarn_env.piecing.env import YarnPiecingEnv
    with pytest.raises(ValueError, match="max_episode_time = True"):
        YarnPiecingEnv(max_episode_time=True)
    with pytest.raises(ValueError, match="success_min_time"):
        YarnPiecingEnv(max_episode_time=0.05, overrides=["env.success_min_time=0.1"])


@pytest.mark.parametrize("ends, message", [
    (("free", "free"), "no support"),
    (("pinned", "free"), "clamped"),
])
def test_static_failures_name_the_missing_support(capsys, ends, message):
    cantilever = str(ROOT / "scenes" / "cantilever.toml")
    assert main(["static", cantilever, "--set", f'ends.start="{ends[0]}"',
                 "--set", f'ends.end="{ends[1]}"', "--set", "static.max_cuts=2"]) == 2
    assert message in one_error_line(capsys)


def test_scene_comments_cite_only_files_that_exist():
    import re
    for scene in (ROOT / "scenes").glob("*.toml"):
        for name in re.findall(r"\b([A-Za-z_/]+\.md)\b", scene.read_text()):
            assert (ROOT / name).exists(), f"{scene.name} cites {name}"


# ----------------------------------------------------------------------------
# where the model stops being valid (yarn_env.validity)
# ----------------------------------------------------------------------------

PULL = ["--set", 'ends.start="pinned"', "--set", "gripper.schedule=[{velocity=[50,0,0],duration=0.01}]"]
BEAM = ["--set", 'model.element="beam"']   # the paper's element (the cable's Newton fails on the whip)
WHIP = BEAM + ["--set", "gripper.schedule=[{velocity=[0,50,0],duration=0.01},{velocity=[0,-50,0],duration=0.01}]",
        "--set", "run.t_end=0.05", "--set", "run.report_times=[0.05]"]


def test_a_pull_to_twice_the_length_is_a_typed_error(capsys):
    """A pinned far end pulled at 50 m/s for 10 ms: 0.5 m on a 0.32 m yarn."""
    from yarn_env.validity import STRAIN_LIMIT
    assert main(["simulate", PIECING] + PULL) == 2
    line = one_error_line(capsys)
    assert line.startswith("outside the yarn model's validity: axial strain")
    assert f"(limit {STRAIN_LIMIT:g})" in line


def test_an_unresolved_whip_is_reported_in_the_json(capsys):
    import json
    assert main(["simulate", PIECING, "--json"] + WHIP) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert any("does not resolve" in w for w in result["warnings"])
    assert result["validity"]["max_step_turn"] > 0.5       # measured 1.49 at dt 1e-3
    assert captured.err.count("yarn-env: warning: ") == len(result["warnings"])


@pytest.mark.parametrize("element", ["cable", "beam"])
def test_the_paper_scene_is_within_the_bounds(capsys, element):
    import json

    from yarn_env.validity import STRAIN_WARN, TURN_WARN
    assert main(["simulate", PIECING, "--json", "--set", f'model.element="{element}"']) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["warnings"] == []
    # Case 2: the chords stretch by 1e-4 (cable) / 1.8e-4 (beam), the nodes' slopes turn by
    # 0.033 / 0.043 rad per 1 ms step at most
    assert result["validity"]["max_strain"] < 0.1 * STRAIN_WARN
    assert result["validity"]["max_step_turn"] < 0.2 * TURN_WARN


def test_the_env_reports_validity_in_info_and_stops_beyond_the_limit():
    import numpy as np

    from yarn_env.piecing.env import YarnPiecingEnv
    env = YarnPiecingEnv(overrides=["gripper.v_max=50", 'model.element="beam"'])
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 1.0, 0.0]))
    _, _, _, _, info = env.step(np.array([0.0, -1.0, 0.0]))
    assert any("does not resolve" in w for w in info["warnings"])

    env = YarnPiecingEnv(overrides=["gripper.v_max=50", 'ends.start="pinned"'])
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0, 0.0]))
    assert truncated and not terminated and reward == 0.0
    assert info["reason"].startswith("model_invalid: outside the yarn model's validity")

    env = YarnPiecingEnv()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 0.3, 0.3]))
    assert info["warnings"] == []


# ----------------------------------------------------------------------------
# RK45: the explicit step estimated before the run, memory flat
# ----------------------------------------------------------------------------

def _rk45_case1(extra=()):
    from yarn_env.solvers import make_integrator
    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    scene = load_scene(DROP, ['solver.integrator="rk45"', "model.elements=2", 'model.element="beam"']
                       + list(extra))
    model = build_model(scene)
    state = model.initial_state()
    integ = make_integrator(scene.solver)
    integ.prepare(model, state)
    return model, state, integ


@pytest.mark.parametrize("extra, horizon", [
    (["effects.viscosity.eta=0"], 5e-4),   # elastic section modes: about 1e-6 s
    (["model.elements=8"], 2e-8),         # Case 1's continuum viscosity: about 1e-10 s
])
def test_rk45_step_estimate_bounds_the_step_it_takes(extra, horizon):
    """The step controller of a stiff explicit run hovers near the stability limit
    ``3.3 / |lambda|_max``: the mean step is within a factor 2.5 below to 1.5 above
    (measured: 0.41 without viscosity, where the tolerance also limits; 1.23 with it)."""
    from yarn_env.solvers.rk45 import explicit_step_estimate
    model, state, integ = _rk45_case1(extra)
    h_est, lam = explicit_step_estimate(model, state)
    integ.advance(model, state, horizon)
    mean = horizon / integ.steps
    assert h_est / 2.5 < mean <= 1.5 * h_est, (mean, h_est)


def test_rk45_refuses_a_run_that_would_take_absurdly_long(capsys):
    """The issue's command: Case 1 (continuum viscosity) for 1 ms."""
    import time
    start = time.perf_counter()
    assert main(["simulate", DROP, "--set", 'solver.integrator="rk45"', "--set", "run.t_end=0.001",
                 "--set", "run.report_times=[0.001]"]) == 2
    assert time.perf_counter() - start < 30
    line = one_error_line(capsys)
    assert line.startswith("rk45: the stiffest mode of this model")
    assert "generalized-alpha" in line and "steps" in line


def test_rk45_keeps_only_the_state_it_reports():
    import tracemalloc
    model, state, integ = _rk45_case1(["effects.viscosity.eta=0"])
    integ.advance(model, state, 1e-5)          # warm-up: imports and first-call caches
    steps0 = integ.steps
    tracemalloc.start()
    integ.advance(model, state, 1e-3)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    steps = integ.steps - steps0
    kept_by_solve_ivp = steps * (2 * model.free.size + 1) * 8   # every step's y and t
    assert steps > 500 and peak < 0.25 * kept_by_solve_ivp, (peak, kept_by_solve_ivp)


def test_the_out_of_plane_case_is_stopped_as_outside_the_model():
    """The issue's planar case (E_L = 1e4 Pa, g = 1000 m/s^2, no viscosity): the
    weight is 30 EA, the element at the gripper stretches by more than 100 % by
    13 ms (beam; cable 12 ms), and the out-of-plane section mode of the beam that grows
    from there (at a rate that does not depend on dt: docs/robustness.md) is past the
    model's validity."""
    from yarn_env.errors import ValidityError
    from yarn_env.scene import load_scene
    from yarn_env.simulate import simulate
    scene = load_scene(DROP, ['model.element="beam"', "yarn.E_L=1e4", "effects.gravity.g=[0,0,-1000]",
                              "effects.viscosity.eta=0", "run.t_end=0.05", "run.report_times=[0.05]"])
    with pytest.raises(ValidityError) as info:
        simulate(scene, record=False)
    assert 0.01 < info.value.t < 0.02 and info.value.value > 1.0


@pytest.mark.parametrize("argv", [
    ["simulate", "{long}.toml"],
    ["static", "{long}.toml"],
    ["simulate", DROP, "--out", "{long}.npz"] + CHEAP,
    ["replay", PIECING, "--agent", "table3", "--gif", "{long}.gif"],
    ["plot", DROP, "--out", "{long}.png"],
    ["bench", "speed", "--quick", "--out", "{long}"],
])
def test_a_file_name_too_long_is_one_clean_line(capsys, tmp_path, argv):
    """A 300-character file name (the scene, --out, --gif, bench --out): one line naming
    the length and the limit, exit 2, no traceback."""
    long = str(tmp_path / ("a" * 300))
    assert main([a.format(long=long) for a in argv]) == 2
    assert "the file name is too long (30" in one_error_line(capsys)


def test_malformed_policy_folders_name_the_file_and_what_is_missing(tmp_path):
    """A policy.npz without its arrays, a config.json that is a list: one clean error each."""
    import json as _json
    import shutil
    import numpy as np
    from yarn_env.errors import YarnEnvError
    from yarn_env.policy import load_policy, shipped_dir
    if not (shipped_dir() / "policy.npz").is_file():
        pytest.skip("no trained agent shipped")
    bad = tmp_path / "bad"
    bad.mkdir()
    np.savez(bad / "policy.npz", format=np.array(1))
    with pytest.raises(YarnEnvError, match=r"policy\.npz: no n_layers, activations"):
        load_policy(bad)
    listed = tmp_path / "listed"
    shutil.copytree(shipped_dir(), listed)
    (listed / "config.json").write_text(_json.dumps([1, 2]))
    with pytest.raises(YarnEnvError, match=r"config\.json: a JSON list: expected an object"):
        load_policy(listed)
    layers = tmp_path / "layers"
    shutil.copytree(shipped_dir(), layers)
    with np.load(layers / "policy.npz") as data:
        arrays = {k: data[k] for k in data.files if k != "W1"}
    np.savez(layers / "policy.npz", **arrays)
    with pytest.raises(YarnEnvError, match=r"policy\.npz: no W1"):
        load_policy(layers)


def test_simulate_out_refuses_a_recording_that_would_not_fit(capsys, tmp_path):
    """``run.t_end = 1e4`` s with ``--out``: about 3 GiB of states, refused before it runs,
    naming the size; nothing written."""
    out = tmp_path / "long.npz"
    assert main(["simulate", DROP, "--out", str(out), "--set", "run.t_end=1e4",
                 "--set", "run.report_times=[1e4]"]) == 2
    line = one_error_line(capsys)
    assert "GiB: expected at most 2 GiB" in line and "run.t_end = 10000 s" in line
    assert not out.exists()


def test_messages_name_the_flag_the_user_gave(capsys, tmp_path):
    """``plan --start trained`` on another mesh says ``--start``, an existing ``--gif`` says
    ``--gif``, and a failed static solve has no time and step."""
    from yarn_env.policy import shipped_dir
    if (shipped_dir() / "policy.npz").is_file():
        assert main(["plan", "piecing_random", "--start", "trained", "--set", "model.elements=16",
                     "--iterations", "0", "--check-draws", "0"]) == 2
        assert one_error_line(capsys).startswith("--start trained: the policy observes")
    gif = tmp_path / "there.gif"
    gif.write_bytes(b"GIF89a")
    assert main(["replay", PIECING, "--agent", "table3", "--gif", str(gif)]) == 2
    assert one_error_line(capsys).startswith(f"--gif {gif}: the file exists")
    assert gif.read_bytes() == b"GIF89a"
    assert main(["static", str(ROOT / "scenes" / "cantilever.toml"), "--set",
                 "static.max_iter=1"]) == 2
    line = one_error_line(capsys)
    assert "static Newton failed" in line and "t = 0 s" not in line and "load steps" in line


@pytest.mark.parametrize("action", [[1 + 2j, 0, 0], np.array([0.5j, 0, 0]), [None, 0.0, 0.0]])
def test_a_complex_or_missing_action_component_is_refused(action):
    """Not a warning and a dropped imaginary part, nor "contains NaN" for a None: the dtype,
    and nothing stepped."""
    import gymnasium as gym
    env = gym.make("yarn_env/YarnPiecing-v0").unwrapped
    env.reset(seed=0)
    t = env.state.t
    with pytest.raises(ValueError, match=r"of dtype (complex128|object): expected 3 real numbers"):
        env.step(action)
    assert env.state.t == t
    env.close()


def test_one_override_as_a_string_is_one_override():
    """``overrides="model.elements=4"`` is that override, not its characters."""
    from yarn_env.scene import load_scene
    assert load_scene("paper_drop", "model.elements=4").model.elements == 4
    assert load_scene("paper_drop", ["model.elements=4"]).model.elements == 4


def test_the_numpy_policy_refuses_a_nan_observation():
    from yarn_env.policy import load_policy, shipped_dir
    if not (shipped_dir() / "policy.npz").is_file():
        pytest.skip("no trained agent shipped")
    policy = load_policy()
    obs = np.zeros(policy.obs_dim)
    assert np.all(np.isfinite(policy.predict(obs)[0]))
    obs[2] = np.nan
    with pytest.raises(ValueError, match=r"non-finite entries \(at \[\[2\]\]\)"):
        policy.predict(obs)


@pytest.mark.parametrize("command", ["simulate", "static"])
@pytest.mark.parametrize("override, field", [('hook.type="donut"', "hook.type"),
                                             ("env.control_dt=-1", "env.control_dt")])
def test_every_section_is_validated_whichever_command_reads_the_scene(capsys, command, override,
                                                                      field):
    assert main([command, PIECING, "--set", override] + CHEAP) == 2
    assert one_error_line(capsys).startswith(field)


@pytest.mark.parametrize("seed", [-1, 1.5, "3"])
def test_the_sb3_adapter_refuses_a_bad_seed_when_given(seed):
    from agents.vec import piecing_vec_env
    venv = piecing_vec_env("paper_piecing", n_envs=1)
    with pytest.raises(ValueError, match=r"seed = .*: expected None or an integer >= 0"):
        venv.seed(seed)
    assert venv.seed(3) == [3]
    venv.close()


@pytest.mark.parametrize("position, message", [
    ("[0.16, 0.0, 0.004]", "touches the hook's eye at t = 0"),
    ("[0.16, 0.0, 0.0]", "already threads the eye at t = 0"),
])
def test_a_yarn_that_starts_in_contact_or_threaded_is_refused_at_reset(position, message):
    """A degenerate set-up, not an episode that reports a contact at t = 0 or succeeds on its
    first step."""
    import gymnasium as gym
    from yarn_env.errors import SceneError
    env = gym.make("yarn_env/YarnPiecing-v0", overrides=(
        f"hook.position={position}", "hook.normal=[1.0, 0.0, 0.0]",
        "hook.arm_direction=[0.0, 0.0, 1.0]")).unwrapped
    with pytest.raises(SceneError, match=message) as err:
        env.reset(seed=0)
    assert err.value.field == "hook.position"
    env.close()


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
