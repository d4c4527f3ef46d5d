"""Compiled swept contact and clearance of a capsule-chain yarn against capsule-chain parts (numba).

The same test as the python-fcl path of :class:`~yarn_env.piecing.contact.ContactChecker`
(read its module docstring for the guarantees), on plain arrays and with the exact
segment-segment distance of :func:`~yarn_env.piecing.contact_parts._segment_distances`
in place of fcl's capsule distance:

* per part, a coarse bound from the group spheres: a part that the yarn cannot reach
  during the interval and that lies beyond ``clearance_horizon`` reports that bound;
* otherwise each yarn capsule ``i`` whose lower bound to some piece is within its sweep
  inflation ``2 h_i`` is tested, in increasing ``i``: first at ``p_now``, then by the
  depth-first bisection in time (earliest half first) until the inflation is at most
  ``sweep_tolerance * yarn_radius``; the first capsule found in contact is reported;
* the clearance at ``p_now`` by branch and bound over (capsule, piece) pairs; it is
  exact (to rounding) wherever the fcl path is exact to ``clearance_rtol``: tighter
  than that tolerance asks, and never overestimated.

The geometry is three packed arrays (fewer arguments make a cheaper call), all
lengths [m]:

* ``pieces (m, 11)``: per wire piece (a capsule of its part's wire radius) its start
  point (columns 0-2), ``end - start`` (3-5), midpoint (6-8), bounding-sphere radius,
  half the length plus the wire radius (9), and wire radius (10);
* ``groups (g, 4)``: group spheres, centre (0-2) and radius (3), each enclosing a run
  of pieces;
* ``ranges (P, 4)`` int64: per part its pieces ``ranges[p, 0]:ranges[p, 1]`` and
  groups ``ranges[p, 2]:ranges[p, 3]``.

Parameters ``prm (3,)``: yarn radius [m], bisection leaf inflation
``sweep_tolerance * yarn_radius`` [m] and ``clearance_horizon`` [m] (``inf`` allowed).
"""
from __future__ import annotations

import math
import numpy as np
from numba import njit

from yarn_env.physics.kernels import OUTER, INNER

__all__ = ["CompiledChains", "check_intervals"]

_SQRT3 = math.sqrt(3.0)
_TINY = 1e-300
NOT_TOUCHED = 0
TOUCH_SWEPT = 1
TOUCH_NOW = 2


@njit(**INNER)
def _segment_distance(px, py, pz, ux, uy, uz, ax, ay, az, vx, vy, vz):
    """Distance [m] between segments ``p + s u`` and ``a + t v``, ``s, t`` in [0, 1].

    The arithmetic of :func:`~yarn_env.piecing.contact_parts._segment_distances`
    (Ericson, Real-Time Collision Detection, sec. 5.1.9), one pair.
    """
    rx, ry, rz = px - ax, py - ay, pz - az
    a = ux * ux + uy * uy + uz * uz
    b = ux * vx + uy * vy + uz * vz
    c = ux * rx + uy * ry + uz * rz
    e = vx * vx + vy * vy + vz * vz
    f = vx * rx + vy * ry + vz * rz
    denom = a * e - b * b
    s = 0.0
    if denom > 1e-12 * a * e:
        s = min(max((b * f - c * e) / max(denom, _TINY), 0.0), 1.0)
    t = min(max((b * s + f) / max(e, _TINY), 0.0), 1.0)
    s = min(max((b * t - c) / max(a, _TINY), 0.0), 1.0)
    dx = rx + s * ux - t * vx
    dy = ry + s * uy - t * vy
    dz = rz + s * uz - t * vz
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(**INNER)
def _capsule_hits(pieces, p, q, radius, src, n_src, dst, first):
    """Whether the capsule ``p -> q`` (each (3,)) of ``radius`` touches a piece of ``src[:n_src]``.

    The pieces whose bounding sphere meets the capsule's are written to ``dst``, only up to
    the first touch where ``first`` (a ``np.bool_``, not a literal: one compilation for
    both uses); returns ``(touches, count written)``.
    """
    px, py, pz = p[0], p[1], p[2]
    ux, uy, uz = q[0] - px, q[1] - py, q[2] - pz
    cx, cy, cz = px + 0.5 * ux, py + 0.5 * uy, pz + 0.5 * uz
    reach = 0.5 * math.sqrt(ux * ux + uy * uy + uz * uz) + radius
    hit = False
    count = 0
    for k in range(n_src):
        j = src[k]
        w = pieces[j]
        dx, dy, dz = w[6] - cx, w[7] - cy, w[8] - cz
        rr = reach + w[9]
        if dx * dx + dy * dy + dz * dz > rr * rr:
            continue
        dst[count] = j
        count += 1
        if not hit:
            d = _segment_distance(px, py, pz, ux, uy, uz, w[0], w[1], w[2], w[3], w[4], w[5])
            hit = d - radius - w[10] <= 0.0
            if hit and first:
                return True, count
    return hit, count


