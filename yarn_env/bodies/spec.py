"""The scene's rigid bodies, ``[[bodies]]``: one frozen, validated spec per table.

A body may translate at a constant ``velocity`` (m/s, every shape: its position at time
``t`` is the written one plus ``velocity t``), and a cylinder or a capsule may spin about
its own axis (``angular_velocity``, rad/s, right-hand rule about ``axis``), which leaves
its geometry where it is and moves only its surface: friction acts on the yarn's slip
relative to the body's surface velocity. Shapes and their keys (lengths in m)::

    [[bodies]]
    name = "bobbin"
    shape = "cylinder"        # solid, flat ends
    radius = 0.01
    length = 0.1              # along axis, centred on center
    center = [0.0, 0.0, 0.0]
    axis = [0.0, 1.0, 0.0]
    friction = 0.3            # optional: effects.contact.friction otherwise
    angular_velocity = 0.0    # optional [rad/s], cylinder and capsule only
    velocity = [0.0, 0.0, 0.0]   # optional [m/s], every shape

    shape = "capsule"         # radius, length (of the straight part), center, axis
    shape = "box"             # center, size = [a, b, c] (edge lengths along x_axis,
                              # axis x x_axis, axis), axis (default z), x_axis (default x)
    shape = "plane"           # point, normal: the half-space behind the normal is solid
    shape = "mesh"            # file (STL/OBJ, metres, relative to the scene file),
                              # center (offset, default 0): the triangles as a shell

``[hook]`` stays the guide hook's table (:mod:`yarn_env.bodies.hook`) and joins the bodies
as two more, ``"hook.eye"`` and ``"hook.arm"``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..errors import SceneError
from ..scene_fields import _check_keys, _choice, _float, _unit, _vec3

SHAPES = ("cylinder", "capsule", "box", "plane", "mesh")
#: the keys of each shape besides name, shape, friction
SHAPE_KEYS = {
    "cylinder": ("radius", "length", "center", "axis", "angular_velocity"),
    "capsule": ("radius", "length", "center", "axis", "angular_velocity"),
    "box": ("center", "size", "axis", "x_axis"),
    "plane": ("point", "normal"),
    "mesh": ("file", "center"),
}
#: bound on positions [m], as for ``yarn.start``
POSITION_BOUND = 100.0
#: largest size of a body [m]
SIZE_BOUND = 100.0
#: largest friction coefficient accepted
FRICTION_MAX = 5.0
#: largest speed of a translating body [m/s] (the bound of a gripper schedule's velocities)
SPEED_BOUND = 100.0
#: names the guide hook's two parts take among the bodies
HOOK_BODIES = ("hook.eye", "hook.arm")


@dataclass(frozen=True)
class BodySpec:
    """One rigid body of ``[[bodies]]`` (fields not of its shape are None).

    Attributes
    ----------
    name : str, unique among the bodies
    shape : str, one of :data:`SHAPES`
    friction : float or None, Coulomb coefficient [-] (None: the contact effect's)
    radius, length : float [m] (cylinder, capsule)
    center : (3,) [m] (cylinder, capsule, box; mesh: the offset added to its vertices)
    axis : (3,) unit (cylinder, capsule, box)
    x_axis : (3,) unit (box), made normal to ``axis``
    size : (3,) [m] (box), full edge lengths along ``x_axis``, ``axis x x_axis``, ``axis``
    point : (3,) [m], normal : (3,) unit (plane)
    file : Path (mesh)
    angular_velocity : float [rad/s] about ``axis`` (cylinder, capsule)
    velocity : (3,) [m/s], the body's constant translation (every shape)
    """

    name: str
    shape: str
    friction: float | None = None
    radius: float | None = None
    length: float | None = None
    center: tuple | None = None
    axis: tuple | None = None
    x_axis: tuple | None = None
    size: tuple | None = None
    point: tuple | None = None
    normal: tuple | None = None
    file: Path | None = None
    angular_velocity: float = 0.0
    velocity: tuple = (0.0, 0.0, 0.0)

    @classmethod
    def parse(cls, t: Mapping[str, Any], index: int, base_dir: Path | None = None) -> "BodySpec":
        s = f"bodies[{index}]"
        if not isinstance(t, Mapping):
            raise SceneError(s, t, "a table ([[bodies]] with name, shape, ...)")
        name = t.get("name")
        if not isinstance(name, str) or not name.strip():
            raise SceneError(f"{s}.name", name if "name" in t else "<missing>", "a non-empty string")
        shape = _choice(s, t, "shape", SHAPES)
        s = f"bodies.{name}"
        _check_keys(s, t, ("name", "shape", "friction", "velocity") + SHAPE_KEYS[shape])
        kw: dict[str, Any] = {"name": name, "shape": shape}
        if "friction" in t:
            kw["friction"] = _float(s, t, "friction", lo=0.0, hi=FRICTION_MAX)
        kw["velocity"] = _vec3(s, t, "velocity", default=(0.0, 0.0, 0.0), unit="m/s",
                               bound=SPEED_BOUND)
        if shape in ("cylinder", "capsule"):
            kw["radius"] = _float(s, t, "radius", lo=0.0, hi=SIZE_BOUND, lo_open=True, unit="m")
            kw["length"] = _float(s, t, "length", lo=0.0, hi=SIZE_BOUND,
                                  lo_open=shape == "cylinder", unit="m")
            kw["center"] = _vec3(s, t, "center", unit="m", bound=POSITION_BOUND)
            kw["axis"] = _unit(s, _vec3(s, t, "axis"), "axis")
            kw["angular_velocity"] = _float(s, t, "angular_velocity", default=0.0, lo=-1e4,
                                            hi=1e4, unit="rad/s")
        elif shape == "box":
            kw["center"] = _vec3(s, t, "center", unit="m", bound=POSITION_BOUND)
            size = _vec3(s, t, "size", unit="m", bound=SIZE_BOUND)
            if min(size) <= 0.0:
                raise SceneError(f"{s}.size", list(size), "three positive edge lengths [m]")
            kw["size"] = size
            axis = _unit(s, _vec3(s, t, "axis", default=(0.0, 0.0, 1.0)), "axis")
            x_axis = _unit(s, _vec3(s, t, "x_axis", default=(1.0, 0.0, 0.0)), "x_axis")
            dot = sum(a * b for a, b in zip(axis, x_axis))
            if abs(dot) > 1.0 - 1e-6:
                raise SceneError(f"{s}.x_axis", list(x_axis), f"a direction not parallel to "
                                 f"axis = {list(axis)}")
            x = tuple(b - dot * a for a, b in zip(axis, x_axis))
            kw["axis"], kw["x_axis"] = axis, _unit(s, x, "x_axis")
        elif shape == "plane":
            kw["point"] = _vec3(s, t, "point", unit="m", bound=POSITION_BOUND)
            kw["normal"] = _unit(s, _vec3(s, t, "normal"), "normal")
        else:
            f = t.get("file")
            if not isinstance(f, str) or not f:
                raise SceneError(f"{s}.file", f if "file" in t else "<missing>",
                                 "a mesh file name (STL or OBJ, metres)")
            path = Path(f)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
            if not path.is_file():
                raise SceneError(f"{s}.file", f, "an existing mesh file", f"looked for {path}")
            kw["file"] = path
            kw["center"] = _vec3(s, t, "center", default=(0.0, 0.0, 0.0), unit="m",
                                 bound=POSITION_BOUND)
        return cls(**kw)

    @property
    def surface_speed(self) -> float:
        """Speed of the surface of a spinning cylinder or capsule, ``|omega| radius`` [m/s]."""
        return abs(self.angular_velocity) * (self.radius or 0.0)


def parse_bodies(raw: Any, base_dir: Path | None = None) -> tuple[BodySpec, ...]:
    """The specs of ``[[bodies]]`` (``raw``: the scene's ``bodies`` entry, a list of tables,
    or None). Names must be unique and may not be a hook part's (:data:`HOOK_BODIES`)."""
    if raw is None:
        return ()
    if not isinstance(raw, (list, tuple)):
        raise SceneError("bodies", raw, "an array of tables ([[bodies]] entries)")
    specs = tuple(BodySpec.parse(t, i, base_dir) for i, t in enumerate(raw))
    seen: set[str] = set()
    for spec in specs:
        if spec.name in seen or spec.name in HOOK_BODIES:
            raise SceneError(f"bodies.{spec.name}.name", spec.name,
                             "a name no other body has" + (" (the guide hook's parts are "
                                                           "'hook.eye' and 'hook.arm')"
                                                           if spec.name in HOOK_BODIES else ""))
        seen.add(spec.name)
    return specs


