"""The scene's ``[env]`` table and its guide hook, as the environment reads them."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..envs_registration import DEFAULT_CONTROL_DT, DEFAULT_MAX_EPISODE_TIME
from ..errors import SceneError, unknown_key_error
from ..scene import Scene
from ..bodies.load import hook_of
from .task import RewardWeights

__all__ = ["EnvSettings", "TaskSettings", "load_hook"]

#: the success rules of ``[task] success``
SUCCESS_RULES = ("rested", "threaded")
#: how long the yarn must stay threaded through the eye for ``"rested"`` [s]
SETTLE_TIME = 0.03


@dataclass(frozen=True)
class TaskSettings:
    """The scene's ``[task]`` table: which rule judges piecing.

    Attributes
    ----------
    success : str
        ``"rested"`` (the paper's rule): the yarn's centre line threads the eye's disc inside
        the rim for ``settle_time`` without a break, and the yarn never touched the hook's
        support arm; touching the eye's wire is allowed. ``"threaded"``: the centre line
        crosses the disc inside the rim less the yarn's radius and no part of the hook was
        ever touched (the rule for a scene without contact, where the yarn passes through
        the wire). Default: ``"rested"`` with ``effects.contact``, else ``"threaded"``.
    settle_time : float [s]
        Default :data:`SETTLE_TIME`.
    """

    success: str = "threaded"
    settle_time: float = SETTLE_TIME

    KEYS = ("success", "settle_time")

    @classmethod
    def from_scene(cls, scene: Scene) -> "TaskSettings":
        table = scene.raw.get("task", {})
        if not isinstance(table, Mapping):
            raise SceneError("task", table, 'a table, e.g. [task] success = "rested"')
        for key in table:
            if key not in cls.KEYS:
                raise unknown_key_error("task", key, cls.KEYS)
        default = "rested" if scene.effects.contact is not None else "threaded"
        rule = table.get("success", default)
        if rule not in SUCCESS_RULES:
            raise SceneError("task.success", rule, "one of " + ", ".join(map(repr, SUCCESS_RULES)))
        if rule == "rested" and scene.effects.contact is None:
            raise SceneError("task.success", rule, "'threaded' in a scene without effects.contact",
                             "without contact the yarn passes through the eye's wire")
        settle = table.get("settle_time", SETTLE_TIME)
        if (isinstance(settle, bool) or not isinstance(settle, (int, float))
                or not math.isfinite(settle) or settle < 0 or settle > 10):
            raise SceneError("task.settle_time", settle, "a number in [0, 10] [s]")
        return cls(rule, float(settle))


@dataclass(frozen=True)
class EnvSettings:
    """The scene's ``[env]`` table.

    Attributes
    ----------
    control_dt : float [s]
        Duration of one environment step (one action); default 0.01 s.
    max_episode_time : float [s]
        Episodes are truncated at this time; default 0.4 s.
    success_min_time : float [s]
        Earliest time at which the yarn may count as hooked; default 0 s.
    reward : RewardWeights
        The ``[env.reward]`` sub-table.
    """

    control_dt: float = DEFAULT_CONTROL_DT
    max_episode_time: float = DEFAULT_MAX_EPISODE_TIME
    success_min_time: float = 0.0
    reward: RewardWeights = field(default_factory=RewardWeights)

    KEYS = ("control_dt", "max_episode_time", "success_min_time", "reward")

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None) -> "EnvSettings":
        table = {} if table is None else table
        if not isinstance(table, Mapping):
            raise SceneError("env", table, "a table, e.g. [env] control_dt = 0.01")
        for key in table:
            if key not in cls.KEYS:
                raise unknown_key_error("env", key, cls.KEYS)
        kw: dict[str, Any] = {}
        for key, lo_open in (("control_dt", True), ("max_episode_time", True),
                             ("success_min_time", False)):
            if key in table:
                value = table[key]
                ok = (not isinstance(value, bool) and isinstance(value, (int, float))
                      and math.isfinite(value) and (value > 0 if lo_open else value >= 0))
                if not ok:
                    raise SceneError(f"env.{key}", value,
                                     "a finite number " + ("> 0" if lo_open else ">= 0") + " [s]")
                kw[key] = float(value)
        kw["reward"] = RewardWeights.from_table(table.get("reward"))
        settings = cls(**kw)
        if settings.success_min_time > settings.max_episode_time:
            raise SceneError("env.success_min_time", settings.success_min_time,
                             f"a time <= env.max_episode_time = {settings.max_episode_time:g} s "
                             "(no episode could succeed)")
        return settings


def load_hook(scene: Scene):
    """The :class:`~yarn_env.bodies.hook.Hook` of a scene's ``[hook]`` table.

    Raises
    ------
    SceneError
        If the table is missing or invalid (the message names the field).
    """
    return hook_of(scene.raw.get("hook"), scene.source)
