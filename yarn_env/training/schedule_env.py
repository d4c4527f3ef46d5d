"""Training a schedule policy: one decision per episode, as a stable-baselines3 ``VecEnv``.

A schedule policy (:mod:`yarn_env.policies.schedule_action`) sees the first observation
of an episode and returns one action ``(3 n_phases,)`` that decides the whole gripper
schedule. For the learner this is a contextual bandit: :class:`ScheduleVecEnv` makes
every ``step`` one whole episode of each of its N piecing environments (the native
vector env, :class:`yarn_env.piecing.vector_env.YarnPiecingVectorEnv`: the physics of
all envs still playing advanced in one call per control step), played to its end
(hooked, touched, or the time limit: the same end as in evaluation), and returns

* the next episode's first observation (every env is done and reset at every step);
* the episode's score, the planner's rule (:attr:`yarn_env.policies.planning.Outcome.score`)
  with the scene's ``[env.reward]`` weights for its two constants::

      hooked:      w_success + 1000 * least clearance to the hook [m]
      not hooked:  -100 * closest approach of the yarn to the eye centre [m]
                   - w_contact * touched

  (``w_success = success``, ``w_contact = contact`` of
  :class:`~yarn_env.piecing.task.RewardWeights`; defaults 10 and 10);
* ``infos[i]``: the episode's last info (``is_success``, ``contact``,
  ``min_clearance``, ...), its ``phases``, ``closest`` and ``steps``, and
  ``terminal_observation`` (the observation the last action was chosen from).

With a two-decision :class:`ScheduleAction` (``decisions = 2``) an episode is two
steps: the first action's schedule plays to the end of phase 0 (reward 0, not done,
the observation there returned), the second action's phases play to the end (the
score above, done); an episode that ends in phase 0 ends at the first step with its
score. Every env keeps its own stage. Train it with ``gamma = 1`` so that the first
action is credited with the episode's score.

The policy is evaluated the same way per control step by
:class:`yarn_env.policies.policy.PolicyAgent` (its first action decides, the schedule plays;
with two decisions its second action revises the later phases).
"""
from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from yarn_env.policies.schedule_action import ScheduleAction
from yarn_env.policies.schedules import ScheduleAgent

from .vec import EnvAccess

__all__ = ["ScheduleVecEnv", "episode_score", "schedule_vec_env"]

#: reward per metre of least clearance of a hooked episode (the planner's)
CLEARANCE_REWARD = 1000.0
#: penalty per metre of closest approach to the eye centre of a missed one (the planner's)
APPROACH_PENALTY = 100.0


def episode_score(success: bool, clearance: float, closest: float, touched: bool,
                  w_success: float, w_contact: float) -> float:
    """The score of one episode (module docstring); ``clearance``, ``closest`` in m."""
    if success:
        return w_success + CLEARANCE_REWARD * clearance
    return -APPROACH_PENALTY * closest - w_contact * bool(touched)


