"""The frozen yarn model: mesh, ends, constant mass matrix and force terms.

A :class:`Model` is built once from a :class:`~yarn_env.scene.Scene` and never
changes; the evolving state lives in :class:`State`. The model evaluates the
sum of its force terms and the Newton matrices an integrator needs, on the
free coordinates (prescribed coordinates are eliminated exactly).

Coordinates are node-major, ``s = element.node_dof`` per node: node ``n`` holds
``q[s n : s n + s]``, the position ``r`` [m] first and then the element's gradients
(``[r_x, r_y, r_z]`` for the beam, ``r_x`` for the cable) [-]; node 0 is the yarn's
start end.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..linalg.banded import BandMatrix, half_bandwidth
from ..scene import Scene
from .elements import ElementKind, element_of
from .effects import EFFECTS
from .terms import ForceTerm


@dataclass
class State:
    """Mutable state of a simulation.

    Attributes
    ----------
    t : float [s]
    q, v : (n_dof,) coordinates and velocities (prescribed entries included)
    acc : (n_free,) or None; last physical acceleration of the free coordinates
    aux : (n_aux,) internal variables of force terms (empty if none)
    alg : (n_free,) or None; an integrator's own acceleration-like history
        (the algorithmic acceleration of generalized-alpha)
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    acc: np.ndarray | None = None
    aux: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alg: np.ndarray | None = None
    drive_acc: np.ndarray = field(default_factory=lambda: np.zeros(3))
    drive_until: float = -np.inf
    drive_target: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def copy(self) -> "State":
        return State(self.t, self.q.copy(), self.v.copy(),
                     None if self.acc is None else self.acc.copy(), self.aux.copy(),
                     None if self.alg is None else self.alg.copy(),
                     self.drive_acc.copy(), self.drive_until, self.drive_target.copy())

    @property
    def ramping(self) -> bool:
        """True while the gripper is changing velocity (a ramp is in progress)."""
        return self.drive_until > self.t


