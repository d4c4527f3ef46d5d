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
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ..linalg.banded import BandMatrix
from .elements import ElementKind, element_of
from .kernels import carried_motion, prescribed_motion
from .effects import EFFECTS
from .terms import ForceTerm

if TYPE_CHECKING:   # physics reads a scene's specs; it never imports the scene module
    from ..scene import Scene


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


def node_coordinates(node: int, n_nodes: int, node_dof: int, extra_dof: int = 0) -> list[int]:
    """Full indices of a node's coordinates: its centre-line part, then its extras."""
    return ([node_dof * node + i for i in range(node_dof)]
            + [node_dof * n_nodes + extra_dof * node + i for i in range(extra_dof)])


def end_dofs(node: int, kind: str, clamp: bool, node_dof: int, n_nodes: int | None = None,
             extra_dof: int = 0):
    """Prescribed coordinates of an end: (held, driven) lists of full indices. The gradients
    a clamp holds include the node's extra coordinates (the rod's director)."""
    pos = [node_dof * node + i for i in range(3)]
    grad = [node_dof * node + i for i in range(3, node_dof)]
    if extra_dof:
        grad += node_coordinates(node, n_nodes, node_dof, extra_dof)[node_dof:]
    if kind == "free":
        return [], []
    if kind == "pinned":
        return pos, []
    if kind == "clamped":
        return pos + grad, []
    if kind == "body":      # held by a body: its position, and with a clamp its gradients
        return pos + (grad if clamp else []), []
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
    q_init : (n_dof,) the initial configuration (``q0``, or the yarn laid along
        ``[yarn] path``); None: ``q0``
    free, prescribed : int arrays of full coordinate indices
    free_index : (n_dof,) int, free index of each coordinate or -1
    drive : (3,) int or empty, the gripper's position coordinates
    terms : tuple of ForceTerm
    fused : :class:`~yarn_env.physics.fused.FusedTerms` or None
        The same terms as one compiled call (None if a term has no compiled slot).
    aux_terms : tuple of ``(term, slice of State.aux)``, the terms with internal variables
    aux_index : tuple of int, the index in ``terms`` of each of ``aux_terms``
    carry : the coordinates of the ends held by bodies and their bodies' motion
        (:func:`~yarn_env.physics.kernels.carried_motion`; no rows without such an end)
    M_fc : (n_free, 3 k) the mass coupling of the free coordinates with the carried ones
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
    q_init: np.ndarray | None = None
    carry: tuple = None
    M_fc: np.ndarray | None = None

    @property
    def node_dof(self) -> int:
        """Coordinates per node."""
        return self.element.node_dof

    @property
    def n_centre(self) -> int:
        """Coordinates of the centre line, ``node_dof * n_nodes``: the first part of ``q``."""
        return self.node_dof * self.n_nodes

    @property
    def block_offsets(self) -> np.ndarray:
        """Offsets ``(n_blocks + 1,)`` of the nodes' free coordinates in the free ordering
        (nodes without free coordinates left out)."""
        counts = [int((self.free_index[node_coordinates(n, self.n_nodes, self.node_dof,
                                                         self.element.extra_dof)] >= 0).sum())
                  for n in range(self.n_nodes)]
        return np.array([0] + list(np.cumsum([c for c in counts if c])), dtype=np.int64)

    @property
    def free_sel(self):
        """The free coordinates as a slice when they are contiguous (fast views), else indices."""
        f = self.free
        if f.size and f[-1] - f[0] + 1 == f.size and np.all(np.diff(f) == 1):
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
            self.fused.clock(t, parts)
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
            self.fused.clock(t, parts)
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
        return q[:self.n_centre].reshape(self.n_nodes, self.node_dof)[:, :3].copy()

    def element_blocks(self, q) -> np.ndarray:
        """The elements' shape blocks ``(n_el, n_shape, 3)`` of ``q (n_dof,)`` (a view)."""
        s = self.node_dof
        E = np.lib.stride_tricks.sliding_window_view(q[:self.n_centre], 2 * s)[::s]
        return E.reshape(self.n_el, self.element.n_shape, 3)

    def centreline(self, q, per_element: int = 4) -> np.ndarray:
        """Centre-line points ``(n_el * per_element + 1, 3)`` [m] interpolated with
        the element's own shape functions."""
        x = np.linspace(0.0, self.l, per_element + 1)[:-1]
        S = self.element.centre_shape(x, self.l)           # (p, n_shape)
        pts = np.einsum("pk,ekc->epc", S, self.element_blocks(q)).reshape(-1, 3)
        s = self.node_dof
        end = self.n_centre - s
        return np.vstack([pts, q[end:end + 3]])

    def material_map(self, s, slope: bool = False) -> np.ndarray:
        """Weights ``W (len(s), n_centre // 3)`` of the material points at the arc lengths
        ``s`` [m] of the unstretched yarn (0 the start end, ``L`` the far end): their
        positions are ``W @ q[:n_centre].reshape(-1, 3)`` (and their velocities the same map
        of ``v``), with the element's own shape functions; a point at a node takes the node's
        position exactly. With ``slope``: the map of the centre line's derivative ``r_x``
        [-] there (at a node, the first element's that holds it)."""
        s = np.asarray(s, dtype=float).reshape(-1)
        length = self.n_el * self.l
        if s.size and not (np.all(np.isfinite(s)) and s.min() >= 0.0 and s.max() <= length * (1 + 1e-12)):
            raise ValueError(f"arc lengths {s!r}: expected values in [0, {length:g}] m")
        e = np.minimum(np.floor(s / self.l + 1e-9).astype(np.int64), self.n_el - 1)
        x = np.clip(s - e * self.l, 0.0, self.l)
        S = (self.element.centre_slope(x, self.l) if slope
             else self.element.centre_shape(x, self.l))  # (K, n_shape)
        b = self.node_dof // 3
        W = np.zeros((s.size, self.n_centre // 3))
        for k in range(s.size):
            node = round(s[k] / self.l)
            if not slope and abs(s[k] / self.l - node) < 1e-9:   # a node: its position, exactly
                W[k, node * b] = 1.0
            else:
                W[k, e[k] * b: e[k] * b + S.shape[1]] = S[k]
        return W

    def arc_length(self, q, per_element: int = 16) -> float:
        """Length of the deformed centre-line [m] (Gauss quadrature of ``|r_x|``)."""
        from .element import gauss_legendre_01
        xg, wg = gauss_legendre_01(per_element)
        sx = self.element.centre_slope(xg * self.l, self.l)
        rx = np.einsum("pk,ekc->epc", sx, self.element_blocks(q))
        return float(np.sum(np.linalg.norm(rx, axis=2) * wg) * self.l)

    # -- state --------------------------------------------------------------
    def initial_state(self) -> State:
        """The yarn at ``t = 0``: straight (or laid along ``[yarn] path``), at rest or with
        the rigid velocity of ``[initial]``, the gripper not yet moving."""
        q = (self.q0 if self.q_init is None else self.q_init).copy()
        aux = [term.initial_aux(q) for term, _ in self.aux_terms]
        aux = np.concatenate(aux) if aux else np.zeros(0)
        v = np.zeros(self.n_dof)
        init = self.scene.initial
        if not init.at_rest:
            from .budget import rigid_velocity
            v = rigid_velocity(self, q, init.velocity, init.angular_velocity)
        self.carried(0.0, q, v)
        return State(0.0, q, v, None, aux)

    def carried(self, t: float, q, v) -> np.ndarray:
        """Set the coordinates of the ends held by bodies in ``q, v`` to time ``t`` [s];
        returns their accelerations ``(3 k,)`` [m/s^2]
        (:func:`~yarn_env.physics.kernels.carried_motion`)."""
        acc = np.zeros(3 * self.carry[0].size)
        carried_motion(self.carry, float(t), q, v, acc)
        return acc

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
        """Move the prescribed coordinates of ``q, v`` over a step ``h`` from ``state``
        (:func:`~yarn_env.physics.kernels.prescribed_motion`, the rule every integrator uses).

        The step must not straddle the end of a ramp. Returns the drive's
        acceleration (3,) [m/s^2] during the step (zeros outside ramps).
        """
        ramping = prescribed_motion(state.q, state.v, self.prescribed, self.drive,
                                    np.asarray(state.drive_acc, dtype=float),
                                    np.asarray(state.drive_target, dtype=float), state.t, h,
                                    state.drive_until, q, v, self.carry,
                                    np.zeros(3 * self.carry[0].size))
        return np.array(state.drive_acc, dtype=float) if ramping else np.zeros(3)


def build_terms(scene: Scene, n_el: int, l: float) -> list[ForceTerm]:
    """The force terms a scene asks for, and nothing else: the element's elastic term and
    its own (the rod's twist), then the terms of each effect switched on, in registry order
    (:mod:`yarn_env.physics.effects`; an effect may build more than one term)."""
    element = element_of(scene)
    terms: list[ForceTerm] = [element.elastic_term(scene, n_el, l)]
    terms += element.extra_terms(scene, n_el, l)
    for key, spec in scene.effects.specs:
        built = EFFECTS[key].build(spec, scene, n_el, l, element)
        terms += list(built) if isinstance(built, (tuple, list)) else [built]
    return terms


def yarn_frame(scene: Scene) -> np.ndarray:
    """The straight yarn's frame ``[t, n1, n2]`` (columns)."""
    return section_frame(scene.yarn.direction)


def build_model(scene: Scene) -> Model:
    """Discretize ``scene`` into a :class:`Model`."""
    element = element_of(scene)
    s, x = element.node_dof, element.extra_dof
    n_el = scene.model.elements
    n_nodes = n_el + 1
    n_dof = element.n_dof(n_el)
    l = scene.yarn.length / n_el
    frame = yarn_frame(scene)
    start = np.asarray(scene.yarn.start)
    q0 = np.zeros(n_dof)
    grads = element.reference_gradients(frame)
    extras = element.reference_extras(frame)
    for n in range(n_nodes):
        q0[s * n: s * n + 3] = start + n * l * frame[:, 0]
        q0[s * n + 3: s * n + s] = grads
        q0[s * n_nodes + x * n: s * n_nodes + x * (n + 1)] = extras

    q_init = None if scene.yarn.path is None else lay_along_path(element, scene, n_el)

    held, driven = [], []
    holds = {"start": scene.ends.start_hold, "end": scene.ends.end_hold}
    for node, kind, side in ((0, scene.ends.start, "start"), (n_el, scene.ends.end, "end")):
        clamp = holds[side].clamp if kind == "body" else scene.gripper.clamp
        h, d = end_dofs(node, kind, clamp, s, n_nodes, x)
        held += h
        driven += d
    prescribed = np.array(sorted(held + driven), dtype=np.int64)
    held_set = set(prescribed.tolist())
    # the free ordering: node by node, its centre-line coordinates then its extras, so
    # that every matrix is banded (block tridiagonal over the nodes)
    free = np.array([i for n in range(n_nodes) for i in node_coordinates(n, n_nodes, s, x)
                     if i not in held_set], dtype=np.int64)
    free_index = -np.ones(n_dof, dtype=np.int64)
    free_index[free] = np.arange(free.size)
    if free.size == 0:
        from ..errors import SceneError
        raise SceneError("ends", f"{scene.ends.start}/{scene.ends.end}",
                         "ends that leave the yarn some freedom")
    element_idx = [np.array(node_coordinates(e, n_nodes, s, x)
                            + node_coordinates(e + 1, n_nodes, s, x)) for e in range(n_el)]
    half = 0
    for idx in element_idx:
        fi = free_index[idx]
        fi = fi[fi >= 0]
        if fi.size:
            half = max(half, int(fi.max() - fi.min()))

    me = np.kron(element.mass(l, scene.yarn.linear_density, scene.yarn.diameter), np.eye(3))
    mx = (np.kron(element.extra_mass(l, scene.yarn.linear_density, scene.yarn.diameter),
                  np.eye(x)) if x else None)
    ne = 2 * s
    rows, cols, vals = [], [], []
    for e in range(n_el):
        idx = np.arange(s * e, s * e + ne)
        rows.append(np.repeat(idx, ne))
        cols.append(np.tile(idx, ne))
        vals.append(me.ravel())
        if x:
            idx = np.arange(s * n_nodes + x * e, s * n_nodes + x * e + 2 * x)
            rows.append(np.repeat(idx, 2 * x))
            cols.append(np.tile(idx, 2 * x))
            vals.append(mx.ravel())
    M = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n_dof, n_dof))
    mass = BandMatrix(free_index, half)
    mass.add_sparse(M)
    if not mass.factor():  # pragma: no cover - M is SPD by construction
        raise RuntimeError("mass matrix is singular")
    M_fp = M[free][:, prescribed].tocsr() if prescribed.size else sp.csr_matrix((free.size, 0))
    carry = carried_coordinates(scene, q0 if q_init is None else q_init, s, n_nodes, x)
    carried_dofs = [int(j) + k for j in carry[0] for k in range(3)]
    M_fc = (M[free][:, carried_dofs].toarray() if carried_dofs else np.zeros((free.size, 0)))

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
                 aux_index=tuple(terms.index(term) for term, _ in aux_terms), q_init=q_init,
                 carry=carry, M_fc=np.ascontiguousarray(M_fc))


