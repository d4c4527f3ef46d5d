"""The winding environment: the robot arm lays the yarn onto a spinning bobbin that holds
its far end (``yarn_env/YarnWinding-v0``, the paper's Figure 13 a).

The scene (``scenes/winding.toml``) has a cylinder in ``[[bodies]]`` that spins
(``angular_velocity``) and holds one end of the yarn (``[ends] start = { body = "bobbin"
}``), the gripper at the other end, frictional contact, and a ``[winding]`` table
(:class:`~yarn_env.scene.task_spec.WindingSpec`).

- **Action** ``(3,)`` in ``[-1, 1]``: the gripper velocity / ``gripper.v_max``, held for one
  control step (``[env] control_dt``), as in the piecing environment.
- **Observation** ``(3 K + 2,)``: the yarn at ``K = [env] observation_points`` material
  points (evenly spaced in arc length from the held end; 0: the nodes) [m], the tension
  the gripper feels as a fraction of ``yarn.breaking_force`` (clipped to [0, 2]: a robot's
  tension sensor), and the time as a fraction of ``[env] max_episode_time``.
- **Reward**: the turns the bobbin gained this step (the wound run's turns,
  :mod:`yarn_env.winding.measure`), plus 10 on success, minus 10 on a failure.
- **Success** (the episode terminates): the bobbin holds at least ``[winding] turns`` turns
  (1.5) within its length, side by side (the least axial advance per turn at least
  ``min_advance``, default the yarn's diameter: the gripper traverses along the axis), with
  the yarn's tension below its breaking force at every sub-step so far.
- **Failure** (terminates): ``"broke"`` (the tension reached ``yarn.breaking_force``),
  ``"crossing"`` (a full turn lies on the one before: advance below ``min_advance``),
  ``"off_bobbin"`` (wound yarn beyond the bobbin's length). A failed physics step truncates
  the episode with ``"blow_up: ..."`` as in the piecing environment; the time limit
  truncates it with ``"time_limit"``.
- ``info``: ``t``, ``is_success``, ``reason`` at the end, ``turns``, ``wound_length``,
  ``min_advance``, ``tension`` and ``peak_tension`` [N], ``gripper_force`` [N] (3,).
"""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..envs_registration import episode_steps
from ..errors import SceneError, SimulationError
from ..physics.budget import gripper_force
from ..physics.model import build_model
from ..runtime.actions import clip_velocity_action
from ..scene import Scene, load_scene, with_changes
from ..solvers import make_integrator
from ..solvers.base import StepRecord
from .measure import WindingMeasure, WindingState

__all__ = ["WindingEnv", "DEFAULT_SCENE", "SUCCESS_BONUS", "FAILURE_PENALTY"]

#: the bundled scene an environment made without ``scene=`` plays
DEFAULT_SCENE = "winding"
SUCCESS_BONUS = 10.0
FAILURE_PENALTY = 10.0
#: sub-steps recorded per integrator call (the tension is checked at each)
RECORD_CAPACITY = 64
#: the tension fraction the observation holds at most
TENSION_OBS_MAX = 2.0


