"""The native vector environment: N piecing environments, one physics call per control step.

::

    import gymnasium, yarn_env
    envs = gymnasium.make_vec("yarn_env/YarnPiecing-v0", num_envs=4,
                              vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0)          # env i seeded with 0 + i
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())

:class:`YarnPiecingVectorEnv` holds N :class:`~yarn_env.piecing.env.YarnPiecingEnv`
and runs the three parts of their ``step`` (action, physics, task: see
:meth:`YarnPiecingEnv.step`): the actions of all N are checked, then
:func:`step_all` steps all N in one call (on ``threads`` threads side by side: the
compiled step control releases the GIL, :mod:`~yarn_env.runtime.advance_pool`), each
env's physics, task, reward, observation and info by that env's own code. So
the same seeds give bit for bit the trajectories of N single envs stepped by
:class:`gymnasium.vector.SyncVectorEnv` (``gymnasium.make_vec(...,
vectorization_mode="sync")``), autoresets included.

Gymnasium 1.x semantics: ``autoreset_mode`` (:class:`gymnasium.vector.AutoresetMode`)
``NEXT_STEP`` by default (an env that ended is reset by the next ``step``,
which returns its reset observation, reward 0 and ``False`` flags and ignores
its action), ``SAME_STEP`` (reset in the step that ends it; ``info["final_obs"]``
and ``info["final_info"]`` hold the last observation and info) or
``DISABLED`` (the caller resets with ``options={"reset_mask": mask}``).
``info`` is a dict of arrays with ``_key`` masks (:func:`add_info`, the rule of
:meth:`VectorEnv._add_info`), except ``info["contact"]``: an object array of N ``None`` or
``{"part", "t", "point"}`` (:data:`OBJECT_INFO_KEYS`, also in ``final_info``; gymnasium's
rule would batch a dict into a dict of arrays and fails where one env has touched the hook
and another has not).

``max_episode_steps`` (``gymnasium.make_vec`` passes the registered 40) truncates
an episode after that many steps, as the ``TimeLimit`` that ``gymnasium.make``
adds to a single env; ``None`` or ``-1``: no such limit (the env's own
``max_episode_time`` still truncates).

:meth:`step_each` / :meth:`reset_each` are the autoreset-free primitives with
per-env info dicts (the form stable-baselines3 uses, ``agents.vec``).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..runtime.advance_pool import AdvancePool, check_threads
from .env import YarnPiecingEnv

__all__ = ["OBJECT_INFO_KEYS", "YarnPiecingVectorEnv", "add_info", "step_all"]

#: info keys whose value is None in some envs and a dict in others: batched as an
#: object array (N,) of the values, with their ``_key`` mask
OBJECT_INFO_KEYS = ("contact",)


def step_all(envs: Sequence[YarnPiecingEnv], actions: Sequence[np.ndarray],
             pool: AdvancePool | None = None) -> list[tuple]:
    """Step every env in ``envs`` with its checked action ``actions[i] (3,)``
    (:meth:`YarnPiecingEnv._check_action`) by :meth:`YarnPiecingEnv._step_checked`: the
    gripper velocity, the physics to the end of the control step with the contact check
    after every sub-step, then the task, reward, observation and info; returns each env's
    5-tuple of ``step``. The one call per control step of :class:`YarnPiecingVectorEnv`.

    With a ``pool`` each env's whole step is one job on its threads, so that the Python of
    one env's step (it holds the GIL) runs while another env's compiled advance runs on the
    other core (it releases the GIL). Envs whose integrator does not release it
    (:meth:`~yarn_env.solvers.base.Integrator.releases_gil`: terms with internal variables,
    prepared in Python for every attempt) step in the calling thread. Each job is its env's
    own code on its own state, so the results are those of the loop without a pool, bit
    for bit.
    """
    if len(envs) != len(actions):
        raise ValueError(f"{len(actions)} actions for {len(envs)} envs: expected one per env")
    jobs = [lambda env=env, a=a: env._step_checked(a) for env, a in zip(envs, actions)]
    if pool is None:
        return [job() for job in jobs]
    return pool.run(jobs, serial=[not env.integrator.releases_gil(env.model) for env in envs])


def add_info(vector_infos: dict, env_info: dict, env_num: int, num_envs: int) -> dict:
    """Add env ``env_num``'s ``env_info`` into ``vector_infos`` (in place; returned) by the rule
    of :meth:`gymnasium.vector.VectorEnv._add_info`: each value into an array ``(num_envs,
    ...)`` whose type the first env to have the key sets (a number's own dtype, an array's
    dtype and shape, else objects), a dict into a dict of its own, ``final_obs`` into objects,
    and the mask ``_key (num_envs,)`` bool of the envs that have the key; except that
    :data:`OBJECT_INFO_KEYS` are objects at every level (``final_info`` included).

    The same dicts as gymnasium's method, in about half its time (which builds a new
    mask array for every key of every env, kept or not): called for every env at every step.
    """
    for key, value in env_info.items():
        array = vector_infos.get(key)
        if key == "final_obs" or key in OBJECT_INFO_KEYS:
            if array is None:
                array = np.full(num_envs, None, dtype=object)
            array[env_num] = value
        elif isinstance(value, dict):
            array = add_info({} if array is None else array, value, env_num, num_envs)
        else:
            if array is None:
                kind = type(value)
                if kind in (int, float, bool) or issubclass(kind, np.number):
                    array = np.zeros(num_envs, dtype=kind)
                elif isinstance(value, np.ndarray):
                    array = np.zeros((num_envs, *value.shape), dtype=value.dtype)
                else:
                    array = np.full(num_envs, None, dtype=object)
            array[env_num] = value
        mask_key = "_" + key
        mask = vector_infos.get(mask_key)
        if mask is None:
            mask = np.zeros(num_envs, dtype=np.bool_)
        mask[env_num] = True
        vector_infos[key] = array
        vector_infos[mask_key] = mask
    return vector_infos


def _check_num_envs(num_envs) -> int:
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs = {num_envs!r}: expected a whole number >= 1")
    return int(num_envs)


def _check_limit(max_episode_steps) -> int | None:
    if max_episode_steps is None or max_episode_steps == -1:
        return None
    if (isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1):
        raise ValueError(f"max_episode_steps = {max_episode_steps!r}: expected a whole number >= 1, "
                         "or None / -1 (no step limit)")
    return int(max_episode_steps)


def _check_mode(mode) -> AutoresetMode:
    """An :class:`AutoresetMode`, its value (``"NextStep"``) or its name (``"next_step"``)."""
    if isinstance(mode, AutoresetMode):
        return mode
    for m in AutoresetMode:
        if isinstance(mode, str) and mode in (m.value, m.name, m.name.lower()):
            return m
    raise ValueError(f"autoreset_mode = {mode!r}: expected an AutoresetMode or one of "
                     f"{[m.name.lower() for m in AutoresetMode]}")


class YarnPiecingVectorEnv(VectorEnv):
    """N piecing environments stepped together (module docstring).

    Parameters
    ----------
    num_envs : int
        N >= 1.
    scene, observe_velocities, overrides, max_episode_time, observe_hook, observe_time
        As :class:`~yarn_env.piecing.env.YarnPiecingEnv` (all N envs play the
        same scene; with ``[random]`` ranges each draws its own at each reset).
    render_mode : None or "rgb_array"
        ``render()`` returns a tuple of N frames ``(480, 960, 3) uint8``.
    max_episode_steps : int, None or -1
        The ``TimeLimit`` steps (module docstring).
    autoreset_mode : AutoresetMode or str
        ``"next_step"`` (default), ``"same_step"`` or ``"disabled"``.
    copy : bool
        Return copies of the observation batch (default True, as ``SyncVectorEnv``).
    threads : int or None
        Threads that step the N envs side by side (:func:`step_all`,
        :mod:`~yarn_env.runtime.advance_pool`); None: ``min(N, cores)``, 1: one
        after the other in the calling thread. The results do not depend on it.

    Attributes
    ----------
    envs : list of YarnPiecingEnv
        The N environments (``envs[i].scene``: env i's scene of the episode).
    single_observation_space, single_action_space
        One env's spaces; ``observation_space`` / ``action_space`` the batched ones
        (``(N, obs_dim)`` float32, ``(N, 3)`` float32).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, scene=None, render_mode: str | None = None,
                 observe_velocities: bool = False, overrides=(), max_episode_time: float | None = None,
                 observe_hook: bool = False, observe_time: bool = False,
                 max_episode_steps: int | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP, copy: bool = True,
                 threads: int | None = None):
        n = _check_num_envs(num_envs)
        self.threads = check_threads(threads, n)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array' (a vector env "
                             "opens no window; render() returns the N frames)")
        self.autoreset_mode = _check_mode(autoreset_mode)
        self.max_episode_steps = _check_limit(max_episode_steps)
        options = dict(render_mode=render_mode, observe_velocities=observe_velocities,
                       max_episode_time=max_episode_time, observe_hook=observe_hook, observe_time=observe_time)
        first = YarnPiecingEnv(scene, overrides=overrides, **options)
        # the others play the scene the first one loaded (overrides applied)
        self.envs = [first] + [YarnPiecingEnv(first.base_scene, **options) for _ in range(n - 1)]
        self.num_envs = n
        self.copy = bool(copy)
        self.render_mode = render_mode
        self.metadata = {**first.metadata, "render_modes": ["rgb_array"],
                         "autoreset_mode": self.autoreset_mode}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._observations = np.zeros(self.observation_space.shape, dtype=np.float32)
        self._rewards = np.zeros(n, dtype=np.float64)
        self._terminations = np.zeros(n, dtype=np.bool_)
        self._truncations = np.zeros(n, dtype=np.bool_)
        self._autoreset_envs = np.zeros(n, dtype=np.bool_)
        self._pool = AdvancePool(self.threads) if self.threads > 1 else None

    # ------------------------------------------------------------------
    # the autoreset-free primitives
    def reset_each(self, indices: Sequence[int], seeds: Sequence[int | None] | None = None,
                   options: dict | None = None) -> tuple[np.ndarray, list[dict]]:
        """Reset the envs ``indices`` (env ``indices[j]`` with ``seeds[j]``); returns
        their observations ``(len(indices), obs_dim)`` float32 and info dicts."""
        indices = list(indices)
        seeds = [None] * len(indices) if seeds is None else list(seeds)
        if len(seeds) != len(indices):
            raise ValueError(f"seeds of length {len(seeds)}: expected one per reset env ({len(indices)})")
        obs = np.empty((len(indices), *self.single_observation_space.shape), dtype=np.float32)
        infos = []
        for j, (i, seed) in enumerate(zip(indices, seeds)):
            obs[j], info = self.envs[i].reset(seed=seed, options=options)
            self._terminations[i] = self._truncations[i] = self._autoreset_envs[i] = False
            infos.append(info)
        return obs, infos

    def step_each(self, indices: Sequence[int], actions) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                    np.ndarray, list[dict]]:
        """Step the envs ``indices`` (none of which has ended) with ``actions``
        ``(len(indices), 3)``, all of them in one :func:`step_all` call; returns
        observations ``(len(indices), obs_dim)`` float32, rewards float64, terminated and
        truncated (bool; truncated includes ``max_episode_steps``) and the info dicts, in
        the order of ``indices``.

        Every action is checked before any env changes (``ValueError`` /
        ``RuntimeError`` as the single env's ``step``)."""
        indices = list(indices)
        actions = np.asarray(actions)
        if actions.shape[:1] != (len(indices),):
            raise ValueError(f"actions of shape {actions.shape}: expected ({len(indices)}, 3), one "
                             "gripper velocity / v_max per stepped env")
        envs = [self.envs[i] for i in indices]
        clipped = [env._check_action(a) for env, a in zip(envs, actions)]
        results = step_all(envs, clipped, self._pool)
        m = len(indices)
        obs = np.empty((m, *self.single_observation_space.shape), dtype=np.float32)
        rewards = np.empty(m, dtype=np.float64)
        terminated = np.empty(m, dtype=np.bool_)
        truncated = np.empty(m, dtype=np.bool_)
        infos = []
        for j, (env, result) in enumerate(zip(envs, results)):
            obs[j], rewards[j], terminated[j], truncated[j], info = result
            if self.max_episode_steps is not None and env._steps >= self.max_episode_steps:
                truncated[j] = True  # gymnasium's TimeLimit
            infos.append(info)
        return obs, rewards, terminated, truncated, infos

    # ------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        """Reset all envs (``seed``: None, an int ``s`` for seeds ``s + i``, or a list of N
        seeds), or with ``options={"reset_mask": mask}`` those where ``mask`` (N,) bool is
        True; returns the observation batch and the info dict of arrays."""
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: a list of length {len(seeds)}; expected num_envs = {n} seeds")
        mask = np.ones(n, dtype=np.bool_)
        if options is not None and "reset_mask" in options:
            options = dict(options)
            mask = options.pop("reset_mask")
            if not (isinstance(mask, np.ndarray) and mask.shape == (n,) and mask.dtype == np.bool_
                    and mask.any()):
                raise ValueError(f"options['reset_mask'] = {mask!r}: expected a numpy bool array of shape "
                                 f"({n},) with at least one True")
        indices = np.flatnonzero(mask).tolist()
        obs, env_infos = self.reset_each(indices, [seeds[i] for i in indices], options)
        self._observations[indices] = obs
        infos: dict[str, Any] = {}
        for i, info in zip(indices, env_infos):
            infos = self._add_info(infos, info, i)
        return self._out(), infos

    def step(self, actions):
        """Step all envs with ``actions`` (N, 3) under ``autoreset_mode`` (module docstring)."""
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions of shape {actions.shape}: expected {self.action_space.shape}, "
                             "one gripper velocity / v_max per env")
        ended = self._autoreset_envs
        if self.autoreset_mode == AutoresetMode.DISABLED and ended.any():
            raise RuntimeError(f"envs {np.flatnonzero(ended).tolist()} have ended and autoreset_mode is "
                               "DISABLED: reset them with reset(options={'reset_mask': mask})")
        resetting = ended if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros_like(ended)
        stepping = np.flatnonzero(~resetting).tolist()
        per_env: dict[int, dict] = {}
        final: dict[int, dict] = {}
        if stepping:
            obs, rew, term, trunc, infos = self.step_each(stepping, actions[stepping])
            self._observations[stepping] = obs
            self._rewards[stepping], self._terminations[stepping], self._truncations[stepping] = rew, term, trunc
            per_env.update(zip(stepping, infos))
        reset_now = np.flatnonzero(resetting).tolist()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            reset_now = np.flatnonzero(self._terminations | self._truncations).tolist()
            final = {i: {"final_obs": self._observations[i].copy(), "final_info": per_env[i]} for i in reset_now}
        if reset_now:
            done_term, done_trunc = self._terminations[reset_now], self._truncations[reset_now]
            obs, infos = self.reset_each(reset_now)
            self._observations[reset_now] = obs
            per_env.update(zip(reset_now, infos))
            if self.autoreset_mode == AutoresetMode.NEXT_STEP:
                self._rewards[reset_now] = 0.0
            else:  # SAME_STEP reports the flags of the step that ended the episode
                self._terminations[reset_now], self._truncations[reset_now] = done_term, done_trunc
        infos: dict[str, Any] = {}
        for i in range(self.num_envs):
            if i in final:
                infos = self._add_info(infos, final[i], i)
            infos = self._add_info(infos, per_env[i], i)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            self._autoreset_envs = np.zeros(self.num_envs, dtype=np.bool_)
        else:
            self._autoreset_envs = self._terminations | self._truncations
        return (self._out(), self._rewards.copy(), self._terminations.copy(), self._truncations.copy(), infos)

    def _add_info(self, vector_infos: dict, env_info: dict, env_num: int) -> dict:
        """Gymnasium's batching of env ``env_num``'s info into ``vector_infos``, with
        :data:`OBJECT_INFO_KEYS` as object arrays (module docstring)."""
        return add_info(vector_infos, env_info, env_num, self.num_envs)

    def _out(self) -> np.ndarray:
        return self._observations.copy() if self.copy else self._observations

    # ------------------------------------------------------------------
    def render(self) -> tuple | None:
        """The N frames (``render_mode="rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args, **kwargs) -> tuple:
        """``envs[i].name(*args, **kwargs)`` for every env (an attribute's value where it is
        not callable), as ``SyncVectorEnv.call``."""
        out = []
        for env in self.envs:
            attr = getattr(env, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple:
        """``envs[i].name`` for every env."""
        return tuple(getattr(env, name) for env in self.envs)

    def set_attr(self, name: str, values) -> None:
        """Set ``envs[i].name`` to ``values[i]`` (a list/tuple of N) or to ``values`` for all."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"values of length {len(values)}: expected num_envs = {self.num_envs}")
        for env, value in zip(self.envs, values):
            setattr(env, name, value)

    def close_extras(self, **kwargs) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None
        for env in self.envs:
            env.close()