def carried_coordinates(scene: Scene, q_start, node_dof: int, n_nodes: int, extra_dof: int):
    """The ``carry`` of :func:`~yarn_env.physics.kernels.carried_motion` for the ends of
    ``scene`` held by bodies, from the initial configuration ``q_start``: a node's position
    is a point, its gradients and extras are vectors (each in triplets)."""
    bodies = {b.name: b for b in scene.bodies}
    idx, kind, body = [], [], []
    for side, hold in scene.ends.holds():
        b = bodies[hold.body]
        node = 0 if side == "start" else n_nodes - 1
        held, _ = end_dofs(node, "body", hold.clamp, node_dof, n_nodes, extra_dof)
        spins = b.shape in ("cylinder", "capsule")
        centre = b.center if b.center is not None else (0.0, 0.0, 0.0)
        axis = b.axis if spins else (0.0, 0.0, 1.0)
        motion = [*centre, *axis, b.angular_velocity if spins else 0.0, *b.velocity]
        for i, j in enumerate(held[::3]):
            idx.append(j)
            kind.append(1 if i == 0 else 0)
            body.append(motion)
    idx = np.array(idx, dtype=np.int64)
    ref = np.ascontiguousarray(np.asarray(q_start)[idx[:, None] + np.arange(3)]
                               if idx.size else np.zeros((0, 3)))
    return (idx, np.array(kind, dtype=np.int64), ref,
            np.ascontiguousarray(np.array(body, dtype=float).reshape(-1, 10)))


