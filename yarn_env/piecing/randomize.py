"""Randomized scenes: a scene's ``[random]`` table declares ranges.

Each entry names a scene value by its dotted path and gives a uniform range::

    [random]
    "hook.position" = { low = [0.158, -0.058, 0.118], high = [0.168, -0.048, 0.128] }
    "yarn.E_L"      = { low = 1.5e8, high = 3.5e8 }
    "yarn.start"    = { low = [0.0, -0.005, -0.005], high = [0.0, 0.005, 0.005] }

An environment draws every value from its seeded RNG on ``reset`` and
validates the drawn scene like any other (:func:`yarn_env.scene.with_changes`).
Allowed paths: ``yarn.*`` and ``hook.*`` values (numbers or 3-vectors).
"""
from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..scene import Scene, apply_overrides, parse_scene
from ..scene.task_spec import ALLOWED_SECTIONS, Range, parse_ranges  # noqa: F401  (defined with the scene)


def _scene_with(base: Scene, values: dict) -> Scene:
    """The base scene with ``path -> value`` set (validated; ``[random]`` removed)."""
    overrides = []
    for path, value in values.items():
        value = np.asarray(value, dtype=float)
        text = repr(float(value)) if value.ndim == 0 else "[" + ", ".join(repr(float(x)) for x in value) + "]"
        overrides.append(f"{path}={text}")
    data = dict(base.raw)
    data.pop("random", None)
    return parse_scene(apply_overrides(data, overrides), name=base.name, source=base.source)


def nominal_scene(base: Scene) -> Scene:
    """The base scene at its written values (validated; ``[random]`` removed): the scene
    a randomized one varies about."""
    return _scene_with(base, {})


def draw_scene(base: Scene, ranges: tuple[Range, ...], rng: np.random.Generator) -> Scene:
    """The base scene with every range drawn (validated; ``[random]`` removed)."""
    return _scene_with(base, {r.path: r.draw(rng) for r in ranges})


def check_ranges(base: Scene, ranges: tuple[Range, ...], check=None) -> None:
    """Validate the scene at both ends of every range (the others at the base
    values), so that a bad bound fails when the scene is loaded, not at some later
    ``reset``. ``check(scene)`` validates what :func:`parse_scene` does not (the
    hook). Raises :class:`SceneError` naming ``random.<path>``."""
    for r in ranges:
        for end, value in (("low", r.low), ("high", r.high)):
            try:
                scene = _scene_with(base, {r.path: value})
                if check is not None:
                    check(scene)
            except SceneError as exc:
                raise SceneError(f"random.{r.path}", {"low": r.low.tolist(), "high": r.high.tolist()},
                                 f"a range whose ends are valid values of {r.path}",
                                 f"at {end} = {value.tolist()}: {exc}") from None
