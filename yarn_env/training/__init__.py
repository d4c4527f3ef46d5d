"""Training and evaluation of agents for the piecing environment (``yarn-env train``,
``yarn-env evaluate``; from a source checkout also ``python -m agents.train`` /
``python -m agents.evaluate``, the same commands under their older names).

| module | role |
|---|---|
| :mod:`.config` | :class:`~.config.TrainConfig`, the validated settings of a run |
| :mod:`.session` | the set-up every training mode shares, and the learning that ends each |
| :mod:`.modes` | one module per training mode: policy (and residual), schedule policy, self-imitation |
| :mod:`.train` | :func:`~.train.train` and the command's options and ``main`` |
| :mod:`.evaluate` | the evaluation command; :mod:`.episodes` the loop it shares with :mod:`.parallel` |
| :mod:`.hyperparams` | rl-zoo3 hyperparameter files (the shipped ones in ``hyperparams/``) |
| :mod:`.runs`, :mod:`.checkpoints`, :mod:`.curve` | a run's folder: config.json, checkpoints, resume, curve |
| :mod:`.residual`, :mod:`.vec`, :mod:`.schedule_env` | the environments a policy trains in |
| :mod:`.bc`, :mod:`.sil`, :mod:`.demos`, :mod:`.schedule_demos`, :mod:`.planner` | cloning, self-imitation, demonstrations |

torch and stable-baselines3 (the ``rl`` extra) are imported only where a run or a trained
model needs them: importing this package, its configuration or the commands' options does
not import them.
"""
