"""Winding the yarn onto a spinning bobbin (``scenes/winding.toml``, ``yarn_env/YarnWinding-v0``):
the measure against a helix laid by hand, the scripted baseline at the scene's mesh and
refined, the failures the task names, and the environment's interface."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import yarn_env  # noqa: F401  (registers the environments)
from yarn_env.errors import SceneError
from yarn_env.physics.model import build_model
from yarn_env.scene import load_scene, parse_scene
from yarn_env.tools.replay import replay_winding
from yarn_env.winding.env import WindingEnv
from yarn_env.winding.measure import WindingMeasure

R, r = 0.015, 0.00033


def helix_scene(turns=2.0, pitch=0.002, tail=0.1, n_el=32):
    """A yarn laid (unstretched) on a bobbin of radius 15 mm as a helix of ``turns`` turns
    and ``pitch`` [m] a turn from its start end, then straight along the helix's tangent."""
    rho = R + r
    a = np.linspace(0.0, 2 * math.pi * turns, 400)
    helix = np.column_stack([rho * np.cos(a), rho * np.sin(a), pitch * a / (2 * math.pi)])
    step = np.array([-rho * math.sin(a[-1]), rho * math.cos(a[-1]), pitch / (2 * math.pi)])
    step /= np.linalg.norm(step)
    pts = np.vstack([helix, helix[-1] + tail * step])
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return parse_scene({
        "yarn": {"length": length, "diameter": 2 * r, "linear_density": 3.242e-4, "E_L": 2.43e8,
                 "path": pts.tolist()},
        "model": {"element": "cable", "elements": n_el},
        "bodies": [{"name": "bobbin", "shape": "cylinder", "radius": R, "length": 0.1,
                    "center": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0]}],
        "run": {"t_end": 0.01, "report_times": [0.0, 0.01]}})


def test_the_measure_reads_a_laid_helix():
    """Two turns of pitch 2 mm laid by hand: 2 turns and the bit of the straight tail that
    stays within the lay tolerance (two yarn radii off the surface: arctan(s / rho) with
    ``s = sqrt(reach^2 - rho^2)``, 0.047 turns), 2 mm of advance, no tension (the path is
    laid at arc length: its interpolation strains it by less than 1e-3, 0.04 N)."""
    scene = helix_scene()
    model = build_model(scene)
    measure = WindingMeasure(model, scene.bodies[0], "start")
    w = measure(model.initial_state().q, 0.0)
    rho, reach = R + r, R + 3 * r
    tail = math.atan(math.sqrt(reach ** 2 - rho ** 2) / rho) / (2 * math.pi)
    assert w.turns == pytest.approx(2.0 + tail, abs=0.01)
    assert w.min_advance == pytest.approx(0.002, rel=0.02)
    assert w.within_length and w.tension < 0.1      # the laying's strain, below 1e-3
    # the check can fail: a helix that lies on itself
    flat = helix_scene(pitch=0.0)
    w0 = WindingMeasure(build_model(flat), flat.bodies[0], "start")(build_model(flat).q_init, 0.0)
    assert w0.min_advance < 1e-4


@pytest.mark.parametrize("overrides", [(), ("model.elements=32", "solver.dt=1e-3")])
def test_the_scripted_baseline_winds_one_and_a_half_turns(overrides):
    """``yarn-env replay winding --agent scripted``: 1.5 turns side by side, the tension far
    below the breaking force. Measured (seed 0) at 16 elements and dt 2e-3 s: 1.51 turns at
    0.76 s, 2.2 mm a turn, tension 0.53 N; at 32 elements and dt 1e-3 s: 0.75 s, 1.8 mm,
    0.54 N; at 64 and 5e-4 s: 0.75 s, 1.8 mm, 0.57 N."""
    res = replay_winding("winding", "scripted", overrides)
    assert res["success"] and res["reason"] == "success"
    assert res["turns"] >= 1.5
    assert 0.00066 <= res["min_advance_m"] < 0.003
    assert 0.4 < res["peak_tension_N"] < 0.8
    assert 0.70 <= res["t_end_s"] <= 0.80


def _play(env, action, first=None, seed=0):
    env.reset(seed=seed)
    k, info = 0, {}
    while True:
        a = first if (k == 0 and first is not None) else action
        _, _, term, trunc, info = env.step(np.asarray(a) / env.v_max)
        k += 1
        if term or trunc:
            return info, term


def test_without_a_lead_the_first_turn_lies_on_itself():
    """The baseline's feed and traverse without its first step's 6 mm lead: the lay point
    follows the gripper's height with a lag of 1.5 s, and the first turn lies on itself."""
    info, term = _play(WindingEnv(), (0.0, 0.1888, 0.004))
    assert term and info["reason"] == "crossing"
    assert info["min_advance"] < 0.00066


def test_a_gripper_that_stands_still_breaks_the_yarn():
    """The bobbin takes up 0.19 m/s against a still gripper: the yarn stretches until its
    tension reaches the breaking force (10 N here) and the episode ends there (at 0.27 s, at
    16 and at 32 elements)."""
    info, term = _play(WindingEnv(overrides=["yarn.breaking_force=10.0"]), (0.0, 0.0, 0.0))
    assert term and info["reason"] == "broke"
    assert info["peak_tension"] >= 10.0 and 0.2 < info["t"] < 0.35


def test_the_environment_passes_both_checkers():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check
    env = gym.make("yarn_env/YarnWinding-v0")
    gym_check(env.unwrapped, skip_render_check=True)
    sb3_check(WindingEnv(), warn=True)
    obs, info = env.reset(seed=3)
    assert obs.shape == (3 * 9 + 2,) and env.observation_space.contains(obs)
    assert {"turns", "min_advance", "tension", "peak_tension", "gripper_force"} <= set(info)


def test_the_vector_environment_equals_single_environments():
    """gymnasium's SyncVectorEnv of two winding environments, seeded: the same observations as
    the two played alone (randomized yarns: two different draws)."""
    vec = gym.vector.SyncVectorEnv([lambda: WindingEnv() for _ in range(2)])
    obs, _ = vec.reset(seed=[5, 6])
    singles = [WindingEnv() for _ in range(2)]
    ref = [e.reset(seed=s)[0] for e, s in zip(singles, (5, 6))]
    np.testing.assert_array_equal(obs, np.stack(ref))
    assert not np.array_equal(singles[0].scene.yarn.E_L, singles[1].scene.yarn.E_L)
    a = np.array([[0.0, 0.1888, 0.6]] * 2, dtype=np.float32)
    obs, *_ = vec.step(a)
    ref = [e.step(a[0])[0] for e in singles]
    np.testing.assert_array_equal(obs, np.stack(ref))


def test_a_bad_action_names_what_is_allowed():
    env = WindingEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(3,\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.0, np.nan, 0.0]))


@pytest.mark.parametrize("override, field", [
    ("winding.bobbin=\"spool\"", r"winding\.bobbin"),
    ("winding.turns=-1", r"winding\.turns"),
    ("winding.spacing=1", r"winding\.spacing"),
    ("ends.start=\"free\"", r"ends"),
])
def test_a_wrong_winding_scene_names_the_field(override, field):
    with pytest.raises(SceneError, match=field):
        load_scene("winding", [override])


def test_winding_needs_the_breaking_force():
    data = dict(load_scene("winding").raw)
    data["yarn"] = {k: v for k, v in data["yarn"].items() if k != "breaking_force"}
    data.pop("random")
    with pytest.raises(SceneError, match=r"yarn\.breaking_force"):
        parse_scene(data)
