"""A scene's bodies as built geometry: the guide hook of ``[hook]`` and ``[[bodies]]``.

Reads only the scene's ``bodies`` and ``hook`` (specs): the scene module stays above the
bodies.
"""
from __future__ import annotations

from ..errors import SceneError
from .geometry import Geometry, pack
from .hook import build_hook
from .hook_spec import HookSpec, HookSpecError, hook_spec_of  # noqa: F401


def hook_of(table, source: str | None = None):
    """The :class:`~yarn_env.bodies.hook.Hook` of a :class:`~yarn_env.bodies.hook_spec.HookSpec`
    or of a ``[hook]`` table (:func:`hook_spec_of`)."""
    spec = table if isinstance(table, HookSpec) else hook_spec_of(table, source)
    try:
        return build_hook(spec)
    except HookSpecError as exc:
        value = getattr(spec, {"eye": "mesh_eye", "arm": "mesh_arm"}.get(exc.field, exc.field),
                        "<table>")
        raise SceneError(f"hook.{exc.field}", str(value), "a valid hook entry", str(exc)) from None


def scene_geometry(scene, friction: float = 0.0) -> Geometry:
    """The packed :class:`~yarn_env.bodies.geometry.Geometry` of ``scene``'s hook (if it has
    a ``[hook]`` table) and bodies, ``friction`` for those that name none."""
    spec = getattr(scene, "hook", None)
    hook = None if spec is None else hook_of(spec)
    return pack(getattr(scene, "bodies", ()), hook, friction)
