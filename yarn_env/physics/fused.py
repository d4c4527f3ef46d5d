"""The model's force terms evaluated in one compiled call, assembled from a registry.

A :class:`~yarn_env.physics.model.Model` sums its terms in Python: one kernel call
per term and per evaluation. An implicit step evaluates the force two or
three times and the Newton matrix once, so for a small mesh the calls, not the
arithmetic, cost most of the time. :class:`FusedTerms` packs the data of the
terms into one tuple and evaluates their sum, the generalized-alpha residual
and the Newton matrix each in one compiled call.

The registry: a term module declares its compiled part once with
:func:`register_slot`, naming the part's data (a ``NamedTuple`` class, the small
struct its kernels take), the compiled kernel that adds its force and the one
that adds its Newton matrix; the term's ``fused_slot`` is the slot's name and its
``fused_data()`` an instance of the data class. :meth:`FusedTerms.data` is
``(n_el, parts)`` with one part per term of the model, in the model's order. The
compiled sums (:func:`fused_force`, :func:`fused_newton_matrix`,
:func:`fused_residual`) walk ``parts`` at compile time: the data class of each
part picks its kernels, so a compiled sum holds the code of the model's terms
only, in their order, and a new term joins it through its registry entry alone.

Two terms that share their kinematics can be evaluated by one joint part
(:func:`register_fusion`: the cable's elastic and Kelvin-Voigt terms, one pass over
their points, :func:`yarn_env.physics.cable_kernels._viscoelastic_force`).

Kernels and conventions are those of :mod:`yarn_env.physics.kernels`; the results
are identical to the term-by-term sums (same kernels, same order), to round-off where
a joint part replaces two terms.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit, types
from numba.extending import overload

from . import kernels as kn
from .kernels import OUTER


@dataclass(frozen=True)
class Slot:
    """A term's place in the compiled sum.

    Attributes
    ----------
    name : str
    data : type, the ``NamedTuple`` class of the term's part
    force : compiled ``force(q, v, n_el, part, out)``: adds ``Q (n_dof,)`` [N] into ``out``
    matrix : compiled ``matrix(q, v, n_el, part, cq, cv, free_index, ab, off, ke_all, ke)``:
        adds ``cq K + cv C`` (``K = -dQ/dq``, ``C = -dQ/dv``) on the free coordinates into
        the band ``ab`` (``ke_all (n_el, n_e, n_e)``, ``ke (n_e, n_e)`` scratch); None for a
        constant force
    iterate : compiled ``iterate(q, v, dx, free_index, cq, cv, n_el, part, mode)`` or None:
        sets the stresses that the part's Newton matrix uses from the Newton iterate
        (:func:`fused_iterate`), for a term whose matrix has a geometric part
    step_ok : compiled ``step_ok(q0, q1, n_el, part) -> bool`` or None: False where a step
        from ``q0`` to ``q1`` is too long for the term (contact: a point could pass
        through a body), so the step control cuts it (:func:`fused_step_ok`)
    tolerance : compiled ``tolerance(q, v, n_el, part, tol) -> float`` or None: the Newton
        tolerance [m] the term needs at the iterate ``q, v`` (at most ``tol``; contact: a
        tighter one while a point is in contact, whose penetration is far below the
        solver's tolerance), :func:`fused_tolerance`
    clock : compiled ``clock(t0, t1, n_el, part)`` or None: sets the part's time-dependent
        data to the time ``t1`` [s], the end of a step from ``t0`` (contact: places the
        moving bodies), :func:`fused_clock`
    """

    name: str
    data: type
    force: Callable
    matrix: Callable | None = None
    iterate: Callable | None = None
    step_ok: Callable | None = None
    tolerance: Callable | None = None
    clock: Callable | None = None


#: the registered slots by name, in registration order
SLOTS: dict[str, Slot] = {}
_BY_DATA: dict[type, Slot] = {}


def register_slot(name: str, data: type, force, matrix=None, iterate=None, step_ok=None,
                  tolerance=None, clock=None) -> str:
    """Register a term's compiled part (see :class:`Slot`); returns ``name``, the value of
    the term class's ``fused_slot``."""
    if name in SLOTS and SLOTS[name].data is not data:
        raise ValueError(f"compiled slot {name!r} is registered already "
                         f"(for {SLOTS[name].data.__qualname__})")
    slot = Slot(name, data, force, matrix, iterate, step_ok, tolerance, clock)
    SLOTS[name] = slot
    _BY_DATA[data] = slot
    return name


#: ``{(first, second): combine}``: pairs of slots that one part evaluates together
FUSIONS: dict[tuple[str, str], Callable] = {}


def register_fusion(first: str, second: str, combine) -> None:
    """Where a model has one term of slot ``first`` and one of slot ``second``, the compiled
    sums evaluate both with one part, ``combine(first_term, second_term)`` (an instance of a
    registered slot's data class, built once per model), in the first term's place: one
    pass over the points where two terms share their kinematics. Its sums must equal the
    two terms' to round-off (the additions come in another order)."""
    FUSIONS[(first, second)] = combine


def unregister_slot(name: str) -> None:
    """Remove a slot from :data:`SLOTS` (a test's own term, when the test ends)."""
    del _BY_DATA[SLOTS.pop(name).data]


def _slot_of(part_type) -> Slot:
    cls = getattr(part_type, "instance_class", None)
    if cls not in _BY_DATA:
        raise TypeError(f"a fused part of type {part_type} has no registered slot "
                        "(yarn_env.physics.fused.register_slot)")
    return _BY_DATA[cls]


# -- the sums over the parts, unrolled at compile time ----------------------
def _parts_force(q, v, n_el, parts, out):
    """Add the force of every part of ``parts`` into ``out`` (compiled code only)."""
    raise NotImplementedError


def _parts_matrix(q, v, n_el, parts, cq, cv, free_index, ab, off, ke_all, ke):
    """Add the Newton matrix of every part of ``parts`` into ``ab`` (compiled code only)."""
    raise NotImplementedError


def _generated(args: str, line: str, last: str, kernels, label: str) -> Callable:
    """A function of ``args`` made of ``line`` once per kernel that is not None (``{i}`` its
    index, ``k{i}`` the kernel), then ``last``: the compiled sums' bodies, unrolled over a
    tuple of part types."""
    lines = [line.format(i=i) for i, k in enumerate(kernels) if k is not None]
    src = f"def impl({args}):\n" + "\n".join(lines + [last]) + "\n"
    env = {f"k{i}": k for i, k in enumerate(kernels)}
    exec(compile(src, f"<yarn_env.physics.fused {label}>", "exec"), env)
    return env["impl"]


def _unrolled(args: str, part_arg: str, kernels) -> Callable:
    """A function of ``args`` that calls ``kernels[i]`` with ``parts[i]`` in place of
    ``part_arg``, one after the other (None: skipped). One flat function per tuple of part
    types, itself inlined into the compiled sum that calls it (as the terms' thin part
    kernels are, :data:`~yarn_env.physics.kernels.INLINE`): the sum links each term's
    kernel directly, compiled once, not inlined into nested sums."""
    call_args = args.replace(part_arg, "parts[{i}]")
    return _generated(args, "    k{i}(" + call_args + ")", "    return None", kernels,
                      "unrolled sum")


def _parts_iterate(q, v, dx, free_index, cq, cv, n_el, parts, mode):
    """Call the ``iterate`` kernel of every part of ``parts`` that has one (compiled code
    only)."""
    raise NotImplementedError


def _parts_step_ok(q0, q1, n_el, parts):
    """True when every part with a ``step_ok`` kernel accepts the step (compiled code
    only)."""
    raise NotImplementedError


def _all_of(kernels) -> Callable:
    """A function of ``(q0, q1, n_el, parts)`` that is True when ``kernels[i](q0, q1, n_el,
    parts[i])`` is for every ``i`` whose kernel is not None (in order, stopping at the
    first False)."""
    return _generated("q0, q1, n_el, parts",
                      "    if not k{i}(q0, q1, n_el, parts[{i}]):\n        return False",
                      "    return True", kernels, "step check")


@overload(_parts_step_ok, inline="always")
def _parts_step_ok_impl(q0, q1, n_el, parts):
    if not isinstance(parts, types.BaseTuple):
        return None
    return _all_of([_slot_of(t).step_ok for t in parts.types])


def _parts_clock(t0, t1, n_el, parts):
    """Call the ``clock`` kernel of every part of ``parts`` that has one (compiled code
    only)."""
    raise NotImplementedError


@overload(_parts_clock, inline="always")
def _parts_clock_impl(t0, t1, n_el, parts):
    if not isinstance(parts, types.BaseTuple):
        return None
    return _unrolled("t0, t1, n_el, parts", "parts", [_slot_of(t).clock for t in parts.types])


def _parts_tolerance(q, v, n_el, parts, tol):
    """The smallest Newton tolerance the parts ask for at ``q, v`` (compiled code only)."""
    raise NotImplementedError


def _min_of(kernels) -> Callable:
    """A function of ``(q, v, n_el, parts, tol)``: ``tol`` lowered by every
    ``kernels[i](q, v, n_el, parts[i], tol)`` whose kernel is not None."""
    return _generated("q, v, n_el, parts, tol", "    tol = k{i}(q, v, n_el, parts[{i}], tol)",
                      "    return tol", kernels, "tolerance")


@overload(_parts_tolerance, inline="always")
def _parts_tolerance_impl(q, v, n_el, parts, tol):
    if not isinstance(parts, types.BaseTuple):
        return None
    return _min_of([_slot_of(t).tolerance for t in parts.types])


@overload(_parts_force, inline="always")
def _parts_force_impl(q, v, n_el, parts, out):
    if not isinstance(parts, types.BaseTuple):
        return None
    return _unrolled("q, v, n_el, parts, out", "parts",
                     [_slot_of(t).force for t in parts.types])


@overload(_parts_matrix, inline="always")
def _parts_matrix_impl(q, v, n_el, parts, cq, cv, free_index, ab, off, ke_all, ke):
    if not isinstance(parts, types.BaseTuple):
        return None
    return _unrolled("q, v, n_el, parts, cq, cv, free_index, ab, off, ke_all, ke", "parts",
                     [_slot_of(t).matrix for t in parts.types])


@overload(_parts_iterate, inline="always")
def _parts_iterate_impl(q, v, dx, free_index, cq, cv, n_el, parts, mode):
    if not isinstance(parts, types.BaseTuple):
        return None
    return _unrolled("q, v, dx, free_index, cq, cv, n_el, parts, mode", "parts",
                     [_slot_of(t).iterate for t in parts.types])


@njit(**OUTER)
def fused_iterate(q, v, dx, free_index, cq, cv, data, mode):
    """Set the stresses that the Newton matrix's geometric parts use (the mixed integration
    point Newton of :mod:`yarn_env.solvers.ga_kernel`), in every part that has them.

    ``mode`` 0: unset (the matrix uses the stresses at its own state, the exact
    tangent); 1: the stresses at ``(q, v)``; 2: the stresses at ``(q, v)`` linearized
    along the correction ``q -= cq dx``, ``v -= cv dx`` (``dx (n_free,)``) that the
    iteration is about to apply. ``free_index (n_dof,)``: the free coordinates' positions.
    """
    n_el, parts = data
    _parts_iterate(q, v, dx, free_index, cq, cv, n_el, parts, mode)


@njit(**OUTER)
def fused_step_ok(q0, q1, data):
    """Whether every term accepts a step from ``q0`` to ``q1 (n_dof,)`` (the terms' ``step_ok``
    kernels; True for a model without one)."""
    n_el, parts = data
    return _parts_step_ok(q0, q1, n_el, parts)


@njit(**OUTER)
def fused_clock(t0, t1, data):
    """Set every part's time-dependent data to ``t1`` [s], the end of a step from ``t0``
    (the parts' ``clock`` kernels; nothing for a model without one)."""
    n_el, parts = data
    _parts_clock(t0, t1, n_el, parts)


@njit(**OUTER)
def fused_tolerance(q, v, data, tol):
    """The Newton tolerance [m] at the iterate ``q, v``: ``tol``, or less where a term asks
    for less (contact while a point is in contact)."""
    n_el, parts = data
    return _parts_tolerance(q, v, n_el, parts, tol)


@njit(**OUTER)
def terms_force(q, v, data, out):
    """``out (n_dof,) = Q(q, v)`` [N]: the sum of all terms; ``data``: :meth:`FusedTerms.data`."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    n_el, parts = data
    _parts_force(q, v, n_el, parts, out)


@njit(**OUTER, inline="always")
def fused_force(q, v, data, out):
    """``out (n_dof,) = Q(q, v)`` [N]: the sum of all terms; ``data``: :meth:`FusedTerms.data`."""
    terms_force(q, v, data, out)


@njit(**OUTER)
def fused_newton_matrix(q, v, data, mass_ab, cm, cq, cv, free_index, ab, off, ke_all, ke):
    """``ab = cm M + cq K + cv C`` in LAPACK band layout (``K = -dQ/dq``, ``C = -dQ/dv``);
    ``mass_ab``: ``M`` in the same layout, ``ke_all (n_el, n_e, n_e)``, ``ke (n_e, n_e)``
    scratch."""
    for r in range(ab.shape[0]):
        for j in range(ab.shape[1]):
            ab[r, j] = cm * mass_ab[r, j]
    n_el, parts = data
    _parts_matrix(q, v, n_el, parts, cq, cv, free_index, ab, off, ke_all, ke)


@njit(**OUTER)
def fused_residual(x, free, q, v, q_base, v_base, cqx, cvx, mass_csr, inertia, Q, r, data):
    """The generalized-alpha residual at the acceleration iterate ``x (n_free,)``.

    Sets ``q[free] = q_base + cqx x``, ``v[free] = v_base + cvx x``, evaluates
    ``Q`` and writes ``r = M_ff x - Q_f + inertia`` (``mass_csr``: ``M_ff``'s nonzeros,
    :meth:`~yarn_env.linalg.banded.BandMatrix.nonzeros`); returns ``max |r|``.
    """
    n = free.shape[0]
    for i in range(n):
        j = free[i]
        q[j] = q_base[i] + cqx * x[i]
        v[j] = v_base[i] + cvx * x[i]
    terms_force(q, v, data, Q)
    kn.csr_matvec(mass_csr, x, r)
    big = 0.0
    for i in range(n):
        ri = r[i] - Q[free[i]] + inertia[i]
        r[i] = ri
        a = abs(ri)
        if a != a:
            big = np.inf
        elif a > big:
            big = a
    return big


class FusedTerms:
    """The terms of a model as one tuple of parts for the fused kernels.

    Build with :meth:`build`, which returns None when a term has no compiled slot.

    Parameters
    ----------
    n_el : int; node_dof : int, coordinates per node
    terms : sequence of terms, each with a registered ``fused_slot``
    """

    def __init__(self, n_el, node_dof, terms):
        self.n_el = int(n_el)
        self._terms = tuple(terms)
        # the registered fusions present: {first term's index: (second's, the joint part)}
        slots = [term.fused_slot for term in self._terms]
        self._joint = {}
        for (first, second), combine in FUSIONS.items():
            if slots.count(first) == 1 and slots.count(second) == 1:
                i, j = slots.index(first), slots.index(second)
                self._joint[i] = (j, combine(self._terms[i], self._terms[j]))
        self._absorbed = {j for j, _ in self._joint.values()}
        #: whether a term's data depends on time (its ``time_dependent``): :meth:`clock`
        self.time_dependent = any(getattr(term, "time_dependent", False) for term in self._terms)
        ne = 2 * node_dof
        self._ke_all = np.zeros((self.n_el, ne, ne))
        self._ke = np.zeros((ne, ne))

    @classmethod
    def build(cls, n_el: int, n_dof: int, node_dof: int, terms) -> "FusedTerms | None":
        """The fused form of ``terms`` (``n_dof`` coordinates), or None if one has no slot."""
        if any(term.fused_slot not in SLOTS for term in terms):
            return None
        return cls(n_el, node_dof, terms)

    def data(self, parts: dict | None = None) -> tuple:
        """The kernels' ``data``: ``(n_el, parts)``, one part per term (its ``fused_data()``,
        an instance of its slot's data class), in the model's order, two terms of a
        :func:`register_fusion` pair as their joint part in the first one's place. ``parts``:
        ``{term index: part}`` of the terms with internal variables
        (:meth:`~yarn_env.physics.model.Model.aux_parts`; none for a model without them)."""
        parts = {} if parts is None else parts
        out = []
        for i, term in enumerate(self._terms):
            if i in parts:
                out.append(parts[i])
            elif i in self._joint:
                out.append(self._joint[i][1])
            elif i not in self._absorbed:
                out.append(term.fused_data())
        return (self.n_el, tuple(out))

    def clock(self, t: float, parts: dict | None = None) -> None:
        """Set the time-dependent data to time ``t`` [s] (:func:`fused_clock`; nothing when
        no term depends on time)."""
        if self.time_dependent:
            fused_clock(float(t), float(t), self.data(parts))

    def force(self, q, v, out, parts: dict | None = None) -> None:
        terms_force(q, v, self.data(parts), out)

    def step_ok(self, q0, q1, parts: dict | None = None) -> bool:
        """:func:`fused_step_ok` on this model's parts."""
        return bool(fused_step_ok(q0, q1, self.data(parts)))

    def iterate(self, q, v, dx, free_index, cq, cv, mode: int, parts: dict | None = None) -> None:
        """:func:`fused_iterate` on this model's parts."""
        fused_iterate(q, v, dx, free_index, float(cq), float(cv), self.data(parts), int(mode))

    def newton_matrix(self, band, mass, q, v, cm, cq, cv, parts: dict | None = None) -> None:
        fused_newton_matrix(q, v, self.data(parts), mass.ab, float(cm), float(cq), float(cv),
                            band.free_index, band.ab, band.off, self._ke_all, self._ke)
