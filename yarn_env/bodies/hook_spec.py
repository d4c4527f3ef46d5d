"""The ``[hook]`` table of a scene as a validated, frozen :class:`HookSpec`.

The geometry it describes (frame, parametric pigtail, meshes) is documented in
:mod:`yarn_env.bodies.hook`, which builds the :class:`~yarn_env.bodies.hook.Hook`
from a spec.
"""
from __future__ import annotations

import difflib
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SceneError

logger = logging.getLogger(__name__)

_PERPENDICULAR_TOL = 1e-6
#: bound [m] of the eye centre's components (the same as the scene's ``yarn.start``)
POSITION_BOUND = 100.0
_MESH_SUFFIXES = (".stl", ".obj")

_PIGTAIL_KEYS = (
    "type",
    "wire_diameter",
    "eye_diameter",
    "gap",
    "gap_angle_deg",
    "arm_length",
    "position",
    "normal",
    "arm_direction",
)
_MESH_KEYS = ("type", "eye", "arm", "eye_diameter", "position", "normal", "arm_direction")
_TYPES = ("pigtail", "mesh")


class HookSpecError(ValueError):
    """Invalid hook specification.

    Attributes
    ----------
    field : str
        Name of the offending field (or table key).
    """

    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(f"hook.{field_name}: {message}")
        self.field = field_name


# --------------------------------------------------------------------------
# specification
# --------------------------------------------------------------------------


def _positive(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise HookSpecError(name, f"got {value!r} of type {type(value).__name__}; expected a number")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise HookSpecError(name, f"got {value!r}; expected a finite number > 0")
    return v


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise HookSpecError(name, f"got {value!r} of type {type(value).__name__}; expected a number")
    v = float(value)
    if not math.isfinite(v):
        raise HookSpecError(name, f"got {value!r}; expected a finite number")
    return v


def _vector3(name: str, value: object) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise HookSpecError(name, f"got {value!r}; expected a list of 3 numbers")
    items = value.tolist() if isinstance(value, np.ndarray) else list(value)
    if not isinstance(items, list):
        items = [items]
    if len(items) != 3:
        raise HookSpecError(name, f"got {value!r} with {len(items)} entries; expected 3 numbers")
    out = []
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float, np.floating, np.integer)):
            raise HookSpecError(name, f"got {value!r}; entry {item!r} is not a number")
        f = float(item)
        if not math.isfinite(f):
            raise HookSpecError(name, f"got {value!r}; entries must be finite")
        out.append(f)
    return (out[0], out[1], out[2])


def _unit(name: str, vec: tuple[float, float, float]) -> np.ndarray:
    v = np.asarray(vec, dtype=float)
    n = float(np.linalg.norm(v))
    if not n > 1e-12:
        raise HookSpecError(name, f"got {vec!r}; expected a non-zero direction")
    return v / n


def gap_angle_span(wire_diameter: float, eye_diameter: float, gap: float) -> float:
    """Angle between the two wire-end centres of a pigtail eye.

    Parameters
    ----------
    wire_diameter, eye_diameter, gap : float
        [m]; ``0 < gap < eye_diameter``.

    Returns
    -------
    float
        ``alpha = 2 asin((gap + d) / (eye_diameter + d))`` [rad], in (0, pi).
    """
    return 2.0 * math.asin((gap + wire_diameter) / (eye_diameter + wire_diameter))


