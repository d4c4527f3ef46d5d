"""Yarn-hook contact: the swept capsule test, through compiled kernels or python-fcl.

The eye-crossing geometry lives in :mod:`yarn_env.piecing.eye` (re-exported here).

The yarn is a chain of capsules: the segment between consecutive centre-line
samples, of radius ``yarn_radius``.

Swept test and its guarantee
----------------------------
:meth:`ContactChecker.check` receives the samples at two instants and assumes
each sample moves on a straight line between them (linear interpolation in
time).  For a segment whose ends move ``p0 -> p0'`` and ``p1 -> p1'`` every
point of the swept segment lies within ``h = max(|p0'-p0|, |p1'-p1|) / 2`` of
the mid-time segment ``((p0+p0')/2, (p1+p1')/2)``, so the capsule around it of
radius ``yarn_radius + h`` encloses the swept capsule.  If that capsule does
not touch a part there is no contact; otherwise the time interval is bisected
(halving ``h``) until ``h <= sweep_tolerance * yarn_radius`` and the true
capsule at the sub-interval's mid-time is tested.  The state at ``p_now`` is
always tested exactly.  Hence

* every reported contact is real: the true capsule touches the part at some
  interpolated instant;
* no contact is missed if at some instant the yarn capsule *shrunk* to radius
  ``(1 - sweep_tolerance) * yarn_radius`` touches the part (contact deeper
  than ``sweep_tolerance * yarn_radius``), however far the yarn moved between
  the two checks; contact at ``p_now`` is never missed.

Solids
------
A parametric hook is represented exactly by solid ``fcl.Capsule`` chains along
its wire centrelines (a tube around a polyline is exactly a union of
capsules), so a yarn capsule inside the wire is in contact.  A mesh part is an
``fcl.BVHModel``, which is only a surface; a capsule that touches no triangle
is also tested for lying inside the solid (generalised winding number of one
of its points, which needs a closed mesh) when it lies within the part's box
and is thin enough to fit inside it.

Clearance
---------
``min_clearance`` is the surface-to-surface distance at ``p_now``, never
overestimated.  Within ``clearance_horizon`` of a part it is exact to the
relative tolerance ``clearance_rtol``; farther away a cheap lower bound is
reported (see :class:`ContactChecker`).

Engines
-------
A parametric hook is checked by default by the compiled kernels of
:mod:`yarn_env.piecing.contact_kernels` (the same test with an exact
segment-segment distance in place of fcl's capsule distance, the same
guarantees, and a clearance that is exact wherever fcl's is exact to
``clearance_rtol``); ``engine="fcl"`` selects python-fcl, the path of mesh hooks and
the reference the kernels are tested against.  :meth:`ContactChecker.check_frames`
checks the consecutive intervals of a sequence of samples in one call.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy.spatial.distance import cdist

from yarn_env.piecing.contact_kernels import CompiledChains
from yarn_env.piecing.contact_parts import (ContactInputError, _ChainPart, _FineData,
                                            _is_number, _MeshPart, _near_pieces, _polyline,
                                            _segment_distances, _YarnCapsule)
from yarn_env.piecing.eye import EyeCrossing, crosses_eye, eye_crossing
from yarn_env.bodies.hook import PART_NAMES, Hook

logger = logging.getLogger(__name__)

__all__ = [
    "ContactChecker",
    "ContactInputError",
    "ContactReport",
    "ENGINES",
    "EyeCrossing",
    "FramesReport",
    "crosses_eye",
    "eye_crossing",
]

_TOUCH_NOW = 2
_TOUCH_SWEPT = 1
_SQRT3 = math.sqrt(3.0)
_BATCH_PAIRS = 16  # above this many pairs, clearances are batched in numpy
#: contact engines: "auto" (compiled for a parametric hook, fcl for meshes), "compiled", "fcl"
ENGINES = ("auto", "compiled", "fcl")
_INSTALL_HINT = "python-fcl is required for contact checks: install it with `pip install python-fcl`"


def _import_fcl() -> Any:
    try:
        import fcl  # noqa: PLC0415  (imported at the point of use)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(_INSTALL_HINT) from exc
    return fcl


# --------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ContactReport:
    """Result of one :meth:`ContactChecker.check` (same keys for every part).

    Attributes
    ----------
    contact : mapping of str to bool
        Per part: whether the yarn touched it at some instant of the checked
        interval (see the module's sweep guarantee).
    min_clearance : mapping of str to float
        Per part: surface-to-surface distance at ``p_now`` [m]; 0.0 when
        touching or overlapping.
    first_sample : mapping of str to int or None
        Per part: index ``i`` of the first yarn capsule (samples ``i, i+1``)
        found in contact, or None.
    """

    contact: Mapping[str, bool]
    min_clearance: Mapping[str, float]
    first_sample: Mapping[str, int | None]

    @property
    def any_contact(self) -> bool:
        """Whether any part was touched."""
        return any(self.contact.values())


@dataclass(frozen=True)
class FramesReport:
    """Result of one :meth:`ContactChecker.check_frames`.

    Attributes
    ----------
    first_contact : int or None
        Index ``k`` of the first interval ``frames[k] -> frames[k + 1]`` in
        which a part was touched, or None.
    checked : int
        Number of intervals checked: up to and including ``first_contact``
        when stopping at contact, else all of them.
    report : ContactReport
        The report of interval ``first_contact``, or of the last interval
        checked when there is no contact.
    min_clearance : mapping of str to float
        Per part: the smallest ``min_clearance`` of the intervals checked [m].
    """

    first_contact: int | None
    checked: int
    report: ContactReport
    min_clearance: Mapping[str, float]


def _points(name: str, points: object) -> np.ndarray:
    """Like :func:`_polyline` without the finiteness test (done by the caller)."""
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 2:
        return _polyline(name, arr)
    return arr


# --------------------------------------------------------------------------
# checker
# --------------------------------------------------------------------------


class ContactChecker:
    """Conservative swept contact between a capsule-chain yarn and a hook.

    Parameters
    ----------
    hook : Hook
    yarn_radius : float
        Yarn radius [m], > 0.
    sweep_tolerance : float
        Bisection stops once the sweep inflation is at most this fraction of
        ``yarn_radius``; in (0, 1).  See the module docstring for the
        resulting guarantee.
    clearance_rtol : float
        Relative accuracy of ``min_clearance`` near the hook, in [0, 1).
    clearance_horizon : float
        Distance [m] beyond which ``min_clearance`` is only a cheap lower
        bound, > 0 (``math.inf`` for always accurate).
    engine : str
        One of :data:`ENGINES`: ``"compiled"`` (parametric hooks only),
        ``"fcl"``, or ``"auto"`` (compiled where possible).  The resolved
        choice is the attribute ``engine``.

    Notes
    -----
    ``min_clearance`` never exceeds the true clearance ``d``.  It is 0.0
    exactly when touching; when ``d < clearance_horizon`` it satisfies
    ``d * (1 - clearance_rtol) <= min_clearance <= d``; beyond the horizon it
    may be lower, by at most about the part's coarse bounding-sphere diameter
    plus a yarn segment length, and it is still
    ``>= (1 - clearance_rtol) * clearance_horizon``.

    The fcl objects for the hook are built once and the yarn capsule object
    is reused.  Each check first bounds the distance of every yarn segment to
    a few coarse spheres per part; a part that the yarn cannot reach during
    the interval and that lies beyond the horizon costs nothing more.  Near
    the hook, a segment-versus-piece bounding-sphere prefilter decides which
    pairs reach fcl (or the compiled segment distance, which runs the same
    prefilters on packed arrays).  A checker reuses one fcl object for the
    yarn and its kernel's buffers, so it is not safe to share between threads.
    """

    def __init__(
        self,
        hook: Hook,
        yarn_radius: float,
        sweep_tolerance: float = 0.1,
        clearance_rtol: float = 0.01,
        clearance_horizon: float = 0.01,
        engine: str = "auto",
    ) -> None:
        if not (_is_number(yarn_radius) and math.isfinite(yarn_radius) and yarn_radius > 0):
            raise ContactInputError(
                f"yarn_radius: got {yarn_radius!r}; expected a finite number > 0 [m]"
            )
        if not (_is_number(sweep_tolerance) and 0.0 < sweep_tolerance < 1.0):
            raise ContactInputError(
                f"sweep_tolerance: got {sweep_tolerance!r}; expected a number in (0, 1)"
            )
        if not (_is_number(clearance_rtol) and 0.0 <= clearance_rtol < 1.0):
            raise ContactInputError(
                f"clearance_rtol: got {clearance_rtol!r}; expected a number in [0, 1)"
            )
        if not (_is_number(clearance_horizon) and clearance_horizon > 0.0):
            raise ContactInputError(
                f"clearance_horizon: got {clearance_horizon!r}; "
                "expected a number > 0 [m] (math.inf allowed)"
            )
        if engine not in ENGINES or (engine == "compiled" and hook.centrelines is None):
            allowed = ENGINES if hook.centrelines is not None else ("auto", "fcl")
            raise ContactInputError(
                f"engine: got {engine!r}; expected one of {allowed} for this "
                f"{'parametric' if hook.centrelines is not None else 'mesh'} hook"
            )
        fcl = _import_fcl()
        self.hook = hook
        self.yarn_radius = float(yarn_radius)
        self.sweep_tolerance = float(sweep_tolerance)
        self.clearance_rtol = float(clearance_rtol)
        self.clearance_horizon = float(clearance_horizon)
        self._yarn = _YarnCapsule(fcl)
        parts: list[_ChainPart | _MeshPart] = []
        if hook.centrelines is not None:
            r = float(hook.wire_radius)  # type: ignore[arg-type]
            group = 1.25 * (hook.eye.inner_radius + 2.0 * r)
            for name in PART_NAMES:
                line = np.asarray(hook.centrelines[name])
                parts.append(_ChainPart(fcl, name, line, r, 4.0 * r, group))
        else:
            for name in PART_NAMES:
                parts.append(_MeshPart(fcl, name, hook.parts[name]))
        for part in parts:
            part.reach = part.radii + self.yarn_radius
        self._parts = parts
        self._names = tuple(p.name for p in parts)
        self._group_centres = np.vstack([p.group_centres for p in parts])
        self._group_reach = np.concatenate([p.group_radii for p in parts]) + self.yarn_radius
        self._group_reach = self._group_reach.tolist()
        counts = np.cumsum([0] + [len(p.group_radii) for p in parts])
        self._group_slices = [(int(s), int(e)) for s, e in zip(counts[:-1], counts[1:])]
        self.engine = "fcl" if engine == "fcl" or hook.centrelines is None else "compiled"
        self._kernel = None
        if self.engine == "compiled":
            self._kernel = CompiledChains(parts, self.yarn_radius, self.sweep_tolerance,
                                          self.clearance_horizon)

    @property
    def part_names(self) -> tuple[str, ...]:
        """Names of the hook parts, as used in every report."""
        return self._names

    # ------------------------------------------------------------------
    def check(self, p_prev: object, p_now: object) -> ContactReport:
        """Swept contact over one interval and the clearance at its end.

        Parameters
        ----------
        p_prev, p_now : (n, 3) float
            Yarn centre-line samples at the previous and current instant [m],
            same sampling, n >= 2.

        Returns
        -------
        ContactReport
        """
        x0 = _points("p_prev", p_prev)
        x1 = _points("p_now", p_now)
        if x0.shape != x1.shape:
            raise ContactInputError(
                f"p_now: got shape {x1.shape}; expected the shape of p_prev {x0.shape} (same sampling)"
            )
        if self._kernel is not None:
            first, clear, checked, _ = self._kernel.run(self._kernel.pair(x0, x1), False)
            if checked < 0:  # a non-finite frame
                _polyline(("p_prev", "p_now")[-1 - checked], (x0, x1)[-1 - checked])
            return self._report(first[0], clear[0])
        return self._check_fcl(x0, x1)

    def check_frames(self, frames: object, stop_at_contact: bool = True) -> FramesReport:
        """Swept contact over the consecutive intervals of a sequence of samples.

        The same as :meth:`check` on ``(frames[k], frames[k + 1])`` for
        ``k = 0, 1, ...`` in turn, in one call (one compiled loop for a
        parametric hook).

        Parameters
        ----------
        frames : (K + 1, n, 3) float
            Yarn centre-line samples at K + 1 consecutive instants [m],
            K >= 1, n >= 2.
        stop_at_contact : bool
            Stop after the first interval in which a part is touched.

        Returns
        -------
        FramesReport
        """
        try:
            xs = np.asarray(frames, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ContactInputError(f"frames: could not convert to a float array ({exc})") from exc
        if xs.ndim != 3 or xs.shape[0] < 2 or xs.shape[1] < 2 or xs.shape[2] != 3:
            raise ContactInputError(
                f"frames: got an array of shape {xs.shape}; expected (K + 1, n, 3) with K >= 1, n >= 2"
            )
        checked, hit, first, clear = self._scan(xs, stop_at_contact)
        row = checked - 1 if hit < 0 else hit
        low = clear[:checked].min(axis=0).tolist()
        return FramesReport(None if hit < 0 else hit, checked, self._report(first[row], clear[row]),
                            MappingProxyType(dict(zip(self._names, low))))

    def _scan(self, xs: np.ndarray, stop_at_contact: bool) -> tuple[int, int, np.ndarray, np.ndarray]:
        """:meth:`check_frames` of frames ``xs (K + 1, n, 3)`` of checked shape, as arrays.

        Returns ``(checked, hit, first, clear)``: the intervals checked, the first in
        which a part was touched (-1: none), and per interval and part the first yarn
        capsule in contact (-1: none) and the clearance [m], ``first, clear (K, P)``
        (views of buffers that the next call may overwrite). Raises
        :class:`ContactInputError` when a frame is not finite.
        """
        if self._kernel is not None:
            first, clear, checked, hit = self._kernel.run(xs, stop_at_contact)
        else:
            finite = np.isfinite(xs).all(axis=(1, 2))
            checked = -1 - int(np.argmin(finite))
            if finite.all():
                checked, hit, first, clear = self._scan_fcl(xs, stop_at_contact)
        if checked < 0:
            raise ContactInputError(
                f"frames: frame {-1 - checked} contains non-finite values; expected finite coordinates [m]"
            )
        return checked, hit, first, clear

    def _scan_fcl(self, xs: np.ndarray, stop_at_contact: bool) -> tuple[int, int, np.ndarray, np.ndarray]:
        """The python-fcl path of :meth:`_scan` (finite frames)."""
        first = np.full((xs.shape[0] - 1, len(self._names)), -1, dtype=np.int64)
        clear = np.empty(first.shape)
        hit = -1
        for k in range(first.shape[0]):
            report = self._check_fcl(xs[k], xs[k + 1])
            clear[k] = list(report.min_clearance.values())
            first[k] = [-1 if i is None else i for i in report.first_sample.values()]
            if report.any_contact and hit < 0:
                hit = k
                if stop_at_contact:
                    return k + 1, hit, first, clear
        return first.shape[0], hit, first, clear

    def _report(self, first: np.ndarray, clear: np.ndarray) -> ContactReport:
        """A :class:`ContactReport` from a kernel's per-part rows ``first, clear (P,)``."""
        names = self._names
        hit = [None if i < 0 else i for i in first.tolist()]
        return ContactReport(
            contact=MappingProxyType({p: i is not None for p, i in zip(names, hit)}),
            min_clearance=MappingProxyType(dict(zip(names, clear.tolist()))),
            first_sample=MappingProxyType(dict(zip(names, hit))),
        )

    def _check_fcl(self, x0: np.ndarray, x1: np.ndarray) -> ContactReport:
        """The python-fcl path of :meth:`check` (inputs of checked shapes)."""
        dx = x1 - x0
        seg = x1[1:] - x1[:-1]
        # sqrt(3) * max |component| bounds the largest sample displacement and
        # segment length; a non-finite input makes it non-finite.
        reach = _SQRT3 * float(np.abs(dx).max())
        seg_half = 0.5 * _SQRT3 * float(np.abs(seg).max())
        if not (math.isfinite(reach) and math.isfinite(seg_half)):
            _polyline("p_prev", x0)
            _polyline("p_now", x1)
        # coarse lower bound per part: every point of the yarn at p_now lies
        # within seg_half of a sample, and the capsule swept over the interval
        # lies within `reach` of the capsule at p_now
        col_min = cdist(x1, self._group_centres).min(axis=0).tolist()

        contact: dict[str, bool] = {}
        clearance: dict[str, float] = {}
        first: dict[str, int | None] = {}
        fine = None
        for part, (g0, g1) in zip(self._parts, self._group_slices):
            bound = min(c - r for c, r in zip(col_min[g0:g1], self._group_reach[g0:g1])) - seg_half
            if bound > reach and bound > self.clearance_horizon:
                contact[part.name], first[part.name], clearance[part.name] = False, None, bound
                continue
            if fine is None:
                fine = _FineData(x1, seg, dx)
            hit, c = self._near_part(part, x0, x1, fine)
            contact[part.name], first[part.name], clearance[part.name] = hit is not None, hit, c
        return ContactReport(
            contact=MappingProxyType(contact),
            min_clearance=MappingProxyType(clearance),
            first_sample=MappingProxyType(first),
        )

    # ------------------------------------------------------------------
    def _near_part(
        self, part: _ChainPart | _MeshPart, x0: np.ndarray, x1: np.ndarray, fine: _FineData
    ) -> tuple[int | None, float]:
        """Swept contact (first capsule or None) and clearance for one part."""
        half_len, half, seg = fine.half_len, fine.half, fine.seg
        centre_dist = cdist(fine.mids, part.centres)
        # lower[i, j]: lower bound of the distance between yarn capsule i at
        # p_now and piece j.  The capsule swept over the interval lies within
        # 2 * half[i] of the capsule at p_now.
        lower = centre_dist - half_len[:, None]
        lower -= part.reach
        near = lower <= 2.0 * half[:, None]
        hit = None
        if near.any():
            for i in np.flatnonzero(near.any(axis=1)).tolist():
                cand = np.flatnonzero(near[i])
                cand = cand[np.argsort(lower[i, cand])]
                state = self._swept_hit(part, x0, x1, i, float(half[i]), cand)
                if state == _TOUCH_NOW:
                    return i, 0.0
                if state:
                    hit = i
                    break
        if isinstance(part, _MeshPart):
            return hit, self._mesh_clearance(part, x1, lower.min(axis=1))
        # the segment midpoints lie on both centrelines: an upper bound
        upper = float(centre_dist.min()) - self.yarn_radius - part.radius
        return hit, self._chain_clearance(part, x1, seg, lower, upper)

    def _swept_hit(
        self,
        part: _ChainPart | _MeshPart,
        x0: np.ndarray,
        x1: np.ndarray,
        i: int,
        half: float,
        cand: np.ndarray,
    ) -> int:
        """Whether yarn capsule ``i`` touches ``part`` during the interval.

        Returns
        -------
        int
            ``_TOUCH_NOW`` (touching at ``p_now``), ``_TOUCH_SWEPT`` (touching
            earlier in the interval) or 0.
        """
        ry = self.yarn_radius
        yarn = self._yarn
        a0, b0 = x0[i], x0[i + 1]
        da, db = x1[i] - a0, x1[i + 1] - b0
        leaf = self.sweep_tolerance * ry
        yarn.set(x1[i], x1[i + 1], ry)
        if part.touches(yarn, _near_pieces(part, yarn, cand)):
            return _TOUCH_NOW
        # Depth-first bisection of [0, 1], earliest sub-interval first.  The
        # capsule of radius ry + (tb - ta) * half around the mid-time segment
        # encloses everything swept during [ta, tb]; a piece it misses is
        # dropped for the sub-intervals too.
        stack = [(0.0, 1.0, cand)] if half > 0.0 else []
        while stack:
            ta, tb, cand = stack.pop()
            inflation = (tb - ta) * half
            tm = 0.5 * (ta + tb)
            is_leaf = inflation <= leaf
            yarn.set(a0 + tm * da, b0 + tm * db, ry if is_leaf else ry + inflation)
            cand = _near_pieces(part, yarn, cand)
            if cand.size == 0 or not part.touches(yarn, cand):
                continue
            if is_leaf:
                return _TOUCH_SWEPT
            stack.append((tm, tb, cand))
            stack.append((ta, tm, cand))
        return 0

    def _chain_clearance(
        self, part: _ChainPart, x1: np.ndarray, seg: np.ndarray, lower: np.ndarray, upper: float
    ) -> float:
        """Clearance of the yarn at ``x1`` to a capsule chain by branch and bound [m].

        ``lower`` (yarn capsules, pieces) bounds each pair distance from below
        and ``upper`` the part's distance from above.  The result ``c``
        satisfies ``d * (1 - rtol) <= c <= d`` for the true distance ``d``:
        pairs whose lower bound reaches ``(1 - rtol) * upper`` are never
        evaluated, and the search stops once the next lower bound reaches
        ``(1 - rtol)`` times the best distance found.
        """
        if upper <= 0.0:
            return 0.0
        keep = 1.0 - self.clearance_rtol
        target = upper * keep
        ii, jj = np.nonzero(lower < target)
        if ii.size == 0:
            return target
        if ii.size > _BATCH_PAIRS:
            d = _segment_distances(x1[ii], seg[ii], part.starts[jj], part.dirs[jj])
            best = float(d.min()) - self.yarn_radius - part.radius
            return max(0.0, min(best, target))
        bounds = lower[ii, jj].tolist()
        ii, jj = ii.tolist(), jj.tolist()
        best = math.inf
        placed = -1
        yarn = self._yarn
        for k in sorted(range(len(bounds)), key=bounds.__getitem__):
            if bounds[k] >= keep * best:
                return max(0.0, min(best, bounds[k]))
            i = ii[k]
            if i != placed:
                yarn.set(x1[i], x1[i + 1], self.yarn_radius)
                placed = i
            best = min(best, part.signed_distance(yarn, jj[k]))
            if best <= 0.0:
                return 0.0
        return max(0.0, min(best, target))

    def _mesh_clearance(self, part: _MeshPart, x1: np.ndarray, row_lower: np.ndarray) -> float:
        """Clearance of the yarn at ``x1`` to a mesh part [m].

        Branch and bound over yarn capsules (``row_lower`` bounds each from
        below), one fcl distance each, with the same stopping rule as
        :meth:`_chain_clearance`.
        """
        keep = 1.0 - self.clearance_rtol
        bounds = row_lower.tolist()
        best = math.inf
        yarn = self._yarn
        for i in sorted(range(len(bounds)), key=bounds.__getitem__):
            if bounds[i] >= keep * best:
                return max(0.0, min(best, bounds[i]))
            yarn.set(x1[i], x1[i + 1], self.yarn_radius)
            best = min(best, part.surface_distance(yarn))
            if best <= 0.0:
                return 0.0
        return best