class WindingEnv(gym.Env):
    """Wind the yarn onto the bobbin (module docstring).

    Parameters
    ----------
    scene : path, bundled scene name or :class:`~yarn_env.scene.Scene` (default ``winding``)
    render_mode : None or ``"rgb_array"`` (two views: along the bobbin's axis and across it)
    overrides : ``section.key=value`` scene overrides
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, scene=None, render_mode: str | None = None, overrides=()):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        if isinstance(scene, Scene):
            scene = with_changes(scene, overrides) if overrides else scene
        else:
            scene = load_scene(DEFAULT_SCENE if scene is None else scene, overrides)
        if scene.winding is None:
            raise SceneError("winding", "<missing>", "a [winding] table (the bobbin, the turns) "
                             "for the winding environment")
        self.base_scene = scene
        self.ranges = scene.random
        self.render_mode = render_mode
        self.settings = scene.env
        self.control_dt = self.settings.control_dt
        self.max_episode_time = self.settings.max_episode_time
        self.max_episode_steps = episode_steps(self.max_episode_time, self.control_dt)
        self.v_max = scene.gripper.v_max
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self._build(scene)
        n = self.n_points
        half = 1.5 * scene.yarn.length + self.v_max * self.max_episode_time
        centre = np.asarray(self.bobbin.center)
        low = np.concatenate([np.tile(centre - half, n), [0.0, 0.0]])
        high = np.concatenate([np.tile(centre + half, n),
                               [TENSION_OBS_MAX, 1.0 + self.control_dt / self.max_episode_time]])
        self._obs_low, self._obs_high = low.astype(np.float32), high.astype(np.float32)
        self.observation_space = spaces.Box(self._obs_low, self._obs_high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.state = None
        self._done = False
        self._steps = 0

    # ------------------------------------------------------------------
    def _build(self, scene: Scene) -> None:
        self.scene = scene
        self.winding = scene.winding
        self.model = build_model(scene)
        self.integrator = make_integrator(scene.solver)
        self.bobbin = next(b for b in scene.bodies if b.name == self.winding.bobbin)
        held = next(side for side, hold in scene.ends.holds() if hold.body == self.bobbin.name)
        self.measure = WindingMeasure(self.model, self.bobbin, held, self.winding.lay_tolerance)
        self.min_advance = (scene.yarn.diameter if self.winding.min_advance is None
                            else self.winding.min_advance)
        self.breaking_force = scene.yarn.breaking_force
        k = self.settings.observation_points
        length = scene.yarn.length
        s = np.linspace(0.0, length, k) if k else np.arange(self.model.n_nodes) * self.model.l
        if held == "end":
            s = length - s
        self._points_map = np.ascontiguousarray(self.model.material_map(s))
        self.n_points = self._points_map.shape[0]
        self._record = StepRecord(RECORD_CAPACITY, self.model.n_dof)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if self.ranges:
            from ..piecing.randomize import draw_scene
            self._build(draw_scene(self.base_scene, self.ranges, self.np_random))
        self.state = self.model.initial_state()
        self.integrator.reset()
        self.integrator.prepare(self.model, self.state)
        self._done = False
        self._steps = 0
        self._wound = self.measure(self.state.q, 0.0)
        self._peak = self._wound.tension
        force = self._gripper_force()
        return self._observation(force), self._info(self._wound, force)

    def step(self, action):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset()")
        a = clip_velocity_action(action)
        self.model.set_drive_velocity(self.state, self.v_max * a, self.scene.gripper.ramp)
        self._steps += 1
        t_target = self._steps * self.control_dt
        failure = None
        try:
            self._advance(t_target)
        except SimulationError as exc:
            failure = f"blow_up: {exc}"
        if failure is not None:
            self._done = True
            force = self._gripper_force()
            info = self._info(self._wound, force)
            info["reason"] = failure
            return self._observation(force), 0.0, False, True, info
        before = self._wound
        now = self.measure(self.state.q, self.state.t)
        self._wound = now
        reward = now.turns - before.turns
        reason = self._verdict(now)
        terminated = reason is not None
        success = reason == "success"
        if terminated:
            reward += SUCCESS_BONUS if success else -FAILURE_PENALTY
        truncated = not terminated and self._steps >= self.max_episode_steps
        if truncated:
            reason = "time_limit"
        self._done = terminated or truncated
        force = self._gripper_force()
        info = self._info(now, force, success)
        if reason is not None:
            info["reason"] = reason
        return self._observation(force), float(reward), terminated, truncated, info

    def _advance(self, t_target: float) -> None:
        """The physics to ``t_target`` [s], the peak tension over every sub-step."""
        rec = self._record
        reached = False
        while not reached:
            rec.clear()
            try:
                reached = self.integrator.advance(self.model, self.state, t_target, record=rec)
            finally:
                for i in range(rec.n):
                    self._peak = max(self._peak, self.measure.tension(rec.q[i], rec.t[i]))
        self.state.t = t_target

    def _verdict(self, w: WindingState) -> str | None:
        """``"success"``, a failure's name, or None while the winding goes on."""
        if self._peak >= self.breaking_force:
            return "broke"
        if not w.within_length:
            return "off_bobbin"
        if w.turns >= 1.0 and w.min_advance < self.min_advance:
            return "crossing"
        if w.turns >= self.winding.turns:
            return "success"
        return None

    # ------------------------------------------------------------------
    def _observation(self, force) -> np.ndarray:
        """The observation at the current state; ``force (3,)`` [N] the gripper's on the yarn."""
        n = self.n_points
        obs = np.empty(self._obs_low.shape, dtype=np.float32)
        c = self.model.n_centre
        obs[:3 * n].reshape(n, 3)[...] = self._points_map @ self.state.q[:c].reshape(-1, 3)
        obs[3 * n] = min(float(np.linalg.norm(force)) / self.breaking_force, TENSION_OBS_MAX)
        obs[3 * n + 1] = self.state.t / self.max_episode_time
        return np.minimum(np.maximum(obs, self._obs_low, out=obs), self._obs_high, out=obs)

    def _gripper_force(self) -> np.ndarray:
        return (np.zeros(3) if self.state.acc is None
                else gripper_force(self.model, self.state))

    def _info(self, w: WindingState, force, success: bool = False) -> dict:
        return {"t": float(self.state.t), "is_success": bool(success), "turns": w.turns,
                "wound_length": w.wound_length,
                "min_advance": None if math.isinf(w.min_advance) else w.min_advance,
                "tension": w.tension, "peak_tension": float(self._peak),
                "gripper_force": [float(x) for x in force]}

    @property
    def yarn_points(self) -> np.ndarray:
        """Centre-line samples ``(n, 3)`` [m] of the current state, from the held end."""
        return self.measure.points(self.state.q)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import draw
        return draw(self)