@njit(**INNER)
def _swept_hit(pieces, prm, x0, x1, i, half, cand, n_cand, levels, stack_t, stack_d):
    """Whether yarn capsule ``i`` touches the part during the interval.

    ``cand[:n_cand]`` are the pieces it may reach; ``levels (depth + 1, m)`` holds
    the candidates of each bisection depth, ``stack_t (depth + 1, 2)`` and
    ``stack_d (depth + 1,)`` the pending sub-intervals.

    Returns
    -------
    int
        ``TOUCH_NOW``, ``TOUCH_SWEPT`` or ``NOT_TOUCHED``.
    """
    ry, leaf = prm[0], prm[1]
    # levels[0] as scratch: it is set to the candidates below
    now, _ = _capsule_hits(pieces, x1[i], x1[i + 1], ry, cand, n_cand, levels[0], np.bool_(True))
    if now:
        return TOUCH_NOW
    if half <= 0.0:
        return NOT_TOUCHED
    counts = np.empty(levels.shape[0], np.int64)
    for k in range(n_cand):
        levels[0, k] = cand[k]
    counts[0] = n_cand
    a0, b0 = x0[i], x0[i + 1]
    da, db = x1[i] - a0, x1[i + 1] - b0
    p = np.empty(3)
    q = np.empty(3)
    # Depth-first bisection of [0, 1], earliest half first; the capsule of radius
    # ry + (tb - ta) * half around the mid-time segment encloses everything swept
    # during [ta, tb]. A node at depth k reads the candidates of level k - 1 and
    # keeps those its capsule's sphere meets in level k, for its children.
    top = 1
    stack_t[0, 0], stack_t[0, 1], stack_d[0] = 0.0, 1.0, 1
    while top > 0:
        top -= 1
        ta, tb, depth = stack_t[top, 0], stack_t[top, 1], stack_d[top]
        inflation = (tb - ta) * half
        tm = 0.5 * (ta + tb)
        is_leaf = inflation <= leaf
        for c in range(3):
            p[c] = a0[c] + tm * da[c]
            q[c] = b0[c] + tm * db[c]
        radius = ry if is_leaf else ry + inflation
        hit, counts[depth] = _capsule_hits(pieces, p, q, radius, levels[depth - 1],
                                           counts[depth - 1], levels[depth], np.bool_(False))
        if not hit:
            continue
        if is_leaf:
            return TOUCH_SWEPT
        stack_t[top, 0], stack_t[top, 1], stack_d[top] = tm, tb, depth + 1
        stack_t[top + 1, 0], stack_t[top + 1, 1], stack_d[top + 1] = ta, tm, depth + 1
        top += 2
    return NOT_TOUCHED


@njit(**INNER)
def _clearance(pieces, prm, x1, j0, lower, upper):
    """Clearance [m] of the yarn at ``x1`` to pieces ``j0 : j0 + lower.shape[1]``, by branch and bound.

    ``lower (n - 1, m_part)`` bounds each (capsule, piece) distance from below,
    ``upper`` the part's distance from above. Capsules go in the order of their
    smallest bound; a pair is evaluated only when its bound is below the best
    distance found, so the result is the true distance.
    """
    if upper <= 0.0:
        return 0.0
    ry = prm[0]
    ns, mp = lower.shape
    row = np.empty(ns)
    order = np.empty(ns, np.int64)
    for i in range(ns):
        low = lower[i, 0]
        for jj in range(1, mp):
            low = min(low, lower[i, jj])
        row[i] = low
        # insertion sort of the capsules by their bound (a short list; ties in index order)
        k = i
        while k > 0 and row[order[k - 1]] > low:
            order[k] = order[k - 1]
            k -= 1
        order[k] = i
    best = upper
    for i in order:
        if row[i] >= best:
            break
        px, py, pz = x1[i, 0], x1[i, 1], x1[i, 2]
        ux, uy, uz = x1[i + 1, 0] - px, x1[i + 1, 1] - py, x1[i + 1, 2] - pz
        for jj in range(mp):
            if lower[i, jj] >= best:
                continue
            w = pieces[j0 + jj]
            d = _segment_distance(px, py, pz, ux, uy, uz, w[0], w[1], w[2], w[3], w[4], w[5])
            d -= ry + w[10]
            if d < best:
                best = d
                if best <= 0.0:
                    return 0.0
    return best


