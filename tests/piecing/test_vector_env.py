"""The native vector environment (yarn_env.piecing.vector_env) against N single envs
stepped by gymnasium's SyncVectorEnv: same seeds, bit for bit the same batches."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv

import yarn_env  # noqa: F401  (registers the environment)
from yarn_env.piecing import vector_env
from yarn_env.piecing.vector_env import YarnPiecingVectorEnv

ENV_ID = "yarn_env/YarnPiecing-v0"
FAST = ("gripper.ramp=0.01",)  # smooth velocity changes: cheap physics
#: three control steps per episode, so a few steps cross autoresets
SHORT = dict(overrides=FAST, max_episode_time=0.03)


class _Sync(SyncVectorEnv):
    """gymnasium's SyncVectorEnv with the native env's info batching (``info["contact"]``
    an object array: SyncVectorEnv's own fails where one env touched the hook and
    another did not)."""

    _add_info = YarnPiecingVectorEnv._add_info


def _pair(num_envs, mode=AutoresetMode.NEXT_STEP, **kwargs):
    native = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                          autoreset_mode=mode, **kwargs)
    sync = _Sync([lambda: gym.make(ENV_ID, **kwargs) for _ in range(num_envs)], autoreset_mode=mode)
    return native, sync


def _same(a, b, where="") -> None:
    """Equal structure, dtypes and bits (NaN equal to NaN)."""
    if isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{where}: keys {a.keys()} != {b.keys()}"
        for key in a:
            _same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, where
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a, b)):
                _same(x, y, f"{where}[{i}]")
        else:
            assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{where}: {a} != {b}"
    else:
        assert type(a) is type(b) and (a == b or (a != a and b != b)), f"{where}: {a!r} != {b!r}"


def test_make_vec_gives_the_native_vector_env_with_batched_spaces():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", overrides=FAST)
    single = gym.make(ENV_ID, overrides=FAST)
    assert isinstance(envs, YarnPiecingVectorEnv) and isinstance(envs, VectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space.shape == (2, 27) and envs.action_space.shape == (2, 3)
    assert envs.max_episode_steps == 40  # the registration's, as gymnasium.make's TimeLimit
    obs, info = envs.reset(seed=0)
    assert obs.shape == (2, 27) and obs.dtype == np.float32 and info["_t"].all()
    envs.close()


# touches: episodes these seeds end on the hook (the contact info batched too); the
# actions' seed chosen so that some do
@pytest.mark.parametrize("scene, mode, extra, action_seed, touches", [
    ("paper_piecing", AutoresetMode.NEXT_STEP, {}, 4, 1),
    ("piecing_random", AutoresetMode.NEXT_STEP, {}, 2, 1),
    ("piecing_random", AutoresetMode.SAME_STEP, {}, 2, 0),
    ("paper_piecing", AutoresetMode.NEXT_STEP, {"max_episode_steps": 2}, 4, 1),  # TimeLimit before the env's own
    ("piecing_contact", AutoresetMode.NEXT_STEP, {}, 4, 1),   # the contact response on
])
def test_same_seeds_give_bit_for_bit_the_sync_vector_env(scene, mode, extra, action_seed, touches):
    native, sync = _pair(3, mode, scene=scene, **SHORT, **extra)
    _same(native.reset(seed=7), sync.reset(seed=7), "reset")
    rng = np.random.default_rng(action_seed)
    ended = contacts = 0
    for k in range(8):
        actions = rng.uniform(-1.2, 1.2, (3, 3)).astype(np.float32)  # beyond the bounds: clipped
        out_native, out_sync = native.step(actions), sync.step(actions)
        _same(out_native, out_sync, f"step {k}")
        ended += int(np.sum(out_native[2] | out_native[3]))
        contacts += sum(c is not None for c in out_native[4]["contact"])
        if k == 1:  # env 0 restarts: its episodes end at other steps than the others'
            mask = np.array([True, False, False])
            _same(native.reset(seed=[11, None, None], options={"reset_mask": mask}),
                  sync.reset(seed=[11, None, None], options={"reset_mask": mask}), "masked reset")
    assert ended >= 5  # the comparison crossed autoresets
    assert contacts == touches, contacts
    if scene == "piecing_random":  # each env drew its own scene
        assert len({e.hook.eye.centre.tobytes() for e in native.envs}) == 3


def test_step_all_is_the_one_physics_call_per_step(monkeypatch):
    calls = []
    inner = vector_env.step_all

    def counted(envs, actions, pool=None):
        calls.append(len(envs))
        return inner(envs, actions, pool)

    monkeypatch.setattr(vector_env, "step_all", counted)
    envs = YarnPiecingVectorEnv(4, **SHORT)
    envs.reset(seed=0)
    for _ in range(4):  # step 4 resets all four (NEXT_STEP): no physics
        envs.step(np.zeros((4, 3), np.float32))
    assert calls == [4, 4, 4]


# relaxation viscosity: terms with internal variables, prepared in Python for every
# attempt; those envs advance in the calling thread
@pytest.mark.parametrize("extra, on_threads", [((), True),
                                               (('effects.viscosity.model="relaxation"',), False)])
def test_threads_give_bit_for_bit_the_serial_loop(extra, on_threads):
    runs = {}
    for threads in (1, 3):
        envs = YarnPiecingVectorEnv(3, overrides=FAST + extra, max_episode_time=0.03, threads=threads)
        assert envs.threads == threads and (envs._pool is None) == (threads == 1)
        assert all(e.integrator.releases_gil(e.model) == on_threads for e in envs.envs)
        rng = np.random.default_rng(3)
        runs[threads] = [envs.reset(seed=5)] + [envs.step(rng.uniform(-1, 1, (3, 3)).astype(np.float32))
                                                 for _ in range(4)]
        envs.close()
    _same(runs[1], runs[3], "threads 1 vs 3")


def test_a_failure_in_one_env_ends_that_env_alone_as_in_a_single_env():
    """Env 1's Newton is given one correction and no halving: its compiled advance
    fails on its thread (ConvergenceError), the others go on."""
    def starve(env):
        env.integrator.max_iter, env.integrator.max_cuts = 1, 0

    envs = YarnPiecingVectorEnv(3, **SHORT, threads=3)
    starve(envs.envs[1])
    single = gym.make(ENV_ID, **SHORT).unwrapped
    starve(single)
    envs.reset(seed=0)
    single.reset(seed=1)
    action = np.full(3, 0.8, np.float32)
    obs, reward, term, trunc, info = envs.step(np.tile(action, (3, 1)))
    assert trunc.tolist() == [False, True, False] and not term.any()
    assert info["reason"][1].startswith("blow_up: Newton's method did not converge")
    assert not info["_reason"][0] and not info["_reason"][2]
    _same((obs[1], reward[1], trunc[1], info["reason"][1]),
          (lambda o: (o[0], np.float64(o[1]), np.bool_(o[3]), o[4]["reason"]))(single.step(action)))


def test_bad_input_is_refused_before_any_env_changes():
    envs = YarnPiecingVectorEnv(2, **SHORT)
    with pytest.raises(RuntimeError, match="call reset"):
        envs.step(np.zeros((2, 3)))
    envs.reset(seed=0)
    before = [e.state.q.copy() for e in envs.envs]
    with pytest.raises(ValueError, match=r"actions of shape \(3, 3\): expected \(2, 3\)"):
        envs.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="contains NaN"):
        envs.step(np.array([[0.1, 0.2, 0.3], [0.0, np.nan, 0.0]]))
    assert all(np.array_equal(b, e.state.q) for b, e in zip(before, envs.envs))
    assert all(e._steps == 0 for e in envs.envs)
    with pytest.raises(ValueError, match="num_envs = 0"):
        YarnPiecingVectorEnv(0)
    with pytest.raises(ValueError, match="threads = 0"):
        YarnPiecingVectorEnv(2, threads=0)
    with pytest.raises(ValueError, match="render_mode = 'human'"):
        YarnPiecingVectorEnv(1, render_mode="human")
    with pytest.raises(ValueError, match="autoreset_mode = 'later'"):
        YarnPiecingVectorEnv(1, autoreset_mode="later")
    with pytest.raises(ValueError, match="max_episode_steps = 0"):
        YarnPiecingVectorEnv(1, max_episode_steps=0)
    with pytest.raises(ValueError, match="seed: a list of length 1"):
        envs.reset(seed=[1])


def test_disabled_autoreset_needs_the_caller_to_reset():
    envs = YarnPiecingVectorEnv(2, autoreset_mode="disabled", overrides=FAST, max_episode_time=0.01)
    envs.reset(seed=0)
    _, _, _, truncated, info = envs.step(np.zeros((2, 3), np.float32))
    assert truncated.all() and list(info["reason"]) == ["time_limit", "time_limit"]
    with pytest.raises(RuntimeError, match="DISABLED"):
        envs.step(np.zeros((2, 3), np.float32))
    obs, info = envs.reset(options={"reset_mask": np.array([True, False])})
    assert info["_t"].tolist() == [True, False] and envs.envs[0]._steps == 0
    assert envs.envs[1]._done  # not reset


def test_call_get_set_attr_and_rgb_frames():
    envs = YarnPiecingVectorEnv(2, render_mode="rgb_array", overrides=FAST)
    envs.reset(seed=0)
    assert envs.get_attr("control_dt") == (0.01, 0.01)
    assert envs.call("yarn_points")[0].shape == (8 * 4 + 1, 3)
    envs.set_attr("v_max", [4.0, 3.0])
    assert envs.get_attr("v_max") == (4.0, 3.0)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (480, 960, 3) and frames[0].dtype == np.uint8
    envs.close()


def test_add_info_is_gymnasiums_rule_with_contact_as_objects():
    """:func:`vector_env.add_info` builds the dicts of gymnasium's ``VectorEnv._add_info``
    (numbers, None after a number, arrays, strings, lists, nested dicts, keys missing in some
    envs, ``final_obs``), and batches ``contact`` as objects at every level."""
    rng = np.random.default_rng(3)
    infos = []
    for i in range(5):
        info = {"t": 0.01 * i, "steps": i, "ok": bool(i % 2), "x": np.float32(i),
                "eye": None if i == 2 else float(i), "reason": f"r{i}", "w": [i] * (i % 3),
                "terms": {"a": float(i), "b": {"c": i}}, "obs": rng.normal(size=3)}
        if i % 2:
            info["final_obs"] = rng.normal(size=2)
            info["late"] = i
        infos.append(info)

    class _Gym(VectorEnv):
        num_envs = 5

    expected = {}
    got = {}
    for i, info in enumerate(infos):
        expected = _Gym()._add_info(expected, info, i)
        got = vector_env.add_info(got, info, i, 5)
    _same(got, expected)
    assert np.isnan(got["eye"][2]) and got["_late"].tolist() == [False, True, False, True, False]
    out = {}
    for i, contact in enumerate([None, {"part": "eye", "t": 0.1}, None]):
        out = vector_env.add_info(out, {"final_info": {"contact": contact}}, i, 3)
    contacts = out["final_info"]["contact"]
    assert contacts.dtype == object and contacts[1] == {"part": "eye", "t": 0.1}
    assert contacts[0] is None and out["final_info"]["_contact"].all()