@dataclass(frozen=True)
class HookSpec:
    """Validated guide-hook specification (SI units).

    Parameters
    ----------
    wire_diameter : float
        Wire diameter of the parametric eye and arm [m], > 0.
    eye_diameter : float
        Inner diameter of the eye (twice the distance from the eye centre to
        the inner edge of the rim) [m], > ``wire_diameter``.  Also used for a
        mesh hook, as its declared inner rim diameter.
    gap : float
        Clear distance between the two hemispherical wire ends [m],
        ``0 < gap < eye_diameter``.
    gap_angle_deg : float
        Polar angle of the gap centre, measured in the eye plane from
        ``arm_direction`` about ``normal`` [deg].
    arm_length : float
        Length of the arm centreline, from the eye's wire centreline radially
        outward [m], > 0.
    position : (3,) float
        Eye centre in the world frame [m].
    normal : (3,) float
        Eye axis (normalised on construction).
    arm_direction : (3,) float
        In-plane direction from the eye centre toward the arm (normalised and
        made exactly perpendicular to ``normal`` on construction; it must be
        perpendicular within 1e-6 after normalisation).
    mesh_eye, mesh_arm : Path or None
        STL/OBJ files (hook frame, metres) replacing the parametric parts.
        Give both or neither.
    """

    wire_diameter: float = 0.0018
    eye_diameter: float = 0.008
    gap: float = 0.003
    gap_angle_deg: float = 180.0
    arm_length: float = 0.04
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    arm_direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    mesh_eye: Path | None = None
    mesh_arm: Path | None = None

    def __post_init__(self) -> None:
        setf = object.__setattr__
        setf(self, "position", _vector3("position", self.position))
        if max(abs(x) for x in self.position) > POSITION_BOUND:
            raise HookSpecError("position", f"got {self.position!r}; expected components of "
                                f"magnitude <= {POSITION_BOUND:g} m (like yarn.start)")
        n = _unit("normal", _vector3("normal", self.normal))
        a = _unit("arm_direction", _vector3("arm_direction", self.arm_direction))
        dot = float(n @ a)
        if abs(dot) > _PERPENDICULAR_TOL:
            raise HookSpecError(
                "arm_direction",
                f"got {self.arm_direction!r} with |cos(angle to normal)| = {abs(dot):.3g}; "
                f"it must be perpendicular to normal={self.normal!r} within {_PERPENDICULAR_TOL:g}",
            )
        a = a - dot * n
        a = a / np.linalg.norm(a)
        setf(self, "normal", (float(n[0]), float(n[1]), float(n[2])))
        setf(self, "arm_direction", (float(a[0]), float(a[1]), float(a[2])))

        setf(self, "eye_diameter", _positive("eye_diameter", self.eye_diameter))
        if (self.mesh_eye is None) != (self.mesh_arm is None):
            missing = "mesh_arm" if self.mesh_arm is None else "mesh_eye"
            raise HookSpecError(missing, "mesh_eye and mesh_arm must be given together")
        if self.is_mesh:
            for name in ("mesh_eye", "mesh_arm"):
                setf(self, name, _mesh_path(name, getattr(self, name)))
            return

        d = _positive("wire_diameter", self.wire_diameter)
        eye = self.eye_diameter
        setf(self, "wire_diameter", d)
        if eye <= d:
            raise HookSpecError(
                "eye_diameter",
                f"got {eye!r} m; the eye must be wider than the wire: expected > wire_diameter={d!r} m",
            )
        gap = _positive("gap", self.gap)
        setf(self, "gap", gap)
        if gap >= eye:
            raise HookSpecError(
                "gap",
                f"got {gap!r} m; the gap is the clear distance between the wire ends, "
                f"which cannot reach the eye diameter: expected 0 < gap < eye_diameter={eye!r} m",
            )
        setf(self, "arm_length", _positive("arm_length", self.arm_length))
        angle = _finite("gap_angle_deg", self.gap_angle_deg)
        setf(self, "gap_angle_deg", angle)
        sep = abs((angle + 180.0) % 360.0 - 180.0)
        need = self.min_gap_arm_separation_deg
        if sep < need:
            raise HookSpecError(
                "gap_angle_deg",
                f"got {angle!r} deg, {sep:.3g} deg from the arm; the arm must leave the wire at "
                f"least one wire diameter from each wire end: expected an angular distance "
                f"from arm_direction in [{need:.4g}, 180] deg (mod 360)",
            )

    # ------------------------------------------------------------------
    @property
    def is_mesh(self) -> bool:
        """Whether the parts come from user meshes."""
        return self.mesh_eye is not None

    @property
    def gap_span_rad(self) -> float:
        """Angle between the two wire-end centres [rad] (parametric only)."""
        return gap_angle_span(self.wire_diameter, self.eye_diameter, self.gap)

    @property
    def min_gap_arm_separation_deg(self) -> float:
        """Smallest allowed angular distance of the gap centre from the arm [deg]."""
        rc = 0.5 * (self.eye_diameter + self.wire_diameter)
        theta_w = 2.0 * math.asin(min(1.0, self.wire_diameter / (2.0 * rc)))
        return math.degrees(0.5 * self.gap_span_rad + theta_w)

    @property
    def frame(self) -> np.ndarray:
        """Rotation hook frame -> world, columns ``(x, y, z)``: (3, 3)."""
        z = np.asarray(self.normal)
        x = np.asarray(self.arm_direction)
        y = np.cross(z, x)
        return np.column_stack([x, y, z])

    @property
    def transform(self) -> np.ndarray:
        """Homogeneous transform hook frame -> world: (4, 4) [m]."""
        t = np.eye(4)
        t[:3, :3] = self.frame
        t[:3, 3] = self.position
        return t

    # ------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping[str, object], base_dir: Path | None = None) -> HookSpec:
        """Build a spec from a scene table (e.g. the TOML ``[hook]`` table).

        Parameters
        ----------
        d : mapping
            ``type`` is ``"pigtail"`` (default) or ``"mesh"``.  Pigtail keys:
            ``wire_diameter, eye_diameter, gap, gap_angle_deg, arm_length,
            position, normal, arm_direction``.  Mesh keys: ``eye, arm`` (file
            paths), ``eye_diameter, position, normal, arm_direction``.
        base_dir : Path, optional
            Directory that relative mesh paths are resolved against (default:
            the current directory).

        Raises
        ------
        HookSpecError
            On unknown keys, wrong types or invalid values.
        """
        if not isinstance(d, Mapping):
            raise HookSpecError("<table>", f"got {type(d).__name__}; expected a table (mapping)")
        kind = d.get("type", "pigtail")
        if kind not in _TYPES:
            raise HookSpecError("type", f"got {kind!r}; expected one of {list(_TYPES)}")
        allowed = _PIGTAIL_KEYS if kind == "pigtail" else _MESH_KEYS
        other = _MESH_KEYS if kind == "pigtail" else _PIGTAIL_KEYS
        for key in d:
            if key in allowed:
                continue
            if not isinstance(key, str):
                raise HookSpecError(
                    repr(key), f"table keys must be strings; allowed keys: {list(allowed)}"
                )
            if key in other:
                hint = f"'{key}' is only used by type={'mesh' if kind == 'pigtail' else 'pigtail'!r}"
            else:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f"did you mean '{close[0]}'?" if close else "no similar key"
            raise HookSpecError(
                key, f"unknown key for type={kind!r}; allowed keys: {list(allowed)}; {hint}"
            )
        kwargs: dict[str, object] = {k: v for k, v in d.items() if k not in ("type", "eye", "arm")}
        if kind == "mesh":
            for key, name in (("eye", "mesh_eye"), ("arm", "mesh_arm")):
                if key not in d:
                    raise HookSpecError(key, "missing; type='mesh' needs both 'eye' and 'arm' mesh files")
                value = d[key]
                if not isinstance(value, (str, Path)):
                    raise HookSpecError(key, f"got {value!r}; expected a file path string")
                path = Path(value).expanduser()
                if not path.is_absolute() and base_dir is not None:
                    path = Path(base_dir) / path
                kwargs[name] = _mesh_path(key, path)
        return cls(**kwargs)  # type: ignore[arg-type]


