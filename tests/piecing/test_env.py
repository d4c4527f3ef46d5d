"""The Gymnasium environment: checkers, determinism, reward terms, spaces, documented edge cases."""
from __future__ import annotations

import warnings

import gymnasium as gym
import gymnasium.utils.env_checker
import numpy as np
import pytest

from agents import SCHEDULES, ScheduleAgent, get_agent
from yarn_env.piecing.env import DEFAULT_SCENE, YarnPiecingEnv
from yarn_env.envs_registration import ENV_ID, register_envs
from yarn_env.errors import BlowUpError, SceneError
from yarn_env.scene import load_scene
from yarn_env.piecing.task import TERM_NAMES

register_envs()  # until yarn_env/__init__.py does it

#: for tests that do not need Table 3 fidelity: random actions jump the gripper
#: velocity by up to 10 m/s, which a 10 ms ramp makes far cheaper to integrate
SMOOTH = ("gripper.ramp=0.01",)


@pytest.fixture(scope="module")
def env():
    e = YarnPiecingEnv(overrides=SMOOTH)
    yield e
    e.close()


def rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(obs)
        if terminated or truncated:
            break
    return out


# --------------------------------------------------------------------------
# checkers
# --------------------------------------------------------------------------

def test_gymnasium_check_env_passes_without_warnings():
    e = gym.make(ENV_ID, overrides=SMOOTH)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.utils.env_checker.check_env(e.unwrapped)  # renders via spec.make(render_mode=...)
    e.close()


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env
    e = YarnPiecingEnv(observe_velocities=True, overrides=SMOOTH)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(e, warn=True)
    e.close()


def test_make_and_registration():
    register_envs()  # idempotent
    e = gym.make(ENV_ID, observe_velocities=True, max_episode_time=0.05)
    assert isinstance(e.unwrapped, YarnPiecingEnv)
    n = e.unwrapped.model.n_nodes
    assert e.observation_space.shape == (6 * n,)
    assert e.unwrapped.max_episode_time == 0.05
    e.close()
    assert DEFAULT_SCENE.is_file()


# --------------------------------------------------------------------------
# determinism, spaces, reward
# --------------------------------------------------------------------------

def test_seeded_rollouts_are_identical_bit_for_bit(env):
    space = gym.spaces.Box(-1, 1, (3,), np.float32, seed=7)
    actions = [space.sample() for _ in range(4)]
    a = rollout(env, actions, seed=3)
    b = rollout(env, actions, seed=3)
    other = YarnPiecingEnv(overrides=SMOOTH)
    c = rollout(other, actions, seed=3)
    assert len(a) == len(b) == len(c) > 1
    for x, y, z in zip(a, b, c):
        assert x.dtype == np.float32
        assert x.tobytes() == y.tobytes() == z.tobytes()


def test_reward_terms_sum_exactly_and_observations_stay_in_space(env):
    agent = get_agent("table3", env.control_dt, env.v_max)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["is_success"] is False
    for _ in range(6):
        action, _ = agent.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(obs)
        assert tuple(info["reward_terms"]) == TERM_NAMES
        assert sum(info["reward_terms"].values()) == reward  # exactly
        assert isinstance(reward, float)
        assert not (terminated or truncated)
    assert info["t"] == pytest.approx(0.06, abs=1e-12)
    # phase 1 of Table 3 lifts the gripper at (0, 1.5, 1.5) m/s after a ramp from rest
    grip = obs.reshape(-1, 3)[-1]
    lift = 1.5 * (0.06 - 0.5 * env.ramp)
    np.testing.assert_allclose(grip, [0.32, lift, lift], atol=1e-6)


def test_observation_velocities_are_bounded_and_documented():
    e = YarnPiecingEnv(observe_velocities=True)
    obs, _ = e.reset(seed=0)
    n = e.model.n_nodes
    assert obs.shape == (6 * n,)
    assert np.all(e.observation_space.high[3 * n:] == 50.0)
    obs, *_ = e.step(np.array([0.0, 1.0, 0.0], np.float32))
    assert e.observation_space.contains(obs)
    np.testing.assert_allclose(obs[-3:], [0.0, 5.0, 0.0], atol=1e-5)  # the gripper's velocity
    e.close()


