"""Replay a scripted agent in the scene's environment (``yarn-env replay``): the piecing
environment, or the winding environment for a scene with ``[winding]``.

Example::

    from yarn_env.tools.replay import replay
    result = replay("scenes/paper_piecing.toml", "table3")
    result["success"], result["min_clearance_m"]
"""
from __future__ import annotations

import logging
import time

from ..errors import YarnEnvError
# the agents and the episode replay plays (yarn_env.policies.rollout), public here as before
from ..policies.rollout import (_Sent, _episode, _policy_agent, _shipped,  # noqa: F401
                                make_agent, shipped_rollout)

log = logging.getLogger(__name__)

__all__ = ["replay", "replay_winding", "make_agent", "record_motion"]


def record_motion(env, agent, path, caption: str, reached=None, gif_slowdown: float = 1.0):
    """Write a picture of ``agent``'s seeded episode in ``env`` (``render_mode="rgb_array"``):
    a GIF (every control step, or every few where the GIF's shortest frame delay needs it,
    played ``gif_slowdown`` times slower than real time) or, for a ``.png`` path, the
    episode's last frame (the yarn, the gripper's whole path and the eye view). The framing
    covers ``reached`` (the yarn's bounding box ``(2, 3)`` [m] over the episode; None: an
    extra run finds it) from the first frame on. Returns the path written."""
    from pathlib import Path

    from ..piecing.render import gif_timing, speed_label, write_gif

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


def _gif_timing(env, gif_slowdown: float) -> tuple:
    """:func:`~yarn_env.piecing.render.gif_timing` of ``env``'s control step, a GIF the format
    cannot hold a :class:`~yarn_env.errors.YarnEnvError` naming ``--gif-slowdown``."""
    from ..piecing.render import gif_timing
    try:
        return gif_timing(env.control_dt, gif_slowdown)
    except ValueError as exc:
        raise YarnEnvError(f"--gif-slowdown: {exc}") from None


def replay(scene_path, agent_name: str, overrides=(), gif=None, gif_slowdown: float = 1.0) -> dict:
    """Run one episode of ``agent_name`` in the scene's environment.

    Parameters
    ----------
    scene_path : str or Path
        A scene with a ``[hook]`` table: a file, or the name of a bundled scene
        (:func:`yarn_env.scene.bundled.resolve_scene`).
    agent_name : str
        ``"table3"``, ``"table3_late"``, ``"scene"`` (see :func:`make_agent`) or
        ``"trained"``: the policy shipped with the package (:mod:`yarn_env.policies.policy`), in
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
    from ..piecing.env import YarnPiecingEnv
    from ..scene import load_scene

    scene = load_scene(scene_path, overrides)
    if scene.winding is not None:   # the scene as loaded, its overrides applied
        return replay_winding(scene, agent_name, (), gif, gif_slowdown)
    start = time.perf_counter()
    policy, kwargs = None, {}
    if agent_name == "trained":  # the shipped policy, in the environment it was trained in
        policy, overrides, kwargs = _shipped(overrides)
    env = YarnPiecingEnv(scene=scene_path, overrides=tuple(overrides or ()),
                         render_mode="rgb_array" if gif else None, **kwargs)
    try:
        if gif:   # a GIF the format cannot hold fails here, before the episode runs
            _gif_timing(env, gif_slowdown)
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


def replay_winding(scene_path, agent_name: str, overrides=(), gif=None,
                   gif_slowdown: float = 1.0) -> dict:
    """One episode of ``agent_name`` (``"scripted"`` or ``"scene"``: the scene's own
    ``[gripper] schedule``, or a named schedule) in the winding environment
    (:mod:`yarn_env.winding.env`) of a scene with ``[winding]`` (``scene_path``: a file, a
    bundled scene's name or a loaded :class:`~yarn_env.scene.Scene`); with ``gif`` a GIF of it
    (the episode is run again for the frames: same seed, same motion).

    Returns a JSON-serializable dict: ``success``, ``reason``, ``turns``, ``min_advance_m``
    (None below one turn), ``peak_tension_N``, ``wound_length_m``, ``steps``, ``t_end_s``,
    ``episode_return``, ``wall_time_s``.
    """
    from ..piecing.render import speed_label, write_gif
    from ..winding.env import WindingEnv

    start = time.perf_counter()
    if agent_name == "trained":
        raise YarnEnvError("--agent trained: the shipped policy pieces the yarn through the "
                           "hook; for a [winding] scene use --agent scripted")
    env = WindingEnv(scene=scene_path, overrides=tuple(overrides or ()),
                     render_mode="rgb_array" if gif else None)
    try:
        stride = None
        if gif:
            stride, delay_ms, slowdown = _gif_timing(env, gif_slowdown)
        agent = make_agent(agent_name, env)
        info, total, steps, _ = _episode(env, agent)
        wall = time.perf_counter() - start
        if gif:
            frames = []
            _episode(env, agent, frames, stride)
            write_gif(frames, gif, fps=1000.0 / delay_ms)
            log.info("rollout GIF written to %s (%s in %s, %s)", gif, agent_name, env.scene.name,
                     speed_label(slowdown))
    finally:
        env.close()
    return {
        "success": bool(info["is_success"]),
        "reason": info.get("reason", ""),
        "turns": float(info["turns"]),
        "min_advance_m": info["min_advance"],
        "peak_tension_N": float(info["peak_tension"]),
        "wound_length_m": float(info["wound_length"]),
        "steps": steps,
        "t_end_s": float(info["t"]),
        "episode_return": float(total),
        "wall_time_s": wall,
    }
