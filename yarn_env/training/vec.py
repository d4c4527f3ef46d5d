"""stable-baselines3's ``VecEnv`` over the native vector environment.

:class:`PiecingVecEnv` adapts :class:`yarn_env.piecing.vector_env.YarnPiecingVectorEnv`
(all N physics advances in one call per control step) to stable-baselines3's
API and its autoreset: ``step_wait`` returns ``(obs, rewards float32, dones,
infos)`` with ``infos`` a list of N dicts; an env whose episode ended is reset
at once, its reset observation is in ``obs`` and its last one in
``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]`` says
it was truncated and not terminated, and its reset info is in
``reset_infos[i]``. Seeds from :meth:`seed` (``s + i``) apply at the next
``reset``. So it returns what ``DummyVecEnv`` of N ``gymnasium.make`` envs
returns, bit for bit.

:class:`ResidualVecEnv` is the vector form of :class:`yarn_env.training.residual.ResidualWrapper`
(the same wrapper objects do the arithmetic, one per env).

stable-baselines3 is the ``rl`` extra: this module imports it, so it is
imported only where training or evaluation needs it.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

__all__ = ["EnvAccess", "PiecingVecEnv", "ResidualVecEnv", "piecing_vec_env"]


class EnvAccess:
    """``get_attr`` / ``set_attr`` / ``env_method`` / ``env_is_wrapped`` of a stable-baselines3
    ``VecEnv`` whose ``envs`` are the piecing environments (``_get_indices`` from ``VecEnv``)."""

    def _targets(self, indices) -> list:
        return [self.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(env, method_name)(*method_args, **method_kwargs) for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """False for every env: the piecing envs are not wrapped (the vector env
        applies the time limit itself)."""
        return [False] * len(self._targets(indices))


class PiecingVecEnv(EnvAccess, VecEnv):
    """stable-baselines3 ``VecEnv`` of a :class:`~yarn_env.piecing.vector_env.YarnPiecingVectorEnv`
    (module docstring). ``venv.envs[i]`` are the piecing environments that
    ``get_attr`` / ``set_attr`` / ``env_method`` reach."""

    def __init__(self, venv):
        self.venv = venv
        self.envs = venv.envs
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.metadata = {**venv.metadata, **self.metadata}
        self._actions: np.ndarray | None = None

    def seed(self, seed: int | None = None):
        """SB3's ``seed``: env ``i`` is seeded ``seed + i`` at the next reset. A seed that
        NumPy's generators refuse (negative, or not an integer) is refused here, not at that
        reset."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                                 or seed < 0):
            raise ValueError(f"seed = {seed!r}: expected None or an integer >= 0 (env i is "
                             "seeded seed + i)")
        return super().seed(seed)

    def reset(self) -> np.ndarray:
        obs = np.empty((self.num_envs, *self.observation_space.shape), dtype=np.float32)
        for i in range(self.num_envs):
            row, infos = self.venv.reset_each([i], [self._seeds[i]], self._options[i] or None)
            obs[i], self.reset_infos[i] = row[0], infos[0]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(actions)")
        every = range(self.num_envs)
        obs, rewards, terminated, truncated, infos = self.venv.step_each(every, self._actions)
        self._actions = None
        dones = terminated | truncated
        for i in every:
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        ended = np.flatnonzero(dones).tolist()
        if ended:
            for i in ended:
                infos[i]["terminal_observation"] = obs[i].copy()
            obs[ended], reset_infos = self.venv.reset_each(ended)
            for i, info in zip(ended, reset_infos):
                self.reset_infos[i] = info
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        return list(self.venv.render())


class ResidualVecEnv(VecEnvWrapper):
    """The policy's actions are corrections to a named schedule, per env: env ``i``
    receives :meth:`yarn_env.training.residual.ResidualWrapper.env_action` of its action
    at its own step count (reset with its episode: :meth:`~yarn_env.training.residual.ResidualWrapper.start`
    on its reset observation, which also moves a translated base to the drawn scene);
    ``infos[i]`` gets ``base_action`` and ``env_action`` as the wrapper adds them."""

    def __init__(self, venv: PiecingVecEnv, schedule: str, scale: float, translate=None):
        from .residual import ResidualWrapper
        super().__init__(venv)
        self.residuals = [ResidualWrapper(env, schedule, scale, translate) for env in venv.envs]
        self._base = self._env_actions = None

    @property
    def reset_infos(self) -> list[dict]:
        """The reset infos of the envs (:attr:`PiecingVecEnv.reset_infos`)."""
        return self.venv.reset_infos

    @reset_infos.setter
    def reset_infos(self, value) -> None:  # VecEnv.__init__ sets it; the inner env's are the ones
        pass

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        for r, row in zip(self.residuals, obs):
            r.start(row)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._base = [r.base_action().astype(np.float64) for r in self.residuals]
        self._env_actions = np.stack([r.env_action(a) for r, a in zip(self.residuals, actions)])
        self.venv.step_async(self._env_actions)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for i, r in enumerate(self.residuals):
            infos[i]["base_action"] = self._base[i]
            infos[i]["env_action"] = self._env_actions[i]
            if dones[i]:
                r.start(obs[i])  # the reset observation of its next episode
            else:
                r.steps += 1
                r.last_obs = obs[i]
        return obs, rewards, dones, infos


def piecing_vec_env(scene=None, n_envs: int = 1, seed: int | None = None, *, residual: str | None = None,
                    residual_scale: float | None = None, residual_translate=None, **env_kwargs) -> VecEnv:
    """N piecing envs as one stable-baselines3 ``VecEnv``: ``gymnasium.make_vec``'s
    native vector env (``env_kwargs`` as ``gymnasium.make``'s: ``overrides``,
    ``observe_hook``, ...; the registered 40-step limit as ``gymnasium.make``'s
    ``TimeLimit``) in :class:`PiecingVecEnv`, seeded ``seed + i`` at the first
    reset, in :class:`ResidualVecEnv` with a ``residual`` schedule (scale default 0.3; moved to
    each drawn scene by ``residual_translate``, a
    :class:`~yarn_env.policies.schedule_action.ScheduleAction`)."""
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the environment)
    from yarn_env.envs_registration import ENV_ID
    from .residual import DEFAULT_SCALE
    if "overrides" in env_kwargs:
        env_kwargs["overrides"] = tuple(env_kwargs["overrides"])
    native = gym.make_vec(ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point", scene=scene,
                          **env_kwargs)
    venv: VecEnv = PiecingVecEnv(native)
    if seed is not None:
        venv.seed(seed)
    if residual is not None:
        venv = ResidualVecEnv(venv, residual, DEFAULT_SCALE if residual_scale is None else residual_scale,
                              residual_translate)
    return venv