def test_observation_defaults_are_unchanged():
    e = gym.make(ENV_ID)
    base = e.unwrapped
    n = base.model.n_nodes
    assert (base.observe_hook, base.observe_time, base.observe_velocities) == (False, False, False)
    assert e.observation_space.shape == (3 * n,)
    grip0 = base.model.q0[base.model.drive]
    half = 1.5 * base.scene.yarn.length + base.v_max * base.max_episode_time
    np.testing.assert_array_equal(e.observation_space.low, np.tile(grip0 - half, n).astype(np.float32))
    np.testing.assert_array_equal(e.observation_space.high, np.tile(grip0 + half, n).astype(np.float32))
    e.close()


def test_observe_hook_and_time_shapes_bounds_and_values():
    """The hook block is the episode's drawn eye pose; time is t / max_episode_time."""
    plain = YarnPiecingEnv(scene="scenes/piecing_random.toml", overrides=SMOOTH, max_episode_time=0.025)
    e = gym.make(ENV_ID, scene="scenes/piecing_random.toml", overrides=SMOOTH, max_episode_time=0.025,
                 observe_hook=True, observe_time=True)
    base = e.unwrapped
    n = base.model.n_nodes
    space = e.observation_space
    assert space.shape == (3 * n + 7,) and space.dtype == np.float32
    np.testing.assert_array_equal(space.low[: 3 * n], plain.observation_space.low)
    np.testing.assert_array_equal(space.high[: 3 * n], plain.observation_space.high)
    # the eye centre's bounds are the position box of the nodes
    np.testing.assert_array_equal(space.low[3 * n: 3 * n + 3], plain.observation_space.low[:3])
    np.testing.assert_array_equal(space.high[3 * n: 3 * n + 3], plain.observation_space.high[:3])
    np.testing.assert_array_equal(space.low[3 * n + 3: 3 * n + 6], -1.0)
    np.testing.assert_array_equal(space.high[3 * n + 3: 3 * n + 6], 1.0)
    assert space.low[-1] == 0.0 and space.high[-1] == pytest.approx(1.0 + 0.01 / 0.025)
    centres = []
    for seed in (0, 1):
        obs, _ = e.reset(seed=seed)
        ref, _ = plain.reset(seed=seed)
        eye = base.hook.eye
        assert obs.tobytes()[: 12 * n] == ref.tobytes()  # the existing entries come first, unchanged
        np.testing.assert_array_equal(obs[3 * n: 3 * n + 3], eye.centre.astype(np.float32))
        np.testing.assert_array_equal(obs[3 * n + 3: 3 * n + 6], eye.normal.astype(np.float32))
        np.testing.assert_allclose(np.linalg.norm(obs[3 * n + 3: 3 * n + 6]), 1.0, rtol=1e-6)
        np.testing.assert_allclose(eye.centre, base.scene.raw["hook"]["position"], atol=1e-12)
        assert obs[-1] == 0.0 and space.contains(obs)
        centres.append(obs[3 * n: 3 * n + 3].copy())
        times = []
        done = False
        while not done:
            obs, _, term, trunc, _ = e.step(np.zeros(3, np.float32))
            done = term or trunc
            assert space.contains(obs)
            np.testing.assert_array_equal(obs[3 * n: 3 * n + 3], centres[-1])  # constant in an episode
            times.append(float(obs[-1]))
        # 0.025 s is not a whole number of 0.01 s steps: the last step ends at 0.03 s, past 1
        np.testing.assert_allclose(times, [0.4, 0.8, 1.2], rtol=1e-6)
    assert not np.array_equal(centres[0], centres[1])  # [random] moved the hook
    e.close()
    plain.close()


def test_observe_options_combine_in_documented_order():
    e = YarnPiecingEnv(observe_velocities=True, observe_time=True, observe_hook=True, overrides=SMOOTH)
    n = e.model.n_nodes
    obs, _ = e.reset(seed=0)
    assert obs.shape == e.observation_space.shape == (6 * n + 7,)
    obs, *_ = e.step(np.array([0.0, 1.0, 0.0], np.float32))
    np.testing.assert_allclose(obs[6 * n - 3: 6 * n], [0.0, 5.0, 0.0], atol=1e-5)  # gripper velocity
    np.testing.assert_array_equal(obs[6 * n: 6 * n + 3], e.hook.eye.centre.astype(np.float32))
    np.testing.assert_array_equal(obs[6 * n + 3: 6 * n + 6], e.hook.eye.normal.astype(np.float32))
    assert obs[-1] == pytest.approx(0.01 / e.max_episode_time)
    assert e.observation_space.contains(obs)
    e.close()


