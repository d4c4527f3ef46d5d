"""The scene's rigid bodies as one packed array of primitives for the compiled kernels.

:func:`pack` turns the ``[[bodies]]`` specs (:class:`~yarn_env.bodies.spec.BodySpec`) and
the guide hook (:class:`~yarn_env.bodies.hook.Hook`) into a :class:`Geometry`: the rows
of :mod:`yarn_env.bodies.distance_kernels` (a parametric hook's wire is a chain of
capsules, exactly its solid; a mesh is its triangles as a shell), one body's rows
consecutive, with the body names in body-index order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import distance_kernels as dk
from .spec import BodySpec


@dataclass(frozen=True)
class Geometry:
    """Packed primitives.

    Attributes
    ----------
    P : (m, N_COL) float, the rows (read-only), moving bodies placed at time 0
    names : tuple of str, the bodies' names by body index
    B : (n_bodies, 6) float, per body a sphere holding all its primitives' spheres (centre
        (3), radius [m]; inf for a plane) and its rows ``P[B[b, 4]:B[b, 5]]``
    """

    P: np.ndarray
    names: tuple
    B: np.ndarray = None

    def __post_init__(self):
        if self.B is None:
            object.__setattr__(self, "B", body_spheres(self.P, len(self.names)))

    @property
    def n_bodies(self) -> int:
        return len(self.names)

    @property
    def moving(self) -> bool:
        """Whether a body translates (``velocity``; :func:`~yarn_env.bodies.distance_kernels.place_bodies`)."""
        return bool(np.any(self.P[:, dk.C_VEL:dk.C_VEL + 3] != 0.0))

    def min_feature(self) -> float:
        """The smallest size a yarn point may travel in one step near a body [m]
        (:data:`~yarn_env.bodies.distance_kernels.C_TRAVEL`; inf for planes only)."""
        return float(self.P[:, dk.C_TRAVEL].min()) if len(self.P) else np.inf


def body_spheres(P: np.ndarray, n_bodies: int) -> np.ndarray:
    """The :attr:`Geometry.B` of the rows ``P`` (one body's rows consecutive)."""
    B = np.zeros((n_bodies, 6))
    for b in range(n_bodies):
        rows = np.flatnonzero(P[:, 1] == b)
        if rows.size == 0:
            B[b, 4] = B[b, 5] = 0
            continue
        c = P[rows, dk.C_BOUND:dk.C_BOUND + 3]
        r = P[rows, dk.C_BOUND_R]
        if not np.all(np.isfinite(r)):
            centre, radius = c[0], np.inf
        else:
            centre = 0.5 * (c.min(axis=0) + c.max(axis=0))
            radius = float((np.linalg.norm(c - centre, axis=1) + r).max())
        B[b, :3], B[b, 3], B[b, 4], B[b, 5] = centre, radius, rows[0], rows[-1] + 1
    B.setflags(write=False)
    return B


def _row(kind: int, body: int, mu: float) -> np.ndarray:
    r = np.zeros(dk.N_COL)
    r[0], r[1], r[dk.C_MU] = kind, body, mu
    return r


def _capsule(a, b, radius, body, mu, spin=0.0) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    r = _row(dk.CAPSULE, body, mu)
    u = b - a
    length = float(np.linalg.norm(u))
    r[2:5], r[5:8] = a, u
    r[8:11] = u / length if length > 0 else (0.0, 0.0, 1.0)
    r[14] = radius
    r[dk.C_BOUND:dk.C_BOUND + 3] = 0.5 * (a + b)
    r[dk.C_BOUND_R] = 0.5 * length + radius
    r[dk.C_TRAVEL] = radius
    r[dk.C_SPIN] = spin
    return r


def _body_rows(spec: BodySpec, body: int, mu: float) -> list[np.ndarray]:
    rows = _shape_rows(spec, body, spec.friction if spec.friction is not None else mu)
    for r in rows:
        r[dk.C_VEL:dk.C_VEL + 3] = spec.velocity
    return rows


def _shape_rows(spec: BodySpec, body: int, mu: float) -> list[np.ndarray]:
    if spec.shape == "capsule":
        c, a = np.asarray(spec.center), np.asarray(spec.axis)
        h = 0.5 * spec.length
        return [_capsule(c - h * a, c + h * a, spec.radius, body, mu, spec.angular_velocity)]
    if spec.shape == "cylinder":
        r = _row(dk.CYLINDER, body, mu)
        r[2:5], r[5:8] = spec.center, spec.axis
        r[14], r[15] = spec.radius, 0.5 * spec.length
        r[dk.C_BOUND:dk.C_BOUND + 3] = spec.center
        r[dk.C_BOUND_R] = float(np.hypot(spec.radius, 0.5 * spec.length))
        r[dk.C_TRAVEL] = min(spec.radius, 0.5 * spec.length)
        r[dk.C_SPIN] = spec.angular_velocity
        return [r]
    if spec.shape == "plane":
        r = _row(dk.PLANE, body, mu)
        r[2:5], r[5:8] = spec.point, spec.normal
        r[dk.C_BOUND:dk.C_BOUND + 3] = spec.point
        r[dk.C_BOUND_R] = np.inf
        r[dk.C_TRAVEL] = np.inf
        return [r]
    if spec.shape == "box":
        z, x = np.asarray(spec.axis), np.asarray(spec.x_axis)
        y = np.cross(z, x)
        half = 0.5 * np.asarray(spec.size)
        r = _row(dk.BOX, body, mu)
        r[2:5], r[5:8], r[8:11], r[11:14] = spec.center, x, y, z
        r[14:17] = half
        r[dk.C_BOUND:dk.C_BOUND + 3] = spec.center
        r[dk.C_BOUND_R] = float(np.linalg.norm(half))
        r[dk.C_TRAVEL] = float(half.min())
        return [r]
    import trimesh
    mesh = trimesh.load(spec.file, force="mesh")
    return _triangle_rows(np.asarray(mesh.triangles) + np.asarray(spec.center), body, mu)


def _triangle_rows(tri: np.ndarray, body: int, mu: float) -> list[np.ndarray]:
    rows = []
    for t in tri:
        r = _row(dk.TRIANGLE, body, mu)
        r[2:5], r[5:8], r[8:11] = t[0], t[1], t[2]
        c = t.mean(axis=0)
        r[dk.C_BOUND:dk.C_BOUND + 3] = c
        r[dk.C_BOUND_R] = float(np.linalg.norm(t - c, axis=1).max())
        r[dk.C_TRAVEL] = 0.0
        rows.append(r)
    return rows


def pack(bodies=(), hook=None, friction: float = 0.0) -> Geometry:
    """The :class:`Geometry` of ``bodies`` (specs) and ``hook`` (a built hook or None; its
    parts become the bodies ``"hook.eye"`` and ``"hook.arm"``), with ``friction`` for the
    bodies that name none."""
    rows: list[np.ndarray] = []
    names: list[str] = []
    if hook is not None:
        for part in ("eye", "arm"):
            body = len(names)
            names.append(f"hook.{part}")
            if hook.is_parametric:
                line = np.asarray(hook.centrelines[part])
                rows += [_capsule(a, b, hook.wire_radius, body, friction)
                         for a, b in zip(line[:-1], line[1:])]
            else:
                rows += _triangle_rows(np.asarray(hook.parts[part].triangles), body, friction)
    for spec in bodies:
        body = len(names)
        names.append(spec.name)
        rows += _body_rows(spec, body, friction)
    P = np.ascontiguousarray(np.array(rows, dtype=float).reshape(-1, dk.N_COL))
    P.setflags(write=False)
    return Geometry(P, tuple(names))
