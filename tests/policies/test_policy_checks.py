"""The NumPy policy's checks of its input (:mod:`yarn_env.policy`): a malformed policy folder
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