def _mesh_path(name: str, value: object) -> Path:
    if not isinstance(value, (str, Path)):
        raise HookSpecError(name, f"got {value!r}; expected a file path")
    path = Path(value)
    if path.suffix.lower() not in _MESH_SUFFIXES:
        raise HookSpecError(
            name, f"got {str(path)!r}; expected a file ending in one of {list(_MESH_SUFFIXES)}"
        )
    if not path.is_file():
        raise HookSpecError(name, f"mesh file {str(path)!r} does not exist")
    return path


def hook_spec_of(table, source: str | None = None) -> HookSpec:
    """The :class:`~yarn_env.bodies.hook_spec.HookSpec` of a ``[hook]`` table (mesh paths
    relative to the scene file ``source``); a :class:`~yarn_env.errors.SceneError` naming
    the field for a wrong entry."""
    if table is None:
        raise SceneError("hook", "<missing>", "a [hook] table (type = \"pigtail\", position, normal, ...)")
    base = Path(source).resolve().parent if source else None
    try:
        return HookSpec.from_dict(table, base_dir=base)
    except HookSpecError as exc:
        value = table.get(exc.field, "<table>") if isinstance(table, Mapping) else table
        raise SceneError(f"hook.{exc.field}", value, "a valid hook entry", str(exc)) from None
