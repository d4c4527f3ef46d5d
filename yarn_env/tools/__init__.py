"""The tools: the ``yarn-env`` command line (:mod:`yarn_env.tools.cli`), plots, replay, soak,
``yarn-env warmup`` (:mod:`yarn_env.tools.precompile`) and the benchmarks. Nothing in the
library imports them."""
