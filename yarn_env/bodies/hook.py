"""Guide-hook geometry: a parametric pigtail guide or a pair of user meshes.

The hook has two rigid parts, ``"eye"`` (the ring the yarn is threaded
through) and ``"arm"`` (the straight support wire).

Hook frame
----------
All local geometry (the parametric construction and user meshes) is expressed
in the hook frame, whose origin is the eye centre and whose axes are

* ``x`` = ``arm_direction`` (in the eye plane, toward the arm),
* ``y`` = ``normal x arm_direction``,
* ``z`` = ``normal`` (the direction a yarn passes through the eye).

Polar angles in the eye plane are measured from ``x`` toward ``y``, i.e.
counter-clockwise as seen from the side ``normal`` points to.

Parametric pigtail
------------------
The wire has diameter ``d = wire_diameter`` and radius ``r = d / 2``.  Its
centreline circle has radius ``R = (eye_diameter + d) / 2``, so the inner
edge of the rim is at ``eye_diameter / 2``.

* The wire ends are hemispherical.  The **gap** is the clear distance between
  the two end caps, ``|e1 - e2| - d``, where ``e1, e2`` are the end centres on
  the centreline circle: a sphere (or yarn) of diameter below ``gap`` fits
  between them.  The gap therefore spans the angle
  ``alpha = 2 asin((gap + d) / (2 R))`` between the end centres, which
  requires ``gap < eye_diameter``.
* **gap_angle_deg** is the polar angle of the gap centre (the bisector of the
  two end centres); 180 puts the gap opposite the arm.
* The **arm** centreline runs radially from the wire centreline at polar angle
  0 (the point ``R * x``) outward to ``(R + arm_length) * x``; both its ends are
  hemispherical.  The arm must leave the wire at least one wire diameter
  (measured as a chord between centreline points) away from each wire end, so
  that it never narrows or blocks the gap.

Scene table
-----------
``HookSpec.from_dict`` reads a table such as::

    [hook]
    type = "pigtail"            # or "mesh"
    wire_diameter = 0.0018      # m
    eye_diameter = 0.008        # m, inner diameter of the eye
    gap = 0.003                 # m, clear distance between the wire ends
    gap_angle_deg = 180.0       # deg, from arm_direction about normal
    arm_length = 0.04           # m
    position = [0.0, 0.0, 0.0]  # m, eye centre
    normal = [0.0, 0.0, 1.0]
    arm_direction = [1.0, 0.0, 0.0]

or, for user meshes (hook frame, metres; paths relative to the scene file)::

    [hook]
    type = "mesh"
    eye = "eye.stl"
    arm = "arm.stl"
    eye_diameter = 0.008        # m, declared inner rim diameter
    position = [0.0, 0.0, 0.0]
    normal = [0.0, 0.0, 1.0]
    arm_direction = [1.0, 0.0, 0.0]

Every key but ``eye``/``arm`` of a mesh table is optional, with the defaults
shown.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
import trimesh

from .hook_spec import HookSpec, HookSpecError, gap_angle_span

logger = logging.getLogger(__name__)

__all__ = [
    "MESH_TOLERANCE",
    "PART_NAMES",
    "EyeRing",
    "Hook",
    "HookSpec",
    "HookSpecError",
    "build_hook",
    "gap_angle_span",
]

PART_NAMES: tuple[str, str] = ("eye", "arm")
"""Names of the hook parts, in a fixed order."""

MESH_TOLERANCE: float = 0.01
"""Largest deviation of the polygonal tubes from the true tube, as a fraction
of the wire radius (applies to both the cross-section polygon and the
centreline polyline of the parametric hook)."""

@dataclass(frozen=True)
class EyeRing:
    """Centreline description of the eye (world frame).

    Attributes
    ----------
    centre : (3,) float
        Eye centre [m].
    normal : (3,) float
        Unit eye axis.
    arm_direction : (3,) float
        Unit in-plane direction toward the arm; polar angle 0.
    inner_radius : float
        Radius of the inner edge of the rim, ``eye_diameter / 2`` [m].
    centreline_radius : float or None
        Radius of the wire centreline circle [m]; None for a mesh hook.
    wire_span : (float, float) or None
        Polar angles ``(start, end)`` of the wire-end centres [rad], with
        ``start < end``; the wire covers ``[start, end]`` and the gap the rest
        of the circle.  None for a mesh hook.
    """

    centre: np.ndarray
    normal: np.ndarray
    arm_direction: np.ndarray
    inner_radius: float
    centreline_radius: float | None
    wire_span: tuple[float, float] | None


@dataclass(frozen=True)
class Hook:
    """Built guide hook (world frame).

    Attributes
    ----------
    spec : HookSpec
        The specification it was built from.
    parts : mapping of str to trimesh.Trimesh
        Exactly the keys ``"eye"`` and ``"arm"``; closed triangle meshes [m].
    eye : EyeRing
        The eye's centreline description.
    centrelines : mapping of str to (m, 3) float, or None
        Wire centreline polyline per part [m] (parametric hook only).  The
        solid part is exactly the set of points within ``wire_radius`` of its
        polyline (a union of capsules).
    wire_radius : float or None
        [m]; None for a mesh hook.
    """

    spec: HookSpec
    parts: Mapping[str, trimesh.Trimesh]
    eye: EyeRing
    centrelines: Mapping[str, np.ndarray] | None = field(default=None)
    wire_radius: float | None = None

    @property
    def is_parametric(self) -> bool:
        """Whether the parts have exact capsule-chain centrelines."""
        return self.centrelines is not None


def _ring_count(tol: float) -> int:
    """Cross-section polygon size: inscribed deviation <= tol, multiple of 4."""
    m = math.ceil(math.pi / math.acos(1.0 - tol))
    return max(8, 4 * math.ceil(m / 4))


def _arc_count(span: float, centre_radius: float, wire_radius: float, tol: float) -> int:
    """Chord count for an arc so the sagitta is <= tol * wire_radius."""
    x = 1.0 - tol * wire_radius / centre_radius
    step = 2.0 * math.acos(max(-1.0, x))
    return max(4, math.ceil(span / step))


def _sweep_tube(
    centres: np.ndarray, e1: np.ndarray, e2: np.ndarray, radius: float, n_ring: int
) -> trimesh.Trimesh:
    """Closed tube with hemispherical end caps.

    Parameters
    ----------
    centres : (p, 3) float
        Path points [m], p >= 2.
    e1, e2 : (p, 3) float
        Orthonormal cross-section axes per path point, with ``e1 x e2`` the
        forward path tangent.
    radius : float
        Tube radius [m].
    n_ring : int
        Cross-section polygon size (multiple of 4).

    Returns
    -------
    trimesh.Trimesh
        Watertight mesh with outward normals; every vertex lies on the true
        tube / cap surface.
    """
    psi = 2.0 * np.pi * np.arange(n_ring) / n_ring
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    n_lat = n_ring // 4
    beta = 0.5 * np.pi * np.arange(1, n_lat) / n_lat  # latitudes strictly between equator and pole

    def ring(
        c: np.ndarray, a: np.ndarray, b: np.ndarray, t: np.ndarray, rho: float, h: float
    ) -> np.ndarray:
        """Circle of radius rho in the plane (a, b), shifted by h along t: (n_ring, 3)."""
        return c + h * t + rho * (np.outer(cos_p, a) + np.outer(sin_p, b))

    t0 = np.cross(e1[0], e2[0])
    t1 = np.cross(e1[-1], e2[-1])
    rings: list[np.ndarray] = []
    for bt in beta[::-1]:  # start cap, from near the pole toward the equator
        rings.append(ring(centres[0], e1[0], e2[0], t0, radius * math.cos(bt), -radius * math.sin(bt)))
    for c, a, b in zip(centres, e1, e2):
        rings.append(ring(c, a, b, np.zeros(3), radius, 0.0))
    for bt in beta:  # end cap
        rings.append(ring(centres[-1], e1[-1], e2[-1], t1, radius * math.cos(bt), radius * math.sin(bt)))
    grid = np.concatenate(rings)
    n_rings = len(rings)
    pole0 = centres[0] - radius * t0
    pole1 = centres[-1] + radius * t1
    vertices = np.vstack([grid, pole0, pole1])
    i_pole0, i_pole1 = len(grid), len(grid) + 1

    k = np.arange(n_ring)
    kn = (k + 1) % n_ring
    faces = []
    for p in range(n_rings - 1):
        a = p * n_ring + k
        b = p * n_ring + kn
        c = (p + 1) * n_ring + kn
        d = (p + 1) * n_ring + k
        faces.append(np.column_stack([a, b, c]))
        faces.append(np.column_stack([a, c, d]))
    faces.append(np.column_stack([np.full(n_ring, i_pole0), kn, k]))
    last = (n_rings - 1) * n_ring
    faces.append(np.column_stack([last + k, last + kn, np.full(n_ring, i_pole1)]))
    return trimesh.Trimesh(vertices=vertices, faces=np.vstack(faces), process=False)


def _pigtail_local(
    spec: HookSpec, tol: float
) -> tuple[dict[str, trimesh.Trimesh], dict[str, np.ndarray], tuple[float, float]]:
    """Parametric meshes, centrelines and wire span in the hook frame."""
    r = 0.5 * spec.wire_diameter
    rc = 0.5 * (spec.eye_diameter + spec.wire_diameter)
    alpha = spec.gap_span_rad
    g = math.radians(spec.gap_angle_deg) % (2.0 * math.pi)
    start = g + 0.5 * alpha
    span = 2.0 * math.pi - alpha
    n_arc = _arc_count(span, rc, r, tol)
    n_ring = _ring_count(tol)

    phi = start + span * np.arange(n_arc + 1) / n_arc
    u = np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    z = np.tile([0.0, 0.0, 1.0], (len(phi), 1))
    eye_line = rc * u
    # e1 = radial, e2 = -z  =>  e1 x e2 = increasing-phi tangent
    eye_mesh = _sweep_tube(eye_line, u, -z, r, n_ring)

    arm_line = np.array([[rc, 0.0, 0.0], [rc + spec.arm_length, 0.0, 0.0]])
    ey = np.tile([0.0, 1.0, 0.0], (2, 1))
    ez = np.tile([0.0, 0.0, 1.0], (2, 1))
    arm_mesh = _sweep_tube(arm_line, ey, ez, r, n_ring)
    return {"eye": eye_mesh, "arm": arm_mesh}, {"eye": eye_line, "arm": arm_line}, (start, start + span)


def _load_mesh(name: str, path: Path) -> trimesh.Trimesh:
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises assorted types on bad files
        raise HookSpecError(name, f"could not read mesh file {str(path)!r}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise HookSpecError(name, f"mesh file {str(path)!r} holds no triangles")
    if not mesh.is_watertight:
        logger.warning(
            "hook %s mesh %s is not watertight; inside-the-solid contact tests may be wrong", name, path
        )
    return mesh


def build_hook(spec: HookSpec, tol: float = MESH_TOLERANCE) -> Hook:
    """Build the hook's world-frame geometry.

    Parameters
    ----------
    spec : HookSpec
    tol : float
        Largest polygonal deviation from the true tube, as a fraction of the
        wire radius (parametric hook), in (0, 0.1].

    Returns
    -------
    Hook
    """
    if not (isinstance(tol, (int, float)) and 0.0 < tol <= 0.1):
        raise ValueError(f"tol: got {tol!r}; expected a number in (0, 0.1]")
    transform = spec.transform
    rot, pos = transform[:3, :3], transform[:3, 3]
    if spec.is_mesh:
        parts = {}
        for name, path in (("eye", spec.mesh_eye), ("arm", spec.mesh_arm)):
            mesh = _load_mesh("mesh_" + name, path)  # type: ignore[arg-type]
            mesh.apply_transform(transform)
            parts[name] = mesh
        centrelines = None
        wire_radius = None
        centre_radius = None
        span = None
    else:
        parts, local_lines, span = _pigtail_local(spec, tol)
        for mesh in parts.values():
            mesh.apply_transform(transform)
        centrelines = {}
        for name, line in local_lines.items():
            world = line @ rot.T + pos
            world.setflags(write=False)
            centrelines[name] = world
        centrelines = MappingProxyType(centrelines)
        wire_radius = 0.5 * spec.wire_diameter
        centre_radius = 0.5 * (spec.eye_diameter + spec.wire_diameter)
    eye = EyeRing(
        centre=_frozen(pos),
        normal=_frozen(rot[:, 2]),
        arm_direction=_frozen(rot[:, 0]),
        inner_radius=0.5 * spec.eye_diameter,
        centreline_radius=centre_radius,
        wire_span=span,
    )
    return Hook(
        spec=spec,
        parts=MappingProxyType({name: parts[name] for name in PART_NAMES}),
        eye=eye,
        centrelines=centrelines,
        wire_radius=wire_radius,
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out
