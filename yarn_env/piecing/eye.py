"""Where a yarn polyline passes through the hook's eye, and how far it is from the eye's centre
(the geometry of the success test and of the progress reward).

Both run as small compiled loops (:func:`_crossing`, :func:`_polyline_distance`) on
the heights above the eye plane that numpy's ``(pts - centre) @ normal`` gives; each sum
of three terms is added in the order numpy's expression for it adds them (noted there:
on x86-64 that gives the numbers of the numpy expressions bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from yarn_env.physics.kernels import OUTER
from yarn_env.piecing.contact_parts import ContactInputError, _is_number, _polyline
from yarn_env.bodies.hook import Hook

__all__ = ["EyeCrossing", "crosses_eye", "eye_crossing", "eye_margin", "point_polyline_distance"]


@dataclass(frozen=True)
class EyeCrossing:
    """Where a yarn polyline passes through the eye.

    Attributes
    ----------
    point : (3,) float
        Intersection with the eye plane [m].
    radial_distance : float
        Distance of ``point`` from the eye centre [m].
    segment : int
        Index ``i`` of the crossing segment (samples ``i, i+1``).
    direction : int
        +1 when the segment goes along the eye normal, -1 against it.
    """

    point: np.ndarray
    radial_distance: float
    segment: int
    direction: int


def eye_crossing(hook: Hook, points: object, margin: float = 0.0) -> EyeCrossing | None:
    """First crossing of the eye's open disc by a yarn polyline.

    A segment crosses when its end points lie on different sides of the eye
    plane (a point on the plane counts as the negative side) and the
    intersection point is strictly closer to the eye centre than
    ``inner_radius - margin``.

    Parameters
    ----------
    hook : Hook
    points : (n, 3) float
        Yarn centre-line samples [m], n >= 2.
    margin : float
        Clearance subtracted from the rim's inner radius [m], typically the
        yarn radius; ``0 <= margin < inner_radius``.

    Returns
    -------
    EyeCrossing or None
        The crossing with the lowest segment index, or None.
    """
    pts = np.ascontiguousarray(_polyline("points", points))
    ring = hook.eye
    if not (_is_number(margin) and math.isfinite(margin) and 0.0 <= margin < ring.inner_radius):
        raise ContactInputError(
            f"margin: got {margin!r}; expected a number in [0, inner_radius={ring.inner_radius!r}) [m]"
        )
    return _eye_crossing(hook, pts, float(margin))


def _eye_crossing(hook: Hook, pts: np.ndarray, margin: float) -> EyeCrossing | None:
    """:func:`eye_crossing` of checked arguments: ``pts (n, 3)`` float64 C-contiguous, finite."""
    ring = hook.eye
    h = (pts - ring.centre) @ ring.normal   # heights above the eye plane (n,) [m]
    point = np.empty(3)
    i, rad = _crossing(pts, h, ring.centre, ring.inner_radius - margin, point)
    if i < 0:
        return None
    point.setflags(write=False)
    return EyeCrossing(point=point, radial_distance=rad, segment=i,
                       direction=1 if h[i + 1] > h[i] else -1)


@njit(**OUTER)
def _crossing(pts, h, centre, limit, point):
    """The first segment ``i`` of ``pts (n, 3)`` [m] whose ends' heights ``h (n,)`` [m]
    lie on different sides of the plane (``h > 0`` and not) and whose intersection
    with it lies strictly within ``limit`` [m] of ``centre (3,)``: ``(i, distance)``,
    the intersection written to ``point (3,)``; ``(-1, 0.0)`` when there is none."""
    for i in range(pts.shape[0] - 1):
        if (h[i] > 0.0) == (h[i + 1] > 0.0):
            continue
        t = h[i] / (h[i] - h[i + 1])
        x0 = pts[i, 0] + t * (pts[i + 1, 0] - pts[i, 0])
        x1 = pts[i, 1] + t * (pts[i + 1, 1] - pts[i, 1])
        x2 = pts[i, 2] + t * (pts[i + 1, 2] - pts[i, 2])
        e0, e1, e2 = x0 - centre[0], x1 - centre[1], x2 - centre[2]
        rad = math.sqrt((e0 * e0 + e1 * e1) + e2 * e2)   # np.linalg.norm(axis=1)'s order
        if rad < limit:
            point[0], point[1], point[2] = x0, x1, x2
            return i, rad
    return -1, 0.0


def crosses_eye(hook: Hook, points: object, margin: float = 0.0) -> bool:
    """Whether the yarn polyline passes through the eye's open disc.

    See :func:`eye_crossing` for the definition and parameters.
    """
    return eye_crossing(hook, points, margin) is not None


def point_polyline_distance(c: object, pts: object) -> float:
    """Distance [m] from point ``c (3,)`` to the polyline through ``pts (n, 3)``, n >= 2
    (nan where a coordinate is nan)."""
    c = np.array(c, dtype=np.float64)
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    if c.shape != (3,) or pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
        raise ValueError(f"point of shape {c.shape} and polyline of shape {pts.shape}: "
                         "expected (3,) and (n, 3) with n >= 2")
    return _polyline_distance(c, pts)


@njit(**OUTER)
def _polyline_distance(c, pts):
    """:func:`point_polyline_distance` of float64 arrays of checked shapes.

    Each segment ``a -> a + d`` is clamped at ``s = clip((w . d) / max(d . d, 1e-300), 0, 1)``,
    ``w = c - a``; the sums of three products are those of ``np.einsum("ij,ij->i")``,
    ``(x0 y0 + x2 y2) + x1 y1``."""
    best = math.inf
    for i in range(pts.shape[0] - 1):
        d0 = pts[i + 1, 0] - pts[i, 0]
        d1 = pts[i + 1, 1] - pts[i, 1]
        d2 = pts[i + 1, 2] - pts[i, 2]
        w0, w1, w2 = c[0] - pts[i, 0], c[1] - pts[i, 1], c[2] - pts[i, 2]
        dd = (d0 * d0 + d2 * d2) + d1 * d1
        s = ((w0 * d0 + w2 * d2) + w1 * d1) / max(dd, 1e-300)
        if s < 0.0:
            s = 0.0
        elif s > 1.0:
            s = 1.0
        e0, e1, e2 = w0 - s * d0, w1 - s * d1, w2 - s * d2
        r = (e0 * e0 + e2 * e2) + e1 * e1
        if r != r:
            return math.nan
        if r < best:
            best = r
    return math.sqrt(best)


def eye_margin(hook: Hook, points: object, yarn_radius: float = 0.0) -> float:
    """A smooth margin of "the yarn lies inside the eye" [m]: the eye's clear radius less
    ``yarn_radius`` less the distance of the eye's centre from the yarn polyline
    ``points (n, 3)`` [m]; positive where the yarn's centre line passes the eye's centre
    closer than the rim leaves room for. Differentiable in ``points`` wherever the nearest
    point of the polyline stays on one segment (the objective of
    :mod:`yarn_env.policies.gradient`)."""
    return float(hook.eye.inner_radius - yarn_radius
                 - point_polyline_distance(hook.eye.centre, points))
