# PPO on the piecing environment (rl-zoo3's layout: one key per environment id).
# Read by `yarn-env train --algo ppo` (or `python -m agents.train`; CLI flags override these values) and by
# `rl_zoo3 train --algo ppo --gym-packages yarn_env --env yarn_env/YarnPiecing-v0 -conf yarn_env/training/hyperparams/ppo.yml`.
yarn_env/YarnPiecing-v0:
  n_timesteps: !!float 2e4    # --steps
  policy: MlpPolicy
  # observations are O(0.1 m) and rewards O(1): normalize both (VecNormalize, clip_obs 10)
  # the return discount of the reward normalization: 0.99 in agents.train (rl-zoo3 replaces it by gamma)
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.99)"
  n_envs: 2                   # --n-envs
  n_steps: 256                # rollout length per environment (--n-steps); 512 steps per update
  batch_size: 64              # at most the rollout size n_steps * n_envs
  gamma: 0.98
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  # with --residual, agents.train adds log_std_init=-1 unless given here
  policy_kwargs: "dict(net_arch=[64, 64])"
