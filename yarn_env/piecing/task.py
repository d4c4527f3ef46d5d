"""The hooking task: contact, clearance, success and reward terms; no physics.

A :class:`PiecingTask` knows the guide hook and the yarn radius. It is fed
yarn centre-line samples (``(n_samples, 3)`` [m], from
:class:`CentrelineSampler`, i.e. ``model.centreline(q, per_element=4)``)
and never sees the simulator: the environment advances the physics and hands
the task the samples

* at every physics sub-step boundary (:meth:`PiecingTask.observe_substep`):
  the swept contact test of :class:`~yarn_env.piecing.contact.ContactChecker`
  between consecutive sub-steps (its conservative sweep covers the motion in
  between, so a yarn that crosses a wire within one sub-step is still caught)
  and the running minimum clearance to each hook part; or all the sub-steps
  of a control step at once (:meth:`PiecingTask.observe_substeps`, one
  :meth:`~yarn_env.piecing.contact.ContactChecker.check_frames` call, the
  same result);
* at every control step (:meth:`PiecingTask.evaluate`): the eye crossing, the
  success test and the named reward terms.

Hooking success
---------------
Two rules (``[task] success``, :class:`~yarn_env.piecing.env_settings.TaskSettings`).

``"rested"``, the paper's rule, for a scene with ``effects.contact`` (its default there): the
yarn is *hooked* at a control step at time ``t >= success_min_time`` when its centre line
has crossed the eye's open disc inside the rim (margin 0: a yarn resting on the wire's
inner side counts) at every control step since ``t - settle_time`` (30 ms by default), and
the support arm was never touched. The yarn slides on the eye's wire (the contact
response), and touching it is allowed (:attr:`PiecingTask.eye_contact` keeps the first
touch); a touch of the arm ends the episode.

``"threaded"``, the rule of a scene without contact (its default there): the yarn is
*hooked* at a control step at time ``t`` when

1. ``t >= success_min_time`` (scene ``[env] success_min_time``, default 0 s);
2. the yarn centre-line crosses the eye's open disc strictly inside the rim
   less one yarn radius (:func:`~yarn_env.piecing.contact.crosses_eye` with
   ``margin = yarn_radius``), so the yarn lies in the eye without touching
   it; and
3. no part of the hook (neither the eye's wire nor the support arm) has been
   touched at any sub-step since the start of the episode.

The yarn has no contact response: it passes through the hook's wire as if it
were not there. A touched wire therefore means a failed manoeuvre (a real yarn
would have caught on it or been deflected), and the only way into the eye
without contact is through the pigtail's gap. Condition 3 makes the success
test honest about that.

Clearance
---------
``min_clearance[part]`` is the smallest surface-to-surface distance [m]
between the yarn and that part over all sub-steps so far (0 once touched);
it is never larger than the true distance (see
:class:`~yarn_env.piecing.contact.ContactChecker`).

Reward
------
Per control step, the sum of the named terms of :meth:`PiecingTask.reward_terms`::

    progress  = w_progress * (d_prev - d_now)      d: yarn-to-eye-centre distance [m]
    clearance = -w_clearance * max(0, 1 - c / c0)  c: smallest clearance in the step [m]
    contact   = -w_contact   (on the step a part is first touched, else 0)
    success   = +w_success   (on the step the yarn is hooked, else 0)
    control   = -w_control * |a|^2                 a: the normalized action (3,)

``d`` is the distance from the eye centre to the nearest point of the
centre-line polyline, so it is 0 when the yarn passes through the eye centre.
Weights come from the scene's ``[env.reward]`` table (:class:`RewardWeights`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np
from scipy.spatial.distance import cdist

from .contact import ContactChecker, EyeCrossing
from .contact_parts import _polyline
from .eye import _eye_crossing, _polyline_distance, point_polyline_distance
from ..scene.task_spec import RewardWeights
from ..bodies.hook import Hook

__all__ = ["CentrelineSampler", "PiecingTask", "RewardWeights", "StepStatus", "TERM_NAMES",
           "nearest_surface_point"]

#: names of the reward terms, in the order they are summed
TERM_NAMES: tuple[str, ...] = ("progress", "clearance", "contact", "success", "control")


class CentrelineSampler:
    """Yarn centre-line samples as one fixed linear map of the coordinates.

    ``model.centreline(q, per_element)`` is linear in ``q`` with the same
    weights for the x, y and z components, so it equals ``W @ q.reshape(-1, 3)``
    for a constant ``W`` of shape ``(n_samples, n_dof / 3)``. ``W`` is built
    once by evaluating ``model.centreline`` on unit coordinates, then each call
    is one small matrix product into a caller's buffer (no allocation).

    Parameters
    ----------
    model : yarn_env.physics.model.Model
    per_element : int
        Samples per element (``n_samples = n_el * per_element + 1``).
    """

    def __init__(self, model, per_element: int = 4) -> None:
        n_rows = model.n_dof // 3
        basis = np.zeros(model.n_dof)
        cols = []
        for i in range(n_rows):
            basis[3 * i] = 1.0
            cols.append(model.centreline(basis, per_element)[:, 0])
            basis[3 * i] = 0.0
        self.W = np.ascontiguousarray(np.column_stack(cols))
        self.n_samples = self.W.shape[0]
        self.per_element = int(per_element)

    def __call__(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Samples ``(n_samples, 3)`` [m] of the centre-line of ``q (n_dof,)``."""
        return np.matmul(self.W, q.reshape(-1, 3), out=out)


