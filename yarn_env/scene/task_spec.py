"""The scene's task sections as frozen, validated specs: ``[env]`` (with ``[env.reward]``),
``[task]`` and ``[random]``.

:func:`yarn_env.scene.parse_scene` builds them with the rest of the scene
(``Scene.env``, ``Scene.task``, ``Scene.random``), so a wrong value is an error when the
scene is loaded, whichever command reads it; the task and the environment
(:mod:`yarn_env.piecing`) read the specs, never the TOML tables.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from ..envs_registration import DEFAULT_CONTROL_DT, DEFAULT_MAX_EPISODE_TIME
from ..errors import SceneError, unknown_key_error
from ..scene_fields import _check_keys, _float

__all__ = ["ALLOWED_SECTIONS", "EnvSettings", "Range", "RewardWeights", "SETTLE_TIME", "WindingSpec",
           "SUCCESS_RULES", "TaskSettings", "parse_ranges"]

#: the success rules of ``[task] success``
SUCCESS_RULES = ("rested", "threaded")
#: how long the yarn must stay threaded through the eye for ``"rested"`` [s]
SETTLE_TIME = 0.03
#: the material points of the observation by default (``[env] observation_points``)
OBSERVATION_POINTS = 9
#: the most material points an observation may hold
MAX_OBSERVATION_POINTS = 1000
#: the sections whose values ``[random]`` may draw
ALLOWED_SECTIONS = ("yarn", "hook")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (scene table ``[env.reward]``).

    Attributes
    ----------
    progress : float [1/m]
        Per metre of decrease of the yarn-to-eye-centre distance.
    clearance : float [-]
        Largest penalty per step for getting close to the hook.
    clearance_scale : float [m]
        ``c0``: the clearance below which the clearance penalty starts.
    contact : float [-]
        Penalty on the step the hook is first touched.
    success : float [-]
        Bonus on the step the yarn is hooked.
    control : float [-]
        Weight of the squared normalized action.
    """

    progress: float = 100.0
    clearance: float = 0.1
    clearance_scale: float = 0.002
    contact: float = 10.0
    success: float = 10.0
    control: float = 0.01

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None, section: str = "env.reward") -> "RewardWeights":
        """Validated weights from a scene table; missing keys keep their defaults."""
        table = {} if table is None else table
        if not isinstance(table, Mapping):
            raise SceneError(section, table, "a table of reward weights")
        names = [f.name for f in fields(cls)]
        kw = {}
        for key, value in table.items():
            if key not in names:
                raise unknown_key_error(section, key, names)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise SceneError(f"{section}.{key}", value, "a finite number")
            if value < 0 or (key == "clearance_scale" and value == 0):
                raise SceneError(f"{section}.{key}", value,
                                 "a value > 0 [m]" if key == "clearance_scale" else "a value >= 0")
            kw[key] = float(value)
        return cls(**kw)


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
    def from_scene(cls, scene) -> "TaskSettings":
        """The settings of ``scene`` (:class:`~yarn_env.scene.Scene`): its ``task`` spec."""
        return scene.task

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None, contact: bool) -> "TaskSettings":
        """Validated settings of a ``[task]`` table (``None``: absent) in a scene with
        (``contact``) or without ``effects.contact``."""
        table = {} if table is None else table
        if not isinstance(table, Mapping):
            raise SceneError("task", table, 'a table, e.g. [task] success = "rested"')
        _check_keys("task", table, cls.KEYS)
        default = "rested" if contact else "threaded"
        rule = table.get("success", default)
        if rule not in SUCCESS_RULES:
            raise SceneError("task.success", rule, "one of " + ", ".join(map(repr, SUCCESS_RULES)))
        if rule == "rested" and not contact:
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
    observation_points : int
        ``K``: the observation holds the yarn at ``K`` material points evenly spaced in arc
        length along the unstretched yarn, the start end first and the far end last, so
        that a policy sees the same layout at every element count. Default
        :data:`OBSERVATION_POINTS` (9): the nodes of the environment's default mesh of 8
        elements, so at 8 elements (and 16, 32, ...) every point is a node and the
        observation is the nodes' positions exactly; 0 observes every node instead (the
        layout then grows with ``model.elements``).
    """

    control_dt: float = DEFAULT_CONTROL_DT
    max_episode_time: float = DEFAULT_MAX_EPISODE_TIME
    success_min_time: float = 0.0
    reward: RewardWeights = field(default_factory=RewardWeights)
    observation_points: int = OBSERVATION_POINTS

    KEYS = ("control_dt", "max_episode_time", "success_min_time", "reward", "observation_points")

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None) -> "EnvSettings":
        table = {} if table is None else table
        if not isinstance(table, Mapping):
            raise SceneError("env", table, "a table, e.g. [env] control_dt = 0.01")
        _check_keys("env", table, cls.KEYS)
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
        if "observation_points" in table:
            k = table["observation_points"]
            if (isinstance(k, bool) or not isinstance(k, int)
                    or not (k == 0 or 2 <= k <= MAX_OBSERVATION_POINTS)):
                raise SceneError("env.observation_points", k,
                                 f"0 (every node) or an integer in [2, {MAX_OBSERVATION_POINTS}]")
            kw["observation_points"] = k
        settings = cls(**kw)
        if settings.success_min_time > settings.max_episode_time:
            raise SceneError("env.success_min_time", settings.success_min_time,
                             f"a time <= env.max_episode_time = {settings.max_episode_time:g} s "
                             "(no episode could succeed)")
        return settings


@dataclass(frozen=True)
class Range:
    """A uniform range for the scene value at ``path`` (scalars or (3,) vectors)."""

    path: str
    low: np.ndarray
    high: np.ndarray

    def draw(self, rng: np.random.Generator):
        value = np.asarray(rng.uniform(self.low, self.high))
        return float(value) if value.ndim == 0 else [float(x) for x in value]


@dataclass(frozen=True)
class WindingSpec:
    """The scene's ``[winding]`` table: the yarn wound onto a spinning bobbin
    (:mod:`yarn_env.winding`).

    Attributes
    ----------
    bobbin : str
        The cylinder of ``[[bodies]]`` that spins and holds one end of the yarn.
    turns : float > 0
        Turns the bobbin must take up for success (default 1.5).
    min_advance : float [m] or None
        The least axial advance of the wound yarn per turn, so that the turns do not cross
        (default None: the yarn's diameter).
    lay_tolerance : float [-]
        A centre-line point counts as wound while its distance to the bobbin's axis is
        within ``R + r (1 + lay_tolerance)`` (default 2: a yarn diameter off the surface;
        where the clamped end meets the bobbin the first element stands up to 0.3 mm off
        it, so half a radius would end the wound run there).
    """

    bobbin: str = "bobbin"
    turns: float = 1.5
    min_advance: float | None = None
    lay_tolerance: float = 2.0

    KEYS = ("bobbin", "turns", "min_advance", "lay_tolerance")

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> "WindingSpec":
        s = "winding"
        if not isinstance(table, Mapping):
            raise SceneError(s, table, 'a table, e.g. [winding] bobbin = "bobbin"')
        _check_keys(s, table, cls.KEYS)
        bobbin = table.get("bobbin", "bobbin")
        if not isinstance(bobbin, str) or not bobbin:
            raise SceneError("winding.bobbin", bobbin, "the name of a cylinder of [[bodies]]")
        advance = (_float(s, table, "min_advance", lo=0.0, hi=0.1, lo_open=True, unit="m")
                   if table.get("min_advance") is not None else None)
        return cls(bobbin, _float(s, table, "turns", default=1.5, lo=0.0, hi=1000.0, lo_open=True),
                   advance, _float(s, table, "lay_tolerance", default=2.0, lo=0.0, hi=10.0))


def parse_ranges(table: Mapping[str, Any] | None) -> tuple[Range, ...]:
    """Validate a ``[random]`` table into :class:`Range` objects (empty if absent)."""
    if not table:
        return ()
    if not isinstance(table, Mapping):
        raise SceneError("random", table, 'a table of "section.key" = { low = ..., high = ... }')
    out = []
    for path, spec in table.items():
        name = f"random.{path}"
        parts = path.split(".")
        if len(parts) != 2 or parts[0] not in ALLOWED_SECTIONS:
            raise SceneError(name, path, "a path section.key with section in " + ", ".join(ALLOWED_SECTIONS))
        if not isinstance(spec, Mapping) or set(spec) != {"low", "high"}:
            raise SceneError(name, spec, "an inline table { low = ..., high = ... }")
        try:
            low = np.asarray(spec["low"], dtype=float)
            high = np.asarray(spec["high"], dtype=float)
        except (TypeError, ValueError):
            raise SceneError(name, spec, "numbers or lists of 3 numbers for low and high") from None
        if low.shape != high.shape or low.ndim > 1 or (low.ndim == 1 and low.size != 3):
            raise SceneError(name, spec, "low and high of the same shape: numbers or 3-vectors")
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low <= high)):
            raise SceneError(name, spec, "finite bounds with low <= high")
        out.append(Range(path, low, high))
    return tuple(out)
