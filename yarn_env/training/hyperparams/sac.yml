# SAC on the piecing environment (rl-zoo3's layout: one key per environment id).
# Read by `yarn-env train --algo sac` (or `python -m agents.train`; CLI flags override these values) and by
# `rl_zoo3 train --algo sac --gym-packages yarn_env --env yarn_env/YarnPiecing-v0 -conf yarn_env/training/hyperparams/sac.yml`.
yarn_env/YarnPiecing-v0:
  n_timesteps: !!float 2e4    # --steps
  policy: MlpPolicy
  # the return discount of the reward normalization: 0.99 in agents.train (rl-zoo3 replaces it by gamma)
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.99)"
  n_envs: 2                   # --n-envs
  learning_starts: 500
  batch_size: 128
  buffer_size: 100000         # 100 000 transitions (SB3's default 1e6 preallocates ~0.2 GB here)
  gamma: 0.98
  policy_kwargs: "dict(net_arch=[64, 64])"