def section_frame(direction) -> np.ndarray:
    """Orthonormal frame ``[t, n1, n2]`` (columns) with ``t`` along ``direction``.

    For ``t = x`` this is the identity: ``n1 = y``, ``n2 = z``.
    """
    t = np.asarray(direction, dtype=float)
    t = t / np.linalg.norm(t)
    a = np.array([0.0, 0.0, 1.0]) if abs(t[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n1 = np.cross(a, t)
    n1 /= np.linalg.norm(n1)
    n2 = np.cross(t, n1)
    return np.column_stack([t, n1, n2])


def end_dofs(node: int, kind: str, clamp: bool, node_dof: int):
    """Prescribed coordinates of an end: (held, driven) lists of full indices."""
    pos = [node_dof * node + i for i in range(3)]
    grad = [node_dof * node + i for i in range(3, node_dof)]
    if kind == "free":
        return [], []
    if kind == "pinned":
        return pos, []
    if kind == "clamped":
        return pos + grad, []
    if kind == "gripper":
        return (grad if clamp else []), pos
    raise ValueError(kind)


@dataclass(frozen=True, eq=False)
class Model:
    """A discretized yarn with its ends and force terms.

    Attributes
    ----------
    scene : Scene
    element : :class:`~yarn_env.physics.elements.ElementKind`
    n_el, n_nodes, n_dof : int
    l : float [m] element length
    q0 : (n_dof,) straight reference configuration
    free, prescribed : int arrays of full coordinate indices
    free_index : (n_dof,) int, free index of each coordinate or -1
    drive : (3,) int or empty, the gripper's position coordinates
    terms : tuple of ForceTerm
    fused : :class:`~yarn_env.physics.fused.FusedTerms` or None
        The same terms as one compiled call (None if a term has no compiled slot).
    aux_terms : tuple of ``(term, slice of State.aux)``, the terms with internal variables
    aux_index : tuple of int, the index in ``terms`` of each of ``aux_terms``
    mass : BandMatrix of ``M_ff``, factorized
    M : (n_dof, n_dof) sparse full mass matrix
    """

    scene: Scene
    element: ElementKind
    n_el: int
    n_nodes: int
    n_dof: int
    l: float
    q0: np.ndarray
    free: np.ndarray
    prescribed: np.ndarray
    free_index: np.ndarray
    drive: np.ndarray
    terms: tuple[ForceTerm, ...]
    mass: BandMatrix
    M: sp.csr_matrix
    M_fp: sp.csr_matrix
    half: int
    aux_terms: tuple = ()
    M_fd: np.ndarray | None = None
    fused: object = None
    aux_index: tuple = ()

    @property
    def node_dof(self) -> int:
        """Coordinates per node."""
        return self.element.node_dof

    @property
    def free_sel(self):
        """The free coordinates as a slice when they are contiguous (fast views), else indices."""
        f = self.free
        if f.size and f[-1] - f[0] + 1 == f.size:
            return slice(int(f[0]), int(f[-1]) + 1)
        return f

    # -- internal variables of terms (e.g. the viscous strain) ---------------
    # The internal variables live in ``State.aux`` only: the terms hold constants, and
    # every evaluation that depends on them takes them as arguments: ``aux`` (n_aux,) and,
    # during an implicit step of size ``h`` [s], the step's start ``q_n`` (n_dof,). A
    # model without such terms (``aux_terms`` empty) needs none of them.
    @property
    def n_aux(self) -> int:
        return sum(sl.stop - sl.start for _, sl in self.aux_terms)

    def aux_parts(self, aux, q_n=None, h=None) -> dict:
        """``{term index: compiled part}`` of the terms with internal variables at ``aux``
        (during an implicit step ``h`` [s] from ``q_n`` when ``h`` is given); ``{}`` for a
        model without them. Raises ValueError when the model has some and ``aux`` is None."""
        if not self.aux_terms:
            return {}
        if aux is None:
            names = [term.name for term, _ in self.aux_terms]
            raise ValueError(f"the terms {names} have internal variables: pass aux= (the "
                             f"state's aux, {self.n_aux} values), and q_n=, h= in an implicit step")
        return {i: term.part(aux[sl], q_n, h)
                for i, (term, sl) in zip(self.aux_index, self.aux_terms)}

    def fused_data(self, aux=None, q_n=None, h=None) -> tuple:
        """The compiled sums' ``data`` at the internal variables ``aux`` (see
        :meth:`aux_parts`)."""
        return self.fused.data(self.aux_parts(aux, q_n, h))

    def advance_aux(self, q_n, aux_n, q_new, h) -> np.ndarray:
        """The internal variables at the end of an accepted implicit step ``h`` [s] from
        ``q_n`` (where they were ``aux_n``) to ``q_new``."""
        new = aux_n.copy()
        for term, sl in self.aux_terms:
            new[sl] = term.advance(q_n, aux_n[sl], q_new, h)
        return new

    def aux_rate(self, q, aux) -> np.ndarray:
        out = np.empty_like(aux)
        for term, sl in self.aux_terms:
            out[sl] = term.aux_rate(q, aux[sl])
        return out

    # -- evaluation ---------------------------------------------------------
    # ``aux, q_n, h``: the internal variables, as in :meth:`aux_parts`.
    def force(self, q, v, t, out=None, load_factor=1.0, aux=None, q_n=None,
              h=None) -> np.ndarray:
        """Sum of all terms ``Q (n_dof,)`` [N]; loads scaled by ``load_factor``."""
        out = np.zeros(self.n_dof) if out is None else out
        parts = self.aux_parts(aux, q_n, h)
        if load_factor == 1.0 and self.fused is not None:
            self.fused.force(q, v, out, parts)
            return out
        out[:] = 0.0
        tmp = np.zeros(self.n_dof) if load_factor != 1.0 else None
        for i, term in enumerate(self.terms):
            extra = (parts[i],) if i in parts else ()
            if tmp is not None and term.is_load:
                tmp[:] = 0.0
                term.add_force(q, v, t, tmp, *extra)
                out += load_factor * tmp
            else:
                term.add_force(q, v, t, out, *extra)
        return out

    def newton_iterate(self, q, v, dx, cq: float, cv: float, mode: int, aux=None, q_n=None,
                       h=None) -> None:
        """Set the stresses that the Newton matrices' geometric parts use
        (:func:`~yarn_env.physics.fused.fused_iterate`: ``mode`` 0 unset, 1 at ``q, v``,
        2 at ``q, v`` linearized along the correction ``-cq dx, -cv dx``)."""
        if self.fused is not None:
            self.fused.iterate(q, v, dx, self.free_index, cq, cv, mode,
                               self.aux_parts(aux, q_n, h))

    def new_band(self) -> BandMatrix:
        return BandMatrix(self.free_index, self.half)

    def newton_matrix(self, band: BandMatrix, q, v, t, cm: float, cq: float, cv: float,
                      aux=None, q_n=None, h=None) -> None:
        """Fill ``band = cm M_ff + cq K_ff + cv C_ff`` (``K = -dQ/dq``, ``C = -dQ/dv``)."""
        parts = self.aux_parts(aux, q_n, h)
        if self.fused is not None:
            self.fused.newton_matrix(band, self.mass, q, v, cm, cq, cv, parts)
            return
        band.copy_scaled_from(self.mass, cm)
        for i, term in enumerate(self.terms):
            term.add_jacobian(q, v, t, cq, cv, band, *((parts[i],) if i in parts else ()))

    def kinetic_energy(self, v) -> float:
        return 0.5 * float(v @ (self.M @ v))

    def potential_energy(self, q) -> float:
        return float(sum(term.potential_energy(q) for term in self.terms))

    def energy(self, state: State) -> float:
        """Kinetic plus potential energy [J] (elastic and gravity)."""
        return self.kinetic_energy(state.v) + self.potential_energy(state.q)

    # -- geometry -----------------------------------------------------------
    def positions(self, q) -> np.ndarray:
        """Node positions ``(n_nodes, 3)`` [m], from the start end."""
        return q.reshape(self.n_nodes, self.node_dof)[:, :3].copy()

    def element_blocks(self, q) -> np.ndarray:
        """The elements' shape blocks ``(n_el, n_shape, 3)`` of ``q (n_dof,)`` (a view)."""
        s = self.node_dof
        E = np.lib.stride_tricks.sliding_window_view(q, 2 * s)[::s]   # (n_el, 2 s)
        return E.reshape(self.n_el, self.element.n_shape, 3)

    def centreline(self, q, per_element: int = 4) -> np.ndarray:
        """Centre-line points ``(n_el * per_element + 1, 3)`` [m] interpolated with
        the element's own shape functions."""
        x = np.linspace(0.0, self.l, per_element + 1)[:-1]
        S = self.element.centre_shape(x, self.l)           # (p, n_shape)
        pts = np.einsum("pk,ekc->epc", S, self.element_blocks(q)).reshape(-1, 3)
        s = self.node_dof
        return np.vstack([pts, q[-s:-s + 3]])

    def arc_length(self, q, per_element: int = 16) -> float:
        """Length of the deformed centre-line [m] (Gauss quadrature of ``|r_x|``)."""
        from .element import gauss_legendre_01
        xg, wg = gauss_legendre_01(per_element)
        sx = self.element.centre_slope(xg * self.l, self.l)
        rx = np.einsum("pk,ekc->epc", sx, self.element_blocks(q))
        return float(np.sum(np.linalg.norm(rx, axis=2) * wg) * self.l)

    # -- state --------------------------------------------------------------
    def initial_state(self) -> State:
        """The straight yarn at rest (the gripper not yet moving), ``t = 0``."""
        aux = [term.initial_aux(self.q0) for term, _ in self.aux_terms]
        aux = np.concatenate(aux) if aux else np.zeros(0)
        return State(0.0, self.q0.copy(), np.zeros(self.n_dof), None, aux)

    def set_drive_velocity(self, state: State, velocity, ramp: float = 0.0) -> None:
        """Command the gripper velocity (3,) [m/s] from the current time on.

        With ``ramp > 0`` [s] the velocity changes linearly over ``ramp``
        (constant acceleration, a robot arm's finite acceleration); the
        prescribed motion stays known exactly and its acceleration enters the
        equations through the mass coupling. With ``ramp = 0`` the velocity
        jumps: the free coordinates keep their velocities and are carried
        along by the yarn's own forces in the following steps (the impulse of
        the consistent mass coupling would put a non-physical strain-rate spike
        into the element next to the gripper).
        """
        velocity = np.asarray(velocity, dtype=float)
        if self.drive.size == 0:
            if np.any(velocity != 0.0):
                raise ValueError("this scene has no gripper end to drive")
            return
        current = state.v[self.drive]
        if ramp > 0.0 and np.any(velocity != current):
            state.drive_acc = (velocity - current) / ramp
            state.drive_until = state.t + ramp
            state.drive_target = velocity.copy()
        else:
            state.v[self.drive] = velocity
            state.drive_acc = np.zeros(3)
            state.drive_until = -np.inf
            state.drive_target = velocity.copy()

    def advance_prescribed(self, state: State, q, v, h: float) -> np.ndarray:
        """Move the prescribed coordinates of ``q, v`` over a step ``h`` from ``state``.

        The step must not straddle the end of a ramp. Returns the drive's
        acceleration (3,) [m/s^2] during the step (zeros outside ramps).
        """
        p = self.prescribed
        q[p] = state.q[p] + h * state.v[p]
        v[p] = state.v[p]
        if state.ramping and self.drive.size:
            a = state.drive_acc
            q[self.drive] += 0.5 * h * h * a
            v[self.drive] += h * a
            if state.t + h >= state.drive_until - 1e-12 * max(1.0, abs(state.drive_until)):
                v[self.drive] = state.drive_target
            return a
        return np.zeros(3)


def build_terms(scene: Scene, n_el: int, l: float) -> list[ForceTerm]:
    """The force terms a scene asks for, and nothing else: the element's elastic term, then
    one term per effect switched on, in registry order (:mod:`yarn_env.physics.effects`)."""
    element = element_of(scene)
    terms: list[ForceTerm] = [element.elastic_term(scene, n_el, l)]
    for key, spec in scene.effects.specs:
        terms.append(EFFECTS[key].build(spec, scene, n_el, l, element))
    return terms


def build_model(scene: Scene) -> Model:
    """Discretize ``scene`` into a :class:`Model`."""
    element = element_of(scene)
    s = element.node_dof
    n_el = scene.model.elements
    n_nodes = n_el + 1
    n_dof = s * n_nodes
    l = scene.yarn.length / n_el
    frame = section_frame(scene.yarn.direction)
    start = np.asarray(scene.yarn.start)
    q0 = np.zeros(n_dof)
    grads = element.reference_gradients(frame)
    for n in range(n_nodes):
        q0[s * n: s * n + 3] = start + n * l * frame[:, 0]
        q0[s * n + 3: s * n + s] = grads

    held, driven = [], []
    for node, kind in ((0, scene.ends.start), (n_el, scene.ends.end)):
        h, d = end_dofs(node, kind, scene.gripper.clamp, s)
        held += h
        driven += d
    prescribed = np.array(sorted(held + driven), dtype=np.int64)
    free = np.setdiff1d(np.arange(n_dof), prescribed).astype(np.int64)
    free_index = -np.ones(n_dof, dtype=np.int64)
    free_index[free] = np.arange(free.size)
    if free.size == 0:
        from ..errors import SceneError
        raise SceneError("ends", f"{scene.ends.start}/{scene.ends.end}",
                         "ends that leave the yarn some freedom")
    half = half_bandwidth(free_index, n_el)

    me = np.kron(element.mass(l, scene.yarn.linear_density, scene.yarn.diameter), np.eye(3))
    ne = 2 * s
    rows, cols, vals = [], [], []
    for e in range(n_el):
        idx = np.arange(s * e, s * e + ne)
        rows.append(np.repeat(idx, ne))
        cols.append(np.tile(idx, ne))
        vals.append(me.ravel())
    M = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n_dof, n_dof))
    mass = BandMatrix(free_index, half)
    mass.add_sparse(M)
    if not mass.factor():  # pragma: no cover - M is SPD by construction
        raise RuntimeError("mass matrix is singular")
    M_fp = M[free][:, prescribed].tocsr() if prescribed.size else sp.csr_matrix((free.size, 0))

    terms = build_terms(scene, n_el, l)
    aux_terms, start = [], 0
    for term in terms:
        size = getattr(term, "aux_size", 0)
        if size:
            aux_terms.append((term, slice(start, start + size)))
            start += size
    from .fused import FusedTerms
    return Model(scene=scene, element=element, n_el=n_el, n_nodes=n_nodes, n_dof=n_dof, l=l, q0=q0,
                 free=free, prescribed=prescribed, free_index=free_index,
                 drive=np.array(driven, dtype=np.int64), terms=tuple(terms), mass=mass,
                 M=M, M_fp=M_fp, half=half, aux_terms=tuple(aux_terms),
                 M_fd=(M[free][:, driven].toarray() if driven else np.zeros((free.size, 0))),
                 fused=FusedTerms.build(n_el, n_dof, s, terms),
                 aux_index=tuple(terms.index(term) for term, _ in aux_terms))