@dataclass(frozen=True)
class StepStatus:
    """What the task found at one control step.

    Attributes
    ----------
    t : float [s]
    crossing : EyeCrossing or None
        Where the yarn passes through the eye's disc (inside the rim less the
        yarn radius), or None.
    eye_distance : float [m]
        Distance from the eye centre to the yarn centre-line polyline.
    step_clearance : mapping part -> float [m]
        Smallest clearance to each part over the sub-steps of this control step.
    new_contact : bool
        A part was first touched during this control step.
    success : bool
        The yarn is hooked (see the module docstring).
    """

    t: float
    crossing: EyeCrossing | None
    eye_distance: float
    step_clearance: Mapping[str, float]
    new_contact: bool
    success: bool

    @property
    def in_eye(self) -> bool:
        return self.crossing is not None


def nearest_surface_point(mesh, a: np.ndarray, b: np.ndarray, samples: int = 17) -> np.ndarray:
    """Point ``(3,)`` [m] of the surface of ``mesh`` nearest to the segment ``a -> b``.

    The segment (``a, b``: (3,) [m]) is sampled at ``samples`` evenly spaced
    points; the result is the closest surface point (on the triangles of the
    ``trimesh.Trimesh`` ``mesh``) of the sample nearest to the surface.

    Only the (sample, triangle) pairs that can hold it are evaluated: a triangle lies
    within ``r`` of its centroid ``c``, so ``|p - c| - r`` bounds the distance of sample
    ``p`` from below and ``|p - c| + r`` from above; a pair whose lower bound exceeds the
    least upper bound (with a margin far above round-off) is farther than the nearest.
    """
    from trimesh.triangles import closest_point

    tri = np.asarray(mesh.triangles)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    pts = np.asarray(a, dtype=float) + s * (np.asarray(b, dtype=float) - a)
    centre = tri.mean(axis=1)
    r = np.sqrt(((tri - centre[:, None]) ** 2).sum(axis=2)).max(axis=1)
    dc = cdist(pts, centre)
    far = dc - r > (dc + r).min() * (1.0 + 1e-6) + 1e-12    # False where not a number
    ss, jj = np.nonzero(~far)                               # in sample-major order
    queries = pts[ss]
    near = closest_point(tri[jj], queries)
    diff = near - queries
    return near[int(np.argmin(np.einsum("ij,ij->i", diff, diff)))]


