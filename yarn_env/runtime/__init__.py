"""The simulation runtime: :func:`~yarn_env.runtime.simulate.simulate`, the validity monitor and
its kernels, the background kernel warm-up, the compile clock and the advance pool of the vector
environment. Above the scene and the solvers, below the task."""