class ScheduleVecEnv(EnvAccess, VecEnv):
    """N piecing environments, one whole episode per ``step`` (module docstring).

    Parameters
    ----------
    venv : YarnPiecingVectorEnv
    decider : ScheduleAction
        How an action becomes a schedule.
    """

    def __init__(self, venv, decider: ScheduleAction):
        self.venv = venv
        self.envs = venv.envs
        self.decider = decider
        n = decider.dim
        action_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        super().__init__(venv.num_envs, venv.single_observation_space, action_space)
        self._actions: np.ndarray | None = None
        self._obs: np.ndarray | None = None
        m = venv.num_envs
        self._first: list = [None] * m        # each env's first observation of its episode
        self._agents: list = [None] * m       # the schedule each env plays
        self._steps = np.zeros(m, dtype=np.int64)
        self._closest = np.full(m, math.inf)

    def reset(self) -> np.ndarray:
        obs, infos = self.venv.reset_each(range(self.num_envs), list(self._seeds),
                                          self._options[0] or None)
        self.reset_infos = list(infos)
        self._reset_seeds()
        self._reset_options()
        self._start(range(self.num_envs), obs)
        return obs.copy()

    def _start(self, indices, obs) -> None:
        """Episodes begin in ``indices`` with first observations ``obs``."""
        if self._obs is None:
            self._obs = np.array(obs, copy=True)
        for j, i in enumerate(indices):
            self._obs[i] = obs[j]
            self._first[i] = np.array(obs[j], copy=True)
            self._agents[i] = None
            self._steps[i] = 0
            self._closest[i] = math.inf

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float64)

    def _decide(self, i: int, action: np.ndarray) -> int | None:
        """Env ``i``'s schedule after ``action``; the control step to stop at (None: its end)."""
        env0, d = self.envs[0], self.decider
        if self._agents[i] is None:
            agent = d.agent(action, self._first[i], env0.control_dt, env0.v_max)
            self._agents[i] = agent
            return d.decision_step(agent.phases, env0.control_dt)
        phases = d.revise(self._agents[i].phases, action, self._first[i], env0.control_dt, env0.v_max)
        self._agents[i] = ScheduleAgent(phases, env0.control_dt, env0.v_max)
        return None

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(actions)")
        n = self.num_envs
        seen = self._obs.copy()               # what each action was chosen from
        stop = [self._decide(i, a) for i, a in enumerate(self._actions)]
        self._actions = None
        last: list[dict] = [{} for _ in range(n)]
        done = np.zeros(n, dtype=bool)
        active = list(range(n))
        while active:
            acts = np.stack([self._agents[i].action_at(int(self._steps[i])) for i in active])
            obs, _, terminated, truncated, infos = self.venv.step_each(active, acts)
            still = []
            for j, i in enumerate(active):
                self._steps[i] += 1
                d = infos[j].get("eye_distance")
                if d is not None:
                    self._closest[i] = min(self._closest[i], float(d))
                last[i] = infos[j]
                self._obs[i] = obs[j]
                if terminated[j] or truncated[j]:
                    done[i] = True
                elif stop[i] is None or self._steps[i] < stop[i]:
                    still.append(i)
            active = still
        rewards = np.zeros(n, dtype=np.float32)
        out_infos = [{} for _ in range(n)]
        for i in np.flatnonzero(done):
            info = dict(last[i])
            w = self.envs[i].task.weights
            clear = info.get("min_clearance") or {}
            rewards[i] = episode_score(bool(info.get("is_success")), min(clear.values(), default=0.0),
                                       self._closest[i], info.get("contact") is not None, w.success,
                                       w.contact)
            info.update(phases=self._agents[i].phases, closest=float(self._closest[i]),
                        steps=int(self._steps[i]), terminal_observation=seen[i],
                        **{"TimeLimit.truncated": False})
            out_infos[i] = info
        ended = [int(i) for i in np.flatnonzero(done)]
        if ended:
            obs, reset_infos = self.venv.reset_each(ended)
            for i, info in zip(ended, reset_infos):
                self.reset_infos[i] = info
            self._start(ended, obs)
        return self._obs.copy(), rewards, done, out_infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self):
        return [None] * self.num_envs


def schedule_vec_env(scene=None, n_envs: int = 1, seed: int | None = None, *,
                     decider: ScheduleAction | None = None, **env_kwargs) -> ScheduleVecEnv:
    """N piecing envs (``env_kwargs`` as ``gymnasium.make``'s) as a :class:`ScheduleVecEnv`,
    seeded ``seed + i`` at the first reset; the registered 40-step time limit. ``decider``
    None: :meth:`ScheduleAction.for_env` of the first env (Table 3, translated)."""
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the environment)
    from yarn_env.envs_registration import ENV_ID
    if "overrides" in env_kwargs:
        env_kwargs["overrides"] = tuple(env_kwargs["overrides"])
    native = gym.make_vec(ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point", scene=scene,
                          **env_kwargs)
    if decider is None:
        decider = ScheduleAction.for_env(native.envs[0])
    venv = ScheduleVecEnv(native, decider)
    if seed is not None:
        venv.seed(seed)
    return venv