class PiecingTask:
    """Contact, clearance, success and reward of the yarn-hooking task.

    Parameters
    ----------
    hook : Hook
        The guide hook (world frame).
    yarn_radius : float [m]
    weights : RewardWeights
    success_min_time : float [s]
        Earliest time at which the yarn may count as hooked.

    Attributes
    ----------
    contact : dict or None
        The first contact of the episode: ``{"part": name, "t": time [s],
        "point": [x, y, z] [m]}``, where ``t`` is the end of the sub-step in
        which it was detected and ``point`` the point of the part's surface
        nearest to the touching yarn segment at that time
        (:func:`nearest_surface_point`).
    min_clearance : dict part -> float [m]
        Smallest clearance to each part over the episode so far.
    succeeded : bool
    """

    def __init__(self, hook: Hook, yarn_radius: float, weights: RewardWeights | None = None,
                 success_min_time: float = 0.0, success: str = "threaded",
                 settle_time: float = 0.03) -> None:
        self.hook = hook
        self.yarn_radius = float(yarn_radius)
        self.weights = RewardWeights() if weights is None else weights
        self.success_min_time = float(success_min_time)
        if success not in ("threaded", "rested"):
            raise ValueError(f"success: got {success!r}; expected 'threaded' or 'rested'")
        self.success_rule = success
        self.settle_time = float(settle_time)
        self.checker = ContactChecker(hook, self.yarn_radius)
        self._centre = np.array(hook.eye.centre, dtype=np.float64)   # a writable copy: one kernel type
        self.parts = tuple(self.checker.part_names)
        self._prev: np.ndarray | None = None
        self.reset_episode(None)

    # ------------------------------------------------------------------
    def reset_episode(self, points: np.ndarray | None) -> None:
        """Start an episode with the yarn at ``points (n_samples, 3)`` [m]."""
        self.contact: dict | None = None
        #: ``"rested"``: the first touch of the eye's wire (allowed), like :attr:`contact`
        self.eye_contact: dict | None = None
        self._threaded_since: float | None = None
        self.succeeded = False
        self.min_clearance = {p: math.inf for p in self.parts}
        self._step_clear = {p: math.inf for p in self.parts}
        self._new_contact = False
        self._eye_distance = math.nan
        if points is None:
            self._prev = None
            return
        self._prev = np.array(points, dtype=float)
        report = self.checker.check(self._prev, self._prev)
        self._record(report, 0.0)
        self._eye_distance = point_polyline_distance(self.hook.eye.centre, self._prev)

    def observe_substep(self, points: np.ndarray, t: float) -> bool:
        """Swept contact from the previous sub-step to ``points (n_samples, 3)`` [m] at ``t`` [s].

        Returns True when a part was touched for the first time in this
        episode (the caller may stop the physics there).
        """
        report = self.checker.check(self._prev, points)
        self._prev[...] = points
        return self._record(report, t)

    def observe_substeps(self, frames: np.ndarray, times: np.ndarray) -> int | None:
        """:meth:`observe_substep` for each of ``frames (k, n_samples, 3)`` [m] at ``times (k,)`` [s].

        One :meth:`~yarn_env.piecing.contact.ContactChecker.check_frames` check
        (in its form as arrays) over the previous sub-step and the ``k`` new ones. The task ends in
        the state that calling :meth:`observe_substep` on each frame in turn
        gives, stopping after the first call that returns True: the frames
        after a first contact are not observed (the caller stops the physics
        there).

        Returns
        -------
        int or None
            Index into ``frames`` of the sub-step in which a part was first
            touched in this episode, or None.
        """
        if self._prev is None:
            raise RuntimeError("call reset_episode(points) before observing sub-steps")
        xs = np.asarray(frames, dtype=float)
        ts = np.asarray(times, dtype=float)
        if xs.ndim != 3 or xs.shape[1:] != self._prev.shape or ts.shape != xs.shape[:1]:
            raise ValueError(f"frames of shape {xs.shape} and times of shape {ts.shape}: expected "
                             f"(k, {self._prev.shape[0]}, 3) and (k,) with k >= 1")
        if xs.shape[0] == 0:
            raise ValueError("frames: got no sub-step; expected k >= 1 frames")
        return self._observe_frames(np.concatenate((self._prev[None], xs)), ts)

    def _observe_frames(self, frames: np.ndarray, times: np.ndarray) -> int | None:
        """:meth:`observe_substeps` of ``frames (k + 1, n_samples, 3)`` [m] float64 whose
        first is the previous sub-step's samples (``self._prev``), at ``times (k,)`` [s]."""
        if self.success_rule == "rested":
            return self._observe_rested(frames, times)
        checked, hit, first, clear = self.checker._scan(frames, self.contact is None)
        self._prev[...] = frames[checked]
        self._clearances(clear[:checked].min(axis=0).tolist())
        if hit >= 0 and self._record_contact(first[hit].tolist(), times[checked - 1]):
            return checked - 1
        return None

    def _observe_rested(self, frames: np.ndarray, times: np.ndarray) -> int | None:
        """:meth:`_observe_frames` under ``"rested"``: only a touch of the support arm ends
        the episode; the first touch of the eye's wire is kept in :attr:`eye_contact`."""
        checked, hit, first, clear = self.checker._scan(frames, False)
        arm, eye = self.parts.index("arm"), self.parts.index("eye")
        touched = np.flatnonzero(first[:checked, arm] >= 0)
        end = int(touched[0]) + 1 if touched.size and self.contact is None else checked
        self._prev[...] = frames[end]
        self._clearances(clear[:end].min(axis=0).tolist())
        if self.eye_contact is None:
            on_eye = np.flatnonzero(first[:end, eye] >= 0)
            if on_eye.size:
                k = int(on_eye[0])
                self._record_eye(frames[k + 1], int(first[k, eye]), times[k])
        if touched.size and self.contact is None:
            row = [-1] * len(self.parts)
            row[arm] = int(first[end - 1, arm])
            self._record_contact(row, times[end - 1])
            return end - 1
        return None

    def _record(self, report, t: float) -> bool:
        self._clearances(report.min_clearance.values())
        first = list(report.first_sample.values())
        if self.success_rule == "rested":     # the eye's wire may be touched
            eye = self.parts.index("eye")
            i = first[eye]
            if i is not None and i >= 0 and self.eye_contact is None:
                self._record_eye(self._prev, i, t)
            first[eye] = None
        return self._record_contact(first, t)

    def _record_eye(self, points: np.ndarray, i: int, t: float) -> None:
        """Keep the first touch of the eye's wire (``"rested"``): yarn capsule ``i`` of
        ``points (n_samples, 3)`` [m] at ``t`` [s], in :attr:`eye_contact`."""
        point = nearest_surface_point(self.hook.parts["eye"], points[i], points[i + 1])
        self.eye_contact = {"part": "eye", "t": float(t), "point": point.tolist()}

    def _clearances(self, clearance) -> None:
        """Lower the running clearances to ``clearance`` (per part, in ``parts`` order, [m])
        where smaller."""
        mc, sc = self.min_clearance, self._step_clear
        for p, c in zip(self.parts, clearance):
            if c < mc[p]:
                mc[p] = c
            if c < sc[p]:
                sc[p] = c

    def _record_contact(self, first, t: float) -> bool:
        """Record the episode's first contact at ``t`` [s] from ``first`` (per part, in ``parts``
        order: the first yarn capsule in contact, or None or -1); True when it is new."""
        if self.contact is not None:
            return False
        for part, i in zip(self.parts, first):
            if i is not None and i >= 0:
                point = nearest_surface_point(self.hook.parts[part], self._prev[i], self._prev[i + 1])
                self.contact = {"part": part, "t": float(t), "point": point.tolist()}
                self._new_contact = True
                self.min_clearance[part] = self._step_clear[part] = 0.0
                return True
        return False

    # ------------------------------------------------------------------
    def evaluate(self, points: np.ndarray, t: float) -> StepStatus:
        """Close a control step at ``t`` [s] with the yarn at ``points (n_samples, 3)`` [m]."""
        return self._evaluate(np.ascontiguousarray(_polyline("points", points)), t)

    def _evaluate(self, points: np.ndarray, t: float) -> StepStatus:
        """:meth:`evaluate` of checked ``points``: float64, C-contiguous, finite."""
        if self.success_rule == "rested":
            # inside the rim: a yarn that rests on the wire's inner side counts
            crossing = _eye_crossing(self.hook, points, 0.0)
            if crossing is None:
                self._threaded_since = None
            elif self._threaded_since is None:
                self._threaded_since = float(t)
            settled = (crossing is not None
                       and t - self._threaded_since >= self.settle_time - 1e-9)
        else:
            crossing = _eye_crossing(self.hook, points, self.yarn_radius)
            settled = crossing is not None
        success = (self.contact is None and settled
                   and t >= self.success_min_time - 1e-9 and not self.succeeded)
        if success:
            self.succeeded = True
        status = StepStatus(
            t=float(t), crossing=crossing,
            eye_distance=_polyline_distance(self._centre, points),
            step_clearance=MappingProxyType(self._step_clear),   # the task makes a new one
            new_contact=self._new_contact, success=success)
        self._step_clear = {p: math.inf for p in self.parts}
        self._new_contact = False
        return status

    def reward_terms(self, status: StepStatus, action: np.ndarray) -> dict[str, float]:
        """The named reward terms of one control step (see the module docstring).

        The reward is ``sum(terms.values())``, summed in :data:`TERM_NAMES` order.
        """
        w = self.weights
        d_prev, self._eye_distance = self._eye_distance, status.eye_distance
        c = min(status.step_clearance.values())
        a = np.asarray(action, dtype=float)
        return {
            "progress": w.progress * (d_prev - status.eye_distance),
            "clearance": -w.clearance * max(0.0, 1.0 - c / w.clearance_scale),
            "contact": -w.contact if status.new_contact else 0.0,
            "success": w.success if status.success else 0.0,
            "control": -w.control * float(a @ a),
        }
