"""Replay a scripted agent in the piecing environment (``yarn-env replay``).

Example::

    from yarn_env.piecing.replay import replay
    result = replay("scenes/paper_piecing.toml", "table3")
    result["success"], result["min_clearance_m"]
"""
from __future__ import annotations

import logging
import time

import numpy as np

from ..errors import YarnEnvError

log = logging.getLogger(__name__)

__all__ = ["replay", "make_agent", "record_motion"]


def make_agent(name: str, env):
    """The agent ``name`` for ``env``: a named schedule of
    :data:`yarn_env.piecing.schedules.SCHEDULES`, or ``"scene"`` for the scene file's own
    ``[gripper] schedule``.

    Raises :class:`~yarn_env.errors.YarnEnvError` for an unknown name or a
    schedule the environment cannot play (faster than ``v_max``, phases that are
    not whole control steps)."""
    from .schedules import ScheduleAgent, get_agent

    try:
        if name == "scene":
            phases = [(ph.velocity, ph.duration) for ph in env.scene.gripper.schedule]
            return ScheduleAgent(phases, env.control_dt, env.v_max)
        return get_agent(name, env.control_dt, env.v_max)
    except KeyError as exc:  # an unknown name: every name replay takes, and the hint
        from .schedules import SCHEDULES
        message = str(exc.args[0]).replace(str(sorted(SCHEDULES)),
                                           str([*sorted(SCHEDULES), "scene", "trained"]))
        raise YarnEnvError(f"--agent {name}: {message}") from None
    except ValueError as exc:  # a schedule the scene cannot play
        message = exc.args[0] if exc.args else str(exc)
        raise YarnEnvError(f"--agent {name}: {message}") from None


def _policy_agent(policy, env):
    """A :class:`~yarn_env.policy.PolicyAgent` of ``policy`` for ``env``, whose observations
    must be the policy's."""
    from ..policy import PolicyAgent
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


def record_motion(env, agent, path, caption: str, reached=None, gif_slowdown: float = 1.0):
    """Write a picture of ``agent``'s seeded episode in ``env`` (``render_mode="rgb_array"``):
    a GIF (every control step, or every few where the GIF's shortest frame delay needs it,
    played ``gif_slowdown`` times slower than real time) or, for a ``.png`` path, the
    episode's last frame (the yarn, the gripper's whole path and the eye view). The framing
    covers ``reached`` (the yarn's bounding box ``(2, 3)`` [m] over the episode; None: an
    extra run finds it) from the first frame on. Returns the path written."""
    from pathlib import Path

    from .render import gif_timing, speed_label, write_gif

    path = Path(path)
    if reached is None:
        reached = _episode(env, agent)[3]
    env.renderer.keep_in_view(reached)  # one framing for the whole episode
    if path.suffix.lower() == ".png":
        env.renderer.caption = caption
        frames = []
        _episode(env, agent, frames)  # every step drawn: the frames add up the gripper's path
        from PIL import Image
        Image.fromarray(frames[-1]).save(path, format="PNG")
        log.info("last frame written to %s (%s)", path, caption)
        return path
    stride, delay_ms, slowdown = gif_timing(env.control_dt, gif_slowdown)
    env.renderer.caption = f"{caption}; GIF {speed_label(slowdown)}"
    frames = []
    _episode(env, agent, frames, stride)
    write_gif(frames, path, fps=1000.0 / delay_ms)
    log.info("rollout GIF written to %s (%s)", path, env.renderer.caption)
    return path


def _shipped(overrides=()):
    """The shipped policy, the scene overrides and the env options it was trained with
    (its ``config.json["env_kwargs"]``; the given ``overrides`` after its own)."""
    from ..policy import load_policy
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
    (:func:`~yarn_env.piecing.schedules.phases_from_actions`) and the last ``info``."""
    from .env import YarnPiecingEnv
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


def replay(scene_path, agent_name: str, overrides=(), gif=None, gif_slowdown: float = 1.0) -> dict:
    """Run one episode of ``agent_name`` in the scene's environment.

    Parameters
    ----------
    scene_path : str or Path
        A scene with a ``[hook]`` table: a file, or the name of a bundled scene
        (:func:`yarn_env.bundled.resolve_scene`).
    agent_name : str
        ``"table3"``, ``"table3_late"``, ``"scene"`` (see :func:`make_agent`) or
        ``"trained"``: the policy shipped with the package (:mod:`yarn_env.policy`), in
        the environment options of its ``config.json``.
    overrides : sequence of str
        ``section.key=value`` scene overrides.
    gif : str or Path, optional
        Write a GIF of the rollout there: one frame per control step (every
        few steps where the GIF's shortest frame delay needs it), the last
        frame held 1 s, the agent, the scene and the GIF's speed in each
        frame's title. The episode is run
        a second time for the frames, framed from the start on the yarn's
        whole motion in the first run (the runs are identical: same seed).
    gif_slowdown : float
        The GIF plays this many times slower than real time (1: real time;
        the factor achieved, :func:`~yarn_env.piecing.render.gif_timing`, is the one
        in the title), > 0.

    Returns
    -------
    dict (JSON-serializable)
        ``success`` (bool: the yarn was hooked), ``contact`` (None or
        ``{"part": name, "t": s, "point": [x, y, z] m}``, the first contact
        and the touched part's surface point nearest the yarn), ``min_clearance_m``
        (per part, the least clearance over the episode [m]), ``steps``
        (control steps), ``t_end_s`` (simulated time at the end),
        ``reason`` (why the episode ended), ``episode_return``,
        ``eye_radial_distance_m`` (of the final crossing, None when not in the eye),
        ``wall_time_s`` (of the first run).
    """
    from .env import YarnPiecingEnv

    start = time.perf_counter()
    policy, kwargs = None, {}
    if agent_name == "trained":  # the shipped policy, in the environment it was trained in
        policy, overrides, kwargs = _shipped(overrides)
    env = YarnPiecingEnv(scene=scene_path, overrides=tuple(overrides or ()),
                         render_mode="rgb_array" if gif else None, **kwargs)
    try:
        if gif:   # a GIF the format cannot hold fails here, before the episode runs
            from .render import gif_timing
            try:
                gif_timing(env.control_dt, gif_slowdown)
            except ValueError as exc:
                raise YarnEnvError(f"--gif-slowdown: {exc}") from None
        agent = make_agent(agent_name, env) if policy is None else _policy_agent(policy, env)
        info, total, steps, reached = _episode(env, agent)
        wall = time.perf_counter() - start
        if gif:
            record_motion(env, agent, gif, f"{agent_name} in {env.scene.name}", reached, gif_slowdown)
    finally:
        env.close()
    radial = info.get("eye_radial_distance")
    return {
        "success": bool(info["is_success"]),
        "contact": info["contact"],
        "min_clearance_m": {k: float(v) for k, v in info["min_clearance"].items()},
        "steps": steps,
        "t_end_s": float(info["t"]),
        "reason": info.get("reason", ""),
        "episode_return": float(total),
        "eye_radial_distance_m": None if radial is None else float(radial),
        "wall_time_s": wall,
    }
