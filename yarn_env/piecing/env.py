"""The Gymnasium environment: a gripper pulls the yarn through the guide hook.

Three roles (dm_control's split): the physics (:class:`~yarn_env.physics.model.Model`
and an integrator) knows nothing of the task; the task
(:class:`~yarn_env.piecing.task.PiecingTask`) computes contact, success and the
reward terms from centre-line samples; :class:`YarnPiecingEnv` only
orchestrates: action -> gripper velocity -> physics sub-steps (with a contact
check after each) -> task -> observation.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..runtime import warmup
from ..scene.bundled import scenes_dir
from ..envs_registration import DEFAULT_SCENE_NAME, ENV_ID, episode_steps
from ..errors import SceneError, SimulationError, ValidityError
from ..runtime.actions import clip_velocity_action
from ..runtime.simulate import ContactLog
from .env_settings import EnvSettings, load_hook  # noqa: F401  (EnvSettings: re-exported)
from ..solvers import make_integrator
from ..solvers.base import StepRecord
from ..physics.model import State, build_model
from ..scene import Scene, load_scene, with_changes
from ..runtime.validity import ValidityMonitor
from .task import TERM_NAMES, CentrelineSampler, PiecingTask, StepStatus

log = logging.getLogger(__name__)

__all__ = ["DEFAULT_SCENE", "ENV_ID", "EnvSettings", "YarnPiecingEnv", "load_hook"]

#: the bundled Case 2 scene (Li et al. 2019, Table 3) with its guide hook
#: (``scenes/paper_piecing.toml``; in a wheel, package data: :mod:`yarn_env.scene.bundled`)
DEFAULT_SCENE = scenes_dir() / f"{DEFAULT_SCENE_NAME}.toml"

#: bound [m/s] of the optional velocity observations (values beyond are clipped)
VELOCITY_BOUND = 50.0
#: samples per element of the centre-line handed to the task
SAMPLES_PER_ELEMENT = 4
#: physics sub-steps the integrator takes in one call before they are checked
RECORD_CAPACITY = 64


class YarnPiecingEnv(gym.Env):
    r"""Robotic yarn piecing: pull a yarn through a pigtail guide hook without touching it.

    ## Description
    A cotton yarn (Case 2 of Li, Wang, Ma & Wang 2019: 0.32 m, 0.66 mm,
    Table 2 material) lies straight along +X from the origin. Its x = L end is
    held by a robot gripper (position and gradients clamped); the other end is
    free. Gravity, longitudinal viscosity and air drag act on it; it is
    discretized by ANCF beam elements and integrated implicitly. The agent
    commands the gripper's velocity; the task is to bring the yarn into the
    eye of the guide hook through the pigtail's gap, never touching the hook.
    Without ``effects.contact`` (the bundled ``paper_piecing``) the yarn has no contact
    response, so any touch of the hook's wire (eye or support arm) ends the episode as a
    failure (``[task] success = "threaded"``). With it (``piecing_contact``) the yarn slides
    on the hook, and piecing is judged by the paper's rule (``"rested"``): the yarn passes
    the gap and rests inside the eye, touching the eye's wire as it may, and never touches
    the support arm. The paper's Table 3 schedule
    (``yarn_env.policies.schedules.get_agent("table3")``) solves both bundled scenes.

    All quantities are SI (m, s, m/s) in the world frame: X along the straight
    yarn, Z up (gravity -Z). The hook pose and size are in the scene's
    ``[hook]`` table (see :mod:`yarn_env.bodies.hook`).

    ## Action Space
    ``Box(-1, 1, (3,), float32)``: the gripper velocity divided by the scene's
    ``gripper.v_max`` (5 m/s in the bundled scene).

    | Num | Action                         | Min | Max | Unit          |
    |-----|--------------------------------|-----|-----|---------------|
    | 0   | gripper velocity v_x / v_max   | -1  | 1   | - (v in m/s)  |
    | 1   | gripper velocity v_y / v_max   | -1  | 1   | -             |
    | 2   | gripper velocity v_z / v_max   | -1  | 1   | -             |

    The velocity is held for one control step (``[env] control_dt``, 0.01 s);
    each new action is applied with ``model.set_drive_velocity(state, v,
    ramp)``, ``ramp = gripper.ramp`` [s] (0: a sharp change). Out-of-bound
    components (including +-inf) are clipped to [-1, 1]; an action with a NaN
    component raises ``ValueError``, and so does one of the wrong shape.
    The scene's own ``gripper.schedule`` is not used.

    ## Observation Space
    ``Box(low, high, (3 K + extra,) float32)``: the yarn at ``K`` material points
    (``[env] observation_points``, default 9), evenly spaced in arc length along the
    unstretched yarn, point 0 at the start end (the free end of the bundled scenes), the
    last at the far end (the gripper); at the default
    mesh of 8 elements (and 16, 32, ...) every point is a node, so a policy sees the same
    layout at every element count (``observation_points = 0``: every node, ``K =
    model.elements + 1``). By default ``extra = 0`` (27 entries); each option appends its
    block after the ones before it, in this order: ``observe_velocities=True`` ``3 K``,
    ``observe_hook=True`` 6, ``observe_time=True`` 1.

    | Num (default layout + options) | Observation                        | Unit | Bounds           |
    |--------------------------------|------------------------------------|------|------------------|
    | 3 i .. 3 i + 2                 | position (x, y, z) of point i      | m    | position box     |
    | next 3 K (observe_velocities)  | velocity of point i                | m/s  | +-50             |
    | next 3 (observe_hook)          | eye centre (``hook.eye.centre``)   | m    | position box     |
    | next 3 (observe_hook)          | eye normal (``hook.eye.normal``)   | unit | [-1, 1]          |
    | last 1 (observe_time)          | ``t / max_episode_time``           | -    | [0, 1 + dt / T]  |

    Positions are bounded per axis by the initial gripper position
    +- (1.5 L + v_max * max_episode_time) (the "position box"): no node can
    leave that box without a 50 % stretch; values are clipped to it.
    Velocities are clipped to +-50 m/s. The hook block is the pose of the
    episode's hook (with a ``[random]`` hook pose, the one drawn at ``reset``;
    constant within an episode); the eye centre is clipped to the position
    box like the nodes. The time ``t`` is the simulated time of the state
    (0 after ``reset``, ``k * control_dt`` after ``k`` steps, the contact time
    when a contact stopped the physics), so the last value is 1 when
    ``max_episode_time`` is a whole number of control steps, at most ``1 +
    control_dt / max_episode_time`` otherwise.

    ## Rewards
    ``reward = progress + clearance + contact + success + control``, every term
    in ``info["reward_terms"]`` (they sum exactly to the reward)::

        progress  = w_progress * (d_prev - d)        d: eye centre to yarn centre-line [m]
        clearance = -w_clearance * max(0, 1 - c / c0)  c: least clearance in the step [m]
        contact   = -w_contact on the step the hook is first touched
        success   = +w_success on the step the yarn is hooked
        control   = -w_control * |action|^2

    Defaults ``w_progress = 100 /m, w_clearance = 0.1, c0 = 2 mm,
    w_contact = 10, w_success = 10, w_control = 0.01``; the scene's
    ``[env.reward]`` table changes them (:class:`~yarn_env.piecing.task.RewardWeights`).

    ## Starting State
    The straight yarn at rest at ``t = 0`` (the scene's ``yarn.start`` and
    ``yarn.direction``). A scene with a ``[random]`` table (hook pose, yarn
    properties, the yarn's start; :mod:`yarn_env.piecing.randomize`) draws a new scene
    from ``self.np_random`` at every ``reset``; ``reset(seed=...)`` makes the
    draw reproducible. ``env.unwrapped.scene`` is the scene of the episode.

    ## Episode End
    *Terminated* when the yarn is hooked (``info["is_success"] = True``,
    ``info["reason"] = "success"``): under ``"threaded"``, at a control step at ``t >=
    success_min_time`` the yarn centre-line crosses the eye's open disc inside
    the rim less one yarn radius, with no contact so far; under ``"rested"``, it has
    crossed the disc inside the rim at every control step of the last ``settle_time`` (30
    ms) and the arm was never touched (:mod:`yarn_env.piecing.task`). Or when a part of
    the hook is touched that the rule forbids (any part under ``"threaded"``, the arm under
    ``"rested"``; checked at every physics sub-step by a conservative swept test; the
    physics stops at that sub-step, ``info["reason"] = "contact: <part>"``). *Truncated* at ``max_episode_time``
    (``"time_limit"``: after ``max_episode_steps = ceil(max_episode_time /
    control_dt)`` control steps, 40 in the bundled scene), when the yarn leaves the
    model's validity (a strain beyond :data:`~yarn_env.runtime.validity.STRAIN_LIMIT`:
    ``"model_invalid: <message>"``) or when the simulation fails (a
    :class:`~yarn_env.errors.SimulationError`: ``"blow_up: <message>"``; the
    last good observation is returned), and so when a reward term or the
    observation is not finite (``"non_finite: <what>"``, reward 0): the env
    never returns NaN or inf. Stepping an ended episode raises
    ``RuntimeError``: call ``reset()``.

    ## Info
    ``t`` [s], ``reward_terms``, ``is_success``, ``in_eye``, ``eye_distance`` [m],
    ``eye_radial_distance`` [m] (of the crossing; None when not in the eye),
    ``contact`` (None or ``{"part", "t", "point"}``: the first contact, its time [s] and
    the nearest point of the touched part's surface [m]: the contact that ended the
    episode), ``min_clearance`` (per part, over the episode) [m], ``reason`` (at the end),
    ``warnings`` (list of str: where the episode left the model's validity,
    :mod:`yarn_env.runtime.validity`; empty when it did not). With ``effects.contact`` also
    ``eye_contact`` (the first touch of the eye's wire, like ``contact``, or None) and
    ``contact_summary`` (``{"max_penetration" [m], "bodies_touched"}`` over the episode's
    sub-steps, as ``yarn-env simulate --json``'s ``contact``).

    ## Arguments
    ```python
    gymnasium.make("yarn_env/YarnPiecing-v0", scene=DEFAULT_SCENE, render_mode=None,
                   observe_velocities=False, overrides=(), max_episode_time=None,
                   observe_hook=False, observe_time=False)
    ```
    | Parameter            | Default                     | Description                              |
    |----------------------|-----------------------------|------------------------------------------|
    | `scene`              | `scenes/paper_piecing.toml` | scene file (or a loaded `Scene`)         |
    | `render_mode`        | `None`                      | `"rgb_array"` or `"human"` (Rendering)   |
    | `observe_velocities` | `False`                     | append the points' velocities            |
    | `overrides`          | `()`                        | `"section.key=value"` strings (`--set`)  |
    | `max_episode_time`   | `[env]` value or 0.4 s      | truncation time [s]                      |
    | `observe_hook`       | `False`                     | append the eye centre (3, m) and normal (3) |
    | `observe_time`       | `False`                     | append `t / max_episode_time` (1)        |

    ``scene`` may also be the name of a bundled scene (``"piecing_random"``;
    an existing file of that name wins). ``gymnasium.make`` adds a
    ``TimeLimit`` of the registered ``max_episode_steps`` (40: the default
    scene's limit), which ends an episode at the same step as the
    environment's own truncation. An episode longer than 40 steps (a larger
    ``max_episode_time`` or a scene with one) needs
    ``gymnasium.make(..., max_episode_steps=env.unwrapped.max_episode_steps)``
    (or ``-1``, no ``TimeLimit``), or the wrapper cuts it short.

    Physics sub-steps are the integrator's accepted steps (generalized-alpha:
    the scene's ``solver.dt``, or less where a step was cut; RK45: the
    control step split into chunks of at most ``solver.dt``); the contact
    check runs after every sub-step.

    ## Rendering
    ``render_mode="rgb_array"``: ``render()`` returns a ``(480, 960, 3) uint8``
    frame (:class:`~yarn_env.piecing.render.Renderer`): a 3D view framed on the yarn,
    the gripper's path and the hook, with a legend and the contact point
    marked once the hook is touched, and the eye seen along its normal.
    ``render_mode="human"``: ``reset()`` and every ``step()`` show the frame
    in a matplotlib window, paced to at most real time (drawing a frame takes
    longer than a 10 ms control step, so the window plays slower); ``render()``
    returns None. Where no window can open (no display: the backend matplotlib picks
    is Agg; or ``MPLBACKEND`` names a file backend) the env logs one warning
    (logger ``yarn_env.piecing.env``) and draws nothing; everything else runs
    as without rendering.

    ## Version History
    * v0: initial version (Case 2 scene, pigtail hook, Table 3 solvable;
      randomized scenes through ``[random]``; optional hook-pose and time
      observations, off by default).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}

    def __init__(self, scene: str | Path | Scene | None = None, render_mode: str | None = None,
                 observe_velocities: bool = False, overrides=(), max_episode_time: float | None = None,
                 observe_hook: bool = False, observe_time: bool = False):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            hint = ("; for a window use gymnasium.make(..., render_mode='human'), gymnasium's "
                    "HumanRendering on the 'rgb_array' frames (needs pygame: pip install "
                    "'yarn_env[viz]')" if render_mode == "human" else "")
            raise ValueError(f"render_mode = {render_mode!r}: expected None or one of "
                             f"{self.metadata['render_modes']}{hint}")
        warmup.start()   # a cold numba cache: the scene-independent kernels in a second process
        if isinstance(scene, Scene):
            scene = with_changes(scene, overrides) if overrides else scene
        else:
            scene = load_scene(DEFAULT_SCENE if scene is None else scene, overrides)
        self.scene = scene
        self.settings = scene.env
        if max_episode_time is None:
            max_episode_time = self.settings.max_episode_time
        if not (isinstance(max_episode_time, (int, float)) and not isinstance(max_episode_time, bool)
                and math.isfinite(max_episode_time) and max_episode_time > 0):
            raise ValueError(f"max_episode_time = {max_episode_time!r}: expected a number > 0 [s]")
        if self.settings.success_min_time > max_episode_time:
            raise ValueError(f"max_episode_time = {max_episode_time!r}: expected a time >= "
                             f"env.success_min_time = {self.settings.success_min_time:g} s "
                             "(no episode could succeed)")
        self.max_episode_time = float(max_episode_time)
        self.control_dt = self.settings.control_dt
        #: control steps after which an episode is truncated
        self.max_episode_steps = episode_steps(self.max_episode_time, self.control_dt)
        self.v_max = scene.gripper.v_max
        self.ramp = scene.gripper.ramp
        if self.ramp > self.control_dt:
            raise SceneError("gripper.ramp", self.ramp,
                             f"a ramp no longer than env.control_dt = {self.control_dt:g} s")
        self.render_mode = render_mode
        self.observe_velocities = bool(observe_velocities)
        self.observe_hook = bool(observe_hook)
        self.observe_time = bool(observe_time)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}

        from .randomize import check_ranges
        self.base_scene = scene
        self.ranges = scene.random
        check_ranges(scene, self.ranges, check=load_hook)
        self._build(scene)
        self.integrator.check_horizon(self.model, self.model.initial_state(), self.max_episode_time)

        n = self.n_points
        grip0 = self.model.q0[self.model.drive]
        half = 1.5 * scene.yarn.length + self.v_max * self.max_episode_time
        low = np.tile(grip0 - half, n)
        high = np.tile(grip0 + half, n)
        if self.observe_velocities:
            low = np.concatenate([low, np.full(3 * n, -VELOCITY_BOUND)])
            high = np.concatenate([high, np.full(3 * n, VELOCITY_BOUND)])
        if self.observe_hook:  # eye centre in the position box, unit normal
            low = np.concatenate([low, grip0 - half, np.full(3, -1.0)])
            high = np.concatenate([high, grip0 + half, np.full(3, 1.0)])
        if self.observe_time:  # t / T; the last step may end past T by < one control step
            low = np.concatenate([low, [0.0]])
            high = np.concatenate([high, [1.0 + self.control_dt / self.max_episode_time]])
        self._obs_low = low.astype(np.float32)
        self._obs_high = high.astype(np.float32)
        self.observation_space = spaces.Box(self._obs_low, self._obs_high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

        self.state: State | None = None
        self._steps = 0
        self._done = False
        self._last_obs: np.ndarray | None = None
        self._renderer = None
        self._window = None
        self._no_window = False

    def _build(self, scene: Scene) -> None:
        """Physics, hook and task of ``scene`` (at construction, and per episode
        when the scene declares ``[random]`` ranges)."""
        self.scene = scene
        self.model = build_model(scene)
        if self.model.drive.size != 3:
            raise SceneError("ends", f"{scene.ends.start}/{scene.ends.end}",
                             "one end of kind 'gripper' for the agent to drive")
        self.integrator = make_integrator(scene.solver)
        # generalized-alpha reports every accepted step to the contact check; RK45
        # only the end of an advance, so the env advances it in solver.dt chunks
        self._chunks = (max(1, math.ceil(self.control_dt / scene.solver.dt - 1e-9))
                        if scene.solver.integrator == "rk45" else 1)
        self.hook = load_hook(scene)
        rule = scene.task
        self.task = PiecingTask(self.hook, 0.5 * scene.yarn.diameter, self.settings.reward,
                                self.settings.success_min_time, rule.success, rule.settle_time)
        self.sampler = CentrelineSampler(self.model, SAMPLES_PER_ELEMENT)
        # the observed material points (``[env] observation_points``; 0: the nodes)
        k = self.settings.observation_points
        s = (np.linspace(0.0, scene.yarn.length, k) if k else
             np.arange(self.model.n_nodes) * self.model.l)
        self._points_map = np.ascontiguousarray(self.model.material_map(s))
        #: the yarn points the observation holds
        self.n_points = self._points_map.shape[0]
        # with effects.contact: the deepest penetration and the bodies touched over the
        # episode's sub-steps
        self._touch = ContactLog(self.model)
        self.validity = ValidityMonitor(self.model.n_nodes, self.model.l,
                                         self.integrator.reports_every_step, self.model.node_dof)
        self._record = StepRecord(RECORD_CAPACITY, self.model.n_dof)
        # the samples of the current state (row 0, ``_points``) and of the recorded sub-steps
        self._frames = np.empty((RECORD_CAPACITY + 1, self.sampler.n_samples, 3))
        self._points = self._frames[0]
        # the validity bounds of the recorded sub-steps (ValidityMonitor.bounds)
        self._bounds = (np.empty(RECORD_CAPACITY), np.empty(RECORD_CAPACITY, dtype=np.int64),
                        np.empty(RECORD_CAPACITY))

    # ------------------------------------------------------------------
    # the one place that uses self.np_random
    def _initial_state(self) -> State:
        """The start state of an episode: with ``[random]`` ranges in the scene, a
        new scene is drawn from ``self.np_random`` (:mod:`yarn_env.piecing.randomize`)."""
        if self.ranges:
            from .randomize import draw_scene
            self._build(draw_scene(self.base_scene, self.ranges, self.np_random))
        return self.model.initial_state()

    def _check_start(self) -> None:
        """Refuse a scene whose yarn starts touching the hook or already through its eye: a
        set-up error (an episode would end, or succeed, before its first action)."""
        from ..errors import SceneError
        from .eye import crosses_eye
        where = [round(float(x), 6) for x in self.hook.eye.centre]
        if self.task.contact is not None:
            part = self.task.contact["part"]
            raise SceneError("hook.position", where, "a hook clear of the yarn's start",
                             f"the yarn touches the hook's {part} at t = 0")
        if crosses_eye(self.hook, self._points, self.task.yarn_radius):
            raise SceneError("hook.position", where, "a yarn that starts outside the eye",
                             "the yarn's start already threads the eye at t = 0")

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = self._initial_state()
        self.integrator.reset()
        self.integrator.prepare(self.model, self.state)
        self.validity.reset(self.state.q)
        self._steps = 0
        self._done = False
        self.task.reset_episode(self.sampler(self.state.q, out=self._points))
        self._touch = ContactLog(self.model)
        self._check_start()
        obs = self._observation()
        self._last_obs = obs
        if self._renderer is not None:  # a randomized scene has a new hook and yarn
            self._renderer.reset(self.hook, self.scene)
        if self.render_mode == "human":
            self.render()
        info = {"t": 0.0, "is_success": False, "in_eye": False,
                "contact": self.task.contact, "min_clearance": dict(self.task.min_clearance)}
        return obs.copy(), info

    def _run_physics(self, t_target: float) -> None:
        """Advance the physics to ``t_target`` [s], checking validity and contact after
        every sub-step: the integrator runs up to :data:`RECORD_CAPACITY` sub-steps in
        one call, then their states are checked together. On the first contact the state
        is that of the sub-step where it happened (the physics stops there); raises the
        :class:`~yarn_env.errors.SimulationError` of the integrator or of the validity
        check that came first."""
        state, model, rec = self.state, self.model, self._record
        t0 = state.t
        for k in range(1, self._chunks + 1):
            t_chunk = t_target if k == self._chunks else t0 + (t_target - t0) * k / self._chunks
            reached = False
            while not reached:
                rec.clear()
                failure = None
                try:
                    reached = self.integrator.advance(model, state, t_chunk, record=rec)
                except SimulationError as exc:   # the sub-steps before it still count
                    failure = exc
                if self._observe_substeps(rec):
                    return
                if failure is not None:
                    raise failure
        state.t = t_target

    def _observe_substeps(self, rec: StepRecord) -> bool:
        """Validity and contact over the recorded sub-steps, in their order (validity first at
        each); True on a contact, with ``self.state`` set back to its sub-step."""
        n = rec.n
        if n == 0:
            return False
        frames = self._frames[:n + 1]   # (n + 1, n_samples, 3): the samples before, then at each
        np.matmul(self.sampler.W, rec.q[:n].reshape(n, -1, 3), out=frames[1:])
        peak, k_el, turn = self._bounds
        bounds = peak[:n], k_el[:n], turn[:n]
        stop = self.validity._bounds_into(rec.q[:n], *bounds)   # the first invalid sub-step
        hit = self.task._observe_frames(frames[:stop + 1], rec.t[:stop]) if stop else None
        last = n - 1 if hit is None and stop == n else (hit if hit is not None else stop)
        self.validity._observe(rec.t, rec.q, rec.v, self.integrator.steps - n + 1, last, *bounds)
        if self._touch.term is not None:
            for i in range(last + 1):
                self._touch.observe_q(rec.q[i], rec.v[i])
        self._points[...] = frames[last + 1]
        if hit is None:
            return False
        state = self.state
        state.t, state.q, state.v = float(rec.t[hit]), rec.q[hit].copy(), rec.v[hit].copy()
        return True

    def step(self, action):
        return self._step_checked(self._check_action(action))

    # the parts of a step; :mod:`yarn_env.piecing.vector_env` checks the actions of N envs,
    # then runs their _step_checked side by side
    def _step_checked(self, a: np.ndarray):
        """``step`` with the action ``a (3,)`` already checked and clipped (:meth:`_check_action`):
        the gripper velocity, the physics, then the task (:meth:`_finish_step`)."""
        return self._finish_step(a, self._advance_physics(self._apply_action(a)))

    def _check_action(self, action) -> np.ndarray:
        """The action ``(3,)`` clipped to [-1, 1] (float64); raises before anything
        changes when the episode cannot step or the action is malformed."""
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset()")
        return clip_velocity_action(action)

    def _apply_action(self, a: np.ndarray) -> float:
        """Set the gripper velocity ``v_max * a`` [m/s] (over ``ramp``); returns the
        end time [s] of this control step."""
        self.model.set_drive_velocity(self.state, self.v_max * a, self.ramp)
        return (self._steps + 1) * self.control_dt

    def _advance_physics(self, t_target: float) -> str | None:
        """Advance ``self.state`` to ``t_target`` [s] with the contact check after every
        sub-step (stopping at the first contact); returns None, or the reason the
        physics failed (``"model_invalid: ..."``, ``"blow_up: ..."``)."""
        try:
            self._run_physics(t_target)
        except ValidityError as exc:
            return f"model_invalid: {exc}"
        except SimulationError as exc:
            return f"blow_up: {exc}"
        return None

    def _finish_step(self, a: np.ndarray, reason: str | None):
        """Task evaluation, reward, observation, info and episode end of the step
        that applied the clipped action ``a`` and ended with ``reason``
        (:meth:`_advance_physics`); returns ``step``'s 5-tuple."""
        state = self.state
        self._steps += 1
        if reason is not None:  # the physics failed: last good observation, no reward
            self._done = True
            terms = {name: 0.0 for name in TERM_NAMES}
            info = self._info(None, terms)
            info["reason"] = reason
            return self._last_obs.copy(), 0.0, False, True, info

        status = self.task._evaluate(self._points, state.t)
        terms = self.task.reward_terms(status, a)
        reward = sum(terms.values())
        obs = self._observation()
        bad = [k for k, v in terms.items() if not math.isfinite(v)]
        if bad or not np.isfinite(obs).all():  # never hand a NaN or inf to the agent
            self._done = True
            info = self._info(None, {name: 0.0 for name in TERM_NAMES})
            what = ", ".join(f"reward term {k} = {terms[k]!r}" for k in bad) or "observation"
            info["reason"] = f"non_finite: {what} at t = {state.t:.6g} s"
            log.warning("episode truncated: %s", info["reason"])
            return self._last_obs.copy(), 0.0, False, True, info
        terminated = status.success or self.task.contact is not None
        truncated = not terminated and self._steps >= self.max_episode_steps
        info = self._info(status, terms)
        if terminated:
            info["reason"] = "success" if status.success else f"contact: {self.task.contact['part']}"
        elif truncated:
            info["reason"] = "time_limit"
        self._done = terminated or truncated
        self._last_obs = obs
        if self.render_mode == "human":
            self.render()
        return obs.copy(), float(reward), bool(terminated), bool(truncated), info

    # ------------------------------------------------------------------
    def _observation(self) -> np.ndarray:
        n = self.n_points
        c = self.model.n_centre
        obs = np.empty(self._obs_low.shape, dtype=np.float32)
        obs[: 3 * n].reshape(n, 3)[...] = self._points_map @ self.state.q[:c].reshape(-1, 3)
        i = 3 * n
        if self.observe_velocities:
            obs[i: i + 3 * n].reshape(n, 3)[...] = self._points_map @ self.state.v[:c].reshape(-1, 3)
            i += 3 * n
        if self.observe_hook:
            obs[i: i + 3] = self.hook.eye.centre
            obs[i + 3: i + 6] = self.hook.eye.normal
            i += 6
        if self.observe_time:
            obs[i] = self.state.t / self.max_episode_time
            i += 1
        # np.clip(obs, low, high), without its wrapper: a NaN stays NaN
        return np.minimum(np.maximum(obs, self._obs_low, out=obs), self._obs_high, out=obs)

    def _info(self, status: StepStatus | None, terms: dict) -> dict:
        task = self.task
        info = {
            "t": float(self.state.t),
            "reward_terms": terms,
            "is_success": bool(status is not None and status.success),
            "in_eye": bool(status is not None and status.in_eye),
            "eye_distance": float(status.eye_distance) if status is not None else None,
            "eye_radial_distance": (float(status.crossing.radial_distance)
                                    if status is not None and status.crossing is not None else None),
            "contact": None if task.contact is None else dict(task.contact),
            "min_clearance": dict(task.min_clearance),
            "warnings": self.validity.warnings(),
        }
        if self._touch.term is not None:
            info["eye_contact"] = None if task.eye_contact is None else dict(task.eye_contact)
            info["contact_summary"] = self._touch.summary()
        return info

    # ------------------------------------------------------------------
    @property
    def yarn_points(self) -> np.ndarray:
        """Centre-line samples ``(n_samples, 3)`` [m] of the current state (a copy)."""
        return self.sampler(self.state.q)

    @property
    def renderer(self):
        """The :class:`~yarn_env.piecing.render.Renderer` that draws the frames (made on first use;
        set its ``caption`` to label them)."""
        if self._renderer is None:
            from .render import Renderer
            self._renderer = Renderer(self.hook, self.scene)
        return self._renderer

    def render(self):
        """The current frame ``(480, 960, 3) uint8`` (``"rgb_array"``), or None after showing
        it in the window (``"human"``; see Rendering in the class docstring)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.state is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human" and self._human_window() is None:
            return None
        term = self._touch.term
        frame = self.renderer.draw(self.model.centreline(self.state.q, 16), self.state.t, self.task,
                                   gripper=self.state.q[self.model.drive],
                                   contacts=(None if term is None
                                             else term.contacts(self.state.q, self.state.v)))
        if self.render_mode == "rgb_array":
            return frame
        self._window.show(frame, self.control_dt)
        return None

    def _human_window(self):
        """The live window, or None (with one warning) where none can open."""
        if self._window is None and not self._no_window:
            from .render import FRAME_SIZE, LiveWindow
            try:
                self._window = LiveWindow(FRAME_SIZE, f"yarn_env: {self.scene.name}")
            except RuntimeError as exc:
                self._no_window = True
                log.warning("render_mode='human': %s; nothing is drawn (render() returns None). "
                            "Use render_mode='rgb_array' for frames, or `yarn-env replay ... "
                            "--gif FILE` for a GIF.", exc)
        return self._window

    def close(self):
        if self._window is not None:
            self._window.close()
            self._window = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
