"""Scripted gripper schedules as agents with stable-baselines3's ``predict``.

(``agents.schedules`` re-exports this module for ``python -m agents.*``.)

A :class:`ScheduleAgent` plays a list of constant-velocity phases: at its
``k``-th call (time ``t = k * control_dt``) it returns the velocity of the
phase in force, divided by ``v_max`` (the environment's action scaling).
After the last phase it returns zeros (the gripper stands still). It keeps
time by counting calls, so call :meth:`ScheduleAgent.reset` (or pass
``episode_start=True``) at the start of every episode.

Named schedules (velocities [m/s], durations [s])::

    table3       Li et al. (2019) Table 3, Case 2: (0, 1.5, 1.5) for 0.08,
                 (0, -4, 1) for 0.05, (0, -2, -0.4) for 0.05
    table3_late  the same with phase 1 held until 0.11 s: the yarn is lifted
                 too high and phase 2 sweeps it into the hook's support arm
    table3_pullback  Table 3, then the paper's pull-back: (-1, 0, 0) for 0.02 s, so that
                 the yarn that passed the gap comes to rest inside the eye, sliding on its
                 wire (for a scene with contact, ``piecing_contact``). Of eight directions
                 tried for 0.02 s, the one whose closest approach to the support arm, at
                 the worst of 8, 16 and 32 elements, is largest (0.55 mm; 3.1 / 1.1 / 0.55
                 mm); Table 3 alone slides into the arm at 32 elements
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["SCHEDULES", "ScheduleAgent", "get_agent", "phases_from_actions", "residual_action"]

Phase = tuple[tuple[float, float, float], float]

SCHEDULES: dict[str, tuple[Phase, ...]] = {
    "table3": (
        ((0.0, 1.5, 1.5), 0.08),
        ((0.0, -4.0, 1.0), 0.05),
        ((0.0, -2.0, -0.4), 0.05),
    ),
    "table3_late": (
        ((0.0, 1.5, 1.5), 0.11),
        ((0.0, -4.0, 1.0), 0.05),
        ((0.0, -2.0, -0.4), 0.05),
    ),
    "table3_pullback": (
        ((0.0, 1.5, 1.5), 0.08),
        ((0.0, -4.0, 1.0), 0.05),
        ((0.0, -2.0, -0.4), 0.05),
        ((-1.0, 0.0, 0.0), 0.02),
    ),
}


class ScheduleAgent:
    """Plays constant-velocity phases as normalized actions.

    Parameters
    ----------
    phases : sequence of (velocity (3,) [m/s], duration [s])
        Each duration must be a whole number of control steps.
    control_dt : float [s]
        The environment's control step.
    v_max : float [m/s]
        The environment's action scale; every velocity component must be
        within ``[-v_max, v_max]``.

    Attributes
    ----------
    steps : int
        Calls since the last reset.
    n_steps : int
        Control steps of the whole schedule.
    """

    def __init__(self, phases: Sequence[Phase], control_dt: float = 0.01, v_max: float = 5.0) -> None:
        if not control_dt > 0 or not v_max > 0:
            raise ValueError(f"control_dt = {control_dt!r}, v_max = {v_max!r}: expected numbers > 0")
        self.control_dt = float(control_dt)
        self.v_max = float(v_max)
        actions, counts = [], []
        for i, (velocity, duration) in enumerate(phases):
            v = np.asarray(velocity, dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"phase {i}: velocity {velocity!r}: expected 3 finite numbers [m/s]")
            if np.abs(v).max() > self.v_max * (1 + 1e-12):
                raise ValueError(f"phase {i}: velocity {velocity!r} exceeds v_max = {v_max:g} m/s")
            n = round(duration / self.control_dt)
            if n < 1 or abs(n * self.control_dt - duration) > 1e-9 * max(1.0, duration):
                raise ValueError(f"phase {i}: duration {duration!r} s is not a whole number of "
                                 f"control steps of {control_dt:g} s")
            actions.append((v / self.v_max).astype(np.float32))
            counts.append(n)
        self.phases = tuple((tuple(map(float, v)), float(d)) for v, d in phases)
        self._actions = actions
        self._ends = np.cumsum(counts).tolist()
        self.n_steps = int(self._ends[-1]) if self._ends else 0
        self.steps = 0

    def reset(self) -> None:
        """Start the schedule again from ``t = 0``."""
        self.steps = 0

    def action_at(self, k: int) -> np.ndarray:
        """Normalized action (3,) float32 of control step ``k``."""
        for action, end in zip(self._actions, self._ends):
            if k < end:
                return action.copy()
        return np.zeros(3, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Like stable-baselines3's ``predict``: ``(action, state)``.

        ``observation`` is only used for its batch shape: with a 2-D batch
        ``(n_envs, obs_dim)`` the same action is returned for every row.
        ``episode_start`` (a bool or array of bools) restarts the schedule.
        """
        if episode_start is not None and np.any(episode_start):
            self.reset()
        action = self.action_at(self.steps)
        self.steps += 1
        obs = np.asarray(observation) if observation is not None else None
        if obs is not None and obs.ndim == 2:
            action = np.tile(action, (obs.shape[0], 1))
        return action, state


def get_agent(name: str, control_dt: float = 0.01, v_max: float = 5.0) -> ScheduleAgent:
    """The named schedule of :data:`SCHEDULES` as a :class:`ScheduleAgent`."""
    if name not in SCHEDULES:
        import difflib
        close = difflib.get_close_matches(name, SCHEDULES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise KeyError(f"unknown agent {name!r}: expected one of {sorted(SCHEDULES)}{hint}")
    return ScheduleAgent(SCHEDULES[name], control_dt, v_max)


def residual_action(base: np.ndarray, action: np.ndarray, scale: float) -> np.ndarray:
    """The environment action (3,) float64 of a residual policy (Johannink et al. 2019):
    ``clip(base + scale * clip(action, -1, 1), -1, 1)``, ``base`` the schedule's normalized
    action at the step."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.clip(np.asarray(base, dtype=np.float64) + scale * a, -1.0, 1.0)


def phases_from_actions(actions: np.ndarray, control_dt: float, v_max: float) -> tuple[Phase, ...]:
    """The schedule that plays normalized ``actions`` ``(steps, 3)`` (a rollout's): runs of
    equal actions merged into one phase each, velocities ``v_max * action`` [m/s]."""
    a = np.clip(np.asarray(actions, dtype=float), -1.0, 1.0)
    if a.ndim != 2 or a.shape[1] != 3 or len(a) == 0:
        raise ValueError(f"actions of shape {a.shape}: expected (steps >= 1, 3)")
    out, run = [], 1
    for k in range(1, len(a) + 1):
        if k < len(a) and np.array_equal(a[k], a[k - 1]):
            run += 1
            continue
        out.append((tuple(float(c) for c in v_max * a[k - 1]), round(run * control_dt, 12)))
        run = 1
    return tuple(out)