def test_sb3_check_env_passes_with_hook_and_time_observations():
    from stable_baselines3.common.env_checker import check_env
    e = YarnPiecingEnv(observe_hook=True, observe_time=True, overrides=SMOOTH)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(e, warn=True)
    e.close()


# --------------------------------------------------------------------------
# documented edge cases
# --------------------------------------------------------------------------

def test_nan_action_raises(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.0, np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(4, np.float32))


def test_out_of_bound_actions_are_clipped(env):
    a = rollout(env, [np.array([3.0, -7.0, np.inf])], seed=0)
    b = rollout(env, [np.array([1.0, -1.0, 1.0], np.float32)], seed=0)
    assert a[-1].tobytes() == b[-1].tobytes()


def test_time_limit_truncates():
    e = YarnPiecingEnv(max_episode_time=0.02)
    e.reset(seed=0)
    _, _, term, trunc, info = e.step(np.zeros(3, np.float32))
    assert not term and not trunc
    _, _, term, trunc, info = e.step(np.zeros(3, np.float32))
    assert not term and trunc and info["reason"] == "time_limit"
    with pytest.raises(RuntimeError, match="reset"):
        e.step(np.zeros(3, np.float32))
    e.close()


def test_blow_up_truncates_with_the_last_good_observation(env, monkeypatch):
    obs0, _ = env.reset(seed=0)
    obs1, *_ = env.step(np.zeros(3, np.float32))

    def explode(model, state, t_target, on_step=None, record=None):
        raise BlowUpError("node speed [m/s]", 1e5, state.t, 3)

    monkeypatch.setattr(env.integrator, "advance", explode)
    obs2, reward, term, trunc, info = env.step(np.zeros(3, np.float32))
    assert trunc and not term and reward == 0.0
    assert info["reason"].startswith("blow_up: numerical blow-up: node speed")
    assert obs2.tobytes() == obs1.tobytes()
    assert sum(info["reward_terms"].values()) == reward
    monkeypatch.undo()
    env.reset(seed=0)


def test_contact_terminates_at_the_sub_step():
    """A hook moved onto the yarn's phase-1 path: touched, terminated, penalized."""
    over = ["hook.position=[0.28, 0.02, 0.02]"]
    e = YarnPiecingEnv(overrides=over)
    obs, _ = e.reset(seed=0)
    for _ in range(10):
        obs, reward, term, trunc, info = e.step(np.array([0.0, 0.3, 0.3], np.float32))
        if term or trunc:
            break
    assert term and not trunc and not info["is_success"]
    assert info["reason"].startswith("contact: ")
    part, t = info["contact"]["part"], info["contact"]["t"]
    assert part in ("eye", "arm") and info["min_clearance"][part] == 0.0
    assert info["t"] == t and t < 0.1
    assert info["reward_terms"]["contact"] == -e.task.weights.contact
    e.close()


def test_scene_without_hook_is_refused():
    scene = load_scene(DEFAULT_SCENE)
    data = {k: v for k, v in scene.raw.items() if k != "hook"}
    from yarn_env.scene import parse_scene
    with pytest.raises(SceneError, match="hook"):
        YarnPiecingEnv(scene=parse_scene(data))
    with pytest.raises(SceneError, match="hook.gap"):
        YarnPiecingEnv(overrides=["hook.gap=0.02"])
    with pytest.raises(SceneError, match="env.control_dt"):
        YarnPiecingEnv(overrides=["env.control_dt=-1"])
    with pytest.raises(SceneError, match="env.contrl_dt.*did you mean"):
        YarnPiecingEnv(overrides=["env.contrl_dt=0.01"])


# --------------------------------------------------------------------------
# rendering
# --------------------------------------------------------------------------

def test_rgb_array_and_gif(tmp_path):
    from yarn_env.piecing.render import rollout_frames, write_gif
    e = YarnPiecingEnv(render_mode="rgb_array", max_episode_time=0.02)
    agent = get_agent("table3", e.control_dt, e.v_max)
    frames = rollout_frames(e, agent)
    assert len(frames) == 3
    assert all(f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3 for f in frames)
    assert frames[0].shape == frames[-1].shape
    assert not np.array_equal(frames[0], frames[-1])  # the yarn moved
    path = write_gif(frames, tmp_path / "rollout.gif", fps=10)
    import imageio.v3 as iio
    assert iio.imread(path).shape[0] == 3
    e.close()


# --------------------------------------------------------------------------
# scripted agents
# --------------------------------------------------------------------------

