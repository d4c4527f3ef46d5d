"""Where the yarn model stops being valid, checked after every accepted step.

Two bounds, both on the nodes' axial gradients ``r_x`` (every element kind
stores a node as ``[r, r_x, ...]``: ``r_x`` is coordinates 3-5 of the node):

- **Strain.** Each element's chord stretch ``|r_j - r_i| / l - 1`` (its mean
  axial strain where it is straight; bending only shortens the chord). It does
  not depend on the interpolation: the nodal slopes ``|r_x|`` are no measure
  of the strain (a cable stretched uniformly keeps ``|r_x| = 1``, and an
  undamped cable's nodal slopes drift by 14 % in Case 1 where its chords
  stretch by 0.1 %). The law
  is linear in the Green-Lagrange strain with a modulus measured at small
  strain; yarns break at 5-10 % (cotton) to 15-30 % (polyester) strain. Above
  :data:`STRAIN_WARN` (10 %) the run gets a warning; above
  :data:`STRAIN_LIMIT` (100 %: a node's gradient doubled, a yarn pulled to
  twice its length) it stops with :class:`~yarn_env.errors.ValidityError`.
- **Step consistency.** The largest change of a node's ``r_x`` over one
  accepted step, ``max_n |r_x(t + h) - r_x(t)|`` (the angle turned [rad] for
  small strain). Above :data:`TURN_WARN` (0.5 rad per step) the step does not
  resolve the motion, and a run with a smaller ``solver.dt`` can end far away:
  a warning. (Measured with generalized-alpha: the paper scenes 0.002-0.05,
  Case 2 with "axial" viscosity 0.31, the environment under uniform random
  actions at most 0.19; a +-50 m/s whip 0.8-1.5 at every dt from 2e-3 to
  2.5e-4 s, its runs ending 0.28 m apart.)

Only an integrator that reports every accepted step
(``Integrator.reports_every_step``) gets the step check; RK45 reports the end
of each advance, and controls its own error.
"""
from __future__ import annotations

import numpy as np

from ..errors import ValidityError
from .validity_kernels import frame_bounds

#: local axial strain beyond which the run is flagged (above any yarn's elastic range)
STRAIN_WARN = 0.10
#: local axial strain beyond which the run stops (a yarn would have broken long before)
STRAIN_LIMIT = 1.0
#: change of a node's axial gradient per accepted step [rad] beyond which the step is too long
TURN_WARN = 0.5


