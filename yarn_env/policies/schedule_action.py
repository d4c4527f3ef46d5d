"""A schedule decided by one action: the contextual form of a few-phase gripper schedule.

A *schedule policy* acts once per episode: from the first observation (the yarn at
rest and, with ``observe_hook``, the hook's eye pose) it returns one normalized vector
``a`` in ``[-1, 1]^(4 n_phases)``, and :class:`ScheduleAction` turns it into a
schedule about a named start (:data:`~yarn_env.policies.schedules.SCHEDULES`)::

    phase i:  v = v0_i + sigma_v * a[4 i : 4 i + 3]                          [m/s]
              steps = steps0_i + sigma_steps * a[4 i + 3]          [control steps]

With ``translate`` the start is first moved to the drawn scene: the physics does not
depend on where the yarn is (gravity is uniform, drag depends on velocities only), so
a scene whose eye and yarn start are both moved by ``D`` is hooked by the start
schedule moved by ``D``; where the eye moves by ``e`` and the yarn start by ``s`` the
first phase's velocity gets ``(e - s) / duration_0`` [m/s] added, which moves the
gripper by ``e - s`` during it (exact only where the added velocity leaves the yarn's
shape alone: the policy learns the rest). ``e`` and ``s`` are read from the
observation: the eye centre at ``eye_index`` (``observe_hook``), the yarn's free end
(node 0) at index 0, less ``eye_ref`` / ``start_ref`` (the scene's written values).

The velocities are clipped to ``[-v_max, v_max]`` and the steps rounded to whole
numbers in ``[1, max_phase_steps]``. The rest of the episode plays that schedule (zero
velocity after its end). A trained schedule policy is therefore a map from the scene
it sees to the planner's kind of plan, found in one network evaluation.

With ``decisions = 2`` the policy acts twice: at reset its action decides the whole
schedule as above, but only phase 0 of it is played as decided; at the end of phase 0
(:meth:`ScheduleAction.decision_step`) the policy sees the yarn again (its nodes have
moved by then as the drawn material makes them) and its second action ``a'`` decides
phases 1 .. n - 1 (:meth:`ScheduleAction.revise`: ``a'[4:]`` about the start's phases,
``a'[1:4]`` unused). One network makes both decisions; it tells them apart by the
observation (the straight yarn at rest, or the lifted one). With ``miss_below`` set,
``a'[0]`` is a go / no-go: below it the schedule ends with phase 0 (a clean miss: the
gripper stands still and the lifted yarn hangs more than 30 mm from the eye of
``piecing_random``'s draws), else ``a'[0]`` is unused too.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Mapping

import numpy as np

from ..errors import SceneError
from .schedules import SCHEDULES, Phase, ScheduleAgent

__all__ = ["ScheduleAction"]


@dataclass(frozen=True)
class ScheduleAction:
    """The schedule a normalized action decides (module docstring).

    Attributes
    ----------
    start : str
        A name of :data:`~yarn_env.policies.schedules.SCHEDULES`.
    sigma_v : float > 0 [m/s]
        Velocity change per unit of action.
    sigma_steps : float > 0 [control steps]
        Duration change per unit of action.
    max_phase_steps : int >= 1
        The longest phase [control steps].
    translate : bool
        Move the start to the observed eye and yarn start first.
    eye_index : int >= 3
        Index of the eye centre ``(3,)`` in the observation (``translate``).
    eye_ref, start_ref : (3,) [m]
        The eye centre and yarn start the start schedule is written for (``translate``).
    decisions : int, 1 or 2
        Actions per episode (module docstring): 1 decides the whole schedule at reset;
        2 decides phases 1 .. n - 1 again at the end of phase 0.
    miss_below : float in [-1, 1] or None
        With ``decisions = 2``: a second action whose ``a'[0]`` is below this value
        ends the schedule with phase 0 (a clean miss); None: never.
    """

    start: str = "table3"
    sigma_v: float = 0.5
    sigma_steps: float = 2.0
    max_phase_steps: int = 30
    translate: bool = False
    eye_index: int = 3
    eye_ref: tuple = (0.0, 0.0, 0.0)
    start_ref: tuple = (0.0, 0.0, 0.0)
    decisions: int = 1
    miss_below: float | None = None

    def __post_init__(self):
        if self.start not in SCHEDULES:
            raise SceneError("schedule.start", self.start, f"one of {sorted(SCHEDULES)}")
        for name in ("sigma_v", "sigma_steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise SceneError(f"schedule.{name}", v, "a finite number > 0")
        for name, lo in (("max_phase_steps", 1), ("eye_index", 3)):
            m = getattr(self, name)
            if isinstance(m, bool) or not isinstance(m, int) or m < lo:
                raise SceneError(f"schedule.{name}", m, f"an integer >= {lo}")
        if isinstance(self.decisions, bool) or self.decisions not in (1, 2):
            raise SceneError("schedule.decisions", self.decisions, "1 or 2 (actions per episode)")
        if self.decisions == 2 and len(SCHEDULES[self.start]) < 2:
            raise SceneError("schedule.decisions", 2, f"1: the start {self.start!r} has one phase")
        m = self.miss_below
        if m is not None and (isinstance(m, bool) or not isinstance(m, (int, float)) or not -1 <= m <= 1
                              or self.decisions != 2):
            raise SceneError("schedule.miss_below", m, "None, or a number in [-1, 1] with decisions = 2")
        if not isinstance(self.translate, bool):
            raise SceneError("schedule.translate", self.translate, "true or false")
        for name in ("eye_ref", "start_ref"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise SceneError(f"schedule.{name}", getattr(self, name), "3 finite numbers [m]")
            object.__setattr__(self, name, tuple(float(c) for c in v))

    @property
    def dim(self) -> int:
        """Length of the action vector: 4 per phase of the start."""
        return 4 * len(SCHEDULES[self.start])

    def base(self, observation, control_dt: float) -> np.ndarray:
        """The start as rows ``(v_x, v_y, v_z, steps)`` ``(n_phases, 4)``, translated to the
        scene of ``observation`` ``(obs_dim,)`` with ``translate``."""
        rows = np.array([[*v, d / control_dt] for v, d in SCHEDULES[self.start]], dtype=float)
        if self.translate:
            obs = np.asarray(observation, dtype=float).reshape(-1)
            i = self.eye_index
            if obs.shape[0] < i + 3:
                raise ValueError(f"observation of {obs.shape[0]} values: the eye centre is at "
                                 f"{i}..{i + 2} (train and run with observe_hook)")
            shift = (obs[i:i + 3] - self.eye_ref) - (obs[:3] - self.start_ref)
            rows[0, :3] += shift / (rows[0, 3] * control_dt)
        return rows

    def phases(self, action, observation, control_dt: float, v_max: float) -> tuple[Phase, ...]:
        """The schedule of ``action`` ``(dim,)`` (clipped to [-1, 1]) in the scene of
        ``observation`` (the episode's first)."""
        a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
        if a.shape != (self.dim,):
            raise ValueError(f"action of shape {a.shape}: expected ({self.dim},), 4 per phase of "
                             f"{self.start!r}")
        rows, a4 = self.base(observation, control_dt), a.reshape(-1, 4)
        rows[:, :3] += self.sigma_v * a4[:, :3]
        rows[:, 3] += self.sigma_steps * a4[:, 3]
        out = []
        for vx, vy, vz, n in rows:
            v = np.clip([vx, vy, vz], -v_max, v_max)
            steps = int(np.clip(round(n), 1, self.max_phase_steps))
            out.append((tuple(float(c) + 0.0 for c in v), round(steps * control_dt, 12)))
        return tuple(out)

    def agent(self, action, observation, control_dt: float, v_max: float) -> ScheduleAgent:
        """A :class:`~yarn_env.policies.schedules.ScheduleAgent` playing :meth:`phases`."""
        return ScheduleAgent(self.phases(action, observation, control_dt, v_max), control_dt, v_max)

    def decision_step(self, phases, control_dt: float) -> int | None:
        """The control step at which the second action is taken (the end of phase 0 of
        ``phases``, the schedule of the first), or None with ``decisions = 1``."""
        if self.decisions == 1:
            return None
        return int(round(phases[0][1] / control_dt))

    def revise(self, phases, action, observation, control_dt: float, v_max: float) -> tuple[Phase, ...]:
        """The schedule after the second action ``action`` ``(dim,)``: phase 0 of ``phases``
        (the first action's schedule, already played), then phases 1 .. n - 1 of
        :meth:`phases` of ``action`` (``observation`` the episode's first; those phases
        do not depend on it); only phase 0 where ``action[0] < miss_below``."""
        if self.miss_below is not None and float(np.asarray(action).reshape(-1)[0]) < self.miss_below:
            return (tuple(phases[0]),)
        return (tuple(phases[0]),) + self.phases(action, observation, control_dt, v_max)[1:]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["eye_ref"], d["start_ref"] = list(self.eye_ref), list(self.start_ref)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "ScheduleAction":
        """From :meth:`to_dict`'s form (a training run's ``config.json["schedule"]``)."""
        if not isinstance(d, Mapping):
            raise SceneError("schedule", d, "a table of ScheduleAction fields")
        allowed = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise SceneError(f"schedule.{unknown[0]}", d[unknown[0]], f"one of the keys {sorted(allowed)}")
        kw = dict(d)
        for name in ("eye_ref", "start_ref"):
            if name in kw:
                kw[name] = tuple(kw[name])
        return cls(**kw)

    @classmethod
    def for_env(cls, env, start: str = "table3", translate: bool = True, **kw) -> "ScheduleAction":
        """The action of ``env`` (a :class:`~yarn_env.piecing.env.YarnPiecingEnv`): its
        observation layout and its base scene's eye and yarn start as the references."""
        if translate and not env.observe_hook:
            raise SceneError("schedule.translate", True, "false unless the environment observes "
                             "the hook (observe_hook=True)")
        n = env.n_points
        eye_index = 3 * n * (2 if env.observe_velocities else 1)
        spec = env.base_scene.hook
        eye_ref = tuple(env.hook.eye.centre if spec is None else spec.position)
        return cls(start=start, translate=translate, eye_index=eye_index, eye_ref=eye_ref,
                   start_ref=tuple(env.base_scene.yarn.start), **kw)
