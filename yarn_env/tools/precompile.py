"""``yarn-env warmup``: compile the kernels of whole scenes into the on-disk kernel cache.

With an empty cache a scene's first run compiles its kernels (tens of seconds on two cores,
``compile_time_s`` in ``simulate --json``); later runs of any scene of the same kinds of
terms load them (:mod:`yarn_env.kernel_cache`). A container image or a CI job runs this once
so that its users' first runs start at once. (:mod:`yarn_env.runtime.warmup` is the background
compilation of the scene-independent kernels that a cold run starts by itself.)
"""
from __future__ import annotations

import numpy as np

__all__ = ["warm_scenes"]


def warm_scenes(names, progress=None) -> list[tuple[str, float, float]]:
    """Compile (or load) every kernel the scenes ``names`` run, into the on-disk cache: a
    run of two steps of each, and one environment step of each scene with a guide hook
    (``yarn-env warmup``, for images and CI). Returns ``(name, simulate's, the env's
    compile time [s])`` per scene; ``progress(name)`` is called before each."""
    from ..runtime.compile_clock import CompileClock
    from ..scene import load_scene
    from ..runtime.simulate import simulate
    out = []
    for name in names:
        if progress is not None:
            progress(name)
        scene = load_scene(name)
        traj = simulate(scene, t_end=2 * scene.solver.dt, record=False)
        env_s = 0.0
        if scene.hook is not None and scene.ends.gripper_end is not None:
            from ..piecing.env import YarnPiecingEnv
            with CompileClock() as clock:
                env = YarnPiecingEnv(scene=scene)
                try:
                    env.reset(seed=0)
                    env.step(np.zeros(3, dtype=np.float32))
                finally:
                    env.close()
            env_s = clock.seconds
        out.append((name, traj.compile_time_s, env_s))
    return out
