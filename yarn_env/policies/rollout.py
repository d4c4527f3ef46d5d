"""An agent's seeded episode in the piecing environment: the agent of a name
(:func:`make_agent`), the shipped trained agent in the options it was trained with, and its
rollout as a schedule (:func:`shipped_rollout`, ``yarn-env plan --start trained``).
``yarn-env replay`` (:mod:`yarn_env.tools.replay`) plays and records them."""
from __future__ import annotations

import numpy as np

from ..errors import YarnEnvError

__all__ = ["make_agent", "shipped_rollout"]


def make_agent(name: str, env):
    """The agent ``name`` for ``env``: a named schedule of
    :data:`yarn_env.policies.schedules.SCHEDULES`, or ``"scene"`` (also ``"scripted"``, the
    scene's scripted baseline) for the scene file's own ``[gripper] schedule``.

    Raises :class:`~yarn_env.errors.YarnEnvError` for an unknown name or a
    schedule the environment cannot play (faster than ``v_max``, phases that are
    not whole control steps)."""
    from .schedules import ScheduleAgent, get_agent

    try:
        if name in ("scene", "scripted"):   # the scene's own schedule: its scripted baseline
            phases = [(ph.velocity, ph.duration) for ph in env.scene.gripper.schedule]
            return ScheduleAgent(phases, env.control_dt, env.v_max)
        return get_agent(name, env.control_dt, env.v_max)
    except KeyError as exc:  # an unknown name: every name replay takes, and the hint
        from .schedules import SCHEDULES
        message = str(exc.args[0]).replace(str(sorted(SCHEDULES)),
                                           str([*sorted(SCHEDULES), "scene", "scripted", "trained"]))
        raise YarnEnvError(f"--agent {name}: {message}") from None
    except ValueError as exc:  # a schedule the scene cannot play
        message = exc.args[0] if exc.args else str(exc)
        raise YarnEnvError(f"--agent {name}: {message}") from None


def _policy_agent(policy, env):
    """A :class:`~yarn_env.policies.policy.PolicyAgent` of ``policy`` for ``env``, whose observations
    must be the policy's."""
    from .policy import PolicyAgent
    if env.observation_space.shape != (policy.obs_dim,):
        raise YarnEnvError(f"--agent trained: the policy observes {policy.obs_dim} values, the "
                           f"environment gives {env.observation_space.shape[0]}")
    return PolicyAgent(policy, env.control_dt, env.v_max)


def _episode(env, agent, frames=None, stride: int = 1):
    """One seeded episode of ``agent``; with ``frames`` (a list) the first frame, every
    ``stride``-th and the last are appended to it.

    Returns the last ``info``, the return, the steps and the yarn's bounding box
    over the episode ``(2, 3)`` [m] (low and high corners).
    """
    obs, info = env.reset(seed=0)
    agent.reset()
    if frames is not None:
        frames.append(env.render())
    lo = hi = env.yarn_points
    lo, hi = lo.min(axis=0), hi.max(axis=0)
    total, steps, done = 0.0, 0, False
    while not done:
        action, _ = agent.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        done = terminated or truncated
        pts = env.yarn_points
        lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
        if frames is not None and (done or steps % stride == 0):
            frames.append(env.render())
    return info, total, steps, np.vstack([lo, hi])


def _shipped(overrides=()):
    """The shipped policy, the scene overrides and the env options it was trained with
    (its ``config.json["env_kwargs"]``; the given ``overrides`` after its own)."""
    from .policy import load_policy
    policy = load_policy("trained")
    opts = dict(policy.config.get("env_kwargs") or {})
    overrides = tuple(opts.pop("overrides", ())) + tuple(overrides or ())
    kwargs = {k: opts[k] for k in ("observe_hook", "observe_time", "observe_velocities") if k in opts}
    return policy, overrides, kwargs


class _Sent:
    """An agent whose actions are recorded (``actions``: ``(3,)`` arrays)."""

    def __init__(self, agent):
        self.agent, self.actions = agent, []

    def reset(self):
        self.agent.reset()

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        action, state = self.agent.predict(observation, state, episode_start, deterministic)
        self.actions.append(np.array(action, dtype=np.float64))
        return action, state


def shipped_rollout(scene) -> tuple[tuple, dict]:
    """The shipped trained agent's episode on ``scene`` (a :class:`~yarn_env.scene.Scene`
    or a path; ``reset(seed=0)``), in the environment options it was trained with: the
    schedule that plays the actions it sent
    (:func:`~yarn_env.policies.schedules.phases_from_actions`) and the last ``info``."""
    from ..piecing.env import YarnPiecingEnv
    from .schedules import phases_from_actions

    policy, overrides, kwargs = _shipped()
    env = YarnPiecingEnv(scene=scene, overrides=overrides, **kwargs)
    try:
        agent = _Sent(_policy_agent(policy, env))
        info = _episode(env, agent)[0]
        phases = phases_from_actions(np.array(agent.actions), env.control_dt, env.v_max)
    finally:
        env.close()
    return phases, info