def _transport(d, t0, t1):
    """``d`` carried from tangent ``t0`` to ``t1`` by the smallest rotation."""
    c = float(t0 @ t1)
    k = np.cross(t0, t1)
    return c * d + np.cross(k, d) + (k @ d) / (1.0 + c) * k


def lay_along_path(element: ElementKind, scene: Scene, n_el: int) -> np.ndarray:
    """The coordinates ``(n_dof,)`` of the yarn laid along ``scene.yarn.path`` at arc length:
    node ``n`` at arc length ``n L / n_el`` of the polyline (scaled to the yarn's length),
    its gradients the unit tangent there (the mean of the two segments at a vertex) and,
    for the beam, the section vectors and, for the rod, the director carried along from
    the first segment's frame by the smallest rotations between the nodes' tangents (no
    twist)."""
    pts = np.asarray(scene.yarn.path, dtype=float)
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    dirs = seg / seg_len[:, None]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    cum *= scene.yarn.length / cum[-1]
    s, x = element.node_dof, element.extra_dof
    n_nodes = n_el + 1
    q = np.zeros(element.n_dof(n_el))
    frame = section_frame(dirs[0])
    normal = frame[:, 1].copy()
    t_prev = dirs[0]
    tol = 1e-9 * scene.yarn.length
    for n in range(n_nodes):
        a = n * scene.yarn.length / n_el
        i = int(np.clip(np.searchsorted(cum, a, side="right") - 1, 0, len(seg) - 1))
        r = pts[i] + (a - cum[i]) / (cum[i + 1] - cum[i]) * seg[i]
        t = dirs[i]
        if abs(a - cum[i]) <= tol and i > 0:
            t = dirs[i - 1] + dirs[i]
        elif abs(a - cum[i + 1]) <= tol and i + 1 < len(seg):
            t = dirs[i] + dirs[i + 1]
        t = t / np.linalg.norm(t)
        normal = _transport(normal, t_prev, t)
        normal -= (normal @ t) * t
        normal /= np.linalg.norm(normal)
        t_prev = t
        f = np.column_stack([t, normal, np.cross(t, normal)])
        q[s * n: s * n + 3] = r
        q[s * n + 3: s * n + s] = element.reference_gradients(f)
        q[s * n_nodes + x * n: s * n_nodes + x * (n + 1)] = element.reference_extras(f)
    return q
