"""The base schedule of a residual policy: a named schedule, or that schedule translated
to the drawn scene.

A residual policy (Johannink et al. 2019, ``agents/residual.py``) sends at control step
``k`` the action :func:`~yarn_env.policies.schedules.residual_action` ``(base(k), a,
scale)``. :class:`ResidualBase` decides ``base``, once per episode, from the episode's
first observation:

* ``translate = None``: the named schedule of
  :data:`~yarn_env.policies.schedules.SCHEDULES` as written (``--residual table3``);
* ``translate`` a :class:`~yarn_env.policies.schedule_action.ScheduleAction` with
  ``translate = True``: the schedule that action plays at a zero action, i.e. the start
  moved to the observed eye and yarn start (its first phase's velocity gets ``(e - s) /
  duration_0``; the schedule policy's zero action, ``--residual-translate``).

This is the one implementation of the rule: the training wrapper
(``agents.residual.ResidualWrapper`` and its vector form) and the NumPy
:class:`~yarn_env.policies.policy.PolicyAgent` both call :meth:`ResidualBase.agent`.

A training run's ``config.json["residual"]`` holds it (:meth:`to_config`):
``{"schedule": NAME, "scale": S}``, with ``"translate": {ScheduleAction fields}`` for a
translated base.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import SceneError
from .schedule_action import ScheduleAction
from .schedules import SCHEDULES, ScheduleAgent, get_agent

__all__ = ["MAX_SCALE", "ResidualBase", "scale_ok"]

#: the largest residual scale: at 2 the policy reaches any action from any base
MAX_SCALE = 2.0


def scale_ok(scale) -> bool:
    """The rule for a residual scale ``S``: a finite number in ``(0, MAX_SCALE]`` (not a bool)."""
    return (not isinstance(scale, bool) and isinstance(scale, (int, float, np.floating, np.integer))
            and math.isfinite(scale) and 0.0 < scale <= MAX_SCALE)


@dataclass(frozen=True)
class ResidualBase:
    """The base schedule of a residual policy (module docstring).

    Attributes
    ----------
    schedule : str
        A name of :data:`~yarn_env.policies.schedules.SCHEDULES`.
    scale : float in (0, 2]
        The residual scale ``S``: the environment receives ``clip(base + S a, -1, 1)``.
    translate : ScheduleAction or None
        With ``translate = True`` and ``start = schedule``: the base is that action's
        schedule at a zero action in the episode's scene.
    """

    schedule: str = "table3"
    scale: float = 0.3
    translate: ScheduleAction | None = None

    def __post_init__(self):
        if self.schedule not in SCHEDULES:
            raise SceneError("residual.schedule", self.schedule, f"one of {sorted(SCHEDULES)}")
        if not scale_ok(self.scale):
            raise SceneError("residual.scale", self.scale, f"a finite number in (0, {MAX_SCALE:g}]")
        t = self.translate
        if t is not None:
            if not isinstance(t, ScheduleAction) or not t.translate or t.start != self.schedule:
                raise SceneError("residual.translate", t, f"None, or a ScheduleAction with translate = "
                                 f"True and start = {self.schedule!r}")
            if t.decisions != 1:
                raise SceneError("residual.translate.decisions", t.decisions, "1")

    def agent(self, observation, control_dt: float, v_max: float) -> ScheduleAgent:
        """The base schedule of the episode whose first observation is ``observation``
        ``(obs_dim,)`` (unused without ``translate``), as a
        :class:`~yarn_env.policies.schedules.ScheduleAgent` (``action_at(k)``: the base
        action of step ``k``, normalized by ``v_max``)."""
        if self.translate is None:
            return get_agent(self.schedule, control_dt, v_max)
        return self.translate.agent(np.zeros(self.translate.dim), observation, control_dt, v_max)

    def to_config(self) -> dict:
        """``config.json["residual"]``'s form (module docstring)."""
        out = {"schedule": self.schedule, "scale": float(self.scale)}
        if self.translate is not None:
            out["translate"] = self.translate.to_dict()
        return out

    @classmethod
    def from_config(cls, d: Mapping) -> "ResidualBase":
        """From :meth:`to_config`'s form; a missing or null ``translate`` is the plain schedule."""
        if not isinstance(d, Mapping) or "schedule" not in d or "scale" not in d:
            raise SceneError("residual", d, '{"schedule": NAME, "scale": S[, "translate": {...}]}')
        unknown = sorted(set(d) - {"schedule", "scale", "translate"})
        if unknown:
            raise SceneError(f"residual.{unknown[0]}", d[unknown[0]], "one of the keys schedule, scale, "
                             "translate")
        t = d.get("translate")
        return cls(d["schedule"], d["scale"], None if t is None else ScheduleAction.from_dict(t))
