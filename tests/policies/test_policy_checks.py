"""The NumPy policy's checks of its input (:mod:`yarn_env.policies.policy`): a malformed policy folder
names the file and what is missing, a NaN observation is refused. Apart from test_policy.py,
which needs stable-baselines3: these need only NumPy."""
from __future__ import annotations

import numpy as np
import pytest


# ----------------------------------------------------------------------------
# malformed policy folders, non-finite observations
# ----------------------------------------------------------------------------

def test_malformed_policy_folders_name_the_file_and_what_is_missing(tmp_path):
    """A policy.npz without its arrays, a config.json that is a list: one clean error each."""
    import json as _json
    import shutil
    import numpy as np
    from yarn_env.errors import YarnEnvError
    from yarn_env.policies.policy import load_policy, shipped_dir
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


def test_the_numpy_policy_refuses_a_nan_observation():
    from yarn_env.policies.policy import load_policy, shipped_dir
    if not (shipped_dir() / "policy.npz").is_file():
        pytest.skip("no trained agent shipped")
    policy = load_policy()
    obs = np.zeros(policy.obs_dim)
    assert np.all(np.isfinite(policy.predict(obs)[0]))
    obs[2] = np.nan
    with pytest.raises(ValueError, match=r"non-finite entries \(at \[\[2\]\]\)"):
        policy.predict(obs)


def test_a_policy_agent_stacks_its_action_layers_as_its_config_says():
    """PolicyAgent's commands are layers that wrap one another: the policy's action, a
    residual on a schedule around it, a go / no-go gate around that; a schedule policy is
    its own layer. A plain policy's action passes through unchanged."""
    import numpy as np
    from yarn_env.policies.policy import (GatedActions, PolicyActions, PolicyAgent,
                                          ResidualActions, ScheduledActions)

    class Fixed:
        def __init__(self, config, gate=None):
            self.config, self.gate, self.obs_dim = config, gate, 3

        def predict(self, observation, deterministic=True):
            return np.array([0.1, -0.2, 0.3]), None

    plain = PolicyAgent(Fixed({}), 0.01, 5.0)
    assert type(plain.layers) is PolicyActions
    np.testing.assert_array_equal(plain.predict(np.zeros(3))[0], [0.1, -0.2, 0.3])
    residual = {"schedule": "table3", "scale": 0.1}
    agent = PolicyAgent(Fixed({"residual": residual}), 0.01, 5.0)
    assert type(agent.layers) is ResidualActions and type(agent.layers.inner) is PolicyActions
    action, _ = agent.predict(np.zeros(3))
    assert action.dtype == np.float32 and agent.base is not None and agent.watch is None

    class Gate:
        def watch(self):
            class Watch:
                stopped = False

                def apply(self, step, observation, action):
                    return np.zeros(3)
            return Watch()

    gated = PolicyAgent(Fixed({"residual": residual}, gate=Gate()), 0.01, 5.0)
    assert type(gated.layers) is GatedActions and type(gated.layers.inner) is ResidualActions
    np.testing.assert_array_equal(gated.predict(np.zeros(3))[0], np.zeros(3))
    assert gated.watch is not None
    gated.reset()
    assert gated.steps == 0 and gated.watch is None and gated.base is None
    assert not isinstance(plain.layers, ScheduledActions) and plain.phases is None
