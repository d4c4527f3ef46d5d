# PPO for a schedule policy (yarn-env train --schedule table3 --hyperparams this file):
# every environment step is one whole episode (yarn_env.training.schedule_env), so n_timesteps counts
# episodes and the problem is a contextual bandit: gamma does not matter (each step ends
# its episode) and the advantage is the episode's score less the value estimate.
yarn_env/YarnPiecing-v0:
  n_timesteps: !!float 2e4    # episodes (--steps); --max-minutes stops earlier
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.99)"
  n_envs: 2
  n_steps: 32                 # 64 episodes per update
  batch_size: 32
  n_epochs: 10
  gamma: 0.0
  gae_lambda: 1.0
  learning_rate: !!float 1e-3   # 3e-4 learns too slowly in the ~5000 episodes of an hour here
  ent_coef: 0.0
  # std 0.14 of the normalized action at first: 0.07 m/s (about 5 mm over a phase), 0.3 steps
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