class ValidityMonitor:
    """Tracks the two bounds over a run (call :meth:`reset`, then :meth:`observe`
    after every accepted step) for ``n_nodes`` nodes, elements of length ``l`` [m].

    Attributes
    ----------
    max_strain : float [-] largest chord stretch seen, at ``strain_t`` [s] and
        ``strain_node`` (where, in words)
    max_turn : float [rad] largest ``|r_x|`` change in a step, at ``turn_t`` [s]
    """

    def __init__(self, n_nodes: int, l: float, check_steps: bool = True, node_dof: int = 0):
        self.n_nodes = int(n_nodes)
        self.l = float(l)
        #: centre-line coordinates per node (0: all of ``n_dof / n_nodes``)
        self.node_dof = int(node_dof)
        self.check_steps = bool(check_steps)
        self.reset()

    def reset(self, q=None) -> None:
        """Forget the run; ``q`` (n_dof,) the start state (for the first step's change)."""
        self.max_strain, self.strain_t, self.strain_node = 0.0, 0.0, "element 0"
        self.max_turn, self.turn_t = 0.0, 0.0
        self._rx = None if q is None else self._gradients(q).copy()
        self._no_rx = np.zeros((0, 3))

    def _gradients(self, q) -> np.ndarray:
        s = self.node_dof or q.shape[-1] // self.n_nodes
        return q[:s * self.n_nodes].reshape(self.n_nodes, -1)[:, 3:6]

    def bounds(self, q) -> tuple:
        """``(peak (n,), element (n,), turn (n,))`` of the states ``q (n, n_dof)``
        (:func:`~yarn_env.runtime.validity_kernels.frame_bounds`, from the last observed ``r_x``):
        what :meth:`first_invalid` and :meth:`observe_frames` take as ``bounds`` to share
        one evaluation."""
        n = q.shape[0]
        out = np.empty(n), np.empty(n, dtype=np.int64), np.empty(n)
        self._bounds_into(np.ascontiguousarray(q, dtype=np.float64), *out)
        return out

    def _bounds_into(self, q, peak, k_el, turn) -> int:
        """:meth:`bounds` of ``q (n, n_dof)`` float64 C-contiguous into ``peak, k_el, turn (n,)``;
        returns :meth:`first_invalid`."""
        prev = self._rx if self._rx is not None else self._no_rx
        s = self.node_dof or q.shape[1] // self.n_nodes
        return frame_bounds(q, self.n_nodes, s, self.l, prev, STRAIN_LIMIT, peak, k_el, turn)

    def first_invalid(self, q, bounds=None) -> int:
        """Index of the first of the states ``q (n_frames, n_dof)`` beyond
        :data:`STRAIN_LIMIT`, ``n_frames`` if none (the bounds are not updated);
        ``bounds``: :meth:`bounds` of ``q``, if in hand."""
        over = (self.bounds(q) if bounds is None else bounds)[0] > STRAIN_LIMIT
        k = int(over.argmax()) if over.size else 0   # the first True, if any
        return k if over.size and over[k] else q.shape[0]

    def observe(self, state, step: int = 0) -> None:
        """Update the bounds with an accepted ``state``; raise
        :class:`~yarn_env.errors.ValidityError` beyond :data:`STRAIN_LIMIT`."""
        self.observe_frames(np.array([state.t]), state.q[None], state.v[None], step)

    def observe_frames(self, t, q, v, step: int, bounds=None) -> None:
        """:meth:`observe` for consecutive accepted states ``t (n,)`` [s], ``q, v (n, n_dof)``,
        the first of them after accepted step ``step``; raises at the first state beyond
        :data:`STRAIN_LIMIT`, the bounds updated up to it. ``bounds``: :meth:`bounds` of
        ``q`` (or of states that ``q`` begins), if in hand."""
        n = q.shape[0]
        if n == 0:
            return
        bounds = self.bounds(q) if bounds is None else bounds
        over = np.flatnonzero(bounds[0][:n] > STRAIN_LIMIT)
        self._observe(t, q, v, step, int(over[0]) if over.size else n - 1, *bounds)

    def _observe(self, t, q, v, step: int, last: int, peak, k_el, turn) -> None:
        """:meth:`observe_frames` of the states ``0 .. last`` of ``t, q, v`` with their
        :meth:`bounds` ``peak, k_el, turn`` (at least ``last + 1`` long), none before
        ``last`` beyond :data:`STRAIN_LIMIT`."""
        if self.check_steps and self._rx is not None:
            k = int(turn[:last + 1].argmax())
            if turn[k] > self.max_turn:
                self.max_turn, self.turn_t = float(turn[k]), float(t[k])
        self._rx = self._gradients(q[last]).copy()
        k = int(peak[:last + 1].argmax())
        if peak[k] > self.max_strain:
            where = f"element {k_el[k]}"
            self.max_strain, self.strain_t, self.strain_node = float(peak[k]), float(t[k]), where
        if peak[last] > STRAIN_LIMIT:
            raise ValidityError(f"axial strain at {self.strain_node}", self.max_strain,
                                STRAIN_LIMIT, t[last], step + last, q[last], v[last])

    def warnings(self) -> list[str]:
        """One sentence per bound passed so far (empty when the run is valid)."""
        out = []
        if self.max_strain > STRAIN_WARN:
            out.append(f"axial strain {self.max_strain:.3g} at {self.strain_node} (t = "
                       f"{self.strain_t:.4g} s) is beyond {STRAIN_WARN:g}: outside the elastic "
                       "range of any yarn, where the linear law means nothing")
        if self.max_turn > TURN_WARN:
            out.append(f"a node's gradient turned by {self.max_turn:.3g} rad in one step (t = "
                       f"{self.turn_t:.4g} s), more than {TURN_WARN:g}: the step does not resolve "
                       "the motion; a smaller solver.dt can give a different result")
        return out

    def summary(self) -> dict:
        """``{"max_strain", "max_step_turn"}`` (JSON-serializable)."""
        return {"max_strain": self.max_strain,
                "max_step_turn": self.max_turn if self.check_steps else None}
