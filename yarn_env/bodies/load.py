"""A scene's bodies as built geometry: the guide hook of ``[hook]`` and ``[[bodies]]``.

Reads only the scene's ``bodies`` (specs), ``raw["hook"]`` and ``source``: the scene
module stays above the bodies.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..errors import SceneError
from .geometry import Geometry, pack
from .hook import build_hook
from .hook_spec import HookSpec, HookSpecError


def hook_of(table, source: str | None = None):
    """The :class:`~yarn_env.bodies.hook.Hook` of a ``[hook]`` table (mesh paths relative
    to the scene file ``source``); a :class:`~yarn_env.errors.SceneError` naming the field
    for a wrong entry."""
    if table is None:
        raise SceneError("hook", "<missing>", "a [hook] table (type = \"pigtail\", position, normal, ...)")
    base = Path(source).resolve().parent if source else None
    try:
        return build_hook(HookSpec.from_dict(table, base_dir=base))
    except HookSpecError as exc:
        value = table.get(exc.field, "<table>") if isinstance(table, Mapping) else table
        raise SceneError(f"hook.{exc.field}", value, "a valid hook entry", str(exc)) from None


def scene_geometry(scene, friction: float = 0.0) -> Geometry:
    """The packed :class:`~yarn_env.bodies.geometry.Geometry` of ``scene``'s hook (if it has
    a ``[hook]`` table) and bodies, ``friction`` for those that name none."""
    table = scene.raw.get("hook")
    hook = None if table is None else hook_of(table, scene.source)
    return pack(getattr(scene, "bodies", ()), hook, friction)