@njit(**INNER)
def _near_part(pieces, j0, j1, prm, x0, x1, mids, half_len, half, depth):
    """Swept contact (first capsule or -1) and clearance of the part of pieces ``j0:j1``."""
    ry = prm[0]
    ns, mp = mids.shape[0], j1 - j0
    lower = np.empty((ns, mp))
    upper = math.inf
    for i in range(ns):
        mx, my, mz = mids[i, 0], mids[i, 1], mids[i, 2]
        for jj in range(mp):
            w = pieces[j0 + jj]
            dx, dy, dz = mx - w[6], my - w[7], mz - w[8]
            cd = math.sqrt(dx * dx + dy * dy + dz * dz)
            upper = min(upper, cd)  # both midpoints lie on the centrelines
            # the capsule swept over the interval lies within 2 half[i] of the one at x1
            lower[i, jj] = cd - half_len[i] - (w[9] + ry)
    upper -= ry + pieces[j0, 10]
    cand = np.empty(mp, np.int64)
    levels = np.empty((depth + 1, mp), np.int64)
    stack_t = np.empty((depth + 1, 2))
    stack_d = np.empty(depth + 1, np.int64)
    touch = -1
    for i in range(ns):
        # not a literal 0: the call below would be typed, and compiled, for Literal[int](0) too
        n_cand = np.int64(0)
        for jj in range(mp):
            if lower[i, jj] <= 2.0 * half[i]:
                cand[n_cand] = j0 + jj
                n_cand += 1
        if n_cand == 0:
            continue
        state = _swept_hit(pieces, prm, x0, x1, i, half[i], cand, n_cand, levels, stack_t, stack_d)
        if state == TOUCH_NOW:
            return i, 0.0
        if state == TOUCH_SWEPT:
            touch = i
            break
    return touch, _clearance(pieces, prm, x1, j0, lower, upper)


@njit(**INNER)
def _check_interval(pieces, groups, ranges, prm, x0, x1, first, clear):
    """One interval ``x0 -> x1`` (each (n, 3), finite).

    Writes per part the first capsule in contact (-1: none) into ``first (P,)``
    and the clearance at ``x1`` [m] into ``clear (P,)``.
    """
    ry, leaf, horizon = prm[0], prm[1], prm[2]
    n = x1.shape[0]
    big_dx = 0.0
    big_seg = 0.0
    for s in range(n):
        for c in range(3):
            big_dx = max(big_dx, abs(x1[s, c] - x0[s, c]))
            if s + 1 < n:
                big_seg = max(big_seg, abs(x1[s + 1, c] - x1[s, c]))
    # sqrt(3) max |component| bounds the largest sample displacement and segment length
    reach = _SQRT3 * big_dx
    seg_half = 0.5 * _SQRT3 * big_seg
    mids = np.empty((0, 3))
    half_len = np.empty(0)
    half = np.empty(0)
    depth = 1
    for p in range(ranges.shape[0]):
        # coarse lower bound: every point of the yarn at x1 lies within seg_half of a
        # sample, and the capsule swept over the interval within reach of the one at x1
        bound = math.inf
        for g in range(ranges[p, 2], ranges[p, 3]):
            gx, gy, gz = groups[g, 0], groups[g, 1], groups[g, 2]
            dmin = math.inf
            for s in range(n):
                dx, dy, dz = x1[s, 0] - gx, x1[s, 1] - gy, x1[s, 2] - gz
                dmin = min(dmin, dx * dx + dy * dy + dz * dz)
            bound = min(bound, math.sqrt(dmin) - (groups[g, 3] + ry))
        bound -= seg_half
        if bound > reach and bound > horizon:
            first[p], clear[p] = -1, bound
            continue
        if mids.shape[0] == 0:  # the per-capsule data, once per interval
            mids = np.empty((n - 1, 3))
            half_len = np.empty(n - 1)
            half = np.empty(n - 1)
            disp = np.empty(n)
            for s in range(n):
                dx, dy, dz = x1[s, 0] - x0[s, 0], x1[s, 1] - x0[s, 1], x1[s, 2] - x0[s, 2]
                disp[s] = math.sqrt(dx * dx + dy * dy + dz * dz)
            for i in range(n - 1):
                dx, dy, dz = x1[i + 1, 0] - x1[i, 0], x1[i + 1, 1] - x1[i, 1], x1[i + 1, 2] - x1[i, 2]
                half_len[i] = 0.5 * math.sqrt(dx * dx + dy * dy + dz * dz)
                mids[i, 0] = x1[i, 0] + 0.5 * dx
                mids[i, 1] = x1[i, 1] + 0.5 * dy
                mids[i, 2] = x1[i, 2] + 0.5 * dz
                half[i] = 0.5 * max(disp[i], disp[i + 1])
            width = 0.0
            for i in range(n - 1):
                width = max(width, half[i])
            while width > leaf:  # bisection depths down to the leaf inflation
                width *= 0.5
                depth += 1
        first[p], clear[p] = _near_part(pieces, ranges[p, 0], ranges[p, 1], prm, x0, x1,
                                        mids, half_len, half, depth)


