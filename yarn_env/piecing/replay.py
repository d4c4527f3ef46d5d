"""Replay a scripted agent in the piecing environment (``yarn-env replay``).

Example::

    from yarn_env.piecing.replay import replay
    result = replay("scenes/paper_piecing.toml", "table3")
    result["success"], result["min_clearance_m"]
"""
from __future__ import annotations

import logging
import time

log = logging.getLogger(__name__)

__all__ = ["replay", "make_agent"]


def make_agent(name: str, env):
    """The agent ``name`` for ``env``: a named schedule of :data:`agents.SCHEDULES`, or
    ``"scene"`` for the scene file's own ``[gripper] schedule``."""
    from agents import ScheduleAgent, get_agent

    if name == "scene":
        phases = [(ph.velocity, ph.duration) for ph in env.scene.gripper.schedule]
        return ScheduleAgent(phases, env.control_dt, env.v_max)
    return get_agent(name, env.control_dt, env.v_max)


def replay(scene_path, agent_name: str, overrides=(), gif=None) -> dict:
    """Run one episode of ``agent_name`` in the scene's environment.

    Parameters
    ----------
    scene_path : str or Path
        A scene with a ``[hook]`` table.
    agent_name : str
        ``"table3"``, ``"table3_late"`` or ``"scene"`` (see :func:`make_agent`).
    overrides : sequence of str
        ``section.key=value`` scene overrides.
    gif : str or Path, optional
        Write a GIF of the rollout there.

    Returns
    -------
    dict (JSON-serializable)
        ``success`` (bool: the yarn was hooked), ``contact`` (None or
        ``{"part": name, "t": s}``, the first contact), ``min_clearance_m``
        (per part, the least clearance over the episode [m]), ``steps``
        (control steps), ``t_end_s`` (simulated time at the end),
        ``reason`` (why the episode ended), ``episode_return``,
        ``eye_radial_distance_m`` (of the final crossing, None when not in the eye),
        ``wall_time_s``.
    """
    from .env import YarnPiecingEnv
    from .render import write_gif

    start = time.perf_counter()
    env = YarnPiecingEnv(scene=scene_path, overrides=tuple(overrides or ()),
                         render_mode="rgb_array" if gif else None)
    try:
        agent = make_agent(agent_name, env)
        obs, info = env.reset(seed=0)
        agent.reset()
        frames = [env.render()] if gif else None
        total, steps, done = 0.0, 0, False
        while not done:
            action, _ = agent.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            steps += 1
            done = terminated or truncated
            if frames is not None:
                frames.append(env.render())
        wall = time.perf_counter() - start
        if gif:
            path = write_gif(frames, gif, fps=min(25.0, 1.0 / env.control_dt))
            log.info("rollout GIF written to %s", path)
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