def test_schedule_agent_plays_table3():
    agent = get_agent("table3", control_dt=0.01, v_max=5.0)
    assert agent.n_steps == 18
    obs = np.zeros(27, np.float32)
    acts = [agent.predict(obs)[0] for _ in range(20)]
    assert all(a.dtype == np.float32 and a.shape == (3,) for a in acts)
    np.testing.assert_allclose(5.0 * acts[0], [0.0, 1.5, 1.5], rtol=1e-6)
    np.testing.assert_allclose(5.0 * acts[7], [0.0, 1.5, 1.5], rtol=1e-6)
    np.testing.assert_allclose(5.0 * acts[8], [0.0, -4.0, 1.0], rtol=1e-6)
    np.testing.assert_allclose(5.0 * acts[13], [0.0, -2.0, -0.4], rtol=1e-6)
    np.testing.assert_allclose(acts[17], acts[13])
    assert not acts[18].any() and not acts[19].any()  # the gripper stands still after
    # episode_start restarts, a batch gets one row per env, state passes through
    action, state = agent.predict(np.zeros((4, 27)), state="s", episode_start=np.array([True] * 4))
    assert action.shape == (4, 3) and state == "s"
    np.testing.assert_allclose(action[2], acts[0])
    agent.reset()
    assert agent.steps == 0


def test_schedule_agents_validate():
    assert SCHEDULES["table3_late"][0] == ((0.0, 1.5, 1.5), 0.11)
    assert SCHEDULES["table3_late"][1:] == SCHEDULES["table3"][1:]
    with pytest.raises(ValueError, match="whole number of control steps"):
        ScheduleAgent([((0, 1, 0), 0.015)], control_dt=0.01, v_max=5.0)
    with pytest.raises(ValueError, match="exceeds v_max"):
        ScheduleAgent([((0, 6, 0), 0.01)], control_dt=0.01, v_max=5.0)
    with pytest.raises(KeyError, match="did you mean 'table3'"):
        get_agent("tabel3")


def test_the_observation_holds_the_same_material_points_at_every_mesh():
    """``[env] observation_points`` K = 9 (the default): at 8 elements the nodes exactly; at
    16 and 32 the nodes at the same arc lengths (every 2nd, 4th), so one layout serves every
    mesh; at 12 elements (points between nodes) the element's own interpolation, which
    ``model.centreline`` also uses; 0 observes every node."""
    obs = {}
    for n_el in (8, 16, 32, 12):
        e = YarnPiecingEnv(overrides=[f"model.elements={n_el}"], observe_velocities=True)
        o, _ = e.reset(seed=0)
        o, *_ = e.step(np.array([0.0, 1.0, 0.5], np.float32))
        assert o.shape == (6 * 9,) and e.n_points == 9
        pos = o[:27].reshape(9, 3)
        nodes = e.model.positions(e.state.q)
        if n_el % 8 == 0:
            np.testing.assert_array_equal(pos, nodes[:: n_el // 8].astype(np.float32))
        else:   # 12 elements: the points at k L / 8 are on the centre line (2 samples per element)
            line = e.model.centreline(e.state.q, per_element=2)      # every l / 2 = L / 24
            np.testing.assert_allclose(pos, line[::3], atol=1e-7)
        obs[n_el] = o
        e.close()
    # the same motion at every mesh: the free end and the gripper agree to discretization error
    assert np.abs(obs[16][:3] - obs[32][:3]).max() < 2e-3
    e = YarnPiecingEnv(overrides=["model.elements=16", "env.observation_points=0"])
    assert e.observation_space.shape == (3 * 17,)
    e.close()


@pytest.mark.parametrize("value", [1, -1, 2.5, True, "9", 1001])
def test_a_wrong_observation_points_value_names_the_field(value):
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match=r"env\.observation_points"):
        YarnPiecingEnv(overrides=[f"env.observation_points={value!r}".replace("True", "true").replace("'", '"')])


# ----------------------------------------------------------------------------
# rewards finite, actions real, arguments numbers, a degenerate start refused
# ----------------------------------------------------------------------------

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


def test_env_max_episode_time_argument_is_a_number():
    from yarn_env.piecing.env import YarnPiecingEnv
    with pytest.raises(ValueError, match="max_episode_time = True"):
        YarnPiecingEnv(max_episode_time=True)
    with pytest.raises(ValueError, match="success_min_time"):
        YarnPiecingEnv(max_episode_time=0.05, overrides=["env.success_min_time=0.1"])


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