@njit(**OUTER, nogil=True)
def check_intervals(pieces, groups, ranges, prm, frames, stop_at_contact, first, clear):
    """Swept contact over the intervals ``frames[k] -> frames[k + 1]`` in order.

    Parameters
    ----------
    pieces, groups, ranges, prm
        The hook and the tolerances (see the module docstring).
    frames : (K + 1, n, 3) float
        Yarn centre-line samples at consecutive instants [m].
    stop_at_contact : bool
        Stop after the first interval in which a part is touched.
    first : (K, P) int64
        Out: per interval and part, the first yarn capsule in contact or -1.
    clear : (K, P) float
        Out: per interval and part, the clearance at the interval's end [m].

    Returns
    -------
    checked : int
        The number of intervals checked (rows written), or ``-1 - k`` when frame
        ``k`` holds a non-finite value (nothing is checked then).
    hit : int
        The first interval in which a part was touched, or -1.
    """
    for k in range(frames.shape[0]):
        for s in range(frames.shape[1]):
            for c in range(3):
                if not math.isfinite(frames[k, s, c]):
                    return -1 - k, -1
    hit = -1
    for k in range(frames.shape[0] - 1):
        _check_interval(pieces, groups, ranges, prm, frames[k], frames[k + 1], first[k], clear[k])
        if hit < 0:
            for p in range(first.shape[1]):
                if first[k, p] >= 0:
                    hit = k
            if hit >= 0 and stop_at_contact:
                return k + 1, hit
    return frames.shape[0] - 1, hit


class CompiledChains:
    """The kernels bound to one hook's capsule-chain parts and one checker's tolerances.

    Parameters
    ----------
    parts : sequence of :class:`~yarn_env.piecing.contact_parts._ChainPart`
        In report order.
    yarn_radius, sweep_tolerance, clearance_horizon : float
        As for :class:`~yarn_env.piecing.contact.ContactChecker` (the clearance
        here is exact, tighter than any ``clearance_rtol``).
    """

    def __init__(self, parts, yarn_radius: float, sweep_tolerance: float,
                 clearance_horizon: float) -> None:
        self.pieces = np.ascontiguousarray(np.vstack([
            np.column_stack([p.starts, p.dirs, p.centres, p.radii, np.full(len(p.radii), p.radius)])
            for p in parts]))
        self.groups = np.ascontiguousarray(np.vstack([
            np.column_stack([p.group_centres, p.group_radii]) for p in parts]))
        n_pieces = np.cumsum([0] + [len(p.radii) for p in parts])
        n_groups = np.cumsum([0] + [len(p.group_radii) for p in parts])
        self.ranges = np.column_stack([n_pieces[:-1], n_pieces[1:], n_groups[:-1], n_groups[1:]])
        self.ranges = np.ascontiguousarray(self.ranges, dtype=np.int64)
        self.prm = np.array([yarn_radius, sweep_tolerance * yarn_radius, clearance_horizon])
        self.n_parts = len(parts)
        self._first = np.empty((0, self.n_parts), np.int64)
        self._clear = np.empty((0, self.n_parts))
        self._pair = np.empty((2, 0, 3))

    def pair(self, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
        """``x0, x1 (n, 3)`` [m] as frames ``(2, n, 3)``, in a buffer that the next call overwrites."""
        if self._pair.shape[1:] != x0.shape:
            self._pair = np.empty((2,) + x0.shape)
        self._pair[0] = x0
        self._pair[1] = x1
        return self._pair

    def run(self, frames: np.ndarray, stop_at_contact: bool) -> tuple[np.ndarray, np.ndarray, int, int]:
        """:func:`check_intervals` on ``frames (K + 1, n, 3)`` [m].

        Returns
        -------
        first : (K, P) int64
        clear : (K, P) float
            Views of buffers that the next call overwrites.
        checked, hit : int
            See :func:`check_intervals`.
        """
        xs = np.ascontiguousarray(frames, dtype=float)
        k = xs.shape[0] - 1
        if self._first.shape[0] < k:
            self._first = np.empty((k, self.n_parts), np.int64)
            self._clear = np.empty((k, self.n_parts))
        first, clear = self._first[:k], self._clear[:k]
        checked, hit = check_intervals(self.pieces, self.groups, self.ranges, self.prm, xs,
                                       bool(stop_at_contact), first, clear)
        return first, clear, checked, hit
